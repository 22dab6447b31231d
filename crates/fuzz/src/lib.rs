//! Structured mutational fuzzing on the stable toolchain (cargo-fuzz needs nightly).
//!
//! Each [`Target`] starts from valid seeds (the built-in scenarios, the shipped data sets), mutates them with
//! text-aware operators (a number replaced by a hostile value, lines deleted, repeated, swapped or spliced from
//! another seed, bytes flipped, a key path mangled) and feeds the result to the code under test. Every input must
//! end in `Ok` or a located error: a panic is caught and counted as a crash (with the input kept), an abort (stack
//! overflow) ends the process (the run is deterministic per seed, so `--inputs` reproduces it), and an input taking
//! longer than [`SLOW`] is reported.
//!
//! Feedback without instrumentation: an input joins the corpus when its *outcome class* is new, the result with
//! digits and quoted values normalised (`ok`, `lower: … expected … found …`). The number of distinct classes is the
//! coverage proxy reported; it counts distinct behaviours seen at the API, not code paths.

use std::collections::HashSet;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

use ekfslam_datasets::{freiburg, utias};
use ekfslam_harness::source;
use ekfslam_scenario::{self as scenario, Base, Override, ScenarioText, builtins, lower};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// An input slower than this is reported (a hang is a bug too).
pub const SLOW: Duration = Duration::from_secs(2);

/// The largest input generated, bytes: mutations stop growing an input beyond it.
const MAX_INPUT: usize = 16 * 1024;

/// The most corpus entries kept per target.
const MAX_CORPUS: usize = 4096;

/// What is fuzzed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// `scenario::load` (parse + validate), `lower` and `make_source` of a mutated scenario file.
    Scenario,
    /// `Override` parsing and `scenario::load` of the square with 1–3 mutated `--set`s.
    Set,
    /// The UTIAS MRCLAM parsers (odometry, measurements, ground truth, landmarks, barcodes) and `replay`.
    Utias,
    /// The Freiburg parsers (`world.dat`, `sensor_data.dat`) and the unknown-id check.
    Freiburg,
}

impl Target {
    pub const ALL: [Target; 4] = [
        Target::Scenario,
        Target::Set,
        Target::Utias,
        Target::Freiburg,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Target::Scenario => "scenario",
            Target::Set => "set",
            Target::Utias => "utias",
            Target::Freiburg => "freiburg",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == s)
    }
}

/// The outcome of a fuzzing campaign on one target.
#[derive(Clone, Debug, Default)]
pub struct Report {
    pub inputs: u64,
    /// Inputs that panicked, with the panic message and the input.
    pub crashes: Vec<(String, String)>,
    /// Inputs slower than [`SLOW`], with their time.
    pub slow: Vec<(Duration, String)>,
    /// Distinct outcome classes (the coverage proxy).
    pub classes: usize,
    /// Inputs that ended in `Ok`.
    pub accepted: u64,
    pub corpus: usize,
    pub elapsed: Duration,
}

/// Runs `inputs` mutated inputs on `target` from RNG seed `seed`; `progress` is called every 10 000 inputs.
pub fn fuzz(target: Target, inputs: u64, seed: u64, progress: &mut dyn FnMut(&Report)) -> Report {
    let started = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut corpus = seeds(target);
    let dictionary: Vec<String> = corpus
        .iter()
        .flat_map(|s| s.lines().map(String::from))
        .collect();
    let mut classes = HashSet::new();
    let mut report = Report::default();
    let quiet = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    for i in 0..inputs {
        let base = &corpus[rng.random_range(0..corpus.len())];
        let input = mutate(target, base, &dictionary, &mut rng);
        let t = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| execute(target, &input)));
        let took = t.elapsed();
        if took > SLOW {
            report.slow.push((took, input.clone()));
        }
        match outcome {
            Ok(class) => {
                if class.starts_with("ok") {
                    report.accepted += 1;
                }
                if classes.insert(class) && corpus.len() < MAX_CORPUS {
                    corpus.push(input);
                }
            }
            Err(payload) => {
                let message = payload
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                report.crashes.push((message, input));
            }
        }
        report.inputs = i + 1;
        if report.inputs % 10_000 == 0 {
            report.classes = classes.len();
            report.corpus = corpus.len();
            report.elapsed = started.elapsed();
            progress(&report);
        }
    }
    std::panic::set_hook(quiet);
    report.classes = classes.len();
    report.corpus = corpus.len();
    report.elapsed = started.elapsed();
    report
}

