//! The α1…α6 of the velocity model by maximum likelihood over short windows of consecutive steps, with
//! the ground truth's own jitter as an optional nuisance parameter.
//!
//! Why windows: real ground truth jitters (Vicon: millimetres, milliradians), and over one 0.02 s step the
//! robot moves a few millimetres, so inverting single steps ([`super::motion::fit_velocity_alphas`])
//! measures the jitter, not the odometry. Over a window of k steps the motion noise grows with k while the
//! jitter of the two end poses does not, which tells them apart.
//!
//! **Model.** A window starts at the true pose x₀ and applies the (scaled) commands uᵢ = (vᵢ, ωᵢ) for dtᵢ,
//! i = 1…k. Each step is perturbed by nᵢ = (ε_v, ε_ω, ε_γ) ~ N(0, Mᵢ), Mᵢ = diag(α1 vᵢ² + α2 ωᵢ²,
//! α3 vᵢ² + α4 ωᵢ², α5 vᵢ² + α6 ωᵢ²) (Probabilistic Robotics table 5.3). To first order in the noise, the
//! end pose misses the noise-free prediction x̂ₖ by r = Σᵢ Bᵢ nᵢ, with Bᵢ = Gₖ⋯Gᵢ₊₁ Vᵢ, where Gᵢ = ∂x′/∂x and
//! Vᵢ = ∂x′/∂(v, ω, γ) are the Jacobians of step i at the nominal path ([`step_with_jacobians`]). So
//! r ~ N(0, S) with S = Σⱼ αⱼ Aⱼ, Aⱼ = Σᵢ xᵢⱼ bᵢ꜀ bᵢ꜀ᵀ (b꜀ the column of B for the channel c of αⱼ, xᵢⱼ = vᵢ²
//! or ωᵢ²). Truth jitter, when fitted, adds independent noise of variance σ²_p (each position axis) and
//! σ²_θ (heading) to the observed start and end poses: A₇ = Φ D_p Φᵀ + D_p, A₈ = Φ D_θ Φᵀ + D_θ with
//! Φ = Gₖ⋯G₁ (the start pose's error carried through the window), D_p = diag(1, 1, 0), D_θ = diag(0, 0, 1).
//!
//! **Fit.** The log-likelihood of independent windows, L = −½ Σ_w (ln det S_w + r_wᵀ S_w⁻¹ r_w), is
//! maximised over θ ≥ 0 by Fisher scoring for a covariance linear in θ: g_j = ½ Σ (yᵀ Aⱼ y − tr(S⁻¹ Aⱼ)),
//! y = S⁻¹ r, and I_jl = ½ Σ tr(S⁻¹ Aⱼ S⁻¹ A_l), with a bound-constrained active set (a step that would
//! make a parameter negative stops at 0 and holds it there; a held parameter is released when its gradient
//! turns positive) and step halving so that L never decreases. Standard errors are √diag(I⁻¹) over the
//! parameters not at 0. Adjacent windows share a boundary pose, so with jitter their residuals correlate:
//! the estimate stays consistent but its standard errors are then approximate.
//!
//! **Linearisation point.** Each step's Jacobians are taken at the step's observed start pose, with the
//! speed actually driven (v̂ from the chord, [`recover_control`]) and the commanded turn rate. The sideways
//! miss of an arc is (driven speed) × (turn-rate error): a product of two noises, which a linearisation at
//! the commanded speed misses, badly so for slow arcs and turns in place (where it would claim no sideways
//! spread at all, and windows came out with a mean rᵀS⁻¹r of 5.6 instead of 3 in the tests); given the
//! driven speed it is linear in the turn-rate error. The commanded turn rate keeps the along-track
//! direction that of the nominal chord.
//!
//! The first-order model is accurate while the per-window noise is small (errors in heading of a few
//! degrees); windows are formed within runs of chained steps (each step's start equal to the previous
//! step's end), so that a caller can drop steps (bumps) without a window spanning the gap.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::calibrate::motion::{MotionStep, OdometryScale, recover_control, validate};
pub use crate::calibrate::velocity::{StepJacobians, step_with_jacobians};
use crate::error::EvalError;
use crate::stats::wrap_angle;

