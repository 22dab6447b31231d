//! Monte-Carlo consistency through the real binary: the exact (linear-Gaussian) case passes, an overconfident and an
//! over-pessimistic filter are caught, and the result does not depend on the thread count.

use ekfslam_eval::chi2::average_bounds;

use crate::util::*;

/// Runs `ekfslam mc` on the linear-Gaussian scenario with extra `[filter]` lines; returns the summary.
fn mc(
    dir: &std::path::Path,
    name: &str,
    extra_filter: &str,
    runs: usize,
    steps: u64,
    threads: usize,
) -> serde_json::Value {
    let file = write(
        dir,
        &format!("{name}.toml"),
        &linear_gaussian(steps, extra_filter),
    );
    let out = dir.join(name);
    let runs = runs.to_string();
    let threads = threads.to_string();
    let o = ekfslam(
        dir,
        &[
            "mc",
            file.to_str().unwrap(),
            "--runs",
            &runs,
            "--threads",
            &threads,
            "--out",
            out.to_str().unwrap(),
            "--no-record",
        ],
    );
    ok(&o);
    json(&out.join("mc_summary.json"))
}

fn verdict_of(summary: &serde_json::Value, statistic: &str) -> String {
    summary["statistics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["statistic"] == statistic)
        .map(|s| s["verdict"].as_str().unwrap().to_string())
        .unwrap_or_else(|| panic!("no {statistic} in {summary}"))
}

fn sizes() -> (usize, u64) {
    if full() { (100, 250) } else { (30, 120) }
}

/// In the exact case no test may find an error. The position NEES carries little evidence here (the absolute
/// position is unobservable, so a run's error barely changes: each run is nearly one sample of it), so it may be
/// `inconclusive`, and then it names the runs it would take; the NIS and the map NEES have the power to be
/// `consistent`.
#[test]
fn the_exact_linear_gaussian_case_is_consistent() {
    let dir = tmp();
    let (runs, steps) = sizes();
    let s = mc(dir.path(), "exact", "", runs, steps, 2);
    assert_eq!(verdict_of(&s, "nis"), "consistent", "{s:#}");
    for st in ["position_nees", "map_nees"] {
        let v = verdict_of(&s, st);
        assert!(
            ["consistent", "inconclusive"].contains(&v.as_str()),
            "{st}: {v}: {s:#}"
        );
    }
    // The heading is known exactly: the pose NEES is undefined and must not be made up.
    assert_eq!(verdict_of(&s, "pose_nees"), "no_data");
    let overall = s["verdict"].as_str().unwrap();
    assert!(["consistent", "inconclusive"].contains(&overall), "{s:#}");
    if overall == "inconclusive" {
        assert!(
            s["reason"].as_str().unwrap().contains("would settle it"),
            "{s:#}"
        );
    }
}

#[test]
fn a_measurement_noise_1_3_times_off_is_caught_both_ways_beside_a_consistent_control() {
    let dir = tmp();
    let (runs, steps) = sizes();
    // The control: the same study with the true noise (σ_xy 0.1) finds no error, so the rule is not merely strict.
    let control = mc(dir.path(), "control", "", runs, steps, 2);
    assert_eq!(verdict_of(&control, "nis"), "consistent", "{control:#}");
    assert!(
        ["consistent", "inconclusive"].contains(&control["verdict"].as_str().unwrap()),
        "{control:#}"
    );
    // The assumed σ_xy 1.3 times too small (0.1 / 1.3), then 1.3 times too large.
    let over = mc(
        dir.path(),
        "over",
        "sigma_xy = 0.07692307692307693",
        runs,
        steps,
        2,
    );
    assert_eq!(over["verdict"], "optimistic", "{over:#}");
    assert_eq!(verdict_of(&over, "nis"), "optimistic");
    let under = mc(dir.path(), "under", "sigma_xy = 0.13", runs, steps, 2);
    assert_eq!(under["verdict"], "pessimistic", "{under:#}");
    assert_eq!(verdict_of(&under, "nis"), "pessimistic");
}

#[test]
fn understated_motion_noise_makes_the_pose_nees_optimistic() {
    // The nonlinear square run with the filter assuming its motion noise σ 1.3 times smaller than the truth.
    let dir = tmp();
    let out = dir.path().join("mc");
    let (runs, steps) = if full() {
        ("100", "600")
    } else {
        ("60", "300")
    };
    // The true α divided by 1.3² (σ 1.3 times too small).
    let alphas = "filter.alphas=[0.005917159763313609, 0.0005917159763313609, 0.005917159763313609, 0.005917159763313609, 0.00029585798816568045, 0.00029585798816568045]";
    ok(&ekfslam(
        dir.path(),
        &[
            "mc",
            "square",
            "--runs",
            runs,
            "--steps",
            steps,
            "--set",
            alphas,
            "--no-record",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    let s = json(&out.join("mc_summary.json"));
    assert_eq!(verdict_of(&s, "pose_nees"), "optimistic", "{s:#}");
    assert_eq!(s["verdict"], "optimistic");
}

#[test]
fn studies_that_cannot_be_judged_are_refused() {
    let dir = tmp();
    let freiburg = scenario("freiburg").display().to_string();
    let cases: [(&[&str], &str); 3] = [
        (&[freiburg.as_str()], "needs a simulated scenario"),
        (&["square", "--set", "noise_free=true"], "noise-free"),
        (&["square", "--confidence", "0.3"], "must be in (0.5, 1)"),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["mc"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--runs", "3", "--no-record"]);
        let o = ekfslam(dir.path(), &args);
        assert!(
            !o.status.success() && stderr(&o).contains(expected),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn check_flag_gates_on_the_verdict() {
    let dir = tmp();
    let file = write(
        dir.path(),
        "over.toml",
        &linear_gaussian(60, "sigma_xy = 0.05"),
    );
    let o = ekfslam(
        dir.path(),
        &[
            "mc",
            file.to_str().unwrap(),
            "--runs",
            "10",
            "--check",
            "--no-record",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("verdict: optimistic — "),
        "the verdict is printed with its reason: {}",
        stdout(&o)
    );
    // The exact case with the robot's start known (the map is then anchored, and every statistic with data has the
    // power to decide at 50 runs): consistent, exit 0. At 10 runs it cannot tell: inconclusive, exit 1.
    let file = write(dir.path(), "exact.toml", &linear_gaussian(120, ""));
    let check = |runs: &str| {
        ekfslam(
            dir.path(),
            &[
                "mc",
                file.to_str().unwrap(),
                "--set",
                "robot.initial_sigma=[0.0, 0.0, 0.0]",
                "--runs",
                runs,
                "--check",
                "--no-record",
            ],
        )
    };
    let o = check("50");
    assert!(o.status.success(), "{}", stdout(&o));
    assert!(stdout(&o).contains("verdict: consistent"), "{}", stdout(&o));
    let o = check("10");
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("verdict: inconclusive"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn results_are_byte_identical_for_any_thread_count() {
    let dir = tmp();
    let file = write(dir.path(), "lg.toml", &linear_gaussian(50, ""));
    // 10 runs do not divide evenly among 3 or 7 threads.
    for t in ["1", "3", "7"] {
        let out = dir.path().join(format!("t{t}"));
        ok(&ekfslam(
            dir.path(),
            &[
                "mc",
                file.to_str().unwrap(),
                "--runs",
                "10",
                "--threads",
                t,
                "--out",
                out.to_str().unwrap(),
                "--no-record",
            ],
        ));
    }
    for f in [
        "mc_summary.json",
        "mc_steps.csv",
        "mc_runs.csv",
        "scenario.toml",
    ] {
        let a = std::fs::read(dir.path().join("t1").join(f)).unwrap();
        for t in ["t3", "t7"] {
            let b = std::fs::read(dir.path().join(t).join(f)).unwrap();
            assert_eq!(a, b, "{f} differs between --threads 1 and {t}");
        }
    }
    // Same for a nonlinear scenario with clutter and misses.
    for t in ["1", "2"] {
        let out = dir.path().join(format!("sq{t}"));
        ok(&ekfslam(
            dir.path(),
            &[
                "mc",
                "square",
                "--runs",
                "4",
                "--steps",
                "80",
                "--threads",
                t,
                "--out",
                out.to_str().unwrap(),
                "--no-record",
            ],
        ));
    }
    let a = std::fs::read(dir.path().join("sq1/mc_steps.csv")).unwrap();
    let b = std::fs::read(dir.path().join("sq2/mc_steps.csv")).unwrap();
    assert_eq!(a, b);
}

#[test]
fn mc_summary_has_the_documented_fields_and_every_run_repeats_with_its_seed() {
    let dir = tmp();
    let out = dir.path().join("mc");
    ok(&ekfslam(
        dir.path(),
        &[
            "mc",
            "square",
            "--runs",
            "3",
            "--steps",
            "50",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    let s = json(&out.join("mc_summary.json"));
    for key in [
        "runs",
        "confidence",
        "base_seed",
        "dof",
        "bounds",
        "anees_pose",
        "anees_pose_median",
        "anees_position",
        "anees_map_per_dof",
        "anees_map_median_per_dof",
        "mean_nis_per_dof",
        "median_nis_per_dof",
        "fraction_in_bounds",
        "verdict",
        "quantiles",
        "version",
    ] {
        assert!(!s[key].is_null(), "{key} missing in {s:#}");
    }
    assert_eq!(s["dof"], 3);
    assert_eq!(s["quantiles"], "exact");
    // mc_runs.csv: one row per run in index order, each seed usable as --seed.
    let runs = rows(&out.join("mc_runs.csv"));
    assert_eq!(runs.len(), 3);
    for (i, r) in runs.iter().enumerate() {
        assert_eq!(r["run"], i.to_string());
        let seed: u64 = r["seed"].parse().unwrap();
        assert!(
            seed <= i64::MAX as u64,
            "a run seed must be usable as --seed: {seed}"
        );
        assert!(r["pose_nees_per_dof"].parse::<f64>().unwrap() > 0.0);
    }
    // The spread columns the report draws are there and bracket the median.
    let steps = rows(&out.join("mc_steps.csv"));
    for r in &steps {
        let q = |c: &str| r[c].parse::<f64>().unwrap();
        assert!(q("pose_p05") <= q("pose_median") && q("pose_median") <= q("pose_p95"));
    }
    let (lo, hi) = average_bounds(9.0, 3, 0.95);
    assert_eq!(s["bounds"][0].as_f64().unwrap(), lo);
    assert_eq!(s["bounds"][1].as_f64().unwrap(), hi);
    assert!(
        json(&out.join("mc_timing.json"))["runs_per_second"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert!(out.join("square-mc.rrd").exists());
    // A study of one run is that run: `ekfslam run --seed <seeds[0]>` gives the same pose NEES at every step.
    let one = dir.path().join("one");
    ok(&ekfslam(
        dir.path(),
        &[
            "mc",
            "square",
            "--runs",
            "1",
            "--steps",
            "50",
            "--no-record",
            "--out",
            one.to_str().unwrap(),
        ],
    ));
    let seed = rows(&one.join("mc_runs.csv"))[0]["seed"].clone();
    let single = dir.path().join("single");
    ok(&ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--steps",
            "50",
            "--seed",
            &seed,
            "--no-record",
            "--out",
            single.to_str().unwrap(),
        ],
    ));
    let column = |path: std::path::PathBuf, name: &str| -> Vec<String> {
        let mut r = csv::Reader::from_path(path).unwrap();
        let i = r.headers().unwrap().iter().position(|h| h == name).unwrap();
        r.records().map(|rec| rec.unwrap()[i].to_string()).collect()
    };
    let from_mc = column(one.join("mc_steps.csv"), "pose_mean");
    let from_run: Vec<String> = column(single.join("steps.csv"), "pose_nees")
        .into_iter()
        .skip(1)
        .collect();
    assert_eq!(from_mc.len(), 50);
    assert_eq!(from_mc, from_run);
}

#[test]
fn bounds_match_the_tabulated_values() {
    // Two-sided 95 % bounds of the average pose NEES (3 dof) over M runs, and a 2-dof NIS.
    let table = [
        (1usize, 0.216, 9.348),
        (25, 2.12, 4.03),
        (50, 2.36, 3.72),
        (100, 2.54, 3.50),
    ];
    for (m, lo, hi) in table {
        let (l, h) = average_bounds(3.0 * m as f64, m, 0.95);
        assert!(
            (l - lo).abs() < 0.006 && (h - hi).abs() < 0.006,
            "M={m}: [{l}, {h}] vs [{lo}, {hi}]"
        );
    }
    let (l, h) = average_bounds(100.0, 50, 0.95);
    assert!(
        (l - 1.48).abs() < 0.006 && (h - 2.59).abs() < 0.006,
        "NIS M=50: [{l}, {h}]"
    );
}

/// The rows of a CSV file as column → cell maps.
fn rows(path: &std::path::Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let headers = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            headers
                .iter()
                .zip(rec.unwrap().iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

#[test]
fn a_study_of_two_blocks_is_thread_independent_and_each_row_repeats_with_its_seed() {
    // 70 runs: two blocks of the reduction (64 + 6), at 1 and 3 threads, give the same bytes; every run's row is
    // that of `ekfslam run --seed`.
    let dir = tmp();
    for t in ["1", "3"] {
        let out = dir.path().join(format!("t{t}"));
        ok(&ekfslam(
            dir.path(),
            &[
                "mc",
                "square",
                "--runs",
                "70",
                "--steps",
                "5",
                "--threads",
                t,
                "--out",
                out.to_str().unwrap(),
                "--no-record",
            ],
        ));
    }
    for f in ["mc_summary.json", "mc_steps.csv", "mc_runs.csv"] {
        let a = std::fs::read(dir.path().join("t1").join(f)).unwrap();
        let b = std::fs::read(dir.path().join("t3").join(f)).unwrap();
        assert_eq!(a, b, "{f} differs between --threads 1 and 3");
    }
    let runs = rows(&dir.path().join("t1/mc_runs.csv"));
    assert_eq!(runs.len(), 70);
    let last = &runs[69];
    let single = dir.path().join("single");
    ok(&ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--steps",
            "5",
            "--seed",
            &last["seed"],
            "--no-record",
            "--out",
            single.to_str().unwrap(),
        ],
    ));
    // Read the number as written (serde_json's default parser may be one ulp off).
    let text = std::fs::read_to_string(single.join("summary.json")).unwrap();
    let written = text
        .split("\"pose_rmse_m\": ")
        .nth(1)
        .and_then(|t| t.split([',', '\n']).next())
        .unwrap();
    assert_eq!(
        last["position_rmse_m"].parse::<f64>().unwrap().to_bits(),
        written.parse::<f64>().unwrap().to_bits(),
        "run 69 of the study is `ekfslam run --seed {}`",
        last["seed"]
    );
}
