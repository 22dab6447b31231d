//! Metrics of a run: per step (errors, NEES, NIS, counts) and at the end (RMSE, the course report's landmark mean
//! absolute error per axis, final NEES, mean NIS). Everything here is a pure function of the run, so two runs with
//! the same seed give identical numbers.

use std::collections::BTreeMap;

use ekfslam_ekf as ekf;
use nalgebra::{Matrix2, Vector2, Vector3};
use serde::Serialize;

/// Root mean square; `None` for no values.
pub fn rms(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values
        .into_iter()
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// Arithmetic mean; `None` for no values.
pub fn mean(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values
        .into_iter()
        .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Median (the mean of the two middle values for an even count); `None` for no values.
pub fn median(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.into_iter().collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    (n > 0).then(|| {
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    })
}

/// Writes a time rounded to nanoseconds, so that `k · dt` prints as `62.3`, not `62.300000000000004`.
pub fn serialize_time<S: serde::Serializer>(t: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(round_time(*t))
}

/// A time rounded to nanoseconds (what `steps.csv` and the TUM files show).
pub fn round_time(t: f64) -> f64 {
    if t.is_finite() && t.abs() < 1e9 {
        (t * 1e9).round() / 1e9
    } else {
        // Beyond 1e9 s (absolute data-set times) a double has no nanoseconds left to round.
        t
    }
}

/// One row of `steps.csv`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StepRow {
    pub step: u64,
    /// Seconds since the start (data sets: their own clock), rounded to nanoseconds when written.
    #[serde(serialize_with = "serialize_time")]
    pub time: f64,
    pub true_x: Option<f64>,
    pub true_y: Option<f64>,
    pub true_theta: Option<f64>,
    pub est_x: f64,
    pub est_y: f64,
    pub est_theta: f64,
    pub sigma_x: f64,
    pub sigma_y: f64,
    pub sigma_theta: f64,
    pub position_error: Option<f64>,
    pub heading_error: Option<f64>,
    /// Pose NEES (3 dof).
    pub pose_nees: Option<f64>,
    /// Position-only NEES (2 dof).
    pub position_nees: Option<f64>,
    /// Joint NEES of all mapped landmarks (2L dof, from the full map block: landmark errors are correlated).
    pub map_nees: Option<f64>,
    pub map_dof: usize,
    /// Stacked NIS of this step's re-observations (2k dof).
    pub nis: Option<f64>,
    pub nis_dof: usize,
    pub landmarks_mapped: usize,
    pub updated: usize,
    pub initialised: usize,
    pub rejected: usize,
    pub bumped: bool,
    /// The controller gave up an unreachable waypoint in this step.
    pub gave_up: bool,
}

impl StepRow {
    /// The true pose `[x, y, θ]`, when known.
    pub fn true_pose(&self) -> Option<[f64; 3]> {
        Some([self.true_x?, self.true_y?, self.true_theta?])
    }

    /// The estimated pose `[x, y, θ]`.
    pub fn est_pose(&self) -> [f64; 3] {
        [self.est_x, self.est_y, self.est_theta]
    }
}

/// What happened to the robot in a step, besides its motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Flags {
    pub bumped: bool,
    pub gave_up: bool,
}

/// Final numbers of a run (`summary.json`, without the identification fields the caller adds).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Totals {
    pub steps: u64,
    pub pose_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
    /// Mean absolute error per axis of the mapped landmarks against the truth (the course report's metric).
    pub landmark_mae_m: Option<[f64; 2]>,
    /// Root mean square Euclidean error of the mapped landmarks.
    pub landmark_rmse_m: Option<f64>,
    pub landmarks_mapped: usize,
    pub final_pose: [f64; 3],
    pub final_pose_nees: Option<f64>,
    /// Mean and median over steps of the pose NEES (3 dof: 3 expected when consistent).
    pub mean_pose_nees: Option<f64>,
    pub median_pose_nees: Option<f64>,
    /// Mean and median NIS of single re-observations, per observation (2 dof each: 2 expected when consistent).
    pub mean_nis_per_observation: Option<f64>,
    pub median_nis_per_observation: Option<f64>,
    pub observations_used: usize,
    pub landmarks_initialised: usize,
    pub observations_rejected: usize,
    pub bumps: usize,
    /// Waypoints the controller gave up because the robot could not reach them in time.
    pub waypoints_given_up: usize,
    /// Steps whose joint map NEES was due but could not be computed (the map block not positive definite): such a
    /// value is left out, never made up, and counted here (Monte-Carlo calls the statistic degenerate).
    pub map_nees_failures: usize,
    /// Steps with re-observations whose stacked NIS could not be computed, counted likewise.
    pub nis_failures: usize,
    /// Final estimate of every mapped landmark: id, x, y, and its error when the truth is known.
    pub landmarks: Vec<LandmarkResult>,
    /// Scores in any frame (aligned map RMSE, ATE) and the label check.
    #[serde(flatten)]
    pub frame: crate::landmarks::FrameScores,
    /// The per-landmark report (also `landmarks.csv`).
    pub landmark_report: Vec<crate::landmarks::LandmarkRow>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LandmarkResult {
    pub id: u64,
    pub x: f64,
    pub y: f64,
    pub error_m: Option<f64>,
}

