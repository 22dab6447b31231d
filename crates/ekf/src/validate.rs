//! Checks of what the filter is given (configuration, prior, measurements and their noise), made before any
//! arithmetic on the state.

use crate::symmetric::symmetrised;
use crate::{
    DMatrix, FilterConfig, FilterError, LandmarkInit, Measurement, MeasurementNoise, MotionNoise,
    Observation, Real,
};
use nalgebra::SMatrix;

/// `m` symmetrised when it is finite, symmetric (to rounding) and positive semi-definite.
pub(crate) fn checked_covariance<const D: usize>(
    m: &SMatrix<Real, D, D>,
) -> Option<SMatrix<Real, D, D>> {
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let scale = m.amax();
    if (m - m.transpose()).amax() > 1e-9 * scale {
        return None;
    }
    let sym = symmetrised(m);
    let eigenvalues = DMatrix::from_column_slice(D, D, sym.as_slice()).symmetric_eigenvalues();
    (eigenvalues.min() >= -1e-12 * scale).then_some(sym)
}

/// The observation's noise model, when its measurement is finite and the model valid and fitting the kind of
/// measurement.
pub(crate) fn validated_noise(
    o: &Observation,
    id: u64,
    step: u64,
) -> Result<MeasurementNoise, FilterError> {
    if !o.z.vector().iter().all(|v| v.is_finite()) {
        return Err(FilterError::NonFinite {
            step,
            what: "measurement",
            landmark: Some(id),
        });
    }
    let invalid = |what| FilterError::InvalidCovariance {
        step,
        what,
        landmark: Some(id),
    };
    match o.noise {
        MeasurementNoise::Fixed(q) => checked_covariance(&q)
            .map(MeasurementNoise::Fixed)
            .ok_or(invalid("observation noise Q")),
        MeasurementNoise::RangeBearing {
            sigma_range,
            sigma_range_per_m,
            sigma_bearing,
        } => {
            if !matches!(o.z, Measurement::RangeBearing { .. }) {
                return Err(FilterError::NoiseDoesNotFitMeasurement { step, landmark: id });
            }
            let ok = [sigma_range, sigma_range_per_m, sigma_bearing]
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0);
            if ok {
                Ok(o.noise)
            } else {
                Err(invalid("range-bearing noise sigmas"))
            }
        }
    }
}

/// The motion noise and the landmark prior of a configuration (the association's thresholds are checked where
/// they are used).
pub(crate) fn validate_config(config: &FilterConfig) -> Result<(), FilterError> {
    let bad_alpha = |a: &[Real]| a.iter().any(|v| !(v.is_finite() && *v >= 0.0));
    let what = match config.motion_noise {
        MotionNoise::VelocityAlpha(a) if bad_alpha(&a) => Some("velocity noise alphas"),
        MotionNoise::OdometryAlpha(a) if bad_alpha(&a) => Some("odometry noise alphas"),
        MotionNoise::Ackermann {
            sigma_speed,
            sigma_steering,
        } if bad_alpha(&[sigma_speed, sigma_steering]) => Some("car noise sigmas"),
        MotionNoise::Additive(r) if checked_covariance(&r).is_none() => {
            Some("additive motion noise R")
        }
        _ => None,
    };
    if let Some(gate) = config.innovation_gate
        && !(gate.alpha > 0.0 && gate.alpha < 1.0)
    {
        return Err(FilterError::InvalidInnovationGate { alpha: gate.alpha });
    }
    if let LandmarkInit::Prior { variance } = config.landmark_init
        && !(variance.is_finite() && variance > 0.0)
    {
        return Err(FilterError::InvalidCovariance {
            step: 0,
            what: "landmark prior variance",
            landmark: None,
        });
    }
    match what {
        Some(what) => Err(FilterError::InvalidCovariance {
            step: 0,
            what,
            landmark: None,
        }),
        None => Ok(()),
    }
}
