//! The verdict's false-alarm rate on consistent synthetic NEES: how often it calls a consistent filter
//! inconsistent (optimistic or pessimistic; inconclusive is not a false alarm), beside the old t-test rule's.
//!
//! Each row is `trials` independent studies (seed sets) of one statistic (k = 1, α = 5 %), judged by both rules.
//! The new rule's rate must stay within α plus a binomial allowance: at most the one-sided 99 % upper limit of the
//! count of a rule whose true rate is exactly α (11 of 100 trials, 31 of 400), so a rule at its level fails with
//! probability at most 1 % per row. The old rule's count is printed beside it, not checked: with strongly
//! correlated steps it exceeds that limit (47 of 400 at M = 10, ρ = 1).

use ekfslam_eval::verdict::{StudyDesign, Verdict};

use crate::synthetic::{Nees, old_verdict};

const CONFIDENCE: f64 = 0.95;

/// The largest count c with P(Binomial(n, p) > c) > 1 %, plus one: the one-sided 99 % upper limit.
fn allowance(n: usize, p: f64) -> usize {
    let mut pmf = (1.0 - p).powi(n as i32);
    let mut cdf = pmf;
    let mut c = 0;
    while 1.0 - cdf > 0.01 {
        pmf *= (n - c) as f64 / (c + 1) as f64 * p / (1.0 - p);
        cdf += pmf;
        c += 1;
    }
    c
}

/// False alarms of the new and the old rule, and inconclusive verdicts of the new, over `trials` studies.
struct Row {
    new: usize,
    old: usize,
    inconclusive: usize,
}

fn sweep_row(
    runs: usize,
    steps: u64,
    dof: usize,
    growth: Option<u64>,
    rho: f64,
    trials: usize,
) -> Row {
    let design = StudyDesign::new(runs, steps, CONFIDENCE, 1).unwrap();
    let mut row = Row {
        new: 0,
        old: 0,
        inconclusive: 0,
    };
    for trial in 0..trials {
        // Independent seed sets for every row and trial (trial < 10⁵, ρ·1000 ≤ 1000, dof < 1000).
        let seed = runs as u64 * 1_000_000_000_000
            + dof as u64 * 1_000_000_000
            + (rho * 1000.0).round() as u64 * 100_000
            + trial as u64;
        let samples = Nees {
            dof,
            rho,
            seed,
            growth,
        }
        .study(&design, |_, _| 1.0);
        let j = design.judge(&samples, false).unwrap();
        match j.verdict {
            Verdict::Optimistic | Verdict::Pessimistic => row.new += 1,
            Verdict::Inconclusive => row.inconclusive += 1,
            Verdict::Consistent => {}
            other => panic!("{other:?}: {}", j.reason),
        }
        if matches!(
            old_verdict(&design, &samples),
            Verdict::Optimistic | Verdict::Pessimistic
        ) {
            row.old += 1;
        }
    }
    row
}

/// Runs every row, prints the table, and checks each rate.
fn sweep(runs: &[usize], steps: u64, rhos: &[f64], trials: usize) {
    let limit = allowance(trials, 1.0 - CONFIDENCE);
    println!(
        "M, K, d, rho: new rule false alarms / old rule false alarms / new inconclusive, of {trials}"
    );
    let mut failures = Vec::new();
    for &m in runs {
        // Fixed dof as a pose or position NEES has, and a map NEES's, growing from 2 to 10 over the first
        // fifth of the steps.
        for (dof, growth) in [(2, None), (3, None), (6, None), (10, Some(steps / 20))] {
            for &rho in rhos {
                let row = sweep_row(m, steps, dof, growth, rho, trials);
                let d = if growth.is_some() {
                    "2→10".to_string()
                } else {
                    dof.to_string()
                };
                let line = format!(
                    "M = {m}, K = {steps}, d = {d}, rho = {rho}: {} / {} / {}",
                    row.new, row.old, row.inconclusive
                );
                println!("{line}");
                if row.new > limit {
                    failures.push(line);
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "above {limit} of {trials}: {failures:#?}"
    );
}

#[test]
fn the_binomial_allowance_is_the_one_sided_99_percent_limit() {
    assert_eq!(allowance(100, 0.05), 11);
    assert_eq!(allowance(400, 0.05), 31);
}

#[test]
fn a_consistent_filter_is_called_inconsistent_at_most_at_the_stated_level() {
    sweep(&[50, 200], 200, &[0.0, 0.9, 0.99], 100);
}

#[test]
#[ignore = "the full false-alarm sweep, 5 minutes: EKFSLAM_FULL_TESTS=1 cargo test -p ekfslam-eval -- --ignored"]
fn a_consistent_filter_is_called_inconsistent_at_most_at_the_stated_level_full_sweep() {
    sweep(&[10, 50, 200], 2500, &[0.0, 0.9, 0.99, 1.0], 400);
}
