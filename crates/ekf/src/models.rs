//! Motion and measurement models. Each returns its value together with its Jacobians.
//!
//! Conventions: the pose is `(x, y, theta)` in the world frame, `theta` counter-clockwise from the world x axis;
//! `R(theta) = [c -s; s c]` rotates robot-frame vectors into the world. Jacobians are named `d<out>_d<in>`.
//! Equation numbers refer to Thrun, Burgard, Fox, *Probabilistic Robotics* (2005), "PR".

use crate::{Matrix2, Matrix2x3, Matrix3, Real, Vector2, Vector3, wrap_angle};

/// A predicted pose with the Jacobians of the motion model `g(pose, u)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionPrediction {
    /// `g(pose, u)`, heading wrapped.
    pub pose: Vector3<Real>,
    /// `G = dg/dpose`.
    pub dg_dpose: Matrix3<Real>,
    /// `V = dg/du` over the model's three control components.
    pub dg_du: Matrix3<Real>,
}

/// A predicted measurement `h(pose, m)` with its two non-zero Jacobian blocks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementPrediction {
    pub z: Vector2<Real>,
    /// `dh/dpose`, 2x3.
    pub dz_dpose: Matrix2x3<Real>,
    /// `dh/dm`, 2x2.
    pub dz_dlandmark: Matrix2<Real>,
}

/// A landmark position computed from a pose and a measurement (the inverse model) with its Jacobians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandmarkFromMeasurement {
    pub landmark: Vector2<Real>,
    /// `Gr = dm/dpose`, 2x3.
    pub dm_dpose: Matrix2x3<Real>,
    /// `Gz = dm/dz`, 2x2.
    pub dm_dz: Matrix2<Real>,
}

/// Below this `|x|` the sinc functions use their Taylor series (there the closed forms lose digits to
/// cancellation or divide by zero).
const SERIES_BELOW: Real = 0.05;

/// `sin(x) / x`, equal to 1 at 0.
fn sinc(x: Real) -> Real {
    if x.abs() < SERIES_BELOW {
        let x2 = x * x;
        1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0)))
    } else {
        x.sin() / x
    }
}

/// `d sinc / dx = (x cos x - sin x) / x^2`, equal to 0 at 0.
fn sinc_derivative(x: Real) -> Real {
    if x.abs() < SERIES_BELOW {
        // -x/3 + x^3/30 - x^5/840 + x^7/45360, the term-by-term derivative of the series of sinc.
        let x2 = x * x;
        -x / 3.0 * (1.0 - x2 / 10.0 * (1.0 - x2 / 28.0 * (1.0 - x2 / 54.0)))
    } else {
        (x * x.cos() - x.sin()) / (x * x)
    }
}

/// Velocity motion model (PR eq. 5.9, Table 5.3): drive at `v`, turn at `omega` for `dt`, then rotate by
/// `gamma * dt` (the final rotation; zero in the filter's mean, a noise term in the truth).
///
/// The exact arc `x' = x - v/w sin(theta) + v/w sin(theta + w dt)` (and the same for y with cosines) is written
/// as a chord so that it has no `1/w`: with `phi = w dt`, `a = theta + phi/2`, `c = sinc(phi/2)`,
///
/// ```text
/// (x', y') = (x, y) + v dt c (cos a, sin a),        theta' = theta + w dt + gamma dt
/// ```
///
/// since `sin(theta+phi) - sin(theta) = 2 cos(a) sin(phi/2)` and `cos(theta) - cos(theta+phi) =
/// 2 sin(a) sin(phi/2)`. For `w -> 0` it is the straight line, with no case split beyond the series of sinc.
///
/// Jacobians, with `d = (dx, dy) = v dt c (cos a, sin a)` and `d_perp = (-dy, dx)`:
///
/// ```text
/// G = dg/d(x, y, theta) = [1 0 -dy; 0 1 dx; 0 0 1]
/// dg/dv     = (dt c cos a, dt c sin a, 0)
/// dg/dw     = (v dt (dt/2) (c' cos a - c sin a), v dt (dt/2) (c' sin a + c cos a), dt),   c' = sinc'(phi/2)
/// dg/dgamma = (0, 0, dt)
/// ```
///
/// `V = [dg/dv  dg/dw  dg/dgamma]`.
pub fn velocity_motion(
    pose: &Vector3<Real>,
    v: Real,
    omega: Real,
    gamma: Real,
    dt: Real,
) -> MotionPrediction {
    let half_phi = 0.5 * omega * dt;
    let a = pose.z + half_phi;
    let (sin_a, cos_a) = a.sin_cos();
    let c = sinc(half_phi);
    let c_prime = sinc_derivative(half_phi);
    let s = v * dt;
    let dx = s * c * cos_a;
    let dy = s * c * sin_a;
    let predicted = Vector3::new(
        pose.x + dx,
        pose.y + dy,
        wrap_angle(pose.z + (omega + gamma) * dt),
    );
    let dg_dpose = Matrix3::new(1.0, 0.0, -dy, 0.0, 1.0, dx, 0.0, 0.0, 1.0);
    let k = s * 0.5 * dt;
    let dg_du = Matrix3::new(
        dt * c * cos_a,
        k * (c_prime * cos_a - c * sin_a),
        0.0,
        dt * c * sin_a,
        k * (c_prime * sin_a + c * cos_a),
        0.0,
        0.0,
        dt,
        dt,
    );
    MotionPrediction {
        pose: predicted,
        dg_dpose,
        dg_du,
    }
}

