//! `ekfslam validate`, `list` and `run` end to end.

use crate::util::*;

#[test]
fn builtin_scenarios_validate() {
    let dir = tmp();
    let args: Vec<String> = [
        "validate",
        "square",
        "octagon",
        "loop_closure",
        "huang_circle",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain(
        ["square", "octagon", "loop_closure", "huang_circle"]
            .iter()
            .map(|n| scenario(n).display().to_string()),
    )
    .collect();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = ok(&ekfslam(dir.path(), &args));
    assert_eq!(out.matches("ok: ").count(), 8, "{out}");
}

#[test]
fn list_shows_every_builtin_with_a_description() {
    let out = ok(&ekfslam(&root(), &["list"]));
    for name in ["square", "octagon", "loop_closure", "huang_circle"] {
        let line = out
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{name} missing:\n{out}"));
        assert!(
            line.len() > name.len() + 10,
            "no description for {name}: {line}"
        );
    }
}

/// Each invalid case: (what is wrong, file text, a fragment the message must contain).
fn invalid_cases() -> Vec<(&'static str, String, &'static str)> {
    let base = std::fs::read_to_string(scenario("square")).expect("square.toml");
    vec![
        ("unknown key", base.replace("fov_deg = 70.0", "fov_deg = 70.0\nfov_degs = 3"), "unknown field `fov_degs`"),
        ("wrong type", base.replace("steps = 1000", "steps = \"many\""), "bad.toml:8:9: invalid type: string \"many\", expected u64"),
        ("out of range", base.replace("fov_deg = 70.0", "fov_deg = 400.0"), "sensor.fov_deg = 400.0 at bad.toml:35:11: must be in (0, 360]"),
        ("negative probability", base.replace("p_detect = 0.95", "p_detect = -0.5"), "sensor.p_detect = -0.5 at bad.toml:"),
        (
            "empty landmark set",
            base.replace("layout = \"boundary\"\ncount = 8\ninset = 0.0", "layout = \"list\"\npoints = []"),
            "world.landmarks at bad.toml:17:1: the landmark set is empty",
        ),
        (
            "robot inside an obstacle",
            base.replace(
                "obstacles = []",
                "obstacles = [{ kind = \"circle\", center = [0.05, 0.0], radius = 0.2 }]",
            ),
            "obstacle",
        ),
        ("anonymous sensing with known-id association", base.replace("report_ids = true", "report_ids = false"), "sensor.report_ids = false at bad.toml:"),
        ("a name that is not a file name", base.replace("name = \"square\"", "name = \"../x\""), "name = \"../x\" at bad.toml:4:8: must be letters"),
        ("grid upside down", base.replace("layout = \"boundary\"\ncount = 8\ninset = 0.0", "layout = \"grid\"\nmin = [0.0, 0.0]\nmax = [-1.0, 1.0]\nnx = 2\nny = 2"), "world.landmarks.max at bad.toml:20:7: [-1.0, 1.0] must be >= world.landmarks.min"),
        ("missing plan", base.replace("[plan]\nkind = \"square\"\nside = 0.5\nlaps = 3\ncorners = \"rotate\"\ncounter_clockwise = true\n", ""), "plan"),
    ]
}

#[test]
fn invalid_scenarios_fail_validation_with_a_precise_message() {
    let dir = tmp();
    for (what, text, expected) in invalid_cases() {
        write(dir.path(), "bad.toml", &text);
        let o = ekfslam(dir.path(), &["validate", "bad.toml"]);
        assert!(!o.status.success(), "{what}: validate accepted it");
        let err = stderr(&o);
        assert!(
            err.contains(expected),
            "{what}: expected `{expected}` in:\n{err}"
        );
        assert!(!err.contains("panicked"), "{what}: panicked:\n{err}");
    }
}

#[test]
fn bad_scenario_or_bad_set_exits_nonzero_and_writes_nothing() {
    let dir = tmp();
    let out = dir.path().join("out");
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--steps",
            "5",
            "--set",
            "sensor.fov_deg=400",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o)
            .contains("sensor.fov_deg = 400.0 at --set sensor.fov_deg=400: must be in (0, 360]"),
        "{}",
        stderr(&o)
    );
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--set",
            "sensor.nope=1",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("unknown field `nope`"),
        "{}",
        stderr(&o)
    );
    // Flags are named as flags.
    let o = ekfslam(
        dir.path(),
        &["run", "square", "--steps", "0", "--no-record"],
    );
    assert!(
        stderr(&o).contains("steps = 0 at --steps 0: must be >= 1"),
        "{}",
        stderr(&o)
    );
    // An array element can be set, and is checked like the file.
    let o = ekfslam(
        dir.path(),
        &["run", "square", "--set", "robot.alphas.7=1", "--no-record"],
    );
    assert!(
        stderr(&o).contains("`robot.alphas` has 6 elements; `7` is not one of 0..6"),
        "{}",
        stderr(&o)
    );
    let o = ekfslam(
        dir.path(),
        &["run", "square", "--set", "robot.alphas.0=-1", "--no-record"],
    );
    assert!(
        stderr(&o).contains("robot.alphas[0] = -1.0 at --set robot.alphas.0=-1: must be >= 0"),
        "{}",
        stderr(&o)
    );
    let bad = write(dir.path(), "bad.toml", "name = \"x\"\nsteps = 0\n");
    let o = ekfslam(
        dir.path(),
        &["run", bad.to_str().unwrap(), "--out", out.to_str().unwrap()],
    );
    assert!(!o.status.success());
    assert!(!out.exists(), "an output folder was created for a bad run");
    assert_eq!(
        files_in(dir.path()),
        vec!["bad.toml".to_string()],
        "files were written"
    );
}

