//! Regression: sizes a user controls are refused above documented limits, with the field and the limit in the
//! message, before anything is allocated for them; and inside the limits the simulator is exact.

use crate::alloc::bytes_allocated_by;
use crate::util::{base_config, noise_free, sim, with_landmarks};
use ekfslam_sim::plan::{
    Controller, CornerStyle, Limits, MAX_SEGMENTS, MAX_WAYPOINTS, Plan, Segment,
};
use ekfslam_sim::{
    Control, LandmarkLayout, MAX_ARENA_COORDINATE, MAX_LANDMARKS, MIN_ROBOT_RADIUS, Pose2, Real,
    SimConfig, SimError, Simulator,
};

fn refusal(config: SimConfig) -> (String, String) {
    let (result, bytes) = bytes_allocated_by(|| Simulator::new(config, 0).err());
    assert!(bytes < 1 << 20, "{bytes} bytes allocated before refusing");
    match result {
        Some(SimError::InvalidValue { field, reason }) => (field, reason),
        other => panic!("expected a refusal naming a field, got {other:?}"),
    }
}

/// `count = 18446744073709551615` panicked with "capacity overflow"; `count = 1e9` took 6.9 GB.
#[test]
fn landmark_counts_beyond_the_limit_are_refused_without_allocating() {
    for count in [usize::MAX, 1_000_000_000, MAX_LANDMARKS + 1] {
        let layouts = [
            LandmarkLayout::Boundary { count, inset: 0.0 },
            LandmarkLayout::Ring {
                center: [0.0, 0.0],
                radius: 3.0,
                count,
            },
            LandmarkLayout::Random {
                count,
                min_spacing: 0.0,
                margin: 0.1,
            },
        ];
        for layout in layouts {
            let mut config = base_config();
            config.world.landmarks = layout;
            let (field, reason) = refusal(config);
            assert_eq!(field, "world.landmarks.count");
            assert!(
                reason.contains(&count.to_string()) && reason.contains("limit of 10000"),
                "{reason}"
            );
        }
    }
    let mut config = base_config();
    config.world.landmarks = LandmarkLayout::Grid {
        min: [-4.0, -4.0],
        max: [4.0, 4.0],
        nx: usize::MAX,
        ny: 3,
    };
    let (field, reason) = refusal(config);
    assert!(
        field.starts_with("world.landmarks.nx") && reason.contains("10000"),
        "{field}: {reason}"
    );
    let points: Vec<[Real; 2]> = (0..=MAX_LANDMARKS)
        .map(|i| [0.0, -4.0 + i as Real * 1e-4])
        .collect();
    let (result, _) =
        bytes_allocated_by(|| Simulator::new(with_landmarks(base_config(), &points), 0).err());
    assert!(
        matches!(result, Some(SimError::InvalidValue { field, .. }) if field == "world.landmarks")
    );
}

/// At the limit a layout is built quickly: 10⁴ random landmarks with a spacing check against each other.
#[test]
fn the_largest_layouts_are_built() {
    let mut config = base_config();
    config.world.arena_min = [-60.0, -60.0];
    config.world.arena_max = [60.0, 60.0];
    config.world.landmarks = LandmarkLayout::Random {
        count: MAX_LANDMARKS,
        min_spacing: 0.1,
        margin: 0.5,
    };
    assert_eq!(sim(config.clone(), 1).landmarks().len(), MAX_LANDMARKS);
    config.world.landmarks = LandmarkLayout::Boundary {
        count: MAX_LANDMARKS,
        inset: 0.0,
    };
    assert_eq!(sim(config, 1).landmarks().len(), MAX_LANDMARKS);
}

/// `arena_max = [1e16, 1e16]` validated, and every step bumped: the left wall's face, at −0.5 − 5e15 + 5e15,
/// rounds to 0, through the robot at the origin.
#[test]
fn arenas_beyond_f64_precision_are_refused() {
    let mut config = base_config();
    config.world.arena_min = [-0.5, -0.5];
    config.world.arena_max = [1e16, 1e16];
    config.robot.radius = 0.08;
    let (field, reason) = refusal(config.clone());
    assert_eq!(field, "world.arena_max");
    assert!(reason.contains("1e6 m"), "{reason}");
    config.world.arena_min = [-1e7, 0.0];
    config.world.arena_max = [1.0, 1.0];
    assert_eq!(refusal(config).0, "world.arena_min");

    let mut config = base_config();
    config.robot.radius = 1e-5;
    let (field, reason) = refusal(config);
    assert_eq!(field, "robot.radius");
    assert!(reason.contains(&MIN_ROBOT_RADIUS.to_string()), "{reason}");
}

/// The largest arena allowed, the robot in its far corner (the worst rounding): free motion is the exact arc,
/// and a bump stops the robot the contact skin (1 µm) short of the wall, to 1 %.
#[test]
fn at_the_arena_limit_motion_and_bumps_are_exact() {
    let l = MAX_ARENA_COORDINATE;
    let mut config = noise_free(with_landmarks(base_config(), &[[-l + 1.0, -l + 1.0]]));
    config.world.arena_min = [-l, -l];
    config.world.arena_max = [l, l];
    // 0.85 m from touching: the contact falls inside a step, not on a step boundary.
    config.robot.initial_pose = Pose2::new(-l + 1.05, -l + 1.0, std::f64::consts::PI);
    let mut s = sim(config.clone(), 0);
    for _ in 0..300 {
        let before = s.pose();
        let r = s.step(Control::new(0.1, 0.5));
        assert!(!r.bumped, "{:?}", r.pose);
        let arc = ekfslam_sim::arc_motion(before, 0.1, 0.5, 0.1);
        assert!((r.pose.x - arc.x).abs() < 1e-9 && (r.pose.y - arc.y).abs() < 1e-9);
    }
    let mut s = sim(config, 0);
    let bumped = (0..20)
        .filter(|_| s.step(Control::new(1.0, 0.0)).bumped)
        .count();
    assert!(bumped > 5);
    let gap = s.pose().x - 0.2 - (-l);
    assert!((gap - 1e-6).abs() < 1e-8, "stopped {gap} m from the wall");
}

