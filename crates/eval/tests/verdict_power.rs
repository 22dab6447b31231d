//! Fixed-seed studies of inconsistent filters that the old rule (Student's t test of the runs' time averages
//! alone) calls consistent, and the verdict must not. Four statistics are judged together (k = 4, as the
//! harness does), at 95 %.

use ekfslam_eval::verdict::{StudyDesign, Verdict};

use crate::synthetic::Nees;

fn design(runs: usize, steps: u64) -> StudyDesign {
    StudyDesign::new(runs, steps, 0.95, 4).unwrap()
}

#[test]
fn two_runs_of_two_hundred_that_diverge_mid_run_make_the_study_optimistic_and_are_named() {
    let d = design(200, 400);
    let nees = Nees {
        dof: 3,
        rho: 0.9,
        seed: 11,
        growth: None,
    };
    let samples = nees.study(&d, |run, step| {
        if (run == 17 || run == 141) && step > 200 {
            1e6
        } else {
            1.0
        }
    });
    let j = d.judge(&samples, false).unwrap();
    assert_eq!(j.verdict, Verdict::Optimistic, "{}", j.reason);
    assert_eq!(
        j.reason,
        "optimistic: 2 of 200 runs diverged (runs 17, 141)"
    );
    let diverged: Vec<(usize, u64)> = j
        .divergence
        .runs
        .iter()
        .map(|r| (r.run, r.from_step))
        .collect();
    assert_eq!(diverged, [(17, 201), (141, 201)]);
    assert_eq!(j.bounded_mean_test.unwrap().verdict, Verdict::Optimistic);
}

#[test]
fn one_run_in_thirty_at_a_hundred_times_the_nees_makes_the_study_optimistic() {
    let d = design(30, 400);
    let nees = Nees {
        dof: 3,
        rho: 0.9,
        seed: 12,
        growth: None,
    };
    let samples = nees.study(&d, |run, _| if run == 7 { 100.0 } else { 1.0 });
    let j = d.judge(&samples, false).unwrap();
    assert_eq!(j.verdict, Verdict::Optimistic, "{}", j.reason);
    assert_eq!(j.divergence.runs.len(), 1);
    assert_eq!(j.divergence.runs[0].run, 7);
    assert_eq!(j.bounded_mean_test.unwrap().verdict, Verdict::Optimistic);
    assert_eq!(j.spread_test.unwrap().verdict, Verdict::Optimistic);
}

#[test]
fn early_pessimism_does_not_hide_late_optimism() {
    // ×0.6 over the first 60 % of the steps and ×1.6 over the last 40 %: the time average of each run is 1 in
    // expectation (0.6·0.6 + 0.4·1.6), while windows 1–2 are at 0.6, window 3 at 1.2 and window 4 at 1.6.
    let d = design(200, 400);
    let nees = Nees {
        dof: 3,
        rho: 0.9,
        seed: 13,
        growth: None,
    };
    let samples = nees.study(&d, |_, step| if step <= 240 { 0.6 } else { 1.6 });
    let j = d.judge(&samples, false).unwrap();
    assert_eq!(j.verdict, Verdict::Optimistic, "{}", j.reason);
    assert_eq!(j.first_optimistic_window, Some(3));
    assert_eq!(
        j.reason,
        "optimistic from window 3 of 4 on (steps 201–400); pessimistic in windows 1, 2"
    );
    assert!(
        (j.mean_per_dof.unwrap() - 1.0).abs() < 0.03,
        "{:?}",
        j.mean_per_dof
    );
}

#[test]
fn a_thirty_percent_misspecification_is_optimistic_with_enough_runs_and_never_consistent_with_too_few()
 {
    // Every NEES ×1.3. With 200 runs every test of the mean sees it.
    let d = design(200, 400);
    let nees = Nees {
        dof: 3,
        rho: 0.9,
        seed: 14,
        growth: None,
    };
    let j = d.judge(&nees.study(&d, |_, _| 1.3), false).unwrap();
    assert_eq!(j.verdict, Verdict::Optimistic, "{}", j.reason);
    assert_eq!(j.mean_test.unwrap().verdict, Verdict::Optimistic);
    assert!(
        j.windows
            .iter()
            .all(|w| w.test.unwrap().verdict == Verdict::Optimistic)
    );
    // With 10 runs of strongly correlated steps the study cannot tell: inconclusive, with the runs that would.
    let d = design(10, 200);
    let nees = Nees {
        dof: 2,
        rho: 0.99,
        seed: 15,
        growth: None,
    };
    let j = d.judge(&nees.study(&d, |_, _| 1.3), false).unwrap();
    assert_eq!(j.verdict, Verdict::Inconclusive, "{}", j.reason);
    assert!(j.power.unwrap().runs_needed.unwrap() > 10, "{:?}", j.power);
}

