//! The observability-constrained EKF (Huang, Mourikis, Roumeliotis 2010, IJRR), in the projection form of
//! Hesch et al. (2014, "Consistency analysis and improvement of vision-aided inertial navigation", IEEE T-RO):
//! the Jacobians are chosen so that the linearised system keeps the
//! three unobservable directions of planar SLAM (global translation and rotation),
//!
//! ```text
//! N = [I2  J p_R; 0  1; I2  J m_1; ...; I2  J m_N],   J = [0 -1; 1 0],
//! ```
//!
//! instead of gaining spurious information about the heading.
//!
//! - propagation: `G = [1 0 -dy; 0 1 dx; 0 0 1]` with `(dx, dy) = p_{k+1|k} - p_{k|k-1}` (as the FEJ-EKF), the
//!   unique robot block with `G N_k = N_{k+1}` when `N_k` is built at the propagated positions; `V` at the
//!   estimate.
//! - measurement: the standard `H = [H_R H_L]` (at the current estimate) replaced by the closest matrix in the
//!   Frobenius norm with `H* U = 0`, `U = [I2 J p_R; 0 1; I2 J n_L]` (5 x 3) built at the propagated robot
//!   position `p_{k|k-1}` and the landmark's recorded point `n_L`:
//!
//!   ```text
//!   H* = H - (H U) (U^T U)^-1 U^T
//!   ```
//!
//!   `n_L` is the landmark's mean when it entered, shifted by that step's correction of the robot position
//!   (`m + p_{k|k-1} - p_{k|k}`, see `crate::FejEkf` for why); a landmark new in prior mode uses its estimate.
//! - a landmark's first sighting (`Gr`, `Gz`), predicted measurements, innovations and `Q`: at the estimate.
//!
//! This is not the paper's original OC-EKF, which chooses constrained linearisation POINTS by minimising their
//! expected error under the same constraints; the projection enforces the same constraint `H N = 0` with the
//! smallest change to the standard Jacobian.

use crate::fej::{Anchored, Anchors};
use crate::kind::FilterKind;
use crate::linearisation::Correcting;
use crate::models::MeasurementPrediction;
use crate::slam_filter::{SlamFilter, delegate_state};
use crate::{
    Control, FilterConfig, FilterError, Matrix2, Matrix2x3, Matrix3, Observation, Real,
    UpdateReport, Vector2, Vector3,
};

/// The rows `(H_R, H_L)` of one measurement projected so that they annihilate the unobservable directions at
/// robot position `p` and landmark point `m`: `H* = H - (H U) (U^T U)^-1 U^T`.
fn projected(
    dz_dpose: &Matrix2x3<Real>,
    dz_dlandmark: &Matrix2<Real>,
    p: &Vector2<Real>,
    m: &Vector2<Real>,
) -> (Matrix2x3<Real>, Matrix2<Real>) {
    let u = nalgebra::SMatrix::<Real, 5, 3>::from_row_slice(&[
        1.0, 0.0, -p.y, //
        0.0, 1.0, p.x, //
        0.0, 0.0, 1.0, //
        1.0, 0.0, -m.y, //
        0.0, 1.0, m.x,
    ]);
    let mut h = nalgebra::SMatrix::<Real, 2, 5>::zeros();
    h.fixed_view_mut::<2, 3>(0, 0).copy_from(dz_dpose);
    h.fixed_view_mut::<2, 2>(0, 3).copy_from(dz_dlandmark);
    let utu = u.transpose() * u; // always invertible: its columns are independent
    let h_star = match utu.cholesky() {
        Some(c) => h - (h * u) * c.solve(&u.transpose()),
        None => h,
    };
    (
        h_star.fixed_view::<2, 3>(0, 0).into_owned(),
        h_star.fixed_view::<2, 2>(0, 3).into_owned(),
    )
}

/// The observability-constrained EKF-SLAM.
#[derive(Clone, Debug)]
pub struct OcEkf {
    /// The recorded points are the landmarks' points `n_L` in the unobservable directions.
    core: Anchored,
}

