//! The verdict's power on real studies, each a fixed-seed study the previous rule (a t test of the runs' averages
//! with their measured spread, kept as `ekfslam_eval::verdict::judge`) called consistent: the filters are the
//! standard EKF behind the filter seam, made wrong in one controlled way by a test double.

use std::sync::Arc;

use ekfslam_harness::destination::Outputs;
use ekfslam_harness::ekf::{
    self, Control, DMatrix, DVector, FilterError, LandmarkStatus, Matrix2, Matrix3,
    MeasurementNoise, Observation, SlamFilter, UpdateReport, Vector2, Vector3,
};
use ekfslam_harness::filter::{FilterFactory, FilterStart};
use ekfslam_harness::scenario::{RunConfig, load_config, locate};
use ekfslam_study::mc;

use crate::util::*;

/// What the double does to the standard EKF it wraps.
#[derive(Clone, Copy)]
enum Fault {
    /// It reports every covariance `factor` times too small in the runs listed, from step `from` on.
    Overconfident {
        runs: &'static [usize],
        factor: f64,
        from: u64,
    },
    /// It assumes an observation noise `early` times the true one up to step `switch`, `late` times after.
    NoiseSwitch { switch: u64, early: f64, late: f64 },
}

/// The standard EKF with a fault.
struct Faulty {
    inner: Box<dyn SlamFilter>,
    fault: Fault,
    run: usize,
    /// Covariances as reported (scaled), refreshed after each step.
    cov: DMatrix<f64>,
    scale: f64,
}

impl Faulty {
    fn refresh(&mut self) {
        let scale = match self.fault {
            Fault::Overconfident { runs, factor, from }
                if runs.contains(&self.run) && self.inner.step() >= from =>
            {
                factor
            }
            _ => 1.0,
        };
        self.scale = scale;
        self.cov = self.inner.cov_lower() * scale;
    }
}

impl SlamFilter for Faulty {
    fn name(&self) -> &'static str {
        "faulty"
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        self.inner.predict(u)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        let report = match self.fault {
            Fault::NoiseSwitch {
                switch,
                early,
                late,
            } => {
                let f = if self.inner.step() <= switch {
                    early
                } else {
                    late
                };
                let scaled: Vec<Observation> = obs
                    .iter()
                    .map(|o| match o.noise {
                        MeasurementNoise::Fixed(q) => Observation {
                            noise: MeasurementNoise::Fixed(q * (f * f)),
                            ..*o
                        },
                        _ => panic!("the linear-Gaussian case has a fixed Q"),
                    })
                    .collect();
                self.inner.update(&scaled)
            }
            Fault::Overconfident { .. } => self.inner.update(obs),
        }?;
        self.refresh();
        Ok(report)
    }
    fn step(&self) -> u64 {
        self.inner.step()
    }
    fn pose(&self) -> Vector3<f64> {
        self.inner.pose()
    }
    fn pose_cov(&self) -> Matrix3<f64> {
        self.inner.pose_cov() * self.scale
    }
    fn landmark_ids(&self) -> &[u64] {
        self.inner.landmark_ids()
    }
    fn landmark(&self, id: u64) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        self.inner.landmark(id).map(|(m, c)| (m, c * self.scale))
    }
    fn landmark_status(&self, id: u64) -> Option<LandmarkStatus> {
        self.inner.landmark_status(id)
    }
    fn mean(&self) -> &DVector<f64> {
        self.inner.mean()
    }
    fn cov(&self) -> &DMatrix<f64> {
        // Only the lower triangle is read by the bench (as for the built-in filters).
        &self.cov
    }
    fn cov_lower(&self) -> &DMatrix<f64> {
        &self.cov
    }
}

struct FaultyFactory(Fault);

impl FilterFactory for FaultyFactory {
    fn name(&self) -> &str {
        "faulty"
    }
    fn start(&self, start: &FilterStart<'_>) -> Result<Box<dyn SlamFilter>, FilterError> {
        let f = &start.cfg.filter;
        let inner = ekf::build_filter(
            ekf::FilterKind::Standard,
            Vector3::from(start.initial_pose),
            f.initial_cov,
            f.config,
        )?;
        let mut filter = Faulty {
            cov: inner.cov_lower().clone(),
            inner,
            fault: self.0,
            run: start.run,
            scale: 1.0,
        };
        filter.refresh();
        Ok(Box::new(filter))
    }
}

fn config(name: &str, steps: u64, sets: &[&str]) -> RunConfig {
    let sets: Vec<_> = sets.iter().map(|s| s.parse().unwrap()).collect();
    load_config(
        std::path::Path::new(name),
        &locate::overrides(None, Some(steps), &sets),
    )
    .unwrap()
}

fn study(cfg: &RunConfig, fault: Fault, runs: usize) -> mc::McSummary {
    let factory = Arc::new(FaultyFactory(fault));
    let study = mc::Study {
        runs,
        threads: None,
        confidence: 0.95,
    };
    mc::run(cfg, factory.as_ref(), &study, &Outputs::default())
        .unwrap()
        .summary
}

fn statistic(s: &mc::McSummary, st: mc::Statistic) -> &mc::StatSummary {
    s.statistics.iter().find(|x| x.statistic == st).unwrap()
}

/// What the previous rule said of a statistic: its t test on the runs' time averages (`run_average_per_dof` is
/// their mean; the averages themselves are re-derived from the study's runs here).
fn previous_rule(averages: &[f64], level: f64) -> ekfslam_eval::verdict::Verdict {
    let per_run: Vec<Option<f64>> = averages.iter().copied().map(Some).collect();
    #[allow(deprecated)]
    let j = ekfslam_eval::verdict::judge(&per_run, level, false);
    j.verdict
}