/// `M` of the velocity model (PR Table 5.3 with the final rotation, as PR eq. 5.10 samples it):
/// `diag(a1 v^2 + a2 w^2, a3 v^2 + a4 w^2, a5 v^2 + a6 w^2)` over `(v, w, gamma)`.
pub fn velocity_noise(alpha: &[Real; 6], v: Real, omega: Real) -> Matrix3<Real> {
    let (v2, w2) = (v * v, omega * omega);
    Matrix3::from_diagonal(&Vector3::new(
        alpha[0] * v2 + alpha[1] * w2,
        alpha[2] * v2 + alpha[3] * w2,
        alpha[4] * v2 + alpha[5] * w2,
    ))
}

/// Odometry motion model (PR Table 5.6): rotate by `rot1`, translate by `trans`, rotate by `rot2`.
///
/// ```text
/// b = theta + rot1
/// (x', y', theta') = (x + trans cos b, y + trans sin b, theta + rot1 + rot2)
/// G = dg/d(x, y, theta)         = [1 0 -trans sin b; 0 1 trans cos b; 0 0 1]
/// V = dg/d(rot1, trans, rot2)   = [-trans sin b  cos b  0; trans cos b  sin b  0; 1 0 1]
/// ```
pub fn odometry_motion(
    pose: &Vector3<Real>,
    rot1: Real,
    trans: Real,
    rot2: Real,
) -> MotionPrediction {
    let b = pose.z + rot1;
    let (sin_b, cos_b) = b.sin_cos();
    let dx = trans * cos_b;
    let dy = trans * sin_b;
    let predicted = Vector3::new(pose.x + dx, pose.y + dy, wrap_angle(pose.z + rot1 + rot2));
    let dg_dpose = Matrix3::new(1.0, 0.0, -dy, 0.0, 1.0, dx, 0.0, 0.0, 1.0);
    let dg_du = Matrix3::new(-dy, cos_b, 0.0, dx, sin_b, 0.0, 1.0, 0.0, 1.0);
    MotionPrediction {
        pose: predicted,
        dg_dpose,
        dg_du,
    }
}

/// Odometry increments `(rot1, trans, rot2)` of the odometry model (PR Table 5.6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryIncrement {
    pub rot1: Real,
    pub trans: Real,
    pub rot2: Real,
}

/// The odometry increments that reproduce the noise-free velocity arc `(v, omega)` over `dt`
/// ([`velocity_motion`] with `gamma = 0`) through [`odometry_motion`]: the chord's direction, its length, the rest
/// of the turn.
///
/// With `phi = omega dt`, the arc's chord in the start frame has length `2 (v/omega) sin(phi/2) = v dt
/// sinc(phi/2)` at angle `phi/2` (the tangent-chord angle), so
///
/// ```text
/// rot1 = phi/2,  trans = v dt sinc(phi/2),  rot2 = phi - rot1
/// ```
///
/// Branches: for `|phi/2| < 1e-9` the chord uses the series `v dt (1 - (phi/2)^2 / 6)` (the closed form divides
/// by `omega`); a negative chord (driving backwards) is the same displacement as a forward translation `-chord`
/// after turning by `phi/2 + pi`, because the odometry model's `trans` is a length; a zero-length chord (turning
/// on the spot) has no direction, so `rot1 = 0` and the whole turn is `rot2`. Angles are wrapped to `(-pi, pi]`.
pub fn arc_to_odometry(v: Real, omega: Real, dt: Real) -> OdometryIncrement {
    let dth = omega * dt;
    let half = 0.5 * dth;
    let chord = if half.abs() < 1e-9 {
        v * dt * (1.0 - half * half / 6.0)
    } else {
        2.0 * v / omega * half.sin()
    };
    let (rot1, trans) = if chord >= 0.0 {
        (half, chord)
    } else {
        (wrap_angle(half + std::f64::consts::PI), -chord)
    };
    let rot1 = if trans == 0.0 { 0.0 } else { rot1 };
    OdometryIncrement {
        rot1,
        trans,
        rot2: wrap_angle(dth - rot1),
    }
}

