//! `ekfslam`: argument parsing, printing and exit codes. The work lives in the library crates.

// The doc comments below are clap's help texts, written for a terminal: `<name>` there is a placeholder, not HTML.
#![allow(rustdoc::invalid_html_tags)]

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use ekfslam_harness::destination::Outputs;
use ekfslam_harness::filter::{FilterFactory, configured};
use ekfslam_harness::recorder::Sink;
use ekfslam_harness::{calibrate, error_message, export, run, validate};
use ekfslam_scenario::{Override, RunConfig, load_config, locate};
use ekfslam_study::{compare, mc, sweep};

/// `println!` that never panics: a closed pipe (`ekfslam list | head`) ends the program quietly with success, as
/// other command-line tools do (every result file is already written when the summary is printed); any other write
/// error (a full disk, `> /dev/full`) is reported with its cause and exit code 2.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut out = std::io::stdout().lock();
        if let Err(e) = writeln!(out, $($arg)*).and_then(|()| out.flush()) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
            eprintln!("error: cannot write to standard output: {e}");
            std::process::exit(2);
        }
    }};
}

#[derive(Parser)]
#[command(
    name = "ekfslam",
    version,
    about = "EKF-SLAM testbench: simulate, filter, measure and look (Rerun)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check scenario files; exits non-zero with file:line:column messages on any error.
    Validate {
        /// Scenario files (TOML), or built-in names.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// List the built-in scenarios.
    List,
    /// Run one scenario: simulate (or replay), filter, report, record.
    Run(RunArgs),
    /// Monte-Carlo consistency: M runs in parallel, average NEES/NIS per step against χ² bounds, a verdict.
    #[command(
        long_about = "Monte-Carlo consistency: M runs in parallel, average NEES/NIS per step against χ² \
        bounds, a verdict.\n\nThe verdict judges each statistic (pose, position and map NEES, NIS) at α/4, α = 1 − \
        confidence, by the runs' time averages of NEES per dof (1 for a consistent filter). Optimistic when a run \
        diverged (stayed above its χ² threshold for 1 % of the steps), when the mean of the averages is above 1 (a \
        skewness-corrected t test, and a bound that holds whatever the spread), when the runs spread more than a \
        consistent filter allows, or when a quarter of the study's steps is above 1; pessimistic likewise below; \
        consistent only when the study could see a 30 % error with 80 % power, else inconclusive, with the runs that \
        would settle it. The overall verdict calls a consistent filter inconsistent with probability at most α. The \
        rule in full: docs/consistency.md."
    )]
    Mc(McArgs),
    /// Merge the shards of a study (`ekfslam mc … --shard I/N --out DIR_I`) into the files of the unsharded study,
    /// byte for byte (mc_timing.json excepted).
    Merge(MergeArgs),
    /// A Monte-Carlo study per point of a parameter grid (`--param KEY=v1,v2,…`, repeatable: the cartesian
    /// product), in DIR/point_XXX/, and sweep.csv + sweep.json: per point its values, verdict, ANEES and RMSE.
    Sweep(SweepArgs),
    /// Filter variants side by side on the same worlds, noise and controls (the controller follows the truth):
    /// per filter ANEES (mean and median run), share of steps inside the χ² bounds, RMSEs, time per step.
    Compare(CompareArgs),
    /// Write a simulated run as a recorded data set (UTIAS MRCLAM or Freiburg format), full precision.
    Export(ExportArgs),
    /// Write a static report (report.html with inline SVG, and each figure as SVG and PNG) of a result folder.
    Report {
        /// A folder written by `ekfslam run --out DIR` or `ekfslam mc --out DIR`.
        dir: PathBuf,
    },
    /// Measure against ground truth what the filter should assume: odometry scale, α1…α6, sensor noise, the
    /// sensor floor and dead reckoning; prints a ready `[filter]` section, writes calibration.json with --out.
    Calibrate(CalibrateArgs),
}

/// Which scenario, and how it is changed: shared by every command that runs one.
#[derive(Args)]
struct ScenarioSelect {
    /// Scenario file (TOML), or a built-in name (see `ekfslam list`).
    scenario: PathBuf,
    /// Seed of all random streams (overrides the scenario's `seed`), below 2^63 (TOML integers are signed 64-bit).
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=i64::MAX as u64))]
    seed: Option<u64>,
    /// Maximum number of steps (overrides the scenario's `steps`).
    #[arg(long)]
    steps: Option<u64>,
    /// Override any scenario value, e.g. `--set sensor.fov_deg=90` (validated like the file). Repeatable.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    sets: Vec<Override>,
}

