//! The innovation gate (`FilterConfig::innovation_gate`): a gross outlier is rejected with known ids too,
//! reported and counted; with no observation beyond the gate the filter is the one without it, bit for bit,
//! with ids and without; the variants that do not offer it refuse it.

use ekfslam_ekf::association::{AssociationConfig, Method};
use ekfslam_ekf::landmarks::ManagementConfig;
use ekfslam_ekf::{
    AnonymousAssociation, Association, Control, FilterConfig, FilterError, FilterKind,
    InnovationGate, Matrix2, Matrix3, Measurement, MeasurementNoise, MotionNoise, Observation,
    Outcome, Real, RejectReason, SlamFilter, Vector2, Vector3, build_filter, models,
};

use crate::util::{ControlKind, MeasurementKind, RandomRun};

const SIGMA_BEARING: Real = 0.01;

fn p0() -> Matrix3<Real> {
    Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001))
}

fn gated(config: FilterConfig, alpha: Real) -> FilterConfig {
    FilterConfig {
        innovation_gate: Some(InnovationGate { alpha }),
        ..config
    }
}

fn bits(f: &dyn SlamFilter) -> (Vec<u64>, Vec<u64>) {
    let b = |m: &[Real]| m.iter().map(|x| x.to_bits()).collect();
    (b(f.mean().as_slice()), b(f.cov().as_slice()))
}

/// Four landmarks seen exactly, then again after a step; in the second scan landmark 3's bearing is off by 20
/// standard deviations of its predicted bearing (`sqrt(S_bb)` at the predicted state, from a run without it). Gated, it is
/// rejected with its NIS (at least 400 against the gate's 18.4), counted, and the state is that of a filter that
/// never got it, bit for bit; ungated, it corrects the state (the test has power).
#[test]
fn a_20_sigma_bearing_outlier_with_known_ids_is_rejected_and_counted() {
    let world = [(1, 3.0, 1.0), (2, -1.0, 4.0), (3, 2.0, -3.0), (4, 5.0, 2.0)];
    let noise =
        MeasurementNoise::Fixed(Matrix2::new(0.01, 0.0, 0.0, SIGMA_BEARING * SIGMA_BEARING));
    let scan = |pose: &Vector3<Real>, outlier: Real| -> Vec<Observation> {
        world
            .iter()
            .map(|&(id, x, y)| {
                let z = models::range_bearing(pose, &Vector2::new(x, y)).z;
                let bias = if id == 3 { outlier } else { 0.0 };
                Observation {
                    id: Some(id),
                    z: Measurement::RangeBearing {
                        range: z.x,
                        bearing: z.y + bias,
                    },
                    noise,
                }
            })
            .collect()
    };
    let u = Control::Velocity {
        v: 1.0,
        omega: 0.1,
        dt: 0.5,
    };
    let base = FilterConfig::new(MotionNoise::VelocityAlpha([
        0.01, 0.002, 0.002, 0.01, 0.001, 0.001,
    ]));
    for kind in [
        FilterKind::Standard,
        FilterKind::Fej,
        FilterKind::Oc,
        FilterKind::Iekf,
    ] {
        let run = |config: FilterConfig, bias: Real, keep: &dyn Fn(&Observation) -> bool| {
            let mut f = build_filter(kind, Vector3::zeros(), p0(), config).unwrap();
            f.update(&scan(&Vector3::zeros(), 0.0)).unwrap();
            f.predict(&u).unwrap();
            let truth = models::velocity_motion(&Vector3::zeros(), 1.0, 0.1, 0.0, 0.5).pose;
            let obs: Vec<Observation> =
                scan(&truth, bias).into_iter().filter(|o| keep(o)).collect();
            let report = f.update(&obs).unwrap();
            (f, report)
        };
        // batch mode reports each S at the predicted state, where the gate takes it
        let batch = FilterConfig {
            update_mode: ekfslam_ekf::UpdateMode::Batch,
            ..base
        };
        let (_, clean) = run(batch, 0.0, &|_| true);
        let s = clean.observations[2].innovation_cov.expect("re-observed");
        let outlier = 20.0 * s[(1, 1)].sqrt();
        let (with_gate, report) = run(gated(base, 1e-4), outlier, &|_| true);
        let what = format!("{kind}");
        let r = &report.observations[2];
        assert_eq!(r.id, Some(3), "{what}");
        assert_eq!(
            r.outcome,
            Outcome::Rejected(RejectReason::InnovationGate),
            "{what}"
        );
        let nis = r.nis.expect("the NIS it was gated on");
        assert!((400.0..500.0).contains(&nis), "{what}: NIS {nis}");
        assert!(
            (r.innovation.expect("reported").y - outlier).abs() < 1e-9,
            "{what}"
        );
        assert_eq!((report.gated, report.rejected), (1, 1), "{what}");
        assert_eq!(
            report.stacked_dof, 6,
            "{what}: three re-observations corrected"
        );
        assert!(
            report
                .observations
                .iter()
                .filter(|o| o.outcome == Outcome::Updated)
                .count()
                == 3
        );

        let (without, _) = run(base, outlier, &|o: &Observation| o.id != Some(3));
        assert_eq!(
            bits(&*with_gate),
            bits(&*without),
            "{what}: as if never seen"
        );
        let (ungated, report) = run(base, outlier, &|_| true);
        assert_eq!(report.gated, 0);
        assert!(
            (ungated.pose() - with_gate.pose()).amax() > 1e-3,
            "{what}: the outlier does pull"
        );
    }
}

