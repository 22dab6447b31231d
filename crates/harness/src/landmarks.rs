//! Scores of a map and a trajectory that may live in another frame than the truth (a replay starts its map in the
//! frame of its first pose), the per-landmark report (`landmarks.csv`), and the label check — the harness gathers
//! the numbers; the computations are `ekfslam-eval`'s.

use std::collections::BTreeMap;

use ekfslam_eval::{align, ate, labels};
use serde::Serialize;

/// The label check's robust-alignment floor (m): residuals below it are never left out of the fit.
const LABEL_FLOOR_M: f64 = 0.05;

/// One mapped landmark (a row of `landmarks.csv`; the first eight column names are the report crate's).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LandmarkRow {
    pub id: u64,
    pub true_x: Option<f64>,
    pub true_y: Option<f64>,
    pub est_x: f64,
    pub est_y: f64,
    pub cov_xx: f64,
    pub cov_xy: f64,
    pub cov_yy: f64,
    /// Distance from the estimate to the surveyed position, as estimated (no alignment).
    pub error_m: Option<f64>,
    /// (m − m_true)ᵀ Σ⁻¹ (m − m_true), 2 dof; absent where Σ is not positive definite or there is no truth.
    pub nees: Option<f64>,
    /// Re-observations used to correct the state (the first sighting only initialises).
    pub observations: usize,
    /// Mean and median NIS of those re-observations, per observation (2 dof: 2 expected when consistent).
    pub mean_nis_per_observation: Option<f64>,
    pub median_nis_per_observation: Option<f64>,
}

/// The map and trajectory scored in any frame, and the label check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameScores {
    /// Landmark RMSE after the least-squares SE(2) alignment of the map onto the survey (no scale), and the
    /// rotation (degrees) and translation it needed.
    pub landmark_rmse_aligned_m: Option<f64>,
    pub landmark_alignment_rotation_deg: Option<f64>,
    pub landmark_alignment_translation_m: Option<[f64; 2]>,
    /// Absolute trajectory error (position RMSE), as estimated and after aligning the trajectory onto the truth.
    pub ate_m: Option<f64>,
    pub ate_aligned_m: Option<f64>,
    pub ate_alignment_rotation_deg: Option<f64>,
    pub label_check: Option<LabelReport>,
}

/// The label check's findings. `as_labelled` scores every landmark with a surveyed id; `suspects_set_aside` the
/// same without the suspects.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LabelReport {
    pub suspects: Vec<SuspectLabel>,
    pub as_labelled: MapScoreReport,
    pub suspects_set_aside: MapScoreReport,
    /// Landmarks the robust alignment left out of its fit (not necessarily suspects).
    pub fit_outliers: Vec<u64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SuspectLabel {
    pub id: u64,
    pub nearest_surveyed: u64,
    pub d_nearest_m: f64,
    pub d_labelled_m: f64,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapScoreReport {
    pub landmarks: usize,
    pub absolute_rmse_m: f64,
    pub aligned_rmse_m: Option<f64>,
}

impl From<&labels::MapScore> for MapScoreReport {
    fn from(s: &labels::MapScore) -> Self {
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
            as_labelled: (&c.as_labelled).into(),
            suspects_set_aside: (&c.suspects_set_aside).into(),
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