impl ScenarioSelect {
    /// The overrides these flags ask for: `--seed`, `--steps`, then the `--set`s.
    fn overrides(&self) -> Vec<Override> {
        locate::overrides(self.seed, self.steps, &self.sets)
    }

    /// The scenario, loaded, overridden, validated and lowered once.
    fn config(&self) -> anyhow::Result<RunConfig> {
        Ok(load_config(&self.scenario, &self.overrides())?)
    }
}

#[derive(Args)]
struct CalibrateArgs {
    /// The scenario needs ground truth: simulated, or UTIAS with RobotN_Groundtruth.dat.
    #[command(flatten)]
    select: ScenarioSelect,
    /// Write calibration.json into this folder.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct McArgs {
    #[command(flatten)]
    select: ScenarioSelect,
    /// Write results into this folder: mc_summary.json, mc_steps.csv, mc_runs.csv (one row per run, with its
    /// seed for `ekfslam run --seed`), scenario.toml, mc_timing.json and <name>-mc.rrd.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    report: ReportArgs,
    #[command(flatten)]
    study: StudyArgs,
    /// Exit with code 1 when the overall verdict is not `consistent`.
    #[arg(long)]
    check: bool,
    /// Carry out only the I-th (from 0) of N consecutive slices of the runs and write its state
    /// (mc_state.cbor, mc_runs.csv, scenario.toml, mc_timing.json) into --out, for `ekfslam merge`. Not recorded.
    #[arg(long, value_name = "I/N", requires = "out",
          conflicts_with_all = ["check", "spawn", "connect", "save", "write"])]
    shard: Option<mc::shard::Shard>,
    #[command(flatten)]
    viewer: ViewerArgs,
}

/// The size and verdict settings of a Monte-Carlo study: shared by `mc` and `sweep` (one study per point).
#[derive(Args)]
struct StudyArgs {
    /// Number of independent runs M (seeds derived from the base seed and the run index), at most 1000000; a
    /// sweep runs this many per point.
    #[arg(long, default_value_t = 50,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=mc::MAX_RUNS as u64))]
    runs: usize,
    /// Worker threads (default: one per core), at most 1024. Results are bit-identical for any value.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=mc::MAX_THREADS as u64))]
    threads: Option<usize>,
    /// Confidence of the two-sided χ² bounds, in (0.5, 1).
    #[arg(long, default_value_t = ekfslam_eval::chi2::DEFAULT_CONFIDENCE)]
    confidence: f64,
}

impl StudyArgs {
    fn study(&self) -> mc::Study {
        mc::Study {
            runs: self.runs,
            threads: self.threads,
            confidence: self.confidence,
        }
    }
}

#[derive(Args)]
struct SweepArgs {
    #[command(flatten)]
    select: ScenarioSelect,
    /// One axis of the grid: a key as `--set` takes it and comma-separated TOML values, e.g.
    /// `--param sensor.sigma_bearing_deg=0.5,1,2,4`. Repeatable; the first varies slowest.
    #[arg(long = "param", value_name = "KEY=V1,V2,…", required = true)]
    params: Vec<sweep::Param>,
    #[command(flatten)]
    study: StudyArgs,
    /// The sweep's folder: point_XXX/ (each an `mc --out` folder), sweep.csv, sweep.json.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Carry out only point K's study (from 0; e.g. one job-array task per point), without the table.
    #[arg(long, value_name = "K", conflicts_with = "collect")]
    point: Option<usize>,
    /// Carry out nothing: write sweep.csv and sweep.json from the point folders already in --out.
    #[arg(long)]
    collect: bool,
}

