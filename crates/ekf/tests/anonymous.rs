//! Association without ids inside the filter (`Association::Anonymous`): the same map as known ids when
//! nothing is ambiguous, landmarks that vanish from the world are deleted, clutter does not become a landmark,
//! and the variants that cannot associate refuse to be built.

use ekfslam_ekf::association::{AssociationConfig, Method};
use ekfslam_ekf::landmarks::ManagementConfig;
use ekfslam_ekf::{
    AnonymousAssociation, Association, AssociationDecision, Control, EkfSlam, FilterConfig,
    FilterError, FilterKind, LandmarkStatus, Matrix2, Matrix3, Measurement, MeasurementNoise,
    MotionNoise, Observation, Real, Vector2, Vector3, build_filter, models,
};

const SIGMA_RANGE: Real = 0.02;
const SIGMA_BEARING: Real = 0.01;

fn noise() -> MeasurementNoise {
    MeasurementNoise::Fixed(Matrix2::new(
        SIGMA_RANGE * SIGMA_RANGE,
        0.0,
        0.0,
        SIGMA_BEARING * SIGMA_BEARING,
    ))
}

fn anonymous(method: Method) -> Association {
    Association::Anonymous(AnonymousAssociation {
        association: AssociationConfig::new(method),
        management: ManagementConfig::default(),
        view: ekfslam_ekf::ViewLimits {
            min_range: 0.0,
            max_range: 100.0,
            fov: std::f64::consts::TAU,
        },
    })
}

fn config(association: Association) -> FilterConfig {
    FilterConfig {
        association,
        ..FilterConfig::new(MotionNoise::VelocityAlpha([
            0.01, 0.001, 0.01, 0.001, 0.001, 0.001,
        ]))
    }
}

/// Eight landmarks on a ring of radius 4 around the origin, a robot driving a circle of radius 1 inside it.
fn landmarks() -> Vec<Vector2<Real>> {
    (0..8)
        .map(|i| {
            let a = i as Real * std::f64::consts::TAU / 8.0;
            Vector2::new(4.0 * a.cos(), 4.0 * a.sin())
        })
        .collect()
}

fn control() -> Control {
    Control::Velocity {
        v: 0.5,
        omega: 0.5,
        dt: 0.2,
    }
}

/// The exact measurements of `visible` landmarks from the true pose, ids given or withheld.
fn scan(
    pose: &Vector3<Real>,
    world: &[Vector2<Real>],
    visible: &[usize],
    ids: bool,
) -> Vec<Observation> {
    visible
        .iter()
        .map(|&i| {
            let z0 = Measurement::RangeBearing {
                range: 0.0,
                bearing: 0.0,
            };
            let h = models::predict_measurement(&z0, pose, &world[i]).z;
            Observation {
                id: ids.then_some(i as u64),
                z: z0.with_vector(&h),
                noise: noise(),
            }
        })
        .collect()
}

/// The true pose after `k` controls from the origin (noise-free arcs).
fn truth(k: usize) -> Vec<Vector3<Real>> {
    let mut pose = Vector3::zeros();
    let mut out = vec![pose];
    for _ in 0..k {
        pose = models::velocity_motion(&pose, 0.5, 0.5, 0.0, 0.2).pose;
        out.push(pose);
    }
    out
}

#[test]
fn a_noise_free_anonymous_run_maps_exactly_like_the_known_id_run() {
    let world = landmarks();
    let all: Vec<usize> = (0..world.len()).collect();
    let poses = truth(60);
    for method in [
        Method::NearestNeighbour,
        Method::GlobalNearestNeighbour,
        Method::Jcbb,
    ] {
        let mut known = EkfSlam::new(
            Vector3::zeros(),
            Matrix3::zeros(),
            config(Association::KnownIds),
        )
        .expect("known");
        let mut anon = EkfSlam::new(
            Vector3::zeros(),
            Matrix3::zeros(),
            config(anonymous(method)),
        )
        .expect("anon");
        for pose in &poses[1..] {
            known.predict(&control()).expect("predict");
            anon.predict(&control()).expect("predict");
            let rk = known
                .update(&scan(pose, &world, &all, true))
                .expect("known update");
            let ra = anon
                .update(&scan(pose, &world, &all, false))
                .expect("anon update");
            let decisions = ra.association.expect("anonymous report").decisions;
            for (o, d) in rk.observations.iter().zip(&decisions) {
                let id = match *d {
                    AssociationDecision::Paired { landmark, .. }
                    | AssociationDecision::New { landmark, .. } => landmark,
                    AssociationDecision::Rejected(why) => panic!("{method:?}: rejected {why:?}"),
                };
                // Landmarks are first seen in the same order, so the filter's ids are the true ones here.
                assert_eq!(Some(id), o.id, "{method:?}");
            }
        }
        let bits = |f: &EkfSlam| {
            (f.mean().iter().chain(f.cov().iter()))
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&known), bits(&anon), "{method:?}: state differs");
        assert_eq!(known.landmark_ids(), anon.landmark_ids());
        for &id in anon.landmark_ids() {
            assert_eq!(anon.landmark_status(id), Some(LandmarkStatus::Confirmed));
        }
    }
}

