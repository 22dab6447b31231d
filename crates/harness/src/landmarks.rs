//! Scores of a map and a trajectory that may live in another frame than the truth (a replay starts its map in the
//! frame of its first pose), the per-landmark report (`landmarks.csv`), and the label check — the harness gathers
//! the numbers; the computations are `ekfslam-eval`'s.

use std::collections::BTreeMap;

use ekfslam_eval::{align, ate, labels};
pub use ekfslam_results::run::{
    FrameScores, LabelReport, LandmarkRow, MapScoreReport, SuspectLabel,
};

/// The label check's robust-alignment floor (m): residuals below it are never left out of the fit.
const LABEL_FLOOR_M: f64 = 0.05;

/// A map score as `summary.json` reports it.
fn map_score_report(s: &labels::MapScore) -> MapScoreReport {
    {
        MapScoreReport {
            landmarks: s.ids.len(),
            absolute_rmse_m: s.absolute_rmse,
            aligned_rmse_m: s.aligned.as_ref().map(|a| a.rmse_after),
        }
    }
}

/// Scores a map `(id, estimate)` against `truth`, and a trajectory (paired estimate/true poses).
pub fn frame_scores(
    map: &[(u64, [f64; 2])],
    truth: &BTreeMap<u64, [f64; 2]>,
    est_poses: &[[f64; 3]],
    true_poses: &[[f64; 3]],
) -> FrameScores {
    let (src, dst): (Vec<[f64; 2]>, Vec<[f64; 2]>) = map
        .iter()
        .filter_map(|(id, e)| truth.get(id).map(|t| (*e, *t)))
        .unzip();
    // Fewer than two landmarks, or coincident ones, have no alignment: the values are absent.
    let aligned = align::align(&src, &dst).ok();
    let traj = ate::ate(est_poses, true_poses).ok();
    let survey: Vec<(u64, [f64; 2])> = truth.iter().map(|(i, p)| (*i, *p)).collect();
    let label_check = labels::check_labels(map, &survey, labels::LabelCheckConfig::with_floor(LABEL_FLOOR_M))
        .ok()
        .map(|c| LabelReport {
            suspects: c
                .suspects
                .iter()
                .map(|s| SuspectLabel {
                    id: s.id,
                    nearest_surveyed: s.nearest_surveyed,
                    d_nearest_m: s.d_nearest,
                    d_labelled_m: s.d_labelled,
                    message: format!(
                        "landmark {}: estimate lies {:.2} m from surveyed {}, {:.2} m from its labelled position: \
                         label suspect",
                        s.id, s.d_nearest, s.nearest_surveyed, s.d_labelled
                    ),
                })
                .collect(),
            as_labelled: map_score_report(&c.as_labelled),
            suspects_set_aside: map_score_report(&c.suspects_set_aside),
            fit_outliers: c.fit_outliers,
        });
    FrameScores {
        landmark_rmse_aligned_m: aligned.as_ref().map(|a| a.rmse_after),
        landmark_alignment_rotation_deg: aligned
            .as_ref()
            .map(|a| a.transform.rotation.to_degrees()),
        landmark_alignment_translation_m: aligned.as_ref().map(|a| a.transform.translation),
        ate_m: traj.as_ref().map(|t| t.raw.position_rmse),
        ate_aligned_m: traj.as_ref().map(|t| t.aligned.position_rmse),
        ate_alignment_rotation_deg: traj.as_ref().map(|t| t.alignment.rotation.to_degrees()),
        label_check,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotate(p: [f64; 2], a: f64, t: [f64; 2]) -> [f64; 2] {
        let (s, c) = a.sin_cos();
        [c * p[0] - s * p[1] + t[0], s * p[0] + c * p[1] + t[1]]
    }

    #[test]
    fn a_rigidly_moved_map_scores_zero_aligned_and_its_rotation_is_reported() {
        let truth: BTreeMap<u64, [f64; 2]> = [
            (1, [0.0, 0.0]),
            (2, [3.0, 0.0]),
            (3, [0.0, 4.0]),
            (4, [2.0, 5.0]),
        ]
        .into();
        let map: Vec<(u64, [f64; 2])> = truth
            .iter()
            .map(|(i, p)| (*i, rotate(*p, 0.1, [0.5, -0.2])))
            .collect();
        let s = frame_scores(&map, &truth, &[], &[]);
        assert!(s.landmark_rmse_aligned_m.unwrap() < 1e-12, "{s:?}");
        assert!(
            (s.landmark_alignment_rotation_deg.unwrap() + 0.1f64.to_degrees()).abs() < 1e-9,
            "{s:?}"
        );
        let check = s.label_check.unwrap();
        assert!(check.suspects.is_empty(), "{check:?}");
        assert_eq!(s.ate_m, None, "no trajectory, no ATE");
    }

    #[test]
    fn two_swapped_labels_are_the_suspects_and_setting_them_aside_helps() {
        let truth: BTreeMap<u64, [f64; 2]> = (0..8u64)
            .map(|i| {
                (
                    i,
                    [f64::from(i as u32 % 4) * 3.0, f64::from(i as u32 / 4) * 4.0],
                )
            })
            .collect();
        let mut map: Vec<(u64, [f64; 2])> = truth
            .iter()
            .map(|(i, p)| (*i, [p[0] + 0.01, p[1]]))
            .collect();
        let (a, b) = (map[2].1, map[5].1);
        map[2].1 = b;
        map[5].1 = a;
        let check = frame_scores(&map, &truth, &[], &[]).label_check.unwrap();
        let ids: Vec<u64> = check.suspects.iter().map(|s| s.id).collect();
        assert_eq!(ids, vec![2, 5], "{check:?}");
        assert!(
            check.suspects[0].message.contains("from surveyed 5"),
            "{check:?}"
        );
        assert!(check.suspects_set_aside.absolute_rmse_m < 0.02, "{check:?}");
        assert!(check.as_labelled.absolute_rmse_m > 1.0, "{check:?}");
    }
}
