//! `ekfslam sweep`: a study per grid point and the table of their verdicts; a point is the study `mc --set …`
//! would make, can be carried out alone (`--point K`), and the table can be collected afterwards.

use std::path::Path;

use crate::util::*;

const GRID: [&str; 4] = [
    "--param",
    "sensor.sigma_bearing_deg=0.5,1,2,4",
    "--param",
    "robot.alphas.0=0.01,0.05,0.2",
];

fn sweep(cwd: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut a = vec!["sweep", "square", "--runs", "2", "--steps", "8"];
    a.extend_from_slice(&GRID);
    a.extend_from_slice(&["--out", out.to_str().unwrap()]);
    a.extend_from_slice(extra);
    ekfslam(cwd, &a)
}

#[test]
fn a_4_by_3_grid_gives_its_12_row_table_and_each_point_is_its_mc_study() {
    let dir = tmp();
    let out = dir.path().join("sw");
    ok(&sweep(dir.path(), &out, &[]));
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "point,dir,sensor.sigma_bearing_deg,robot.alphas.0,verdict,anees_pose,anees_pose_median,\
         position_rmse_m,heading_rmse_rad,anees_map_per_dof,mean_nis_per_dof"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 12);
    // The first --param varies slowest.
    let grid: Vec<(&str, &str)> = rows.iter().map(|r| (r[2], r[3])).collect();
    assert_eq!(
        &grid[..4],
        &[
            ("0.5", "0.01"),
            ("0.5", "0.05"),
            ("0.5", "0.2"),
            ("1", "0.01")
        ]
    );
    assert_eq!(grid[11], ("4", "0.2"));
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r[0], k.to_string());
        assert_eq!(r[1], format!("point_{k:03}"));
        assert!(
            [
                "consistent",
                "optimistic",
                "pessimistic",
                "inconclusive",
                "degenerate"
            ]
            .contains(&r[4]),
            "{r:?}"
        );
        assert!(
            r[5].parse::<f64>().unwrap() > 0.0,
            "pose ANEES of point {k}"
        );
        assert!(
            r[7].parse::<f64>().unwrap() > 0.0,
            "position RMSE of point {k}"
        );
    }
    let s = json(&out.join("sweep.json"));
    assert_eq!(s["points"].as_array().unwrap().len(), 12);
    assert_eq!(s["points"][5]["params"]["robot.alphas.0"], 0.2);
    assert_eq!(s["points"][5]["params"]["sensor.sigma_bearing_deg"], 1);
    // Point 5 is `ekfslam mc square --set … --set …` byte for byte.
    let direct = dir.path().join("direct");
    ok(&ekfslam(
        dir.path(),
        &[
            "mc",
            "square",
            "--runs",
            "2",
            "--steps",
            "8",
            "--set",
            "sensor.sigma_bearing_deg=1",
            "--set",
            "robot.alphas.0=0.2",
            "--no-record",
            "--out",
            direct.to_str().unwrap(),
        ],
    ));
    for f in [
        "mc_summary.json",
        "mc_steps.csv",
        "mc_runs.csv",
        "scenario.toml",
    ] {
        let a = std::fs::read(direct.join(f)).unwrap();
        let b = std::fs::read(out.join("point_005").join(f)).unwrap();
        assert!(a == b, "{f} of point 5 differs from its mc study");
    }

    // Point by point (as job-array tasks would), then --collect: the same table.
    let apart = dir.path().join("apart");
    let early = sweep(dir.path(), &apart, &["--collect"]);
    assert_eq!(early.status.code(), Some(2));
    assert!(stderr(&early).contains("--point 0"), "{}", stderr(&early));
    for k in (0..12).filter(|&k| k != 3) {
        ok(&sweep(dir.path(), &apart, &["--point", &k.to_string()]));
    }
    // Point 3 (sigma_bearing_deg = 1, alphas.0 = 0.01) in two mc shards, merged into its folder.
    let mut shard_dirs = Vec::new();
    for i in 0..2 {
        let d = dir.path().join(format!("point3_shard{i}"));
        ok(&ekfslam(
            dir.path(),
            &[
                "mc",
                "square",
                "--runs",
                "2",
                "--steps",
                "8",
                "--set",
                "sensor.sigma_bearing_deg=1",
                "--set",
                "robot.alphas.0=0.01",
                "--shard",
                &format!("{i}/2"),
                "--out",
                d.to_str().unwrap(),
            ],
        ));
        shard_dirs.push(d);
    }
    let p3 = apart.join("point_003");
    ok(&ekfslam(
        dir.path(),
        &[
            "merge",
            shard_dirs[0].to_str().unwrap(),
            shard_dirs[1].to_str().unwrap(),
            "--no-record",
            "--out",
            p3.to_str().unwrap(),
        ],
    ));
    assert!(!apart.join("sweep.csv").exists(), "--point writes no table");
    ok(&sweep(dir.path(), &apart, &["--collect"]));
    assert_eq!(
        std::fs::read(apart.join("sweep.csv")).unwrap(),
        text.as_bytes(),
        "collected table differs"
    );
}

#[test]
fn a_bad_param_is_refused_naming_the_key_before_anything_is_written() {
    let dir = tmp();
    let out = dir.path().join("sw");
    for (param, needle) in [
        ("sensor.nope=1,2", "sensor.nope"),
        ("sensor.fov_deg=90,abc", "sensor.fov_deg=abc"),
        ("sensor.fov_deg=-5,90", "sensor.fov_deg"),
        ("sensor.fov_deg", "expected KEY=v1,v2"),
        ("sensor.fov_deg=90,,120", "empty value"),
        ("robot.alphas=[0.1,0.1", "unbalanced"),
    ] {
        let o = ekfslam(
            dir.path(),
            &[
                "sweep",
                "square",
                "--runs",
                "2",
                "--steps",
                "5",
                "--param",
                param,
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert_eq!(o.status.code(), Some(2), "--param {param}");
        assert!(
            stderr(&o).contains(needle),
            "--param {param}: {}",
            stderr(&o)
        );
        assert!(!out.exists(), "--param {param} wrote something");
    }
    let o = ekfslam(
        dir.path(),
        &[
            "sweep",
            "square",
            "--runs",
            "2",
            "--param",
            "sensor.fov_deg=90",
            "--param",
            "sensor.fov_deg=120",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(stderr(&o).contains("given twice"), "{}", stderr(&o));
    let o = ekfslam(
        dir.path(),
        &[
            "sweep",
            "square",
            "--runs",
            "2",
            "--param",
            "sensor.fov_deg=90,120",
            "--point",
            "2",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(
        stderr(&o).contains("the grid has 2 points"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}
