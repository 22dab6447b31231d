//! Odometry calibration against ground truth: the systematic scale of the commanded (v, ω), the velocity
//! model's noise α1…α6 by maximum likelihood, and an additive R as the alternative.
//!
//! Every estimator works on [`MotionStep`]s: the command of one prediction step and the true poses at its
//! start and end. The true increment is inverted into the control that would have produced it under the
//! velocity model of Probabilistic Robotics (table 5.3; the simulator's model): an arc at (v̂, ω̂) for dt,
//! then a final rotation γ̂·dt ([`recover_control`]). The residuals of (v̂, ω̂, γ̂) against the scaled command
//! are what the noise is fitted to.
//!
//! A time offset between odometry and ground truth is fitted in whole steps ([`fit_time_offset`]): the
//! commands are paired with the increments k steps later, for each k in a range, and the k whose scale fit
//! leaves the least unexplained is kept.
//!
//! Single steps suit ground truth that is exact (the simulator's). Real ground truth jitters by more than a
//! short step moves; [`super::window`] fits the α over windows of several steps, with the jitter as a
//! parameter of its own. Not done: sub-step time offsets. Steps in which the robot bumped into something
//! are not the model's; the caller leaves them out.

use crate::calibrate::ml::{Link, fit};
pub use crate::calibrate::velocity::arc_end;
use crate::calibrate::velocity::sinc;
use crate::error::EvalError;
use crate::stats::{rms, wrap_angle};

/// One prediction step: the command and the true poses `[x, y, θ]` before and after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionStep {
    /// Commanded speed (m/s).
    pub v: f64,
    /// Commanded turn rate (rad/s).
    pub omega: f64,
    /// Duration (s), > 0.
    pub dt: f64,
    /// True pose at the start.
    pub start: [f64; 3],
    /// True pose at the end.
    pub end: [f64; 3],
}

/// The control that produces a step's true increment under the velocity model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecoveredControl {
    /// Speed along the arc, v̂.
    pub v: f64,
    /// Turn rate of the arc, ω̂; `None` when the robot did not move (no chord, so ω̂ and γ̂ cannot be told
    /// apart).
    pub omega: Option<f64>,
    /// Final rotation rate γ̂ (`None` with `omega`).
    pub gamma: Option<f64>,
    /// Total heading rate wrap(θ_end − θ_start)/dt = ω̂ + γ̂.
    pub heading_rate: f64,
}

/// Inverts a step's true increment into (v̂, ω̂, γ̂).
///
/// In the start frame the displacement (bₓ, bᵧ) is the chord of the arc: its direction is β = ω̂ dt/2 and
/// its length |v̂| dt sinc(β). So ω̂ = 2β/dt, v̂ = ±|b| / (dt sinc β) and γ̂ = wrap(Δθ − ω̂ dt)/dt. A chord
/// pointing backwards (bₓ < 0) is a reversing arc: β is taken from the reversed chord and v̂ < 0. This
/// assumes |ω̂ dt| < π per step (a turn of less than half a circle), true at any sensible rate.
pub fn recover_control(step: &MotionStep) -> RecoveredControl {
    let [x0, y0, th0] = step.start;
    let (s, c) = th0.sin_cos();
    let (dx, dy) = (step.end[0] - x0, step.end[1] - y0);
    let (bx, by) = (c * dx + s * dy, -s * dx + c * dy);
    let dtheta = wrap_angle(step.end[2] - th0);
    let heading_rate = dtheta / step.dt;
    let length = bx.hypot(by);
    if length == 0.0 {
        return RecoveredControl {
            v: 0.0,
            omega: None,
            gamma: None,
            heading_rate,
        };
    }
    let (sign, beta) = if bx >= 0.0 {
        (1.0, by.atan2(bx))
    } else {
        (-1.0, (-by).atan2(-bx))
    };
    let omega = 2.0 * beta / step.dt;
    RecoveredControl {
        v: sign * length / (step.dt * sinc(beta)),
        omega: Some(omega),
        gamma: Some(wrap_angle(dtheta - omega * step.dt) / step.dt),
        heading_rate,
    }
}

