//! Metrics of a run: per step (errors, NEES, NIS, counts) and at the end (RMSE, the course report's landmark mean
//! absolute error per axis, final NEES, mean NIS). Everything here is a pure function of the run, so two runs with
//! the same seed give identical numbers.

use std::collections::BTreeMap;

use ekfslam_ekf as ekf;
use ekfslam_eval::association::{Fate, Label, Scorer, Verdict};
use ekfslam_eval::gospa::{GospaParams, gospa};
use nalgebra::{DMatrix, DVector, Matrix2, Vector2, Vector3};

mod map_factor;
mod records;
use map_factor::MapFactor;
pub use records::{
    AssociationTotals, Flags, LandmarkResult, RunMetrics, StepRow, Totals, mean, median, rms,
    round_time, serialize_time,
};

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
    /// The filter associates without ids: its landmark ids are its own, and reach the truth through the origin
    /// the scorer recorded (the label of the observation that started the landmark).
    anonymous: bool,
    scorer: Scorer,
    /// True landmarks detected so far (by the labels): the set GOSPA compares the map with.
    seen_truth: std::collections::BTreeSet<u64>,
    gospa: GospaParams,
    method: String,
    labelled: bool,
    /// The last scan's per-observation verdicts (for the viewer's rays and event log).
    verdicts: Vec<Verdict>,
    /// The map metrics last computed and what they were computed from (see [`MapCache`]).
    gospa_cache: Option<MapCache<Option<ekfslam_eval::gospa::Gospa>>>,
    map_nees_cache: Option<MapCache<(Option<f64>, usize)>>,
    /// The factor of the map block the joint map NEES follows when the filter describes its changes.
    map_factor: Option<MapFactor>,
}

/// Why the map metrics may be reused: between scans only the robot moves, and a prediction leaves the landmark
/// means and their covariance block as they were. So GOSPA is reused while the confirmed landmarks' ids and means
/// and the set of true landmarks seen are bit for bit those it was computed from, and the map NEES while the ids,
/// the landmark means and the landmark block of Σ are. (On a data set most steps have no sighting: this is what
/// keeps a 95 000-step replay cheap.) Checked, not assumed, so any filter variant is safe.
struct MapCache<T> {
    /// What the value was computed from, bit for bit.
    key: Vec<f64>,
    ids: Vec<u64>,
    seen_truth: usize,
    value: T,
}

impl<T: Clone> MapCache<T> {
    /// The cached value if it was computed from exactly the key `parts` (concatenated; compared in place, so a
    /// hit, which is every step between scans, copies nothing), else `compute()`'s, cached with a copy of the key.
    fn get_or_compute(
        cache: &mut Option<Self>,
        parts: &[&[f64]],
        ids: &[u64],
        seen_truth: usize,
        compute: impl FnOnce() -> T,
    ) -> T {
        if let Some(c) = cache.as_ref()
            && c.ids == ids
            && c.seen_truth == seen_truth
            && c.key.len() == parts.iter().map(|p| p.len()).sum::<usize>()
            && parts
                .iter()
                .scan(0, |at, p| {
                    let part = &c.key[*at..*at + p.len()];
                    *at += p.len();
                    Some(part == *p)
                })
                .all(|same| same)
        {
            return c.value.clone();
        }
        let value = compute();
        *cache = Some(Self {
            key: parts.concat(),
            ids: ids.to_vec(),
            seen_truth,
            value: value.clone(),
        });
        value
    }
}

/// The means of the `confirmed` landmarks.
fn confirmed_means(filter: &dyn ekf::SlamFilter, confirmed: &[u64]) -> Vec<f64> {
    confirmed
        .iter()
        .flat_map(|&id| {
            filter
                .landmark(id)
                .map_or([f64::NAN; 2], |(m, _)| [m[0], m[1]])
        })
        .collect()
}

/// The landmark means, then the landmark block of Σ's lower triangle column by column (Σ is symmetric, so that
/// is all of it), as slices of the filter's own storage (column-major).
fn landmark_state(filter: &dyn ekf::SlamFilter) -> Vec<&[f64]> {
    let (mean, cov) = (filter.mean().as_slice(), filter.cov_lower().as_slice());
    let n = mean.len();
    std::iter::once(&mean[3.min(n)..])
        .chain((3..n).map(|j| &cov[j * n + j..(j + 1) * n]))
        .collect()
}

