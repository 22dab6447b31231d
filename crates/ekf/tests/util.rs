//! Shared test helpers: the one finite-difference checker, seeded random inputs, a random SLAM run, and
//! tolerance-aware comparisons.

use ekfslam_ekf::{
    Control, DMatrix, Matrix2, Measurement, MeasurementNoise, Observation, Real, Vector2, Vector3,
    models, wrap_angle,
};
use nalgebra::{SMatrix, SVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// `PROPTEST_CASES` when set, else `default` (kept small so the suite stays fast in the dev profile).
pub fn proptest_cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Checks an analytic Jacobian against central finite differences.
///
/// The step is `h = 1e-5 * scale`, `scale` being the characteristic length of the inputs at `x` (1 for ordinary
/// points, the range for a landmark very close to the robot), so the truncation error is ~1e-10 relative. The
/// tolerance, per column, is relative to the magnitude compared plus the rounding error the step amplifies:
/// `1e-6 * max|J_col| + 100 eps max|f| / h`. Output components listed in `angles` are differenced wrapped.
pub fn check_jacobian<const M: usize, const N: usize>(
    f: impl Fn(&SVector<Real, N>) -> SVector<Real, M>,
    x: &SVector<Real, N>,
    analytic: &SMatrix<Real, M, N>,
    scale: Real,
    angles: &[usize],
) -> Result<(), String> {
    let h = 1e-5 * scale;
    let fx = f(x);
    let mut numeric = SMatrix::<Real, M, N>::zeros();
    for i in 0..N {
        let (mut plus, mut minus) = (*x, *x);
        plus[i] += h;
        minus[i] -= h;
        let mut diff = f(&plus) - f(&minus);
        for &a in angles {
            diff[a] = wrap_angle(diff[a]);
        }
        numeric.set_column(i, &(diff / (2.0 * h)));
    }
    // Per column (one input), so that a small derivative beside a large one is still checked.
    let rounding = 100.0 * Real::EPSILON * fx.amax().max(1.0) / h;
    for j in 0..N {
        let (a, n) = (analytic.column(j), numeric.column(j));
        let tol = 1e-6 * a.amax().max(n.amax()) + rounding;
        let err = (a - n).amax();
        if !(err <= tol && err.is_finite()) {
            return Err(format!(
                "Jacobian mismatch in column {j}: {err:e} > tol {tol:e} at x = {x:?}\nanalytic {analytic}numeric {numeric}"
            ));
        }
    }
    Ok(())
}

pub fn random_pose(rng: &mut ChaCha8Rng) -> Vector3<Real> {
    Vector3::new(
        rng.random_range(-10.0..10.0),
        rng.random_range(-10.0..10.0),
        rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    )
}

/// `|a - b|_max <= rel * scale`, with a message naming the worst entry.
pub fn assert_close(a: &DMatrix<Real>, b: &DMatrix<Real>, rel: Real, scale: Real, what: &str) {
    assert_eq!(a.shape(), b.shape(), "{what}: shapes differ");
    let err = (a - b).amax();
    assert!(
        err <= rel * scale,
        "{what}: |a - b| = {err:e} > {rel:e} * {scale:e}"
    );
}

/// Smallest eigenvalue of a symmetric matrix.
pub fn min_eigenvalue(m: &DMatrix<Real>) -> Real {
    m.clone().symmetric_eigenvalues().min()
}

/// The range-bearing noise of a random run: `sigma_r = 0.05 + 0.02 r`, `sigma_bearing = 0.03`.
pub const RANGE_BEARING_NOISE: MeasurementNoise = MeasurementNoise::RangeBearing {
    sigma_range: 0.05,
    sigma_range_per_m: 0.02,
    sigma_bearing: 0.03,
};

/// How observations are produced in a random run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeasurementKind {
    RangeBearing,
    Cartesian,
    /// Alternating by landmark id.
    Mixed,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlKind {
    Velocity,
    Odometry,
    /// The Ackermann car of [`TEST_CAR`], its encoder speed and steering noisy in the truth.
    Car,
}

/// A car sized for the test worlds (a quarter of the Victoria Park car, its laser ahead and to the left).
pub const TEST_CAR: ekfslam_ekf::models::CarGeometry = ekfslam_ekf::models::CarGeometry {
    wheel_base: 0.7,
    encoder_offset: 0.2,
    laser_ahead: 0.9,
    laser_sideways: 0.12,
};

/// The motion noise the filters assume for [`ControlKind::Car`] runs (the truth's noise).
pub const TEST_CAR_NOISE: ekfslam_ekf::MotionNoise = ekfslam_ekf::MotionNoise::Ackermann {
    sigma_speed: 0.05,
    sigma_steering: 0.02,
};

/// A random SLAM world: landmarks scattered around a wandering robot, noisy controls and observations, some
/// clutter and duplicate returns. Deterministic in its seed.
pub struct RandomRun {
    rng: ChaCha8Rng,
    pub landmarks: Vec<Vector2<Real>>,
    pub true_pose: Vector3<Real>,
    pub measurement: MeasurementKind,
    pub control: ControlKind,
    pub max_range: Real,
}

impl RandomRun {
    pub fn new(
        seed: u64,
        landmarks: usize,
        measurement: MeasurementKind,
        control: ControlKind,
    ) -> Self {
        let mut rng = rng(seed);
        let landmarks = (0..landmarks)
            .map(|_| Vector2::new(rng.random_range(-8.0..8.0), rng.random_range(-8.0..8.0)))
            .collect();
        Self {
            rng,
            landmarks,
            true_pose: Vector3::zeros(),
            measurement,
            control,
            max_range: 6.0,
        }
    }

    /// The next control; the truth moves by it plus noise.
    pub fn control(&mut self) -> Control {
        let noise = Normal::new(0.0, 1.0).expect("unit normal");
        // steer back towards the origin when far out, so that landmarks keep being re-observed
        let home = (-self.true_pose.y).atan2(-self.true_pose.x) - self.true_pose.z;
        let turn = if self.true_pose.xy().norm() > 6.0 {
            0.8 * wrap_angle(home).signum()
        } else {
            0.0
        };
        match self.control {
            ControlKind::Velocity => {
                let v = self.rng.random_range(0.0..1.5);
                let omega = self.rng.random_range(-0.6..0.6) + turn;
                let dt = self.rng.random_range(0.1..0.5);
                let (nv, nw) = (
                    0.05 * noise.sample(&mut self.rng),
                    0.02 * noise.sample(&mut self.rng),
                );
                self.true_pose =
                    models::velocity_motion(&self.true_pose, v + nv, omega + nw, 0.0, dt).pose;
                Control::Velocity { v, omega, dt }
            }
            ControlKind::Odometry => {
                let rot1 = self.rng.random_range(-0.3..0.3) + 0.3 * turn;
                let trans = self.rng.random_range(0.0..0.6);
                let rot2 = self.rng.random_range(-0.3..0.3);
                let n = [0.01, 0.02, 0.01].map(|s| s * noise.sample(&mut self.rng));
                self.true_pose = models::odometry_motion(
                    &self.true_pose,
                    rot1 + n[0],
                    trans + n[1],
                    rot2 + n[2],
                )
                .pose;
                Control::Odometry { rot1, trans, rot2 }
            }
            ControlKind::Car => {
                let speed = self.rng.random_range(0.0..1.5);
                let steering = self.rng.random_range(-0.3..0.3) + 0.5 * turn;
                let dt = self.rng.random_range(0.1..0.5);
                let (ns, na) = (
                    0.05 * noise.sample(&mut self.rng),
                    0.02 * noise.sample(&mut self.rng),
                );
                self.true_pose = models::ackermann_motion(
                    &self.true_pose,
                    speed + ns,
                    steering + na,
                    dt,
                    &TEST_CAR,
                )
                .pose;
                Control::Ackermann {
                    speed,
                    steering,
                    dt,
                    car: TEST_CAR,
                }
            }
        }
    }

    fn kind_for(&self, id: u64) -> MeasurementKind {
        match self.measurement {
            MeasurementKind::Mixed if id.is_multiple_of(2) => MeasurementKind::RangeBearing,
            MeasurementKind::Mixed => MeasurementKind::Cartesian,
            kind => kind,
        }
    }

    /// The assumed noise of an observation of the kind, growing with range (and correlated for Cartesian).
    fn noise(kind: MeasurementKind, range: Real) -> Matrix2<Real> {
        match kind {
            MeasurementKind::Cartesian => {
                let s = 0.03 + 0.01 * range;
                Matrix2::new(s * s, 0.3 * s * s, 0.3 * s * s, 1.5 * s * s)
            }
            _ => RANGE_BEARING_NOISE.cov_at(&Vector2::new(range, 0.0)),
        }
    }

    /// Observations of the landmarks in range (each with probability 0.8), noisy as their `cov` says, plus
    /// sometimes a clutter return without id and a duplicate of the first observation.
    pub fn observe(&mut self) -> Vec<Observation> {
        let noise = Normal::new(0.0, 1.0).expect("unit normal");
        let mut out = Vec::new();
        for (id, m) in self.landmarks.clone().iter().enumerate() {
            let id = id as u64 + 1;
            let range = (m - self.true_pose.xy()).norm();
            if range > self.max_range || range < 0.2 || !self.rng.random_bool(0.8) {
                continue;
            }
            let kind = self.kind_for(id);
            let cov = Self::noise(kind, range);
            let l = cov.cholesky().expect("noise is SPD").l();
            let e = l * Vector2::new(noise.sample(&mut self.rng), noise.sample(&mut self.rng));
            let z = match kind {
                MeasurementKind::Cartesian => {
                    let z = models::cartesian(&self.true_pose, m).z + e;
                    Measurement::Cartesian { x: z.x, y: z.y }
                }
                _ => {
                    let z = models::range_bearing(&self.true_pose, m).z + e;
                    Measurement::RangeBearing {
                        range: z.x,
                        bearing: z.y,
                    }
                }
            };
            // The drawn noise is evaluated at the true range; the filter gets the range-dependent model and
            // evaluates it itself (Cartesian noise is a fixed matrix per observation).
            let noise = match kind {
                MeasurementKind::Cartesian => MeasurementNoise::Fixed(cov),
                _ => RANGE_BEARING_NOISE,
            };
            out.push(Observation {
                id: Some(id),
                z,
                noise,
            });
        }
        if self.rng.random_bool(0.2) {
            let cov = Self::noise(MeasurementKind::RangeBearing, 2.0);
            out.push(Observation {
                id: None,
                z: Measurement::RangeBearing {
                    range: 2.0,
                    bearing: 0.3,
                },
                noise: cov.into(),
            });
        }
        if self.rng.random_bool(0.1)
            && let Some(first) = out.first().copied()
        {
            out.push(first);
        }
        // shuffle a little so that new and re-observed landmarks interleave
        if out.len() > 1 && self.rng.random_bool(0.5) {
            out.reverse();
        }
        out
    }

    pub fn true_landmark(&self, id: u64) -> Option<Vector2<Real>> {
        self.landmarks.get((id as usize).checked_sub(1)?).copied()
    }
}
