//! Motion: the α-noise, the exact arc, and collisions with walls and obstacles.

use crate::util::{base_config, close, noise_free, signed_distance, sim};
use ekfslam_sim::{Control, Obstacle, Pose2, Real, motion_noise_variances, wrap_angle};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use statrs::distribution::{ChiSquared, ContinuousCDF, Normal};

/// Two-sided bounds at significance `alpha` for the mean of `n` zero-mean normal samples of `variance`, and
/// for the sum of their squares divided by the variance (χ² with n dof).
fn bounds(n: usize, variance: Real, alpha: Real) -> (Real, (Real, Real)) {
    let z = Normal::new(0.0, 1.0)
        .unwrap()
        .inverse_cdf(1.0 - alpha / 2.0);
    let chi2 = ChiSquared::new(n as Real).unwrap();
    (
        (variance / n as Real).sqrt() * z,
        (
            chi2.inverse_cdf(alpha / 2.0),
            chi2.inverse_cdf(1.0 - alpha / 2.0),
        ),
    )
}

#[test]
fn sampled_control_noise_matches_the_alpha_formula() {
    let alphas = [0.04, 0.01, 0.02, 0.09, 0.005, 0.03];
    let mut config = base_config();
    config.world.arena_min = [-1000.0, -1000.0];
    config.world.arena_max = [1000.0, 1000.0];
    config.robot.alphas = alphas;
    let n = 2000;
    // At significance 1e-3 per check and 27 checks the test is wrong by chance with probability < 3 %, and at
    // this fixed seed it is a deterministic verdict; swapping two alphas moves a variance by a factor of 2 to 9,
    // far outside the ±10 % the χ² bounds allow at n = 2000.
    for (case, u) in [
        Control::new(1.0, 0.0),
        Control::new(0.0, 1.0),
        Control::new(0.8, -0.6),
    ]
    .into_iter()
    .enumerate()
    {
        let expected = motion_noise_variances(&alphas, u);
        let mut s = sim(config.clone(), 100 + case as u64);
        let mut samples = [vec![], vec![], vec![]];
        for _ in 0..n {
            let r = s.step(u);
            samples[0].push(r.applied.v - u.v);
            samples[1].push(r.applied.omega - u.omega);
            samples[2].push(r.gamma);
        }
        for (k, xs) in samples.iter().enumerate() {
            let (mean_bound, (lo, hi)) = bounds(n, expected[k], 1e-3);
            let mean = xs.iter().sum::<Real>() / n as Real;
            let chi2 = xs.iter().map(|x| x * x).sum::<Real>() / expected[k];
            assert!(
                mean.abs() <= mean_bound,
                "case {case} component {k}: mean {mean} beyond ±{mean_bound}"
            );
            assert!(
                (lo..=hi).contains(&chi2),
                "case {case} component {k}: χ² {chi2} outside [{lo}, {hi}]"
            );
        }
    }
}

#[test]
fn noise_free_straight_motion_matches_the_closed_form() {
    let mut config = noise_free(base_config());
    config.robot.initial_pose = Pose2::new(-1.0, 0.5, 0.3);
    let mut s = sim(config, 0);
    for _ in 0..20 {
        let r = s.step(Control::new(1.0, 0.0));
        assert!(!r.bumped);
    }
    let p = s.pose();
    assert!((p.x - (-1.0 + 2.0 * 0.3f64.cos())).abs() < 1e-9, "{p:?}");
    assert!((p.y - (0.5 + 2.0 * 0.3f64.sin())).abs() < 1e-9, "{p:?}");
    assert!((p.theta - 0.3).abs() < 1e-12);
    assert_eq!(s.step_index(), 20);
    assert!(close(s.time(), 2.0, 1e-12));
}

