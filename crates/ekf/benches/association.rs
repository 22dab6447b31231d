//! Cost of associating one scan (k = 20 observations: 16 of mapped landmarks, 4 clutter) against N mapped
//! landmarks, for NN, GNN and JCBB. The individual tests are O(k N); what the methods add on top is measured
//! by the difference. A second group is shaped like a Victoria Park scan: trees scattered at random over a park,
//! the 15 nearest ahead seen (plus 3 clutter returns) with the pose a metre and a few degrees uncertain, against
//! 200 and 300 mapped trees: there JCBB explores a tree of hypotheses, and its cost per node is what the
//! incremental joint test lowers. Run: `cargo bench -p ekfslam-ekf --bench association`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ekfslam_ekf::association::{AssociationConfig, Associator, Method, StatePredictions};
use ekfslam_ekf::{DMatrix, DVector, Matrix2, Measurement, Vector2, Vector3, models};

const SIZES: [usize; 3] = [50, 200, 1000];

/// N landmarks on a grid of 1 m pitch around the robot, a covariance `0.005 I + U U^T` (U: n x 3, so the map is
/// correlated with the pose through a low-rank term), and a scan of 16 landmarks within 5 m plus 4 clutter points.
fn scan(n: usize) -> (DVector<f64>, DMatrix<f64>, Vec<Measurement>) {
    let side = (n as f64).sqrt().ceil() as usize;
    let mut mean = DVector::zeros(3 + 2 * n);
    for j in 0..n {
        mean[3 + 2 * j] = (j % side) as f64 - side as f64 / 2.0 + 0.3;
        mean[4 + 2 * j] = (j / side) as f64 - side as f64 / 2.0 + 0.3;
    }
    let u = DMatrix::from_fn(3 + 2 * n, 3, |i, c| {
        0.05 * (((i * 7 + c * 3) % 11) as f64 / 11.0 - 0.5)
    });
    let cov = DMatrix::identity(3 + 2 * n, 3 + 2 * n) * 0.005 + &u * u.transpose();
    let pose = Vector3::new(0.05, -0.03, 0.02);
    let mut z: Vec<Measurement> = (0..n)
        .map(|j| Vector2::new(mean[3 + 2 * j], mean[4 + 2 * j]))
        .filter(|m| m.norm() < 5.0)
        .take(16)
        .map(|m| {
            let h = models::range_bearing(&pose, &m).z;
            Measurement::RangeBearing {
                range: h.x,
                bearing: h.y,
            }
        })
        .collect();
    z.extend((0..4).map(|i| Measurement::RangeBearing {
        range: 1.5 + 0.7 * i as f64,
        bearing: -2.0 + 1.3 * i as f64,
    }));
    (mean, cov, z)
}

/// `n` trees uniform over a 160 m square around the robot at the origin (heading 0), a covariance with the pose
/// `(1 m, 1 m, 3 deg)` uncertain and correlated with every tree (`Sigma = D + U U^T`, U: n x 3 along the pose's
/// own uncertainty, D: 0.05 m^2 per tree coordinate), and a scan of the 15 nearest trees ahead within 40 m,
/// measured with a seeded error of the assumed noise, plus 3 clutter returns.
fn park_scan(n: usize, seed: u64) -> (DVector<f64>, DMatrix<f64>, Vec<Measurement>) {
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, Normal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut mean = DVector::zeros(3 + 2 * n);
    for j in 0..n {
        mean[3 + 2 * j] = rng.random_range(-80.0..80.0);
        mean[4 + 2 * j] = rng.random_range(-80.0..80.0);
    }
    let sigma_pose = [1.0, 1.0, 3f64.to_radians()];
    let u = DMatrix::from_fn(3 + 2 * n, 3, |i, c| match i {
        0..3 => {
            if i == c {
                sigma_pose[c]
            } else {
                0.0
            }
        }
        _ => 0.6 * sigma_pose[c] * if c == 2 { 10.0 } else { 1.0 } * (((i + c) % 2) as f64 - 0.5),
    });
    let mut cov = &u * u.transpose();
    for i in 3..3 + 2 * n {
        cov[(i, i)] += 0.05;
    }
    let noise = Normal::new(0.0, 1.0).expect("unit normal");
    let truth = Vector3::new(0.3, -0.2, 0.01);
    let mut seen: Vec<(f64, Vector2<f64>)> = (0..n)
        .map(|j| Vector2::new(mean[3 + 2 * j], mean[4 + 2 * j]))
        .filter(|m| m.x > 0.0 && m.norm() < 40.0)
        .map(|m| (m.norm(), m))
        .collect();
    seen.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut z: Vec<Measurement> = seen
        .iter()
        .take(15)
        .map(|(_, m)| {
            let h = models::range_bearing(&truth, m).z;
            Measurement::RangeBearing {
                range: h.x + 0.1 * noise.sample(&mut rng),
                bearing: h.y + 0.01 * noise.sample(&mut rng),
            }
        })
        .collect();
    z.extend((0..3).map(|_| Measurement::RangeBearing {
        range: rng.random_range(3.0..30.0),
        bearing: rng.random_range(-1.5..1.5),
    }));
    (mean, cov, z)
}

fn park_q(_: usize, _: &Vector2<f64>) -> Matrix2<f64> {
    Matrix2::new(0.1f64.powi(2), 0.0, 0.0, 0.01f64.powi(2))
}

fn bench_park(c: &mut Criterion) {
    let mut group = c.benchmark_group("park_scan_k18");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(3));
    for n in [200, 300] {
        let (mean, cov, z) = park_scan(n, 7);
        let p = StatePredictions::new(&mean, &cov, &z, park_q).expect("shapes");
        for method in [Method::NearestNeighbour, Method::Jcbb] {
            let associator = Associator::new(AssociationConfig::new(method)).expect("config");
            let nodes = associator
                .associate(&p)
                .expect("associate")
                .stats
                .jcbb_nodes;
            group.bench_with_input(
                BenchmarkId::new(
                    format!("{method:?}"),
                    format!("{n}_landmarks_{nodes}_nodes"),
                ),
                &n,
                |b, _| b.iter(|| black_box(associator.associate(&p).expect("associate"))),
            );
        }
    }
    group.finish();
}

fn q(_: usize, _: &Vector2<f64>) -> Matrix2<f64> {
    Matrix2::new(0.05f64.powi(2), 0.0, 0.0, 0.02f64.powi(2))
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("associate_scan_k20");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(2));
    for n in SIZES {
        let (mean, cov, z) = scan(n);
        let p = StatePredictions::new(&mean, &cov, &z, q).expect("shapes");
        for method in [
            Method::NearestNeighbour,
            Method::GlobalNearestNeighbour,
            Method::Jcbb,
        ] {
            let associator = Associator::new(AssociationConfig::new(method)).expect("config");
            group.bench_with_input(BenchmarkId::new(format!("{method:?}"), n), &n, |b, _| {
                b.iter(|| black_box(associator.associate(&p).expect("associate")))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench, bench_park);
criterion_main!(benches);
