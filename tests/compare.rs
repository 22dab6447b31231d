//! `ekfslam compare`: every filter on the same seeds and controls as a one-filter Monte-Carlo study, results
//! independent of the thread count, and bad requests refused before anything is written.

use crate::util::*;

fn compare(dir: &std::path::Path, args: &[&str], out: &std::path::Path) -> serde_json::Value {
    let mut a = vec!["compare"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--out", out.to_str().unwrap(), "--no-record"]);
    ok(&ekfslam(dir, &a));
    json(&out.join("compare.json"))
}

fn row<'a>(s: &'a serde_json::Value, filter: &str) -> &'a serde_json::Value {
    s["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["filter"] == filter)
        .unwrap_or_else(|| panic!("no row for {filter}: {s:#}"))
}

#[test]
fn compare_results_are_byte_identical_for_any_thread_count() {
    let dir = tmp();
    // 3 filters × 3 runs = 9 jobs: they do not divide evenly among 2 or 4 threads.
    for t in ["1", "2", "4"] {
        let out = dir.path().join(format!("t{t}"));
        compare(
            dir.path(),
            &[
                "huang_circle",
                "--filters",
                "ekf,ideal,ukf",
                "--runs",
                "3",
                "--steps",
                "120",
                "--threads",
                t,
            ],
            &out,
        );
    }
    for f in [
        "compare.json",
        "compare.csv",
        "scenario.toml",
        "compare_steps_ekf.csv",
        "compare_steps_ukf.csv",
        "compare_landmarks_ideal.csv",
    ] {
        let a = std::fs::read(dir.path().join("t1").join(f)).unwrap();
        for t in ["t2", "t4"] {
            let b = std::fs::read(dir.path().join(t).join(f)).unwrap();
            assert_eq!(a, b, "{f} differs between --threads 1 and {t}");
        }
    }
}