/// Runs one input; returns its outcome class.
pub fn execute(target: Target, input: &str) -> String {
    match target {
        Target::Scenario => {
            let text = ScenarioText {
                name: "fuzz.toml".into(),
                base: Base::Builtin,
                text: input.to_string(),
            };
            scenario_outcome(&text, &[])
        }
        Target::Set => {
            let mut overrides = Vec::new();
            for line in input.split('\u{1f}') {
                match line.parse::<Override>() {
                    Ok(o) => overrides.push(o),
                    Err(e) => return class("set", &e),
                }
            }
            let square = ScenarioText {
                name: "square".into(),
                base: Base::Builtin,
                text: builtins::scenario("square").unwrap_or_default().to_string(),
            };
            scenario_outcome(&square, &overrides)
        }
        Target::Utias => utias_outcome(input),
        Target::Freiburg => {
            let (world, sensor) = input.split_once('\u{1f}').unwrap_or((input, ""));
            let world = match freiburg::parse_world(world, "world.dat") {
                Ok(w) => w,
                Err(e) => return class("world", &e.to_string()),
            };
            match freiburg::parse_sensor_data(sensor, "sensor_data.dat") {
                Ok(log) => {
                    let unknown = freiburg::ids_without_truth(&log, &world, "world.dat");
                    let noted = if unknown.is_empty() {
                        ""
                    } else {
                        " (unknown ids noted)"
                    };
                    format!("ok{noted}")
                }
                Err(e) => class("sensor", &e.to_string()),
            }
        }
    }
}

fn scenario_outcome(text: &ScenarioText, overrides: &[Override]) -> String {
    let s = match scenario::load(text, overrides) {
        Ok(s) => s,
        Err(e) => return class("load", &e.to_string()),
    };
    let cfg = match lower::lower(&s, std::path::Path::new(&text.name)) {
        Ok(c) => c,
        Err(e) => return class("lower", &e.to_string()),
    };
    match source::make_source(&cfg, cfg.seed) {
        Ok(_) => "ok".into(),
        Err(e) => class("setup", &e.to_string()),
    }
}

fn utias_outcome(input: &str) -> String {
    // Five files, separated by U+001F: odometry, measurements, ground truth, landmarks, barcodes.
    let mut files = input.split('\u{1f}');
    let mut next = || files.next().unwrap_or("");
    let (odometry, mut warnings) = match utias::parse_odometry(next(), "Robot1_Odometry.dat") {
        Ok(v) => v,
        Err(e) => return class("odometry", &e.to_string()),
    };
    let (measurements, w) = match utias::parse_measurements(next(), "Robot1_Measurement.dat") {
        Ok(v) => v,
        Err(e) => return class("measurements", &e.to_string()),
    };
    warnings.extend(w);
    let groundtruth = match utias::parse_groundtruth(next(), "Robot1_Groundtruth.dat") {
        Ok((rows, w)) => {
            warnings.extend(w);
            Some(rows)
        }
        Err(e) => return class("groundtruth", &e.to_string()),
    };
    let landmarks = match utias::parse_landmarks(next(), "Landmark_Groundtruth.dat") {
        Ok(v) => v,
        Err(e) => return class("landmarks", &e.to_string()),
    };
    let barcodes = match utias::parse_barcodes(next(), "Barcodes.dat") {
        Ok(v) => v,
        Err(e) => return class("barcodes", &e.to_string()),
    };
    let log = utias::Log {
        robot: 1,
        odometry,
        measurements,
        groundtruth,
        landmarks,
        barcodes,
        warnings,
    };
    match utias::replay(&log) {
        Ok(r) => format!(
            "ok{}",
            if r.gaps.is_empty() {
                ""
            } else {
                " (gaps noted)"
            }
        ),
        Err(e) => class("replay", &e.to_string()),
    }
}

