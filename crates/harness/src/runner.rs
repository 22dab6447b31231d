//! The runner: one step is source (controller → simulator → sensor, or the next logged record) → filter predict and
//! update → metrics → recorder. The same runner serves `ekfslam run`, the Monte-Carlo driver and data-set replay.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use ekfslam_ekf as ekf;
use ekfslam_recorder as rec;
use nalgebra::{Vector2, Vector3};

use ekfslam_scenario::{AssumedSensorNoise, RunConfig};

use crate::filter::{FilterFactory, FilterStart};
use crate::metrics::{Flags, Metrics, RunMetrics, StepRow};
use crate::source::{Sighting, Source, StepInput};
use ekfslam_eval::association::{Label, Verdict};
use ekfslam_eval::chi2;

/// Errors of a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Source(#[from] crate::source::SourceError),
    #[error("filter failed: {0}")]
    Filter(#[from] ekf::FilterError),
    #[error("recording failed: {0}")]
    Recorder(#[from] rec::RecorderError),
    /// The ideal (truth-linearised) reference needs the true pose at every step, which this source lacks.
    #[error(
        "filter.variant = \"ideal\" needs the true pose at every step; step {step} has none (a data set without \
         a true trajectory cannot run the ideal reference)"
    )]
    NoTruthForIdeal { step: u64 },
}

/// The filter of a run, from `factory`; a filter that cannot start is a [`RunError::Filter`], as a filter that
/// fails later.
pub fn start_filter(
    factory: &dyn FilterFactory,
    start: &FilterStart<'_>,
) -> Result<Box<dyn ekf::SlamFilter>, RunError> {
    Ok(factory.start(start)?)
}

/// Starts run `run` (seed `seed`) of the filter `factory` makes, from the prior `source` gives, and runs it:
/// [`start_filter`] then [`run`].
pub fn run_filter(
    cfg: &RunConfig,
    source: &mut dyn Source,
    factory: &dyn FilterFactory,
    (run_index, seed): (usize, u64),
    options: RunOptions<'_>,
) -> Result<RunResult, RunError> {
    let start = FilterStart::new(cfg, source.initial_pose(), run_index, seed);
    let filter = start_filter(factory, &start)?;
    run(cfg, source, filter, options)
}

/// Options of one run.
pub struct RunOptions<'a> {
    /// Stop after this many steps (the scenario's `steps` otherwise).
    pub max_steps: u64,
    /// Stream the run to Rerun.
    pub recorder: Option<&'a mut rec::Recorder>,
    /// Called after each step with the number of steps done (progress display).
    pub progress: Option<&'a dyn Fn(u64)>,
}

/// Wall-clock cost of a run, kept out of the files that must be identical across runs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timing {
    pub steps: u64,
    /// Source, filter and metrics.
    pub compute: Duration,
    /// Building and sending the Rerun data.
    pub recording: Duration,
    /// Spent in `filter.update` (association, correction, landmark management) over the `scans` steps that had
    /// observations.
    pub update: Duration,
    pub scans: u64,
}

/// Everything a run produced.
pub struct RunResult {
    pub metrics: RunMetrics,
    pub timing: Timing,
    /// The filter in its final state.
    pub filter: Box<dyn ekf::SlamFilter>,
}

