//! Association without ids through the real binary: the built-in demo is scored, any built-in becomes anonymous
//! with one `--set`, a variant that cannot associate is refused, and studies repeat byte for byte.

use crate::util::*;

fn run(dir: &std::path::Path, name: &str, sets: &[&str]) -> serde_json::Value {
    let out = dir.join(name);
    let mut args = vec!["run", "association_demo", "--steps", "60", "--no-record"];
    for s in sets {
        args.extend(["--set", s]);
    }
    args.extend(["--out", out.to_str().unwrap()]);
    ok(&ekfslam(dir, &args));
    json(&out.join("summary.json"))
}

#[test]
fn the_demo_scores_every_observation_of_a_landmark() {
    let dir = tmp();
    let s = run(dir.path(), "jcbb", &["sensor.clutter_rate=3"]);
    let a = &s["association"];
    assert_eq!(a["method"], "jcbb");
    let n = |k: &str| a[k].as_u64().unwrap_or_else(|| panic!("{k} in {a}"));
    assert!(n("landmark_observations") > 500, "{a}");
    assert!(n("clutter_accepted") > 0, "{a}");
    // Every observation of a true landmark is paired (right or wrong), starts a landmark, or is rejected.
    let steps = std::fs::read_to_string(dir.path().join("jcbb/steps.csv")).unwrap();
    assert!(
        steps
            .lines()
            .next()
            .unwrap()
            .contains("pairings_wrong,clutter_accepted")
    );
    assert!(n("pairings_correct") + n("pairings_wrong") <= n("landmark_observations"));
    assert!(
        a["gospa"].as_f64().is_some() && a["gospa_cutoff"] == 1.0,
        "{a}"
    );
    // Known ids on the same seed: nothing wrong, nothing spurious, clutter all rejected.
    let k = &run(
        dir.path(),
        "known",
        &["sensor.clutter_rate=3", "filter.association=known_ids"],
    )["association"];
    assert_eq!(
        (k["pairings_wrong"].as_u64(), k["clutter_accepted"].as_u64()),
        (Some(0), Some(0))
    );
}

#[test]
fn any_built_in_becomes_anonymous_with_one_set_and_other_variants_are_refused() {
    let dir = tmp();
    let out = dir.path().join("lc");
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "loop_closure",
            "--steps",
            "80",
            "--no-record",
            "--set",
            "filter.association=gnn",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    ok(&o);
    assert_eq!(
        json(&out.join("summary.json"))["association"]["method"],
        "gnn"
    );

    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "association_demo",
            "--no-record",
            "--set",
            "filter.variant=ukf",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stdout(&o));
    assert!(stderr(&o).contains("filter.association"), "{}", stderr(&o));
}

#[test]
fn an_association_study_is_byte_identical_for_any_thread_count() {
    let dir = tmp();
    for t in ["1", "3"] {
        let out = dir.path().join(format!("t{t}"));
        ok(&ekfslam(
            dir.path(),
            &[
                "mc",
                "association_demo",
                "--runs",
                "4",
                "--steps",
                "60",
                "--threads",
                t,
                "--set",
                "sensor.clutter_rate=3",
                "--no-record",
                "--out",
                out.to_str().unwrap(),
            ],
        ));
    }
    for f in ["mc_summary.json", "mc_steps.csv"] {
        let a = std::fs::read(dir.path().join("t1").join(f)).unwrap();
        let b = std::fs::read(dir.path().join("t3").join(f)).unwrap();
        assert_eq!(a, b, "{f} differs between --threads 1 and 3");
    }
}