#[derive(Args)]
struct MergeArgs {
    /// The shard folders (`ekfslam mc … --shard I/N --out DIR_I`), every shard of the study once, in any order.
    #[arg(required = true, value_name = "SHARD_DIR")]
    dirs: Vec<PathBuf>,
    /// Write the study's files here: mc_summary.json, mc_steps.csv, mc_runs.csv, scenario.toml, mc_timing.json
    /// and <name>-mc.rrd.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    #[command(flatten)]
    report: ReportArgs,
    /// Exit with code 1 when the overall verdict is not `consistent`.
    #[arg(long)]
    check: bool,
    #[command(flatten)]
    viewer: ViewerArgs,
}

#[derive(Args)]
struct CompareArgs {
    #[command(flatten)]
    select: ScenarioSelect,
    /// Comma-separated filter variants: ekf (alias standard), ideal, fej, oc, iekf, ukf, eif.
    #[arg(long, default_value = "ekf,fej,oc,ideal,ukf")]
    filters: String,
    /// Runs per filter M, the same seeds for every filter [default: 50; a data set is replayed once].
    #[arg(long)]
    runs: Option<usize>,
    /// Worker threads (default: one per core). Results are bit-identical for any value.
    #[arg(long)]
    threads: Option<usize>,
    /// Write compare.json, compare.csv, compare_timing.json, scenario.toml, per filter compare_steps_<filter>.csv
    /// and compare_landmarks_<filter>.csv (run 0's map), and <name>-compare.rrd here.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    report: ReportArgs,
    #[command(flatten)]
    viewer: ViewerArgs,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ExportFormat {
    /// RobotN_Odometry.dat, RobotN_Measurement.dat, RobotN_Groundtruth.dat, Landmark_Groundtruth.dat, Barcodes.dat
    Utias,
    /// world.dat and sensor_data.dat (odometry increments; no trajectory truth)
    Freiburg,
}

#[derive(Args)]
struct ExportArgs {
    #[command(flatten)]
    select: ScenarioSelect,
    #[arg(long, value_enum)]
    format: ExportFormat,
    /// Folder to write into.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// `--report`, shared by the commands whose folder `ekfslam report` reads (run, mc, compare).
#[derive(Args)]
struct ReportArgs {
    /// Also write the static report (report.html and figures) into the --out folder, as `ekfslam report DIR` does.
    #[arg(long = "report", requires = "out")]
    write: bool,
}

impl ReportArgs {
    /// Writes the report of `out` when asked.
    fn write_into(&self, out: Option<&std::path::Path>) -> anyhow::Result<()> {
        match out {
            Some(dir) if self.write => write_report(dir),
            _ => Ok(()),
        }
    }
}

#[derive(Args)]
struct ViewerArgs {
    /// Start a Rerun viewer and stream to it live (needs `rerun` on PATH: `pip install rerun-sdk==0.36.3`).
    #[arg(long, conflicts_with_all = ["connect", "save", "no_record"])]
    spawn: bool,
    /// Stream to a running Rerun viewer: `--connect` for the local one (rerun+http://127.0.0.1:9876/proxy), or
    /// `--connect=URL`. Fails at once when no viewer listens there.
    #[arg(long, value_name = "URL", num_args = 0..=1, require_equals = true, default_missing_value = "", conflicts_with_all = ["save", "no_record"])]
    connect: Option<String>,
    /// Write the recording to this .rrd file (default: <name>.rrd for run, <name>-mc.rrd for mc, beside the
    /// results).
    #[arg(long, value_name = "FILE.rrd", conflicts_with = "no_record")]
    save: Option<PathBuf>,
    /// Do not record.
    #[arg(long)]
    no_record: bool,
}

impl ViewerArgs {
    /// Where the results go: `out`, this recording, progress on stderr when it is a terminal.
    fn outputs(&self, out: Option<PathBuf>) -> Outputs {
        Outputs {
            out,
            sink: self.sink(),
            no_record: self.no_record,
            progress: true,
        }
    }

