//! The run's summary for a person: the table `ekfslam run` prints, and its per-landmark table.

use super::summary::{Summary, TimingReport};

/// The human-readable summary table.
pub fn format_summary(s: &Summary, t: &TimingReport) -> String {
    let f = |v: Option<f64>, unit: &str| v.map_or("—".to_string(), |v| format!("{v:.4}{unit}"));
    let t_ = &s.totals;
    let mut out = String::new();
    let mut line = |k: &str, v: String| out.push_str(&format!("  {k:<28} {v}\n"));
    line(
        "scenario",
        format!("{} (seed {}, {})", s.scenario, s.seed, s.source),
    );
    line("steps", t_.steps.to_string());
    line("pose RMSE", f(t_.pose_rmse_m, " m"));
    line("heading RMSE", f(t_.heading_rmse_rad, " rad"));
    line(
        "landmark MAE (x, y)",
        t_.landmark_mae_m
            .map_or("—".into(), |[x, y]| format!("({x:.4}, {y:.4}) m")),
    );
    line("landmark RMSE", f(t_.landmark_rmse_m, " m"));
    let fr = &t_.frame;
    line(
        "landmark RMSE, SE(2)-aligned",
        match (
            fr.landmark_rmse_aligned_m,
            fr.landmark_alignment_rotation_deg,
        ) {
            (Some(r), Some(a)) => format!("{r:.4} m (rotation {a:.2}°)"),
            _ => "—".into(),
        },
    );
    line("ATE", f(fr.ate_m, " m"));
    line("ATE, SE(2)-aligned", f(fr.ate_aligned_m, " m"));
    line("landmarks mapped", t_.landmarks_mapped.to_string());
    line("final pose NEES (3 dof)", f(t_.final_pose_nees, ""));
    line(
        "pose NEES (3 dof)",
        format!(
            "mean {}, median {}",
            f(t_.mean_pose_nees, ""),
            f(t_.median_pose_nees, "")
        ),
    );
    line(
        "NIS per observation (2 dof)",
        format!(
            "mean {}, median {}",
            f(t_.mean_nis_per_observation, ""),
            f(t_.median_nis_per_observation, "")
        ),
    );
    line("observations used", t_.observations_used.to_string());
    line(
        "observations rejected",
        t_.observations_rejected.to_string(),
    );
    line("steps with a bump", t_.bumps.to_string());
    if let Some(a) = &t_.association {
        line(
            "association",
            format!(
                "{}: {} correct, {} wrong ({} per 1000 obs.), {} missed re-obs.",
                a.method,
                a.pairings_correct,
                a.pairings_wrong,
                a.wrong_per_1000.map_or("—".into(), |w| format!("{w:.2}")),
                a.missed_reobservations
            ),
        );
        line(
            "clutter / map faults",
            format!(
                "{} clutter accepted ({} paired), {} adopted, {} spurious ({} confirmed in the run), {} duplicate",
                a.clutter_accepted,
                a.clutter_paired,
                a.clutter_slots_adopted,
                a.spurious_landmarks,
                a.spurious_confirmed,
                a.duplicate_landmarks
            ),
        );
        line(
            "GOSPA (c, p)",
            match (a.gospa, a.gospa_localisation, a.gospa_missed, a.gospa_false) {
                (Some(g), Some(l), Some(m), Some(fa)) => format!(
                    "{g:.4} (c {} m, p {}; loc {l:.4} + missed {m:.4} + false {fa:.4})",
                    a.gospa_cutoff, a.gospa_order
                ),
                _ => "—".into(),
            },
        );
        if a.jcbb_nodes_max > 0 {
            line(
                "JCBB nodes",
                format!(
                    "at most {} per scan; budget ran out in {} scan(s)",
                    a.jcbb_nodes_max, a.jcbb_budget_exhausted_scans
                ),
            );
        }
    }
    if let Some(u) = t.update_s_per_scan {
        line("filter update per scan", format!("{:.3} ms", 1e3 * u));
    }
    if t_.map_nees_failures + t_.nis_failures > 0 {
        line(
            "failed factorisations",
            format!(
                "map NEES at {} steps, NIS at {} steps (left out)",
                t_.map_nees_failures, t_.nis_failures
            ),
        );
    }
    if let Some(c) = &fr.label_check {
        line(
            "label check",
            format!("{} suspect label(s)", c.suspects.len()),
        );
        for s in &c.suspects {
            out.push_str(&format!("    {}\n", s.message));
        }
        let score = |s: &crate::landmarks::MapScoreReport| {
            format!(
                "{} landmarks: {:.4} m absolute, {} aligned",
                s.landmarks,
                s.absolute_rmse_m,
                s.aligned_rmse_m.map_or("—".into(), |a| format!("{a:.4} m"))
            )
        };
        out.push_str(&format!(
            "  {:<28} {}\n",
            "map as labelled",
            score(&c.as_labelled)
        ));
        out.push_str(&format!(
            "  {:<28} {}\n",
            "map, suspects set aside",
            score(&c.suspects_set_aside)
        ));
    }
    let mut line = |k: &str, v: String| out.push_str(&format!("  {k:<28} {v}\n"));
    if !s.dataset_notes.is_empty() {
        line(
            "data-set notes",
            format!("{} (listed in summary.json)", s.dataset_notes.len()),
        );
    }
    for w in &s.warnings {
        line("warning", w.clone());
    }
    let per_step = if t.recording_enabled {
        format!(
            "{:.1} µs ({:.1} µs with recording)",
            t.step_s_without_recording * 1e6,
            t.step_s_with_recording * 1e6
        )
    } else {
        format!("{:.1} µs (not recorded)", t.step_s_without_recording * 1e6)
    };
    line("time per step", per_step);
    out
}

/// The per-landmark table (the rows of `landmarks.csv`), for stdout.
pub fn format_landmarks(s: &Summary) -> String {
    let o = |v: Option<f64>, p: usize| v.map_or("—".to_string(), |v| format!("{v:.p$}"));
    let mut out = format!(
        "  {:>5} {:>17} {:>17} {:>8} {:>8} {:>8} {:>5} {:>7}\n",
        "id", "surveyed", "estimate", "σx,σy", "error", "NEES", "obs", "NIS"
    );
    for r in &s.totals.landmark_report {
        let surveyed = match (r.true_x, r.true_y) {
            (Some(x), Some(y)) => format!("({x:.3}, {y:.3})"),
            _ => "—".into(),
        };
        out.push_str(&format!(
            "  {:>5} {:>17} {:>17} {:>8} {:>8} {:>8} {:>5} {:>7}\n",
            r.id,
            surveyed,
            format!("({:.3}, {:.3})", r.est_x, r.est_y),
            format!(
                "{:.3},{:.3}",
                r.cov_xx.max(0.0).sqrt(),
                r.cov_yy.max(0.0).sqrt()
            ),
            o(r.error_m, 3),
            o(r.nees, 2),
            r.observations,
            o(r.mean_nis_per_observation, 2)
        ));
    }
    out
}
