//! The variants with the third wave's additions: FEJ and OC associating without ids, and the car's motion
//! Jacobian in the variants that choose where `G` is evaluated (FEJ, OC, the ideal EKF).

use std::collections::HashMap;

use ekfslam_ekf::{
    FejEkf, FilterConfig, IdealEkf, Observation, OcEkf, Real, SlamFilter, TruthHint, UpdateMode,
    Vector2, Vector3,
};

use crate::util::{ControlKind, MeasurementKind, RandomRun};
use crate::variants::{
    alpha_config, information_along_n, motion_jacobian_of, p0, robot_directions,
};

/// FEJ and OC associate without ids (NN and JCBB) on a random world with clutter and duplicate returns: their
/// pairings are right (a paired observation's true id is the one whose sighting created the landmark, for all
/// but 2 % of the pairings), a landmark that management removes takes its recorded point with it,
/// and they keep their information property: an update never adds information along the unobservable
/// directions `N` (it leaves it as it was, or lowers it when a removed landmark is marginalised out), nor does
/// a prediction.
#[test]
fn fej_and_oc_associate_without_ids_and_gain_no_information_along_n() {
    use ekfslam_ekf::association::{AssociationConfig, Method};
    use ekfslam_ekf::{AnonymousAssociation, Association, AssociationDecision};

    for method in [Method::NearestNeighbour, Method::Jcbb] {
        for update_mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            let config = FilterConfig {
                update_mode,
                association: Association::Anonymous(AnonymousAssociation {
                    association: AssociationConfig::new(method),
                    management: ekfslam_ekf::landmarks::ManagementConfig::default(),
                    view: ekfslam_ekf::ViewLimits {
                        min_range: 0.2,
                        max_range: 5.4,
                        fov: std::f64::consts::TAU,
                    },
                }),
                ..alpha_config(ControlKind::Velocity)
            };
            let mut fej = FejEkf::new(Vector3::zeros(), p0(), config).unwrap();
            let mut oc = OcEkf::new(Vector3::zeros(), p0(), config).unwrap();
            let mut run = RandomRun::new(91, 10, MeasurementKind::Mixed, ControlKind::Velocity);
            let fej_info = |f: &FejEkf| {
                information_along_n(f, &f.propagated_pose().xy(), |id| {
                    f.first_estimate(id).unwrap()
                })
            };
            let oc_info = |f: &OcEkf| {
                information_along_n(f, &f.propagated_pose().xy(), |id| {
                    f.nullspace_point(id).unwrap()
                })
            };
            let scale = p0().try_inverse().unwrap().amax();
            let mut created_by: [HashMap<u64, Option<u64>>; 2] = Default::default();
            let (mut right, mut wrong, mut removed) = ([0; 2], [0; 2], Vec::new());
            let (mut last_fej, mut last_oc) = (fej_info(&fej), oc_info(&oc));
            for t in 0..150 {
                let u = run.control();
                fej.predict(&u).unwrap();
                oc.predict(&u).unwrap();
                let predicted = [fej_info(&fej), oc_info(&oc)];
                let obs = run.observe();
                let reports = [
                    SlamFilter::update(&mut fej, &obs).unwrap(),
                    SlamFilter::update(&mut oc, &obs).unwrap(),
                ];
                let updated = [fej_info(&fej), oc_info(&oc)];
                let what = format!("{method:?} {update_mode:?} step {t}");
                for v in 0..2 {
                    let a = reports[v]
                        .association
                        .as_ref()
                        .expect("an association report");
                    for (o, d) in obs.iter().zip(&a.decisions) {
                        match *d {
                            AssociationDecision::New { landmark, .. } => {
                                created_by[v].insert(landmark, o.id);
                            }
                            // the clutter return stands still relative to the robot: when it moved
                            // little, the landmark it made is seen again, and no true landmark is at stake
                            AssociationDecision::Paired { landmark, .. } => {
                                match (created_by[v][&landmark], o.id) {
                                    (None, None) => {}
                                    (by, id) if by == id => right[v] += 1,
                                    _ => wrong[v] += 1,
                                }
                            }
                            AssociationDecision::Rejected(_) => {}
                        }
                    }
                    if v == 0 {
                        removed.extend(a.removed.iter().copied());
                    }
                    let last = [last_fej, last_oc][v];
                    let by_prediction =
                        (predicted[v] - last).symmetric_eigen().eigenvalues.max() / scale;
                    assert!(
                        by_prediction < 1e-7,
                        "{what}: filter {v}: prediction added {by_prediction:e}"
                    );
                    let by_update = (updated[v] - predicted[v])
                        .symmetric_eigen()
                        .eigenvalues
                        .max()
                        / scale;
                    assert!(
                        by_update < 1e-7,
                        "{what}: filter {v}: update added {by_update:e}"
                    );
                    if a.removed.is_empty() {
                        let change = (updated[v] - predicted[v]).amax() / scale;
                        assert!(
                            change < 1e-7,
                            "{what}: filter {v}: update changed it by {change:e}"
                        );
                    }
                }
                (last_fej, last_oc) = (updated[0], updated[1]);
            }
            let what = format!("{method:?} {update_mode:?}");
            for v in 0..2 {
                assert!(
                    right[v] > 150,
                    "{what}: filter {v}: {} right pairings",
                    right[v]
                );
                assert!(
                    wrong[v] * 50 <= right[v],
                    "{what}: filter {v}: {} wrong of {}",
                    wrong[v],
                    right[v]
                );
            }
            assert!(
                !removed.is_empty(),
                "{what}: the run removes landmarks (clutter)"
            );
            for id in removed {
                assert_eq!(
                    fej.first_estimate(id),
                    None,
                    "{what}: removed {id} kept its point"
                );
            }
            for &id in SlamFilter::landmark_ids(&fej) {
                assert!(fej.first_estimate(id).is_some());
            }
        }
    }
}