/// Runs `filter` on one scenario from a source to the end of the source or `max_steps`.
pub fn run(
    cfg: &RunConfig,
    source: &mut dyn Source,
    mut filter: Box<dyn ekf::SlamFilter>,
    options: RunOptions<'_>,
) -> Result<RunResult, RunError> {
    let noise = &cfg.sensor_noise;
    let hide_ids = matches!(
        cfg.filter.config.association,
        ekf::Association::Anonymous(_)
    );
    let mut metrics = Metrics::new(
        source.true_landmarks().clone(),
        cfg.output.map_nees_every,
        cfg.output.gospa,
        &cfg.filter.association_name,
        hide_ids,
    );
    let mut timing = Timing::default();
    let mut recorder = options.recorder;
    let mut events = EventLog::new(cfg.output.loop_closure_gap);
    let corr_every = cfg.output.correlation_every;
    let mut bounds = Chi2Bounds::default();

    let initial = metrics.record(
        0,
        0.0,
        &*filter,
        source.initial_truth(),
        None,
        &Flags::default(),
    )?;
    if let Some(r) = recorder.as_deref_mut() {
        let t = Instant::now();
        // A data set's "arena" is only the extent of its landmarks, not walls the robot stays inside.
        let boundary = if cfg.sim().is_some() {
            rec::Boundary::Walls
        } else {
            rec::Boundary::Extent
        };
        r.log_world_with(&source.world_view(), boundary)?;
        log_frame(r, &initial, &*filter, &[], &[], corr_every > 0, &mut bounds)?;
        timing.recording += t.elapsed();
    }

    // The true pose at the start of the current motion, for the ideal reference only.
    let mut previous_truth = source.initial_truth();
    for k in 1..=options.max_steps {
        let t = Instant::now();
        let pose = filter.pose();
        let Some(input) = source.next_step([pose[0], pose[1], pose[2]]) else {
            break;
        };
        let observations: Vec<ekf::Observation> = input
            .sightings
            .iter()
            .map(|s| observation(s, noise, hide_ids))
            .collect();
        let labels: Vec<_> = (input.sightings.iter())
            .map(|s| crate::metrics::label(s.truth, s.id))
            .collect();
        if filter.needs_truth() {
            // The motion's Jacobian at the true states at both ends (Huang et al.'s ideal EKF).
            let start = previous_truth.ok_or(RunError::NoTruthForIdeal { step: k })?;
            let end = input
                .true_pose
                .ok_or(RunError::NoTruthForIdeal { step: k })?;
            filter.supply_truth(ekf::TruthHint {
                pose_after: Some(Vector3::from(end)),
                ..truth_hint(start, &[], source.true_landmarks())
            })?;
        }
        filter.predict(&input.control)?;
        if filter.needs_truth() {
            let now = input
                .true_pose
                .ok_or(RunError::NoTruthForIdeal { step: k })?;
            filter.supply_truth(truth_hint(now, &observations, source.true_landmarks()))?;
        }
        previous_truth = input.true_pose;
        let update_started = Instant::now();
        let report = filter.update(&observations)?;
        if !observations.is_empty() {
            timing.update += update_started.elapsed();
            timing.scans += 1;
        }
        let row = metrics.record(
            k,
            input.time,
            &*filter,
            input.true_pose,
            Some((&report, &labels[..])),
            &Flags {
                bumped: input.bumped,
                gave_up: input.gave_up,
            },
        )?;
        timing.compute += t.elapsed();
        timing.steps = k;

        if let Some(r) = recorder.as_deref_mut() {
            let t = Instant::now();
            let rays = rays(&input, &report, &row, metrics.verdicts());
            let mut ev = events.step(k, &input, &report);
            ev.extend(wrong_pairings(k, &input, metrics.verdicts()));
            log_frame(
                r,
                &row,
                &*filter,
                &rays,
                &ev,
                corr_every > 0 && k % corr_every == 0,
                &mut bounds,
            )?;
            timing.recording += t.elapsed();
        }
        if let Some(p) = options.progress {
            p(k);
        }
    }
    let metrics = metrics.finish(&*filter);
    Ok(RunResult {
        metrics,
        timing,
        filter,
    })
}

/// Single-run 95 % χ² bounds by dof, each computed once: an inverse χ² CDF costs microseconds, and a recorded
/// step asks for four (pose, position, map, NIS): a third of the recording's main-thread samples in a profile.
#[derive(Default)]
struct Chi2Bounds(BTreeMap<usize, (f64, f64)>);

impl Chi2Bounds {
    fn of(&mut self, dof: usize) -> (f64, f64) {
        *(self.0)
            .entry(dof)
            .or_insert_with(|| chi2::average_bounds(dof as f64, 1, chi2::DEFAULT_CONFIDENCE))
    }
}

