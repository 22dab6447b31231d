//! One simulator step plus one scan, in a 20 m arena with 50 random landmarks and 10 obstacles.

use criterion::{Criterion, criterion_group, criterion_main};
use ekfslam_sim::{
    Control, LandmarkLayout, MeasurementKind, NoiseMode, Obstacle, Pose2, RobotConfig, RobotModel,
    SensorConfig, SimConfig, Simulator, WorldConfig,
};
use std::hint::black_box;
use std::time::Duration;

fn config() -> SimConfig {
    let obstacles = (0..10)
        .map(|k| {
            let a = k as f64 * 0.628;
            let center = [7.0 * a.cos(), 7.0 * a.sin()];
            if k % 2 == 0 {
                Obstacle::Box {
                    center,
                    half_extents: [0.6, 0.3],
                    angle: a,
                }
            } else {
                Obstacle::Circle {
                    center,
                    radius: 0.5,
                }
            }
        })
        .collect();
    SimConfig {
        world: WorldConfig {
            arena_min: [-10.0, -10.0],
            arena_max: [10.0, 10.0],
            obstacles,
            landmarks: LandmarkLayout::Random {
                count: 50,
                min_spacing: 1.0,
                margin: 0.5,
            },
        },
        robot: RobotConfig {
            radius: 0.2,
            initial_pose: Pose2::new(0.0, 0.0, 0.0),
            initial_cov: [[0.0; 3]; 3],
            alphas: [0.01, 0.001, 0.001, 0.01, 0.001, 0.001],
            noise: NoiseMode::Actuation,
            model: RobotModel::Velocity,
        },
        sensor: SensorConfig {
            kind: MeasurementKind::RangeBearing,
            min_range: 0.1,
            max_range: 8.0,
            fov: 2.4,
            sigma_range0: 0.05,
            k_range: 0.01,
            sigma_bearing: 0.02,
            sigma_xy: 0.05,
            p_detect: 0.9,
            clutter_rate: 1.0,
            report_ids: true,
            period: 1,
        },
        dt: 0.1,
        noise_free: false,
    }
}

fn step_and_scan(c: &mut Criterion) {
    let Ok(mut sim) = Simulator::new(config(), 1) else {
        panic!("the bench config is valid")
    };
    let u = Control::new(1.0, 0.3);
    c.bench_function("step+scan (50 landmarks, 10 obstacles)", |b| {
        b.iter(|| {
            let r = sim.step(black_box(u));
            black_box((r, sim.scan()))
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    targets = step_and_scan
}
criterion_main!(benches);