/// An outcome class: the stage and the message with digits and quoted values normalised, so that `found 3` and
/// `found 4` are one class.
fn class(stage: &str, message: &str) -> String {
    let mut out = String::with_capacity(64);
    out.push_str(stage);
    out.push_str(": ");
    let mut quoted = false;
    let mut last = ' ';
    for ch in message.chars().take(160) {
        let c = match ch {
            '`' => {
                quoted = !quoted;
                '`'
            }
            _ if quoted => continue,
            '0'..='9' => '#',
            c => c,
        };
        if !(c == '#' && last == '#') {
            out.push(c);
        }
        last = c;
    }
    out
}

/// The valid inputs a campaign starts from.
pub fn seeds(target: Target) -> Vec<String> {
    match target {
        Target::Scenario => builtins::SCENARIOS
            .iter()
            .map(|(_, t)| t.to_string())
            .collect(),
        Target::Set => vec![
            "sensor.fov_deg=90".into(),
            "robot.alphas.1=0.5\u{1f}plan.laps=2".into(),
            "world.landmarks.count=12\u{1f}world.landmarks.inset=0.05".into(),
            "filter.variant=\"ukf\"\u{1f}sensor.clutter_rate=2\u{1f}seed=3".into(),
            "world.obstacles=[{kind=\"circle\",center=[0.25,0.25],radius=0.05}]".into(),
            "plan={kind=\"waypoints\",points=[[0.1,0.1],[0.3,0.2]]}".into(),
        ],
        Target::Utias => vec![utias_seed()],
        Target::Freiburg => {
            let data = |name: &str| {
                builtins::DATA
                    .iter()
                    .find(|(n, _)| n.ends_with(name))
                    .map(|(_, t)| *t)
                    .unwrap_or_default()
            };
            let sensor: String = data("sensor_data.dat")
                .lines()
                .take(120)
                .collect::<Vec<_>>()
                .join("\n");
            vec![format!("{}\u{1f}{sensor}\n", data("world.dat"))]
        }
    }
}

/// The first rows of the shipped UTIAS log (robot 1), joined as [`utias_outcome`] reads them.
fn utias_seed() -> String {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/data/utias-mrclam2");
    let head = |name: &str, lines: usize| {
        let path = dir.join(format!("{name}.gz"));
        ekfslam_datasets::read_bounded_text(&path, 64 << 20)
            .map(|t| t.lines().take(lines).collect::<Vec<_>>().join("\n") + "\n")
            .unwrap_or_default()
    };
    // Odometry at 67 Hz, measurements sparser: take spans covering about the same seconds.
    [
        head("Robot1_Odometry.dat", 60),
        head("Robot1_Measurement.dat", 20),
        head("Robot1_Groundtruth.dat", 60),
        head("Landmark_Groundtruth.dat", 25),
        head("Barcodes.dat", 25),
    ]
    .join("\u{1f}")
}

/// Values that have broken parsers and limits before: extremes, non-finite spellings, huge counts.
const HOSTILE: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1e300",
    "-1e300",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "NaN",
    "18446744073709551615",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967295",
    "1000000000",
    "1e16",
    "0.5",
    "1e9",
    "\"\"",
    "[]",
    "{}",
    "[1e300, 1e300]",
    "[0, 0, 0]",
    "true",
    "\"x\"",
    "360",
    "1e6",
    "2",
    "10001",
    "100000",
];

