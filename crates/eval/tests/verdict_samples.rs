//! The per-run samples as the harness stores and merges them: serialised, in run order.

use ekfslam_eval::verdict::{RunSample, StudyDesign};

use crate::synthetic::Nees;

#[test]
fn samples_survive_a_cbor_round_trip_bit_for_bit_and_judge_alike() {
    let d = StudyDesign::new(20, 300, 0.95, 4).unwrap();
    let nees = Nees {
        dof: 3,
        rho: 0.9,
        seed: 21,
        growth: None,
    };
    let samples = nees.study(
        &d,
        |run, step| if run == 3 && step > 100 { 1e4 } else { 1.0 },
    );
    let mut bytes = Vec::new();
    ciborium::into_writer(&samples, &mut bytes).unwrap();
    let back: Vec<Option<RunSample>> = ciborium::from_reader(bytes.as_slice()).unwrap();
    assert_eq!(back, samples);
    for (a, b) in back.iter().flatten().zip(samples.iter().flatten()) {
        assert_eq!(a.mean.to_bits(), b.mean.to_bits());
        assert_eq!(a.bound_sd.to_bits(), b.bound_sd.to_bits());
    }
    let (x, y) = (
        d.judge(&samples, false).unwrap(),
        d.judge(&back, false).unwrap(),
    );
    assert_eq!(x, y);
    assert_eq!(x.divergence.runs.len(), 1);
}

#[test]
fn shards_of_a_study_give_the_samples_of_the_whole() {
    // Runs 0–9 and 10–19 tracked apart (as two shards would), concatenated in run order.
    let d = StudyDesign::new(20, 300, 0.95, 4).unwrap();
    let nees = Nees {
        dof: 2,
        rho: 0.5,
        seed: 22,
        growth: None,
    };
    let whole = nees.study(&d, |_, _| 1.0);
    let mut merged: Vec<Option<RunSample>> = (0..10).map(|r| nees.run(&d, r, |_| 1.0)).collect();
    merged.extend((10..20).map(|r| nees.run(&d.clone(), r, |_| 1.0)));
    assert_eq!(merged, whole);
    assert_eq!(
        d.judge(&merged, false).unwrap(),
        d.judge(&whole, false).unwrap()
    );
}

#[test]
fn a_sample_from_another_design_is_refused() {
    let d = StudyDesign::new(20, 300, 0.95, 4).unwrap();
    let other = StudyDesign::new(40, 300, 0.95, 4).unwrap();
    let nees = Nees {
        dof: 2,
        rho: 0.5,
        seed: 23,
        growth: None,
    };
    let mut samples = nees.study(&d, |_, _| 1.0);
    samples[5] = nees.run(&other, 5, |_| 1.0);
    assert!(d.judge(&samples, false).is_err());
}
