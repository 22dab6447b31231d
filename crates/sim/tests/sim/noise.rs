//! Noise tests with power: each must fail on a 10 % error in a standard deviation, not only on
//! gross ones. Fixed seeds; every bound is two-sided at 1e-3 per statistic, from statrs or from the
//! Dvoretzky–Kiefer–Wolfowitz inequality (exact for any n), so a correct simulator fails one by chance with
//! probability about 1e-3 per statistic — and at a fixed seed the verdict is deterministic.

use crate::util::{base_config, sim, with_landmarks};
use ekfslam_sim::{
    Control, DetectionSource, Measurement, MeasurementKind, Pose2, Real, wrap_angle,
};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use statrs::distribution::{ChiSquared, ContinuousCDF, Normal};

const ALPHA: Real = 1e-3;

/// The two-sided (1 − ALPHA) interval of a χ² with `dof` degrees of freedom.
fn chi2_bounds(dof: usize) -> (Real, Real) {
    let chi2 = ChiSquared::new(dof as Real).unwrap();
    (
        chi2.inverse_cdf(ALPHA / 2.0),
        chi2.inverse_cdf(1.0 - ALPHA / 2.0),
    )
}

/// The Kolmogorov–Smirnov distance of `samples` from the χ²_dof distribution, and its DKW bound at ALPHA:
/// P(D > ε) ≤ 2 exp(−2 n ε²) (Massart 1990) gives ε = √(ln(2/α) / 2n).
fn ks_against_chi2(mut samples: Vec<Real>, dof: usize) -> (Real, Real) {
    samples.sort_by(Real::total_cmp);
    let n = samples.len() as Real;
    let chi2 = ChiSquared::new(dof as Real).unwrap();
    let d = samples
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = chi2.cdf(x);
            (f - i as Real / n).max((i + 1) as Real / n - f)
        })
        .fold(0.0, Real::max);
    (d, ((2.0 / ALPHA).ln() / (2.0 * n)).sqrt())
}

/// Zero-mean normal samples of a known variance: the mean within its normal bound, Σ x²/var inside the χ²_n
/// interval (at n = 2000 about ±10 % of n: a 10 % error in σ moves it by 21 %).
fn assert_normal(label: &str, samples: &[Real], variance: Real) {
    let n = samples.len();
    let z = Normal::standard().inverse_cdf(1.0 - ALPHA / 2.0);
    let mean = samples.iter().sum::<Real>() / n as Real;
    let bound = z * (variance / n as Real).sqrt();
    assert!(mean.abs() <= bound, "{label}: mean {mean} beyond ±{bound}");
    let stat = samples.iter().map(|x| x * x).sum::<Real>() / variance;
    let (lo, hi) = chi2_bounds(n);
    assert!(
        (lo..=hi).contains(&stat),
        "{label}: Σx²/σ² = {stat} outside [{lo}, {hi}] (n = {n})"
    );
}

/// The true start, drawn from N(μ0, Σ0) with a full (correlated) Σ0: d = eᵀ Σ0⁻¹ e over 4000 seeds is χ²₃ —
/// its sum against χ²_{3n} (the scale: a 10 % error in σ moves it by 21 %, the bound allows ±4.2 %), and its
/// distribution by the KS distance (which also sees a wrong shape, e.g. a dropped correlation).
#[test]
fn the_true_start_is_drawn_from_the_prior() {
    let mu = Pose2::new(0.5, -0.5, 3.0);
    let cov = [
        [0.04, 0.012, 0.004],
        [0.012, 0.09, -0.006],
        [0.004, -0.006, 0.01],
    ];
    let mut config = base_config();
    config.robot.initial_cov = cov;
    config.robot.initial_pose = mu;
    let info = Matrix3::from_fn(|i, j| cov[i][j])
        .try_inverse()
        .expect("Σ0 is invertible");
    let n = 4000;
    let d: Vec<Real> = (0..n)
        .map(|seed| {
            let p = sim(config.clone(), seed).pose();
            // θ is wrapped; μ0.θ = 3 puts the draws across ±π, so the difference must be wrapped too.
            let e = Vector3::new(p.x - mu.x, p.y - mu.y, wrap_angle(p.theta - mu.theta));
            (e.transpose() * info * e)[0]
        })
        .collect();
    let (lo, hi) = chi2_bounds(3 * n as usize);
    let sum: Real = d.iter().sum();
    assert!(
        (lo..=hi).contains(&sum),
        "Σ eᵀΣ⁻¹e = {sum} outside [{lo}, {hi}]"
    );
    let (distance, bound) = ks_against_chi2(d, 3);
    assert!(
        distance <= bound,
        "KS distance {distance} from χ²₃ above {bound}"
    );
}