/// A gate so wide (alpha 1e-12, NIS 55) that no observation of a consistent run reaches it changes nothing:
/// every bit of the state and every report is the ungated filter's, with known ids (standard, FEJ, OC, IEKF;
/// sequential and batch) and without ids (NN and JCBB).
#[test]
fn nothing_changes_when_no_observation_exceeds_the_gate() {
    let anonymous = |method| {
        Association::Anonymous(AnonymousAssociation {
            association: AssociationConfig::new(method),
            management: ManagementConfig::default(),
            view: ekfslam_ekf::ViewLimits {
                min_range: 0.0,
                max_range: 6.0,
                fov: std::f64::consts::TAU,
            },
        })
    };
    let mut cases = Vec::new();
    for kind in [
        FilterKind::Standard,
        FilterKind::Fej,
        FilterKind::Oc,
        FilterKind::Iekf,
    ] {
        for mode in [
            ekfslam_ekf::UpdateMode::Sequential,
            ekfslam_ekf::UpdateMode::Batch,
        ] {
            cases.push((kind, mode, Association::KnownIds));
        }
    }
    for method in [Method::NearestNeighbour, Method::Jcbb] {
        cases.push((
            FilterKind::Standard,
            ekfslam_ekf::UpdateMode::Sequential,
            anonymous(method),
        ));
    }
    for (seed, (kind, mode, association)) in cases.into_iter().enumerate() {
        let base = FilterConfig {
            update_mode: mode,
            association,
            ..FilterConfig::new(MotionNoise::VelocityAlpha([
                0.01, 0.002, 0.002, 0.01, 0.001, 0.001,
            ]))
        };
        let mut plain = build_filter(kind, Vector3::zeros(), p0(), base).unwrap();
        let mut gate = build_filter(kind, Vector3::zeros(), p0(), gated(base, 1e-12)).unwrap();
        let mut run = RandomRun::new(
            500 + seed as u64,
            12,
            MeasurementKind::Mixed,
            ControlKind::Velocity,
        );
        let mut corrected = 0;
        for _ in 0..80 {
            let u = run.control();
            plain.predict(&u).unwrap();
            gate.predict(&u).unwrap();
            let obs = run.observe();
            let (a, b) = (plain.update(&obs).unwrap(), gate.update(&obs).unwrap());
            assert_eq!(b.gated, 0);
            assert_eq!(a, b, "{kind} {mode:?}: the reports");
            assert_eq!(bits(&*plain), bits(&*gate), "{kind} {mode:?}: the state");
            corrected += a.stacked_dof;
        }
        assert!(
            corrected > 100,
            "{kind} {mode:?}: the run re-observes landmarks"
        );
    }
}

#[test]
fn the_gate_is_refused_where_it_is_not_offered_or_its_alpha_is_out_of_range() {
    let base = FilterConfig::new(MotionNoise::Additive(Matrix3::identity() * 1e-4));
    for kind in [FilterKind::Eif, FilterKind::Ukf] {
        let err = build_filter(kind, Vector3::zeros(), p0(), gated(base, 1e-3))
            .err()
            .expect("refused");
        assert!(
            matches!(
                err,
                FilterError::UnsupportedConfig {
                    what: "the innovation gate",
                    ..
                }
            ),
            "{err}"
        );
    }
    for alpha in [0.0, 1.0, -0.1, Real::NAN] {
        let err = build_filter(
            FilterKind::Standard,
            Vector3::zeros(),
            p0(),
            gated(base, alpha),
        )
        .err()
        .expect("refused");
        assert!(
            matches!(err, FilterError::InvalidInnovationGate { .. }),
            "{alpha}: {err}"
        );
    }
}