pub(crate) fn validate(steps: &[MotionStep]) -> Result<(), EvalError> {
    for (index, s) in steps.iter().enumerate() {
        let values = [s.v, s.omega, s.dt, s.start[0], s.start[1], s.start[2]];
        if values.iter().chain(&s.end).any(|v| !v.is_finite()) {
            return Err(EvalError::NonFinite {
                what: "motion steps",
                index,
            });
        }
        if s.dt <= 0.0 {
            return Err(EvalError::InvalidParameter {
                name: "motion step dt",
                value: s.dt,
                valid: "a duration > 0",
            });
        }
    }
    Ok(())
}

/// The systematic scale of the odometry: the true speed is `scale_v`·v and the true turn rate
/// `scale_omega`·ω, on average.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryScale {
    /// Least squares of v̂ on v through the origin: Σ v v̂ / Σ v².
    pub scale_v: f64,
    /// Least squares of the heading rate (ω̂ + γ̂) on ω: Σ ω h / Σ ω². The heading rate rather than ω̂,
    /// because it is measured well even on short chords; γ̂ has zero mean in the model.
    pub scale_omega: f64,
    /// RMS of v̂ − v and of v̂ − scale_v·v.
    pub rms_v: [f64; 2],
    /// RMS of h − ω and of h − scale_omega·ω.
    pub rms_omega: [f64; 2],
    /// Steps used.
    pub steps: usize,
}

impl OdometryScale {
    /// No correction.
    pub const ONE: OdometryScale = OdometryScale {
        scale_v: 1.0,
        scale_omega: 1.0,
        rms_v: [0.0; 2],
        rms_omega: [0.0; 2],
        steps: 0,
    };
}

/// Fits [`OdometryScale`]. Errors: non-finite values or dt ≤ 0, no step with a commanded speed or turn
/// rate (that scale is undetermined).
pub fn fit_odometry_scale(steps: &[MotionStep]) -> Result<OdometryScale, EvalError> {
    validate(steps)?;
    let recovered: Vec<RecoveredControl> = steps.iter().map(recover_control).collect();
    let through_origin = |pairs: &mut dyn Iterator<Item = (f64, f64)>, what: &'static str| {
        let (sxy, sxx) = pairs.fold((0.0, 0.0), |(sxy, sxx), (x, y)| (sxy + x * y, sxx + x * x));
        if sxx > 0.0 {
            Ok(sxy / sxx)
        } else {
            Err(EvalError::Degenerate {
                what,
                reason: "no step commands a non-zero value, so its scale is undetermined".into(),
            })
        }
    };
    let scale_v = through_origin(
        &mut steps.iter().zip(&recovered).map(|(s, r)| (s.v, r.v)),
        "odometry scale of v",
    )?;
    let scale_omega = through_origin(
        &mut steps
            .iter()
            .zip(&recovered)
            .map(|(s, r)| (s.omega, r.heading_rate)),
        "odometry scale of omega",
    )?;
    let residual_rms = |scale: f64, pick: &dyn Fn(&MotionStep, &RecoveredControl) -> (f64, f64)| {
        rms(steps.iter().zip(&recovered).map(|(s, r)| {
            let (command, actual) = pick(s, r);
            actual - scale * command
        }))
    };
    let pick_v = |s: &MotionStep, r: &RecoveredControl| (s.v, r.v);
    let pick_w = |s: &MotionStep, r: &RecoveredControl| (s.omega, r.heading_rate);
    Ok(OdometryScale {
        scale_v,
        scale_omega,
        rms_v: [residual_rms(1.0, &pick_v), residual_rms(scale_v, &pick_v)],
        rms_omega: [
            residual_rms(1.0, &pick_w),
            residual_rms(scale_omega, &pick_w),
        ],
        steps: steps.len(),
    })
}

