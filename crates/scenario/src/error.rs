//! Problems of a scenario, each located (`file:line:column`, or the `--set` at fault) and named by its key path.

use std::fmt;

/// One problem found in a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Key path, e.g. `sensor.fov_deg` or `world.obstacles[0].radius` (empty when the whole document is concerned).
    pub key: String,
    /// The offending value as written, when known.
    pub value: Option<String>,
    /// `file:line:column`, or `--set KEY=VALUE`, or the file alone for defaults.
    pub location: String,
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.key, &self.value) {
            (k, Some(v)) if !k.is_empty() => {
                write!(f, "{k} = {v} at {}: {}", self.location, self.message)
            }
            (k, None) if !k.is_empty() => write!(f, "{k} at {}: {}", self.location, self.message),
            _ => write!(f, "{}: {}", self.location, self.message),
        }
    }
}

/// All problems of a scenario, one per line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ScenarioError {
    pub problems: Vec<Problem>,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, p) in self.problems.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{p}")?;
        }
        Ok(())
    }
}

impl ScenarioError {
    pub(crate) fn one(location: String, message: String) -> Self {
        Self {
            problems: vec![Problem {
                key: String::new(),
                value: None,
                location,
                message,
            }],
        }
    }
}
