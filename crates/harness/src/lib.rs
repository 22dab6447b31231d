//! The ekfslam harness: one run of a filter on a source. Sources (the simulator, or a recorded data set), the
//! filter seam ([`filter::FilterFactory`]), the runner that joins them step by step, metrics against the truth,
//! result files and the Rerun recording; the commands of one run (`run`, `validate`, `export`, `calibrate`). It
//! holds no filter math, and it starts from a lowered [`ekfslam_scenario::RunConfig`], never from a file.
//!
//! - [`source`]: [`source::Source`], the simulator's and the data sets'.
//! - [`filter`]: [`filter::FilterFactory`] and the built-in variants' [`filter::Builtin`].
//! - [`runner`]: the step loop; [`metrics`], [`landmarks`], [`tum`]: what is measured and written per run.
//! - [`output`], [`destination`], [`progress`]: writing result files safely, where they go, progress bars.
//! - [`run`], [`validate`], [`export`], [`calibrate`]: the commands.

pub mod calibrate;
pub mod destination;
pub mod export;
pub mod filter;
pub mod landmarks;
pub mod metrics;
pub mod output;
pub mod progress;
pub mod run;
pub mod runner;
pub mod source;
pub mod tum;
pub mod validate;

pub use ekfslam_datasets as datasets;
pub use ekfslam_ekf as ekf;
pub use ekfslam_recorder as recorder;
pub use ekfslam_scenario as scenario;
pub use ekfslam_sim as sim;

/// The version written into result files.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// An error and its causes on one line, each cause once: an error whose message already holds its cause's text
/// (`filter failed: step 2 …`, with the filter's error as its source) would otherwise print it twice.
pub fn error_message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        cause = c.source();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: filter failures printed their cause twice ("filter failed: X: X").
    #[test]
    fn an_error_prints_each_cause_once() {
        let filter = ekfslam_ekf::FilterError::NotPositiveDefinite {
            step: 2,
            landmark: Some(2),
        };
        let text = filter.to_string();
        let e = crate::run::RunCommandError::Run(crate::runner::RunError::Filter(filter));
        let m = error_message(&e);
        assert_eq!(m.matches(&text).count(), 1, "{m}");
        assert!(m.starts_with("filter failed: "), "{m}");
        // A cause the message does not hold is kept.
        let io = crate::output::OutputError {
            path: "x".into(),
            message: "m".into(),
        };
        assert_eq!(error_message(&io), "cannot write x: m");
    }
}
