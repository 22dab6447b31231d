//! Where a command's results go: the output folder and the recording's sink, as asked, settled before the work
//! starts (so a refused target costs nothing), never over one of the command's inputs.

use std::path::{Path, PathBuf};

use ekfslam_recorder as rec;
use ekfslam_scenario::{DataFile, RunConfig, SourceConfig};

use crate::output::{OutputError, ResultFiles, check_target};

/// Where a command is asked to put its results.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    /// The output folder (`--out`); `None`: print only.
    pub out: Option<PathBuf>,
    /// The recording's sink as asked (`--spawn`, `--connect`, `--save`); `None`: the command's default.
    pub sink: Option<rec::Sink>,
    /// Do not record at all (`--no-record`).
    pub no_record: bool,
    /// Draw a progress bar on stderr when it is a terminal.
    pub progress: bool,
}

impl Outputs {
    /// [`prepare_outputs`] for these outputs, with the command's default recording file.
    pub fn prepare(
        &self,
        cfg: &RunConfig,
        default_file: Option<PathBuf>,
    ) -> Result<(Option<rec::Sink>, Option<ResultFiles>), OutputError> {
        prepare_outputs(
            cfg,
            self.sink.as_ref(),
            self.out.as_deref(),
            self.no_record,
            default_file,
        )
    }
}

/// The files a command reads, which it must never overwrite: the scenario file and its data files (a UTIAS
/// folder's files).
pub fn input_files(cfg: &RunConfig) -> Vec<PathBuf> {
    let mut files = vec![cfg.origin.clone()];
    match &cfg.source {
        SourceConfig::Freiburg(f) => {
            for d in std::iter::once(&f.sensor_data).chain(&f.world) {
                if let DataFile::Path(p) = d {
                    files.push(p.clone());
                }
            }
        }
        SourceConfig::Utias(u) => {
            if let Ok(entries) = std::fs::read_dir(&u.dir) {
                files.extend(entries.flatten().map(|e| e.path()));
            }
        }
        SourceConfig::Sim(_) => {}
    }
    files
}

/// Where a command's results go, settled before its work starts (so a refused target costs nothing): the
/// recording's sink ([`resolve_sink`]), refused when it would replace one of the command's inputs or a non-regular
/// file, and the output folder, created and locked, whose files never replace an input either.
pub fn prepare_outputs(
    cfg: &RunConfig,
    asked: Option<&rec::Sink>,
    out: Option<&Path>,
    no_record: bool,
    default_file: Option<PathBuf>,
) -> Result<(Option<rec::Sink>, Option<ResultFiles>), OutputError> {
    let sink = resolve_sink(asked, out, no_record, default_file);
    let inputs = input_files(cfg);
    if let Some(rec::Sink::Save(path)) = &sink {
        check_target(path, &inputs)?;
    }
    let files = match out {
        Some(dir) => Some(ResultFiles::create(dir)?.protecting(inputs)),
        None => None,
    };
    Ok((sink, files))
}

/// Where a recording goes: the sink asked for; else `default_file` inside `--out` (or as it is without `--out`,
/// when there is one); nothing with `--no-record`.
pub fn resolve_sink(
    asked: Option<&rec::Sink>,
    out: Option<&Path>,
    no_record: bool,
    default_file: Option<PathBuf>,
) -> Option<rec::Sink> {
    match (asked, out, default_file) {
        _ if no_record => None,
        (Some(sink), _, _) => Some(sink.clone()),
        (None, Some(dir), Some(f)) => Some(rec::Sink::Save(dir.join(f))),
        (None, None, Some(f)) => Some(rec::Sink::Save(f)),
        (None, _, None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sink_is_the_one_asked_for_else_a_file_beside_the_results_else_none() {
        let f = || Some(PathBuf::from("x.rrd"));
        let out = Path::new("out");
        let spawn = rec::Sink::Spawn;
        assert_eq!(
            resolve_sink(Some(&spawn), Some(out), false, f()),
            Some(rec::Sink::Spawn)
        );
        assert_eq!(
            resolve_sink(None, Some(out), false, f()),
            Some(rec::Sink::Save(PathBuf::from("out/x.rrd")))
        );
        assert_eq!(
            resolve_sink(None, None, false, f()),
            Some(rec::Sink::Save(PathBuf::from("x.rrd")))
        );
        assert_eq!(resolve_sink(None, Some(out), false, None), None);
        assert_eq!(
            resolve_sink(Some(&spawn), Some(out), true, f()),
            None,
            "--no-record wins"
        );
    }
}
