//! `ekfslam export`: a simulated run written as a recorded data set (UTIAS MRCLAM or Freiburg), full precision,
//! with ground truth where the format has it. The run is the same as `ekfslam run` with the same seed (the
//! controller steers on the estimate), so a replay of the export can be compared with the live run.

use std::path::{Path, PathBuf};

use ekfslam_datasets::{freiburg, utias};
use ekfslam_ekf as ekf;

use ekfslam_scenario::RunConfig;

use crate::filter::configured;
use crate::output::{self, OutputError};
use crate::runner::{self, RunError, RunOptions};
use crate::source::{SetupError, Source, StepInput, open_source};

/// What an export cannot do.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("export writes simulated runs; this scenario replays a data set")]
    DataSet,
    #[error(
        "both export formats carry range-bearing measurements; set sensor.kind = \"range_bearing\""
    )]
    Cartesian,
    #[error("a simulated run is driven by velocity controls")]
    NotVelocity,
    #[error("landmark id {id} does not fit a {format} landmark number")]
    IdTooLarge { id: u64, format: &'static str },
    #[error(transparent)]
    Write(#[from] ekfslam_datasets::DatasetError),
    #[error(transparent)]
    Setup(#[from] SetupError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Refuses, before anything runs or is written, a configuration neither format can carry.
pub fn check_exportable(cfg: &RunConfig) -> Result<(), ExportError> {
    let sim = cfg.sim().ok_or(ExportError::DataSet)?;
    match sim.config.sensor.kind {
        ekfslam_sim::MeasurementKind::RangeBearing => Ok(()),
        ekfslam_sim::MeasurementKind::Cartesian => Err(ExportError::Cartesian),
    }
}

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

/// Runs a simulated scenario with its configured filter (the controller steers on its estimate) and keeps its steps.
pub fn capture(s: &RunConfig) -> Result<Capture, ExportError> {
    check_exportable(s)?;
    let mut inner = open_source(s, s.seed)?;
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
    let result = runner::run_filter(
        s,
        &mut tee,
        &configured(s),
        (0, s.seed),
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
pub fn export(cfg: &RunConfig, format: Format, out: &Path) -> Result<ExportOutcome, ExportError> {
    let c = capture(cfg)?;
    output::create_dir(out)?;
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

fn range_bearing(z: &ekf::Measurement) -> Result<(f64, f64), ExportError> {
    match *z {
        ekf::Measurement::RangeBearing { range, bearing } => Ok((range, bearing)),
        ekf::Measurement::Cartesian { .. } => Err(ExportError::Cartesian),
    }
}

fn subject(id: u64) -> Result<u32, ExportError> {
    u32::try_from(id)
        .ok()
        .and_then(|id| id.checked_add(UTIAS_SUBJECT_OFFSET))
        .ok_or(ExportError::IdTooLarge {
            id,
            format: "UTIAS subject",
        })
}

fn freiburg_id(id: u64) -> Result<u32, ExportError> {
    u32::try_from(id).map_err(|_| ExportError::IdTooLarge {
        id,
        format: "Freiburg",
    })
}

/// UTIAS: odometry row k at t_k = k·dt holds the control over [t_k, t_{k+1}); measurements are stamped with the time
/// of the scan, the end of their step; a closing zero-velocity row at the last time ends the last interval.
pub fn write_utias(
    steps: &[StepInput],
    initial: Option<[f64; 3]>,
    landmarks: &[(u64, [f64; 2])],
    out: &Path,
) -> Result<Vec<PathBuf>, ExportError> {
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
            return Err(ExportError::NotVelocity);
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
    utias::write(out, &log)?;
    Ok(["Odometry", "Measurement", "Groundtruth"]
        .iter()
        .map(|f| out.join(format!("Robot{UTIAS_ROBOT}_{f}.dat")))
        .chain([
            out.join("Landmark_Groundtruth.dat"),
            out.join("Barcodes.dat"),
        ])
        .collect())
}

/// Freiburg: one `ODOMETRY` record per step, the increments of its velocity arc
/// ([`ekf::models::arc_to_odometry`]), followed by the step's sightings with ids.
pub fn write_freiburg(
    steps: &[StepInput],
    landmarks: &[(u64, [f64; 2])],
    out: &Path,
) -> Result<Vec<PathBuf>, ExportError> {
    let mut records = Vec::new();
    for st in steps {
        let ekf::Control::Velocity { v, omega, dt } = st.control else {
            return Err(ExportError::NotVelocity);
        };
        let mut sightings = Vec::new();
        for x in &st.sightings {
            let Some(id) = x.id else { continue };
            let (range, bearing) = range_bearing(&x.z)?;
            let id = freiburg_id(id)?;
            sightings.push(freiburg::Sighting {
                id,
                range,
                bearing,
                line: 0,
            });
        }
        records.push(freiburg::Step {
            odometry: {
                let o = ekf::models::arc_to_odometry(v, omega, dt);
                freiburg::Odometry {
                    rot1: o.rot1,
                    trans: o.trans,
                    rot2: o.rot2,
                }
            },
            sightings,
            line: 0,
        });
    }
    let world: Vec<freiburg::Landmark> = landmarks
        .iter()
        .map(|(id, p)| {
            Ok(freiburg::Landmark {
                id: freiburg_id(*id)?,
                x: p[0],
                y: p[1],
            })
        })
        .collect::<Result<_, ExportError>>()?;
    let (w, d) = (out.join("world.dat"), out.join("sensor_data.dat"));
    freiburg::write_world(&w, &world)?;
    freiburg::write_sensor_data(&d, &records)?;
    Ok(vec![w, d])
}