/// The runs' time averages of the pose NEES per dof, from a study run again with `mc_runs.csv` written.
fn run_averages(cfg: &RunConfig, fault: Fault, runs: usize, column: &str) -> Vec<f64> {
    let dir = tmp();
    let study = mc::Study {
        runs,
        threads: None,
        confidence: 0.95,
    };
    let out = Outputs {
        out: Some(dir.path().join("o")),
        no_record: true,
        ..Outputs::default()
    };
    mc::run(cfg, &FaultyFactory(fault), &study, &out).unwrap();
    let mut csv = csv::Reader::from_path(dir.path().join("o/mc_runs.csv")).unwrap();
    let headers = csv.headers().unwrap().clone();
    let i = headers.iter().position(|h| h == column).unwrap();
    csv.records()
        .map(|r| r.unwrap()[i].parse().unwrap())
        .collect()
}

/// One run in 30 reports covariances 100 times too small: its NEES is 100×, the study's mean 4.3×. The measured
/// spread grows with it, so the previous rule's t ≈ 1 and it said consistent; now the run is named.
#[test]
fn one_run_in_30_at_100_times_its_nees_is_optimistic_and_named() {
    let cfg = config("square", 300, &[]);
    let fault = Fault::Overconfident {
        runs: &[17],
        factor: 0.01,
        from: 0,
    };
    let s = study(&cfg, fault, 30);
    let pose = statistic(&s, mc::Statistic::PoseNees);
    assert_eq!(pose.verdict, mc::Verdict::Optimistic, "{}", pose.reason);
    assert_eq!(s.verdict, mc::Verdict::Optimistic, "{}", s.reason);
    let named: Vec<usize> = pose.divergence.runs.iter().map(|r| r.run).collect();
    assert_eq!(named, [17], "{}", pose.reason);
    assert_eq!(pose.divergence.runs[0].seed, mc::run_seed(cfg.seed, 17));
    let averages = run_averages(&cfg, fault, 30, "pose_nees_per_dof");
    assert_eq!(
        previous_rule(&averages, pose.level),
        mc::Verdict::Consistent
    );
}

/// Two runs of 200 lose their covariance (×10⁻⁶) from mid-run on: they diverge, and are named with their seeds.
#[test]
fn two_diverged_runs_of_200_are_found_and_named() {
    let cfg = config("square", 200, &[]);
    let fault = Fault::Overconfident {
        runs: &[41, 163],
        factor: 1e-6,
        from: 100,
    };
    let s = study(&cfg, fault, 200);
    let pose = statistic(&s, mc::Statistic::PoseNees);
    assert_eq!(pose.verdict, mc::Verdict::Optimistic, "{}", pose.reason);
    let named: Vec<(usize, u64)> = pose
        .divergence
        .runs
        .iter()
        .map(|r| (r.run, r.seed))
        .collect();
    assert_eq!(
        named,
        [
            (41, mc::run_seed(cfg.seed, 41)),
            (163, mc::run_seed(cfg.seed, 163))
        ],
        "{}",
        pose.reason
    );
    assert!(pose.divergence.runs.iter().all(|r| r.from_step >= 100));
    let averages = run_averages(&cfg, fault, 200, "pose_nees_per_dof");
    assert_eq!(
        previous_rule(&averages, pose.level),
        mc::Verdict::Consistent
    );
}

/// The exact case with the filter assuming its observation noise √2 times too large for the first half of the run
/// and 1/√1.5 times too small after (NIS about ½ then 3⁄2: they average to about 1). Late optimism is no longer
/// cancelled by early pessimism: the drift test finds it, from the third window on.
#[test]
fn early_pessimism_no_longer_hides_late_optimism() {
    let cfg = config("linear_gaussian", 200, &[]);
    let fault = Fault::NoiseSwitch {
        switch: 100,
        early: 2f64.sqrt(),
        late: 1.0 / 1.5f64.sqrt(),
    };
    let s = study(&cfg, fault, 50);
    let nis = statistic(&s, mc::Statistic::Nis);
    assert_eq!(nis.verdict, mc::Verdict::Optimistic, "{}", nis.reason);
    assert_eq!(nis.first_optimistic_window, Some(3), "{}", nis.reason);
    assert!(nis.reason.contains("from window 3"), "{}", nis.reason);
    let averages = run_averages(&cfg, fault, 50, "nis_per_dof");
    let mean = averages.iter().sum::<f64>() / averages.len() as f64;
    assert!((mean - 1.0).abs() < 0.1, "the halves cancel: mean {mean}");
}

/// The real case: the ideal EKF on the shipped Huang map at 200 runs, where some runs diverge (the map NEES of
/// many, the pose NEES of one), is not consistent, and names them.
#[test]
#[ignore = "full suite (EKFSLAM_FULL_TESTS=1 cargo test -- --include-ignored): 200 runs of 2500 steps"]
fn the_ideal_ekf_on_huang_circle_at_200_runs_is_not_consistent_while_runs_diverge() {
    let dir = tmp();
    let out = dir.path().join("o");
    let o = ekfslam(
        dir.path(),
        &[
            "mc",
            "huang_circle",
            "--set",
            "filter.variant=\"ideal\"",
            "--runs",
            "200",
            "--no-record",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    ok(&o);
    let s = json(&out.join("mc_summary.json"));
    assert_ne!(s["verdict"], "consistent", "{s:#}");
    let diverged: usize = s["statistics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|st| st["divergence"]["runs"].as_array().unwrap().len())
        .sum();
    assert!(diverged > 0, "{s:#}");
    assert!(stdout(&o).contains("diverged from step"), "{}", stdout(&o));
}
