//! Key paths in one spelling (`world.obstacles[2].radius`), the value at a key, and where a key is written in a
//! file.

use std::ops::Range;

use crate::schema::Scenario;

/// The parts of a key path: `world.obstacles[2].radius` (or `world.obstacles.2.radius`, as `--set` takes it) is
/// `["world", "obstacles", "2", "radius"]`.
pub fn key_parts(key: &str) -> Vec<&str> {
    key.split(['.', '[', ']'])
        .filter(|p| !p.is_empty())
        .collect()
}

/// The one spelling of a key path in messages: array indices in brackets, `world.obstacles[2].radius`.
pub fn key_path<'a>(parts: impl IntoIterator<Item = &'a str>) -> String {
    let mut out = String::new();
    for p in parts {
        if p.parse::<usize>().is_ok() {
            out.push_str(&format!("[{p}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(p);
        }
    }
    out
}

/// The value at a key path of the parsed scenario, rendered as TOML, for messages; `None` when the schema has no
/// such key.
pub fn lookup_value(scenario: &Scenario, key: &str) -> Option<String> {
    let mut value = toml::Value::try_from(scenario).ok()?;
    for part in key_parts(key) {
        value = match value {
            toml::Value::Table(mut t) => t.remove(part)?,
            toml::Value::Array(mut a) => {
                let i: usize = part.parse().ok()?;
                if i < a.len() {
                    a.swap_remove(i)
                } else {
                    return None;
                }
            }
            _ => return None,
        };
    }
    Some(value.to_string())
}

/// `line:column`, both 1-based, of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("{line}:{column}")
}

/// Byte spans of the key paths of a TOML text (array elements in brackets: `world.obstacles[2].radius`).
pub(crate) struct KeySpans {
    spans: Vec<(String, Range<usize>)>,
}

impl KeySpans {
    pub(crate) fn new(text: &str) -> Self {
        let mut spans = Vec::new();
        if let Ok(root) = toml::de::DeTable::parse(text) {
            Self::walk_table(root.get_ref(), "", &mut spans);
        }
        Self { spans }
    }

    fn walk_table(
        table: &toml::de::DeTable<'_>,
        prefix: &str,
        out: &mut Vec<(String, Range<usize>)>,
    ) {
        for (k, v) in table.iter() {
            let path = key_path([prefix, k.get_ref()]);
            Self::walk_value(v, &path, out);
        }
    }

    fn walk_value(
        value: &toml::Spanned<toml::de::DeValue<'_>>,
        path: &str,
        out: &mut Vec<(String, Range<usize>)>,
    ) {
        out.push((path.to_string(), value.span()));
        match value.get_ref() {
            toml::de::DeValue::Table(t) => Self::walk_table(t, path, out),
            toml::de::DeValue::Array(a) => {
                for (i, item) in a.iter().enumerate() {
                    Self::walk_value(item, &format!("{path}[{i}]"), out);
                }
            }
            _ => {}
        }
    }

    /// The span of `key`, or of its nearest written ancestor.
    pub(crate) fn find(&self, key: &str) -> Option<Range<usize>> {
        let mut key = key;
        loop {
            if let Some((_, span)) = self.spans.iter().find(|(k, _)| k == key) {
                return Some(span.clone());
            }
            key = &key[..key.rfind(['.', '['])?];
        }
    }
}