fn assert_finite(v: &serde_json::Value, key: &str) {
    let x = v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number: {}", v[key]));
    assert!(x.is_finite(), "{key} = {x}");
}

#[test]
fn every_builtin_runs_and_writes_a_complete_summary() {
    let dir = tmp();
    for name in ["square", "octagon", "loop_closure", "huang_circle"] {
        let out = dir.path().join(name);
        let stdout = ok(&ekfslam(
            dir.path(),
            &["run", name, "--steps", "60", "--out", out.to_str().unwrap()],
        ));
        assert!(stdout.contains("landmark MAE"), "{stdout}");
        let s = json(&out.join("summary.json"));
        assert_eq!(s["scenario"], name);
        assert_eq!(s["steps"], 60);
        for key in [
            "pose_rmse_m",
            "heading_rmse_rad",
            "landmark_rmse_m",
            "final_pose_nees",
            "mean_pose_nees",
            "median_pose_nees",
            "mean_nis_per_observation",
            "median_nis_per_observation",
        ] {
            assert_finite(&s, key);
        }
        let mae = s["landmark_mae_m"]
            .as_array()
            .expect("landmark_mae_m is [x, y]");
        assert_eq!(mae.len(), 2);
        assert!(
            s["landmarks_mapped"].as_u64().unwrap() > 0,
            "{name}: nothing mapped in 60 steps"
        );
        assert!(s["version"].is_string() && s["bumps"].is_u64() && s["seed"].is_u64());
        let csv = std::fs::read_to_string(out.join("steps.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + 61, "header + steps 0..=60");
        assert!(out.join(format!("{name}.rrd")).exists());
        assert!(
            json(&out.join("timing.json"))["step_s_without_recording"]
                .as_f64()
                .unwrap()
                > 0.0
        );
    }
}

#[test]
fn noise_free_runs_recover_the_truth() {
    let dir = tmp();
    for name in ["square", "loop_closure"] {
        let out = dir.path().join(name);
        ok(&ekfslam(
            dir.path(),
            &[
                "run",
                name,
                "--steps",
                "300",
                "--set",
                "noise_free=true",
                "--no-record",
                "--out",
                out.to_str().unwrap(),
            ],
        ));
        let s = json(&out.join("summary.json"));
        assert!(s["landmarks_mapped"].as_u64().unwrap() >= 3, "{name}: {s}");
        for key in ["pose_rmse_m", "heading_rmse_rad", "landmark_rmse_m"] {
            let v = s[key].as_f64().unwrap();
            assert!(v < 1e-6, "{name}: {key} = {v} in a noise-free run");
        }
    }
}

#[test]
fn same_seed_gives_identical_files_and_the_resolved_scenario_repeats_the_run() {
    let dir = tmp();
    let run = |out: &str, scenario: &str, extra: &[&str]| {
        let mut args = vec!["run", scenario, "--no-record", "--out", out];
        args.extend_from_slice(extra);
        ok(&ekfslam(dir.path(), &args));
    };
    // Flags that change the run: the resolved scenario.toml must carry them all.
    let flags = [
        "--seed",
        "3",
        "--steps",
        "120",
        "--set",
        "sensor.clutter_rate=0.5",
        "--set",
        "filter.update=\"batch\"",
    ];
    run("a", "square", &flags);
    run("b", "square", &flags);
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    for f in ["summary.json", "steps.csv", "scenario.toml"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    // `ekfslam run DIR/scenario.toml` with no flags repeats the run exactly.
    run("c", a.join("scenario.toml").to_str().unwrap(), &[]);
    let c = dir.path().join("c");
    for f in ["summary.json", "steps.csv"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(c.join(f)).unwrap(),
            "{f} differs on re-run"
        );
    }
    // A different seed gives a different run.
    run("d", "square", &["--seed", "8"]);
    assert_ne!(
        std::fs::read(a.join("steps.csv")).unwrap(),
        std::fs::read(dir.path().join("d/steps.csv")).unwrap()
    );
}

#[test]
fn spawn_without_a_viewer_says_how_to_install_one() {
    let dir = tmp();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ekfslam"))
        .args(["run", "square", "--steps", "3", "--spawn"])
        .current_dir(dir.path())
        .env("PATH", dir.path())
        .output()
        .expect("runs");
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("pip install rerun-sdk"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn map_nees_is_computed_at_the_steps_asked_for() {
    let dir = tmp();
    let out = dir.path().join("out");
    ok(&ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--steps",
            "40",
            "--set",
            "output.map_nees_every=5",
            "--no-record",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    let mut r = csv::Reader::from_path(out.join("steps.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let (step, nees) = (
        h.iter().position(|c| c == "step").unwrap(),
        h.iter().position(|c| c == "map_nees").unwrap(),
    );
    let mut with_value = Vec::new();
    for rec in r.records() {
        let rec = rec.unwrap();
        if !rec[nees].is_empty() {
            with_value.push(rec[step].parse::<u64>().unwrap());
        }
    }
    assert!(!with_value.is_empty(), "some map NEES values");
    assert!(with_value.iter().all(|k| k % 5 == 0), "{with_value:?}");
}

#[test]
fn an_unreachable_waypoint_is_given_up_reported_and_the_run_ends() {
    let dir = tmp();
    let base = std::fs::read_to_string(scenario("square")).expect("square.toml");
    let plan_start = base.find("[plan]").unwrap();
    let plan_end = base.find("[controller]").unwrap();
    let text = format!(
        "{}[plan]\nkind = \"waypoints\"\npoints = [[0.5, 0.0], [0.5, 0.5]]\n\n{}",
        &base[..plan_start],
        &base[plan_end..]
    )
    .replace(
        "obstacles = []",
        "obstacles = [{ kind = \"circle\", center = [0.5, 0.0], radius = 0.1 }]",
    )
    .replace("follow = \"estimate\"", "follow = \"truth\"");
    let file = write(dir.path(), "blocked.toml", &text);
    let s = run_to(dir.path(), &file, &dir.path().join("out"));
    assert_eq!(s["waypoints_given_up"], 1, "{s}");
    assert!(s["bumps"].as_u64().unwrap() > 0);
    assert!(
        s["steps"].as_u64().unwrap() < 1000,
        "the run ended with its plan: {s}"
    );
}

#[test]
fn report_writes_a_self_contained_page_for_a_run_and_a_study() {
    let dir = tmp();
    let run = dir.path().join("run");
    let mc = dir.path().join("mc");
    let (r, m) = (run.to_str().unwrap(), mc.to_str().unwrap());
    ok(&ekfslam(
        dir.path(),
        &["run", "square", "--steps", "100", "--no-record", "--out", r],
    ));
    ok(&ekfslam(
        dir.path(),
        &[
            "mc",
            "square",
            "--runs",
            "4",
            "--steps",
            "60",
            "--no-record",
            "--out",
            m,
        ],
    ));
    for folder in [&run, &mc] {
        let o = ekfslam(dir.path(), &["report", folder.to_str().unwrap()]);
        ok(&o);
        let html = std::fs::read_to_string(folder.join("report.html")).unwrap();
        assert!(html.contains("<svg"), "no inline figure");
        assert!(
            !html.contains("http:") && !html.contains("https:"),
            "external reference"
        );
        assert!(folder.join("figures").is_dir());
    }
    // A folder that is not a result folder is an error naming it, and writes nothing.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = ekfslam(dir.path(), &["report", empty.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("empty"), "{}", stderr(&o));
    assert!(files_in(&empty).is_empty());
}

#[test]
fn every_filter_variant_runs_by_name_and_the_ideal_one_needs_the_truth() {
    let dir = tmp();
    for v in ["standard", "ekf", "ideal", "fej", "oc", "iekf", "ukf"] {
        let out = dir.path().join(v);
        let set = format!("filter.variant=\"{v}\"");
        ok(&ekfslam(
            dir.path(),
            &[
                "run",
                "square",
                "--steps",
                "150",
                "--no-record",
                "--set",
                &set,
                "--out",
                out.to_str().unwrap(),
            ],
        ));
        let s = json(&out.join("summary.json"));
        let rmse = s["landmark_rmse_m"].as_f64().unwrap();
        assert!(rmse.is_finite() && rmse < 0.2, "{v}: landmark RMSE {rmse}");
        assert!(s["landmarks_mapped"].as_u64().unwrap() > 0, "{v}");
    }
    // The information form needs a positive-definite prior: refused with the reason, not a panic.
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--no-record",
            "--set",
            "filter.variant=\"eif\"",
        ],
    );
    assert!(
        !o.status.success() && stderr(&o).contains("positive definite"),
        "{}",
        stderr(&o)
    );
    // A data set has no true trajectory: the ideal reference cannot run there.
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "freiburg",
            "--no-record",
            "--set",
            "filter.variant=\"ideal\"",
        ],
    );
    assert!(!o.status.success(), "{}", stdout(&o));
    assert!(stderr(&o).contains("needs the true pose"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn a_closed_or_full_stdout_is_not_a_panic() {
    let dir = tmp();
    // The reading end closed before the program writes: it ends quietly (ekfslam list | head -c 0).
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ekfslam"))
        .current_dir(dir.path())
        .arg("list")
        .stdout(writer)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    // A full device: the cause is reported, exit code 2, no panic.
    if let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_ekfslam"))
            .current_dir(dir.path())
            .arg("list")
            .stdout(full)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let err = stderr(&o);
        assert!(
            err.contains("cannot write to standard output") && !err.contains("panicked"),
            "{err}"
        );
    }
}

#[test]
fn a_seed_beyond_two_to_the_63_is_refused_at_the_flag() {
    let dir = tmp();
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--no-record",
            "--seed",
            "18446744073709551615",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("--seed") && err.contains("9223372036854775807"),
        "{err}"
    );
    // The largest valid seed runs.
    ok(&ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--no-record",
            "--steps",
            "5",
            "--seed",
            "9223372036854775807",
        ],
    ));
}

#[test]
fn connect_takes_its_url_after_an_equals_sign_and_fails_at_once_without_a_viewer() {
    let dir = tmp();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("--connect=rerun+http://127.0.0.1:{port}/proxy");
    let out = dir.path().join("out");
    let started = std::time::Instant::now();
    // Before: `--connect square` took `square` as the URL; with --out the run hung silently.
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            &url,
            "square",
            "--steps",
            "20",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(started.elapsed() < std::time::Duration::from_secs(20));
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    assert!(
        e.contains("no Rerun viewer is listening at") && e.contains(&port.to_string()),
        "{e}"
    );
    // A bare --connect before the scenario does not swallow it either.
    let o = ekfslam(dir.path(), &["run", "--connect", "square", "--steps", "5"]);
    assert!(!stderr(&o).contains("required"), "{}", stderr(&o));
}

#[test]
fn a_folder_named_like_a_builtin_does_not_shadow_it_and_a_typo_gets_a_suggestion() {
    let dir = tmp();
    std::fs::create_dir(dir.path().join("square")).unwrap();
    let out = dir.path().join("mc");
    ok(&ekfslam(
        dir.path(),
        &[
            "mc",
            "square",
            "--runs",
            "2",
            "--steps",
            "5",
            "--no-record",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    // `./square` names the folder: an error about reading it, not the built-in.
    let o = ekfslam(
        dir.path(),
        &["run", "./square", "--steps", "5", "--no-record"],
    );
    assert_eq!(o.status.code(), Some(2));
    let o = ekfslam(dir.path(), &["run", "sqare", "--no-record"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("did you mean `square`?") && e.contains("octagon"),
        "{e}"
    );
}

#[test]
fn help_lists_each_commands_own_files_and_report_writes_the_page() {
    let dir = tmp();
    let mc = ok(&ekfslam(dir.path(), &["mc", "--help"]));
    for f in [
        "mc_summary.json",
        "mc_steps.csv",
        "mc_runs.csv",
        "mc_timing.json",
        "<name>-mc.rrd",
    ] {
        assert!(mc.contains(f), "mc --help lacks {f}:\n{mc}");
    }
    assert!(!mc.contains("steps.csv, landmarks.csv"), "{mc}");
    let run = ok(&ekfslam(dir.path(), &["run", "--help"]));
    for f in [
        "summary.json",
        "steps.csv",
        "estimate.tum",
        "truth.tum",
        "<name>.rrd",
    ] {
        assert!(run.contains(f), "run --help lacks {f}:\n{run}");
    }
    assert!(!run.contains("mc_summary"), "{run}");
    // --report needs --out, and writes report.html there.
    let o = ekfslam(dir.path(), &["run", "square", "--report", "--no-record"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let out = dir.path().join("r");
    ok(&ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--steps",
            "30",
            "--no-record",
            "--report",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    assert!(out.join("report.html").exists());
    // Progress is drawn only on a terminal: a captured stderr stays empty.
    let o = ekfslam(
        dir.path(),
        &["run", "square", "--steps", "300", "--no-record"],
    );
    assert_eq!(stderr(&o), "", "no progress on a pipe");
}

#[test]
fn tum_files_hold_the_truth_and_the_estimate_with_rounded_times() {
    let dir = tmp();
    let out = dir.path().join("out");
    ok(&ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--steps",
            "40",
            "--no-record",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    for (file, x, y, th) in [
        ("estimate.tum", "est_x", "est_y", "est_theta"),
        ("truth.tum", "true_x", "true_y", "true_theta"),
    ] {
        let text = std::fs::read_to_string(out.join(file)).unwrap();
        let mut csv = csv::Reader::from_path(out.join("steps.csv")).unwrap();
        let h = csv.headers().unwrap().clone();
        let col = |n: &str| h.iter().position(|c| c == n).unwrap();
        let (ct, cx, cy, cth) = (col("time"), col(x), col(y), col(th));
        let records: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), records.len(), "{file}: one pose per step");
        for (l, r) in lines.iter().zip(&records) {
            let f: Vec<&str> = l.split(' ').collect();
            assert_eq!(f.len(), 8, "{l}");
            let same = |a: &str, b: &str| {
                a.parse::<f64>().unwrap().to_bits() == b.parse::<f64>().unwrap().to_bits()
            };
            assert!(
                same(f[0], &r[ct]) && same(f[1], &r[cx]) && same(f[2], &r[cy]),
                "{file}: {l}"
            );
            assert_eq!(f[3], "0");
            let theta: f64 = r[cth].parse().unwrap();
            let (qz, qw): (f64, f64) = (f[6].parse().unwrap(), f[7].parse().unwrap());
            assert!(((2.0 * qw * qz).atan2(1.0 - 2.0 * qz * qz) - theta).abs() < 1e-12);
            assert!(!f[0].contains("0000000"), "time printed rounded: {}", f[0]);
        }
    }
}
