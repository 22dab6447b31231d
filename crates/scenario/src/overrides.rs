//! `--set key.path=value` overrides, and the flags (`--seed`, `--steps`) that set a top-level key. An override is
//! applied to the parsed TOML document before serde sees it, so it is checked exactly like the file.

use crate::error::ScenarioError;
use crate::keys::{key_parts, key_path};

/// The most parts a `--set` key may have. The deepest key of the schema has five
/// (`world.obstacles[0].center.0`); a bound keeps a key of thousands of parts from nesting as many tables, whose
/// recursive conversion would overflow the stack.
pub const MAX_KEY_PARTS: usize = 16;

/// A `--set key.path=value` override (or a command-line flag such as `--seed` that sets a top-level key).
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub key: String,
    pub value: String,
    /// Given as `--KEY VALUE` rather than `--set`: messages name it that way.
    pub flag: bool,
}

impl std::str::FromStr for Override {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (key, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected KEY=VALUE, e.g. sensor.fov_deg=90"))?;
        let key = key.trim();
        if value.contains(['\n', '\r']) {
            return Err(format!(
                "`{}`: the value spans lines; give one value per --set (`--set a=1 --set b=2`)",
                s.escape_debug()
            ));
        }
        let parts = key_parts(key).len();
        if parts > MAX_KEY_PARTS {
            return Err(format!(
                "the key has {parts} parts; at most {MAX_KEY_PARTS} (the deepest scenario key has 5)"
            ));
        }
        if key.is_empty() || key.split('.').any(str::is_empty) || key_parts(key).is_empty() {
            return Err(format!(
                "`{s}`: the key must be a dotted path such as sensor.fov_deg"
            ));
        }
        Ok(Self::set(key, value.trim()))
    }
}

impl Override {
    /// `--set key=value`.
    pub fn set(key: &str, value: &str) -> Self {
        Self {
            key: key.to_string(),
            value: value.to_string(),
            flag: false,
        }
    }

    /// `--key value`, for the flags that set a top-level key (`--seed`, `--steps`).
    pub fn flag(key: &str, value: &str) -> Self {
        Self {
            flag: true,
            ..Self::set(key, value)
        }
    }

    /// Whether a problem at `key` (one spelling, [`key_path`]) concerns a value this override wrote.
    pub fn covers(&self, key: &str) -> bool {
        let own = key_path(key_parts(&self.key));
        key == own || key.starts_with(&format!("{own}.")) || key.starts_with(&format!("{own}["))
    }

    pub(crate) fn label(&self) -> String {
        if self.flag {
            format!("--{} {}", self.key, self.value)
        } else {
            format!("--set {}={}", self.key, self.value)
        }
    }
}