/// Key paths of the schema and mangled ones, for `--set`.
const KEYS: &[&str] = &[
    "name",
    "seed",
    "dt",
    "steps",
    "noise_free",
    "world.arena_min",
    "world.arena_max",
    "world.obstacles",
    "world.obstacles.0.radius",
    "world.landmarks.count",
    "world.landmarks.layout",
    "world.landmarks.inset",
    "world.landmarks.min_separation",
    "robot.radius",
    "robot.initial_pose.2",
    "robot.initial_sigma",
    "robot.alphas",
    "robot.alphas.5",
    "sensor.kind",
    "sensor.min_range",
    "sensor.max_range",
    "sensor.fov_deg",
    "sensor.sigma_range",
    "sensor.sigma_range_per_m",
    "sensor.sigma_bearing_deg",
    "sensor.p_detect",
    "sensor.clutter_rate",
    "sensor.period",
    "sensor.report_ids",
    "plan",
    "plan.kind",
    "plan.laps",
    "plan.side",
    "plan.points",
    "controller.v_max",
    "controller.goal_tolerance",
    "filter.variant",
    "filter.prior_variance",
    "filter.landmark_init",
    "filter.alphas",
    "filter.sigma_range",
    "output.correlation_every",
    "dataset",
    "dataset.format",
    "dataset.dir",
    "a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q",
    "robot..radius",
    "robot[1]",
    ".x",
];

fn mutate(target: Target, base: &str, dictionary: &[String], rng: &mut ChaCha8Rng) -> String {
    let mut s = base.to_string();
    // Mostly one mutation, so that many inputs stay valid enough to reach the deeper stages.
    let count = if rng.random_bool(0.6) {
        1
    } else {
        rng.random_range(2..=4)
    };
    for _ in 0..count {
        s = match (target, rng.random_range(0..12)) {
            (Target::Set, 0..=3) => set_mutation(&s, rng),
            (_, 0..=2) => replace_number(&s, rng),
            (_, 3) => edit_lines(&s, rng, |lines, rng| {
                if !lines.is_empty() {
                    lines.remove(rng.random_range(0..lines.len()));
                }
            }),
            (_, 4) => edit_lines(&s, rng, |lines, rng| {
                if !lines.is_empty() {
                    let i = rng.random_range(0..lines.len());
                    let times = [1, 2, 10, 100][rng.random_range(0..4)];
                    let line = lines[i].clone();
                    for _ in 0..times {
                        lines.insert(i, line.clone());
                    }
                }
            }),
            (_, 5) => edit_lines(&s, rng, |lines, rng| {
                if lines.len() > 1 {
                    let (a, b) = (
                        rng.random_range(0..lines.len()),
                        rng.random_range(0..lines.len()),
                    );
                    lines.swap(a, b);
                }
            }),
            (_, 6) => {
                let line = dictionary[rng.random_range(0..dictionary.len())].clone();
                edit_lines(&s, rng, move |lines, rng| {
                    let i = rng.random_range(0..=lines.len());
                    lines.insert(i, line);
                })
            }
            (_, 7) => insert_at_random(&s, HOSTILE[rng.random_range(0..HOSTILE.len())], rng),
            (_, 8) => {
                let junk = [
                    "\n", "[", "]", "=", "\"", "#", ".", ",", "\t", "-", "\u{0}", "é", "\r",
                    "[[x]]\n", " ",
                ];
                insert_at_random(&s, junk[rng.random_range(0..junk.len())], rng)
            }
            (_, 9) => delete_range(&s, rng),
            (_, 10) => flip_byte(&s, rng),
            _ => truncate(&s, rng),
        };
        if s.len() > MAX_INPUT {
            s.truncate(floor_char_boundary(&s, MAX_INPUT));
        }
    }
    s
}

fn set_mutation(s: &str, rng: &mut ChaCha8Rng) -> String {
    let key = KEYS[rng.random_range(0..KEYS.len())];
    let value = HOSTILE[rng.random_range(0..HOSTILE.len())];
    let one = format!("{key}={value}");
    let mut parts: Vec<String> = s.split('\u{1f}').map(String::from).collect();
    match rng.random_range(0..3) {
        0 if parts.len() < 3 => parts.push(one),
        _ => {
            let i = rng.random_range(0..parts.len());
            parts[i] = one;
        }
    }
    parts.join("\u{1f}")
}

