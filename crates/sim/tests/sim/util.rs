//! Shared scenario builders and geometric helpers.

use ekfslam_sim::{
    Landmark, LandmarkLayout, MeasurementKind, NoiseMode, Obstacle, Pose2, Real, RobotConfig,
    RobotModel, SensorConfig, SimConfig, Simulator, WorldConfig,
};

/// A 10 m × 10 m arena centred on the origin, a few landmarks, a 0.2 m robot at the origin facing +x, mild
/// noise, an omnidirectional 5 m range-bearing sensor with ids.
pub fn base_config() -> SimConfig {
    SimConfig {
        world: WorldConfig {
            arena_min: [-5.0, -5.0],
            arena_max: [5.0, 5.0],
            obstacles: vec![],
            landmarks: LandmarkLayout::Ring {
                center: [0.0, 0.0],
                radius: 3.0,
                count: 12,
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
            max_range: 5.0,
            fov: std::f64::consts::TAU,
            sigma_range0: 0.02,
            k_range: 0.01,
            sigma_bearing: 0.02,
            sigma_xy: 0.05,
            p_detect: 0.9,
            clutter_rate: 0.5,
            report_ids: true,
            period: 1,
        },
        dt: 0.1,
        noise_free: false,
    }
}

pub fn with_landmarks(mut config: SimConfig, points: &[[Real; 2]]) -> SimConfig {
    config.world.landmarks = LandmarkLayout::List(
        points
            .iter()
            .enumerate()
            .map(|(i, &position)| Landmark {
                id: i as u32,
                position,
            })
            .collect(),
    );
    config
}

pub fn noise_free(mut config: SimConfig) -> SimConfig {
    config.noise_free = true;
    config
}

pub fn sim(config: SimConfig, seed: u64) -> Simulator {
    match Simulator::new(config, seed) {
        Ok(s) => s,
        Err(e) => panic!("config rejected: {e}"),
    }
}

/// Distance from `p` to an obstacle's surface; negative inside.
pub fn signed_distance(obstacle: &Obstacle, p: [Real; 2]) -> Real {
    match obstacle {
        Obstacle::Circle { center, radius } => (p[0] - center[0]).hypot(p[1] - center[1]) - radius,
        Obstacle::Box {
            center,
            half_extents,
            angle,
        } => {
            let (s, c) = angle.sin_cos();
            let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
            let local = [c * dx + s * dy, -s * dx + c * dy];
            let q = [
                local[0].abs() - half_extents[0],
                local[1].abs() - half_extents[1],
            ];
            let outside = q[0].max(0.0).hypot(q[1].max(0.0));
            outside + q[0].max(q[1]).min(0.0)
        }
    }
}

/// `a` and `b` agree to `tol` relative to their magnitude (absolute near zero).
pub fn close(a: Real, b: Real, tol: Real) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0)
}