/// `M` of the odometry model (PR Table 5.6, the variances of the three sampled errors):
/// `diag(a1 rot1^2 + a2 trans^2, a3 trans^2 + a4 (rot1^2 + rot2^2), a1 rot2^2 + a2 trans^2)` over
/// `(rot1, trans, rot2)`.
pub fn odometry_noise(alpha: &[Real; 4], rot1: Real, trans: Real, rot2: Real) -> Matrix3<Real> {
    let (r1, t, r2) = (rot1 * rot1, trans * trans, rot2 * rot2);
    Matrix3::from_diagonal(&Vector3::new(
        alpha[0] * r1 + alpha[1] * t,
        alpha[2] * t + alpha[3] * (r1 + r2),
        alpha[0] * r2 + alpha[1] * t,
    ))
}

/// The car of the Victoria Park data set (Guivant and Nebot 2001): an Ackermann-steered vehicle whose state is
/// taken at its laser, with the speed measured by an encoder on the rear left wheel. Lengths in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarGeometry {
    /// `L`, rear axle to front axle (> 0).
    pub wheel_base: Real,
    /// `H`, the rear axle's centre to the encoder wheel, sideways (the wheel on the left: positive).
    pub encoder_offset: Real,
    /// `a`, the laser ahead of the rear axle.
    pub laser_ahead: Real,
    /// `b`, the laser's sideways offset from the centre line, on the car's +y (left) axis as the published
    /// model writes it.
    pub laser_sideways: Real,
}

impl CarGeometry {
    /// `1 - tan(steering) H / L`, the ratio of the encoder wheel's speed to the axle centre's; the model needs
    /// it positive (and `|steering| < pi/2`): at zero the encoder wheel stands still however fast the car turns.
    pub fn encoder_ratio(&self, steering: Real) -> Real {
        1.0 - steering.tan() * self.encoder_offset / self.wheel_base
    }
}

/// The Ackermann car model of Guivant and Nebot (2001), the state `(x, y, phi)` at the laser, for an encoder
/// speed `v_e` and a steering angle `alpha` held for `dt` (Euler, as published; the data come at 40 Hz).
///
/// The encoder wheel runs on a circle `H` inside the axle centre's (radius `L / tan alpha`), so the axle
/// centre's speed and the turn rate are
///
/// ```text
/// v_c = v_e / D,   D = 1 - tan(alpha) H / L,   w = v_c tan(alpha) / L
/// ```
///
/// and the laser, at `(a, b)` in the car frame (x forward, y left), moves by `d = dt (v_c - w b, w a)` in the
/// car frame: `p' = p + R(phi) d`, `phi' = phi + w dt`, i.e.
///
/// ```text
/// x' = x + dt (v_c cos phi - w (a sin phi + b cos phi))
/// y' = y + dt (v_c sin phi + w (a cos phi - b sin phi))
/// phi' = phi + dt w
/// ```
///
/// Jacobians. The displacement `Dp = R(phi) d` is a rotation by `phi` of a car-frame vector that does not
/// depend on the state, so `dDp/dphi = J Dp` (`J = [0 -1; 1 0]`) and
///
/// ```text
/// G = dg/d(x, y, phi) = [1 0 -Dp_y; 0 1 Dp_x; 0 0 1]
/// ```
///
/// the same form as the unicycle's: the FEJ and OC propagation Jacobians built from propagated positions carry
/// over unchanged. For a control `q` in `(v_e, alpha)`, `dg/dq = (R(phi) dt (dv_c/dq - b dw/dq, a dw/dq), dt
/// dw/dq)` with, from `dD/dalpha = -(H/L)(1 + tan^2 alpha)` and `tan(alpha) H / L + D = 1`,
///
/// ```text
/// dv_c/dv_e = 1 / D                    dw/dv_e = tan(alpha) / (L D)
/// dv_c/dalpha = v_c (H/L)(1 + tan^2 alpha) / D      dw/dalpha = v_c (1 + tan^2 alpha) / (L D)
/// ```
///
/// `V = dg/du` has the columns `(dg/dv_e, dg/dalpha, 0)`: the third control component does not exist for the
/// car (a zero column, so `V M V^T` is the 3 x 2 product). Both grow without bound as `D -> 0`; the filter
/// refuses a steering with `D <= 0` ([`crate::FilterError::SteeringBeyondModel`]).
pub fn ackermann_motion(
    pose: &Vector3<Real>,
    speed: Real,
    steering: Real,
    dt: Real,
    car: &CarGeometry,
) -> MotionPrediction {
    let (l, h, a, b) = (
        car.wheel_base,
        car.encoder_offset,
        car.laser_ahead,
        car.laser_sideways,
    );
    let t = steering.tan();
    let sec2 = 1.0 + t * t;
    let ratio = car.encoder_ratio(steering);
    let v_c = speed / ratio;
    let w = v_c * t / l;
    let (sin_phi, cos_phi) = pose.z.sin_cos();
    let rotate =
        |f: Real, s: Real| Vector2::new(cos_phi * f - sin_phi * s, sin_phi * f + cos_phi * s);
    // the laser's displacement, car frame then world
    let dp = rotate(dt * (v_c - w * b), dt * w * a);
    let predicted = Vector3::new(pose.x + dp.x, pose.y + dp.y, wrap_angle(pose.z + dt * w));
    let dg_dpose = Matrix3::new(1.0, 0.0, -dp.y, 0.0, 1.0, dp.x, 0.0, 0.0, 1.0);
    let column = |dv_c: Real, dw: Real| {
        let m = rotate(dt * (dv_c - b * dw), dt * a * dw);
        Vector3::new(m.x, m.y, dt * dw)
    };
    let by_speed = column(1.0 / ratio, t / (l * ratio));
    let by_steering = column(v_c * (h / l) * sec2 / ratio, v_c * sec2 / (l * ratio));
    let dg_du = Matrix3::from_columns(&[by_speed, by_steering, Vector3::zeros()]);
    MotionPrediction {
        pose: predicted,
        dg_dpose,
        dg_du,
    }
}

