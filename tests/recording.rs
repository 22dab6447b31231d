//! The `.rrd` a run writes, decoded with Rerun's own decoder: the expected entities, one estimated pose per step,
//! and as many estimated landmarks at the end as the summary says were mapped.

use std::collections::BTreeMap;

use ekfslam_harness::recorder::paths;
use re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

use crate::util::*;

/// Per entity path: (is static, rows per step value, instance count of Position2D in the row with the largest step).
#[derive(Default, Debug)]
struct Entity {
    is_static: bool,
    rows_per_step: BTreeMap<i64, usize>,
    positions_at_last_step: Option<(i64, usize)>,
    /// The image buffers logged, by step (the correlation image's RGB bytes).
    images: BTreeMap<i64, Vec<u8>>,
}

fn decode(path: &std::path::Path) -> BTreeMap<String, Entity> {
    let file = std::fs::File::open(path).expect("the .rrd exists");
    let messages =
        DecoderApp::decode_eager(std::io::BufReader::new(file)).expect("a well-formed .rrd");
    let positions = rerun::Points2D::descriptor_positions().component;
    let mut out: BTreeMap<String, Entity> = BTreeMap::new();
    for msg in messages {
        let msg = msg.expect("every message decodes");
        let LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if store.kind() != rerun::StoreKind::Recording {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).expect("a chunk");
        let e = out
            .entry(
                chunk
                    .entity_path()
                    .to_string()
                    .trim_start_matches('/')
                    .to_string(),
            )
            .or_default();
        e.is_static |= chunk.is_static();
        let counts: Vec<usize> = chunk
            .iter_component::<rerun::components::Position2D>(positions)
            .map(|p| p.len())
            .collect();
        let steps: Vec<i64> = match chunk
            .timelines()
            .iter()
            .find(|(name, _)| name.as_str() == paths::STEP)
        {
            Some((_, col)) => col.times_raw().to_vec(),
            None => Vec::new(),
        };
        let buffers = rerun::Image::descriptor_buffer().component;
        for (k, batch) in steps
            .iter()
            .zip(chunk.iter_component::<rerun::components::ImageBuffer>(buffers))
        {
            if let Some(image) = batch.first() {
                e.images.insert(*k, image.0.0.to_vec());
            }
        }
        for (i, k) in steps.iter().enumerate() {
            *e.rows_per_step.entry(*k).or_default() += 1;
            match counts.get(i) {
                Some(&n) if e.positions_at_last_step.is_none_or(|(last, _)| *k >= last) => {
                    e.positions_at_last_step = Some((*k, n));
                }
                _ => {}
            }
        }
    }
    out
}

#[test]
fn recording_has_the_layout_and_one_pose_per_step() {
    let dir = tmp();
    let out = dir.path().join("out");
    ok(&ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--steps",
            "40",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    let summary = json(&out.join("summary.json"));
    let entities = decode(&out.join("square.rrd"));
    let names: Vec<&String> = entities.keys().collect();
    for static_path in [paths::WALLS, paths::LANDMARKS_TRUE] {
        let e = entities
            .get(static_path)
            .unwrap_or_else(|| panic!("{static_path} missing from {names:?}"));
        assert!(e.is_static, "{static_path} should be static");
    }
    for p in [
        paths::ROBOT_TRUE,
        paths::ROBOT_EST,
        paths::ROBOT_EST_COV,
        paths::LANDMARKS_EST,
        paths::POSE_NEES,
        paths::POSITION_ERROR,
    ] {
        assert!(entities.contains_key(p), "{p} missing from {names:?}");
    }
    assert!(
        entities.keys().any(|k| k.starts_with(paths::RAYS)),
        "no sensor rays in {names:?}"
    );
    assert!(
        entities.contains_key(paths::CORRELATION),
        "no correlation image in {names:?}"
    );
    // The image is built from Σ's one triangle and mirrored: symmetric (the mirror is there), with ρ = 1 (red) on
    // the diagonal. That the right triangle is read is `style.rs`'s unit test (the other one spoiled with NaN).
    let (_, rgb) = entities[paths::CORRELATION]
        .images
        .last_key_value()
        .expect("a correlation image");
    let n = (rgb.len() / 3).isqrt();
    assert_eq!(n * n * 3, rgb.len(), "a square RGB image");
    assert!(n > 3, "the image covers the mapped landmarks (n = {n})");
    let pixel = |i: usize, j: usize| &rgb[3 * (i * n + j)..3 * (i * n + j) + 3];
    for i in 0..n {
        assert_eq!(
            pixel(i, i),
            ekfslam_harness::recorder::correlation_color(1.0),
            "diagonal {i}"
        );
        for j in 0..i {
            assert_eq!(
                pixel(i, j),
                pixel(j, i),
                "pixel ({i}, {j}) against ({j}, {i})"
            );
        }
    }
    let est = &entities[paths::ROBOT_EST];
    let steps: Vec<i64> = (0..=40).collect();
    assert_eq!(
        est.rows_per_step.keys().copied().collect::<Vec<_>>(),
        steps,
        "one estimated pose per step 0..=40"
    );
    assert!(
        est.rows_per_step.values().all(|&n| n == 1),
        "exactly one pose per step: {:?}",
        est.rows_per_step
    );
    let mapped = summary["landmarks_mapped"].as_u64().unwrap() as usize;
    let (last_step, n) = entities[paths::LANDMARKS_EST]
        .positions_at_last_step
        .expect("landmark estimates logged");
    assert_eq!(last_step, 40);
    assert_eq!(
        n, mapped,
        "estimated landmarks in the last frame vs landmarks_mapped"
    );
}
