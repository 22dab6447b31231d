//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};

use proptest::test_runner::Config;

/// The Freiburg exercise data shipped with the project.
pub fn freiburg_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/data/freiburg")
}

/// UTIAS MRCLAM Dataset 2, shipped gzip-compressed with the project.
pub fn mrclam2_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/data/utias-mrclam2")
}

/// The hand-written UTIAS fixtures.
pub fn utias_fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/utias")
}

/// A fresh temporary directory holding a copy of the UTIAS fixtures.
pub fn utias_copy() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temporary directory");
    for entry in std::fs::read_dir(utias_fixture_dir()).expect("fixture directory") {
        let entry = entry.expect("fixture entry");
        std::fs::copy(entry.path(), dir.path().join(entry.file_name())).expect("copy fixture");
    }
    dir
}

/// `cases` property-test cases, unless `PROPTEST_CASES` says otherwise.
pub fn proptest_config(cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|text| text.parse().ok())
        .unwrap_or(cases);
    Config {
        failure_persistence: None,
        ..Config::with_cases(cases)
    }
}

/// The Victoria Park MAT-files: `shared/data/victoria-park` beside the project's checkout (they are not shipped
/// with the project), or the directory `EKFSLAM_VICTORIA_PARK` names. Panics, saying where it looked, when the
/// files are not there: a test of the data must fail without them, not pass.
pub fn victoria_park_dir() -> PathBuf {
    let dir = std::env::var_os("EKFSLAM_VICTORIA_PARK")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/victoria-park")
        });
    let file = dir.join(ekfslam_datasets::victoria_park::SCANS_FILE);
    assert!(
        file.is_file(),
        "the Victoria Park data is absent: {} not found (put the three MAT-files of \
         shared/data/victoria-park there, or set EKFSLAM_VICTORIA_PARK to their directory)",
        file.display()
    );
    dir
}