/// How a sighting's truth label reads for scoring: the simulator's source, else the data set's id.
pub fn label(truth: Option<ekfslam_sim::DetectionSource>, id: Option<u64>) -> Label {
    match (truth, id) {
        (Some(ekfslam_sim::DetectionSource::Landmark(t)), _) => Label::Landmark(u64::from(t)),
        (Some(ekfslam_sim::DetectionSource::Clutter), _) => Label::Clutter,
        (None, Some(id)) => Label::Landmark(id),
        (None, None) => Label::Unknown,
    }
}

/// Each observation's fate as the scorer reads it, from the update's report.
fn fates(report: &ekf::UpdateReport) -> Vec<Fate> {
    match &report.association {
        Some(a) => a
            .decisions
            .iter()
            .map(|d| match *d {
                ekf::AssociationDecision::Paired { landmark, .. } => Fate::Paired(landmark),
                ekf::AssociationDecision::New { landmark, .. } => Fate::New(landmark),
                ekf::AssociationDecision::Rejected(_) => Fate::Rejected,
            })
            .collect(),
        None => report
            .observations
            .iter()
            .map(|o| match (o.outcome, o.id) {
                (ekf::Outcome::Updated, Some(id)) => Fate::Paired(id),
                (ekf::Outcome::Initialised, Some(id)) => Fate::New(id),
                _ => Fate::Rejected,
            })
            .collect(),
    }
}

impl Metrics {
    /// `association` names the method (`known_ids`, …); `anonymous` says the filter's ids are its own.
    pub fn new(
        truth: BTreeMap<u64, [f64; 2]>,
        map_nees_every: u64,
        gospa: GospaParams,
        association: &str,
        anonymous: bool,
    ) -> Self {
        Self {
            truth,
            map_nees_every,
            rows: Vec::new(),
            nis_values: Vec::new(),
            per_landmark: BTreeMap::new(),
            anonymous,
            scorer: Scorer::new(),
            seen_truth: Default::default(),
            gospa,
            method: association.to_string(),
            labelled: false,
            verdicts: Vec::new(),
            gospa_cache: None,
            map_nees_cache: None,
            map_factor: None,
        }
    }

    /// How each observation of the last recorded step was scored (empty before the first update).
    pub fn verdicts(&self) -> &[Verdict] {
        &self.verdicts
    }

    /// The true position of the filter's landmark `id`, when known.
    fn true_position(&self, id: u64) -> Option<[f64; 2]> {
        if !self.anonymous {
            return self.truth.get(&id).copied();
        }
        match self.scorer.origin(id)? {
            Label::Landmark(t) => self.truth.get(&t).copied(),
            Label::Clutter | Label::Unknown => None,
        }
    }

    /// The filter's confirmed landmarks.
    fn confirmed(filter: &dyn ekf::SlamFilter) -> Vec<u64> {
        filter
            .landmark_ids()
            .iter()
            .copied()
            .filter(|&id| filter.landmark_status(id) == Some(ekf::LandmarkStatus::Confirmed))
            .collect()
    }

    /// GOSPA between the confirmed map and the true landmarks seen so far.
    fn gospa(&self, filter: &dyn ekf::SlamFilter) -> Option<ekfslam_eval::gospa::Gospa> {
        let truth: Vec<[f64; 2]> = (self.seen_truth.iter())
            .filter_map(|t| self.truth.get(t).copied())
            .collect();
        let estimate: Vec<[f64; 2]> = Self::confirmed(filter)
            .iter()
            .filter_map(|&id| filter.landmark(id).map(|(m, _)| [m[0], m[1]]))
            .collect();
        gospa(&truth, &estimate, self.gospa).ok()
    }

