//! Reading and parsing a scenario, with every problem located: serde errors carry a byte span of the file; rule
//! violations (see [`crate::validate`]) name a key path, found in the file's spanned TOML document to give
//! `file:line:column`, or attributed to the `--set` / flag that wrote it.

use std::path::{Path, PathBuf};

use crate::error::{Problem, ScenarioError};
use crate::keys::{KeySpans, line_col, lookup_value};
use crate::overrides::{Override, apply_override};
use crate::schema::Scenario;
use crate::validate::Violation;

/// Where a scenario's text came from, for messages.
#[derive(Clone, Debug)]
pub struct ScenarioText {
    /// The name shown in messages (the path as given).
    pub name: String,
    /// What relative data-set paths in the scenario are resolved against.
    pub base: Base,
    pub text: String,
}

/// The largest scenario file read (1 MiB): scenarios are a few kilobytes, and a bound keeps `validate /dev/zero`
/// (or a data file passed by mistake) from reading without end.
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

impl ScenarioText {
    /// Reads a scenario file of at most [`MAX_SCENARIO_BYTES`].
    pub fn read(path: &Path) -> Result<Self, ScenarioError> {
        let name = path.display().to_string();
        let text = ekfslam_datasets::read_bounded_text(path, MAX_SCENARIO_BYTES).map_err(|e| {
            ScenarioError::one(name.clone(), format!("cannot read the scenario file: {e}"))
        })?;
        let base = Base::Dir(path.parent().map(Path::to_path_buf).unwrap_or_default());
        Ok(Self { name, base, text })
    }
}

/// Parses, applies the overrides and validates. Every problem names the file, line:column (or the `--set`) and key.
pub fn load(source: &ScenarioText, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
    // Phase 1: the file alone, so that its own errors point into its own text.
    let parsed: Scenario =
        toml::from_str(&source.text).map_err(|e| serde_problem(&e, &source.name, &source.text))?;
    let mut scenario = parsed;
    if !overrides.is_empty() {
        let mut table: toml::Table = toml::from_str(&source.text)
            .map_err(|e| serde_problem(&e, &source.name, &source.text))?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        // Phase 2: the overridden document; any error here comes from an override.
        scenario = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| {
                ScenarioError::one(
                    overrides
                        .iter()
                        .map(Override::label)
                        .collect::<Vec<_>>()
                        .join(" "),
                    e.message().to_string(),
                )
            })?;
    }
    let problems = scenario.validate();
    if problems.is_empty() {
        resolve_paths(&mut scenario, &source.base);
        return Ok(scenario);
    }
    let spans = KeySpans::new(&source.text);
    let problems = problems
        .into_iter()
        .map(
            |Violation {
                 key,
                 message,
                 show_value,
             }| {
                let value = show_value.then(|| lookup_value(&scenario, &key)).flatten();
                let location = match overrides.iter().rev().find(|o| o.covers(&key)) {
                    Some(o) => o.label(),
                    None => match spans.find(&key) {
                        Some(span) => {
                            format!("{}:{}", source.name, line_col(&source.text, span.start))
                        }
                        None => format!("{} (not set in the file)", source.name),
                    },
                };
                Problem {
                    key,
                    value,
                    location,
                    message,
                }
            },
        )
        .collect();
    Err(ScenarioError { problems })
}

fn serde_problem(e: &toml::de::Error, name: &str, text: &str) -> ScenarioError {
    let location = match e.span() {
        Some(span) => format!("{name}:{}", line_col(text, span.start)),
        None => name.to_string(),
    };
    ScenarioError::one(location, e.message().trim().to_string())
}

/// What relative data-set paths of a scenario are relative to.
#[derive(Clone, Debug, PartialEq)]
pub enum Base {
    /// The scenario file's folder.
    Dir(PathBuf),
    /// A built-in scenario: its data is embedded in the binary (see [`crate::builtins`]).
    Builtin,
}

/// Makes data-set paths absolute against the scenario's folder (or marks them as embedded data of a built-in), so
/// the resolved scenario runs from anywhere.
fn resolve_paths(scenario: &mut Scenario, base: &Base) {
    if let Some(d) = &mut scenario.dataset {
        for p in [&mut d.world, &mut d.sensor_data, &mut d.dir]
            .into_iter()
            .flatten()
        {
            if crate::builtins::is_embedded(p) || !p.is_relative() {
                continue;
            }
            *p = match base {
                Base::Dir(dir) => {
                    let joined = dir.join(&*p);
                    std::path::absolute(&joined).unwrap_or(joined)
                }
                Base::Builtin => crate::builtins::embedded_path(p),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_device_or_an_oversized_file_is_refused_with_its_name_and_the_limit() {
        let err = ScenarioText::read(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("/dev/zero") && err.contains("not a regular file"),
            "{err}"
        );
        let dir = tempfile::tempdir().unwrap();
        let big = dir.path().join("big.toml");
        std::fs::write(&big, vec![b'#'; MAX_SCENARIO_BYTES as usize + 1]).unwrap();
        let err = ScenarioText::read(&big).unwrap_err().to_string();
        assert!(
            err.contains("big.toml") && err.contains(&MAX_SCENARIO_BYTES.to_string()),
            "{err}"
        );
        std::fs::write(&big, "name = \"x\"\n").unwrap();
        assert!(ScenarioText::read(&big).is_ok());
    }
}
