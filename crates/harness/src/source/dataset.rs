//! Recorded data sets as a [`Source`]: the Freiburg course format (odometry increments, range-bearing with ids, no
//! trajectory truth) and the UTIAS MRCLAM format (velocity odometry, time-stamped measurements, optional truth).
//! Readers' warnings (negative ranges, bearings beyond ±π, skipped measurements) are kept for the caller to print;
//! values go to the filter as read, so the course-exact mode sees the raw data.

use std::collections::BTreeMap;

use ekfslam_datasets::{Warning, freiburg, utias};
use ekfslam_ekf as ekf;

use super::step::{Sighting, Source, SourceError, StepInput};
use ekfslam_scenario::{DataFile, FreiburgSetup, UtiasSetup};

/// Reads a data file with `read` (from disk) or `parse` (embedded text, named in messages).
fn read_data<T>(
    f: &DataFile,
    read: fn(&std::path::Path) -> Result<T, ekfslam_datasets::DatasetError>,
    parse: fn(&str, &str) -> Result<T, ekfslam_datasets::DatasetError>,
) -> Result<T, ekfslam_datasets::DatasetError> {
    match f {
        DataFile::Path(p) => read(p),
        DataFile::Embedded { name, text } => parse(text, name),
    }
}

/// Replays a Freiburg `sensor_data.dat`, with `world.dat` as evaluation truth.
pub struct FreiburgSource {
    steps: std::vec::IntoIter<freiburg::Step>,
    truth: BTreeMap<u64, [f64; 2]>,
    warnings: Vec<Warning>,
    k: u64,
    /// The format has no time stamps: step k is shown at k·dt.
    dt: f64,
}

impl FreiburgSource {
    pub fn open(d: &FreiburgSetup, dt: f64) -> Result<Self, SourceError> {
        let world = d
            .world
            .as_ref()
            .map(|w| {
                read_data(w, freiburg::read_world, freiburg::parse_world).map(|l| (w.name(), l))
            })
            .transpose()?;
        let mut log = read_data(
            &d.sensor_data,
            freiburg::read_sensor_data,
            freiburg::parse_sensor_data,
        )?;
        let truth = match &world {
            Some((name, landmarks)) => {
                // A sighted id without a surveyed position is mapped but never scored: say so.
                log.warnings
                    .extend(freiburg::ids_without_truth(&log, landmarks, name));
                landmarks
                    .iter()
                    .map(|l| (u64::from(l.id), [l.x, l.y]))
                    .collect()
            }
            None => BTreeMap::new(),
        };
        Ok(Self {
            steps: log.steps.into_iter(),
            truth,
            warnings: log.warnings,
            k: 0,
            dt,
        })
    }
}

impl Source for FreiburgSource {
    fn initial_truth(&self) -> Option<[f64; 3]> {
        None
    }
    fn true_landmarks(&self) -> &BTreeMap<u64, [f64; 2]> {
        &self.truth
    }
    fn next_step(&mut self, _estimate: [f64; 3]) -> Option<StepInput> {
        let step = self.steps.next()?;
        self.k += 1;
        let o = step.odometry;
        Some(StepInput {
            time: self.k as f64 * self.dt,
            control: ekf::Control::Odometry {
                rot1: o.rot1,
                trans: o.trans,
                rot2: o.rot2,
            },
            sightings: step
                .sightings
                .iter()
                .map(|s| Sighting {
                    id: Some(u64::from(s.id)),
                    z: ekf::Measurement::RangeBearing {
                        range: s.range,
                        bearing: s.bearing,
                    },
                    truth: None,
                })
                .collect(),
            true_pose: None,
            bumped: false,
            gave_up: false,
        })
    }
    fn world_view(&self) -> ekfslam_recorder::WorldView {
        view_around(&self.truth)
    }
    fn notes(&self) -> Vec<String> {
        self.warnings.iter().map(ToString::to_string).collect()
    }
}

