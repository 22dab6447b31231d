//! `ekfslam export`: a simulated run written as a recorded data set (UTIAS MRCLAM or Freiburg), full precision,
//! with ground truth where the format has it. The run is the same as `ekfslam run` with the same seed (the
//! controller steers on the estimate), so a replay of the export can be compared with the live run.

use std::path::{Path, PathBuf};

use ekfslam_datasets::{freiburg, utias};
use ekfslam_ekf as ekf;

use crate::app::{self, AppError};
use crate::runner::{self, RunOptions};
use crate::scenario::{Override, Scenario};
use crate::source::{Source, SourceError, StepInput};

/// Which format to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Utias,
    Freiburg,
}

/// The landmark subject numbers of the UTIAS export: subjects 1–5 are robots, so landmark `id` is subject `id + 6`.
pub const UTIAS_SUBJECT_OFFSET: u32 = 6;
/// The barcode of a subject in the UTIAS export.
pub const UTIAS_BARCODE_OFFSET: u32 = 100;
/// The robot the UTIAS export describes.
pub const UTIAS_ROBOT: u32 = 1;

/// What an export wrote, and what it had to leave out.
pub struct ExportOutcome {
    pub files: Vec<PathBuf>,
    pub steps: usize,
    pub sightings: usize,
    /// Detections without an id (clutter, anonymous sensing): neither format can carry them.
    pub skipped_without_id: usize,
}

/// A source that keeps a copy of every step it hands out.
struct Tee<'a> {
    inner: &'a mut dyn Source,
    steps: Vec<StepInput>,
}

impl Source for Tee<'_> {
    fn initial_truth(&self) -> Option<[f64; 3]> {
        self.inner.initial_truth()
    }
    fn true_landmarks(&self) -> &std::collections::BTreeMap<u64, [f64; 2]> {
        self.inner.true_landmarks()
    }
    fn next_step(&mut self, estimate: [f64; 3]) -> Option<StepInput> {
        let s = self.inner.next_step(estimate)?;
        self.steps.push(s.clone());
        Some(s)
    }
    fn world_view(&self) -> ekfslam_recorder::WorldView {
        self.inner.world_view()
    }
}

/// A simulated run with everything its source handed to the filter.
pub struct Capture {
    pub steps: Vec<StepInput>,
    pub initial_truth: Option<[f64; 3]>,
    pub landmarks: Vec<(u64, [f64; 2])>,
    pub result: runner::RunResult,
}

/// Runs a simulated scenario and keeps its steps.
pub fn capture(s: &Scenario) -> Result<Capture, AppError> {
    if s.dataset.is_some() {
        return Err(SourceError::Invalid(
            "export writes simulated runs; this scenario replays a data set".into(),
        )
        .into());
    }
    let mut inner = app::make_source(s, s.seed)?;
    let initial_truth = inner.initial_truth();
    let landmarks = inner
        .true_landmarks()
        .iter()
        .map(|(k, v)| (*k, *v))
        .collect();
    let mut tee = Tee {
        inner: inner.as_mut(),
        steps: Vec::new(),
    };
    let result = runner::run(
        s,
        &mut tee,
        RunOptions {
            max_steps: s.steps,
            recorder: None,
            progress: None,
        },
    )?;
    Ok(Capture {
        steps: tee.steps,
        initial_truth,
        landmarks,
        result,
    })
}

/// Runs the scenario and writes it in `format` into `out`.
pub fn export(
    scenario: &Path,
    seed: Option<u64>,
    steps: Option<u64>,
    sets: &[Override],
    format: Format,
    out: &Path,
) -> Result<ExportOutcome, AppError> {
    let s = app::load_scenario(scenario, seed, steps, sets)?;
    let c = capture(&s)?;
    crate::output::create_dir(out)?;
    let skipped_without_id = c
        .steps
        .iter()
        .flat_map(|st| &st.sightings)
        .filter(|x| x.id.is_none())
        .count();
    let sightings = c.steps.iter().flat_map(|st| &st.sightings).count() - skipped_without_id;
    let files = match format {
        Format::Utias => write_utias(&c.steps, c.initial_truth, &c.landmarks, out)?,
        Format::Freiburg => write_freiburg(&c.steps, &c.landmarks, out)?,
    };
    Ok(ExportOutcome {
        files,
        steps: c.steps.len(),
        sightings,
        skipped_without_id,
    })
}

fn range_bearing(z: &ekf::Measurement) -> Result<(f64, f64), SourceError> {
    match *z {
        ekf::Measurement::RangeBearing { range, bearing } => Ok((range, bearing)),
        ekf::Measurement::Cartesian { .. } => Err(SourceError::Invalid(
            "both export formats carry range-bearing measurements; set sensor.kind = \"range_bearing\"".into(),
        )),
    }
}

fn subject(id: u64) -> Result<u32, SourceError> {
    u32::try_from(id)
        .ok()
        .and_then(|id| id.checked_add(UTIAS_SUBJECT_OFFSET))
        .ok_or_else(|| {
            SourceError::Invalid(format!(
                "landmark id {id} does not fit a UTIAS subject number"
            ))
        })
}

