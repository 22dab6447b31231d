//! Plans and the controller, driven on the simulator.

use crate::util::{base_config, noise_free, sim};
use ekfslam_sim::plan::{Controller, CornerStyle, Limits, Plan, PlanError, Segment};
use ekfslam_sim::{Pose2, Real, SimConfig, wrap_angle};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

const LIMITS: Limits = Limits {
    v_max: 0.5,
    omega_max: 1.0,
    goal_tolerance: 0.01,
};

/// Runs `plan` on the truth pose until it finishes; returns the visited poses (start first).
fn drive(config: SimConfig, plan: &Plan, max_steps: usize) -> Vec<Pose2> {
    let mut s = sim(config, 5);
    let mut controller = Controller::new(plan, s.pose(), LIMITS).expect("valid plan");
    let mut poses = vec![s.pose()];
    for _ in 0..max_steps {
        let Some(u) = controller.control(s.pose(), 0.1) else {
            assert!(controller.is_finished());
            let (done, total) = controller.progress();
            assert!(done == total && total > 0, "{done} of {total} legs");
            return poses;
        };
        assert!(
            u.v.abs() <= LIMITS.v_max + 1e-12 && u.omega.abs() <= LIMITS.omega_max + 1e-12,
            "{u:?}"
        );
        let r = s.step(u);
        assert!(!r.bumped, "the plan stays clear of the walls");
        poses.push(r.pose);
    }
    panic!("the plan did not finish in {max_steps} steps");
}

fn min_distance(poses: &[Pose2], point: [Real; 2]) -> Real {
    poses
        .iter()
        .map(|p| (p.x - point[0]).hypot(p.y - point[1]))
        .fold(Real::INFINITY, Real::min)
}

fn square_config() -> SimConfig {
    let mut config = noise_free(base_config());
    config.robot.initial_pose = Pose2::new(-1.0, -1.0, 0.0);
    config
}

#[test]
fn a_noise_free_square_with_turns_on_the_spot_returns_to_its_start() {
    for ccw in [true, false] {
        let plan = Plan::Square {
            side: 2.0,
            laps: 2,
            corners: CornerStyle::RotateInPlace,
            counter_clockwise: ccw,
        };
        let poses = drive(square_config(), &plan, 5000);
        let end = poses.last().copied().unwrap_or(poses[0]);
        assert!(
            (end.x + 1.0).hypot(end.y + 1.0) <= LIMITS.goal_tolerance,
            "{end:?}"
        );
        let y = if ccw { 1.0 } else { -3.0 };
        for corner in [[1.0, -1.0], [1.0, y], [-1.0, y]] {
            assert!(
                min_distance(&poses, corner) <= LIMITS.goal_tolerance,
                "corner {corner:?} missed"
            );
        }
        assert!(
            poses.len() > 2 * 4 * 40,
            "two laps of 8 m at 0.5 m/s take over 320 steps"
        );
    }
}

#[test]
fn a_noise_free_square_with_round_corners_returns_to_its_start_and_cuts_the_corners() {
    let radius = 0.3;
    let plan = Plan::Square {
        side: 2.0,
        laps: 1,
        corners: CornerStyle::Round { radius },
        counter_clockwise: true,
    };
    let poses = drive(square_config(), &plan, 5000);
    let end = poses.last().copied().unwrap_or(poses[0]);
    assert!(
        (end.x + 1.0).hypot(end.y + 1.0) <= LIMITS.goal_tolerance,
        "{end:?}"
    );
    // An arc of radius r tangent to both sides passes r(√2 − 1) from the corner.
    let cut = radius * (2f64.sqrt() - 1.0);
    for corner in [[1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]] {
        let d = min_distance(&poses, corner);
        assert!(
            (d - cut).abs() < 0.03,
            "corner {corner:?}: passed at {d}, expected about {cut}"
        );
    }
}

#[test]
fn a_noise_free_octagon_returns_to_its_start() {
    let side = 1.0 / (1.0 + 2f64.sqrt());
    let plan = Plan::Octagon {
        side,
        laps: 2,
        counter_clockwise: true,
    };
    let poses = drive(square_config(), &plan, 5000);
    let end = poses.last().copied().unwrap_or(poses[0]);
    assert!(
        (end.x + 1.0).hypot(end.y + 1.0) <= LIMITS.goal_tolerance,
        "{end:?}"
    );
    // The second vertex: one side along +x, then one at 45°.
    let v2 = [-1.0 + side + side / 2f64.sqrt(), -1.0 + side / 2f64.sqrt()];
    assert!(min_distance(&poses, v2) <= LIMITS.goal_tolerance);
}