/// The time offset between commands and ground truth, in whole steps.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeOffset {
    /// The best shift k: the command of step i is paired with the true increment of step i + k (k > 0: the
    /// truth lags the odometry).
    pub shift: i64,
    /// The score of every shift tried, (k, score), ascending k: the fraction of the variance of v̂ and of
    /// the heading rate left unexplained by the scale fit, summed (0 = explained exactly, 2 = nothing).
    pub scores: Vec<(i64, f64)>,
}

/// Fits [`TimeOffset`] over shifts −`max_shift`..=`max_shift`, on `steps` that follow each other in time
/// (each pairs a command with the increment of the same step). Each shift is scored on the steps the
/// shifted pairing overlaps (n − |k|); the smallest score wins (the shift nearest 0 among equals). Errors:
/// those of [`fit_odometry_scale`] for a shift, and `max_shift` leaving fewer than 2 overlapping steps.
pub fn fit_time_offset(steps: &[MotionStep], max_shift: usize) -> Result<TimeOffset, EvalError> {
    validate(steps)?;
    if steps.len() < max_shift + 2 {
        return Err(EvalError::TooFew {
            what: "time offset fit: consecutive steps (max_shift + 2 needed)",
            needed: max_shift + 2,
            got: steps.len(),
        });
    }
    let max = max_shift as i64;
    let mut scores = Vec::new();
    for shift in -max..=max {
        let offset = shift.unsigned_abs() as usize;
        let pairs = steps.len() - offset;
        let shifted: Vec<MotionStep> = (0..pairs)
            .map(|i| {
                let (command, truth) = if shift >= 0 {
                    (&steps[i], &steps[i + offset])
                } else {
                    (&steps[i + offset], &steps[i])
                };
                MotionStep {
                    v: command.v,
                    omega: command.omega,
                    ..*truth
                }
            })
            .collect();
        let fit = fit_odometry_scale(&shifted)?;
        let unexplained = |rms_after: f64, actual: &dyn Fn(&RecoveredControl) -> f64| {
            let power = rms(shifted.iter().map(|s| actual(&recover_control(s))));
            if power > 0.0 {
                (rms_after / power).powi(2)
            } else {
                0.0
            }
        };
        let score = unexplained(fit.rms_v[1], &|r| r.v)
            + unexplained(fit.rms_omega[1], &|r| r.heading_rate);
        scores.push((shift, score));
    }
    let best = scores
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.abs().cmp(&b.0.abs())))
        .map_or(0, |s| s.0);
    Ok(TimeOffset {
        shift: best,
        scores,
    })
}

/// Residual statistics of one channel (v̂, ω̂ or γ̂) under the fitted noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelResiduals {
    /// Steps in the fit (those with a positive regressor; see [`fit_velocity_alphas`]).
    pub count: usize,
    /// Mean residual (a bias the model does not have; should be near 0).
    pub mean: f64,
    /// RMS residual.
    pub rms: f64,
    /// Kurtosis of the normalised residual z = e/s: mean z⁴, 3 for normal residuals (standard error
    /// √(96/count)); much more means heavy tails (outliers, bumps). (The mean of z² is not reported: at the
    /// ML fit of a variance linear in α it is exactly 1, whatever the data.)
    pub kurtosis: f64,
    /// Share of steps with |e| > 3s (0.27 % for normal residuals).
    pub share_beyond_3_sigma: f64,
}

/// The fitted α1…α6 (variances: var_v = α1 v² + α2 ω², var_ω = α3 v² + α4 ω², var_γ = α5 v² + α6 ω²,
/// with v, ω the scaled commands).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaFit {
    /// α1…α6, each ≥ 0.
    pub alphas: [f64; 6],
    /// Asymptotic standard errors; `None` for an α held at 0.
    pub standard_errors: [Option<f64>; 6],
    /// Residuals of v̂, ω̂, γ̂.
    pub channels: [ChannelResiduals; 3],
    /// Steps commanded (0, 0) in which the robot moved or turned all the same: the model gives them zero
    /// variance, so they are left out of the fit; many of them mean the model misses something (drift
    /// while parked, a lagging command: see [`fit_time_offset`]).
    pub unexplained_steps: usize,
}