/// The car's motion Jacobian as the variants take it: FEJ and OC across the propagated positions of the laser,
/// the ideal EKF across its true positions. Read from the cross-covariance, each `G` maps the robot rows of the
/// unobservable directions along, `G N_k = N_{k+1}` (to 1e-10 of `|N|`), with `N` at those same positions: the
/// car's pose update is a rotation of a car-frame displacement of the laser point, like the unicycle's.
#[test]
fn the_car_motion_jacobian_maps_the_unobservable_directions_along_in_fej_oc_and_ideal() {
    let config = alpha_config(ControlKind::Car);
    let mut run = RandomRun::new(5, 12, MeasurementKind::RangeBearing, ControlKind::Car);
    let mut fej = FejEkf::new(Vector3::zeros(), p0(), config).unwrap();
    let mut oc = OcEkf::new(Vector3::zeros(), p0(), config).unwrap();
    let mut ideal = IdealEkf::new(Vector3::zeros(), p0(), config).unwrap();
    let truth_of = |run: &RandomRun, obs: &[Observation]| {
        (obs.iter().filter_map(|o| o.id))
            .map(|id| (id, run.landmarks[id as usize - 1]))
            .collect::<HashMap<u64, Vector2<Real>>>()
    };
    let mut checked = 0;
    for k in 0..100 {
        let start = run.true_pose;
        let u = run.control();
        let end = run.true_pose;
        let before = [fej.cov().clone(), oc.cov().clone(), ideal.cov().clone()];
        let propagated = [fej.propagated_pose(), oc.propagated_pose()];
        fej.predict(&u).unwrap();
        oc.predict(&u).unwrap();
        ideal
            .supply_truth(TruthHint {
                pose: start,
                pose_after: Some(end),
                landmarks: HashMap::new(),
            })
            .unwrap();
        ideal.predict(&u).unwrap();
        if fej.landmark_ids().len() >= 3 {
            let ends = [
                (propagated[0].xy(), fej.propagated_pose().xy(), fej.cov()),
                (propagated[1].xy(), oc.propagated_pose().xy(), oc.cov()),
                (start.xy(), end.xy(), ideal.cov()),
            ];
            for (v, (from, to, after)) in ends.into_iter().enumerate() {
                let g = motion_jacobian_of(&before[v], after);
                let (n_k, n_next) = (robot_directions(&from), robot_directions(&to));
                let err = (g * n_k - n_next).amax() / n_next.amax();
                assert!(
                    err < 1e-10,
                    "step {k}, filter {v}: G N_k - N_k+1 is {err:e} of |N|"
                );
            }
            checked += 1;
        }
        let obs: Vec<Observation> = run
            .observe()
            .into_iter()
            .filter(|o| o.id.is_some())
            .collect();
        SlamFilter::update(&mut fej, &obs).unwrap();
        SlamFilter::update(&mut oc, &obs).unwrap();
        ideal
            .supply_truth(TruthHint {
                pose: run.true_pose,
                pose_after: None,
                landmarks: truth_of(&run, &obs),
            })
            .unwrap();
        SlamFilter::update(&mut ideal, &obs).unwrap();
    }
    assert!(checked > 50, "{checked} predictions checked");
}