impl OcEkf {
    pub fn new(
        initial_pose: Vector3<Real>,
        initial_cov: Matrix3<Real>,
        config: FilterConfig,
    ) -> Result<Self, FilterError> {
        Ok(Self {
            core: Anchored::new(initial_pose, initial_cov, config)?,
        })
    }

    /// The point `n_L` of a mapped landmark in the unobservable directions `N`.
    pub fn nullspace_point(&self, id: u64) -> Option<Vector2<Real>> {
        self.core.point(id)
    }

    /// The robot pose propagated for the current step (its position is the robot's point in `N`).
    pub fn propagated_pose(&self) -> Vector3<Real> {
        self.core.propagated
    }
}

impl SlamFilter for OcEkf {
    fn name(&self) -> &'static str {
        FilterKind::Oc.name()
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        self.core.predict(u)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        self.core.update(obs, projected_at_anchors)
    }
    delegate_state!(core.inner);
}

/// The standard `H` (at the estimate) projected so that it annihilates the unobservable directions at the
/// propagated robot position and the landmark's recorded point (its estimate when new in prior mode); `Q` at
/// the estimate.
fn projected_at_anchors(
    anchors: &Anchors<'_>,
    o: &Correcting<'_>,
) -> Result<(MeasurementPrediction, Matrix2<Real>), FilterError> {
    let (at, q) = o.at_estimate();
    let n_m = if o.is_new {
        o.landmark
    } else {
        anchors.point(o.id, o.step)?
    };
    let (dz_dpose, dz_dlandmark) =
        projected(&at.dz_dpose, &at.dz_dlandmark, &anchors.pose.xy(), &n_m);
    Ok((
        MeasurementPrediction {
            dz_dpose,
            dz_dlandmark,
            ..at
        },
        q,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models;

    /// `H*` annihilates `U`, changes `H` only along `U^T` (the minimum-norm change), and leaves a Jacobian that
    /// already annihilates `U` (the range-bearing and Cartesian models at the points themselves: invariant under
    /// global translation and rotation) as it is.
    #[test]
    fn the_projection_removes_exactly_the_unobservable_part() {
        let pose = Vector3::new(1.0, -2.0, 0.7);
        let m = Vector2::new(3.5, 0.5);
        let (p_n, m_n) = (Vector2::new(1.2, -1.9), Vector2::new(3.3, 0.8));
        for model in [models::range_bearing, models::cartesian] {
            let at = model(&pose, &m);
            let (hp, hm) = projected(&at.dz_dpose, &at.dz_dlandmark, &p_n, &m_n);
            let u = nalgebra::SMatrix::<Real, 5, 3>::from_row_slice(&[
                1.0, 0.0, -p_n.y, 0.0, 1.0, p_n.x, 0.0, 0.0, 1.0, 1.0, 0.0, -m_n.y, 0.0, 1.0, m_n.x,
            ]);
            let mut h_star = nalgebra::SMatrix::<Real, 2, 5>::zeros();
            h_star.fixed_view_mut::<2, 3>(0, 0).copy_from(&hp);
            h_star.fixed_view_mut::<2, 2>(0, 3).copy_from(&hm);
            let mut h = nalgebra::SMatrix::<Real, 2, 5>::zeros();
            h.fixed_view_mut::<2, 3>(0, 0).copy_from(&at.dz_dpose);
            h.fixed_view_mut::<2, 2>(0, 3).copy_from(&at.dz_dlandmark);
            assert!((h_star * u).amax() <= 1e-14 * h.amax() * u.amax());
            assert!(
                (h * u).amax() > 1e-3,
                "the test needs an H that does not annihilate U"
            );
            // the change lies in the row space of U^T: (H* - H) = C U^T for some C
            let change = h_star - h;
            let c = change * u * (u.transpose() * u).try_inverse().unwrap();
            assert!((change - c * u.transpose()).amax() <= 1e-13 * h.amax());
            // at its own points the model's H already annihilates U
            let own = model(&Vector3::new(p_n.x, p_n.y, 0.7), &m_n);
            let (op, om) = projected(&own.dz_dpose, &own.dz_dlandmark, &p_n, &m_n);
            assert!((op - own.dz_dpose).amax() <= 1e-13 && (om - own.dz_dlandmark).amax() <= 1e-13);
        }
    }
}