/// The regressors (v², ω²) of each step, from the scaled command.
fn regressors(steps: &[MotionStep], scale: &OdometryScale) -> Vec<[f64; 2]> {
    steps
        .iter()
        .map(|s| {
            let (v, w) = (scale.scale_v * s.v, scale.scale_omega * s.omega);
            [v * v, w * w]
        })
        .collect()
}

/// Fits α1…α6 by maximum likelihood, channel by channel (the three noises are independent in the model):
/// the residuals v̂ − s_v v, ω̂ − s_ω ω and γ̂ of each step, normal with zero mean and the variance above,
/// fitted with non-negative α ([`crate::calibrate`]'s ML fit, Fisher scoring). Steps whose command is
/// (0, 0) carry no information (zero variance) and are left out, as are, for ω̂ and γ̂, steps without a
/// chord. Errors: bad steps, fewer than 2 usable steps in a channel, a channel no non-negative α explains.
pub fn fit_velocity_alphas(
    steps: &[MotionStep],
    scale: &OdometryScale,
) -> Result<AlphaFit, EvalError> {
    validate(steps)?;
    let x = regressors(steps, scale);
    let recovered: Vec<RecoveredControl> = steps.iter().map(recover_control).collect();
    let residual = |channel: usize, s: &MotionStep, r: &RecoveredControl| -> Option<f64> {
        match channel {
            0 => Some(r.v - scale.scale_v * s.v),
            1 => r.omega.map(|w| w - scale.scale_omega * s.omega),
            _ => r.gamma,
        }
    };
    const NAMES: [&str; 3] = [
        "alpha fit, speed channel (alpha1, alpha2)",
        "alpha fit, turn-rate channel (alpha3, alpha4)",
        "alpha fit, final-rotation channel (alpha5, alpha6)",
    ];
    let mut alphas = [0.0; 6];
    let mut standard_errors = [None; 6];
    let mut channels = [ChannelResiduals {
        count: 0,
        mean: 0.0,
        rms: 0.0,
        kurtosis: 0.0,
        share_beyond_3_sigma: 0.0,
    }; 3];
    for channel in 0..3 {
        let (xs, es): (Vec<[f64; 2]>, Vec<f64>) = steps
            .iter()
            .zip(&recovered)
            .zip(&x)
            .filter(|(_, xi)| xi[0] > 0.0 || xi[1] > 0.0)
            .filter_map(|((s, r), xi)| residual(channel, s, r).map(|e| (*xi, e)))
            .unzip();
        let f = fit(Link::Variance, &xs, &es, NAMES[channel])?;
        alphas[2 * channel..2 * channel + 2].copy_from_slice(&f.params);
        standard_errors[2 * channel..2 * channel + 2].copy_from_slice(&f.standard_errors);
        channels[channel] = channel_residuals(&xs, &es, f.params);
    }
    let unexplained_steps = steps
        .iter()
        .zip(&x)
        .filter(|(s, xi)| xi[0] == 0.0 && xi[1] == 0.0 && s.end != s.start)
        .count();
    Ok(AlphaFit {
        alphas,
        standard_errors,
        channels,
        unexplained_steps,
    })
}

fn channel_residuals(x: &[[f64; 2]], e: &[f64], theta: [f64; 2]) -> ChannelResiduals {
    let n = e.len() as f64;
    let mut fourth = 0.0;
    let mut beyond = 0usize;
    for (xi, &ei) in x.iter().zip(e) {
        let s2 = theta[0] * xi[0] + theta[1] * xi[1];
        if s2 > 0.0 {
            fourth += (ei * ei / s2).powi(2);
            if ei * ei > 9.0 * s2 {
                beyond += 1;
            }
        }
    }
    ChannelResiduals {
        count: e.len(),
        mean: e.iter().sum::<f64>() / n,
        rms: rms(e.iter().copied()),
        kurtosis: fourth / n,
        share_beyond_3_sigma: beyond as f64 / n,
    }
}

