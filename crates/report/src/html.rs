//! The report page: one HTML file with the figures inline as SVG, no script, no style sheet or image to fetch.

use std::fmt::Write;

use ekfslam_results::files;

use crate::keys::Scalar;
use crate::map::Landmark;
use crate::plot::Figure;
pub use crate::shown::{Shown, format_number};

/// The landmark section: a table, or a sentence saying where the landmarks are (or why there are none).
pub enum Landmarks<'a> {
    Table(&'a [Landmark], &'static str),
    Note(String),
}

/// Everything the page shows.
pub struct Page<'a> {
    pub title: String,
    pub description: Option<String>,
    pub kind: &'static str,
    /// Heading of the first section (`Verdict`, `Comparison`) and its HTML.
    pub verdict_title: &'static str,
    pub verdict: String,
    pub summary: Vec<(String, String)>,
    /// A sentence under the summary table (which steps average over fewer runs).
    pub summary_note: Option<String>,
    pub figures: &'a [Figure],
    pub figure_dir: &'a str,
    pub landmarks: Landmarks<'a>,
    pub timing: Vec<(String, String)>,
    pub notes: Vec<String>,
    pub dataset_notes: Vec<String>,
    pub scenario_text: &'a str,
    pub sources: Vec<String>,
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1000px;margin:1.5em auto;padding:0 1em;color:#222}\
h1{margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}\
.desc{color:#555;margin-top:0}table{border-collapse:collapse;margin:.5em 0}\
td,th{border:1px solid #ddd;padding:.25em .6em;text-align:right}th{background:#f4f4f4}\
td:first-child,th:first-child{text-align:left}figure{margin:1em 0}figcaption{color:#444;font-size:.92em}\
svg{max-width:100%;height:auto}.verdict{font-size:1.3em;font-weight:bold}.rule{color:#444;font-size:.92em}\
pre{background:#f6f6f6;padding:.8em;overflow-x:auto;font-size:.85em}code{font-size:.95em}\
.wide{overflow-x:auto}table.compare{font-size:.85em}table.compare td:first-child{white-space:nowrap}";

/// Escapes text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A plotters SVG document as an element of an HTML page: inline SVG needs no namespace declaration, and
/// dropping it keeps the page free of any URL.
fn inline_svg(svg: &str) -> String {
    svg.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1)
}

/// The rows of a key–value table, the unit after each value the file has.
pub fn scalar_rows<T>(t: &T, scalars: &[Scalar<T>]) -> Vec<(String, String)> {
    scalars
        .iter()
        .map(|s| {
            let text = match (s.value)(t).text() {
                Some(text) if !s.unit.is_empty() => format!("{text} {}", s.unit),
                Some(text) => text,
                None => "—".to_string(),
            };
            (s.label.to_string(), text)
        })
        .collect()
}

fn key_value_table(out: &mut String, rows: &[(String, String)]) {
    out.push_str("<table>\n");
    for (k, v) in rows {
        let _ = writeln!(out, "<tr><td>{}</td><td>{}</td></tr>", escape(k), escape(v));
    }
    out.push_str("</table>\n");
}

fn landmark_table(out: &mut String, landmarks: &[Landmark], from: &str) {
    let has_truth = landmarks.iter().any(|l| l.truth.is_some());
    let has_cov = landmarks.iter().any(|l| l.cov.is_some());
    let has_error = landmarks.iter().any(|l| l.error_m.is_some());
    let _ = writeln!(
        out,
        "<p>{} landmarks, from <code>{}</code>.</p>",
        landmarks.len(),
        escape(from)
    );
    out.push_str("<table>\n<tr><th>id</th><th>estimate x [m]</th><th>estimate y [m]</th>");
    if has_truth {
        out.push_str("<th>true x [m]</th><th>true y [m]</th>");
    }
    if has_error {
        out.push_str("<th>error [m]</th>");
    }
    if has_cov {
        out.push_str("<th>σx [m]</th><th>σy [m]</th>");
    }
    out.push_str("</tr>\n");
    let num = |x: Option<f64>| x.map_or_else(|| "—".to_string(), format_number);
    let mut sorted: Vec<&Landmark> = landmarks.iter().collect();
    sorted.sort_by_key(|l| l.id);
    for l in sorted {
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td>",
            l.id,
            num(l.estimate.map(|p| p[0])),
            num(l.estimate.map(|p| p[1]))
        );
        if has_truth {
            let _ = write!(
                out,
                "<td>{}</td><td>{}</td>",
                num(l.truth.map(|p| p[0])),
                num(l.truth.map(|p| p[1]))
            );
        }
        if has_error {
            let _ = write!(out, "<td>{}</td>", num(l.error_m));
        }
        if has_cov {
            let sd = |v: f64| (v >= 0.0).then(|| v.sqrt());
            let _ = write!(
                out,
                "<td>{}</td><td>{}</td>",
                num(l.cov.and_then(|c| sd(c[0]))),
                num(l.cov.and_then(|c| sd(c[2])))
            );
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");
}

impl Page<'_> {
    pub fn render(&self) -> String {
        let mut o = String::new();
        let _ = write!(
            o,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
            escape(&self.title)
        );
        let _ = writeln!(o, "<h1>{}</h1>", escape(&self.title));
        let _ = writeln!(o, "<p class=\"desc\">{}</p>", escape(self.kind));
        if let Some(d) = &self.description {
            let _ = writeln!(o, "<p class=\"desc\">{}</p>", escape(d));
        }
        let _ = writeln!(o, "<h2>{}</h2>", escape(self.verdict_title));
        o.push_str(&self.verdict);
        o.push_str("<h2>Summary</h2>\n");
        key_value_table(&mut o, &self.summary);
        if let Some(n) = &self.summary_note {
            let _ = writeln!(o, "<p class=\"note\">{}</p>", escape(n));
        }
        for f in self.figures {
            let _ = writeln!(
                o,
                "<h2>{}</h2>\n<figure id=\"{}\">",
                escape(&f.title),
                f.stem
            );
            o.push_str(&inline_svg(&f.svg));
            let _ = writeln!(
                o,
                "<figcaption>{} Also as <code>{dir}/{s}.svg</code> and <code>{dir}/{s}.png</code>.</figcaption>\n\
                 </figure>",
                escape(&f.caption),
                dir = escape(self.figure_dir),
                s = f.stem
            );
        }
        o.push_str("<h2>Landmarks</h2>\n");
        match &self.landmarks {
            Landmarks::Table(l, from) => landmark_table(&mut o, l, from),
            Landmarks::Note(note) => {
                let _ = writeln!(o, "<p>{}</p>", escape(note));
            }
        }
        o.push_str("<h2>Timing</h2>\n");
        if self.timing.is_empty() {
            o.push_str("<p>No timing file in the folder.</p>\n");
        } else {
            key_value_table(&mut o, &self.timing);
        }
        if !self.notes.is_empty() {
            o.push_str("<h2>Not shown, and why</h2>\n<ul>\n");
            for n in &self.notes {
                let _ = writeln!(o, "<li>{}</li>", escape(n));
            }
            o.push_str("</ul>\n");
        }
        if !self.dataset_notes.is_empty() {
            let _ = writeln!(
                o,
                "<details><summary>Data-set warnings ({})</summary>\n<ul>",
                self.dataset_notes.len()
            );
            for n in &self.dataset_notes {
                let _ = writeln!(o, "<li><code>{}</code></li>", escape(n));
            }
            o.push_str("</ul></details>\n");
        }
        let _ = writeln!(
            o,
            "<details><summary>{}</summary>\n<pre>{}</pre></details>",
            files::SCENARIO,
            escape(self.scenario_text)
        );
        let _ = writeln!(
            o,
            "<p class=\"rule\">Made by ekfslam-report {} from {}.</p>\n</body>\n</html>",
            env!("CARGO_PKG_VERSION"),
            self.sources
                .iter()
                .map(|s| format!("<code>{}</code>", escape(s)))
                .collect::<Vec<_>>()
                .join(", ")
        );
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_as_people_write_them() {
        assert_eq!(format_number(62.300000000000004), "62.3");
        assert_eq!(format_number(14.257948717948718), "14.26");
        assert_eq!(format_number(0.017707592378848388), "0.01771");
        assert_eq!(format_number(293.7852981199533), "293.8");
        assert_eq!(format_number(1064.0), "1064");
        assert_eq!(format_number(-2.5), "-2.5");
        assert_eq!(format_number(0.0), "0");
        assert_eq!(format_number(2.1e-5), "2.100e-5");
    }

    #[test]
    fn integers_keep_every_digit() {
        let seed: u64 = serde_json::from_str("3595544800446187243").unwrap();
        assert_eq!(
            Shown::Integer(Some(seed)).text().unwrap(),
            "3595544800446187243"
        );
        assert_eq!(Shown::Integer(None).cell(false), "—");
        assert_eq!(Shown::Number(Some(0.95)).cell(true), "95 %");
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(
            escape("a<b & \"c\" 'd'>"),
            "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;"
        );
    }
}
