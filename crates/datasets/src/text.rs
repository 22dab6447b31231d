//! Line-oriented text: data lines with their numbers, split into a fixed number of fields.

/// One data line: its 1-based number and its text.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Record<'a> {
    pub line: usize,
    pub text: &'a str,
}

/// The data lines of `text`. Blank lines and comment lines (first non-blank character `#`) are
/// skipped, a leading byte-order mark is ignored, and `\r\n` line ends are accepted.
pub(crate) fn records(text: &str) -> impl Iterator<Item = Record<'_>> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines().enumerate().filter_map(|(index, line)| {
        let content = line.trim_start();
        (!content.is_empty() && !content.starts_with('#')).then_some(Record {
            line: index + 1,
            text: line,
        })
    })
}

/// Splits `text` at whitespace into exactly `N` fields; otherwise returns how many it has.
pub(crate) fn split<const N: usize>(text: &str) -> Result<[&str; N], usize> {
    let mut fields = [""; N];
    let mut tokens = text.split_whitespace();
    for (found, slot) in fields.iter_mut().enumerate() {
        *slot = tokens.next().ok_or(found)?;
    }
    match tokens.count() {
        0 => Ok(fields),
        extra => Err(N + extra),
    }
}

/// "1 field" / "3 fields", for error messages.
pub(crate) fn fields_found(count: usize) -> String {
    if count == 1 {
        "1 field".to_owned()
    } else {
        format!("{count} fields")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_skip_comments_and_blanks_and_keep_line_numbers() {
        let text = "\u{feff}# header\n\n  1 2\r\n   # indented comment\n\t\n3 4";
        let found: Vec<(usize, &str)> = records(text).map(|r| (r.line, r.text)).collect();
        assert_eq!(found, vec![(3, "  1 2"), (6, "3 4")]);
    }

    #[test]
    fn split_counts_fields() {
        assert_eq!(split::<3>(" a\tb  c "), Ok(["a", "b", "c"]));
        assert_eq!(split::<3>("a b"), Err(2));
        assert_eq!(split::<3>("a b c d e"), Err(5));
        assert_eq!(split::<2>(""), Err(0));
        assert_eq!(fields_found(1), "1 field");
        assert_eq!(fields_found(4), "4 fields");
    }
}