    fn sink(&self) -> Option<Sink> {
        if self.spawn {
            Some(Sink::Spawn)
        } else if let Some(url) = &self.connect {
            Some(Sink::Connect((!url.is_empty()).then(|| url.clone())))
        } else {
            self.save.clone().map(Sink::Save)
        }
    }
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    select: ScenarioSelect,
    /// Write results into this folder: summary.json, steps.csv, landmarks.csv, estimate.tum and truth.tum (TUM
    /// trajectories for evo), scenario.toml, timing.json and <name>.rrd.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    report: ReportArgs,
    #[command(flatten)]
    viewer: ViewerArgs,
}

/// On SIGINT or SIGTERM, removes the partial files being written (`*.partial`: results and recordings are
/// written under temporary names) and exits with the conventional status 128 + signal (130, 143).
#[cfg(unix)]
fn exit_cleanly_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return; // the default action (terminate) stays; partial files are then left, named as such
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let removed = ekfslam_harness::output::remove_partial_files();
            let name = if signal == SIGINT {
                "SIGINT"
            } else {
                "SIGTERM"
            };
            eprintln!(
                "\ninterrupted ({name}): nothing more is written; removed {} partial file(s)",
                removed.len()
            );
            std::process::exit(128 + signal);
        }
    });
}

fn main() -> ExitCode {
    #[cfg(unix)]
    exit_cleanly_on_signals();
    let cli = Cli::parse();
    match cli.command {
        Command::Validate { files } => validate(&files),
        Command::List => {
            for (name, text) in ekfslam_scenario::builtins::SCENARIOS {
                let description = ekfslam_scenario::scenario_source(std::path::Path::new(name))
                    .ok()
                    .and_then(|src| ekfslam_scenario::load(&src, &[]).ok())
                    .map(|s| s.description)
                    .unwrap_or_else(|| text.lines().next().unwrap_or("").to_string());
                outln!("{name:<14} {description}");
            }
            ExitCode::SUCCESS
        }
        Command::Run(args) => report(run(args)),
        Command::Mc(args) => match mc(args) {
            Ok(code) => code,
            Err(e) => report(Err(e)),
        },
        Command::Merge(args) => match merge(args) {
            Ok(code) => code,
            Err(e) => report(Err(e)),
        },
        Command::Sweep(args) => report(run_sweep(args)),
        Command::Compare(args) => report(compare(args)),
        Command::Export(args) => report(export(args)),
        Command::Report { dir } => report(write_report(&dir)),
        Command::Calibrate(args) => report(calibrate(args)),
    }
}

fn calibrate(args: CalibrateArgs) -> anyhow::Result<()> {
    let sel = &args.select;
    let (c, files) = calibrate::run(&sel.config()?, args.out.as_deref())?;
    outln!(
        "calibration of {} ({}) against its ground truth:",
        c.scenario,
        c.source
    );
    outln!("{}", calibrate::format_report(&c).trim_end());
    outln!(
        "\n# fitted by `ekfslam calibrate {}`",
        sel.scenario.display()
    );
    outln!("{}", calibrate::scenario_sections(&c).trim_end());
    print_outputs(&files, None);
    Ok(())
}

fn mc(args: McArgs) -> anyhow::Result<ExitCode> {
    let cfg = args.select.config()?;
    let study = args.study.study();
    let outputs = args.viewer.outputs(args.out);
    let filter = configured(&cfg);
    if let Some(shard) = args.shard {
        let o = mc::shard::run_shard(&cfg, &filter, &study, shard, &outputs)?;
        outln!(
            "shard {} of {} runs: runs {}..{} ({:.2} runs/s on {} threads); combine the shards with `ekfslam merge`",
            o.shard,
            study.runs,
            o.runs.start,
            o.runs.end,
            o.timing.runs_per_second,
            o.timing.threads
        );
        print_outputs(&o.files, None);
        return Ok(ExitCode::SUCCESS);
    }
    let outcome = mc::run(&cfg, &filter, &study, &outputs)?;
    finish_study(&outcome, args.check, &args.report, outputs.out.as_deref())
}

fn run_sweep(args: SweepArgs) -> anyhow::Result<()> {
    let req = sweep::SweepRequest {
        overrides: args.select.overrides(),
        scenario: args.select.scenario,
        study: args.study.study(),
        params: args.params,
        out: args.out,
        point: args.point,
        collect: args.collect,
        progress: true,
    };
    let outcome = sweep::run(&req)?;
    if let Some(summary) = &outcome.summary {
        outln!("{}", sweep::format_table(summary));
    }
    print_outputs(&outcome.files, None);
    Ok(())
}

fn merge(args: MergeArgs) -> anyhow::Result<ExitCode> {
    let req = mc::shard::MergeRequest {
        dirs: args.dirs,
        out: args.out,
        sink: args.viewer.sink(),
        no_record: args.viewer.no_record,
    };
    let outcome = mc::shard::merge(&req)?;
    finish_study(&outcome, args.check, &args.report, Some(&req.out))
}

