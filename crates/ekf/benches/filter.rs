//! Cost of predict, of a one-observation update and of a 5-observation step (sequential and batch; batch also
//! followed by a read of the whole Sigma, which the filter builds from its one triangle) against the number of
//! landmarks N, the naive dense oracle where it finishes, and one read+write pass over a same-size
//! matrix (the memory-bandwidth floor of an O(N^2) update). After the groups it prints a table of each figure
//! divided by the pass and the fitted exponent of the update time in N, read from criterion's estimates.
//! Run: `cargo bench -p ekfslam-ekf --bench filter` (`EKFSLAM_BENCH_5000=1` adds N = 5000, about 4 GB).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ekfslam_ekf::oracle::DenseEkfSlam;
use ekfslam_ekf::{
    Control, CovarianceUpdate, DMatrix, EkfSlam, FilterConfig, Matrix2, Matrix3, Measurement,
    MotionNoise, Observation, UpdateMode, Vector3,
};

const SIZES: [usize; 5] = [10, 100, 500, 1000, 2000];
const LARGE: usize = 5000;
/// Observations in the k-observation step.
const STEP_OBSERVATIONS: u64 = 5;

fn sizes() -> Vec<usize> {
    let large = std::env::var_os("EKFSLAM_BENCH_5000").is_some_and(|v| v == "1");
    SIZES.into_iter().chain(large.then_some(LARGE)).collect()
}
const ORACLE_SIZES: [usize; 4] = [10, 50, 100, 500];

fn config(covariance_update: CovarianceUpdate) -> FilterConfig {
    let alpha = [0.01, 0.002, 0.002, 0.01, 0.001, 0.001];
    FilterConfig {
        covariance_update,
        ..FilterConfig::new(MotionNoise::VelocityAlpha(alpha))
    }
}

fn q() -> Matrix2<f64> {
    Matrix2::new(0.01, 0.0, 0.0, 0.001)
}

/// An observation of landmark `id` (1-based) at a range and bearing that depend on it.
fn observation(id: u64) -> Observation {
    let bearing = (id as f64 * 0.618).rem_euclid(6.0) - 3.0;
    Observation {
        id: Some(id),
        z: Measurement::RangeBearing {
            range: 2.0 + (id % 7) as f64,
            bearing,
        },
        noise: q().into(),
    }
}

/// A filter with `n` landmarks, all initialised with full cross-covariance, then moved once so that the
/// covariance is dense.
fn mapped_filter(n: usize, form: CovarianceUpdate) -> EkfSlam {
    mapped_filter_in(n, form, UpdateMode::Sequential)
}

fn mapped_filter_in(n: usize, form: CovarianceUpdate, update_mode: UpdateMode) -> EkfSlam {
    let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001));
    let config = FilterConfig {
        update_mode,
        ..config(form)
    };
    let mut filter = EkfSlam::new(Vector3::zeros(), p0, config).expect("config");
    let obs: Vec<Observation> = (1..=n as u64).map(observation).collect();
    filter.update(&obs).expect("initialise");
    filter.predict(&control()).expect("predict");
    filter
}

fn control() -> Control {
    Control::Velocity {
        v: 0.5,
        omega: 0.1,
        dt: 0.1,
    }
}

fn group_config<'c>(
    c: &'c mut Criterion,
    name: &str,
    n: usize,
) -> criterion::BenchmarkGroup<'c, criterion::measurement::WallTime> {
    let mut group = c.benchmark_group(name);
    group.warm_up_time(Duration::from_millis(300));
    group.measurement_time(Duration::from_secs(if n >= 1000 { 3 } else { 1 }));
    group.sample_size(if n >= 500 { 10 } else { 20 });
    if n >= LARGE {
        group.warm_up_time(Duration::from_millis(100));
        group.measurement_time(Duration::from_secs(2));
    }
    group
}

fn bench_filter(c: &mut Criterion) {
    for n in sizes() {
        let filter = mapped_filter(n, CovarianceUpdate::Standard);
        let dim = filter.mean().len();
        let mut group = group_config(c, "filter", n);

        let mut predicting = filter.clone();
        group.bench_with_input(BenchmarkId::new("predict", n), &n, |b, _| {
            b.iter(|| predicting.predict(black_box(&control())).expect("predict"))
        });

        let mut updating = filter.clone();
        let obs = [observation(n as u64 / 2 + 1)];
        group.bench_with_input(BenchmarkId::new("update_one", n), &n, |b, _| {
            b.iter(|| updating.update(black_box(&obs)).expect("update"))
        });

        // k re-observations spread over the map
        let step: Vec<Observation> = (0..STEP_OBSERVATIONS)
            .map(|i| observation(1 + (n as u64 * (2 * i + 1)) / (2 * STEP_OBSERVATIONS)))
            .collect();
        for (name, mode) in [
            ("step5_sequential", UpdateMode::Sequential),
            ("step5_batch", UpdateMode::Batch),
        ] {
            let mut stepping = mapped_filter_in(n, CovarianceUpdate::Standard, mode);
            group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| stepping.update(black_box(&step)).expect("update"))
            });
        }
        // the same batch step, then the whole Sigma read: the filter keeps one triangle, and `cov()` builds the
        // whole matrix on its first call after a change (what a consumer of all of Sigma every step pays)
        let mut reading = mapped_filter_in(n, CovarianceUpdate::Standard, UpdateMode::Batch);
        group.bench_with_input(BenchmarkId::new("step5_batch_cov", n), &n, |b, _| {
            b.iter(|| {
                reading.update(black_box(&step)).expect("update");
                black_box(reading.cov()[(n, 3)])
            })
        });

        if n < LARGE {
            let mut joseph = mapped_filter(n, CovarianceUpdate::Joseph);
            group.bench_with_input(BenchmarkId::new("update_one_joseph", n), &n, |b, _| {
                b.iter(|| joseph.update(black_box(&obs)).expect("update"))
            });
        }

        let mut matrix = DMatrix::from_element(dim, dim, 1.0);
        group.bench_with_input(BenchmarkId::new("bandwidth_floor", n), &n, |b, _| {
            b.iter(|| {
                matrix.apply(|x| *x *= 0.999_999);
                black_box(&matrix);
            })
        });
        group.finish();
    }
}