    /// Records the state after step `k` (k = 0: the prior) and returns its row.
    pub fn record(
        &mut self,
        k: u64,
        time: f64,
        filter: &dyn ekf::SlamFilter,
        true_pose: Option<[f64; 3]>,
        scan: Option<(&ekf::UpdateReport, &[Label])>,
        flags: &Flags,
    ) -> Result<StepRow, ekf::FilterError> {
        // The update's report, and each observation's truth label (never seen by the filter).
        let (report, labels) = match scan {
            Some((r, l)) => (Some(r), l),
            None => (None, &[][..]),
        };
        // Scored first: the map metrics below reach the truth through the origins it records.
        let mut score = ekfslam_eval::association::ScanScore::default();
        let (mut jcbb_nodes, mut jcbb_budget_exhausted) = (0, false);
        if let Some(r) = report {
            let removed = r.association.as_ref().map_or(&[][..], |a| &a.removed[..]);
            let pairs: Vec<(Label, Fate)> = labels.iter().copied().zip(fates(r)).collect();
            (score, self.verdicts) = self.scorer.scan_verdicts(&pairs, removed);
            if let Some(a) = &r.association {
                jcbb_nodes = a.stats.jcbb_nodes;
                jcbb_budget_exhausted = a.stats.budget_exhausted;
            }
        }
        for l in labels {
            self.labelled |= *l != Label::Unknown;
            if let Label::Landmark(t) = l {
                self.seen_truth.insert(*t);
            }
        }
        let confirmed = Self::confirmed(filter);
        let map_score = self.scorer.map(&confirmed);
        let tentative_landmarks = (filter.landmark_ids().iter())
            .filter(|&&id| filter.landmark_status(id) == Some(ekf::LandmarkStatus::Tentative))
            .count();
        let seen = self.seen_truth.len();
        let mut cache = self.gospa_cache.take();
        let g = MapCache::get_or_compute(
            &mut cache,
            &[&confirmed_means(filter, &confirmed)],
            &confirmed,
            seen,
            || self.gospa(filter),
        );
        self.gospa_cache = cache;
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
        let followed = if due {
            self.followed_map_nees(filter)
        } else {
            None
        };
        let (map_nees, map_dof) = if let Some(value) = followed {
            value
        } else if due {
            let seen = self.seen_truth.len();
            let mut cache = self.map_nees_cache.take();
            let value = MapCache::get_or_compute(
                &mut cache,
                &landmark_state(filter),
                filter.landmark_ids(),
                seen,
                || self.map_nees(filter),
            );
            self.map_nees_cache = cache;
            value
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
            landmark_observations: score.landmark_observations,
            pairings_correct: score.correct,
            pairings_wrong: score.wrong,
            clutter_accepted: score.clutter_accepted,
            clutter_paired: score.clutter_paired,
            missed_reobservations: score.missed,
            clutter_slots_adopted: score.adopted,
            duplicate_landmarks: map_score.duplicates,
            spurious_landmarks: map_score.spurious,
            tentative_landmarks,
            gospa: g.as_ref().map(|g| g.total),
            gospa_localisation: g.as_ref().map(|g| g.localisation),
            gospa_missed: g.as_ref().map(|g| g.missed),
            gospa_false: g.as_ref().map(|g| g.false_targets),
            jcbb_nodes,
            jcbb_budget_exhausted,
        };
        self.rows.push(row.clone());
        Ok(row)
    }

    /// The joint map NEES from the factor followed through the filter's changes ([`MapFactor`]), for filters
    /// with ids that describe their last change; `None` for the others (then [`Self::map_nees`] computes it).
    fn followed_map_nees(&mut self, filter: &dyn ekf::SlamFilter) -> Option<(Option<f64>, usize)> {
        if self.anonymous {
            return None;
        }
        let change = filter.last_change()?;
        let ids = filter.landmark_ids();
        if let Some(known) =
            (self.map_factor.as_ref()).and_then(|f| f.known_nees(change.update, ids))
        {
            return Some((known, 2 * ids.len()));
        }
        let truth: Option<Vec<Vector2<f64>>> = ids
            .iter()
            .map(|id| self.truth.get(id).map(|p| Vector2::new(p[0], p[1])))
            .collect();
        let Some(truth) = truth.filter(|t| !t.is_empty()) else {
            self.map_factor = None;
            return Some((None, 0));
        };
        let mut factor =
            MapFactor::follow(self.map_factor.take(), filter.cov_lower(), ids, &change);
        let value = factor
            .as_mut()
            .and_then(|f| f.nees_once(filter.mean(), &truth));
        self.map_factor = factor;
        Some((value, 2 * ids.len()))
    }