#[test]
fn the_square_closes_on_the_pose_it_is_given_even_with_motion_noise() {
    let mut config = square_config();
    config.noise_free = false;
    config.robot.alphas = [0.05, 0.01, 0.01, 0.05, 0.01, 0.01];
    let plan = Plan::Square {
        side: 2.0,
        laps: 1,
        corners: CornerStyle::RotateInPlace,
        counter_clockwise: true,
    };
    let poses = drive(config, &plan, 5000);
    let end = poses.last().copied().unwrap_or(poses[0]);
    assert!(
        (end.x + 1.0).hypot(end.y + 1.0) <= LIMITS.goal_tolerance,
        "{end:?}"
    );
}

#[test]
fn waypoints_are_visited_in_order_and_repeated_per_lap() {
    let points = vec![[1.0, 0.0], [1.0, 1.5], [-2.0, 1.0]];
    let plan = Plan::Waypoints {
        points: points.clone(),
        laps: 2,
    };
    let poses = drive(square_config(), &plan, 5000);
    let end = poses.last().copied().unwrap_or(poses[0]);
    assert!(
        (end.x + 2.0).hypot(end.y - 1.0) <= LIMITS.goal_tolerance,
        "{end:?}"
    );
    let first_visit = |p: [Real; 2]| {
        poses
            .iter()
            .position(|q| (q.x - p[0]).hypot(q.y - p[1]) <= LIMITS.goal_tolerance)
    };
    let visits: Vec<_> = points
        .iter()
        .map(|p| first_visit(*p).expect("visited"))
        .collect();
    assert!(visits.windows(2).all(|w| w[0] < w[1]), "{visits:?}");
    // The second lap goes back to the first point after the last one.
    let back = poses[visits[2]..]
        .iter()
        .any(|q| (q.x - 1.0).hypot(q.y) <= LIMITS.goal_tolerance);
    assert!(back);
}

#[test]
fn a_schedule_lasts_exactly_its_durations() {
    let plan = Plan::Schedule {
        segments: vec![
            Segment {
                v: 0.5,
                omega: 0.0,
                duration: 1.0,
            },
            Segment {
                v: 0.0,
                omega: 1.0,
                duration: 0.55,
            },
            Segment {
                v: 0.3,
                omega: 0.0,
                duration: 0.0,
            },
        ],
    };
    let poses = drive(square_config(), &plan, 100);
    assert_eq!(poses.len(), 1 + 10 + 6);
    let end = poses[poses.len() - 1];
    assert!(
        (end.x - -0.5).abs() < 1e-9 && (end.y + 1.0).abs() < 1e-9,
        "{end:?}"
    );
    assert!((end.theta - 0.55).abs() < 1e-9, "{end:?}");
}

#[test]
fn a_full_circle_comes_back_to_its_start() {
    let plan = Plan::Circle {
        v: 0.5,
        omega: 0.5,
        duration: TAU / 0.5,
    };
    let poses = drive(square_config(), &plan, 1000);
    let end = poses[poses.len() - 1];
    assert!(
        (end.x + 1.0).abs() < 1e-9 && (end.y + 1.0).abs() < 1e-9,
        "{end:?}"
    );
    assert!(wrap_angle(end.theta).abs() < 1e-9);
    let top = poses.iter().map(|p| p.y).fold(Real::MIN, Real::max);
    assert!(
        (top - 1.0).abs() < 1e-3,
        "a circle of radius 1 reaches y = 1: {top}"
    );
}

#[test]
fn the_controller_turns_on_the_spot_for_a_goal_behind_it() {
    let plan = Plan::Waypoints {
        points: vec![[-3.0, 0.0]],
        laps: 1,
    };
    let mut c = Controller::new(&plan, Pose2::new(0.0, 0.0, 0.0), LIMITS).expect("valid");
    let u = c
        .control(Pose2::new(0.0, 0.0, 0.0), 0.1)
        .expect("not finished");
    assert_eq!(u.v, 0.0);
    assert!((u.omega.abs() - LIMITS.omega_max).abs() < 1e-12);
    // Facing it: full speed ahead, no turn.
    let u = c
        .control(Pose2::new(0.0, 0.0, PI), 0.1)
        .expect("not finished");
    assert!(
        (u.v - LIMITS.v_max).abs() < 1e-12 && u.omega.abs() < 1e-12,
        "{u:?}"
    );
    // Near the goal it slows down.
    let u = c
        .control(Pose2::new(-2.8, 0.0, PI), 0.1)
        .expect("not finished");
    assert!(u.v < 0.25 && u.v > 0.0, "{u:?}");
    // At the goal it is done.
    assert_eq!(c.control(Pose2::new(-3.0, 0.005, FRAC_PI_2), 0.1), None);
}

