//! Regression: hostile input and faults, end to end. Each test names what went wrong before.

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::util::*;

/// A run of the square that lasts long enough to be interrupted (a million steps, laps enough to fill them).
fn start_long_run(cwd: &Path, out: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_ekfslam"))
        .args([
            "run",
            "square",
            "--steps",
            "1000000",
            "--set",
            "plan.laps=100000",
        ])
        .arg("--out")
        .arg(out)
        .current_dir(cwd)
        .env_remove("RERUN")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the ekfslam binary starts")
}

/// Waits until `dir` holds a file whose name ends with `suffix` (the run is under way).
fn wait_for_file_ending(dir: &Path, suffix: &str) {
    let t = Instant::now();
    while !files_in(dir).iter().any(|f| f.ends_with(suffix)) {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "no {suffix} in {dir:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn send(child: &Child, signal: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .expect("kill runs")
        .success();
    assert!(ok, "kill -{signal}");
}

/// Before: a `--set` key of 20 000 dotted parts overflowed the stack (abort, no message).
#[test]
fn a_set_key_of_twenty_thousand_parts_is_refused_with_the_limit() {
    let dir = tmp();
    let set = format!("{}=1", vec!["a"; 20_000].join("."));
    let o = ekfslam(dir.path(), &["validate", "square"]);
    ok(&o);
    let o = ekfslam(dir.path(), &["run", "square", "--no-record", "--set", &set]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("at most 16"), "{}", stderr(&o));
}

/// Before: `--set 'sensor.max_range=3\nsensor.fov_deg=9999'` set max_range and dropped the second line.
#[test]
fn a_set_value_spanning_lines_is_refused() {
    let dir = tmp();
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--no-record",
            "--set",
            "sensor.max_range=3\nsensor.fov_deg=9999",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("the value spans lines"),
        "{}",
        stderr(&o)
    );
}

/// Before: `mc --runs 1000000000` built every seed and trace (7 GB in 30 s); `--threads 100000` made threads for
/// a minute. Now both are refused at the flag, naming the limit, before any work.
#[test]
fn mc_runs_and_threads_beyond_their_limits_are_refused_at_the_flag() {
    let dir = tmp();
    for (args, expected) in [
        (["--runs", "1000000000"], "is not in 1..=1000000"),
        (["--threads", "100000"], "is not in 1..=1024"),
        (["--threads", "0"], "is not in 1..=1024"),
    ] {
        let t = Instant::now();
        let o = ekfslam(
            dir.path(),
            &["mc", "square", "--no-record", args[0], args[1]],
        );
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains(expected), "{}", stderr(&o));
        assert!(t.elapsed() < Duration::from_secs(10));
    }
}

/// The command failed with exit code 2 because its target was one of its inputs.
fn refused_as_input(o: &Output) {
    assert_eq!(o.status.code(), Some(2), "{}", stdout(o));
    assert!(
        stderr(o).contains("is this command's input"),
        "{}",
        stderr(o)
    );
}

/// Before: `run x.toml --save x.toml` overwrote the scenario with a recording; `--save` onto a FIFO replaced it
/// with a regular file.
#[cfg(unix)]
#[test]
fn save_onto_the_input_or_a_fifo_is_refused_and_both_are_left_intact() {
    let dir = tmp();
    let text = std::fs::read_to_string(scenario("square")).unwrap();
    let x = write(dir.path(), "x.toml", &text);
    let o = ekfslam(
        dir.path(),
        &["run", "x.toml", "--steps", "5", "--save", "./x.toml"],
    );
    refused_as_input(&o);
    assert_eq!(std::fs::read_to_string(&x).unwrap(), text);
    // The result folder's scenario.toml is an output: it must not be the input either.
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "o/scenario.toml",
            "--steps",
            "5",
            "--no-record",
            "--out",
            "o",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "no such file yet");
    let ok_run = ekfslam(
        dir.path(),
        &["run", "x.toml", "--steps", "5", "--no-record", "--out", "o"],
    );
    ok(&ok_run);
    let before = std::fs::read_to_string(dir.path().join("o/scenario.toml")).unwrap();
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "o/scenario.toml",
            "--steps",
            "5",
            "--no-record",
            "--out",
            "o",
        ],
    );
    refused_as_input(&o);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("o/scenario.toml")).unwrap(),
        before
    );

    let fifo = dir.path().join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let o = ekfslam(
        dir.path(),
        &["run", "square", "--steps", "5", "--save", "fifo"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    use std::os::unix::fs::FileTypeExt as _;
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    let o = ekfslam(
        dir.path(),
        &["run", "square", "--steps", "5", "--save", "/dev/null"],
    );
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
}

/// Before: `mc x.toml --save x.toml` ran the whole study and then overwrote the scenario with the recording (so did
/// `compare`), and `mc o/scenario.toml --out o` rewrote its own input; all are refused now (`mc` before any run).
#[test]
fn a_study_never_overwrites_its_input_either() {
    let dir = tmp();
    let text = std::fs::read_to_string(scenario("square")).unwrap();
    let x = write(dir.path(), "x.toml", &text);
    let o = ekfslam(
        dir.path(),
        &[
            "mc", "x.toml", "--runs", "2", "--steps", "5", "--save", "./x.toml",
        ],
    );
    refused_as_input(&o);
    assert_eq!(std::fs::read_to_string(&x).unwrap(), text);
    let o = ekfslam(
        dir.path(),
        &[
            "mc",
            "x.toml",
            "--runs",
            "2",
            "--steps",
            "5",
            "--no-record",
            "--out",
            "o",
        ],
    );
    ok(&o);
    let before = std::fs::read_to_string(dir.path().join("o/scenario.toml")).unwrap();
    let o = ekfslam(
        dir.path(),
        &[
            "mc",
            "o/scenario.toml",
            "--runs",
            "2",
            "--steps",
            "5",
            "--no-record",
            "--out",
            "o",
        ],
    );
    refused_as_input(&o);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("o/scenario.toml")).unwrap(),
        before
    );
    let o = ekfslam(
        dir.path(),
        &[
            "compare",
            "x.toml",
            "--filters",
            "ekf",
            "--runs",
            "2",
            "--steps",
            "5",
            "--save",
            "./x.toml",
        ],
    );
    refused_as_input(&o);
    assert_eq!(std::fs::read_to_string(&x).unwrap(), text);
}