    /// Joint map NEES over the mapped landmarks (2L dof), when the truth of every one is known. Without ids,
    /// over the landmarks whose origin is a true landmark (the marginal of the pose and those slots: clutter-made
    /// slots have no truth to compare with).
    fn map_nees(&self, filter: &dyn ekf::SlamFilter) -> (Option<f64>, usize) {
        let ids = filter.landmark_ids();
        if self.anonymous {
            let (slots, truth): (Vec<usize>, Vec<Vector2<f64>>) = (ids.iter().enumerate())
                .filter_map(|(slot, &id)| {
                    self.true_position(id)
                        .map(|p| (slot, Vector2::new(p[0], p[1])))
                })
                .unzip();
            if slots.is_empty() {
                return (None, 0);
            }
            let rows: Vec<usize> = (0..3)
                .chain(slots.iter().flat_map(|s| [3 + 2 * s, 4 + 2 * s]))
                .collect();
            let (mean, cov) = (filter.mean(), filter.cov_lower());
            let sub_mean = DVector::from_fn(rows.len(), |i, _| mean[rows[i]]);
            let sub_cov = DMatrix::from_fn(rows.len(), rows.len(), |i, j| {
                cov[(rows[i].max(rows[j]), rows[i].min(rows[j]))]
            });
            return (
                ekf::nees::map_nees(&sub_mean, &sub_cov, &truth).ok(),
                2 * slots.len(),
            );
        }
        let truth: Option<Vec<Vector2<f64>>> = ids
            .iter()
            .map(|id| self.truth.get(id).map(|p| Vector2::new(p[0], p[1])))
            .collect();
        match truth {
            Some(truth) if !truth.is_empty() => (
                ekf::nees::map_nees(filter.mean(), filter.cov_lower(), &truth).ok(),
                2 * ids.len(),
            ),
            _ => (None, 0),
        }
    }

    /// The run's association score, when the source labels its observations.
    fn association_totals(&mut self, filter: &dyn ekf::SlamFilter) -> Option<AssociationTotals> {
        if !self.labelled {
            return None;
        }
        let rows = &self.rows[1.min(self.rows.len())..];
        let sum = |f: fn(&StepRow) -> usize| rows.iter().map(f).sum::<usize>();
        let landmark_observations = sum(|r| r.landmark_observations);
        let wrong = sum(|r| r.pairings_wrong);
        let last = rows.last();
        Some(AssociationTotals {
            method: self.method.clone(),
            landmark_observations,
            pairings_correct: sum(|r| r.pairings_correct),
            pairings_wrong: wrong,
            wrong_per_1000: (landmark_observations > 0)
                .then(|| 1000.0 * wrong as f64 / landmark_observations as f64),
            clutter_accepted: sum(|r| r.clutter_accepted),
            clutter_paired: sum(|r| r.clutter_paired),
            missed_reobservations: sum(|r| r.missed_reobservations),
            clutter_slots_adopted: sum(|r| r.clutter_slots_adopted),
            duplicate_landmarks: self.scorer.map(&Self::confirmed(filter)).duplicates,
            spurious_landmarks: last.map_or(0, |r| r.spurious_landmarks),
            spurious_confirmed: self.scorer.spurious_ever(),
            gospa: last.and_then(|r| r.gospa),
            gospa_localisation: last.and_then(|r| r.gospa_localisation),
            gospa_missed: last.and_then(|r| r.gospa_missed),
            gospa_false: last.and_then(|r| r.gospa_false),
            gospa_cutoff: self.gospa.cutoff,
            gospa_order: self.gospa.order,
            jcbb_nodes_max: rows.iter().map(|r| r.jcbb_nodes).max().unwrap_or(0),
            jcbb_budget_exhausted_scans: rows.iter().filter(|r| r.jcbb_budget_exhausted).count(),
        })
    }

