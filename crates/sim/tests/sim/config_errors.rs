//! Invalid configurations are refused with the right error and a message naming the field.

use crate::util::{base_config, with_landmarks};
use ekfslam_sim::{LandmarkLayout, Obstacle, Pose2, PoseSource, SimConfig, SimError, Simulator};

fn error_of(config: SimConfig) -> SimError {
    match Simulator::new(config, 0) {
        Ok(_) => panic!("the config should be refused"),
        Err(e) => e,
    }
}

#[test]
fn a_robot_starting_inside_an_obstacle_is_refused() {
    let mut config = base_config();
    config.world.obstacles = vec![
        Obstacle::Circle {
            center: [3.0, 3.0],
            radius: 0.3,
        },
        Obstacle::Box {
            center: [-3.0, 3.0],
            half_extents: [0.3, 0.3],
            angle: 0.2,
        },
        Obstacle::Box {
            center: [1.2, 0.4],
            half_extents: [0.5, 0.5],
            angle: 0.0,
        },
    ];
    config.robot.initial_pose = Pose2::new(1.2, 0.4, 0.0);
    let e = error_of(config.clone());
    assert!(
        matches!(
            e,
            SimError::StartInsideObstacle {
                which: PoseSource::Configured,
                obstacle: 2,
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "robot.initial_pose (1.2, 0.4) is inside obstacle 2"
    );

    config.robot.initial_pose = Pose2::new(3.0, 2.55, 0.0); // 0.25 from the circle's centre, radius 0.3 + 0.2
    let e = error_of(config);
    assert!(
        matches!(e, SimError::StartOverlapsObstacle { obstacle: 0, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("overlaps obstacle 0"), "{e}");
}

#[test]
fn a_robot_that_does_not_fit_in_the_arena_is_refused() {
    let mut config = base_config();
    config.robot.initial_pose = Pose2::new(4.9, 0.0, 0.0);
    let e = error_of(config);
    assert!(matches!(e, SimError::StartOutsideArena { .. }), "{e:?}");
    assert!(
        e.to_string().starts_with("robot.initial_pose (4.9, 0)"),
        "{e}"
    );
}

#[test]
fn empty_landmark_sets_are_refused() {
    let e = error_of(with_landmarks(base_config(), &[]));
    assert!(matches!(e, SimError::NoLandmarks), "{e:?}");
    for layout in [
        LandmarkLayout::Ring {
            center: [0.0, 0.0],
            radius: 1.0,
            count: 0,
        },
        LandmarkLayout::Grid {
            min: [0.0, 0.0],
            max: [1.0, 1.0],
            nx: 0,
            ny: 3,
        },
        LandmarkLayout::Boundary {
            count: 0,
            inset: 0.1,
        },
        LandmarkLayout::Random {
            count: 0,
            min_spacing: 0.1,
            margin: 0.1,
        },
    ] {
        let mut config = base_config();
        config.world.landmarks = layout;
        assert!(matches!(error_of(config), SimError::NoLandmarks));
    }
}

#[test]
fn bad_sizes_name_their_field() {
    type Change = Box<dyn Fn(&mut SimConfig)>;
    let cases: Vec<(Change, &str)> = vec![
        (Box::new(|c| c.robot.radius = -0.1), "robot.radius"),
        (Box::new(|c| c.robot.radius = f64::NAN), "robot.radius"),
        (
            Box::new(|c| c.world.arena_max = [-6.0, 5.0]),
            "world.arena_max",
        ),
        (Box::new(|c| c.dt = 0.0), "dt"),
        (Box::new(|c| c.sensor.fov = 0.0), "sensor.fov"),
        (Box::new(|c| c.sensor.fov = 7.0), "sensor.fov"),
        (Box::new(|c| c.sensor.max_range = 0.05), "sensor.max_range"),
        (Box::new(|c| c.sensor.p_detect = 1.5), "sensor.p_detect"),
        (
            Box::new(|c| c.sensor.clutter_rate = -1.0),
            "sensor.clutter_rate",
        ),
        (
            Box::new(|c| c.sensor.sigma_bearing = -0.1),
            "sensor.sigma_bearing",
        ),
        (Box::new(|c| c.sensor.period = 0), "sensor.period"),
        (Box::new(|c| c.robot.alphas[3] = -1.0), "robot.alphas[3]"),
        (
            Box::new(|c| {
                c.world.obstacles = vec![Obstacle::Circle {
                    center: [3.0, 3.0],
                    radius: 0.0,
                }]
            }),
            "world.obstacles[0].radius",
        ),
        (
            Box::new(|c| {
                c.world.obstacles = vec![
                    Obstacle::Circle {
                        center: [3.0, 3.0],
                        radius: 0.5,
                    },
                    Obstacle::Box {
                        center: [3.0, 3.0],
                        half_extents: [0.5, -1.0],
                        angle: 0.0,
                    },
                ]
            }),
            "world.obstacles[1].half_extents",
        ),
        (
            Box::new(|c| {
                c.world.landmarks = LandmarkLayout::Ring {
                    center: [0.0, 0.0],
                    radius: -1.0,
                    count: 3,
                }
            }),
            "world.landmarks.radius",
        ),
        (
            Box::new(|c| {
                c.world.landmarks = LandmarkLayout::Boundary {
                    count: 3,
                    inset: 5.0,
                }
            }),
            "world.landmarks.inset",
        ),
    ];
    for (change, field) in cases {
        let mut config = base_config();
        change(&mut config);
        let e = error_of(config);
        assert!(
            matches!(&e, SimError::InvalidValue { field: f, .. } if f.starts_with(field)),
            "{field}: {e:?}"
        );
        assert!(e.to_string().starts_with(field), "{e}");
    }
}

#[test]
fn a_non_psd_initial_covariance_is_refused() {
    let mut config = base_config();
    config.robot.initial_cov = [[0.01, 0.02, 0.0], [0.02, 0.01, 0.0], [0.0, 0.0, 0.01]];
    let e = error_of(config.clone());
    assert!(matches!(e, SimError::InitialCovNotPsd { .. }), "{e:?}");
    assert!(e.to_string().starts_with("robot.initial_cov"));
    config.robot.initial_cov = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, -1e-3]];
    assert!(matches!(
        error_of(config),
        SimError::InitialCovNotPsd { .. }
    ));
}

#[test]
fn landmark_problems_are_refused() {
    let e = error_of(with_landmarks(base_config(), &[[0.0, 1.0], [6.0, 0.0]]));
    assert!(
        matches!(e, SimError::LandmarkOutsideArena { id: 1, .. }),
        "{e:?}"
    );

    let mut config = with_landmarks(base_config(), &[[0.0, 1.0], [3.0, 3.0]]);
    config.world.obstacles = vec![Obstacle::Circle {
        center: [3.0, 3.0],
        radius: 0.5,
    }];
    let e = error_of(config.clone());
    assert!(
        matches!(
            e,
            SimError::LandmarkInsideObstacle {
                id: 1,
                obstacle: 0,
                ..
            }
        ),
        "{e:?}"
    );
    // On the obstacle's face is fine (a tag on a box).
    config.world.landmarks = LandmarkLayout::List(vec![ekfslam_sim::Landmark {
        id: 4,
        position: [3.5, 3.0],
    }]);
    assert!(Simulator::new(config, 0).is_ok());

    let mut config = base_config();
    config.world.landmarks = LandmarkLayout::List(vec![
        ekfslam_sim::Landmark {
            id: 3,
            position: [1.0, 1.0],
        },
        ekfslam_sim::Landmark {
            id: 3,
            position: [2.0, 1.0],
        },
    ]);
    assert!(matches!(
        error_of(config),
        SimError::DuplicateLandmarkId { id: 3 }
    ));

    let mut config = base_config();
    config.world.landmarks = LandmarkLayout::Random {
        count: 200,
        min_spacing: 2.0,
        margin: 0.5,
    };
    let e = error_of(config);
    assert!(
        matches!(e, SimError::LandmarkPlacement { count: 200, .. }),
        "{e:?}"
    );
    assert!(e.to_string().starts_with("world.landmarks"));
}

#[test]
fn a_drawn_start_inside_an_obstacle_is_reported_as_drawn() {
    let mut config = base_config();
    config.world.obstacles = vec![Obstacle::Box {
        center: [0.0, 0.0],
        half_extents: [5.0, 0.5],
        angle: 0.0,
    }];
    config.world.landmarks = LandmarkLayout::Boundary {
        count: 8,
        inset: 0.0,
    };
    config.robot.initial_pose = Pose2::new(0.0, 0.8, 0.0);
    config.robot.initial_cov = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]];
    let refused = (0..40)
        .filter_map(|seed| Simulator::new(config.clone(), seed).err())
        .collect::<Vec<_>>();
    assert!(!refused.is_empty() && refused.len() < 40);
    for e in refused {
        let drawn = matches!(
            e,
            SimError::StartInsideObstacle {
                which: PoseSource::Drawn,
                ..
            } | SimError::StartOverlapsObstacle {
                which: PoseSource::Drawn,
                ..
            } | SimError::StartOutsideArena {
                which: PoseSource::Drawn,
                ..
            }
        );
        assert!(drawn, "{e:?}");
    }
}
