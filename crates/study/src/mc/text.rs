//! The study's summary for a person.

use super::summary::{McSummary, McTiming};

/// Diverged runs printed per statistic (all of them are in `mc_summary.json`).
const DIVERGED_RUNS_PRINTED: usize = 5;

/// The human-readable summary of a study.
pub fn format_summary(s: &McSummary, t: &McTiming) -> String {
    let f = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
    let level = s.statistics.first().map_or(0.0, |st| st.level);
    let mut out = format!(
        "Monte-Carlo: {} — {} runs, {:.0} % bounds, base seed {}\n\n  {:<15} {:>10} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8}  {}\n",
        s.scenario,
        s.runs,
        100.0 * s.confidence,
        s.base_seed,
        "statistic",
        "ANEES",
        "run avg",
        "± s.e.",
        "p",
        "inside",
        "above",
        "below",
        "verdict"
    );
    let pct = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{:.1} %", 100.0 * v));
    let p = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
    for st in &s.statistics {
        out.push_str(&format!(
            "  {:<15} {:>10} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8}  {}{}\n",
            st.statistic.name(),
            f(st.anees),
            f(st.run_average_per_dof),
            f(st.std_error),
            p(st.p_value),
            pct(st.fraction_in_bounds),
            pct(st.fraction_above),
            pct(st.fraction_below),
            st.verdict.name(),
            st.stays_above_from_step.map_or(String::new(), |k| format!(
                " (above the bound from step {k} on)"
            )),
        ));
    }
    // Each statistic's verdict in one line, with the runs that diverged (their seeds repeat them).
    out.push('\n');
    for st in &s.statistics {
        out.push_str(&format!("  {:<15} {}\n", st.statistic.name(), st.reason));
        let runs = &st.divergence.runs;
        for r in runs.iter().take(DIVERGED_RUNS_PRINTED) {
            out.push_str(&format!(
                "  {:<15}   run {} diverged from step {} (`ekfslam run {} --seed {}` repeats it)\n",
                "", r.run, r.from_step, s.scenario, r.seed
            ));
        }
        if runs.len() > DIVERGED_RUNS_PRINTED {
            out.push_str(&format!(
                "  {:<15}   and {} more (mc_summary.json lists every one with its seed)\n",
                "",
                runs.len() - DIVERGED_RUNS_PRINTED
            ));
        }
    }
    out.push_str(&format!(
        "\n  run avg: mean over runs of each run's time average per dof (1 when consistent); each statistic tested at level {:.4}\n  pose NEES bounds (3 dof, M = {}): [{:.3}, {:.3}]\n  per-step median and 5–95 % over runs: {}\n  position RMSE {} m, heading RMSE {} rad, landmark MAE {}\n  runs with bumps: {}{}\n  {:.2} runs/s on {} threads\n\n  verdict: {} — {}\n  (the rule: `ekfslam mc --help`, and `rule` in mc_summary.json)\n",
        level,
        s.runs,
        s.bounds[0],
        s.bounds[1],
        match s.quantile_relative_accuracy {
            Some(a) => format!("sketched (relative accuracy {a})"),
            None => "exact".to_string(),
        },
        f(s.position_rmse_m),
        f(s.heading_rmse_rad),
        s.landmark_mae_m.map_or("—".into(), |[x, y]| format!("({x:.4}, {y:.4}) m")),
        s.runs_with_bumps,
        if s.bumped_seeds.is_empty() { String::new() } else { format!(" (seeds {:?})", s.bumped_seeds) },
        t.runs_per_second,
        t.threads,
        s.verdict.name(),
        s.reason,
    ));
    if let Some(a) = &s.association {
        let g = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.4}"));
        out.push_str(&format!(
            "\n  association ({}): {} correct, {} wrong ({} per 1000 obs.), {} missed re-obs.; runs without a wrong pairing: {}/{}\n  clutter accepted {} ({} paired, {} adopted); spurious landmarks {} (confirmed in the run: {}; runs without: {:.1} %); duplicates {}\n  final GOSPA (mean; c {} m, p {}): {} = loc {} + missed {} + false {} (p-th powers)\n  ANEES pose: {} all runs, {} without wrong pairings; map per dof: {} / {}\n  JCBB: at most {} nodes per scan, budget ran out in {} scan(s)\n",
            a.method,
            a.pairings_correct,
            a.pairings_wrong,
            g(a.wrong_per_1000),
            a.missed_reobservations,
            a.runs_without_wrong_pairing,
            s.runs,
            a.clutter_accepted,
            a.clutter_paired,
            a.clutter_slots_adopted,
            a.spurious_landmarks,
            a.spurious_confirmed,
            100.0 * a.fraction_runs_without_spurious,
            a.duplicate_landmarks,
            a.gospa_cutoff.map_or("—".into(), |c| c.to_string()),
            a.gospa_order.map_or("—".into(), |c| c.to_string()),
            g(a.mean_gospa),
            g(a.mean_gospa_localisation),
            g(a.mean_gospa_missed),
            g(a.mean_gospa_false),
            g(a.anees_pose_all_runs),
            g(a.anees_pose_without_wrong_pairings),
            g(a.anees_landmarks_all_runs),
            g(a.anees_landmarks_without_wrong_pairings),
            a.jcbb_nodes_max,
            a.jcbb_budget_exhausted_scans,
        ));
    }
    if let Some(u) = t.update_s_per_scan {
        out.push_str(&format!(
            "  filter update per scan: {:.3} ms (mean over runs)\n",
            1e3 * u
        ));
    }
    out
}