/// Replays one robot of a UTIAS MRCLAM data set.
pub struct UtiasSource {
    steps: std::vec::IntoIter<utias::ReplayStep>,
    groundtruth: Vec<utias::PoseRow>,
    truth: BTreeMap<u64, [f64; 2]>,
    warnings: Vec<Warning>,
    initial: Option<[f64; 3]>,
    start_from_truth: bool,
    /// Time of the first odometry row: step times are shown relative to it.
    t0: f64,
    /// Skipped measurements: of other robots, with unknown barcodes, before the first odometry row.
    skipped: (usize, usize, usize),
    /// `[s_v, s_ω]` applied to the odometry.
    odometry_scale: [f64; 2],
}

impl UtiasSource {
    pub fn open(d: &UtiasSetup) -> Result<Self, SourceError> {
        let log = utias::read(&d.dir, d.robot)?;
        let start_from_truth = d
            .initial_pose_from_groundtruth
            .unwrap_or(log.groundtruth.is_some());
        let mut source = Self::from_log(log, start_from_truth)?;
        source.odometry_scale = d.odometry_scale;
        source.delay_odometry(d.odometry_delay_steps);
        Ok(source)
    }

    /// Step i drives with the odometry of step i − `rows` (zero motion where that lies outside the log), each
    /// step keeping its own duration: the log is on a fixed grid, so rows and steps are the same clock.
    fn delay_odometry(&mut self, rows: i64) {
        if rows == 0 {
            return;
        }
        let mut steps: Vec<utias::ReplayStep> = std::mem::take(&mut self.steps).collect();
        let commands: Vec<(f64, f64)> = steps.iter().map(|s| (s.v, s.omega)).collect();
        for (i, step) in steps.iter_mut().enumerate() {
            let from = i64::try_from(i).ok().and_then(|i| i.checked_sub(rows));
            let (v, omega) = from
                .and_then(|j| usize::try_from(j).ok())
                .and_then(|j| commands.get(j).copied())
                .unwrap_or((0.0, 0.0));
            step.v = v;
            step.omega = omega;
        }
        self.steps = steps.into_iter();
    }

    /// A source over an already-read log (also used by the export round-trip tests).
    pub fn from_log(log: utias::Log, start_from_truth: bool) -> Result<Self, SourceError> {
        let replay = utias::replay(&log)?;
        let mut warnings = log.warnings.clone();
        warnings.extend(replay.warnings.iter().cloned());
        let mut groundtruth = log.groundtruth.clone().unwrap_or_default();
        // Motion-capture dropouts are not the robot's pose: left out, the truth is interpolated across them.
        let dropouts = utias::heading_dropouts(&groundtruth);
        if !dropouts.is_empty() {
            warnings.push(ekfslam_datasets::Warning {
                file: utias::groundtruth_file(log.robot),
                line: 0,
                kind: ekfslam_datasets::WarningKind::TruthDropout,
                message: format!(
                    "{} ground-truth samples left out as motion-capture dropouts (the heading leaps faster than {} rad/s to \
                     them and back); the truth is interpolated across them",
                    dropouts.len(),
                    utias::MAX_TRUTH_HEADING_RATE
                ),
            });
            for &i in dropouts.iter().rev() {
                groundtruth.remove(i);
            }
        }
        let truth = log
            .landmarks
            .iter()
            .map(|l| (u64::from(l.subject), [l.x, l.y]))
            .collect();
        let t0 = replay.steps.first().map_or(0.0, |s| s.time - s.dt);
        let initial = interpolate(&groundtruth, t0);
        if start_from_truth && initial.is_none() {
            return Err(SourceError::NoInitialTruth);
        }
        let skipped = (
            replay.skipped_robot_measurements,
            replay.skipped_unknown_barcodes,
            replay.skipped_before_first_odometry,
        );
        Ok(Self {
            steps: replay.steps.into_iter(),
            groundtruth,
            truth,
            warnings,
            initial,
            start_from_truth,
            t0,
            skipped,
            odometry_scale: [1.0, 1.0],
        })
    }
}