/// UTIAS: odometry row k at t_k = k·dt holds the control over [t_k, t_{k+1}); measurements are stamped with the time
/// of the scan, the end of their step; a closing zero-velocity row at the last time ends the last interval.
pub fn write_utias(
    steps: &[StepInput],
    initial: Option<[f64; 3]>,
    landmarks: &[(u64, [f64; 2])],
    out: &Path,
) -> Result<Vec<PathBuf>, AppError> {
    let mut odometry = Vec::new();
    let mut measurements = Vec::new();
    let mut groundtruth = Vec::new();
    if let Some([x, y, theta]) = initial {
        groundtruth.push(utias::PoseRow {
            time: 0.0,
            x,
            y,
            theta,
        });
    }
    let mut t_prev = 0.0;
    for st in steps {
        let ekf::Control::Velocity { v, omega, .. } = st.control else {
            return Err(SourceError::Invalid(
                "a simulated run is driven by velocity controls".into(),
            )
            .into());
        };
        odometry.push(utias::OdometryRow {
            time: t_prev,
            v,
            omega,
        });
        for x in st.sightings.iter() {
            let Some(id) = x.id else { continue };
            let (range, bearing) = range_bearing(&x.z)?;
            let barcode = subject(id)? + UTIAS_BARCODE_OFFSET;
            measurements.push(utias::MeasurementRow {
                time: st.time,
                barcode,
                range,
                bearing,
            });
        }
        if let Some([x, y, theta]) = st.true_pose {
            groundtruth.push(utias::PoseRow {
                time: st.time,
                x,
                y,
                theta,
            });
        }
        t_prev = st.time;
    }
    odometry.push(utias::OdometryRow {
        time: t_prev,
        v: 0.0,
        omega: 0.0,
    });
    let mut landmark_rows = Vec::new();
    let mut barcodes = vec![utias::BarcodeRow {
        subject: UTIAS_ROBOT,
        barcode: UTIAS_BARCODE_OFFSET + UTIAS_ROBOT,
    }];
    for (id, p) in landmarks {
        let subject = subject(*id)?;
        landmark_rows.push(utias::LandmarkRow {
            subject,
            x: p[0],
            y: p[1],
            sigma_x: 0.0,
            sigma_y: 0.0,
        });
        barcodes.push(utias::BarcodeRow {
            subject,
            barcode: subject + UTIAS_BARCODE_OFFSET,
        });
    }
    let log = utias::Log {
        robot: UTIAS_ROBOT,
        odometry,
        measurements,
        groundtruth: Some(groundtruth),
        landmarks: landmark_rows,
        barcodes,
        warnings: Vec::new(),
    };
    utias::write(out, &log).map_err(SourceError::from)?;
    Ok(["Odometry", "Measurement", "Groundtruth"]
        .iter()
        .map(|f| out.join(format!("Robot{UTIAS_ROBOT}_{f}.dat")))
        .chain([
            out.join("Landmark_Groundtruth.dat"),
            out.join("Barcodes.dat"),
        ])
        .collect())
}

/// The odometry increments (rotate r1, translate t, rotate r2) of a velocity-model arc: the chord's direction, its
/// length, and the rest of the turn.
pub fn arc_to_odometry(v: f64, omega: f64, dt: f64) -> freiburg::Odometry {
    let dth = omega * dt;
    // Chord of the arc in the start frame: length 2 (v/ω) sin(ω dt / 2) at angle ω dt / 2 (straight line as ω → 0).
    let half = 0.5 * dth;
    let chord = if half.abs() < 1e-9 {
        v * dt * (1.0 - half * half / 6.0)
    } else {
        2.0 * v / omega * half.sin()
    };
    let (rot1, trans) = if chord >= 0.0 {
        (half, chord)
    } else {
        (ekf::wrap_angle(half + std::f64::consts::PI), -chord)
    };
    let rot1 = if trans == 0.0 { 0.0 } else { rot1 };
    freiburg::Odometry {
        rot1,
        trans,
        rot2: ekf::wrap_angle(dth - rot1),
    }
}

pub fn write_freiburg(
    steps: &[StepInput],
    landmarks: &[(u64, [f64; 2])],
    out: &Path,
) -> Result<Vec<PathBuf>, AppError> {
    let mut records = Vec::new();
    for st in steps {
        let ekf::Control::Velocity { v, omega, dt } = st.control else {
            return Err(SourceError::Invalid(
                "a simulated run is driven by velocity controls".into(),
            )
            .into());
        };
        let mut sightings = Vec::new();
        for x in &st.sightings {
            let Some(id) = x.id else { continue };
            let (range, bearing) = range_bearing(&x.z)?;
            let id = u32::try_from(id)
                .map_err(|_| SourceError::Invalid(format!("landmark id {id} is too large")))?;
            sightings.push(freiburg::Sighting {
                id,
                range,
                bearing,
                line: 0,
            });
        }
        records.push(freiburg::Step {
            odometry: arc_to_odometry(v, omega, dt),
            sightings,
            line: 0,
        });
    }
    let world: Vec<freiburg::Landmark> = landmarks
        .iter()
        .map(|(id, p)| {
            u32::try_from(*id)
                .map(|id| freiburg::Landmark {
                    id,
                    x: p[0],
                    y: p[1],
                })
                .map_err(|_| SourceError::Invalid(format!("landmark id {id} is too large")))
        })
        .collect::<Result<_, _>>()?;
    let (w, d) = (out.join("world.dat"), out.join("sensor_data.dat"));
    freiburg::write_world(&w, &world).map_err(SourceError::from)?;
    freiburg::write_sensor_data(&d, &records).map_err(SourceError::from)?;
    Ok(vec![w, d])
}