/// How the windows are formed and what is fitted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowConfig {
    /// Steps per window (≥ 1).
    pub steps_per_window: usize,
    /// Whether to fit the ground truth's jitter (position and heading variances) besides the α.
    pub fit_truth_jitter: bool,
}

/// The windowed α fit.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowAlphaFit {
    /// α1…α6, each ≥ 0.
    pub alphas: [f64; 6],
    /// The truth jitter's variances [position per axis (m²), heading (rad²)], when fitted.
    pub truth_jitter: Option<[f64; 2]>,
    /// Standard errors of α1…α6 and of the two jitter variances; `None` for a parameter at 0 or not
    /// fitted.
    pub standard_errors: [Option<f64>; 8],
    /// Windows used.
    pub windows: usize,
    /// Windows left out because no noise reaches their residual at all (a robot parked throughout,
    /// without jitter fitted).
    pub degenerate_windows: usize,
    /// Steps in no window (a chained run's remainder shorter than a window).
    pub unused_steps: usize,
    /// Share of windows whose rᵀ S⁻¹ r exceeds χ²₃(0.99): about 1 % when the model fits. (The mean of
    /// rᵀ S⁻¹ r is not reported: at the ML fit of a covariance linear in θ it is exactly 3.)
    pub share_beyond_chi2_99: f64,
    /// Scoring iterations done.
    pub iterations: usize,
    /// Whether the scoring converged before its cap of 1000 iterations.
    pub converged: bool,
}

/// One window: its residual and its covariance S = `fixed` + Σⱼ θⱼ `coefficients[j]`.
///
/// `fixed` is the projector onto the directions no parameter reaches (a turn in place moves the robot
/// along its heading only, so the sideways direction has no noise), and the residual is projected off
/// them: there the likelihood is that of the reachable directions alone (the pseudo-determinant), and
/// the model says the residual is zero.
#[derive(Clone, Debug)]
pub(crate) struct Window {
    pub residual: Vector3<f64>,
    pub fixed: Matrix3<f64>,
    pub coefficients: Vec<Matrix3<f64>>,
}

/// The windows of `steps` (module doc) and the counts of degenerate windows and unused steps.
pub(crate) fn build_windows(
    steps: &[MotionStep],
    scale: &OdometryScale,
    config: WindowConfig,
) -> (Vec<Window>, usize, usize) {
    let k = config.steps_per_window;
    let mut windows = Vec::new();
    let (mut degenerate, mut unused) = (0, 0);
    let mut run_start = 0;
    for i in 1..=steps.len() {
        if i < steps.len() && steps[i].start == steps[i - 1].end {
            continue;
        }
        let run = &steps[run_start..i];
        for chunk in run.chunks(k) {
            if chunk.len() < k {
                unused += chunk.len();
            } else {
                match window(chunk, scale, config.fit_truth_jitter) {
                    Some(w) => windows.push(w),
                    None => degenerate += 1,
                }
            }
        }
        run_start = i;
    }
    (windows, degenerate, unused)
}

fn window(chunk: &[MotionStep], scale: &OdometryScale, jitter: bool) -> Option<Window> {
    let mut pose = chunk[0].start;
    let mut jacobians = Vec::with_capacity(chunk.len());
    for s in chunk {
        let (v, w) = (scale.scale_v * s.v, scale.scale_omega * s.omega);
        let nominal = step_with_jacobians(pose, v, w, s.dt);
        // Linearised along the observed path, with the chord length actually driven: see the module doc.
        let actual_v = recover_control(s).v;
        let j = step_with_jacobians(s.start, actual_v, w, s.dt);
        pose = nominal.end;
        jacobians.push((j, v * v, w * w));
    }
    let end = chunk[chunk.len() - 1].end;
    let residual = Vector3::new(
        end[0] - pose[0],
        end[1] - pose[1],
        wrap_angle(end[2] - pose[2]),
    );
    let mut coefficients = vec![Matrix3::zeros(); if jitter { 8 } else { 6 }];
    let mut carry: Matrix3<f64> = Matrix3::identity(); // Gₖ⋯Gᵢ₊₁
    for (j, v2, w2) in jacobians.iter().rev() {
        let b: Matrix3<f64> = carry * j.dend_dcontrol;
        for channel in 0..3 {
            let col = b.column(channel);
            let outer = col * col.transpose();
            coefficients[2 * channel] += outer * *v2;
            coefficients[2 * channel + 1] += outer * *w2;
        }
        carry *= j.dend_dstart;
    }
    if jitter {
        let dp = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0));
        let dt = Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, 1.0));
        coefficients[6] = carry * dp * carry.transpose() + dp;
        coefficients[7] = carry * dt * carry.transpose() + dt;
    }
    // The directions that all parameters together leave without spread.
    let total: Matrix3<f64> = coefficients.iter().sum();
    let eigen = total.symmetric_eigen();
    let hi = eigen.eigenvalues.max();
    if hi.is_nan() || hi <= 0.0 {
        return None;
    }
    let mut fixed = Matrix3::zeros();
    for (k, &lambda) in eigen.eigenvalues.iter().enumerate() {
        if lambda <= 1e-10 * hi {
            let u = eigen.eigenvectors.column(k);
            fixed += u * u.transpose();
        }
    }
    Some(Window {
        residual: residual - fixed * residual,
        fixed,
        coefficients,
    })
}