impl Source for UtiasSource {
    fn initial_truth(&self) -> Option<[f64; 3]> {
        self.initial
    }
    fn initial_pose(&self) -> Option<[f64; 3]> {
        if self.start_from_truth {
            self.initial
        } else {
            None
        }
    }
    fn true_landmarks(&self) -> &BTreeMap<u64, [f64; 2]> {
        &self.truth
    }
    fn next_step(&mut self, _estimate: [f64; 3]) -> Option<StepInput> {
        // The schedule opens with a zero-length step at the first stamp; without sightings it changes nothing.
        let step = self.steps.find(|s| s.dt > 0.0 || !s.sightings.is_empty())?;
        Some(StepInput {
            time: step.time - self.t0,
            control: ekf::Control::Velocity {
                v: self.odometry_scale[0] * step.v,
                omega: self.odometry_scale[1] * step.omega,
                dt: step.dt,
            },
            sightings: step
                .sightings
                .iter()
                .map(|s| Sighting {
                    id: Some(u64::from(s.subject)),
                    z: ekf::Measurement::RangeBearing {
                        range: s.range,
                        bearing: s.bearing,
                    },
                    truth: Some(ekfslam_sim::DetectionSource::Landmark(s.subject)),
                })
                .collect(),
            true_pose: interpolate(&self.groundtruth, step.time),
            bumped: false,
            gave_up: false,
        })
    }
    fn world_view(&self) -> ekfslam_recorder::WorldView {
        view_around(&self.truth)
    }
    fn notes(&self) -> Vec<String> {
        let mut notes: Vec<String> = self.warnings.iter().map(ToString::to_string).collect();
        let counts = [
            (self.skipped.0, "measurements of other robots skipped"),
            (
                self.skipped.1,
                "measurements with an unknown barcode skipped",
            ),
            (
                self.skipped.2,
                "measurements before the first odometry row skipped",
            ),
        ];
        notes.extend(
            counts
                .iter()
                .filter(|(n, _)| *n > 0)
                .map(|(n, what)| format!("{n} {what}")),
        );
        notes
    }
}

/// The true pose at `t`, linearly interpolated (heading along the shorter arc); `None` outside the truth's span.
fn interpolate(truth: &[utias::PoseRow], t: f64) -> Option<[f64; 3]> {
    let i = truth.partition_point(|p| p.time < t);
    let b = truth.get(i)?;
    if b.time == t {
        return Some([b.x, b.y, b.theta]);
    }
    let a = truth.get(i.checked_sub(1)?)?;
    let w = (t - a.time) / (b.time - a.time);
    let dth = ekf::wrap_angle(b.theta - a.theta);
    Some([
        a.x + w * (b.x - a.x),
        a.y + w * (b.y - a.y),
        ekf::wrap_angle(a.theta + w * dth),
    ])
}