/// An additive motion noise R = diag(r_x, r_y, r_θ) per step, the alternative to the α model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdditiveFit {
    /// The diagonal of R: mean squared residual per component (the ML variance of a zero-mean normal).
    pub diagonal: [f64; 3],
    /// Mean residual per component (a bias R does not model).
    pub mean: [f64; 3],
    /// Steps used.
    pub steps: usize,
}

/// Fits [`AdditiveFit`]: the residual of each step is the true end pose minus the arc of the scaled
/// command from the true start pose (world frame, heading wrapped). Errors: bad steps, none given.
pub fn fit_additive_noise(
    steps: &[MotionStep],
    scale: &OdometryScale,
) -> Result<AdditiveFit, EvalError> {
    validate(steps)?;
    if steps.is_empty() {
        return Err(EvalError::TooFew {
            what: "additive noise fit: motion steps",
            needed: 1,
            got: 0,
        });
    }
    let mut sum = [0.0; 3];
    let mut sum_sq = [0.0; 3];
    for s in steps {
        let predicted = arc_end(
            s.start,
            scale.scale_v * s.v,
            scale.scale_omega * s.omega,
            s.dt,
        );
        let r = [
            s.end[0] - predicted[0],
            s.end[1] - predicted[1],
            wrap_angle(s.end[2] - predicted[2]),
        ];
        for k in 0..3 {
            sum[k] += r[k];
            sum_sq[k] += r[k] * r[k];
        }
    }
    let n = steps.len() as f64;
    Ok(AdditiveFit {
        diagonal: sum_sq.map(|v| v / n),
        mean: sum.map(|v| v / n),
        steps: steps.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::ml::standard_errors;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal, StandardNormal};

    /// The end pose of the velocity model with final rotation (the simulator's step, without walls).
    fn model_end(start: [f64; 3], v: f64, w: f64, gamma: f64, dt: f64) -> [f64; 3] {
        let mut end = arc_end(start, v, w, dt);
        end[2] = wrap_angle(start[2] + (w + gamma) * dt);
        end
    }

    /// A plan-like command: straight legs (ω = 0), turns in place (v = 0) and arcs.
    fn command(rng: &mut ChaCha8Rng) -> (f64, f64) {
        match rng.random_range(0..10) {
            0..4 => (rng.random_range(0.2..1.0), 0.0),
            4..6 => (
                0.0,
                rng.random_range(0.3..1.0) * if rng.random() { 1.0 } else { -1.0 },
            ),
            _ => (rng.random_range(-0.5..1.0), rng.random_range(-1.0..1.0)),
        }
    }

    fn random_pose(rng: &mut ChaCha8Rng) -> [f64; 3] {
        [
            rng.random_range(-10.0..10.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        ]
    }

    /// Steps drawn from the model with true scale `scale` (true speed = scale · command) and noise α
    /// (variances from the scaled command).
    fn simulate(alphas: [f64; 6], scale: [f64; 2], n: usize, seed: u64) -> Vec<MotionStep> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let dt = 0.1;
        (0..n)
            .map(|_| {
                let (v, omega) = command(&mut rng);
                let (sv, sw) = (scale[0] * v, scale[1] * omega);
                let (v2, w2) = (sv * sv, sw * sw);
                let mut eps = |a: f64, b: f64| -> f64 {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    (a * v2 + b * w2).sqrt() * z
                };
                let (ev, ew, eg) = (
                    eps(alphas[0], alphas[1]),
                    eps(alphas[2], alphas[3]),
                    eps(alphas[4], alphas[5]),
                );
                let start = random_pose(&mut rng);
                MotionStep {
                    v,
                    omega,
                    dt,
                    start,
                    end: model_end(start, sv + ev, sw + ew, eg, dt),
                }
            })
            .collect()
    }

    #[test]
    fn recover_control_inverts_the_velocity_model() {
        let mut rng = ChaCha8Rng::seed_from_u64(60);
        for i in 0..2000 {
            let start = if i % 10 == 0 {
                [1.0, 2.0, std::f64::consts::PI - 1e-9]
            } else {
                random_pose(&mut rng)
            };
            let v = rng.random_range(-1.5..1.5);
            let w = if i % 7 == 0 {
                0.0
            } else {
                rng.random_range(-3.0..3.0)
            };
            let g = rng.random_range(-0.5..0.5);
            let dt = rng.random_range(0.01..0.5);
            let step = MotionStep {
                v: 0.0,
                omega: 0.0,
                dt,
                start,
                end: model_end(start, v, w, g, dt),
            };
            let r = recover_control(&step);
            // Absolute tolerances scaled by the rates involved (positions up to 10 m lose ~1e-15 m).
            assert!((r.v - v).abs() < 1e-11 / dt, "{i}: {r:?} vs {v}");
            assert!(
                (r.omega.unwrap() - w).abs() < 1e-10 / dt,
                "{i}: {r:?} vs {w}"
            );
            assert!(
                (r.gamma.unwrap() - g).abs() < 1e-10 / dt,
                "{i}: {r:?} vs {g}"
            );
            assert!((r.heading_rate - (w + g)).abs() < 1e-12 / dt);
        }
        let still = MotionStep {
            v: 0.0,
            omega: 1.0,
            dt: 0.1,
            start: [1.0, 1.0, 0.0],
            end: [1.0, 1.0, 0.1],
        };
        let r = recover_control(&still);
        assert_eq!((r.v, r.omega, r.gamma), (0.0, None, None));
        assert!((r.heading_rate - 1.0).abs() < 1e-12);
    }

    #[test]
    fn odometry_scale_is_recovered_within_four_standard_errors() {
        let alphas = [0.01, 0.002, 0.003, 0.02, 0.001, 0.005];
        let scale = [0.92, 0.71];
        let steps = simulate(alphas, scale, 5000, 61);
        let fit = fit_odometry_scale(&steps).unwrap();
        // OLS through the origin with heteroscedastic noise: var(ŝ) = Σ x² σᵢ² / (Σ x²)². The heading
        // rate carries the noise of ω̂ and γ̂.
        let se = |x: &dyn Fn(&MotionStep) -> f64, var: &dyn Fn(f64, f64) -> f64| {
            let (mut num, mut den) = (0.0, 0.0);
            for s in &steps {
                let (v2, w2) = ((scale[0] * s.v).powi(2), (scale[1] * s.omega).powi(2));
                num += x(s).powi(2) * var(v2, w2);
                den += x(s).powi(2);
            }
            num.sqrt() / den
        };
        let se_v = se(&|s| s.v, &|v2, w2| alphas[0] * v2 + alphas[1] * w2);
        let se_w = se(&|s| s.omega, &|v2, w2| {
            (alphas[2] + alphas[4]) * v2 + (alphas[3] + alphas[5]) * w2
        });
        assert!(
            (fit.scale_v - scale[0]).abs() < 4.0 * se_v,
            "{fit:?} se {se_v}"
        );
        assert!(
            (fit.scale_omega - scale[1]).abs() < 4.0 * se_w,
            "{fit:?} se {se_w}"
        );
        assert!(fit.rms_v[1] < fit.rms_v[0] && fit.rms_omega[1] < fit.rms_omega[0]);
    }

    #[test]
    fn alphas_are_recovered_within_four_standard_errors() {
        let alphas = [0.01, 0.002, 0.003, 0.02, 0.001, 0.005];
        let scale = OdometryScale {
            scale_v: 0.92,
            scale_omega: 0.71,
            ..OdometryScale::ONE
        };
        let steps = simulate(alphas, [0.92, 0.71], 6000, 62);
        let fit = fit_velocity_alphas(&steps, &scale).unwrap();
        // Tolerance: 4 asymptotic standard errors of the MLE at the true α, over the steps each channel
        // uses (all of them here: every command is non-zero and every step moves).
        let x = regressors(&steps, &scale);
        for channel in 0..3 {
            let truth = [alphas[2 * channel], alphas[2 * channel + 1]];
            let se = standard_errors(Link::Variance, truth, &x);
            for j in 0..2 {
                let (est, se) = (fit.alphas[2 * channel + j], se[j].unwrap());
                let k = 2 * channel + j;
                assert!(
                    (est - truth[j]).abs() < 4.0 * se,
                    "α{}: {est} vs {} (se {se})",
                    k + 1,
                    truth[j]
                );
            }
            let c = fit.channels[channel];
            assert_eq!(c.count, steps.len());
            let n = c.count as f64;
            assert!((c.kurtosis - 3.0).abs() < 4.0 * (96.0 / n).sqrt(), "{c:?}");
            // 0.27 % beyond 3σ: binomial standard error √(p(1−p)/n).
            let p = 0.0027;
            assert!(
                (c.share_beyond_3_sigma - p).abs() < 4.0 * (p * (1.0 - p) / n).sqrt(),
                "{c:?}"
            );
        }
    }

    #[test]
    fn a_noise_free_channel_fits_alphas_of_zero() {
        // No final rotation: γ̂ is 0 up to rounding (~1e-10 rad/s after dividing by dt), so α5 and α6
        // give a γ̂ spread below 1e-9 rad/s at the largest commands, eight orders below the other channels.
        let steps = simulate([0.01, 0.002, 0.003, 0.02, 0.0, 0.0], [1.0, 1.0], 2000, 63);
        let fit = fit_velocity_alphas(&steps, &OdometryScale::ONE).unwrap();
        assert_eq!(fit.unexplained_steps, 0);
        let spread = (fit.alphas[4] * 1.0 + fit.alphas[5] * 1.0).sqrt();
        assert!(spread < 1e-9, "{fit:?}");
        assert!(fit.channels[0].rms > 1e-2 && fit.channels[1].rms > 1e-2);
        assert!(fit.alphas.iter().all(|&a| a >= 0.0));
    }

    #[test]
    fn parked_steps_that_move_are_counted_not_fitted() {
        let alphas = [0.01, 0.002, 0.003, 0.02, 0.001, 0.005];
        let mut steps = simulate(alphas, [1.0, 1.0], 500, 67);
        let clean = fit_velocity_alphas(&steps, &OdometryScale::ONE).unwrap();
        let parked = |end: [f64; 3]| MotionStep {
            v: 0.0,
            omega: 0.0,
            dt: 0.1,
            start: [1.0, 1.0, 0.0],
            end,
        };
        steps.push(parked([1.0, 1.0, 0.0]));
        steps.push(parked([1.01, 1.0, 0.0]));
        steps.push(parked([1.0, 1.0, 0.02]));
        let fit = fit_velocity_alphas(&steps, &OdometryScale::ONE).unwrap();
        assert_eq!(fit.unexplained_steps, 2);
        assert_eq!(fit.alphas, clean.alphas);
    }

    #[test]
    fn additive_noise_is_recovered_within_four_standard_errors() {
        let mut rng = ChaCha8Rng::seed_from_u64(64);
        let r = [0.004f64, 0.001, 0.0004];
        let noise: Vec<Normal<f64>> = r
            .iter()
            .map(|v| Normal::new(0.0, v.sqrt()).unwrap())
            .collect();
        let n = 5000;
        let steps: Vec<MotionStep> = (0..n)
            .map(|_| {
                let (v, omega) = command(&mut rng);
                let start = random_pose(&mut rng);
                let mut end = arc_end(start, v, omega, 0.1);
                for (coordinate, noise) in end.iter_mut().zip(&noise) {
                    *coordinate += noise.sample(&mut rng);
                }
                end[2] = wrap_angle(end[2]);
                MotionStep {
                    v,
                    omega,
                    dt: 0.1,
                    start,
                    end,
                }
            })
            .collect();
        let fit = fit_additive_noise(&steps, &OdometryScale::ONE).unwrap();
        let n = n as f64;
        for ((&diagonal, &mean), &r) in fit.diagonal.iter().zip(&fit.mean).zip(&r) {
            // Mean of squares of N(0, R): standard error R √(2/n); the mean's: √(R/n).
            assert!((diagonal - r).abs() < 4.0 * r * (2.0 / n).sqrt(), "{fit:?}");
            assert!(mean.abs() < 4.0 * (r / n).sqrt(), "{fit:?}");
        }
    }

    /// A consecutive run whose truth lags the logged commands by `lag` steps: step i executes the command
    /// logged at step i − lag (the first one before that). Commands vary smoothly, as a robot's do.
    fn lagged_run(lag: usize, n: usize, seed: u64) -> Vec<MotionStep> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut commands: Vec<(f64, f64)> = vec![(0.5, 0.0)];
        while commands.len() < n {
            let (v, w) = commands[commands.len() - 1];
            commands.push((
                (v + rng.random_range(-0.1..0.1)).clamp(0.0, 1.0),
                (w + rng.random_range(-0.2..0.2)).clamp(-1.0, 1.0),
            ));
        }
        let noise = Normal::new(0.0, 0.02).unwrap();
        let mut pose = [0.0, 0.0, 0.0];
        (0..n)
            .map(|i| {
                let (v, w) = commands[i.saturating_sub(lag)];
                let start = pose;
                pose = model_end(
                    start,
                    v + noise.sample(&mut rng),
                    w,
                    noise.sample(&mut rng),
                    0.1,
                );
                MotionStep {
                    v: commands[i].0,
                    omega: commands[i].1,
                    dt: 0.1,
                    start,
                    end: pose,
                }
            })
            .collect()
    }

    #[test]
    fn a_time_offset_in_whole_steps_is_found() {
        for lag in [0usize, 3] {
            let steps = lagged_run(lag, 1500, 66 + lag as u64);
            let offset = fit_time_offset(&steps, 5).unwrap();
            assert_eq!(offset.shift, lag as i64, "{offset:?}");
            assert_eq!(offset.scores.len(), 11);
            // The right shift explains clearly more than its neighbours.
            let score = |k: i64| offset.scores.iter().find(|s| s.0 == k).unwrap().1;
            let best = score(lag as i64);
            assert!(score(lag as i64 + 1) > 1.5 * best && score(lag as i64 - 1) > 1.5 * best);
        }
        assert!(matches!(
            fit_time_offset(&lagged_run(0, 5, 1), 4),
            Err(EvalError::TooFew { .. })
        ));
    }

    #[test]
    fn bad_steps_are_error_values() {
        let mut steps = simulate([0.01; 6], [1.0, 1.0], 10, 65);
        steps[3].dt = 0.0;
        assert!(matches!(
            fit_odometry_scale(&steps),
            Err(EvalError::InvalidParameter { .. })
        ));
        steps[3].dt = 0.1;
        steps[5].end[1] = f64::NAN;
        assert_eq!(
            fit_velocity_alphas(&steps, &OdometryScale::ONE),
            Err(EvalError::NonFinite {
                what: "motion steps",
                index: 5
            })
        );
        let parked: Vec<MotionStep> = (0..5)
            .map(|_| MotionStep {
                v: 0.0,
                omega: 0.0,
                dt: 0.1,
                start: [0.0; 3],
                end: [0.0; 3],
            })
            .collect();
        assert!(matches!(
            fit_odometry_scale(&parked),
            Err(EvalError::Degenerate { .. })
        ));
    }
}
