//! `ekfslam-fuzz [TARGET|all] [--inputs N] [--seed S]`: a long fuzzing campaign (see the crate docs and the README).
//! Exits 1 if any input panicked or was slow; crashing inputs are written to `fuzz-crashes/`.

use std::process::ExitCode;

use ekfslam_fuzz::{Report, Target, fuzz};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str, default: u64| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .map_or(Ok(default), |v| {
                v.parse::<u64>().map_err(|e| format!("{flag} {v}: {e}"))
            })
    };
    let (inputs, seed) = match (value("--inputs", 1_000_000), value("--seed", 1)) {
        (Ok(n), Ok(s)) => (n, s),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let which = args
        .first()
        .filter(|a| !a.starts_with("--"))
        .map_or("all", String::as_str);
    let targets: Vec<Target> = match (which, Target::parse(which)) {
        ("all", _) => Target::ALL.to_vec(),
        (_, Some(t)) => vec![t],
        _ => {
            eprintln!("error: unknown target `{which}`: scenario, set, utias, freiburg or all");
            return ExitCode::from(2);
        }
    };
    let mut failed = false;
    for target in targets {
        let line = |r: &Report| {
            format!(
                "{:<9} {:>9} inputs  {:>6.0} s  {:>5} classes  {:>6} accepted  {} crashes  {} slow",
                target.name(),
                r.inputs,
                r.elapsed.as_secs_f64(),
                r.classes,
                r.accepted,
                r.crashes.len(),
                r.slow.len()
            )
        };
        let r = fuzz(target, inputs, seed, &mut |r| eprintln!("{}", line(r)));
        println!("{}", line(&r));
        for (i, (message, input)) in r.crashes.iter().enumerate() {
            let path = format!("fuzz-crashes/{}-{i}.txt", target.name());
            let _ = std::fs::create_dir_all("fuzz-crashes");
            let _ = std::fs::write(&path, input);
            println!("  crash: {message} (input in {path})");
        }
        for (took, input) in &r.slow {
            println!(
                "  slow: {:.1} s: {:?}",
                took.as_secs_f64(),
                input.chars().take(200).collect::<String>()
            );
        }
        failed |= !r.crashes.is_empty() || !r.slow.is_empty();
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
