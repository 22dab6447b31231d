//! `ekfslam calibrate`: what the filter should assume, measured against a source's ground truth.
//!
//! The harness replays the source with the true pose fed to its controller, gathers plain data — each step's
//! command with the true poses around it, each sighting of a labelled landmark with the true pose and the
//! surveyed position — and hands it to `ekfslam-eval`'s estimators: the odometry scale of (v, ω) and a time
//! offset, α1…α6 of the velocity model (per step for exact truth, over windows with the truth's jitter fitted
//! beside them for motion capture), an additive R, the sensor's σ_r0, k_r, σ_b (robust), the sensor floor and
//! dead reckoning. The commands given to the filter are the source's raw ones: a scenario's own
//! `dataset.odometry_scale` and `dataset.odometry_delay_steps` are ignored here, so that the values fitted are the
//! ones to write there. When the time offset fit finds the truth lagging the commands, the log is gathered again
//! with that lag applied, and the scale and noise are fitted to the odometry as the filter will then get it.
//! Motion-capture dropouts never reach the fits: the UTIAS source leaves them out of its truth
//! (`ekfslam_datasets::utias::heading_dropouts`) and says so in its notes.

use std::collections::BTreeMap;

use ekfslam_ekf as ekf;
use ekfslam_eval::calibrate::{motion, sensor, window};
use ekfslam_eval::{EvalError, wrap_angle};
use serde::Serialize;

use ekfslam_scenario::{RunConfig, SourceConfig};

use crate::output::{OutputError, ResultFiles};
use crate::source::{SetupError, SourceError, make_source, open_source};

/// Steps per window for the windowed α fit on motion-capture truth: at 0.02 s, 0.5 s of driving, so that the
/// odometry noise grows well above the Vicon jitter while the first-order model still holds.
const STEPS_PER_WINDOW: usize = 25;
/// Steps per block for the odometry scale on motion-capture truth (1 s at 0.02 s).
const SCALE_BLOCK: usize = 50;
/// Time offsets tried, in whole steps either way.
const MAX_SHIFT: usize = 10;

#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    #[error(transparent)]
    Setup(#[from] SetupError),
    #[error(transparent)]
    Source(#[from] SourceError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(
        "calibrate needs ground truth: the {0} source has no true trajectory (a simulated scenario or a UTIAS log \
         with RobotN_Groundtruth.dat can be calibrated)"
    )]
    NoTruth(&'static str),
    #[error("calibrate: {what}: {error}")]
    Eval {
        what: &'static str,
        error: EvalError,
    },
}

fn eval(what: &'static str) -> impl FnOnce(EvalError) -> CalibrateError {
    move |error| CalibrateError::Eval { what, error }
}

/// The plain data calibration works on.
#[derive(Clone, Debug, Default)]
pub struct CalibrationData {
    /// Chained prediction steps (bumps and steps without truth left out).
    pub motion: Vec<motion::MotionStep>,
    /// Each labelled range-bearing sighting against the truth.
    pub residuals: Vec<sensor::SensorResidual>,
    /// Each landmark's sightings projected with the true pose.
    pub projections: BTreeMap<u64, Vec<[f64; 2]>>,
    pub survey: BTreeMap<u64, [f64; 2]>,
    /// The true start and the true pose after each step, with the command of that step (for dead reckoning).
    pub initial: [f64; 3],
    pub commands: Vec<(f64, f64, f64)>,
    pub truth: Vec<[f64; 3]>,
    /// Steps left out: bumped, or without a true pose.
    pub left_out: usize,
}

/// Replays the source of `cfg` (raw odometry, truth-following controller) and gathers [`CalibrationData`].
pub fn gather(cfg: &RunConfig) -> Result<CalibrationData, CalibrateError> {
    gather_delayed(cfg, 0)
}

