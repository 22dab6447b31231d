//! Cost of logging one step into memory: 10 or 100 landmarks, 30 rays; a converged map (ellipses unchanged, so
//! skipped) or a changing one (every ellipse re-logged); optionally the correlation image.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ekfslam_recorder::{LandmarkEstimate, Ray, RayKind, Recorder, StepFrame};
use nalgebra::DMatrix;

fn landmarks(count: usize, scale: f64) -> Vec<LandmarkEstimate> {
    (0..count)
        .map(|i| {
            let a = i as f64 * 0.3;
            LandmarkEstimate {
                id: i as u64,
                mean: [5.0 * a.cos(), 5.0 * a.sin()],
                cov: [[0.02 * scale, 0.005 * scale], [0.005 * scale, 0.01 * scale]],
            }
        })
        .collect()
}

fn log_step(c: &mut Criterion) {
    let rays: Vec<Ray> = (0..30)
        .map(|i| Ray {
            from: [0.0, 0.0],
            to: [i as f64 * 0.1, 1.0],
            kind: RayKind::Updated,
        })
        .collect();
    let mut group = c.benchmark_group("log_step");
    let cases = [
        ("converged", 100, false),
        ("changing", 10, false),
        ("changing", 100, false),
        ("changing_with_correlation", 100, true),
    ];
    for (name, count, with_image) in cases {
        // Alternating sizes 10 % apart: every ellipse differs visibly from the previous step's.
        let maps = if name == "converged" {
            [landmarks(count, 1.0), landmarks(count, 1.0)]
        } else {
            [landmarks(count, 1.0), landmarks(count, 1.1)]
        };
        let n = 3 + 2 * count;
        let cov = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                1.0
            } else {
                0.5 / (1.0 + (i as f64 - j as f64).abs())
            }
        });
        group.bench_function(BenchmarkId::new(name, count), |b| {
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
                    landmarks: &maps[(step % 2) as usize],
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
    group.finish();
}

criterion_group!(benches, log_step);
criterion_main!(benches);