#[test]
fn a_landmark_removed_from_the_world_mid_run_is_eventually_deleted() {
    let world = landmarks();
    let poses = truth(60);
    let mut f = EkfSlam::new(
        Vector3::zeros(),
        Matrix3::zeros(),
        config(anonymous(Method::Jcbb)),
    )
    .expect("anon");
    let mut removed_at = None;
    for (k, pose) in poses.iter().enumerate().skip(1) {
        // Landmark 3 disappears from the world after step 20: it is in view, and never seen again.
        let visible: Vec<usize> = (0..world.len()).filter(|&i| i != 3 || k <= 20).collect();
        f.predict(&control()).expect("predict");
        let r = f
            .update(&scan(pose, &world, &visible, false))
            .expect("update");
        let a = r.association.expect("report");
        assert!(
            a.decisions
                .iter()
                .all(|d| !matches!(d, AssociationDecision::Rejected(_))),
            "step {k}: {:?}",
            a.decisions
        );
        if a.removed.contains(&3) {
            assert!(removed_at.is_none());
            removed_at = Some(k);
        }
    }
    // Quality 0.8^k after k misses: below 0.2 after 8 (the defaults), and not before 5 searches.
    assert_eq!(removed_at, Some(28), "removed at");
    assert_eq!(f.landmark_ids(), &[0, 1, 2, 4, 5, 6, 7]);
    assert_eq!(f.mean().len(), 3 + 2 * 7);
    for (slot, &id) in f.landmark_ids().iter().enumerate() {
        let m = f.landmark(id).expect("mapped").0;
        assert!((m - world[id as usize]).norm() < 1e-6, "slot {slot}: {m:?}");
    }
}

#[test]
fn a_one_off_return_starts_a_tentative_landmark_that_is_dropped_without_a_trace() {
    let world = landmarks();
    let all: Vec<usize> = (0..world.len()).collect();
    let poses = truth(12);
    let make = || {
        EkfSlam::new(
            Vector3::zeros(),
            Matrix3::zeros(),
            config(anonymous(Method::GlobalNearestNeighbour)),
        )
        .expect("anon")
    };
    let (mut with, mut without) = (make(), make());
    for (k, pose) in poses.iter().enumerate().skip(1) {
        let clean = scan(pose, &world, &all, false);
        let mut cluttered = clean.clone();
        if k == 5 {
            // A return 1.5 m ahead: more than 2 m from every landmark, far outside every gate.
            cluttered.push(Observation {
                id: None,
                z: Measurement::RangeBearing {
                    range: 1.5,
                    bearing: 0.0,
                },
                noise: noise(),
            });
        }
        with.predict(&control()).expect("predict");
        without.predict(&control()).expect("predict");
        let r = with
            .update(&cluttered)
            .expect("update")
            .association
            .expect("report");
        without.update(&clean).expect("update");
        if k == 5 {
            assert_eq!(
                r.decisions.last(),
                Some(&AssociationDecision::New {
                    landmark: 8,
                    status: LandmarkStatus::Tentative
                })
            );
        }
        // Seen once in its first 5 scans, it can no longer make 3 sightings after its 4th scan.
        assert_eq!(r.removed.contains(&8), k == 8, "step {k}: {:?}", r.removed);
        assert_eq!(
            with.landmark_status(8).is_some(),
            (5..8).contains(&k),
            "step {k}"
        );
    }
    // The clutter landmark was never paired, so nothing else read its entries: removing it is exactly the
    // marginal, and the filter is bit for bit the one that never saw it.
    let bits = |f: &EkfSlam| {
        (f.mean().iter().chain(f.cov().iter()))
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&with), bits(&without));
}

#[test]
fn variants_that_cannot_associate_without_ids_are_refused() {
    for kind in FilterKind::ALL {
        let built = build_filter(
            kind,
            Vector3::zeros(),
            Matrix3::identity() * 0.01,
            config(anonymous(Method::Jcbb)),
        );
        match (kind, built) {
            (FilterKind::Standard | FilterKind::Fej | FilterKind::Oc, Ok(_)) => {}
            (FilterKind::Standard | FilterKind::Fej | FilterKind::Oc, Err(e)) => {
                panic!("{kind} refused: {e}")
            }
            (_, Err(FilterError::UnsupportedConfig { what, .. })) => {
                assert!(what.contains("without ids"), "{what}")
            }
            (_, other) => panic!("{kind}: {:?}", other.map(|_| ())),
        }
    }
}

#[test]
fn steps_without_observations_are_not_scans() {
    // A data set's steps mostly carry no measurement: they must not age a tentative landmark away.
    let world = landmarks();
    let poses = truth(1);
    let mut f = EkfSlam::new(
        Vector3::zeros(),
        Matrix3::zeros(),
        config(anonymous(Method::Jcbb)),
    )
    .expect("anon");
    f.predict(&control()).expect("predict");
    f.update(&scan(&poses[1], &world, &[0], false))
        .expect("update");
    for _ in 0..20 {
        let r = f.update(&[]).expect("empty update");
        assert!(r.association.expect("report").removed.is_empty());
    }
    assert_eq!(f.landmark_status(0), Some(LandmarkStatus::Tentative));
}
