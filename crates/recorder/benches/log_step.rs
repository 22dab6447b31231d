//! Cost of logging one step of a large map (100 landmarks, 30 rays, correlation image every step) into memory.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ekfslam_recorder::{LandmarkEstimate, Ray, RayKind, Recorder, StepFrame};
use nalgebra::DMatrix;

fn frame_parts(landmarks: usize) -> (Vec<LandmarkEstimate>, Vec<Ray>, DMatrix<f64>) {
    let lms = (0..landmarks)
        .map(|i| {
            let a = i as f64 * 0.3;
            LandmarkEstimate {
                id: i as u64,
                mean: [5.0 * a.cos(), 5.0 * a.sin()],
                cov: [[0.02, 0.005], [0.005, 0.01]],
            }
        })
        .collect();
    let rays = (0..30)
        .map(|i| Ray {
            from: [0.0, 0.0],
            to: [i as f64 * 0.1, 1.0],
            kind: RayKind::Updated,
        })
        .collect();
    let n = 3 + 2 * landmarks;
    let cov = DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            1.0
        } else {
            0.5 / (1.0 + (i as f64 - j as f64).abs())
        }
    });
    (lms, rays, cov)
}

fn log_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("log_step");
    for landmarks in [10, 100] {
        let (lms, rays, cov) = frame_parts(landmarks);
        for with_image in [false, true] {
            let id = BenchmarkId::new(
                if with_image {
                    "with_correlation"
                } else {
                    "no_correlation"
                },
                landmarks,
            );
            group.bench_function(id, |b| {
                let (mut recorder, storage) = Recorder::memory("bench").expect("memory recorder");
                let mut step = 0u64;
                b.iter(|| {
                    step += 1;
                    let frame = StepFrame {
                        step,
                        time: step as f64 * 0.1,
                        true_pose: Some([0.0, 0.0, 0.1]),
                        est_pose: [0.01, 0.0, 0.1],
                        est_pose_cov: [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.001]],
                        landmarks: &lms,
                        rays: &rays,
                        position_error: Some(0.01),
                        heading_error: Some(0.001),
                        pose_nees: Some(3.0),
                        pose_nees_bounds: Some((0.216, 9.348)),
                        nis: Some(2.0),
                        nis_bounds: Some((1.0, 5.0)),
                        covariance: with_image.then_some(&cov),
                        events: &[],
                    };
                    recorder.log_step(&frame).expect("log step");
                    if step.is_multiple_of(256) {
                        // Keep memory bounded: drop what was recorded so far.
                        drop(storage.take());
                    }
                });
            });
        }
    }
    group.finish();
}

criterion_group!(benches, log_step);
criterion_main!(benches);