#[test]
fn noise_free_arc_motion_matches_the_closed_form() {
    let (v, w) = (0.8, 0.5);
    let start = Pose2::new(0.5, -0.5, 2.9);
    let mut config = noise_free(base_config());
    config.robot.initial_pose = start;
    let mut s = sim(config, 0);
    for k in 1..=100 {
        s.step(Control::new(v, w));
        // Table 5.3 over the whole elapsed time: a sequence of arcs of one curvature is one arc.
        let t = k as Real * 0.1;
        let r = v / w;
        let x = start.x - r * start.theta.sin() + r * (start.theta + w * t).sin();
        let y = start.y + r * start.theta.cos() - r * (start.theta + w * t).cos();
        let p = s.pose();
        assert!(
            (p.x - x).abs() < 1e-9 && (p.y - y).abs() < 1e-9,
            "step {k}: {p:?} vs ({x}, {y})"
        );
        assert!(wrap_angle(p.theta - (start.theta + w * t)).abs() < 1e-9);
        assert!(p.theta > -std::f64::consts::PI && p.theta <= std::f64::consts::PI);
    }
    let body = s.body_pose().expect("robot body exists");
    assert!((body.x - s.pose().x).abs() < 1e-12 && (body.y - s.pose().y).abs() < 1e-12);
}

#[test]
fn a_head_on_drive_into_a_wall_bumps_and_stops_a_radius_short() {
    let mut s = sim(noise_free(base_config()), 0);
    let mut first_bump = None;
    for k in 0..80 {
        let r = s.step(Control::new(1.0, 0.0));
        if r.bumped && first_bump.is_none() {
            first_bump = Some(k);
        }
    }
    // The wall is at x = 5 and the robot radius is 0.2: 48 free steps of 0.1 m bring the centre to 4.8.
    assert!(matches!(first_bump, Some(47 | 48)), "{first_bump:?}");
    let x = s.pose().x;
    assert!((x - 4.8).abs() < 1e-5 && x <= 4.8 + 1e-9, "x = {x}");
    assert!(s.pose().y.abs() < 1e-12);
    // Still pressing: no further motion, still bumped.
    let r = s.step(Control::new(1.0, 0.0));
    assert!(r.bumped && (r.pose.x - x).abs() < 1e-9);
    // Backing away is free.
    let r = s.step(Control::new(-1.0, 0.0));
    assert!(!r.bumped && (r.pose.x - (x - 0.1)).abs() < 1e-9);
}

