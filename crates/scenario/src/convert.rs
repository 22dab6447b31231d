//! The simulator's domain types from the schema's sections: SI units and radians, infallible (the rules are checked
//! by [`crate::validate`], which applies the simulator's own rules to these values). Used by the lowering and by
//! the validation, so neither depends on the other.

use ekfslam_sim as sim;

use crate::schema as scenario;

/// `[x, y, θ_deg]` → `[x, y, θ]`.
pub(crate) fn pose_rad(p: [f64; 3]) -> [f64; 3] {
    [p[0], p[1], p[2].to_radians()]
}

/// Standard deviations `[σx, σy, σθ_deg]` → diagonal covariance.
pub(crate) fn diag_cov(sigma: [f64; 3]) -> [[f64; 3]; 3] {
    let s = [sigma[0], sigma[1], sigma[2].to_radians()];
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        c[i][i] = s[i] * s[i];
    }
    c
}

/// The simulator's robot, in SI units and radians.
pub fn robot_config(r: &scenario::Robot) -> sim::RobotConfig {
    sim::RobotConfig {
        radius: r.radius,
        initial_pose: to_sim_pose(pose_rad(r.initial_pose)),
        initial_cov: diag_cov(r.initial_sigma),
        model: sim::RobotModel::Velocity,
        alphas: r.alphas,
        noise: match r.noise {
            scenario::RobotNoise::Actuation => sim::NoiseMode::Actuation,
            scenario::RobotNoise::Odometry => sim::NoiseMode::Odometry,
        },
    }
}

/// The simulator's sensor, in SI units and radians.
pub fn sensor_config(sensor: &scenario::Sensor) -> sim::SensorConfig {
    sim::SensorConfig {
        kind: match sensor.kind {
            scenario::MeasurementKind::RangeBearing => sim::MeasurementKind::RangeBearing,
            scenario::MeasurementKind::Cartesian => sim::MeasurementKind::Cartesian,
        },
        min_range: sensor.min_range,
        max_range: sensor.max_range,
        fov: sensor.fov_deg.to_radians(),
        sigma_range0: sensor.sigma_range,
        k_range: sensor.sigma_range_per_m,
        sigma_bearing: sensor.sigma_bearing_deg.to_radians(),
        sigma_xy: sensor.sigma_xy,
        p_detect: sensor.p_detect,
        clutter_rate: sensor.clutter_rate,
        report_ids: sensor.report_ids,
        period: sensor.period,
    }
}

/// Where the scenario spells a simulator field (`sensor.fov`, `plan.segments[2].omega`, `limits.v_max`), and the
/// scale from SI to the scenario's unit: the one place, with the lowering functions, that knows both spellings.
pub fn schema_key(sim_field: &str) -> (String, f64) {
    let degrees = 180.0 / std::f64::consts::PI;
    let renamed = |key: &str| (key.to_string(), 1.0);
    match sim_field {
        "sensor.fov" => ("sensor.fov_deg".into(), degrees),
        "sensor.sigma_range0" => renamed("sensor.sigma_range"),
        "sensor.k_range" => renamed("sensor.sigma_range_per_m"),
        "sensor.sigma_bearing" => ("sensor.sigma_bearing_deg".into(), degrees),
        "limits.v_max" => renamed("controller.v_max"),
        "limits.omega_max" => ("controller.omega_max_deg".into(), degrees),
        "limits.goal_tolerance" => renamed("controller.goal_tolerance"),
        "plan.corners.radius" => renamed("plan.corner_radius"),
        f if f.starts_with("plan.") && f.ends_with("omega") => (format!("{f}_deg"), degrees),
        f => renamed(f),
    }
}

/// What the controller may command, in SI units and radians.
pub fn plan_limits(c: &scenario::Controller) -> sim::plan::Limits {
    sim::plan::Limits {
        v_max: c.v_max,
        omega_max: c.omega_max_deg.to_radians(),
        goal_tolerance: c.goal_tolerance,
    }
}

pub fn to_sim_pose(p: [f64; 3]) -> sim::Pose2 {
    sim::Pose2 {
        x: p[0],
        y: p[1],
        theta: p[2],
    }
}

/// The simulator's world from the schema's (obstacle angles to radians). Infallible: the world's rules are the
/// simulator's own ([`sim::WorldConfig::validate_fields`]).
pub fn world_config(w: &scenario::World) -> sim::WorldConfig {
    let landmarks = match &w.landmarks {
        scenario::Landmarks::List { points, ids } => sim::LandmarkLayout::List(
            points
                .iter()
                .enumerate()
                .map(|(i, p)| sim::Landmark {
                    id: ids
                        .as_ref()
                        .and_then(|ids| ids.get(i).copied())
                        .unwrap_or(i as u32),
                    position: *p,
                })
                .collect(),
        ),
        scenario::Landmarks::Boundary { count, inset } => sim::LandmarkLayout::Boundary {
            count: *count,
            inset: *inset,
        },
        scenario::Landmarks::Ring {
            center,
            radius,
            count,
        } => sim::LandmarkLayout::Ring {
            center: *center,
            radius: *radius,
            count: *count,
        },
        scenario::Landmarks::Grid { min, max, nx, ny } => sim::LandmarkLayout::Grid {
            min: *min,
            max: *max,
            nx: *nx,
            ny: *ny,
        },
        scenario::Landmarks::Random {
            count,
            min_spacing,
            margin,
        } => sim::LandmarkLayout::Random {
            count: *count,
            min_spacing: *min_spacing,
            margin: *margin,
        },
    };
    let obstacles = w
        .obstacles
        .iter()
        .map(|o| match o {
            scenario::Obstacle::Box {
                center,
                half_extents,
                angle_deg,
            } => sim::Obstacle::Box {
                center: *center,
                half_extents: *half_extents,
                angle: angle_deg.to_radians(),
            },
            scenario::Obstacle::Circle { center, radius } => sim::Obstacle::Circle {
                center: *center,
                radius: *radius,
            },
        })
        .collect();
    sim::WorldConfig {
        arena_min: w.arena_min,
        arena_max: w.arena_max,
        obstacles,
        landmarks,
    }
}

/// The simulator's plan, in SI units and radians.
pub fn sim_plan(plan: &scenario::Plan) -> sim::plan::Plan {
    use sim::plan::{CornerStyle, Plan, Segment};
    match plan {
        scenario::Plan::Square {
            side,
            laps,
            corners,
            corner_radius,
            counter_clockwise,
        } => Plan::Square {
            side: *side,
            laps: *laps,
            corners: match corners {
                scenario::Corners::Rotate => CornerStyle::RotateInPlace,
                scenario::Corners::Round => CornerStyle::Round {
                    radius: *corner_radius,
                },
            },
            counter_clockwise: *counter_clockwise,
        },
        scenario::Plan::Octagon {
            side,
            laps,
            counter_clockwise,
        } => Plan::Octagon {
            side: *side,
            laps: *laps,
            counter_clockwise: *counter_clockwise,
        },
        scenario::Plan::Circle {
            v,
            omega_deg,
            duration,
        } => Plan::Circle {
            v: *v,
            omega: omega_deg.to_radians(),
            duration: *duration,
        },
        scenario::Plan::Waypoints { points, laps } => Plan::Waypoints {
            points: points.clone(),
            laps: *laps,
        },
        scenario::Plan::Schedule { segments } => Plan::Schedule {
            segments: segments
                .iter()
                .map(|g| Segment {
                    v: g.v,
                    omega: g.omega_deg.to_radians(),
                    duration: g.duration,
                })
                .collect(),
        },
    }
}
