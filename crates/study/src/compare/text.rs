//! The comparison table for the terminal.

use super::summary::{CompareSummary, CompareTiming};

/// The comparison table for the terminal.
pub fn format_summary(s: &CompareSummary, t: &CompareTiming) -> String {
    let f = |v: Option<f64>, p: usize| v.map_or("—".to_string(), |v| format!("{v:.p$}"));
    let pct = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{:.1} %", 100.0 * v));
    let mut out = format!(
        "compare: {} ({}) — {} run{} per filter, base seed {}\n  controller: {}\n  pose NEES bounds (3 dof, M = {}, {:.0} %): [{:.3}, {:.3}]\n\n",
        s.scenario,
        s.source,
        s.runs,
        if s.runs == 1 { "" } else { "s" },
        s.base_seed,
        s.controller,
        s.runs,
        100.0 * s.confidence,
        s.rows.first().map_or(f64::NAN, |r| r.pose_bounds_lo),
        s.rows.first().map_or(f64::NAN, |r| r.pose_bounds_hi),
    );
    out.push_str(&format!(
        "  {:<6} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>8} {:>8} {:>9}  {}\n",
        "filter",
        "ANEES",
        "median",
        "inside",
        "above@",
        "map/dof",
        "NIS/dof",
        "pos RMSE",
        "hdg RMSE",
        "lm RMSE",
        "aligned",
        "rot °",
        "ms/step",
        "verdict"
    ));
    for r in &s.rows {
        let ms = t
            .filters
            .iter()
            .find(|ft| ft.filter == r.filter)
            .and_then(|ft| ft.seconds_per_step)
            .map(|v| 1e3 * v);
        out.push_str(&format!(
            "  {:<6} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>8} {:>8} {:>9}  {}{}\n",
            r.filter,
            f(r.pose_anees, 3),
            f(r.pose_anees_median_run, 3),
            pct(r.pose_fraction_in_bounds),
            r.pose_above_bounds_from_step
                .map_or("—".to_string(), |k| k.to_string()),
            f(r.map_nees_per_dof, 3),
            f(r.nis_per_dof, 3),
            f(r.position_rmse_m, 4),
            f(r.heading_rmse_rad, 4),
            f(r.landmark_rmse_m, 4),
            f(r.landmark_rmse_aligned_m, 4),
            f(r.map_rotation_deg, 3),
            f(ms, 3),
            r.verdict,
            if r.runs_with_bumps > 0 {
                format!(" ({} runs bumped)", r.runs_with_bumps)
            } else {
                String::new()
            },
        ));
    }
    out.push_str(
        "\n  ANEES: time average of the M-run average pose NEES (3 when consistent); median: the median run's time\n  \
         average; inside: share of steps with the average inside the bounds; above@: step from which it stays above\n  \
         them to the end; lm RMSE / aligned / rot: final map against the truth, as estimated and after the SE(2)\n  \
         alignment (mean over runs), and that alignment's rotation; ms/step: compute time per step (runs share the\n  \
         cores).\n",
    );
    out
}