fn covariance(w: &Window, theta: &[f64]) -> Matrix3<f64> {
    w.coefficients
        .iter()
        .zip(theta)
        .fold(w.fixed, |s, (a, t)| s + a * *t)
}

fn log_likelihood(windows: &[Window], theta: &[f64]) -> f64 {
    let mut sum = 0.0;
    for w in windows {
        let Some(chol) = covariance(w, theta).cholesky() else {
            return f64::NEG_INFINITY;
        };
        let y = chol.solve(&w.residual);
        sum -= 0.5 * (chol.determinant().ln() + w.residual.dot(&y));
    }
    if sum.is_nan() { f64::NEG_INFINITY } else { sum }
}

/// Gradient and expected information at θ (`None` when some S is not positive definite).
fn score_and_information(
    windows: &[Window],
    theta: &[f64],
) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let n = theta.len();
    let mut g = DVector::zeros(n);
    let mut info = DMatrix::zeros(n, n);
    for w in windows {
        let chol = covariance(w, theta).cholesky()?;
        let y = chol.solve(&w.residual);
        let p: Vec<Matrix3<f64>> = w.coefficients.iter().map(|a| chol.solve(a)).collect();
        for j in 0..n {
            g[j] += 0.5 * ((w.coefficients[j] * y).dot(&y) - p[j].trace());
            for l in j..n {
                let v = 0.5 * (p[j] * p[l]).trace();
                info[(j, l)] += v;
                if l != j {
                    info[(l, j)] += v;
                }
            }
        }
    }
    Some((g, info))
}

/// √diag(I⁻¹) over the parameters > 0 of θ, at θ.
pub(crate) fn window_standard_errors(windows: &[Window], theta: &[f64]) -> Vec<Option<f64>> {
    let free: Vec<usize> = (0..theta.len()).filter(|&j| theta[j] > 0.0).collect();
    let mut out = vec![None; theta.len()];
    let Some((_, info)) = score_and_information(windows, theta) else {
        return out;
    };
    let sub = info.select_rows(&free).select_columns(&free);
    if let Some(inv) = sub.try_inverse() {
        for (k, &j) in free.iter().enumerate() {
            out[j] = Some(inv[(k, k)].sqrt());
        }
    }
    out
}

/// Solves I_FF d = g_F with I scaled to a unit diagonal first (the parameters differ by orders of
/// magnitude).
fn scoring_step(g: &DVector<f64>, info: &DMatrix<f64>, free: &[usize]) -> Option<DVector<f64>> {
    let sub = info.select_rows(free).select_columns(free);
    let gs = g.select_rows(free);
    let d = DVector::from_iterator(free.len(), (0..free.len()).map(|k| sub[(k, k)].sqrt()));
    if d.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return None;
    }
    let scaled = DMatrix::from_fn(free.len(), free.len(), |a, b| sub[(a, b)] / (d[a] * d[b]));
    let x = scaled.cholesky()?.solve(&gs.component_div(&d));
    Some(x.component_div(&d))
}

