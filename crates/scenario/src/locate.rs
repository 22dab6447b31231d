//! From what a user names (a built-in or a file) to a [`RunConfig`], once: read, parse, apply the overrides, validate
//! and lower.

use std::path::Path;

use crate::builtins;
use crate::config::RunConfig;
use crate::error::ScenarioError;
use crate::load::{Base, ScenarioText, load};
use crate::lower::{LowerError, lower};
use crate::overrides::Override;

/// A scenario that cannot become a [`RunConfig`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// Unreadable, unparsable or invalid: every problem located.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Valid, but naming something that does not exist (an embedded data file) or a noise no source supplies.
    #[error("{file}: {error}")]
    Lower { file: String, error: LowerError },
}

/// Reads a scenario: a bare name (no folder, no extension) is a built-in when there is one of that name, even if
/// a file or folder of that name is in the current folder (`./square` reads that file instead); anything else is
/// a file. A bare name that is neither gets the list of built-ins and the nearest name.
pub fn scenario_source(arg: &Path) -> Result<ScenarioText, ScenarioError> {
    let bare = arg
        .to_str()
        .filter(|s| !s.is_empty() && !s.contains(['/', '\\', '.']));
    if let Some(name) = bare {
        if let Some(text) = builtins::scenario(name) {
            return Ok(ScenarioText {
                name: format!("{name} (built-in)"),
                base: Base::Builtin,
                text: text.to_string(),
            });
        }
        if !arg.exists() {
            return Err(unknown_scenario(name));
        }
    }
    ScenarioText::read(arg)
}

/// The error for a bare name that is neither a built-in nor a file: the built-ins, and the nearest one when it is
/// a plausible typo (normalised Damerau–Levenshtein similarity ≥ 0.6).
fn unknown_scenario(name: &str) -> ScenarioError {
    let names: Vec<&str> = builtins::SCENARIOS.iter().map(|(n, _)| *n).collect();
    let nearest = names
        .iter()
        .map(|n| (strsim::normalized_damerau_levenshtein(name, n), *n))
        .filter(|(score, _)| *score >= 0.6)
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let hint = nearest.map_or(String::new(), |(_, n)| format!("did you mean `{n}`? "));
    ScenarioError::one(
        name.to_string(),
        format!(
            "no such built-in scenario or file: {hint}built-ins: {} (`ekfslam list`); a path such as `./{name}` or \
             `{name}.toml` names a file",
            names.join(", ")
        ),
    )
}

/// The overrides of the common flags: `--seed` and `--steps` (as the top-level keys they set), then the `--set`s,
/// in that order.
pub fn overrides(seed: Option<u64>, steps: Option<u64>, sets: &[Override]) -> Vec<Override> {
    let mut out = Vec::with_capacity(sets.len() + 2);
    if let Some(s) = seed {
        out.push(Override::flag("seed", &s.to_string()));
    }
    if let Some(n) = steps {
        out.push(Override::flag("steps", &n.to_string()));
    }
    out.extend_from_slice(sets);
    out
}

/// Reads, overrides, validates and lowers the scenario `arg` names: what every command starts from, done once.
pub fn load_config(arg: &Path, overrides: &[Override]) -> Result<RunConfig, ConfigError> {
    let source = scenario_source(arg)?;
    let scenario = load(&source, overrides)?;
    lower(&scenario, arg).map_err(|error| ConfigError::Lower {
        file: arg.display().to_string(),
        error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bare_builtin_name_wins_over_a_folder_of_that_name_and_a_path_reads_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let folder = dir.path().join("square");
        std::fs::create_dir(&folder).unwrap();
        // A bare name is the built-in whatever the current folder holds; a path is a file (here a folder: an error).
        assert_eq!(
            scenario_source(Path::new("square")).unwrap().base,
            Base::Builtin
        );
        assert!(scenario_source(&folder).is_err());
        let file = dir.path().join("mine.toml");
        std::fs::write(&file, "name = \"x\"").unwrap();
        assert!(matches!(scenario_source(&file).unwrap().base, Base::Dir(_)));
    }

    #[test]
    fn a_typo_gets_the_builtins_and_the_nearest_name() {
        let e = scenario_source(Path::new("sqare")).unwrap_err().to_string();
        assert!(e.contains("did you mean `square`?"), "{e}");
        assert!(e.contains("loop_closure") && e.contains("freiburg"), "{e}");
        let e = scenario_source(Path::new("zzzzzzzz"))
            .unwrap_err()
            .to_string();
        assert!(!e.contains("did you mean"), "{e}");
    }

    #[test]
    fn a_builtin_name_loads_the_embedded_scenario() {
        let s = scenario_source(Path::new("freiburg")).unwrap();
        assert_eq!(s.base, Base::Builtin);
        assert_eq!(s.name, "freiburg (built-in)");
        let cfg = load_config(Path::new("freiburg"), &overrides(None, Some(3), &[])).unwrap();
        let crate::SourceConfig::Freiburg(f) = &cfg.source else {
            panic!("a freiburg source")
        };
        assert!(
            matches!(&f.sensor_data, crate::DataFile::Embedded { name, .. }
            if name == "builtin:data/freiburg/sensor_data.dat")
        );
        assert!(scenario_source(Path::new("no_such_scenario")).is_err());
    }
}
