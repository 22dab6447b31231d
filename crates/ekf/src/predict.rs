//! The prediction: the robot part every variant shares ([`robot_motion`]), and the O(N) propagation of the
//! EKF's state ([`predict`]).

use crate::linearisation::{MotionLinearisation, Moving};
use crate::models::{self, MotionPrediction};
use crate::state::SlamState;
use crate::symmetric::symmetrised;
use crate::{Control, FilterConfig, FilterError, Matrix3, MotionNoise, Real, Vector3};

/// The motion model of the control `u` at `pose`, with its Jacobians; validates the control.
pub(crate) fn motion_model(
    u: &Control,
    pose: &Vector3<Real>,
    step: u64,
) -> Result<MotionPrediction, FilterError> {
    let non_finite = |what| FilterError::NonFinite {
        step,
        what,
        landmark: None,
    };
    match *u {
        Control::Velocity { v, omega, dt } => {
            if !(v.is_finite() && omega.is_finite() && dt.is_finite()) {
                return Err(non_finite("velocity control"));
            }
            if dt < 0.0 {
                return Err(FilterError::NegativeTimeStep { step, dt });
            }
            Ok(models::velocity_motion(pose, v, omega, 0.0, dt))
        }
        Control::Odometry { rot1, trans, rot2 } => {
            if !(rot1.is_finite() && trans.is_finite() && rot2.is_finite()) {
                return Err(non_finite("odometry control"));
            }
            Ok(models::odometry_motion(pose, rot1, trans, rot2))
        }
        Control::Ackermann {
            speed,
            steering,
            dt,
            car,
        } => {
            if !(speed.is_finite() && steering.is_finite() && dt.is_finite()) {
                return Err(non_finite("car control"));
            }
            if dt < 0.0 {
                return Err(FilterError::NegativeTimeStep { step, dt });
            }
            let c = car;
            let dimensions = [c.encoder_offset, c.laser_ahead, c.laser_sideways];
            if !(c.wheel_base.is_finite()
                && c.wheel_base > 0.0
                && dimensions.iter().all(|d| d.is_finite()))
            {
                return Err(FilterError::InvalidCar { step });
            }
            let ratio = car.encoder_ratio(steering);
            if !(steering.abs() < std::f64::consts::FRAC_PI_2 && ratio > 0.0) {
                return Err(FilterError::SteeringBeyondModel { step, steering });
            }
            Ok(models::ackermann_motion(pose, speed, steering, dt, &car))
        }
    }
}

/// The noise a prediction adds, before the motion Jacobians map it.
#[derive(Clone, Copy, Debug)]
pub(crate) enum ControlNoise {
    /// `R`, added to the robot block as it is.
    Additive(Matrix3<Real>),
    /// `M` over the control's three components, added as `V M V^T`.
    OfControl(Matrix3<Real>),
}

/// The noise of `noise` for the control `u`; an error when the model does not fit the control.
pub(crate) fn control_noise(
    noise: MotionNoise,
    u: &Control,
    step: u64,
) -> Result<ControlNoise, FilterError> {
    let control = match u {
        Control::Velocity { .. } => "velocity",
        Control::Odometry { .. } => "odometry",
        Control::Ackermann { .. } => "car",
    };
    match (noise, *u) {
        (MotionNoise::Additive(r), _) => Ok(ControlNoise::Additive(r)),
        (
            MotionNoise::VelocityAlpha(alpha),
            Control::Velocity {
                v: speed, omega, ..
            },
        ) => Ok(ControlNoise::OfControl(models::velocity_noise(
            &alpha, speed, omega,
        ))),
        (MotionNoise::OdometryAlpha(alpha), Control::Odometry { rot1, trans, rot2 }) => Ok(
            ControlNoise::OfControl(models::odometry_noise(&alpha, rot1, trans, rot2)),
        ),
        (
            MotionNoise::Ackermann {
                sigma_speed,
                sigma_steering,
            },
            Control::Ackermann { .. },
        ) => Ok(ControlNoise::OfControl(models::ackermann_noise(
            sigma_speed,
            sigma_steering,
        ))),
        (MotionNoise::VelocityAlpha(_), _) => Err(FilterError::NoiseDoesNotFitControl {
            step,
            control,
            noise: "VelocityAlpha",
        }),
        (MotionNoise::OdometryAlpha(_), _) => Err(FilterError::NoiseDoesNotFitControl {
            step,
            control,
            noise: "OdometryAlpha",
        }),
        (MotionNoise::Ackermann { .. }, _) => Err(FilterError::NoiseDoesNotFitControl {
            step,
            control,
            noise: "Ackermann",
        }),
    }
}

/// The robot part of a prediction, shared by the filter variants: the predicted pose `g(pose, u)`, the motion
/// Jacobian `G` where `linearisation` says and the added noise `V M V^T` (or `R`), `V` from the same place.
/// Validates the control and that the noise model fits it.
pub(crate) fn robot_motion(
    config: &FilterConfig,
    pose: &Vector3<Real>,
    u: &Control,
    linearisation: &dyn MotionLinearisation,
    step: u64,
) -> Result<(MotionPrediction, Matrix3<Real>, Matrix3<Real>), FilterError> {
    let predicted = motion_model(u, pose, step)?;
    let (g, v) = linearisation.motion_jacobians(&Moving {
        u,
        predicted: &predicted,
        step,
    })?;
    let added = match control_noise(config.motion_noise, u, step)? {
        ControlNoise::Additive(r) => r,
        ControlNoise::OfControl(m) => v * m * v.transpose(),
    };
    Ok((predicted, g, added))
}

/// Prediction: `mu_r <- g(mu_r, u)`, `Sigma_rr <- G Sigma_rr G^T + V M V^T` (or `+ R`), `Sigma_rm <- G Sigma_rm`.
/// O(N): only the robot rows and columns change. On error the state is unchanged.
pub(crate) fn predict(
    state: &mut SlamState,
    config: &FilterConfig,
    u: &Control,
    linearisation: &dyn MotionLinearisation,
) -> Result<(), FilterError> {
    let step = state.step + 1;
    let (predicted, g, added) = robot_motion(config, &state.pose(), u, linearisation, step)?;
    let sigma_rr = state.pose_cov();
    let sigma_rr = symmetrised(&(g * sigma_rr * g.transpose() + added));
    if !(predicted
        .pose
        .iter()
        .chain(g.iter())
        .chain(sigma_rr.iter())
        .all(|x| x.is_finite()))
    {
        return Err(FilterError::NonFinite {
            step,
            what: "predicted pose or covariance",
            landmark: None,
        });
    }

    let n = state.mean.len();
    state.mean.fixed_rows_mut::<3>(0).copy_from(&predicted.pose);
    let cov = state.cov.lower_mut();
    cov.fixed_view_mut::<3, 3>(0, 0).copy_from(&sigma_rr);
    // Sigma_mr <- Sigma_mr G^T, in the three robot columns below the robot block: the lower triangle's part of
    // the robot rows and columns, contiguous.
    let robot = &mut cov.as_mut_slice()[..3 * n];
    for j in 3..n {
        let column = g * Vector3::new(robot[j], robot[n + j], robot[2 * n + j]);
        for (c, value) in column.iter().enumerate() {
            robot[c * n + j] = *value;
        }
    }
    state.step = step;
    Ok(())
}