/// `M` of the car model over `(v_e, alpha, -)`: `diag(sigma_speed^2, sigma_steering^2, 0)`, the variances of the
/// encoder speed's and the steering angle's errors, each held over the step.
pub fn ackermann_noise(sigma_speed: Real, sigma_steering: Real) -> Matrix3<Real> {
    Matrix3::from_diagonal(&Vector3::new(
        sigma_speed * sigma_speed,
        sigma_steering * sigma_steering,
        0.0,
    ))
}

/// Range-bearing measurement (PR eq. 10.18 ff.): with `d = m - p`, `q = d^T d`, `r = sqrt(q)`,
///
/// ```text
/// h = (r, wrap(atan2(dy, dx) - theta))
/// dh/dpose = [-dx/r  -dy/r  0; dy/q  -dx/q  -1]
/// dh/dm    = [ dx/r   dy/r;   -dy/q   dx/q]
/// ```
///
/// from `dr/dd = d^T / r` and `d atan2(dy, dx)/dd = (-dy, dx) / q`, with `dd/dp = -I`, `dd/dm = I`.
/// At `r = 0` the Jacobians are not finite; the filter reports that as an error.
///
/// ```
/// use ekfslam_ekf::{Vector2, Vector3, models};
///
/// // a landmark at (3, 4), the robot at the origin facing +x: range 5, bearing atan2(4, 3)
/// let at = models::range_bearing(&Vector3::zeros(), &Vector2::new(3.0, 4.0));
/// assert!((at.z - Vector2::new(5.0, 4f64.atan2(3.0))).amax() < 1e-15);
/// // dh/dm = [dx/r dy/r; -dy/q dx/q]; turning the robot left by h lowers the bearing by h
/// let dz_dm = ekfslam_ekf::Matrix2::new(0.6, 0.8, -0.16, 0.12);
/// assert!((at.dz_dlandmark - dz_dm).amax() < 1e-15);
/// assert_eq!(at.dz_dpose[(1, 2)], -1.0);
/// // and a central difference in the landmark's x agrees with the first column
/// let h = 1e-6;
/// let z_at = |x: f64| models::range_bearing(&Vector3::zeros(), &Vector2::new(x, 4.0)).z;
/// let numeric = (z_at(3.0 + h) - z_at(3.0 - h)) / (2.0 * h);
/// assert!((numeric - at.dz_dlandmark.column(0)).amax() < 1e-9);
/// ```
pub fn range_bearing(pose: &Vector3<Real>, landmark: &Vector2<Real>) -> MeasurementPrediction {
    let d = landmark - pose.xy();
    let q = d.norm_squared();
    let r = q.sqrt();
    let z = Vector2::new(r, wrap_angle(d.y.atan2(d.x) - pose.z));
    let dz_dlandmark = Matrix2::new(d.x / r, d.y / r, -d.y / q, d.x / q);
    let dz_dpose = Matrix2x3::new(-d.x / r, -d.y / r, 0.0, d.y / q, -d.x / q, -1.0);
    MeasurementPrediction {
        z,
        dz_dpose,
        dz_dlandmark,
    }
}