    /// Computes the end-of-run numbers from the final state.
    pub fn finish(mut self, filter: &dyn ekf::SlamFilter) -> RunMetrics {
        let association = self.association_totals(filter);
        let rows = &self.rows[1.min(self.rows.len())..];
        let mut landmarks = Vec::new();
        let mut report = Vec::new();
        let (mut abs, mut sq) = ([Vec::new(), Vec::new()], Vec::new());
        for &id in filter.landmark_ids() {
            let Some((m, c)) = filter.landmark(id) else {
                continue;
            };
            let truth = self.true_position(id);
            let truth = truth.as_ref();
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
        // Without ids the map is scored under the true ids of its confirmed landmarks (the first slot of each).
        let map: Vec<(u64, [f64; 2])> = if self.anonymous {
            let mut seen = std::collections::BTreeSet::new();
            let confirmed = Self::confirmed(filter);
            (landmarks.iter())
                .filter(|l| confirmed.contains(&l.id))
                .filter_map(|l| match self.scorer.origin(l.id)? {
                    Label::Landmark(t) if seen.insert(t) => Some((t, [l.x, l.y])),
                    _ => None,
                })
                .collect()
        } else {
            landmarks.iter().map(|l| (l.id, [l.x, l.y])).collect()
        };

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
            association,
        };
        RunMetrics {
            rows: self.rows,
            totals,
            truth: self.truth,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ekf::association::{AssociationConfig, Method};
    use nalgebra::Matrix3;

    fn anonymous_filter() -> Box<dyn ekf::SlamFilter> {
        let config = ekf::FilterConfig {
            association: ekf::Association::Anonymous(ekf::AnonymousAssociation {
                association: AssociationConfig::new(Method::NearestNeighbour),
                management: ekf::landmarks::ManagementConfig::default(),
                view: ekf::ViewLimits {
                    min_range: 0.0,
                    max_range: 10.0,
                    fov: std::f64::consts::TAU,
                },
            }),
            ..ekf::FilterConfig::new(ekf::MotionNoise::VelocityAlpha([0.01; 6]))
        };
        ekf::build_filter(
            ekf::FilterKind::Standard,
            Vector3::zeros(),
            Matrix3::zeros(),
            config,
        )
        .expect("filter")
    }

    fn seen_at(range: f64, bearing: f64) -> ekf::Observation {
        ekf::Observation {
            id: None,
            z: ekf::Measurement::RangeBearing { range, bearing },
            noise: ekf::MeasurementNoise::Fixed(Matrix2::new(1e-4, 0.0, 0.0, 1e-4)),
        }
    }

    #[test]
    fn a_constructed_wrong_pairing_is_counted_in_the_row_and_the_totals() {
        // Landmark 0 at (2, 0); the second scan's return at the same place is labelled as landmark 1 (as if
        // landmark 1 stood where the filter's landmark from 0 is): the filter pairs it, which is a wrong pairing.
        let truth = BTreeMap::from([(0, [2.0, 0.0]), (1, [2.0, 0.05])]);
        let gospa = GospaParams {
            cutoff: 1.0,
            order: 2.0,
        };
        let mut m = Metrics::new(truth, 1, gospa, "nn", true);
        let mut f = anonymous_filter();
        let flags = Flags::default();
        m.record(0, 0.0, &*f, Some([0.0; 3]), None, &flags)
            .expect("prior");
        let scans = [
            (
                vec![seen_at(2.0, 0.0), seen_at(4.0, 1.0)],
                vec![Label::Landmark(0), Label::Clutter],
            ),
            (vec![seen_at(2.0, 0.0)], vec![Label::Landmark(1)]),
        ];
        let mut rows = Vec::new();
        for (k, (obs, labels)) in scans.iter().enumerate() {
            let report = f.update(obs).expect("update");
            rows.push(
                m.record(
                    k as u64 + 1,
                    1.0,
                    &*f,
                    Some([0.0; 3]),
                    Some((&report, &labels[..])),
                    &flags,
                )
                .expect("record"),
            );
        }
        assert_eq!((rows[0].clutter_accepted, rows[0].pairings_wrong), (1, 0));
        assert_eq!((rows[1].pairings_wrong, rows[1].pairings_correct), (1, 0));
        assert_eq!(m.verdicts().len(), 1);
        let totals = m.finish(&*f).totals.association.expect("labelled");
        assert_eq!(totals.landmark_observations, 2);
        assert_eq!(totals.pairings_wrong, 1);
        assert_eq!(totals.wrong_per_1000, Some(500.0));
        assert_eq!(totals.method, "nn");
        // Both filter landmarks are still tentative: nothing confirmed, so GOSPA sees two true landmarks missed.
        assert_eq!(totals.gospa_missed, Some(1.0));
        assert_eq!(totals.spurious_landmarks, 0);
    }
}