/// Where criterion keeps its estimates: `CRITERION_HOME`, else `CARGO_TARGET_DIR/criterion`, else the
/// workspace's `target/criterion` (criterion's own rule, without asking cargo).
fn criterion_home() -> std::path::PathBuf {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return home.into();
    }
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) => std::path::PathBuf::from(dir).join("criterion"),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/criterion"),
    }
}

/// The median time (s) criterion estimated for `group/function/n`.
fn median(function: &str, n: usize) -> Option<f64> {
    let path = criterion_home().join(format!("filter/{function}/{n}/new/estimates.json"));
    let text = std::fs::read_to_string(path).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some(json["median"]["point_estimate"].as_f64()? * 1e-9)
}

/// Least-squares slope of `ln t` against `ln N`.
fn fitted_exponent(points: &[(usize, f64)]) -> Option<f64> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .map(|&(n, t)| ((n as f64).ln(), t.ln()))
        .collect();
    let m = logs.len() as f64;
    let (sx, sy) = logs
        .iter()
        .fold((0.0, 0.0), |(sx, sy), (x, y)| (sx + x, sy + y));
    let (mx, my) = (sx / m, sy / m);
    let sxx: f64 = logs.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    (logs.len() >= 2 && sxx > 0.0).then(|| sxy / sxx)
}

/// The table of the figures divided by the pass, and the fitted exponents (N >= 100), after the groups.
fn ratios(_: &mut Criterion) {
    const FUNCTIONS: [&str; 6] = [
        "predict",
        "update_one",
        "step5_sequential",
        "step5_batch",
        "step5_batch_cov",
        "update_one_joseph",
    ];
    eprintln!("\nmedian time / one read+write pass over Sigma (bandwidth_floor)");
    eprintln!(
        "{:>6} {:>12} {}",
        "N",
        "pass (us)",
        FUNCTIONS.map(|f| format!("{f:>18}")).join("")
    );
    for n in sizes() {
        let Some(pass) = median("bandwidth_floor", n) else {
            eprintln!("{n:>6} (no estimate)");
            continue;
        };
        let cells = FUNCTIONS.map(|f| match median(f, n) {
            Some(t) => format!("{:>18.3}", t / pass),
            None => format!("{:>18}", "-"),
        });
        eprintln!("{n:>6} {:>12.1} {}", pass * 1e6, cells.join(""));
    }
    for f in [
        "update_one",
        "step5_sequential",
        "step5_batch",
        "bandwidth_floor",
    ] {
        let points: Vec<(usize, f64)> = (sizes().into_iter())
            .filter(|&n| n >= 100)
            .filter_map(|n| Some((n, median(f, n)?)))
            .collect();
        if let Some(e) = fitted_exponent(&points) {
            eprintln!("fitted exponent of {f} time in N (N >= 100): {e:.2}");
        }
    }
}

fn bench_oracle(c: &mut Criterion) {
    for n in ORACLE_SIZES {
        let filter = mapped_filter(n, CovarianceUpdate::Standard);
        let mut oracle = DenseEkfSlam::new(
            Vector3::zeros(),
            Matrix3::zeros(),
            config(CovarianceUpdate::Standard),
        );
        oracle.mean = filter.mean().clone();
        oracle.cov = filter.cov().clone();
        oracle.ids = filter.landmark_ids().to_vec();
        let mut group = group_config(c, "oracle", n);
        let mut predicting = oracle.clone();
        group.bench_with_input(BenchmarkId::new("predict", n), &n, |b, _| {
            b.iter(|| {
                predicting
                    .predict(black_box(&control()), None)
                    .expect("predict")
            })
        });
        let obs = [observation(n as u64 / 2 + 1)];
        group.bench_with_input(BenchmarkId::new("update_one", n), &n, |b, _| {
            b.iter(|| oracle.update(black_box(&obs), None).expect("update"))
        });
        group.finish();
    }
}

criterion_group!(benches, bench_filter, bench_oracle, ratios);
criterion_main!(benches);