/// A viewer frame around the landmarks (recorded data has no walls).
fn view_around(truth: &BTreeMap<u64, [f64; 2]>) -> ekfslam_recorder::WorldView {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in truth.values() {
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    if truth.is_empty() {
        (lo, hi) = ([-1.0; 2], [1.0; 2]);
    }
    let margin = 0.1 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
    ekfslam_recorder::WorldView {
        arena_min: [lo[0] - margin, lo[1] - margin],
        arena_max: [hi[0] + margin, hi[1] + margin],
        obstacles: Vec::new(),
        true_landmarks: truth.iter().map(|(id, p)| (*id, *p)).collect(),
        robot_radius: 0.1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    fn row(time: f64, x: f64, theta: f64) -> utias::PoseRow {
        utias::PoseRow {
            time,
            x,
            y: 2.0 * x,
            theta,
        }
    }

    #[test]
    fn interpolation_is_linear_exact_at_stamps_and_none_outside() {
        let truth = [row(1.0, 0.0, 0.0), row(2.0, 1.0, 0.5), row(4.0, 3.0, 0.5)];
        assert_eq!(interpolate(&truth, 2.0), Some([1.0, 2.0, 0.5]));
        assert_eq!(interpolate(&truth, 1.0), Some([0.0, 0.0, 0.0]));
        assert_eq!(interpolate(&truth, 1.5), Some([0.5, 1.0, 0.25]));
        assert_eq!(interpolate(&truth, 3.0), Some([2.0, 4.0, 0.5]));
        assert_eq!(interpolate(&truth, 0.5), None, "before the truth");
        assert_eq!(interpolate(&truth, 4.5), None, "after the truth");
        assert_eq!(interpolate(&[], 1.0), None);
    }

    /// The commands the filter gets from a log of rows (time, v = ω = row index + 1), delayed by `rows`.
    fn delayed_commands(rows: i64) -> Vec<(f64, f64)> {
        let odometry = (0..6)
            .map(|i| utias::OdometryRow {
                time: 0.02 * f64::from(i),
                v: f64::from(i + 1),
                omega: f64::from(i + 1),
            })
            .collect();
        let log = utias::Log {
            robot: 1,
            odometry,
            measurements: Vec::new(),
            groundtruth: None,
            landmarks: Vec::new(),
            barcodes: Vec::new(),
            warnings: Vec::new(),
        };
        let mut source = UtiasSource::from_log(log, false).unwrap();
        source.delay_odometry(rows);
        std::iter::from_fn(|| source.next_step([0.0; 3]))
            .map(|s| match s.control {
                ekf::Control::Velocity { v, omega, .. } => (v, omega),
                other => panic!("velocity odometry expected, got {other:?}"),
            })
            .collect()
    }

    #[test]
    fn a_delay_shifts_the_odometry_by_whole_rows_with_zero_motion_where_the_log_has_none() {
        let plain = delayed_commands(0);
        assert!(!plain.is_empty());
        let lagged = delayed_commands(2);
        let led = delayed_commands(-2);
        assert_eq!(lagged.len(), plain.len(), "a delay keeps every step");
        for i in 0..plain.len() {
            let expect_lag = if i >= 2 { plain[i - 2] } else { (0.0, 0.0) };
            assert_eq!(lagged[i], expect_lag, "step {i} with a lag of 2 rows");
            let expect_lead = plain.get(i + 2).copied().unwrap_or((0.0, 0.0));
            assert_eq!(led[i], expect_lead, "step {i} with a lead of 2 rows");
        }
    }

    #[test]
    fn heading_is_interpolated_along_the_shorter_arc() {
        // From 3 rad to −3 rad is 2π − 6 ≈ 0.28 rad through ±π, not 6 rad through 0.
        let truth = [row(0.0, 0.0, 3.0), row(1.0, 0.0, -3.0)];
        let th = interpolate(&truth, 0.5).unwrap()[2];
        assert!((th.abs() - PI).abs() < 1e-12, "{th}");
        let th = interpolate(&truth, 0.25).unwrap()[2];
        assert!((th - (3.0 + 0.25 * (TAU - 6.0))).abs() < 1e-12, "{th}");
    }
}

#[cfg(test)]
mod freiburg_tests {
    use super::*;
    use ekfslam_scenario::{DataFile, FreiburgSetup};

    #[test]
    fn a_sighted_id_missing_from_world_dat_is_noted_once() {
        let setup = FreiburgSetup {
            sensor_data: DataFile::Embedded {
                name: "sensor_data.dat".into(),
                text: "ODOMETRY 0.1 0.2 0.0\nSENSOR 1 1.5 0.1\nSENSOR 7 2.0 0.0\n\
                       ODOMETRY 0.1 0.2 0.0\nSENSOR 7 2.1 0.0\n",
            },
            world: Some(DataFile::Embedded {
                name: "world.dat".into(),
                text: "1 2.0 1.0\n",
            }),
        };
        let notes = FreiburgSource::open(&setup, 0.1).unwrap().notes();
        let about_7: Vec<&String> = notes
            .iter()
            .filter(|n| n.contains("landmark id 7"))
            .collect();
        assert_eq!(about_7.len(), 1, "{notes:?}");
        assert!(
            about_7[0].contains("world.dat") && about_7[0].contains("2 sightings"),
            "{notes:?}"
        );
        assert!(
            !notes.iter().any(|n| n.contains("landmark id 1 ")),
            "{notes:?}"
        );
    }
}