fn log_frame(
    r: &mut rec::Recorder,
    row: &StepRow,
    filter: &dyn ekf::SlamFilter,
    rays: &[rec::Ray],
    events: &[rec::Event],
    with_correlation: bool,
    bounds: &mut Chi2Bounds,
) -> Result<(), rec::RecorderError> {
    let landmarks: Vec<rec::LandmarkEstimate> = filter
        .landmark_ids()
        .iter()
        .filter_map(|&id| {
            let (m, c) = filter.landmark(id)?;
            Some(rec::LandmarkEstimate {
                id,
                mean: [m[0], m[1]],
                cov: [[c[(0, 0)], c[(0, 1)]], [c[(1, 0)], c[(1, 1)]]],
            })
        })
        .collect();
    let pc = filter.pose_cov();
    let frame = rec::StepFrame {
        step: row.step,
        time: row.time,
        true_pose: row.true_pose(),
        est_pose: row.est_pose(),
        est_pose_cov: [
            [pc[(0, 0)], pc[(0, 1)], pc[(0, 2)]],
            [pc[(1, 0)], pc[(1, 1)], pc[(1, 2)]],
            [pc[(2, 0)], pc[(2, 1)], pc[(2, 2)]],
        ],
        landmarks: &landmarks,
        rays,
        position_error: row.position_error,
        heading_error: row.heading_error,
        pose_nees: row.pose_nees,
        pose_nees_bounds: row.pose_nees.map(|_| bounds.of(3)),
        nis: row.nis,
        nis_bounds: row.nis.map(|_| bounds.of(row.nis_dof)),
        covariance: if with_correlation {
            // The image reads one triangle: the whole Σ need not be built for it.
            Some(filter.cov_lower())
        } else {
            None
        },
        events,
    };
    let per_dof = |v: f64| v / row.map_dof.max(1) as f64;
    let consistency = rec::StepConsistency {
        position_nees: row.position_nees,
        position_nees_bounds: row.position_nees.map(|_| bounds.of(2)),
        map_nees: row.map_nees.map(per_dof),
        map_nees_bounds: row.map_nees.map(|_| {
            let (lo, hi) = bounds.of(row.map_dof);
            (per_dof(lo), per_dof(hi))
        }),
    };
    r.log_step_with(&frame, &consistency)
}

/// This step's sensor rays, from the estimated pose to where each measurement puts its landmark (the filter's
/// inverse measurement model).
/// Colours: right (updated), wrong (by the truth labels, or clutter paired), new, tentative (paired with a landmark
/// not yet confirmed), rejected, and clutter left out.
fn rays(
    input: &StepInput,
    report: &ekf::UpdateReport,
    row: &StepRow,
    verdicts: &[Verdict],
) -> Vec<rec::Ray> {
    let pose = Vector3::from(row.est_pose());
    let tentative = |i: usize| {
        let decision = report.association.as_ref().and_then(|a| a.decisions.get(i));
        matches!(
            decision,
            Some(ekf::AssociationDecision::Paired {
                status: ekf::LandmarkStatus::Tentative,
                ..
            })
        )
    };
    input
        .sightings
        .iter()
        .zip(&report.observations)
        .enumerate()
        .map(|(i, (s, r))| {
            let m = ekf::models::landmark_from_measurement(&s.z, &pose).landmark;
            let verdict = verdicts.get(i).copied().unwrap_or(Verdict::Unscored);
            let kind = match (verdict, s.truth, r.outcome) {
                (Verdict::Wrong { .. } | Verdict::ClutterPaired, _, _) => rec::RayKind::Wrong,
                (_, Some(ekfslam_sim::DetectionSource::Clutter), ekf::Outcome::Rejected(_)) => {
                    rec::RayKind::Clutter
                }
                (_, _, ekf::Outcome::Updated) if tentative(i) => rec::RayKind::Tentative,
                (_, _, ekf::Outcome::Updated) => rec::RayKind::Updated,
                (_, _, ekf::Outcome::Initialised) => rec::RayKind::Initialised,
                (_, _, ekf::Outcome::Rejected(_)) => rec::RayKind::Rejected,
            };
            rec::Ray {
                from: [pose.x, pose.y],
                to: [m.x, m.y],
                kind,
            }
        })
        .collect()
}