/// A semi-definite Σ0 (known heading): θ is exactly μ0.θ and the position error is χ²₂.
#[test]
fn a_known_heading_is_not_drawn() {
    let mu = Pose2::new(-0.3, 0.2, 0.7);
    let mut config = base_config();
    config.robot.initial_cov = [[0.02, -0.01, 0.0], [-0.01, 0.03, 0.0], [0.0, 0.0, 0.0]];
    config.robot.initial_pose = mu;
    let info = Matrix2::new(0.02, -0.01, -0.01, 0.03)
        .try_inverse()
        .expect("invertible");
    let n = 2000;
    let d: Vec<Real> = (0..n)
        .map(|seed| {
            let p = sim(config.clone(), seed).pose();
            assert!((p.theta - mu.theta).abs() < 1e-15, "{p:?}");
            let e = Vector2::new(p.x - mu.x, p.y - mu.y);
            (e.transpose() * info * e)[0]
        })
        .collect();
    let (lo, hi) = chi2_bounds(2 * n as usize);
    let sum: Real = d.iter().sum();
    assert!((lo..=hi).contains(&sum), "{sum} outside [{lo}, {hi}]");
    let (distance, bound) = ks_against_chi2(d, 2);
    assert!(distance <= bound, "KS {distance} > {bound}");
}

/// A standing robot scanning two landmarks 2000 times, every landmark detected, no clutter.
fn scans(
    kind: MeasurementKind,
    pose: Pose2,
    points: &[[Real; 2]],
    seed: u64,
) -> Vec<Vec<Measurement>> {
    let mut config = with_landmarks(base_config(), points);
    config.sensor.kind = kind;
    config.sensor.sigma_range0 = 0.02;
    config.sensor.k_range = 0.01;
    config.sensor.sigma_bearing = 0.03;
    config.sensor.sigma_xy = 0.04;
    config.sensor.p_detect = 1.0;
    config.sensor.clutter_rate = 0.0;
    config.robot.alphas = [0.0; 6];
    config.robot.initial_pose = pose;
    let mut s = sim(config, seed);
    (0..2000)
        .map(|_| {
            let scan = s.scan().expect("period 1");
            s.step(Control::new(0.0, 0.0));
            assert!(
                scan.sources
                    .iter()
                    .all(|src| matches!(src, DetectionSource::Landmark(_)))
            );
            assert_eq!(scan.detections.len(), points.len());
            scan.detections.iter().map(|d| d.z).collect()
        })
        .collect()
}

/// The bearing error is N(0, σ_b²) at any range (σ_b does not grow with distance), wrapped; landmarks near ±π
/// are in `bearings_near_pi_are_wrapped`.
#[test]
fn bearing_noise_has_its_configured_sigma() {
    let pose = Pose2::new(0.5, -0.5, 0.4);
    let points = [[1.5, -0.5], [-2.5, 3.0]];
    let truth: Vec<Real> = points
        .iter()
        .map(|m| wrap_angle((m[1] - pose.y).atan2(m[0] - pose.x) - pose.theta))
        .collect();
    let all = scans(MeasurementKind::RangeBearing, pose, &points, 31);
    for (k, true_bearing) in truth.iter().enumerate() {
        let errors: Vec<Real> = all
            .iter()
            .map(|scan| match scan[k] {
                Measurement::RangeBearing { bearing, .. } => wrap_angle(bearing - true_bearing),
                Measurement::Cartesian { .. } => panic!("range-bearing"),
            })
            .collect();
        assert_normal(&format!("bearing of landmark {k}"), &errors, 0.03 * 0.03);
    }
}

/// The Cartesian measurement is the robot-frame position plus N(0, σ_xy² I): each coordinate's error has
/// variance σ_xy², and the two are uncorrelated (their product's mean within its bound). The robot is turned,
/// so a measurement expressed in the world frame instead would show errors of metres.
#[test]
fn cartesian_noise_has_its_configured_sigma_in_both_axes() {
    let pose = Pose2::new(0.5, -0.5, 2.2);
    let points = [[1.5, -0.5], [-2.5, 3.0]];
    let all = scans(MeasurementKind::Cartesian, pose, &points, 32);
    let variance = 0.04 * 0.04;
    let (s, c) = pose.theta.sin_cos();
    for (k, m) in points.iter().enumerate() {
        let (dx, dy) = (m[0] - pose.x, m[1] - pose.y);
        let truth = [c * dx + s * dy, -s * dx + c * dy];
        let errors: Vec<[Real; 2]> = all
            .iter()
            .map(|scan| match scan[k] {
                Measurement::Cartesian { x, y } => [x - truth[0], y - truth[1]],
                Measurement::RangeBearing { .. } => panic!("cartesian"),
            })
            .collect();
        for axis in 0..2 {
            let e: Vec<Real> = errors.iter().map(|e| e[axis]).collect();
            assert_normal(&format!("landmark {k} axis {axis}"), &e, variance);
        }
        // E[ex ey] = 0 with standard deviation σ² / √n.
        let n = errors.len() as Real;
        let cross = errors.iter().map(|e| e[0] * e[1]).sum::<Real>() / n;
        let bound = Normal::standard().inverse_cdf(1.0 - ALPHA / 2.0) * variance / n.sqrt();
        assert!(
            cross.abs() <= bound,
            "landmark {k}: E[ex ey] = {cross} beyond ±{bound}"
        );
    }
}
