//! The filter seam: a filter that is not one of the workspace's variants runs through `run` and `mc` by the factory
//! it is handed, with no change to the harness. The filter here wraps the standard EKF and counts what the harness
//! asks of it, so its results must be the built-in EKF's to the byte, and every step must reach it.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use ekfslam_harness::destination::Outputs;
use ekfslam_harness::ekf::{
    self, Control, DMatrix, DVector, FilterError, LandmarkStatus, Matrix2, Matrix3, Observation,
    SlamFilter, UpdateReport, Vector2, Vector3,
};
use ekfslam_harness::filter::{FilterFactory, FilterStart, configured};
use ekfslam_harness::run;
use ekfslam_harness::scenario::{load_config, locate};
use ekfslam_study::mc;

use crate::util::*;

/// The standard EKF behind a name of its own, counting its predictions.
struct Counting {
    inner: Box<dyn SlamFilter>,
    predictions: Arc<AtomicU64>,
}

impl SlamFilter for Counting {
    fn name(&self) -> &'static str {
        "counting"
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        self.predictions.fetch_add(1, Ordering::Relaxed);
        self.inner.predict(u)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        self.inner.update(obs)
    }
    fn step(&self) -> u64 {
        self.inner.step()
    }
    fn pose(&self) -> Vector3<f64> {
        self.inner.pose()
    }
    fn pose_cov(&self) -> Matrix3<f64> {
        self.inner.pose_cov()
    }
    fn landmark_ids(&self) -> &[u64] {
        self.inner.landmark_ids()
    }
    fn landmark(&self, id: u64) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        self.inner.landmark(id)
    }
    fn landmark_status(&self, id: u64) -> Option<LandmarkStatus> {
        self.inner.landmark_status(id)
    }
    fn mean(&self) -> &DVector<f64> {
        self.inner.mean()
    }
    fn cov(&self) -> &DMatrix<f64> {
        self.inner.cov()
    }
    fn cov_lower(&self) -> &DMatrix<f64> {
        self.inner.cov_lower()
    }
    fn last_change(&self) -> Option<ekf::CovarianceChange<'_>> {
        self.inner.last_change()
    }
}

/// Makes a [`Counting`] filter per run; all of them count into one total.
#[derive(Default)]
struct CountingFactory {
    predictions: Arc<AtomicU64>,
    runs: AtomicU64,
}

impl FilterFactory for CountingFactory {
    fn name(&self) -> &str {
        "counting"
    }
    fn start(&self, start: &FilterStart<'_>) -> Result<Box<dyn SlamFilter>, FilterError> {
        self.runs.fetch_add(1, Ordering::Relaxed);
        let f = &start.cfg.filter;
        let inner = ekf::build_filter(
            ekf::FilterKind::Standard,
            Vector3::from(start.initial_pose),
            f.initial_cov,
            f.config,
        )?;
        Ok(Box::new(Counting {
            inner,
            predictions: Arc::clone(&self.predictions),
        }))
    }
}

fn outputs(dir: &std::path::Path) -> Outputs {
    Outputs {
        out: Some(dir.to_path_buf()),
        no_record: true,
        ..Outputs::default()
    }
}

#[test]
fn a_filter_outside_the_variant_list_runs_through_run_by_its_factory() {
    let dir = tmp();
    let cfg = load_config(
        &scenario("square"),
        &locate::overrides(None, Some(400), &[]),
    )
    .unwrap();
    let outside = CountingFactory::default();
    let mine = run::run(&cfg, &outside, &outputs(&dir.path().join("mine"))).unwrap();
    let builtin = run::run(&cfg, &configured(&cfg), &outputs(&dir.path().join("ekf"))).unwrap();
    assert_eq!(outside.runs.load(Ordering::Relaxed), 1);
    assert_eq!(
        outside.predictions.load(Ordering::Relaxed),
        mine.summary.totals.steps
    );
    assert_eq!(mine.summary.totals.steps, 400);
    for file in ["summary.json", "steps.csv", "landmarks.csv", "estimate.tum"] {
        let a = std::fs::read(dir.path().join("mine").join(file)).unwrap();
        let b = std::fs::read(dir.path().join("ekf").join(file)).unwrap();
        assert!(a == b, "{file} differs from the built-in EKF's");
    }
    assert_eq!(mine.summary, builtin.summary);
}

#[test]
fn a_filter_outside_the_variant_list_runs_through_mc_by_its_factory_at_any_thread_count() {
    let dir = tmp();
    let cfg = load_config(
        &scenario("square"),
        &locate::overrides(None, Some(300), &[]),
    )
    .unwrap();
    let study = |threads| mc::Study {
        runs: 6,
        threads: Some(threads),
        confidence: 0.95,
    };
    let outside = CountingFactory::default();
    let one = mc::run(
        &cfg,
        &outside,
        &study(1),
        &outputs(&dir.path().join("mine1")),
    )
    .unwrap();
    let two = mc::run(
        &cfg,
        &outside,
        &study(2),
        &outputs(&dir.path().join("mine2")),
    )
    .unwrap();
    let builtin = mc::run(
        &cfg,
        &configured(&cfg),
        &study(2),
        &outputs(&dir.path().join("ekf")),
    )
    .unwrap();
    assert_eq!(outside.runs.load(Ordering::Relaxed), 12);
    assert_eq!(outside.predictions.load(Ordering::Relaxed), 12 * 300);
    assert_eq!(one.summary, builtin.summary);
    assert_eq!(two.summary, builtin.summary);
    for file in ["mc_summary.json", "mc_steps.csv", "mc_runs.csv"] {
        let b = std::fs::read(dir.path().join("ekf").join(file)).unwrap();
        for mine in ["mine1", "mine2"] {
            let a = std::fs::read(dir.path().join(mine).join(file)).unwrap();
            assert!(a == b, "{mine}/{file} differs from the built-in EKF's");
        }
    }
}
