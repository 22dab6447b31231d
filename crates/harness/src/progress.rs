//! Progress bars on stderr, drawn only when it is a terminal (indicatif's own rule), hidden otherwise.

use indicatif::{ProgressBar, ProgressState, ProgressStyle};

/// A bar of `steps` steps of one run, with the rate and ETA.
pub fn steps(steps: u64, show: bool) -> ProgressBar {
    bar(
        steps,
        show,
        "{bar:40} step {pos}/{len}  {rate}  ETA {eta}",
        |s, w| {
            let _ = write!(w, "{:.0} steps/s", s.per_sec());
        },
    )
}

/// A bar of `runs` runs of a study, with the rate and ETA.
pub fn runs(runs: u64, show: bool) -> ProgressBar {
    bar(
        runs,
        show,
        "{bar:40} {pos}/{len} runs  {rate}  ETA {eta}",
        |s, w| {
            let _ = write!(w, "{:.1} runs/s", s.per_sec());
        },
    )
}

fn bar(
    len: u64,
    show: bool,
    template: &str,
    rate: fn(&ProgressState, &mut dyn std::fmt::Write),
) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    let style = ProgressStyle::with_template(template)
        .map(|s| s.with_key("rate", rate))
        .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}
