//! What a chunk costs in an `.rrd` file, whatever it holds: a file of `k` entities, each one column of 100
//! scalars sent with `send_columns` (one chunk each), from opening the file to the finished file (Rerun's own
//! `FileSink`: the same encoder and footer as a run's recording). The slope over `k` is the floor a recording
//! pays per entity and per send, before its values weigh anything: a run's chunk count
//! (`rerun rrd stats FILE.rrd`) times that slope is what no amount of work on the recorder's own side removes.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rerun::{RecordingStreamBuilder, Scalars, TimeColumn};

const VALUES: i64 = 100;

fn file_of_chunks(dir: &std::path::Path, k: usize) {
    let rec = RecordingStreamBuilder::new("chunk_cost")
        .save(dir.join(format!("k{k}.rrd")))
        .expect("open the file");
    for e in 0..k {
        rec.send_columns(
            format!("plots/e{e}"),
            [TimeColumn::new_sequence("step", 0..VALUES)],
            Scalars::new((0..VALUES).map(|x| x as f64))
                .columns_of_unit_batches()
                .expect("columns"),
        )
        .expect("send");
    }
    rec.flush_blocking().expect("flush");
}

fn chunk_cost(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut group = c.benchmark_group("chunk_cost");
    group.sample_size(20);
    for k in [0usize, 100, 400] {
        group.bench_with_input(BenchmarkId::from_parameter(k), &k, |b, &k| {
            b.iter(|| file_of_chunks(dir.path(), k));
        });
    }
    group.finish();
}

criterion_group!(benches, chunk_cost);
criterion_main!(benches);