/// A finished run's metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct RunMetrics {
    /// One row per step, the prior (step 0) first.
    pub rows: Vec<StepRow>,
    pub totals: Totals,
    /// The truth the metrics were computed against.
    pub truth: BTreeMap<u64, [f64; 2]>,
}

/// Accumulates a run's metrics; [`Metrics::finish`] turns them into [`RunMetrics`].
pub struct Metrics {
    truth: BTreeMap<u64, [f64; 2]>,
    rows: Vec<StepRow>,
    /// NIS of every re-observation used, in order.
    nis_values: Vec<f64>,
    /// Compute the joint map NEES at steps that are multiples of this (0: never).
    map_nees_every: u64,
    /// Per landmark: re-observations used and their NIS values.
    per_landmark: BTreeMap<u64, (usize, Vec<f64>)>,
}

impl Metrics {
    pub fn new(truth: BTreeMap<u64, [f64; 2]>, map_nees_every: u64) -> Self {
        Self {
            truth,
            map_nees_every,
            rows: Vec::new(),
            nis_values: Vec::new(),
            per_landmark: BTreeMap::new(),
        }
    }

    /// Records the state after step `k` (k = 0: the prior) and returns its row.
    pub fn record(
        &mut self,
        k: u64,
        time: f64,
        filter: &dyn ekf::SlamFilter,
        true_pose: Option<[f64; 3]>,
        report: Option<&ekf::UpdateReport>,
        flags: &Flags,
    ) -> Result<StepRow, ekf::FilterError> {
        let est = filter.pose();
        let cov = filter.pose_cov();
        let (mut pose_nees, mut position_nees, mut position_error, mut heading_error) =
            (None, None, None, None);
        if let Some(t) = true_pose {
            let tv = Vector3::from(t);
            position_error = Some(((est[0] - t[0]).powi(2) + (est[1] - t[1]).powi(2)).sqrt());
            heading_error = Some(ekf::wrap_angle(est[2] - t[2]));
            // A covariance that is not positive definite (zero at the start, where the start defines the frame, or
            // a heading known exactly) has no NEES: the value is left out, never made up.
            pose_nees = ekf::nees::pose_nees(&est, &cov, &tv).ok();
            let cov_xy: Matrix2<f64> = cov.fixed_view::<2, 2>(0, 0).into();
            position_nees = ekf::nees::position_nees(&est.xy(), &cov_xy, &tv.xy()).ok();
        }
        let due = self.map_nees_every > 0 && k.is_multiple_of(self.map_nees_every);
        let (map_nees, map_dof) = if due {
            self.map_nees(filter)
        } else {
            (None, 0)
        };
        let (mut nis, mut nis_dof, mut updated, mut initialised, mut rejected) = (None, 0, 0, 0, 0);
        if let Some(r) = report {
            nis = r.stacked_nis;
            nis_dof = r.stacked_dof;
            initialised = r.initialised;
            rejected = r.rejected;
            for o in &r.observations {
                if o.outcome == ekf::Outcome::Updated {
                    updated += 1;
                    if let Some(id) = o.id {
                        let e = self.per_landmark.entry(id).or_default();
                        e.0 += 1;
                        e.1.extend(o.nis);
                    }
                    self.nis_values.extend(o.nis);
                }
            }
        }
        let row = StepRow {
            step: k,
            time,
            true_x: true_pose.map(|t| t[0]),
            true_y: true_pose.map(|t| t[1]),
            true_theta: true_pose.map(|t| t[2]),
            est_x: est[0],
            est_y: est[1],
            est_theta: est[2],
            sigma_x: cov[(0, 0)].max(0.0).sqrt(),
            sigma_y: cov[(1, 1)].max(0.0).sqrt(),
            sigma_theta: cov[(2, 2)].max(0.0).sqrt(),
            position_error,
            heading_error,
            pose_nees,
            position_nees,
            map_nees,
            map_dof,
            nis,
            nis_dof,
            landmarks_mapped: filter.landmark_ids().len(),
            updated,
            initialised,
            rejected,
            bumped: flags.bumped,
            gave_up: flags.gave_up,
        };
        self.rows.push(row.clone());
        Ok(row)
    }

