//! The binary on its own, away from the source tree: built-in scenarios and their data are embedded, so a copied (or
//! `cargo install`ed) binary runs them, and the resolved scenario it writes repeats the run from anywhere.

use std::process::Command;

use crate::util::*;

/// Copies the built binary into `dir` and runs it there with `args`, cwd = `dir`.
fn run_copy(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    let bin = dir.join("ekfslam");
    if !bin.exists() {
        std::fs::copy(env!("CARGO_BIN_EXE_ekfslam"), &bin).expect("copy the binary");
    }
    // Another test's child may still hold the copy's write descriptor for a moment (a fork between our copy and
    // its exec): the kernel then refuses to run the file ("Text file busy"). Retried, not ignored.
    let mut tries = 0;
    loop {
        match Command::new(&bin)
            .args(args)
            .current_dir(dir)
            .env_remove("RERUN")
            .output()
        {
            Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy && tries < 50 => {
                tries += 1;
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            result => break result.expect("the copied binary runs"),
        }
    }
}

#[test]
fn freiburg_runs_from_a_binary_copied_outside_the_checkout_and_its_resolved_scenario_repeats_it() {
    let dir = tmp();
    let o = run_copy(
        dir.path(),
        &["run", "freiburg", "--out", "a", "--no-record"],
    );
    assert!(o.status.success(), "stderr:\n{}", stderr(&o));
    let a = dir.path().join("a");
    let s = json(&a.join("summary.json"));
    assert_eq!(
        s["steps"], 331,
        "all 331 logged steps, from the embedded data"
    );
    assert_eq!(s["landmarks_mapped"], 9);
    let resolved = std::fs::read_to_string(a.join("scenario.toml")).unwrap();
    assert!(
        resolved.contains("sensor_data = \"builtin:data/freiburg/sensor_data.dat\""),
        "{resolved}"
    );
    // The resolved scenario names the embedded data, so it repeats the run byte for byte.
    let o = run_copy(
        dir.path(),
        &["run", "a/scenario.toml", "--out", "b", "--no-record"],
    );
    assert!(o.status.success(), "stderr:\n{}", stderr(&o));
    for f in ["summary.json", "steps.csv", "scenario.toml"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(dir.path().join("b").join(f)).unwrap(),
            "{f} differs on re-run"
        );
    }
}

#[test]
fn every_builtin_validates_from_a_copied_binary() {
    let dir = tmp();
    let o = run_copy(
        dir.path(),
        &["validate", "square", "octagon", "loop_closure", "freiburg"],
    );
    assert!(o.status.success(), "stderr:\n{}", stderr(&o));
}

#[test]
fn an_unknown_embedded_data_file_is_an_error_naming_the_key() {
    let dir = tmp();
    let text = "name = \"x\"\nsteps = 10\n[dataset]\nformat = \"freiburg\"\nsensor_data = \"builtin:data/nope.dat\"\n[filter]\nmotion_noise = \"additive\"\n";
    write(dir.path(), "x.toml", text);
    let o = ekfslam(dir.path(), &["run", "x.toml", "--no-record"]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("dataset.sensor_data = \"builtin:data/nope.dat\": no such built-in data file"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn export_refuses_a_cartesian_sensor_before_it_runs_and_writes_nothing() {
    let dir = tmp();
    let out = dir.path().join("e");
    let o = ekfslam(
        dir.path(),
        &[
            "export",
            "square",
            "--format",
            "utias",
            "--set",
            "sensor.kind=\"cartesian\"",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("set sensor.kind = \"range_bearing\""),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "the output folder was created");
}