/// [`gather`] with the odometry lagging the truth by `delay` rows (UTIAS only; ignored for the simulator, whose
/// commands and truth share one clock).
fn gather_delayed(cfg: &RunConfig, delay: i64) -> Result<CalibrationData, CalibrateError> {
    let mut cfg = cfg.clone();
    match &mut cfg.source {
        SourceConfig::Utias(u) => {
            u.odometry_scale = [1.0, 1.0];
            u.odometry_delay_steps = delay;
        }
        SourceConfig::Freiburg(_) => return Err(CalibrateError::NoTruth("freiburg")),
        SourceConfig::Sim(_) => {}
    }
    let mut source = make_source(&cfg, cfg.seed)?;
    let initial = source
        .initial_truth()
        .ok_or(CalibrateError::NoTruth(cfg.source_name()))?;
    let survey = source.true_landmarks().clone();
    let mut data = CalibrationData {
        initial,
        survey,
        ..CalibrationData::default()
    };
    let mut last = Some(initial);
    let mut k = 0;
    while k < cfg.steps {
        let Some(step) = source.next_step(last.unwrap_or(initial)) else {
            break;
        };
        k += 1;
        let ekf::Control::Velocity { v, omega, dt } = step.control else {
            return Err(CalibrateError::NoTruth(cfg.source_name()));
        };
        let Some(pose) = step.true_pose else {
            data.left_out += 1;
            last = None;
            continue;
        };
        data.commands.push((v, omega, dt));
        data.truth.push(pose);
        match last {
            Some(start) if !step.bumped && dt > 0.0 => data.motion.push(motion::MotionStep {
                v,
                omega,
                dt,
                start,
                end: pose,
            }),
            _ if dt > 0.0 => data.left_out += 1,
            _ => {}
        }
        last = Some(pose);
        for s in &step.sightings {
            let (
                Some(ekfslam_sim::DetectionSource::Landmark(id)),
                ekf::Measurement::RangeBearing { range, bearing },
            ) = (s.truth, s.z)
            else {
                continue;
            };
            let Some(&l) = data.survey.get(&u64::from(id)) else {
                continue;
            };
            let (dx, dy) = (l[0] - pose[0], l[1] - pose[1]);
            let true_range = dx.hypot(dy);
            data.residuals.push(sensor::SensorResidual {
                range: true_range,
                range_error: range - true_range,
                bearing_error: wrap_angle(bearing - wrap_angle(dy.atan2(dx) - pose[2])),
            });
            let a = pose[2] + bearing;
            data.projections
                .entry(u64::from(id))
                .or_default()
                .push([pose[0] + range * a.cos(), pose[1] + range * a.sin()]);
        }
    }
    Ok(data)
}

/// Blocks of `k` chained steps as single steps: the mean command over the block's duration, the true poses at
/// its ends. A block never spans a gap (a step whose start is not the previous step's end).
fn blocks(steps: &[motion::MotionStep], k: usize) -> Vec<motion::MotionStep> {
    let mut out = Vec::new();
    let mut run: Vec<motion::MotionStep> = Vec::new();
    for s in steps {
        if run.last().is_some_and(|p| p.end != s.start) {
            run.clear();
        }
        run.push(*s);
        if run.len() == k {
            let dt: f64 = run.iter().map(|s| s.dt).sum();
            out.push(motion::MotionStep {
                v: run.iter().map(|s| s.v * s.dt).sum::<f64>() / dt,
                omega: run.iter().map(|s| s.omega * s.dt).sum::<f64>() / dt,
                dt,
                start: run[0].start,
                end: s.end,
            });
            run.clear();
        }
    }
    out
}

/// Dead reckoning: odometry alone from the true start, against the truth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DeadReckoning {
    pub scale: [f64; 2],
    pub position_rmse_m: f64,
    pub final_position_error_m: f64,
}

/// Integrates the commands scaled by `scale` with the velocity model (no final rotation).
pub fn dead_reckoning(data: &CalibrationData, scale: [f64; 2]) -> DeadReckoning {
    let mut pose = data.initial;
    let mut sum = 0.0;
    let mut last = 0.0;
    for (&(v, w, dt), t) in data.commands.iter().zip(&data.truth) {
        if dt > 0.0 {
            pose = motion::arc_end(pose, scale[0] * v, scale[1] * w, dt);
        }
        last = (pose[0] - t[0]).hypot(pose[1] - t[1]);
        sum += last * last;
    }
    let n = data.truth.len().max(1) as f64;
    DeadReckoning {
        scale,
        position_rmse_m: (sum / n).sqrt(),
        final_position_error_m: last,
    }
}