/// Inverse range-bearing model (PR Table 10.1 line 11): with `b = theta + bearing`,
///
/// ```text
/// m  = p + range (cos b, sin b)
/// Gr = dm/dpose          = [1 0 -range sin b; 0 1 range cos b]
/// Gz = dm/d(range, bear) = [cos b  -range sin b; sin b  range cos b]
/// ```
pub fn range_bearing_inverse(
    pose: &Vector3<Real>,
    range: Real,
    bearing: Real,
) -> LandmarkFromMeasurement {
    let b = pose.z + bearing;
    let (sin_b, cos_b) = b.sin_cos();
    let landmark = Vector2::new(pose.x + range * cos_b, pose.y + range * sin_b);
    let dm_dpose = Matrix2x3::new(1.0, 0.0, -range * sin_b, 0.0, 1.0, range * cos_b);
    let dm_dz = Matrix2::new(cos_b, -range * sin_b, sin_b, range * cos_b);
    LandmarkFromMeasurement {
        landmark,
        dm_dpose,
        dm_dz,
    }
}

/// Relative position in the robot frame (Huang et al. 2010's second model): with `d = m - p`,
///
/// ```text
/// z        = R(theta)^T d = (c dx + s dy, -s dx + c dy)
/// dz/dp    = -R^T
/// dz/dtheta = (dR^T/dtheta) d = (-s dx + c dy, -c dx - s dy) = (z_y, -z_x)
/// dz/dm    = R^T
/// ```
pub fn cartesian(pose: &Vector3<Real>, landmark: &Vector2<Real>) -> MeasurementPrediction {
    let d = landmark - pose.xy();
    let (s, c) = pose.z.sin_cos();
    let z = Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y);
    let rt = Matrix2::new(c, s, -s, c);
    let dz_dpose = Matrix2x3::new(-c, -s, z.y, s, -c, -z.x);
    MeasurementPrediction {
        z,
        dz_dpose,
        dz_dlandmark: rt,
    }
}

/// Inverse of [`cartesian`]:
///
/// ```text
/// m        = p + R(theta) z = (x + c zx - s zy, y + s zx + c zy)
/// dm/dp    = I
/// dm/dtheta = (dR/dtheta) z = (-s zx - c zy, c zx - s zy)
/// dm/dz    = R(theta)
/// ```
pub fn cartesian_inverse(pose: &Vector3<Real>, z: &Vector2<Real>) -> LandmarkFromMeasurement {
    let (s, c) = pose.z.sin_cos();
    let rz = Vector2::new(c * z.x - s * z.y, s * z.x + c * z.y);
    let landmark = pose.xy() + rz;
    let dm_dpose = Matrix2x3::new(1.0, 0.0, -rz.y, 0.0, 1.0, rz.x);
    let dm_dz = Matrix2::new(c, -s, s, c);
    LandmarkFromMeasurement {
        landmark,
        dm_dpose,
        dm_dz,
    }
}

/// `h(pose, m)` for the kind of `z`, with its Jacobians.
pub fn predict_measurement(
    z: &crate::Measurement,
    pose: &Vector3<Real>,
    landmark: &Vector2<Real>,
) -> MeasurementPrediction {
    match z {
        crate::Measurement::RangeBearing { .. } => range_bearing(pose, landmark),
        crate::Measurement::Cartesian { .. } => cartesian(pose, landmark),
    }
}

/// The landmark that `z` places, seen from `pose`, with the Jacobians of the inverse model.
pub fn landmark_from_measurement(
    z: &crate::Measurement,
    pose: &Vector3<Real>,
) -> LandmarkFromMeasurement {
    match *z {
        crate::Measurement::RangeBearing { range, bearing } => {
            range_bearing_inverse(pose, range, bearing)
        }
        crate::Measurement::Cartesian { x, y } => cartesian_inverse(pose, &Vector2::new(x, y)),
    }
}

/// The innovation `z - h`, the bearing difference wrapped to `(-pi, pi]`.
pub fn innovation(z: &crate::Measurement, predicted: &Vector2<Real>) -> Vector2<Real> {
    match *z {
        crate::Measurement::RangeBearing { range, bearing } => {
            Vector2::new(range - predicted.x, wrap_angle(bearing - predicted.y))
        }
        crate::Measurement::Cartesian { x, y } => Vector2::new(x - predicted.x, y - predicted.y),
    }
}