/// Replaces one number (a run of digits, with sign, point and exponent) by a hostile value.
fn replace_number(s: &str, rng: &mut ChaCha8Rng) -> String {
    let bytes = s.as_bytes();
    let starts: Vec<usize> = (0..bytes.len())
        .filter(|&i| bytes[i].is_ascii_digit() && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric()))
        .collect();
    if starts.is_empty() {
        return insert_at_random(s, HOSTILE[rng.random_range(0..HOSTILE.len())], rng);
    }
    let start = starts[rng.random_range(0..starts.len())];
    let start = if start > 0 && bytes[start - 1] == b'-' {
        start - 1
    } else {
        start
    };
    let end = (start + 1..bytes.len())
        .find(|&i| !(bytes[i].is_ascii_digit() || b".eE+-_".contains(&bytes[i])))
        .unwrap_or(bytes.len());
    let value = HOSTILE[rng.random_range(0..HOSTILE.len())];
    format!("{}{value}{}", &s[..start], &s[end..])
}

fn edit_lines(
    s: &str,
    rng: &mut ChaCha8Rng,
    f: impl FnOnce(&mut Vec<String>, &mut ChaCha8Rng),
) -> String {
    let mut lines: Vec<String> = s.split('\n').map(String::from).collect();
    f(&mut lines, rng);
    lines.join("\n")
}

fn insert_at_random(s: &str, what: &str, rng: &mut ChaCha8Rng) -> String {
    let at = floor_char_boundary(s, rng.random_range(0..=s.len()));
    format!("{}{what}{}", &s[..at], &s[at..])
}

fn delete_range(s: &str, rng: &mut ChaCha8Rng) -> String {
    if s.is_empty() {
        return String::new();
    }
    let a = floor_char_boundary(s, rng.random_range(0..s.len()));
    let b = floor_char_boundary(s, (a + rng.random_range(1..=32)).min(s.len()));
    format!("{}{}", &s[..a], &s[b..])
}

fn flip_byte(s: &str, rng: &mut ChaCha8Rng) -> String {
    let mut bytes = s.as_bytes().to_vec();
    if !bytes.is_empty() {
        let i = rng.random_range(0..bytes.len());
        bytes[i] ^= 1 << rng.random_range(0..7);
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn truncate(s: &str, rng: &mut ChaCha8Rng) -> String {
    let at = floor_char_boundary(s, rng.random_range(0..=s.len()));
    s[..at].to_string()
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CI-sized campaign: a few thousand inputs per target in the default suite (seconds); set
    /// `EKFSLAM_FULL_TESTS=1` for 10⁵ each. The long run (10⁶ per target) is the binary, see the README.
    #[test]
    fn every_target_survives_a_short_campaign_without_panic_or_hang() {
        let full = std::env::var("EKFSLAM_FULL_TESTS").is_ok_and(|v| v != "0" && !v.is_empty());
        let n = if full { 100_000 } else { 1_500 };
        for target in Target::ALL {
            let r = fuzz(target, n, 1, &mut |_| {});
            assert_eq!(r.inputs, n);
            assert!(r.crashes.is_empty(), "{target:?}: {:?}", r.crashes.first());
            assert!(r.slow.is_empty(), "{target:?}: {:?}", r.slow.first());
            assert!(
                r.accepted > 0,
                "{target:?}: the mutations keep some inputs valid"
            );
            assert!(r.classes > 10, "{target:?}: {} outcome classes", r.classes);
        }
    }

    #[test]
    fn every_seed_is_accepted_and_a_campaign_is_deterministic() {
        for target in Target::ALL {
            for s in seeds(target) {
                let outcome = execute(target, &s);
                assert!(outcome.starts_with("ok"), "{target:?}: {outcome}");
            }
        }
        let a = fuzz(Target::Set, 300, 9, &mut |_| {});
        let b = fuzz(Target::Set, 300, 9, &mut |_| {});
        assert_eq!(
            (a.classes, a.accepted, a.corpus),
            (b.classes, b.accepted, b.corpus)
        );
    }

    #[test]
    fn outcome_classes_normalise_numbers_and_quoted_values() {
        assert_eq!(
            class("lower", "x.dat:12: found `1e300`, expected at most 1e6"),
            "lower: x.dat:#: found ``, expected at most #e#"
        );
    }
}