/// Before: two runs into one `--out` shared `square.rrd.partial`; one failed and the survivor's recording had
/// broken framing. Before too: SIGTERM / SIGINT left `<name>.rrd.partial` behind without a word.
#[cfg(unix)]
#[test]
fn a_second_run_into_a_busy_folder_fails_clearly_and_signals_remove_partial_files() {
    let dir = tmp();
    let out = dir.path().join("out");
    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let first = start_long_run(dir.path(), &out);
        wait_for_file_ending(&out, ".partial");
        let second = ekfslam(
            dir.path(),
            &["run", "square", "--steps", "5", "--out", "out"],
        );
        assert_eq!(second.status.code(), Some(2));
        assert!(
            stderr(&second).contains("another ekfslam command is writing into this folder"),
            "{}",
            stderr(&second)
        );
        send(&first, signal);
        let o = first.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(code), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("removed 1 partial file(s)"),
            "{}",
            stderr(&o)
        );
        let left = files_in(&out);
        assert!(
            left.iter()
                .all(|f| !f.ends_with(".partial") && !f.ends_with(".rrd")),
            "{left:?}"
        );
    }
    // Unlocked when the first is gone: a run into the folder works.
    ok(&ekfslam(
        dir.path(),
        &["run", "square", "--steps", "5", "--out", "out"],
    ));
}

/// Before: a `--no-record` run into a folder holding an older recording left it beside the new results silently.
#[test]
fn a_no_record_run_beside_an_older_recording_says_so() {
    let dir = tmp();
    ok(&ekfslam(
        dir.path(),
        &["run", "square", "--steps", "5", "--out", "o"],
    ));
    let s = ok(&ekfslam(
        dir.path(),
        &["run", "square", "--steps", "5", "--out", "o", "--no-record"],
    ));
    assert!(
        s.contains("note: o/square.rrd is from an earlier run: this one was not recorded"),
        "{s}"
    );
}

/// Before: a filter failure printed its cause twice ("filter failed: X: X").
#[test]
fn a_filter_failure_prints_its_cause_once() {
    let dir = tmp();
    let o = ekfslam(
        dir.path(),
        &[
            "run",
            "square",
            "--steps",
            "50",
            "--no-record",
            "--set",
            "sensor.sigma_range=0",
            "--set",
            "sensor.sigma_range_per_m=0",
            "--set",
            "sensor.sigma_bearing_deg=0",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("filter failed: step"), "{e}");
    assert_eq!(e.matches("not positive definite").count(), 1, "{e}");
}

/// Before: scenarios whose filter cannot start passed `validate` and failed only in `run`.
#[test]
fn validate_refuses_a_scenario_whose_filter_cannot_start() {
    let dir = tmp();
    let text = std::fs::read_to_string(scenario("square"))
        .unwrap()
        .replace("sigma_range = 0.01", "sigma_range = 0.0")
        .replace("sigma_range_per_m = 0.03", "sigma_range_per_m = 0.0")
        .replace("sigma_bearing_deg = 2.0", "sigma_bearing_deg = 0.0");
    write(dir.path(), "zero.toml", &text);
    let o = ekfslam(dir.path(), &["validate", "zero.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("zero.toml: the run fails in its first 20 steps"),
        "{}",
        stderr(&o)
    );
    let long = std::fs::read_to_string(scenario("square"))
        .unwrap()
        .replace(
            "name = \"square\"",
            &format!("name = \"{}\"", "a".repeat(200_000)),
        );
    write(dir.path(), "long.toml", &long);
    let o = ekfslam(dir.path(), &["validate", "long.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("at most 100"),
        "{}",
        stderr(&o).chars().take(300).collect::<String>()
    );
}