/// The step's wrong pairings, by the truth labels, as warnings of the event log.
fn wrong_pairings(k: u64, input: &StepInput, verdicts: &[Verdict]) -> Vec<rec::Event> {
    input
        .sightings
        .iter()
        .zip(verdicts)
        .filter_map(|(s, v)| match *v {
            Verdict::Wrong { landmark, origin } => Some(rec::Event {
                level: rec::EventLevel::Warning,
                text: format!(
                    "step {k}: wrong pairing — an observation of {} paired with filter landmark {landmark} (started from {})",
                    describe(crate::metrics::label(s.truth, s.id)),
                    describe(origin)
                ),
            }),
            Verdict::ClutterPaired => Some(rec::Event {
                level: rec::EventLevel::Warning,
                text: format!("step {k}: a clutter return was paired with a mapped landmark"),
            }),
            _ => None,
        })
        .collect()
}

fn describe(label: Label) -> String {
    match label {
        Label::Landmark(t) => format!("true landmark {t}"),
        Label::Clutter => "clutter".into(),
        Label::Unknown => "an unknown source".into(),
    }
}

/// Turns step outcomes into the viewer's event log: new landmarks, loop closures, rejections, bumps.
struct EventLog {
    last_seen: BTreeMap<u64, u64>,
    loop_gap: u64,
}

impl EventLog {
    fn new(loop_gap: u64) -> Self {
        Self {
            last_seen: BTreeMap::new(),
            loop_gap,
        }
    }

    fn step(&mut self, k: u64, input: &StepInput, report: &ekf::UpdateReport) -> Vec<rec::Event> {
        let info = |text: String| rec::Event {
            level: rec::EventLevel::Info,
            text,
        };
        let warn = |text: String| rec::Event {
            level: rec::EventLevel::Warning,
            text,
        };
        let mut out = Vec::new();
        if input.bumped {
            out.push(warn(format!(
                "step {k}: bump — the robot hit a wall or an obstacle"
            )));
        }
        let mut closed = Vec::new();
        for (s, r) in input.sightings.iter().zip(&report.observations) {
            match (r.outcome, s.id) {
                (ekf::Outcome::Initialised, Some(id)) => {
                    out.push(info(format!("step {k}: landmark {id} initialised")))
                }
                (ekf::Outcome::Updated, Some(id)) => match self.last_seen.get(&id) {
                    Some(&last) if k - last > self.loop_gap => closed.push((id, k - last)),
                    _ => {}
                },
                (ekf::Outcome::Rejected(why), id) => {
                    let what = id.map_or("an anonymous observation".to_string(), |id| {
                        format!("landmark {id}")
                    });
                    out.push(warn(format!("step {k}: rejected {what}: {why:?}")));
                }
                _ => {}
            }
            if let Some(id) = s.id {
                self.last_seen.insert(id, k);
            }
        }
        if !closed.is_empty() {
            let list: Vec<String> = closed
                .iter()
                .map(|(id, gap)| format!("{id} (unseen {gap} steps)"))
                .collect();
            out.push(info(format!(
                "step {k}: loop closure — re-observed landmark {}",
                list.join(", ")
            )));
        }
        out
    }
}

/// What the ideal reference is handed (and only it: every other variant refuses the truth): the true pose and the
/// true position of each landmark the observations name.
fn truth_hint(
    pose: [f64; 3],
    observations: &[ekf::Observation],
    landmarks: &BTreeMap<u64, [f64; 2]>,
) -> ekf::TruthHint {
    ekf::TruthHint {
        pose: Vector3::from(pose),
        pose_after: None,
        landmarks: observations
            .iter()
            .filter_map(|o| {
                let id = o.id?;
                landmarks.get(&id).map(|p| (id, Vector2::new(p[0], p[1])))
            })
            .collect(),
    }
}

/// The observation a sighting becomes: what the filter is given, never the truth label; without its id when
/// `hide_id` (a filter that associates by itself, or a data set's withheld barcodes).
pub fn observation(s: &Sighting, noise: &AssumedSensorNoise, hide_id: bool) -> ekf::Observation {
    ekf::Observation {
        id: if hide_id { None } else { s.id },
        z: s.z,
        noise: noise.model(&s.z),
    }
}