const LIMITS: Limits = Limits {
    v_max: 0.5,
    omega_max: 1.0,
    goal_tolerance: 0.01,
};

fn plan_refusal(plan: &Plan) -> (String, String) {
    match Controller::new(plan, Pose2::new(0.0, 0.0, 0.0), LIMITS) {
        Err(ekfslam_sim::plan::PlanError::Invalid { field, reason }) => (field, reason),
        Ok(_) => panic!("refused"),
    }
}

#[test]
fn plans_beyond_the_point_and_segment_limits_are_refused() {
    let (field, reason) = plan_refusal(&Plan::Waypoints {
        points: vec![[1.0, 1.0]; MAX_WAYPOINTS + 1],
        laps: 1,
    });
    assert_eq!(field, "plan.points");
    assert!(reason.contains("limit of 100000"), "{reason}");
    let segment = Segment {
        v: 0.1,
        omega: 0.0,
        duration: 1.0,
    };
    let (field, reason) = plan_refusal(&Plan::Schedule {
        segments: vec![segment.clone(); MAX_SEGMENTS + 1],
    });
    assert_eq!(field, "plan.segments");
    assert!(reason.contains("limit of 100000"), "{reason}");
    // At the limits they are accepted.
    assert!(
        Controller::new(
            &Plan::Waypoints {
                points: vec![[1.0, 1.0]; MAX_WAYPOINTS],
                laps: 1
            },
            Pose2::new(0.0, 0.0, 0.0),
            LIMITS
        )
        .is_ok()
    );
}

/// Waypoints outside the arena were accepted, and the robot bumped for 919 of 1000 steps.
#[test]
fn plan_points_the_robot_cannot_reach_are_refused() {
    let config = base_config(); // arena [−5, 5]², robot radius 0.2
    let w = &config.world;
    let check = |plan: &Plan, start: Pose2| {
        plan.check_inside_arena(start, w.arena_min, w.arena_max, config.robot.radius)
    };
    let origin = Pose2::new(0.0, 0.0, 0.0);
    let waypoints = |points: Vec<[Real; 2]>| Plan::Waypoints { points, laps: 2 };
    assert_eq!(
        check(&waypoints(vec![[1.0, 1.0], [4.8, -4.8]]), origin),
        Ok(())
    );
    for (bad, index) in [([6.0, 0.0], 1), ([0.0, -4.85], 1), ([4.81, 4.0], 1)] {
        let Err(ekfslam_sim::plan::PlanError::Invalid { field, reason }) =
            check(&waypoints(vec![[1.0, 1.0], bad]), origin)
        else {
            panic!("{bad:?} accepted")
        };
        assert_eq!(field, format!("plan.points[{index}]"));
        assert!(
            reason.contains("[-4.8, 4.8]") && reason.contains("radius 0.2"),
            "{reason}"
        );
    }
    let square = |side| Plan::Square {
        side,
        laps: 3,
        corners: CornerStyle::Round { radius: 0.1 },
        counter_clockwise: true,
    };
    assert_eq!(check(&square(4.7), origin), Ok(()));
    let Err(ekfslam_sim::plan::PlanError::Invalid { field, .. }) = check(&square(4.9), origin)
    else {
        panic!("a square leaving the arena accepted")
    };
    assert_eq!(field, "plan.side");
    let octagon = Plan::Octagon {
        side: 2.0,
        laps: 1,
        counter_clockwise: false,
    };
    // Clockwise from the origin facing +x: the octagon hangs below the start, 2 + 2√2 ≈ 4.83 deep.
    assert!(check(&octagon, Pose2::new(0.0, 0.0, 0.0)).is_err());
    assert_eq!(check(&octagon, Pose2::new(-1.0, 4.5, 0.0)), Ok(()));
    let circle = Plan::Circle {
        v: 0.5,
        omega: 0.1,
        duration: 100.0,
    };
    assert_eq!(
        check(&circle, origin),
        Ok(()),
        "open-loop plans are not checked"
    );
}

/// A random layout at the count limit that cannot be placed: 10⁷ attempts, each checked against the points
/// near it only (before, against all of the ~7000 placed: about 7·10¹⁰ distance checks).
#[test]
fn an_impossible_random_layout_at_the_limit_fails_in_bounded_time() {
    let mut config = base_config();
    config.world.landmarks = LandmarkLayout::Random {
        count: MAX_LANDMARKS,
        min_spacing: 0.1,
        margin: 0.0,
    };
    let started = std::time::Instant::now();
    let e = Simulator::new(config, 0).err();
    let Some(SimError::LandmarkPlacement {
        placed, attempts, ..
    }) = e
    else {
        panic!("{e:?}")
    };
    assert_eq!(attempts, MAX_LANDMARKS * 1000);
    assert!((5000..MAX_LANDMARKS).contains(&placed), "{placed}");
    // 3.5 s in the dev profile on a shared 2-core machine; the bound only catches a return to the quadratic scan.
    assert!(started.elapsed().as_secs() < 120, "{:?}", started.elapsed());
}