/// Everything `calibrate` measured (written as `calibration.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Calibration {
    pub scenario: String,
    pub source: String,
    pub motion_steps: usize,
    pub steps_left_out: usize,
    pub odometry: OdometryReport,
    pub alphas: AlphaReport,
    /// The additive alternative: R = diag(x, y, θ) per step (m², m², rad²), and the residuals' mean.
    pub additive_r: [f64; 3],
    pub additive_mean: [f64; 3],
    pub sensor: SensorReport,
    pub floor: FloorReport,
    pub dead_reckoning: [DeadReckoning; 2],
    pub version: &'static str,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OdometryReport {
    pub scale_v: f64,
    pub scale_omega: f64,
    /// RMS of (v̂ − s·v) and (ω̂ − s·ω) with s = 1 and with the fitted scale.
    pub rms_v: [f64; 2],
    pub rms_omega: [f64; 2],
    /// The time offset (whole steps; > 0: the truth lags the commands) that leaves the least unexplained, and
    /// the score at 0 and at that shift, fitted on the raw log.
    pub time_offset_steps: i64,
    pub time_offset_score: [f64; 2],
    /// Whether the scale and noise above were fitted with that offset applied (`dataset.odometry_delay_steps`).
    pub delay_applied: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlphaReport {
    /// `per_step` (exact truth) or `windowed` (motion capture; `steps_per_window` steps).
    pub method: &'static str,
    pub steps_per_window: usize,
    pub alphas: [f64; 6],
    pub standard_errors: Vec<Option<f64>>,
    /// Windowed: the truth's jitter σ (position per axis, m; heading, rad).
    pub truth_jitter_sigma: Option<[f64; 2]>,
    /// Per step: residual mean and RMS of (v, ω, γ); windowed: the share of windows beyond χ²₃(0.99).
    pub residual_mean: Option<[f64; 3]>,
    pub residual_rms: Option<[f64; 3]>,
    pub share_beyond_chi2_99: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorReport {
    pub measurements: usize,
    pub sigma_range: f64,
    pub sigma_range_per_m: f64,
    pub sigma_bearing_deg: f64,
    /// Asymptotic standard errors of σ_r0, k_r and σ_b (degrees); `None` where a parameter sits at 0.
    pub standard_errors: [Option<f64>; 3],
    pub range_bias_m: f64,
    pub bearing_bias_deg: f64,
    pub range_outlier_share: f64,
    pub bearing_outlier_share: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FloorReport {
    pub rmse_median_m: f64,
    pub rmse_mean_m: f64,
    pub landmarks: usize,
    pub unobserved: Vec<u64>,
}

/// Runs the estimators on gathered data. `exact_truth`: per-step α (the simulator's truth), else windowed with the
/// truth's jitter.
pub fn calibrate(
    data: &CalibrationData,
    exact_truth: bool,
    scenario: &str,
    source: &str,
) -> Result<Calibration, CalibrateError> {
    let motion_steps = &data.motion;
    // Motion-capture truth jitters by more than a 0.02 s step turns: the scale is fitted over blocks of steps, whose
    // true increments stand well above the jitter.
    let scale_steps = if exact_truth {
        motion_steps.clone()
    } else {
        blocks(motion_steps, SCALE_BLOCK)
    };
    let scale = motion::fit_odometry_scale(&scale_steps).map_err(eval("odometry scale"))?;
    let offset = motion::fit_time_offset(motion_steps, MAX_SHIFT).map_err(eval("time offset"))?;
    let score_at = |k: i64| {
        offset
            .scores
            .iter()
            .find(|s| s.0 == k)
            .map_or(f64::NAN, |s| s.1)
    };
    let alphas = if exact_truth {
        let fit = motion::fit_velocity_alphas(motion_steps, &scale).map_err(eval("α fit"))?;
        AlphaReport {
            method: "per_step",
            steps_per_window: 1,
            alphas: fit.alphas,
            standard_errors: fit.standard_errors.to_vec(),
            truth_jitter_sigma: None,
            residual_mean: Some(fit.channels.map(|c| c.mean)),
            residual_rms: Some(fit.channels.map(|c| c.rms)),
            share_beyond_chi2_99: None,
        }
    } else {
        let fit = window::fit_velocity_alphas_windowed(
            motion_steps,
            &scale,
            window::WindowConfig {
                steps_per_window: STEPS_PER_WINDOW,
                fit_truth_jitter: true,
            },
        )
        .map_err(eval("windowed α fit"))?;
        AlphaReport {
            method: "windowed",
            steps_per_window: STEPS_PER_WINDOW,
            alphas: fit.alphas,
            standard_errors: fit.standard_errors.to_vec(),
            truth_jitter_sigma: fit.truth_jitter.map(|j| j.map(f64::sqrt)),
            residual_mean: None,
            residual_rms: None,
            share_beyond_chi2_99: Some(fit.share_beyond_chi2_99),
        }
    };
    let additive = motion::fit_additive_noise(motion_steps, &scale).map_err(eval("additive R"))?;
    let noise = sensor::fit_sensor_noise(&data.residuals, sensor::SensorNoiseConfig::default())
        .map_err(eval("sensor noise"))?;
    let inputs: Vec<sensor::LandmarkProjections<'_>> = data
        .survey
        .iter()
        .map(|(&id, &surveyed)| sensor::LandmarkProjections {
            id,
            surveyed,
            points: data.projections.get(&id).map_or(&[], Vec::as_slice),
        })
        .collect();
    let floor = sensor::sensor_floor(&inputs).map_err(eval("sensor floor"))?;
    let fitted = [scale.scale_v, scale.scale_omega];
    Ok(Calibration {
        scenario: scenario.to_string(),
        source: source.to_string(),
        motion_steps: motion_steps.len(),
        steps_left_out: data.left_out,
        odometry: OdometryReport {
            scale_v: scale.scale_v,
            scale_omega: scale.scale_omega,
            rms_v: scale.rms_v,
            rms_omega: scale.rms_omega,
            time_offset_steps: offset.shift,
            time_offset_score: [score_at(0), score_at(offset.shift)],
            delay_applied: false,
        },
        alphas,
        additive_r: additive.diagonal,
        additive_mean: additive.mean,
        sensor: SensorReport {
            measurements: noise.count,
            sigma_range: noise.range.sigma_r0,
            sigma_range_per_m: noise.range.k_r,
            sigma_bearing_deg: noise.bearing.sigma_b.to_degrees(),
            standard_errors: [
                noise.range.standard_errors[0],
                noise.range.standard_errors[1],
                Some(noise.bearing.standard_error.to_degrees()),
            ],
            range_bias_m: noise.range.screening.bias,
            bearing_bias_deg: noise.bearing.screening.bias.to_degrees(),
            range_outlier_share: noise.range.screening.outlier_share,
            bearing_outlier_share: noise.bearing.screening.outlier_share,
        },
        floor: FloorReport {
            rmse_median_m: floor.rmse_median,
            rmse_mean_m: floor.rmse_mean,
            landmarks: floor.landmarks.len(),
            unobserved: floor.unobserved,
        },
        dead_reckoning: [
            dead_reckoning(data, [1.0, 1.0]),
            dead_reckoning(data, fitted),
        ],
        version: crate::VERSION,
    })
}

/// Gathers and calibrates the scenario of `cfg`: once with the raw odometry; for a data set whose truth lags the
/// commands, again with the fitted lag applied (the lag reported is the first pass's).
pub fn calibrate_config(cfg: &RunConfig) -> Result<Calibration, CalibrateError> {
    let data = gather(cfg)?;
    let exact = matches!(cfg.source, SourceConfig::Sim(_));
    let first = calibrate(&data, exact, &cfg.name, cfg.source_name())?;
    let lag = first.odometry.time_offset_steps;
    if exact || lag == 0 {
        return Ok(first);
    }
    let delayed = gather_delayed(cfg, lag)?;
    let mut c = calibrate(&delayed, exact, &cfg.name, cfg.source_name())?;
    c.odometry.time_offset_steps = lag;
    c.odometry.time_offset_score = first.odometry.time_offset_score;
    c.odometry.delay_applied = true;
    // Dead reckoning is judged on the raw log as well: the unscaled, undelayed odometry is the reference.
    c.dead_reckoning[0] = first.dead_reckoning[0];
    Ok(c)
}

/// `ekfslam calibrate`: the source is set up first (nothing is written for a scenario that cannot start), then
/// calibrated, and `calibration.json` written into `out` when given.
pub fn run(
    cfg: &RunConfig,
    out: Option<&std::path::Path>,
) -> Result<(Calibration, Vec<std::path::PathBuf>), CalibrateError> {
    open_source(cfg, cfg.seed)?;
    let c = calibrate_config(cfg)?;
    let files = match out {
        Some(dir) => {
            let mut f = ResultFiles::create(dir)?;
            f.json("calibration.json", &c)?;
            f.into_paths()
        }
        None => Vec::new(),
    };
    Ok((c, files))
}

/// The ready-to-paste scenario sections.
pub fn scenario_sections(c: &Calibration) -> String {
    let a = c.alphas.alphas;
    let mut s = String::new();
    if c.source == "utias" {
        s.push_str(&format!(
            "[dataset]\nodometry_scale = [{:.4}, {:.4}]\n",
            c.odometry.scale_v, c.odometry.scale_omega
        ));
        if c.odometry.delay_applied {
            s.push_str(&format!(
                "odometry_delay_steps = {}\n",
                c.odometry.time_offset_steps
            ));
        }
        s.push('\n');
    }
    s.push_str(&format!(
        "[filter]\nmotion_noise = \"alphas\"\nalphas = [{:.4e}, {:.4e}, {:.4e}, {:.4e}, {:.4e}, {:.4e}]\n\
         sigma_range = {:.6}\nsigma_range_per_m = {:.6}\nsigma_bearing_deg = {:.4}\n",
        a[0], a[1], a[2], a[3], a[4], a[5],
        c.sensor.sigma_range, c.sensor.sigma_range_per_m, c.sensor.sigma_bearing_deg
    ));
    s
}

/// The residual statistics, one line each.
pub fn format_report(c: &Calibration) -> String {
    let o = &c.odometry;
    let mut s = String::new();
    let mut line = |k: &str, v: String| s.push_str(&format!("  {k:<30} {v}\n"));
    line(
        "motion steps",
        format!("{} ({} left out)", c.motion_steps, c.steps_left_out),
    );
    line(
        "odometry scale (v, ω)",
        format!("{:.4}, {:.4}", o.scale_v, o.scale_omega),
    );
    line(
        "RMS v̂ − s·v (s = 1, fitted)",
        format!("{:.4}, {:.4} m/s", o.rms_v[0], o.rms_v[1]),
    );
    line(
        "RMS ω̂ − s·ω (s = 1, fitted)",
        format!("{:.4}, {:.4} rad/s", o.rms_omega[0], o.rms_omega[1]),
    );
    line(
        "time offset",
        format!(
            "{} steps (score {:.4} at 0, {:.4} there; {})",
            o.time_offset_steps,
            o.time_offset_score[0],
            o.time_offset_score[1],
            if o.delay_applied {
                "applied to the fits below"
            } else {
                "not applied"
            }
        ),
    );
    line(
        "α fit",
        format!(
            "{} ({} steps per window)",
            c.alphas.method, c.alphas.steps_per_window
        ),
    );
    if let Some(j) = c.alphas.truth_jitter_sigma {
        line(
            "truth jitter σ (xy, θ)",
            format!("{:.4} m, {:.4} rad", j[0], j[1]),
        );
    }
    if let Some(share) = c.alphas.share_beyond_chi2_99 {
        line(
            "windows beyond χ²₃(0.99)",
            format!("{:.2} %", 100.0 * share),
        );
    }
    if let (Some(m), Some(r)) = (c.alphas.residual_mean, c.alphas.residual_rms) {
        line(
            "residual mean (v, ω, γ)",
            format!("{:.3e}, {:.3e}, {:.3e}", m[0], m[1], m[2]),
        );
        line(
            "residual RMS (v, ω, γ)",
            format!("{:.3e}, {:.3e}, {:.3e}", r[0], r[1], r[2]),
        );
    }
    line(
        "additive R (x, y, θ)",
        format!(
            "{:.3e}, {:.3e}, {:.3e}",
            c.additive_r[0], c.additive_r[1], c.additive_r[2]
        ),
    );
    let n = &c.sensor;
    line("measurements", n.measurements.to_string());
    line(
        "bias (range, bearing)",
        format!("{:.4} m, {:.3}°", n.range_bias_m, n.bearing_bias_deg),
    );
    line(
        "outliers (range, bearing)",
        format!(
            "{:.2} %, {:.2} %",
            100.0 * n.range_outlier_share,
            100.0 * n.bearing_outlier_share
        ),
    );
    line(
        "sensor floor (median, mean)",
        format!(
            "{:.4} m, {:.4} m over {} landmarks",
            c.floor.rmse_median_m, c.floor.rmse_mean_m, c.floor.landmarks
        ),
    );
    for d in &c.dead_reckoning {
        line(
            &format!("dead reckoning, scale {:.3},{:.3}", d.scale[0], d.scale[1]),
            format!(
                "RMSE {:.3} m, final {:.3} m",
                d.position_rmse_m, d.final_position_error_m
            ),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dead_reckoning_of_exact_commands_has_no_error() {
        let mut data = CalibrationData {
            initial: [1.0, 2.0, 0.3],
            ..CalibrationData::default()
        };
        let mut pose = data.initial;
        for k in 0..50 {
            let (v, w) = (0.5, 0.1 * f64::from(k % 5));
            pose = motion::arc_end(pose, v, w, 0.1);
            data.commands.push((v / 0.9, w / 0.8, 0.1));
            data.truth.push(pose);
        }
        let exact = dead_reckoning(&data, [0.9, 0.8]);
        assert!(
            exact.position_rmse_m < 1e-12 && exact.final_position_error_m < 1e-12,
            "{exact:?}"
        );
        let raw = dead_reckoning(&data, [1.0, 1.0]);
        assert!(raw.final_position_error_m > 0.1, "{raw:?}");
    }
}