#[test]
fn a_robot_against_a_wall_can_drive_along_it_and_turn() {
    let mut s = sim(noise_free(base_config()), 0);
    for _ in 0..60 {
        s.step(Control::new(1.0, 0.0));
    }
    let against = s.pose();
    let r = s.step(Control::new(0.0, std::f64::consts::FRAC_PI_2 / 0.1));
    assert!(!r.bumped && (r.pose.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    let r = s.step(Control::new(1.0, 0.0));
    assert!(!r.bumped, "sliding along the wall is not a bump");
    assert!((r.pose.y - (against.y + 0.1)).abs() < 1e-9 && (r.pose.x - against.x).abs() < 1e-9);
}

#[test]
fn obstacles_stop_the_robot_at_their_surface() {
    let mut config = noise_free(base_config());
    config.world.obstacles = vec![Obstacle::Circle {
        center: [2.0, 0.0],
        radius: 0.5,
    }];
    config.world.landmarks = ekfslam_sim::LandmarkLayout::Grid {
        min: [-4.0, -4.0],
        max: [4.0, -3.0],
        nx: 3,
        ny: 2,
    };
    let mut s = sim(config, 0);
    let bumped = (0..40).any(|_| s.step(Control::new(1.0, 0.0)).bumped);
    assert!(bumped);
    assert!(
        (s.pose().x - 1.3).abs() < 1e-5 && s.pose().x <= 1.3 + 1e-9,
        "{:?}",
        s.pose()
    );
}

#[test]
fn a_long_random_drive_never_leaves_the_arena_nor_enters_an_obstacle() {
    let mut config = base_config();
    config.robot.alphas = [0.2, 0.05, 0.05, 0.2, 0.02, 0.02];
    config.world.obstacles = vec![
        Obstacle::Box {
            center: [2.0, 2.0],
            half_extents: [1.0, 0.3],
            angle: 0.0,
        },
        Obstacle::Box {
            center: [-2.0, 1.5],
            half_extents: [0.8, 0.4],
            angle: 0.7,
        },
        Obstacle::Circle {
            center: [1.5, -2.5],
            radius: 0.7,
        },
        Obstacle::Circle {
            center: [-2.5, -2.0],
            radius: 0.4,
        },
    ];
    config.world.landmarks = ekfslam_sim::LandmarkLayout::Boundary {
        count: 16,
        inset: 0.0,
    };
    let obstacles = config.world.obstacles.clone();
    let r = config.robot.radius;
    // Seed 4 also runs into grazing contacts that the shape cast misses, which the simulator's clearance
    // check must catch.
    for seed in [3, 4] {
        let mut s = sim(config.clone(), seed);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut bumps = 0;
        let mut u = Control::new(1.0, 0.0);
        for k in 0..20_000 {
            if k % 10 == 0 {
                u = Control::new(rng.random_range(-1.0..3.0), rng.random_range(-3.0..3.0));
            }
            let step = s.step(u);
            bumps += usize::from(step.bumped);
            let p = step.pose;
            assert!(
                p.x >= -5.0 + r - 1e-9 && p.x <= 5.0 - r + 1e-9,
                "seed {seed} step {k}: {p:?}"
            );
            assert!(
                p.y >= -5.0 + r - 1e-9 && p.y <= 5.0 - r + 1e-9,
                "seed {seed} step {k}: {p:?}"
            );
            for (i, o) in obstacles.iter().enumerate() {
                let d = signed_distance(o, [p.x, p.y]);
                assert!(
                    d >= r - 1e-9,
                    "seed {seed} step {k}: robot at {p:?} is {d} from obstacle {i}"
                );
            }
        }
        assert!(
            bumps > 100,
            "the drive must hit things to test anything, bumps = {bumps}"
        );
    }
}

/// The true pose follows the *perturbed* control: the arc of (v̂, ω̂), then the final rotation γ̂·dt.
#[test]
fn the_truth_moves_by_the_noisy_control_and_the_final_rotation() {
    let mut config = base_config();
    config.world.arena_min = [-1000.0, -1000.0];
    config.world.arena_max = [1000.0, 1000.0];
    config.robot.alphas = [0.05, 0.02, 0.05, 0.1, 0.05, 0.05];
    let mut s = sim(config, 17);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..500 {
        let before = s.pose();
        let u = Control::new(rng.random_range(-1.0..1.0), rng.random_range(-2.0..2.0));
        let r = s.step(u);
        assert!(!r.bumped);
        assert!(r.gamma != 0.0, "the final rotation is drawn");
        let arc = ekfslam_sim::arc_motion(before, r.applied.v, r.applied.omega, 0.1);
        let theta = wrap_angle(before.theta + (r.applied.omega + r.gamma) * 0.1);
        assert!(
            close(r.pose.x, arc.x, 1e-12) && close(r.pose.y, arc.y, 1e-12),
            "{:?} vs {arc:?}",
            r.pose
        );
        assert!(
            wrap_angle(r.pose.theta - theta).abs() < 1e-12,
            "{} vs {theta}",
            r.pose.theta
        );
    }
}

/// Long steps (dt = 1 s, 3 m per step) at a thin wall never carry the robot through it.
#[test]
fn long_steps_do_not_tunnel_through_a_thin_obstacle() {
    let mut config = noise_free(base_config());
    config.dt = 1.0;
    config.world.arena_min = [-20.0, -20.0];
    config.world.arena_max = [20.0, 20.0];
    let wall = Obstacle::Box {
        center: [5.0, 0.0],
        half_extents: [0.005, 10.0],
        angle: 0.3,
    };
    config.world.obstacles = vec![wall.clone()];
    for start_y in [-3.0, -1.0, 0.0, 2.0, 4.0] {
        let mut c = config.clone();
        c.robot.initial_pose = Pose2::new(0.0, start_y, 0.0);
        let mut s = sim(c, 1);
        let mut bumped = false;
        for _ in 0..10 {
            bumped |= s.step(Control::new(3.0, 0.0)).bumped;
            let p = s.pose();
            assert!(
                signed_distance(&wall, [p.x, p.y]) >= 0.2 - 1e-6,
                "through the wall at {p:?}"
            );
        }
        assert!(bumped, "the wall stops the robot");
        // The start's side of the wall's centre line (normal (cos 0.3, sin 0.3) through (5, 0)).
        let p = s.pose();
        let side = 0.3f64.cos() * (p.x - 5.0) + 0.3f64.sin() * p.y;
        assert!(side < 0.0, "stays on its side: {p:?}");
    }
}