/// Fits α1…α6 (and the truth jitter) over windows (module doc). Errors: bad steps, a window length of 0,
/// fewer windows than parameters, a singular information matrix.
pub fn fit_velocity_alphas_windowed(
    steps: &[MotionStep],
    scale: &OdometryScale,
    config: WindowConfig,
) -> Result<WindowAlphaFit, EvalError> {
    validate(steps)?;
    if config.steps_per_window == 0 {
        return Err(EvalError::InvalidParameter {
            name: "steps_per_window",
            value: 0.0,
            valid: "at least 1",
        });
    }
    let (windows, degenerate_windows, unused_steps) = build_windows(steps, scale, config);
    let n = if config.fit_truth_jitter { 8 } else { 6 };
    if windows.len() < n {
        return Err(EvalError::TooFew {
            what: "windowed alpha fit: usable windows",
            needed: n,
            got: windows.len(),
        });
    }
    // Start with every parameter at the value that makes the mean predicted rᵀr match the observed one.
    let observed: f64 = windows.iter().map(|w| w.residual.norm_squared()).sum();
    let predicted: f64 = windows
        .iter()
        .map(|w| w.coefficients.iter().map(|a| a.trace()).sum::<f64>())
        .sum();
    let start = if observed > 0.0 {
        observed / predicted
    } else {
        1e-12
    };
    let mut theta = vec![start; n];
    let mut free = vec![true; n];
    let mut current = log_likelihood(&windows, &theta);
    let singular = || EvalError::Degenerate {
        what: "windowed alpha fit",
        reason: "the information matrix is singular: the windows do not tell the parameters apart \
                 (vary the commands: straight, turning, turning in place)"
            .into(),
    };
    let mut iterations = 0;
    let mut converged = false;
    let mut just_released = None;
    while iterations < 1000 {
        iterations += 1;
        let (g, info) = score_and_information(&windows, &theta).ok_or_else(singular)?;
        let active: Vec<usize> = (0..n).filter(|&j| free[j]).collect();
        let step = if active.is_empty() {
            None
        } else {
            Some(scoring_step(&g, &info, &active).ok_or_else(singular)?)
        };
        // Newton decrement gᵀ d: twice the expected gain; converged when it is at rounding level of L.
        let decrement = step
            .as_ref()
            .map_or(0.0, |d| d.dot(&g.select_rows(&active)));
        if decrement < 1e-13 * current.abs().max(1.0) {
            // Converged on the free set: release a held parameter whose gradient points inwards.
            let release = (0..n).filter(|&j| !free[j] && g[j] > 0.0).max_by(|&a, &b| {
                (g[a] * info[(a, a)].recip().sqrt())
                    .total_cmp(&(g[b] * info[(b, b)].recip().sqrt()))
            });
            match release {
                Some(j) => {
                    free[j] = true;
                    just_released = Some(j);
                    continue;
                }
                None => {
                    converged = true;
                    break;
                }
            }
        }
        let Some(d) = step else {
            converged = true;
            break;
        };
        // The longest step along d that keeps every parameter ≥ 0, then halve until L does not drop.
        let mut t_max = 1.0;
        let mut hit = None;
        for (k, &j) in active.iter().enumerate() {
            if d[k] < 0.0 && theta[j] + d[k] < 0.0 {
                let t = theta[j] / -d[k];
                if t < t_max {
                    t_max = t;
                    hit = Some(j);
                }
            }
        }
        if t_max == 0.0
            && let Some(j) = hit
        {
            // Blocked at once by a parameter already at 0: hold it, unless it was just released (then
            // the joint step and its gradient disagree only at rounding level, and this is the optimum).
            free[j] = false;
            if just_released == Some(j) {
                converged = true;
                break;
            }
            continue;
        }
        just_released = None;
        let mut t = t_max;
        let mut accepted = false;
        for _ in 0..60 {
            let mut trial = theta.clone();
            for (k, &j) in active.iter().enumerate() {
                trial[j] = (theta[j] + t * d[k]).max(0.0);
            }
            if t == t_max
                && let Some(j) = hit
            {
                trial[j] = 0.0;
            }
            let value = log_likelihood(&windows, &trial);
            if value > current {
                theta = trial;
                current = value;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted {
            converged = true; // no step along d gains anything: converged at rounding level
            break;
        }
        if t == t_max
            && let Some(j) = hit
        {
            free[j] = false;
        }
    }
    let errors = window_standard_errors(&windows, &theta);
    let chi2 = ChiSquared::new(3.0)
        .map_err(|e| EvalError::Degenerate {
            what: "windowed alpha fit",
            reason: e.to_string(),
        })?
        .inverse_cdf(0.99);
    let beyond = windows
        .iter()
        .filter(|w| {
            covariance(w, &theta)
                .cholesky()
                .is_none_or(|c| w.residual.dot(&c.solve(&w.residual)) > chi2)
        })
        .count();
    let mut standard_errors = [None; 8];
    standard_errors[..n].copy_from_slice(&errors);
    Ok(WindowAlphaFit {
        alphas: [theta[0], theta[1], theta[2], theta[3], theta[4], theta[5]],
        truth_jitter: config.fit_truth_jitter.then(|| [theta[6], theta[7]]),
        standard_errors,
        windows: windows.len(),
        degenerate_windows,
        unused_steps,
        share_beyond_chi2_99: beyond as f64 / windows.len() as f64,
        iterations,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::motion::fit_velocity_alphas;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    const ALPHAS: [f64; 6] = [0.01, 0.002, 0.003, 0.02, 0.001, 0.005];

    /// A plan-like command: straight legs, turns in place, arcs.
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

    /// Chains of `chain` steps from random starts (`chains` of them), the truth perturbed with α, the
    /// observed poses jittered by `jitter` = [σ position per axis, σ heading] (0 for none).
    fn chains(
        alphas: [f64; 6],
        chains: usize,
        chain: usize,
        jitter: [f64; 2],
        seed: u64,
    ) -> Vec<MotionStep> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let dt = 0.1;
        let mut steps = Vec::new();
        for _ in 0..chains {
            let mut truth = [
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(-3.0..3.0),
            ];
            let observe = |p: [f64; 3], rng: &mut ChaCha8Rng| -> [f64; 3] {
                let mut z = || -> f64 { StandardNormal.sample(rng) };
                [
                    p[0] + jitter[0] * z(),
                    p[1] + jitter[0] * z(),
                    wrap_angle(p[2] + jitter[1] * z()),
                ]
            };
            let mut seen = observe(truth, &mut rng);
            for _ in 0..chain {
                let (v, w) = command(&mut rng);
                let (v2, w2) = (v * v, w * w);
                let mut eps = |a: f64, b: f64| -> f64 {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    (a * v2 + b * w2).sqrt() * z
                };
                let (ev, ew, eg) = (
                    eps(alphas[0], alphas[1]),
                    eps(alphas[2], alphas[3]),
                    eps(alphas[4], alphas[5]),
                );
                let j = step_with_jacobians(truth, v + ev, w + ew, dt);
                truth = [j.end[0], j.end[1], wrap_angle(j.end[2] + eg * dt)];
                let next = observe(truth, &mut rng);
                steps.push(MotionStep {
                    v,
                    omega: w,
                    dt,
                    start: seen,
                    end: next,
                });
                seen = next;
            }
        }
        steps
    }

    fn assert_within_four_se(fit: &WindowAlphaFit, truth: &[f64], windows: &[Window]) {
        // Tolerance: 4 asymptotic standard errors of the MLE, from the information at the truth.
        let se = window_standard_errors(windows, truth);
        let mut estimate = fit.alphas.to_vec();
        if let Some(j) = fit.truth_jitter {
            estimate.extend(j);
        }
        for (k, ((est, want), se)) in estimate.iter().zip(truth).zip(&se).enumerate() {
            let se = se.unwrap();
            assert!(
                (est - want).abs() < 4.0 * se,
                "parameter {}: {est} vs {want} (se {se}); {fit:?}",
                k + 1
            );
        }
    }

    #[test]
    fn alphas_over_windows_of_one_and_four_steps() {
        let steps = chains(ALPHAS, 10, 200, [0.0, 0.0], 81);
        for k in [1, 4] {
            let config = WindowConfig {
                steps_per_window: k,
                fit_truth_jitter: false,
            };
            let fit = fit_velocity_alphas_windowed(&steps, &OdometryScale::ONE, config).unwrap();
            assert!(fit.converged && fit.iterations < 100, "{fit:?}");
            assert_eq!(fit.windows * k, steps.len());
            assert_eq!((fit.degenerate_windows, fit.unused_steps), (0, 0));
            let (windows, _, _) = build_windows(&steps, &OdometryScale::ONE, config);
            assert_within_four_se(&fit, &ALPHAS, &windows);
            // 1 % of χ²₃ beyond its 99 % quantile: binomial standard error √(p(1−p)/n).
            let n = fit.windows as f64;
            assert!(
                (fit.share_beyond_chi2_99 - 0.01).abs() < 4.0 * (0.0099 / n).sqrt(),
                "{fit:?}"
            );
        }
    }

    #[test]
    fn a_noise_source_that_is_absent_fits_near_zero() {
        // No final rotation (α5 = α6 = 0): the fit stays non-negative, converges, and puts α5, α6 below
        // 4 standard errors of the case where they are present (a loose bound: the spread of an MLE at the
        // boundary is smaller than there); the other α stay within 4 standard errors.
        let mut alphas = ALPHAS;
        alphas[4] = 0.0;
        alphas[5] = 0.0;
        let steps = chains(alphas, 10, 200, [0.0, 0.0], 84);
        let config = WindowConfig {
            steps_per_window: 2,
            fit_truth_jitter: false,
        };
        let fit = fit_velocity_alphas_windowed(&steps, &OdometryScale::ONE, config).unwrap();
        assert!(
            fit.converged && fit.alphas.iter().all(|&a| a >= 0.0),
            "{fit:?}"
        );
        let (windows, _, _) = build_windows(&steps, &OdometryScale::ONE, config);
        let se = window_standard_errors(&windows, &ALPHAS);
        for k in 0..6 {
            let se = se[k].unwrap();
            assert!(
                (fit.alphas[k] - alphas[k]).abs() < 4.0 * se,
                "α{}: {fit:?}",
                k + 1
            );
        }
    }

    #[test]
    fn truth_jitter_is_told_apart_from_motion_noise() {
        // Independent 5-step chains (one window each, so windows share no jittered pose), with 3 mm and
        // 5 mrad of jitter on every observed pose.
        let jitter = [0.003, 0.005];
        let steps = chains(ALPHAS, 1000, 5, jitter, 82);
        let config = WindowConfig {
            steps_per_window: 5,
            fit_truth_jitter: true,
        };
        let fit = fit_velocity_alphas_windowed(&steps, &OdometryScale::ONE, config).unwrap();
        assert_eq!(fit.windows, 1000);
        let (windows, _, _) = build_windows(&steps, &OdometryScale::ONE, config);
        let mut truth = ALPHAS.to_vec();
        truth.extend([jitter[0] * jitter[0], jitter[1] * jitter[1]]);
        assert_within_four_se(&fit, &truth, &windows);
        // Inverting single steps instead measures the jitter: α4 (turn-rate noise per ω²) comes out
        // several times too large.
        let per_step = fit_velocity_alphas(&steps, &OdometryScale::ONE).unwrap();
        assert!(per_step.alphas[3] > 3.0 * ALPHAS[3], "{per_step:?}");
    }

    #[test]
    fn windows_do_not_span_gaps_and_parked_windows_are_left_out() {
        let mut steps = chains(ALPHAS, 2, 10, [0.0, 0.0], 83);
        // Drop step 3 (a bump): the first chain becomes runs of 3 and 6 steps.
        steps.remove(3);
        let config = WindowConfig {
            steps_per_window: 4,
            fit_truth_jitter: false,
        };
        let (windows, degenerate, unused) = build_windows(&steps, &OdometryScale::ONE, config);
        // Runs 3, 6, 10: windows 0 + 1 + 2, unused 3 + 2 + 2.
        assert_eq!((windows.len(), degenerate, unused), (3, 0, 7));
        // A parked window: no command, so no noise can reach r.
        let parked = vec![
            MotionStep {
                v: 0.0,
                omega: 0.0,
                dt: 0.1,
                start: [0.0; 3],
                end: [0.0; 3],
            };
            4
        ];
        let (windows, degenerate, _) = build_windows(&parked, &OdometryScale::ONE, config);
        assert_eq!((windows.len(), degenerate), (0, 1));
        assert!(matches!(
            fit_velocity_alphas_windowed(&parked, &OdometryScale::ONE, config),
            Err(EvalError::TooFew { .. })
        ));
        let zero = WindowConfig {
            steps_per_window: 0,
            ..config
        };
        assert!(matches!(
            fit_velocity_alphas_windowed(&steps, &OdometryScale::ONE, zero),
            Err(EvalError::InvalidParameter { .. })
        ));
    }
}
