//! Synthetic NEES of a consistent filter with a stated correlation between steps, fed to the verdict as the
//! harness feeds it.
//!
//! Each run's NEES at step k is e_k = Σ_j x_jk² over d components, each a Gaussian AR(1) process
//! x_jk = ρ x_j(k−1) + √(1 − ρ²) z_jk started from its stationary N(0, 1). So e_k is χ²_d at every step, as a
//! consistent filter's NEES is, and successive steps are correlated (corr(x_jk, x_j(k+l)) = ρ^l; ρ = 1 makes
//! every step of a run the same value, the worst case of the verdict's bounds).

use ekfslam_eval::verdict::{RunSample, RunTracker, StudyDesign, Verdict};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// One study's inputs: dof, correlation and the random stream.
#[derive(Clone, Copy, Debug)]
pub struct Nees {
    pub dof: usize,
    pub rho: f64,
    pub seed: u64,
    /// `Some(n)`: the dof grow like a map's, from 2 by 2 every n steps up to `dof` (the components not yet used
    /// evolve all the same, so every value is still χ² with its dof).
    pub growth: Option<u64>,
}

impl Nees {
    /// Run `run`'s per-step NEES, each multiplied by `factor(step)` (1 for a consistent filter), fed to a tracker
    /// of `design`. Run r of seed s draws from its own stream, so runs do not depend on each other.
    pub fn run(
        &self,
        design: &StudyDesign,
        run: usize,
        factor: impl Fn(u64) -> f64,
    ) -> Option<RunSample> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(run as u64);
        let mut z = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut x: Vec<f64> = (0..self.dof).map(|_| z()).collect();
        let innovation = (1.0 - self.rho * self.rho).max(0.0).sqrt();
        let mut tracker = RunTracker::new(design);
        for step in 1..=design.steps() {
            if step > 1 {
                for xj in &mut x {
                    *xj = self.rho * *xj + innovation * z();
                }
            }
            let dof = match self.growth {
                Some(every) => (2 + 2 * ((step - 1) / every) as usize).min(self.dof),
                None => self.dof,
            };
            let e: f64 = x[..dof].iter().map(|v| v * v).sum();
            tracker
                .push(step, e * factor(step), dof)
                .expect("synthetic values are valid");
        }
        tracker.finish()
    }

    /// The samples of all the design's runs, `factor(run, step)` scaling run `run`'s NEES at `step`.
    pub fn study(
        &self,
        design: &StudyDesign,
        factor: impl Fn(usize, u64) -> f64,
    ) -> Vec<Option<RunSample>> {
        (0..design.runs())
            .map(|run| self.run(design, run, |step| factor(run, step)))
            .collect()
    }
}

/// The rule before the new one: Student's t test of the runs' time averages at the statistic's whole level.
#[allow(deprecated)]
pub fn old_verdict(design: &StudyDesign, samples: &[Option<RunSample>]) -> Verdict {
    let averages: Vec<Option<f64>> = samples.iter().map(|s| s.as_ref().map(|s| s.mean)).collect();
    ekfslam_eval::verdict::judge(&averages, design.statistic_level(), false).verdict
}
