//! Landmark initialisation with full cross-covariance ([`crate::LandmarkInit::CrossCovariance`]), after the
//! step's re-observations have corrected the state. A first sighting initialises only: used again as a
//! correction it would be counted twice.

use crate::correction::LowRank;
use crate::corrector::{CorrectionContext, Used};
use crate::linearisation::Initialising;
use crate::models;
use crate::state::NewLandmark;
use crate::symmetric::symmetrised;
use crate::{DVector, FilterError, Real};

/// Landmarks seen for the first time, from the corrected state: `m = g(pose, z)`,
/// `Sigma_mm = Gr Sigma_rr Gr^T + Gz Q Gz^T`, `Sigma_mx = Gr Sigma_rx` (including the landmarks added before
/// it in this step), `Gr`, `Gz` and `Q` where the variant's linearisation says (the standard filter: at the
/// corrected pose and the measured `z`). Returns each landmark's mean and its rows of the grown covariance, up
/// to and including its own block.
pub(crate) fn initialise(
    ctx: &CorrectionContext<'_>,
    correction: &LowRank,
    mean: &DVector<Real>,
    new: &[Used],
) -> Result<Vec<NewLandmark>, FilterError> {
    let pose = mean.fixed_rows::<3>(0).into_owned();
    let mut robot_rows = correction.top_rows(ctx.prior, 3); // Sigma_r,x of the corrected state
    let sigma_rr = symmetrised(&robot_rows.fixed_view::<3, 3>(0, 0).into_owned());
    let mut out = Vec::with_capacity(new.len());
    for u in new {
        let z = &ctx.obs[u.index].z;
        let placed = models::landmark_from_measurement(z, &pose);
        let (at, q) = ctx.lin.initialisation(&Initialising {
            z,
            noise: &u.noise,
            id: u.id,
            step: ctx.step,
            placed: &placed,
        })?;
        let (gr, gz) = (at.dm_dpose, at.dm_dz);
        let width = robot_rows.ncols();
        robot_rows = robot_rows.resize_horizontally(width + 2, 0.0);
        robot_rows
            .fixed_view_mut::<3, 2>(0, width)
            .copy_from(&(sigma_rr * gr.transpose()));
        let mut rows = gr * &robot_rows; // Sigma_m,x = Gr Sigma_r,x
        let own = symmetrised(&(rows.fixed_view::<2, 2>(0, width) + gz * q * gz.transpose()));
        rows.fixed_view_mut::<2, 2>(0, width).copy_from(&own);
        if !(placed
            .landmark
            .iter()
            .chain(rows.iter())
            .all(|v| v.is_finite()))
        {
            return Err(FilterError::NonFinite {
                step: ctx.step,
                what: "new landmark",
                landmark: Some(u.id),
            });
        }
        out.push((placed.landmark, rows));
    }
    Ok(out)
}
