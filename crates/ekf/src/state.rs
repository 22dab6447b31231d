//! The estimate an EKF-SLAM filter keeps, and the changes of its shape (landmarks added and removed).

use std::collections::{HashMap, HashSet};

use nalgebra::Matrix2xX;

use crate::landmarks::{ManagementError, remove_landmarks};
use crate::symmetric::SymmetricLower;
use crate::{DMatrix, DVector, Matrix2, Matrix3, Real, Vector2, Vector3, wrap_angle};

/// The state `[x, y, theta, m1x, m1y, ...]` (landmarks in the order first seen) and its covariance.
#[derive(Clone, Debug)]
pub(crate) struct SlamState {
    pub mean: DVector<Real>,
    /// Sigma, kept by its lower triangle: the update and the prediction never touch the other half.
    pub cov: SymmetricLower,
    /// Landmark ids in slot order.
    pub ids: Vec<u64>,
    /// Id to slot.
    pub slots: HashMap<u64, usize>,
    /// Number of predictions so far (named in error messages).
    pub step: u64,
}

/// A landmark initialised with cross-covariance: its mean and its rows of the grown covariance, up to and
/// including its own 2x2 block.
pub(crate) type NewLandmark = (Vector2<Real>, Matrix2xX<Real>);

impl SlamState {
    /// The pose alone, heading wrapped, with its covariance.
    pub fn new(pose: &Vector3<Real>, cov: &Matrix3<Real>) -> Self {
        let mean = DVector::from_column_slice(&[pose.x, pose.y, wrap_angle(pose.z)]);
        let cov = SymmetricLower::from_lower(DMatrix::from_column_slice(3, 3, cov.as_slice()));
        Self {
            mean,
            cov,
            ids: Vec::new(),
            slots: HashMap::new(),
            step: 0,
        }
    }

    pub fn pose(&self) -> Vector3<Real> {
        Vector3::new(self.mean[0], self.mean[1], self.mean[2])
    }

    pub fn pose_cov(&self) -> Matrix3<Real> {
        self.cov.diagonal_block::<3>(0)
    }

    /// Mean and 2x2 covariance of a mapped landmark.
    pub fn landmark(&self, id: u64) -> Option<(Vector2<Real>, Matrix2<Real>)> {
        let col = 3 + 2 * self.slots.get(&id)?;
        Some((
            self.mean.fixed_rows::<2>(col).into_owned(),
            self.cov.diagonal_block::<2>(col),
        ))
    }

    /// Gives the next free slots to `ids`, in order.
    pub fn add_slots(&mut self, ids: impl IntoIterator<Item = u64>) {
        for id in ids {
            self.slots.insert(id, self.ids.len());
            self.ids.push(id);
        }
    }

    /// Grows the state by landmarks initialised with cross-covariance (their rows, all of their part of the lower
    /// triangle).
    pub fn append_initialised(&mut self, initialised: &[NewLandmark]) {
        if initialised.is_empty() {
            return;
        }
        let n = self.mean.len();
        let grown = n + 2 * initialised.len();
        let cov = self.cov.lower_mut();
        cov.resize_mut(grown, grown, 0.0);
        self.mean =
            std::mem::replace(&mut self.mean, DVector::zeros(0)).resize_vertically(grown, 0.0);
        for (a, (landmark, rows)) in initialised.iter().enumerate() {
            let col = n + 2 * a;
            self.mean.fixed_rows_mut::<2>(col).copy_from(landmark);
            // the landmark's rows, in the lower triangle up to its own 2x2 block
            cov.view_mut((col, 0), (2, rows.ncols())).copy_from(rows);
        }
    }

    /// Removes the landmarks in `slots` (ascending) by exact marginalisation. Removing rows and columns keeps
    /// the lower triangle below the diagonal (the slots left stay in order). On error the state is unchanged.
    pub fn remove_slots(&mut self, slots: &[usize]) -> Result<(), ManagementError> {
        let (mean, cov) = remove_landmarks(&self.mean, self.cov.lower(), slots)?;
        (self.mean, self.cov) = (mean, SymmetricLower::from_lower(cov));
        let gone: HashSet<u64> = slots.iter().map(|&s| self.ids[s]).collect();
        self.ids.retain(|id| !gone.contains(id));
        self.slots = self
            .ids
            .iter()
            .enumerate()
            .map(|(s, &id)| (id, s))
            .collect();
        Ok(())
    }
}