#[test]
fn invalid_plans_are_refused() {
    let start = Pose2::new(0.0, 0.0, 0.0);
    let field = |plan: Plan, limits: Limits| match Controller::new(&plan, start, limits) {
        Err(PlanError::Invalid { field, .. }) => field,
        Ok(_) => panic!("{plan:?} should be refused"),
    };
    let square = |side, laps, corners| Plan::Square {
        side,
        laps,
        corners,
        counter_clockwise: true,
    };
    assert_eq!(
        field(square(-1.0, 1, CornerStyle::RotateInPlace), LIMITS),
        "plan.side"
    );
    assert_eq!(
        field(square(1.0, 0, CornerStyle::RotateInPlace), LIMITS),
        "plan.laps"
    );
    assert_eq!(
        field(square(1.0, 1, CornerStyle::Round { radius: 0.6 }), LIMITS),
        "plan.corners.radius"
    );
    assert_eq!(
        field(
            Plan::Waypoints {
                points: vec![],
                laps: 1
            },
            LIMITS
        ),
        "plan.points"
    );
    assert_eq!(
        field(
            Plan::Circle {
                v: 2.0,
                omega: 0.1,
                duration: 1.0
            },
            LIMITS
        ),
        "plan.v"
    );
    let schedule = Plan::Schedule {
        segments: vec![Segment {
            v: 0.1,
            omega: 0.1,
            duration: -1.0,
        }],
    };
    assert_eq!(field(schedule, LIMITS), "plan.segments[0].duration");
    let bad_limits = Limits {
        goal_tolerance: 0.0,
        ..LIMITS
    };
    assert_eq!(
        field(square(1.0, 1, CornerStyle::RotateInPlace), bad_limits),
        "limits.goal_tolerance"
    );
}

/// A waypoint the robot cannot reach (inside an obstacle) is given up after its time budget, and the plan goes on
/// to the next one instead of pushing against the obstacle until the run's end.
#[test]
fn an_unreachable_waypoint_is_given_up_and_the_plan_goes_on() {
    let mut config = noise_free(base_config());
    config.world.obstacles = vec![ekfslam_sim::Obstacle::Circle {
        center: [2.0, 0.0],
        radius: 0.5,
    }];
    let plan = Plan::Waypoints {
        points: vec![[2.0, 0.0], [0.0, 2.0]],
        laps: 1,
    };
    let mut s = sim(config, 5);
    let mut controller = Controller::new(&plan, s.pose(), LIMITS).expect("valid plan");
    let mut bumps = 0;
    let mut steps = 0;
    while let Some(u) = controller.control(s.pose(), 0.1) {
        bumps += usize::from(s.step(u).bumped);
        steps += 1;
        assert!(steps < 2000, "the plan never finished");
    }
    assert_eq!(controller.abandoned_legs(), 1);
    assert!(bumps > 0, "the obstacle was hit");
    let p = s.pose();
    assert!(
        (p.x - 0.0).hypot(p.y - 2.0) <= LIMITS.goal_tolerance,
        "reached the second waypoint: {p:?}"
    );
}

/// Regression: `plan.laps = 4294967295` expanded every lap into legs up front (19.7 GB whatever `--steps` said).
/// Legs are now generated as the controller reaches them: building a plan allocates the same few bytes for
/// any number of laps, and a run of such a plan is bounded by the caller's step count.
#[test]
fn plans_of_many_laps_allocate_nothing_per_lap() {
    let start = Pose2::new(0.0, 0.0, 0.0);
    let plans = |laps| {
        [
            Plan::Square {
                side: 2.0,
                laps,
                corners: CornerStyle::RotateInPlace,
                counter_clockwise: true,
            },
            Plan::Square {
                side: 2.0,
                laps,
                corners: CornerStyle::Round { radius: 0.3 },
                counter_clockwise: true,
            },
            Plan::Octagon {
                side: 1.0,
                laps,
                counter_clockwise: false,
            },
            Plan::Waypoints {
                points: vec![[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
                laps,
            },
        ]
    };
    for (few, many) in plans(1).iter().zip(plans(100_000).iter()) {
        let (_, small) = crate::alloc::bytes_allocated_by(|| Controller::new(few, start, LIMITS));
        let (_, large) = crate::alloc::bytes_allocated_by(|| Controller::new(many, start, LIMITS));
        assert!(
            large <= small,
            "{many:?}: {large} bytes for 1e5 laps, {small} for one"
        );
    }
    for plan in plans(u32::MAX) {
        let mut s = sim(square_config(), 1);
        let mut c = Controller::new(&plan, s.pose(), LIMITS).expect("valid plan");
        for _ in 0..2000 {
            let u = c
                .control(s.pose(), 0.1)
                .expect("4294967295 laps do not end");
            s.step(u);
        }
    }
}
