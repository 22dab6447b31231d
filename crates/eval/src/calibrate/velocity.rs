//! The velocity motion model of Probabilistic Robotics (table 5.3), the simulator's: one step drives an arc
//! at (v, ω) for dt, then turns in place at a final rate γ. Both odometry fits use this one definition:
//! [`arc_end`] predicts a step's end pose, [`step_with_jacobians`] also linearises it.
//!
//! With h = ω dt/2, the arc's chord has length c = v dt sinc(h) and points along the mid-heading
//! m = θ + h, so x′ = x + c cos m, y′ = y + c sin m, θ′ = θ + (ω + γ) dt.

use nalgebra::Matrix3;

use crate::stats::wrap_angle;

/// sin(a)/a, by its Taylor series near 0.
pub(crate) fn sinc(a: f64) -> f64 {
    if a.abs() < 1e-4 {
        let a2 = a * a;
        1.0 - a2 / 6.0 + a2 * a2 / 120.0
    } else {
        a.sin() / a
    }
}

/// d sinc(a)/da = (a cos a − sin a)/a², by its series −a/3 + a³/30 near 0.
fn dsinc(a: f64) -> f64 {
    if a.abs() < 1e-3 {
        -a / 3.0 + a * a * a / 30.0
    } else {
        (a * a.cos() - a.sin()) / (a * a)
    }
}

/// The arc of one step, without the final rotation: what the end pose and the Jacobians are built from.
struct Arc {
    /// h = ω dt/2.
    half_turn: f64,
    /// c = v dt sinc(h).
    chord: f64,
    /// sin m and cos m of the mid-heading m = θ + h.
    sin_mid: f64,
    cos_mid: f64,
    /// The end pose, θ not wrapped.
    end: [f64; 3],
}

impl Arc {
    fn new(start: [f64; 3], v: f64, omega: f64, dt: f64) -> Self {
        let half_turn = 0.5 * omega * dt;
        let chord = v * dt * sinc(half_turn);
        let (sin_mid, cos_mid) = (start[2] + half_turn).sin_cos();
        Self {
            half_turn,
            chord,
            sin_mid,
            cos_mid,
            end: [
                start[0] + chord * cos_mid,
                start[1] + chord * sin_mid,
                start[2] + omega * dt,
            ],
        }
    }
}

/// The end of the arc at (v, ω) for dt from `start`, without a final rotation (as the simulator's
/// `arc_motion`), the heading wrapped to (−π, π].
pub fn arc_end(start: [f64; 3], v: f64, omega: f64, dt: f64) -> [f64; 3] {
    let [x, y, theta] = Arc::new(start, v, omega, dt).end;
    [x, y, wrap_angle(theta)]
}

/// A nominal step of the velocity model and its Jacobians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepJacobians {
    /// The end pose [x, y, θ] (θ not wrapped, so that it is smooth in the inputs).
    pub end: [f64; 3],
    /// ∂x′/∂x (3×3).
    pub dend_dstart: Matrix3<f64>,
    /// ∂x′/∂(v, ω, γ) (3×3).
    pub dend_dcontrol: Matrix3<f64>,
}

/// The step x′ = f(x, v, ω, γ) at γ = 0 (the end pose of [`arc_end`], θ not wrapped), and its Jacobians:
/// - ∂x′/∂x = [[1, 0, −c sin m], [0, 1, c cos m], [0, 0, 1]];
/// - ∂/∂v: ∂c/∂v = dt sinc(h), so (dt sinc(h) cos m, dt sinc(h) sin m, 0);
/// - ∂/∂ω: ∂c/∂ω = v dt sinc′(h) dt/2 and ∂m/∂ω = dt/2, so
///   (∂c/∂ω cos m − c sin m dt/2, ∂c/∂ω sin m + c cos m dt/2, dt);
/// - ∂/∂γ = (0, 0, dt).
pub fn step_with_jacobians(start: [f64; 3], v: f64, omega: f64, dt: f64) -> StepJacobians {
    let arc = Arc::new(start, v, omega, dt);
    let (chord, s, c) = (arc.chord, arc.sin_mid, arc.cos_mid);
    let dchord_dv = dt * sinc(arc.half_turn);
    let dchord_dw = v * dt * dsinc(arc.half_turn) * 0.5 * dt;
    let half_dt = 0.5 * dt;
    StepJacobians {
        end: arc.end,
        dend_dstart: Matrix3::new(1.0, 0.0, -chord * s, 0.0, 1.0, chord * c, 0.0, 0.0, 1.0),
        dend_dcontrol: Matrix3::new(
            dchord_dv * c,
            dchord_dw * c - chord * s * half_dt,
            0.0,
            dchord_dv * s,
            dchord_dw * s + chord * c * half_dt,
            0.0,
            0.0,
            dt,
            dt,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn step_jacobians_match_central_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(80);
        for i in 0..300 {
            let start = [
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                if i % 5 == 0 {
                    std::f64::consts::PI - 1e-7
                } else {
                    rng.random_range(-3.1..3.1)
                },
            ];
            let v = rng.random_range(-1.5..1.5);
            // ω = 0, ω at the series thresholds of sinc (|h| = 1e-4) and sinc′ (|h| = 1e-3), and general.
            let omega = match i % 4 {
                0 => 0.0,
                1 => 2e-3 * if i % 8 == 1 { 1.0 } else { -1.0 },
                2 => 2e-2,
                _ => rng.random_range(-3.0..3.0),
            };
            let dt = 0.1;
            let gamma = 0.0;
            let f = |x: [f64; 3], u: [f64; 3]| {
                let j = step_with_jacobians(x, u[0], u[1], dt);
                Vector3::new(j.end[0], j.end[1], j.end[2] + u[2] * dt)
            };
            let u = [v, omega, gamma];
            let j = step_with_jacobians(start, v, omega, dt);
            let h = 1e-6;
            for k in 0..3 {
                let (mut xp, mut xm) = (start, start);
                xp[k] += h;
                xm[k] -= h;
                let fd = (f(xp, u) - f(xm, u)) / (2.0 * h);
                let an = j.dend_dstart.column(k);
                assert!(
                    (fd - an).amax() < 1e-8 * (1.0 + an.amax()),
                    "{i} dx{k}: {fd} vs {an}"
                );
                let (mut up, mut um) = (u, u);
                up[k] += h;
                um[k] -= h;
                let fd = (f(start, up) - f(start, um)) / (2.0 * h);
                let an = j.dend_dcontrol.column(k);
                assert!(
                    (fd - an).amax() < 1e-8 * (1.0 + an.amax()),
                    "{i} du{k}: {fd} vs {an}"
                );
            }
        }
    }

    #[test]
    fn the_end_pose_is_the_arc_ends_with_the_heading_unwrapped() {
        let mut rng = ChaCha8Rng::seed_from_u64(81);
        for _ in 0..200 {
            let start = [
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(-3.1..3.1),
            ];
            let (v, omega) = (rng.random_range(-1.5..1.5), rng.random_range(-3.0..3.0));
            let a = arc_end(start, v, omega, 0.1);
            let j = step_with_jacobians(start, v, omega, 0.1);
            assert_eq!(a[0].to_bits(), j.end[0].to_bits());
            assert_eq!(a[1].to_bits(), j.end[1].to_bits());
            assert_eq!(a[2].to_bits(), wrap_angle(j.end[2]).to_bits());
        }
    }
}