    /// Joint map NEES over the mapped landmarks (2L dof), when the truth of every one is known.
    fn map_nees(&self, filter: &dyn ekf::SlamFilter) -> (Option<f64>, usize) {
        let ids = filter.landmark_ids();
        let truth: Option<Vec<Vector2<f64>>> = ids
            .iter()
            .map(|id| self.truth.get(id).map(|p| Vector2::new(p[0], p[1])))
            .collect();
        match truth {
            Some(truth) if !truth.is_empty() => (
                ekf::nees::map_nees(filter.mean(), filter.cov(), &truth).ok(),
                2 * ids.len(),
            ),
            _ => (None, 0),
        }
    }

    /// Computes the end-of-run numbers from the final state.
    pub fn finish(self, filter: &dyn ekf::SlamFilter) -> RunMetrics {
        let rows = &self.rows[1.min(self.rows.len())..];
        let mut landmarks = Vec::new();
        let mut report = Vec::new();
        let (mut abs, mut sq) = ([Vec::new(), Vec::new()], Vec::new());
        for &id in filter.landmark_ids() {
            let Some((m, c)) = filter.landmark(id) else {
                continue;
            };
            let truth = self.truth.get(&id);
            let (used, nis) = self
                .per_landmark
                .get(&id)
                .map_or((0, &[][..]), |(u, v)| (*u, &v[..]));
            report.push(crate::landmarks::LandmarkRow {
                id,
                true_x: truth.map(|t| t[0]),
                true_y: truth.map(|t| t[1]),
                est_x: m[0],
                est_y: m[1],
                cov_xx: c[(0, 0)],
                cov_xy: c[(0, 1)],
                cov_yy: c[(1, 1)],
                error_m: truth.map(|t| (m[0] - t[0]).hypot(m[1] - t[1])),
                nees: truth.and_then(|t| {
                    let e = m - Vector2::new(t[0], t[1]);
                    c.cholesky().map(|ch| e.dot(&ch.solve(&e)))
                }),
                observations: used,
                mean_nis_per_observation: mean(nis.iter().copied()),
                median_nis_per_observation: median(nis.iter().copied()),
            });
            let error_m = truth.map(|t| {
                abs[0].push((m[0] - t[0]).abs());
                abs[1].push((m[1] - t[1]).abs());
                let e2 = (m[0] - t[0]).powi(2) + (m[1] - t[1]).powi(2);
                sq.push(e2.sqrt());
                e2.sqrt()
            });
            landmarks.push(LandmarkResult {
                id,
                x: m[0],
                y: m[1],
                error_m,
            });
        }
        let pose = filter.pose();
        let [ax, ay] = abs;
        let map: Vec<(u64, [f64; 2])> = landmarks.iter().map(|l| (l.id, [l.x, l.y])).collect();
        let (est_poses, true_poses): (Vec<[f64; 3]>, Vec<[f64; 3]>) = rows
            .iter()
            .filter_map(|r| r.true_pose().map(|t| (r.est_pose(), t)))
            .unzip();
        let frame = crate::landmarks::frame_scores(&map, &self.truth, &est_poses, &true_poses);
        let totals = Totals {
            steps: rows.last().map_or(0, |r| r.step),
            pose_rmse_m: rms(rows.iter().filter_map(|r| r.position_error)),
            heading_rmse_rad: rms(rows.iter().filter_map(|r| r.heading_error)),
            landmark_mae_m: mean(ax).zip(mean(ay)).map(|(x, y)| [x, y]),
            landmark_rmse_m: rms(sq),
            landmarks_mapped: filter.landmark_ids().len(),
            final_pose: [pose[0], pose[1], pose[2]],
            final_pose_nees: self.rows.last().and_then(|r| r.pose_nees),
            mean_pose_nees: mean(rows.iter().filter_map(|r| r.pose_nees)),
            median_pose_nees: median(rows.iter().filter_map(|r| r.pose_nees)),
            mean_nis_per_observation: mean(self.nis_values.iter().copied()),
            median_nis_per_observation: median(self.nis_values.iter().copied()),
            observations_used: rows.iter().map(|r| r.updated).sum(),
            landmarks_initialised: rows.iter().map(|r| r.initialised).sum(),
            observations_rejected: rows.iter().map(|r| r.rejected).sum(),
            bumps: rows.iter().filter(|r| r.bumped).count(),
            waypoints_given_up: rows.iter().filter(|r| r.gave_up).count(),
            map_nees_failures: rows
                .iter()
                .filter(|r| r.map_dof > 0 && r.map_nees.is_none())
                .count(),
            nis_failures: rows
                .iter()
                .filter(|r| r.nis_dof > 0 && r.nis.is_none())
                .count(),
            landmarks,
            frame,
            landmark_report: report,
        };
        RunMetrics {
            rows: self.rows,
            totals,
            truth: self.truth,
        }
    }
}