/// `--report` writes the comparison's page from the files just written: a table row and a pose NEES series per
/// filter, from each filter's per-step file (a Monte-Carlo steps file, so its pose column is mc's own).
#[test]
fn compare_with_report_writes_the_page_from_every_filters_files() {
    let dir = tmp();
    let out = dir.path().join("c");
    let o = ok(&ekfslam(
        dir.path(),
        &[
            "compare",
            "square",
            "--filters",
            "ekf,fej,ideal",
            "--runs",
            "3",
            "--steps",
            "80",
            "--no-record",
            "--report",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    assert!(o.contains("report.html"), "{o}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for f in ["ekf", "fej", "ideal"] {
        assert!(
            html.contains(&format!("</span> {f}</td>")),
            "no table row for {f}"
        );
        assert!(out.join(format!("figures/map_{f}.png")).exists());
        let steps = std::fs::read_to_string(out.join(format!("compare_steps_{f}.csv"))).unwrap();
        assert!(
            steps.starts_with("step,runs,pose_mean,"),
            "{f}: {}",
            &steps[..40]
        );
        assert_eq!(steps.lines().count(), 1 + 80, "{f}: a row per step");
    }
    assert!(out.join("figures/pose_nees.svg").exists());
    // --report needs --out.
    let o = ekfslam(
        dir.path(),
        &[
            "compare",
            "square",
            "--runs",
            "2",
            "--report",
            "--no-record",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// Each filter's line is exactly what `ekfslam mc` gives for that filter alone with the controller on the truth:
/// the same seeds, worlds, noise and controls, and mc's own statistics (no second implementation).
#[test]
fn each_filter_matches_its_own_monte_carlo_study_on_the_same_seeds() {
    let dir = tmp();
    let s = compare(
        dir.path(),
        &[
            "square",
            "--filters",
            "ekf,fej",
            "--runs",
            "4",
            "--steps",
            "150",
        ],
        &dir.path().join("cmp"),
    );
    assert!(s["controller"].as_str().unwrap().starts_with("the truth"));
    for (filter, variant) in [("ekf", "standard"), ("fej", "fej")] {
        let out = dir.path().join(format!("mc-{filter}"));
        let set = format!("filter.variant={variant}");
        ok(&ekfslam(
            dir.path(),
            &[
                "mc",
                "square",
                "--runs",
                "4",
                "--steps",
                "150",
                "--set",
                &set,
                "--set",
                "controller.follow=truth",
                "--out",
                out.to_str().unwrap(),
                "--no-record",
            ],
        ));
        let m = json(&out.join("mc_summary.json"));
        let r = row(&s, filter);
        assert_eq!(r["pose_anees"], m["anees_pose"], "{filter}");
        assert_eq!(
            r["pose_fraction_in_bounds"], m["fraction_in_bounds"],
            "{filter}"
        );
        assert_eq!(r["position_rmse_m"], m["position_rmse_m"], "{filter}");
        // The same seeds: the study lists them per run in mc_runs.csv.
        let mut runs = csv::Reader::from_path(out.join("mc_runs.csv")).unwrap();
        let seed_column = runs
            .headers()
            .unwrap()
            .iter()
            .position(|h| h == "seed")
            .unwrap();
        let mc_seeds: Vec<u64> = runs
            .records()
            .map(|r| r.unwrap()[seed_column].parse().unwrap())
            .collect();
        let compare_seeds: Vec<u64> = s["seeds"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(compare_seeds, mc_seeds);
    }
    // Different filters do give different numbers (the table is not one filter repeated).
    assert_ne!(row(&s, "ekf")["pose_anees"], row(&s, "fej")["pose_anees"]);
}

/// The information form is the EKF rewritten: on the same seeds its figures agree to round-off.
#[test]
fn eif_and_ekf_agree_in_the_comparison() {
    let dir = tmp();
    let s = compare(
        dir.path(),
        &[
            "huang_circle",
            "--filters",
            "ekf,eif",
            "--runs",
            "2",
            "--steps",
            "300",
        ],
        &dir.path().join("cmp"),
    );
    for key in ["pose_anees", "position_rmse_m", "landmark_rmse_m"] {
        let a = row(&s, "ekf")[key].as_f64().unwrap();
        let b = row(&s, "eif")[key].as_f64().unwrap();
        assert!((a - b).abs() <= 1e-9 * a.abs(), "{key}: ekf {a}, eif {b}");
    }
}

#[test]
fn bad_comparisons_are_refused_naming_the_problem_and_write_nothing() {
    let dir = tmp();
    let out = dir.path().join("never");
    let freiburg = scenario("freiburg").display().to_string();
    let cases: [(&[&str], &[&str]); 5] = [
        // The information form needs a positive-definite prior; square's is zero.
        (
            &["square", "--filters", "ekf,eif"],
            &["filter eif failed", "positive definite"],
        ),
        (
            &["square", "--filters", "ekf,fjx"],
            &["\"fjx\"", "ekf, ideal, fej"],
        ),
        (&["square", "--filters", "ekf,standard"], &["ekf twice"]),
        (
            &[freiburg.as_str(), "--filters", "ekf", "--runs", "3"],
            &["one run"],
        ),
        (
            &["square", "--set", "noise_free=true", "--runs", "3"],
            &["noise-free"],
        ),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["compare"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", out.to_str().unwrap()]);
        let o = ekfslam(dir.path(), &args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        for x in expected {
            assert!(e.contains(x), "{args:?}: {e}");
        }
    }
    assert!(!out.exists());
}

/// A data set is compared in one run; the ideal reference needs a true trajectory, which Freiburg lacks.
#[test]
fn a_data_set_is_compared_in_one_run_and_the_ideal_reference_needs_its_truth() {
    let dir = tmp();
    let freiburg = scenario("freiburg").display().to_string();
    let s = compare(
        dir.path(),
        &[&freiburg, "--filters", "ekf,fej", "--steps", "60"],
        &dir.path().join("cmp"),
    );
    assert_eq!(s["runs"], 1);
    assert_eq!(s["rows"].as_array().unwrap().len(), 2);
    let o = ekfslam(
        dir.path(),
        &[
            "compare",
            &freiburg,
            "--filters",
            "ekf,ideal",
            "--steps",
            "60",
            "--no-record",
        ],
    );
    assert!(
        !o.status.success() && stderr(&o).contains("ideal"),
        "{}",
        stderr(&o)
    );
}

/// Huang et al.'s result on the shipped map: the standard EKF's pose ANEES is at least 5× the ideal EKF's, FEJ's and
/// OC's at most a third of the standard one's, over `runs` runs of the whole 2500-step circle (the standard EKF's
/// optimism grows with time, so the steps are not cut).
fn fej_and_oc_stay_near_the_ideal_filter_while_the_standard_ekf_does_not(runs: usize) {
    let dir = tmp();
    let s = compare(
        dir.path(),
        &[
            "huang_circle",
            "--filters",
            "ekf,fej,oc,ideal",
            "--runs",
            &runs.to_string(),
        ],
        &dir.path().join("cmp"),
    );
    let anees = |f: &str| row(&s, f)["pose_anees"].as_f64().unwrap();
    // The standard EKF, its ANEES far above its bounds, is never called consistent (the previous rule did at 10 runs).
    let ekf = row(&s, "ekf")["verdict"].as_str().unwrap();
    assert!(["optimistic", "inconclusive"].contains(&ekf), "{s:#}");
    assert!(anees("ekf") >= 5.0 * anees("ideal"), "{s:#}");
    assert!(anees("fej") <= anees("ekf") / 3.0, "{s:#}");
    assert!(anees("oc") <= anees("ekf") / 3.0, "{s:#}");
}

/// The headline result in every CI run: the full study's bars on its first 10 runs (the same seeds; fewer runs
/// only widen the averages' spread, so the bars are the full study's, not loosened).
#[test]
fn on_huang_circle_fej_and_oc_stay_near_the_ideal_filter_while_the_standard_ekf_does_not() {
    fej_and_oc_stay_near_the_ideal_filter_while_the_standard_ekf_does_not(10);
}

/// The same at the study's published size, 50 runs.
#[test]
#[ignore = "full suite (EKFSLAM_FULL_TESTS=1 cargo test -- --include-ignored): 50 runs of 2500 steps per filter"]
fn on_huang_circle_at_50_runs_fej_and_oc_stay_near_the_ideal_filter_while_the_standard_ekf_does_not()
 {
    fej_and_oc_stay_near_the_ideal_filter_while_the_standard_ekf_does_not(50);
}