pub(crate) fn apply_override(table: &mut toml::Table, o: &Override) -> Result<(), ScenarioError> {
    let parts = key_parts(&o.key);
    // The same bounds as parsing (an `Override` can also be built directly).
    if parts.len() > MAX_KEY_PARTS || o.value.contains(['\n', '\r']) {
        return Err(ScenarioError::one(
            o.label().escape_debug().to_string(),
            format!("a key of at most {MAX_KEY_PARTS} parts and a value on one line are expected"),
        ));
    }
    // A value is read as TOML (number, bool, array, quoted string); anything else is taken as a bare string. It is
    // on one line (checked above), so the document `v = …` holds `v` alone: nothing after it can be dropped.
    let value = toml::from_str::<toml::Table>(&format!("v = {}", o.value))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(o.value.clone()));
    let mut cursor = table;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        // Tables are created on the way; an array element (`robot.initial_pose.2`) must exist.
        let slot: &mut toml::Value = if last {
            cursor.insert(part.to_string(), value.clone());
            return Ok(());
        } else {
            cursor
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        };
        match slot {
            toml::Value::Table(t) => cursor = t,
            toml::Value::Array(a) if i + 2 == parts.len() => {
                let index = parts[i + 1];
                let len = a.len();
                let element = index
                    .parse::<usize>()
                    .ok()
                    .and_then(|k| a.get_mut(k))
                    .ok_or_else(|| {
                        ScenarioError::one(
                            o.label(),
                            format!(
                                "`{}` has {len} elements; `{index}` is not one of 0..{len}",
                                key_path(parts[..=i].iter().copied())
                            ),
                        )
                    })?;
                *element = value;
                return Ok(());
            }
            _ => {
                return Err(ScenarioError::one(
                    o.label(),
                    format!(
                        "`{}` is not a table, so it has no key `{}`",
                        key_path(parts[..=i].iter().copied()),
                        parts[i + 1]
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    fn apply(text: &str, set: &str) -> Result<toml::Table, ScenarioError> {
        let mut t = table(text);
        apply_override(&mut t, &set.parse::<Override>().unwrap())?;
        Ok(t)
    }

    #[test]
    fn a_set_reads_toml_values_creates_tables_and_replaces_array_elements() {
        let t = apply("[sensor]\nfov_deg = 70.0\n", "sensor.fov_deg=90").unwrap();
        assert_eq!(t["sensor"]["fov_deg"].as_integer(), Some(90));
        let t = apply("", "filter.update=\"batch\"").unwrap();
        assert_eq!(t["filter"]["update"].as_str(), Some("batch"));
        let t = apply("", "filter.update=batch").unwrap();
        assert_eq!(t["filter"]["update"].as_str(), Some("batch"), "bare string");
        let t = apply("[robot]\nalphas = [1, 2, 3]\n", "robot.alphas.1=9").unwrap();
        assert_eq!(t["robot"]["alphas"][1].as_integer(), Some(9));
        let t = apply("[robot]\nalphas = [1, 2, 3]\n", "robot.alphas[2]=8").unwrap();
        assert_eq!(t["robot"]["alphas"][2].as_integer(), Some(8));
    }

    #[test]
    fn a_set_outside_an_array_or_below_a_value_is_an_error_naming_it() {
        let e = apply("[robot]\nalphas = [1, 2]\n", "robot.alphas.5=1").unwrap_err();
        assert_eq!(
            e.to_string(),
            "--set robot.alphas.5=1: `robot.alphas` has 2 elements; `5` is not one of 0..2"
        );
        let e = apply("seed = 3\n", "seed.x=1").unwrap_err();
        assert!(e.to_string().contains("`seed` is not a table"), "{e}");
    }

    #[test]
    fn malformed_sets_are_refused_and_keys_are_matched_in_one_spelling() {
        assert!("sensor.fov_deg".parse::<Override>().is_err());
        assert!("sensor..fov=1".parse::<Override>().is_err());
        assert!("=1".parse::<Override>().is_err());
        let o = Override::set("robot.initial_pose.2", "1");
        assert!(o.covers("robot.initial_pose[2]"));
        assert!(!o.covers("robot.initial_pose[1]"));
        let o = Override::set("world", "{}");
        assert!(o.covers("world.obstacles[0].radius"));
        assert!(!Override::set("sensor.fov", "1").covers("sensor.fov_deg"));
        assert_eq!(Override::flag("seed", "3").label(), "--seed 3");
    }

    /// Regression: a key of 20 000 dotted parts nested as many tables and overflowed the stack (abort, no message).
    #[test]
    fn a_key_of_thousands_of_parts_is_refused_with_the_limit() {
        let key = vec!["a"; 20_000].join(".");
        let e = format!("{key}=1").parse::<Override>().unwrap_err();
        assert!(e.contains("20000 parts; at most 16"), "{e}");
        let deepest = format!("{}=1", vec!["a"; MAX_KEY_PARTS].join("."));
        assert!(deepest.parse::<Override>().is_ok());
        // Built directly, it is refused when applied.
        let e = apply_override(&mut table(""), &Override::set(&key, "1")).unwrap_err();
        assert!(e.to_string().contains("at most 16 parts"), "{e}");
    }

    /// Regression: `--set 'sensor.max_range=3\nsensor.fov_deg=9999'` set max_range and silently dropped the rest.
    #[test]
    fn a_value_spanning_lines_is_refused_not_truncated() {
        let e = "sensor.max_range=3\nsensor.fov_deg=9999"
            .parse::<Override>()
            .unwrap_err();
        assert!(e.contains("the value spans lines"), "{e}");
        assert!("a=3\r\nb=4".parse::<Override>().is_err());
        let e = apply_override(&mut table(""), &Override::set("a", "3\nb = 4")).unwrap_err();
        assert!(e.to_string().contains("a value on one line"), "{e}");
    }
}
