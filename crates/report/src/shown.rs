//! How a value of a result file is shown in the report's tables and sentences.

/// A number for people: integers as integers, others to 4 significant digits (`62.3`, not `62.300000000000004`).
pub fn format_number(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        return format!("{x:.0}");
    }
    if x == 0.0 || !x.is_finite() {
        return x.to_string();
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    if x.abs() < 1e-3 {
        return format!("{x:.3e}");
    }
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A value of a result file as a table shows it; `None` is shown as "—".
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shown<'a> {
    /// Counts, steps and seeds, with every digit (a seed does not fit an f64).
    Integer(Option<u64>),
    Number(Option<f64>),
    Text(&'a str),
}

impl Shown<'_> {
    pub fn count(n: usize) -> Self {
        Self::Integer(Some(n as u64))
    }

    /// The text, or `None` for a value the file leaves out.
    pub fn text(self) -> Option<String> {
        match self {
            Self::Integer(n) => n.map(|n| n.to_string()),
            Self::Number(x) => x.map(format_number),
            Self::Text(s) => Some(s.to_string()),
        }
    }

    /// The text, a share in per cent to one decimal when `percent`.
    pub fn cell(self, percent: bool) -> String {
        match self {
            Self::Number(Some(x)) if percent => {
                format!("{} %", format_number((x * 1000.0).round() / 10.0))
            }
            other => other.text().unwrap_or_else(|| "—".to_string()),
        }
    }
}
