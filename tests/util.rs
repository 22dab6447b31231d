//! Helpers shared by the end-to-end tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (where `scenarios/` lives).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A built-in scenario file.
pub fn scenario(name: &str) -> PathBuf {
    root().join("scenarios").join(format!("{name}.toml"))
}

/// `ekfslam run SCENARIO --no-record --out OUT` must succeed; returns OUT's `summary.json`.
pub fn run_to(cwd: &Path, scenario: &Path, out: &Path) -> serde_json::Value {
    ok(&ekfslam(
        cwd,
        &[
            "run",
            scenario.to_str().unwrap(),
            "--no-record",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    json(&out.join("summary.json"))
}

/// Runs the binary with `args` in `cwd` (never opens a viewer: tests always pass --save, --out or --no-record).
pub fn ekfslam(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ekfslam"))
        .args(args)
        .current_dir(cwd)
        .env_remove("RERUN")
        .output()
        .expect("the ekfslam binary runs")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts success and returns stdout.
pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "ekfslam failed ({}):\nstdout:\n{}\nstderr:\n{}",
        o.status,
        stdout(o),
        stderr(o)
    );
    stdout(o)
}

/// A fresh temporary folder.
pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary folder")
}

/// Writes a scenario text to `dir/name` and returns its path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write the scenario");
    p
}

/// Parses a JSON file.
pub fn json(path: &Path) -> serde_json::Value {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("parse {}: {e}", path.display()))
}

/// The files in a folder, sorted (to check that nothing was written).
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Whether the heavier statistical suites should run (set `EKFSLAM_FULL_TESTS=1`).
pub fn full() -> bool {
    std::env::var("EKFSLAM_FULL_TESTS").is_ok_and(|v| v != "0" && !v.is_empty())
}

/// The built-in linear-Gaussian case (the EKF is exact there) with `steps` steps; `extra_filter` is appended to its
/// `[filter]` section, the file's last.
pub fn linear_gaussian(steps: u64, extra_filter: &str) -> String {
    let text = std::fs::read_to_string(root().join("scenarios/linear_gaussian.toml")).unwrap();
    assert!(
        text.trim_end().ends_with("covariance = \"joseph\""),
        "[filter] is the file's last section"
    );
    format!(
        "{}\n{extra_filter}\n",
        text.replace("\nsteps = 250\n", &format!("\nsteps = {steps}\n"))
    )
}
