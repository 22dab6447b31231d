//! Soak, behind `EKFSLAM_FULL_TESTS=1`: 10⁵ steps of loop_closure with clutter, many laps.
//! The filter's covariance stays symmetric and positive semi-definite at every checkpoint, the process's memory
//! stays flat once the map is complete, and a run of the same length through the binary writes outputs that parse.

use ekfslam_harness::filter::{FilterFactory, FilterStart, configured};
use ekfslam_harness::scenario::{Override, load_config, locate};
use ekfslam_harness::{runner, source};
use nalgebra::DMatrix;

use crate::util::*;

const STEPS: u64 = 100_000;
const CHECK_EVERY: u64 = 1_000;

fn soak_sets() -> Vec<Override> {
    vec![
        Override::set("plan.laps", "200"),
        Override::set("sensor.clutter_rate", "2.0"),
    ]
}

/// Resident set size of this process, bytes (Linux).
fn rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: u64 = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// Largest |Σ − Σᵀ| and smallest eigenvalue, both relative to the largest |entry| of Σ.
fn symmetry_and_min_eigenvalue(cov: &DMatrix<f64>) -> (f64, f64) {
    let scale = cov.amax().max(f64::MIN_POSITIVE);
    let asym = (cov - cov.transpose()).amax() / scale;
    let sym = (cov + cov.transpose()) * 0.5;
    let min = sym.symmetric_eigenvalues().min();
    (asym, min / scale)
}

#[test]
#[ignore = "full suite (EKFSLAM_FULL_TESTS=1 cargo test -- --include-ignored): about a minute in the dev profile"]
fn a_long_loop_closure_run_with_clutter_keeps_its_covariance_sound_and_its_memory_flat() {
    let path = std::path::Path::new("loop_closure");
    let cfg =
        load_config(path, &locate::overrides(None, Some(STEPS), &soak_sets())).expect("loads");
    let mut src = source::make_source(&cfg, cfg.seed).expect("sets up");
    let mut filter = configured(&cfg)
        .start(&FilterStart::new(&cfg, src.initial_pose(), 0, cfg.seed))
        .expect("filter");
    let mut rss = Vec::new();
    let mut clutter = 0usize;
    let mut seen = std::collections::BTreeSet::new();
    for k in 1..=STEPS {
        let pose = filter.pose();
        let input = src
            .next_step([pose[0], pose[1], pose[2]])
            .unwrap_or_else(|| panic!("the plan ended at step {k}: more laps needed"));
        clutter += input.sightings.iter().filter(|s| s.id.is_none()).count();
        seen.extend(input.sightings.iter().filter_map(|s| s.id));
        let obs: Vec<_> = input
            .sightings
            .iter()
            .map(|s| runner::observation(s, &cfg.sensor_noise, false))
            .collect();
        filter.predict(&input.control).expect("predict");
        filter
            .update(&obs)
            .unwrap_or_else(|e| panic!("update at step {k}: {e}"));
        if k % CHECK_EVERY == 0 {
            let (asym, min_eig) = symmetry_and_min_eigenvalue(filter.cov());
            assert!(
                asym <= 1e-12,
                "step {k}: Σ asymmetric by {asym:e} of its largest entry"
            );
            assert!(
                min_eig >= -1e-12,
                "step {k}: Σ has eigenvalue {min_eig:e} (relative)"
            );
            assert!(filter.cov().iter().all(|v| v.is_finite()), "step {k}");
            rss.extend(rss_bytes().map(|b| (k, b)));
        }
    }
    assert!(
        clutter > 10_000,
        "clutter was present: {clutter} false detections"
    );
    let mut mapped = filter.landmark_ids().to_vec();
    mapped.sort_unstable();
    assert_eq!(
        mapped,
        seen.into_iter().collect::<Vec<_>>(),
        "every landmark seen is mapped once, none from clutter"
    );
    // Memory: after the first laps (the map complete, buffers grown), it must not grow with steps.
    let settled = rss.iter().find(|(k, _)| *k >= 20_000).map(|&(_, b)| b);
    if let (Some(settled), Some(&(_, last))) = (settled, rss.last()) {
        eprintln!("soak: RSS {settled} bytes at step 20 000, {last} at step {STEPS}");
        assert!(
            last <= settled + 8 * 1024 * 1024,
            "RSS grew from {settled} to {last} bytes over 80 000 steps"
        );
    }

    // The same run through the binary: every output file parses, with one row per step.
    let dir = tmp();
    let out = dir.path().join("out");
    ok(&ekfslam(
        dir.path(),
        &[
            "run",
            "loop_closure",
            "--steps",
            &STEPS.to_string(),
            "--set",
            "plan.laps=200",
            "--set",
            "sensor.clutter_rate=2.0",
            "--no-record",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["steps"].as_u64(), Some(STEPS));
    let _ = json(&out.join("timing.json"));
    let mut steps = csv::Reader::from_path(out.join("steps.csv")).expect("steps.csv");
    let headers = steps.headers().expect("header").clone();
    let mut rows = 0u64;
    for r in steps.records() {
        let r = r.expect("a well-formed row");
        assert_eq!(r.len(), headers.len());
        rows += 1;
    }
    assert_eq!(rows, STEPS + 1, "step 0 and every step");
    let landmarks = csv::Reader::from_path(out.join("landmarks.csv"))
        .expect("landmarks.csv")
        .records()
        .count();
    assert_eq!(
        landmarks as u64,
        summary["landmarks_mapped"].as_u64().unwrap()
    );
    let resolved = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    let back = write(dir.path(), "again.toml", &resolved);
    ok(&ekfslam(dir.path(), &["validate", back.to_str().unwrap()]));
}