#[test]
fn too_few_runs_with_a_twenty_percent_error_are_never_consistent() {
    // 2 and 10 runs of 400 strongly correlated steps (ρ = 0.99: about four independent values a run), NEES ×1.2,
    // twenty seed sets each.
    for runs in [2, 10] {
        let d = design(runs, 400);
        for seed in 0..20 {
            let nees = Nees {
                dof: 3,
                rho: 0.99,
                seed: 100 + seed,
                growth: None,
            };
            let j = d.judge(&nees.study(&d, |_, _| 1.2), false).unwrap();
            assert!(
                matches!(j.verdict, Verdict::Inconclusive | Verdict::Optimistic),
                "{runs} runs, seed {seed}: {}",
                j.reason
            );
        }
    }
}

/// How one rule judged a row's studies.
#[derive(Default, Debug)]
struct Tally {
    optimistic: usize,
    pessimistic: usize,
    inconclusive: usize,
    consistent: usize,
}

impl Tally {
    fn add(&mut self, v: Verdict) {
        match v {
            Verdict::Optimistic => self.optimistic += 1,
            Verdict::Pessimistic => self.pessimistic += 1,
            Verdict::Inconclusive => self.inconclusive += 1,
            Verdict::Consistent => self.consistent += 1,
            other => panic!("{other:?}"),
        }
    }
}

/// One row of the power table: `trials` studies of `runs` runs of `steps` steps, NEES scaled by `factor`.
fn power_row(
    name: &str,
    runs: usize,
    steps: u64,
    rho: f64,
    trials: u64,
    factor: impl Fn(usize, u64) -> f64,
) -> (Tally, Tally) {
    let d = design(runs, steps);
    let (mut new, mut old) = (Tally::default(), Tally::default());
    for trial in 0..trials {
        let nees = Nees {
            dof: 3,
            rho,
            seed: 7_000_000 + trial,
            growth: None,
        };
        let samples = nees.study(&d, &factor);
        new.add(d.judge(&samples, false).unwrap().verdict);
        old.add(crate::synthetic::old_verdict(&d, &samples));
    }
    println!(
        "{name} (M = {runs}, K = {steps}, rho = {rho}, {trials} studies): new {new:?}; old {old:?}"
    );
    (new, old)
}

#[test]
#[ignore = "the power table, 20 s: EKFSLAM_FULL_TESTS=1 cargo test -p ekfslam-eval -- --ignored"]
fn the_power_table() {
    let trials = 100;
    let mut never_consistent = Vec::new();
    for (rho, factors) in [
        (0.9, &[1.1, 1.3, 0.8][..]),
        (0.99, &[1.05, 1.1, 1.2, 0.9][..]),
    ] {
        for runs in [50, 200] {
            for &f in factors {
                let (new, old) = power_row(
                    &format!("every NEES ×{f}"),
                    runs,
                    1000,
                    rho,
                    trials,
                    |_, _| f,
                );
                // A uniform error of 20 % or more is found in nearly every study. (Smaller ones are found less
                // often than by the old rule, whose t test had the whole level and, with strongly correlated
                // steps, a lower tail that also fired 2–3× too often on consistent filters.)
                let found = if f > 1.0 {
                    new.optimistic
                } else {
                    new.pessimistic
                };
                if (f - 1.0f64).abs() >= 0.2 {
                    assert!(found >= 95, "×{f}, {runs} runs: {new:?} (old rule {old:?})");
                }
            }
        }
    }
    never_consistent.push(power_row(
        "2 of 200 runs ×1e6 from mid-run",
        200,
        1000,
        0.9,
        trials,
        |r, k| {
            if r % 100 == 17 && k > 500 { 1e6 } else { 1.0 }
        },
    ));
    never_consistent.push(power_row(
        "1 of 30 runs ×100",
        30,
        1000,
        0.9,
        trials,
        |r, _| {
            if r == 7 { 100.0 } else { 1.0 }
        },
    ));
    for runs in [50, 200] {
        never_consistent.push(power_row(
            "×0.6 to 60 % of the steps, ×1.6 after",
            runs,
            1000,
            0.9,
            trials,
            |_, k| {
                if k <= 600 { 0.6 } else { 1.6 }
            },
        ));
    }
    for runs in [2, 10] {
        never_consistent.push(power_row(
            "every NEES ×1.2, strongly correlated steps",
            runs,
            1000,
            0.99,
            trials,
            |_, _| 1.2,
        ));
    }
    for (new, _) in &never_consistent {
        assert_eq!(new.consistent, 0, "{new:?}");
    }
}