/// Prints a study's summary and files, writes its report when asked; exit code 1 for `--check` and a verdict
/// other than consistent.
fn finish_study(
    outcome: &mc::McOutcome,
    check: bool,
    report: &ReportArgs,
    out: Option<&std::path::Path>,
) -> anyhow::Result<ExitCode> {
    outln!("{}", mc::format_summary(&outcome.summary, &outcome.timing));
    print_outputs(&outcome.files, outcome.rrd.as_deref());
    report.write_into(out)?;
    let consistent = outcome.summary.verdict == mc::Verdict::Consistent;
    Ok(if check && !consistent {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn compare(args: CompareArgs) -> anyhow::Result<()> {
    let builtins = compare::parse_filters(&args.filters)?;
    let cfg = args.select.config()?;
    let filters: Vec<&dyn FilterFactory> =
        builtins.iter().map(|b| b as &dyn FilterFactory).collect();
    let study = compare::CompareStudy {
        runs: args.runs,
        threads: args.threads,
    };
    let outputs = args.viewer.outputs(args.out);
    let outcome = compare::run(&cfg, &filters, &study, &outputs)?;
    outln!(
        "{}",
        compare::format_summary(&outcome.summary, &outcome.timing)
    );
    print_outputs(&outcome.files, outcome.rrd.as_deref());
    args.report.write_into(outputs.out.as_deref())
}

fn export(args: ExportArgs) -> anyhow::Result<()> {
    let format = match args.format {
        ExportFormat::Utias => export::Format::Utias,
        ExportFormat::Freiburg => export::Format::Freiburg,
    };
    let o = export::export(&args.select.config()?, format, &args.out)?;
    outln!("exported {} steps, {} sightings", o.steps, o.sightings);
    if o.skipped_without_id > 0 {
        outln!(
            "left out {} detections without an id (clutter or anonymous): the format cannot carry them",
            o.skipped_without_id
        );
    }
    for f in &o.files {
        outln!("wrote {}", f.display());
    }
    Ok(())
}

fn write_report(dir: &std::path::Path) -> anyhow::Result<()> {
    let files = ekfslam_report::write_report(dir)?;
    outln!("wrote {}", files.html.display());
    outln!(
        "wrote {} figures in {}",
        files.figures.len(),
        dir.join(ekfslam_report::FIGURE_DIR).display()
    );
    Ok(())
}

fn report(r: anyhow::Result<()>) -> ExitCode {
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_message(e.as_ref()));
            ExitCode::from(2)
        }
    }
}

fn validate(files: &[PathBuf]) -> ExitCode {
    let mut failed = false;
    for (path, result) in validate::validate(files) {
        match result {
            Ok(()) => outln!("ok: {}", path.display()),
            Err(e) => {
                failed = true;
                eprintln!("error: {e}");
            }
        }
    }
    if failed {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    }
}

fn run(args: RunArgs) -> anyhow::Result<()> {
    let cfg = args.select.config()?;
    let outputs = args.viewer.outputs(args.out);
    let outcome = run::run(&cfg, &configured(&cfg), &outputs)?;
    outln!("{}", run::format_summary(&outcome.summary, &outcome.timing));
    if !outcome.summary.totals.landmark_report.is_empty() {
        outln!("per landmark:\n{}", run::format_landmarks(&outcome.summary));
    }
    print_outputs(&outcome.files, outcome.rrd.as_deref());
    for note in &outcome.notes {
        outln!("note: {note}");
    }
    // The results are complete and printed; a recording that failed at the end is the one error left.
    if let Some(e) = outcome.recording_error {
        return Err(anyhow::anyhow!("the recording failed: {e}"));
    }
    args.report.write_into(outputs.out.as_deref())
}

fn print_outputs(files: &[PathBuf], rrd: Option<&std::path::Path>) {
    for f in files {
        outln!("wrote {}", f.display());
    }
    if let Some(rrd) = rrd {
        let r = rrd.display();
        outln!("wrote {r} — open it with `rerun {r}` (viewer: `pip install rerun-sdk==0.36.3`)");
    }
}
