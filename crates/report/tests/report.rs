//! Reports of the fixture folders in `tests/data` (see its README): what the figures contain, that the page needs
//! nothing from outside, and that bad input is an error naming the file.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ekfslam_report::{REPORT_HTML, ReportError, write_report};

/// SVG colours of the figures (plotters writes `#RRGGBB`).
const ESTIMATE: &str = "#1F77B4";
const TRUTH: &str = "#141414";
const BOUND: &str = "#D62728";
const MEDIAN: &str = "#08306B";

/// A copy of a fixture folder in a temporary directory, so that the tests never write into the source tree.
fn fixture(name: &str) -> (tempfile::TempDir, PathBuf) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    let tmp = tempfile::tempdir().unwrap();
    let dst = tmp.path().join(name);
    std::fs::create_dir(&dst).unwrap();
    for entry in std::fs::read_dir(&src).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dst.join(entry.file_name())).unwrap();
    }
    (tmp, dst)
}

const FIXTURES: [&str; 7] = [
    "run_square",
    "run_freiburg",
    "run_square_landmarks",
    "mc_square",
    "mc_square_spread",
    "compare_square",
    "compare_mrclam",
];

/// The report of each fixture folder, made once for all the tests that only read it (rendering is the slow part).
fn report_of(name: &str) -> &'static Path {
    static REPORTS: [OnceLock<PathBuf>; FIXTURES.len()] =
        [const { OnceLock::new() }; FIXTURES.len()];
    let i = FIXTURES
        .iter()
        .position(|n| *n == name)
        .expect("a fixture folder");
    REPORTS[i].get_or_init(|| {
        let (tmp, dir) = fixture(name);
        write_report(&dir).unwrap();
        // The folder lives as long as the test process.
        std::mem::forget(tmp);
        dir
    })
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn figure(dir: &Path, stem: &str) -> String {
    read(&dir.join("figures").join(format!("{stem}.svg")))
}

/// The SVG elements `<tag …>` whose attributes include every one of `attrs`.
fn elements<'a>(svg: &'a str, tag: &str, attrs: &[&str]) -> Vec<&'a str> {
    let open = format!("<{tag} ");
    svg.match_indices(&open)
        .map(|(i, _)| &svg[i..i + svg[i..].find('>').unwrap()])
        .filter(|e| attrs.iter().all(|a| e.contains(a)))
        .collect()
}

fn fill(c: &str) -> String {
    format!("fill=\"{c}\"")
}

fn stroke(c: &str) -> String {
    format!("stroke=\"{c}\"")
}

fn summary_ids(dir: &Path) -> Vec<u64> {
    let v: serde_json::Value = serde_json::from_str(&read(&dir.join("summary.json"))).unwrap();
    v["landmarks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["id"].as_u64().unwrap())
        .collect()
}

fn summary_landmarks(dir: &Path) -> usize {
    summary_ids(dir).len()
}

#[test]
fn the_map_has_one_marker_per_landmark_of_the_summary() {
    for (name, landmarks) in [
        ("run_square", 8),
        ("run_freiburg", 3),
        ("run_square_landmarks", 8),
    ] {
        let dir = report_of(name);
        let n = summary_landmarks(dir);
        assert_eq!(n, landmarks, "{name}: the fixture changed");
        let svg = figure(dir, "map");
        // One filled dot per estimated landmark, and one more in the legend.
        let dots = elements(&svg, "circle", &[&fill(ESTIMATE)]);
        assert_eq!(dots.len(), n + 1, "{name}: {n} landmarks in summary.json");
        // Each dot is labelled with its id (in the labels' grey, unlike the axes' ticks).
        let labels: Vec<&str> = svg
            .match_indices("fill=\"#3C3C3C\">\n")
            .map(|(i, m)| svg[i + m.len()..].lines().next().unwrap())
            .collect();
        let mut ids: Vec<String> = summary_ids(dir).iter().map(u64::to_string).collect();
        let mut labels: Vec<String> = labels.into_iter().map(str::to_string).collect();
        ids.sort();
        labels.sort();
        assert_eq!(labels, ids, "{name}");
    }
}

#[test]
fn without_landmarks_csv_the_map_has_no_truth_and_no_ellipses_and_says_which_file_would_carry_them()
{
    let dir = report_of("run_square");
    let svg = figure(dir, "map");
    assert!(elements(&svg, "line", &[&stroke(TRUTH)]).is_empty());
    assert!(elements(&svg, "polyline", &[&stroke(ESTIMATE)]).is_empty());
    let html = read(&dir.join(REPORT_HTML));
    assert!(html.contains("landmarks.csv (columns true_x, true_y) should carry them"));
    assert!(html.contains("landmarks.csv (columns cov_xx, cov_xy, cov_yy) should"));
}

#[test]
fn landmarks_csv_gives_a_cross_per_true_landmark_and_a_95_percent_ellipse_per_estimate() {
    let dir = report_of("run_square_landmarks");
    let svg = figure(dir, "map");
    let n = summary_landmarks(dir);
    // A cross is two lines; the legend has one cross too.
    assert_eq!(elements(&svg, "line", &[&stroke(TRUTH)]).len(), 2 * (n + 1));
    // An ellipse is a closed polyline in the estimate's colour; the legend's sample is a polyline too.
    assert_eq!(
        elements(&svg, "polyline", &[&stroke(ESTIMATE)]).len(),
        n + 1
    );
    let html = read(&dir.join(REPORT_HTML));
    assert!(html.contains("<th>true x [m]</th>") && html.contains("<th>σx [m]</th>"));
    assert!(!html.contains("should carry them"));
}

/// The `boundary` layout of the square fixture written as the explicit list it generates (ids 0–7 counter-clockwise
/// from the lower-left corner; each position is at the summary's `error_m` from its estimate).
const SQUARE_AS_LIST: &str = "[world.landmarks]\nlayout = \"list\"\npoints = [[-0.5, -0.5], [0.25, -0.5], [1.0, -0.5], \
    [1.0, 0.25], [1.0, 1.0], [0.25, 1.0], [-0.5, 1.0], [-0.5, 0.25]]\n";
const SQUARE_BOUNDARY: &str = "[world.landmarks]\nlayout = \"boundary\"\ncount = 8\ninset = 0.0\n";

#[test]
fn a_scenario_that_lists_its_landmarks_gives_their_truth() {
    let (_tmp, dir) = fixture("run_square");
    let path = dir.join("scenario.toml");
    let text = read(&path);
    assert!(text.contains(SQUARE_BOUNDARY));
    std::fs::write(&path, text.replace(SQUARE_BOUNDARY, SQUARE_AS_LIST)).unwrap();
    write_report(&dir).unwrap();
    let svg = figure(&dir, "map");
    assert_eq!(
        elements(&svg, "line", &[&stroke(TRUTH)]).len(),
        2 * (8 + 1),
        "a cross per landmark and the legend's"
    );
    let html = read(&dir.join(REPORT_HTML));
    assert!(html.contains("<th>true x [m]</th>"));
    assert!(html.contains(
        "<tr><td>4</td><td>1.013</td><td>0.9923</td><td>1</td><td>1</td><td>0.01516</td></tr>"
    ));
}

#[test]
fn run_consistency_figure_has_the_chi2_bounds_of_each_panel() {
    let dir = report_of("run_square");
    let svg = figure(dir, "consistency");
    // Four panels (pose, position, map, NIS), each with a lower and an upper bound line (a line may be split where
    // the statistic is missing), plus one legend sample per panel.
    let bounds = elements(&svg, "polyline", &[&stroke(BOUND)]);
    assert!(bounds.len() >= 4 * 3, "{} bound polylines", bounds.len());
    for title in [
        "pose NEES (3 dof)",
        "position NEES (2 dof)",
        "map NEES per dof",
        "NIS per dof",
    ] {
        assert!(svg.contains(title), "no panel {title}");
    }
}

#[test]
fn mc_consistency_figure_has_the_bold_mean_between_its_bounds_and_lists_the_missing_spread_columns()
{
    let dir = report_of("mc_square");
    let svg = figure(dir, "consistency");
    let means = elements(&svg, "polyline", &[&stroke(ESTIMATE), "stroke-width=\"3\""]);
    assert_eq!(means.len(), 4 + 4, "a mean per panel and its legend sample");
    assert!(elements(&svg, "polyline", &[&stroke(BOUND)]).len() >= 4 * 3);
    assert!(
        elements(&svg, "line", &[&stroke(MEDIAN)]).is_empty(),
        "no median in the files, none drawn"
    );
    let html = read(&dir.join(REPORT_HTML));
    assert!(html.contains("It would need the columns pose_median, pose_p05, pose_p95;"));
    // The verdict, its rule and the per-statistic table.
    assert!(html.contains("<p class=\"verdict\">"));
    assert!(html.contains("Rule: each run"));
    assert!(html.contains("<td>map_nees</td>"));
}

#[test]
fn mc_spread_columns_give_a_dashed_median_and_a_band_of_the_inner_90_percent() {
    let dir = report_of("mc_square_spread");
    let svg = figure(dir, "consistency");
    let dashes = elements(&svg, "polyline", &[&stroke(MEDIAN)]).len()
        + elements(&svg, "line", &[&stroke(MEDIAN)]).len();
    assert!(dashes > 4 * 5, "{dashes} dash segments of the median");
    let bands = elements(&svg, "polygon", &[&fill(ESTIMATE)]);
    assert!(bands.len() >= 4, "{} band polygons", bands.len());
    let html = read(&dir.join(REPORT_HTML));
    assert!(!html.contains("It would need the columns"));
}

#[test]
fn the_page_needs_nothing_from_outside() {
    for name in FIXTURES {
        let dir = report_of(name);
        let html = read(&dir.join(REPORT_HTML));
        let figures = std::fs::read_dir(dir.join("figures")).unwrap().count();
        let lower = html.to_lowercase();
        for bad in [
            "http:", "https:", "src=", "<link", "url(", "<script", "@import", "<img", "<a ",
        ] {
            assert!(!lower.contains(bad), "{name}: report.html contains `{bad}`");
        }
        // Every figure is inline.
        assert_eq!(html.matches("<svg ").count(), figures / 2, "{name}");
        assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    }
}

#[test]
fn every_figure_is_written_as_svg_and_png() {
    let (_tmp, dir) = fixture("run_square");
    let files = write_report(&dir).unwrap();
    let stems: Vec<String> = files
        .figures
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        stems,
        [
            "map.svg",
            "map.png",
            "trajectories.svg",
            "trajectories.png",
            "pose_error.svg",
            "pose_error.png",
            "consistency.svg",
            "consistency.png"
        ]
    );
    for f in &files.figures {
        let bytes = std::fs::read(f).unwrap();
        if f.extension().unwrap() == "png" {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", f.display());
            // Not blank: a white image compresses to almost nothing.
            assert!(
                bytes.len() > 5_000,
                "{}: {} bytes",
                f.display(),
                bytes.len()
            );
        } else {
            assert!(bytes.starts_with(b"<svg "), "{}", f.display());
        }
    }
}

#[test]
fn a_data_set_without_trajectory_truth_gets_no_error_or_pose_nees_panels() {
    let dir = report_of("run_freiburg");
    assert!(dir.join("figures/map.svg").exists());
    assert!(!dir.join("figures/pose_error.svg").exists());
    let svg = figure(dir, "consistency");
    assert!(!svg.contains("pose NEES") && svg.contains("map NEES per dof"));
    let html = read(&dir.join(REPORT_HTML));
    assert!(html.contains("No true trajectory in steps.csv"));
    assert!(html.contains("Data-set warnings (6)"));
}

#[test]
fn the_same_folder_gives_the_same_bytes() {
    for name in ["mc_square", "compare_square"] {
        let (_tmp, dir) = fixture(name);
        let bytes = |files: &ekfslam_report::ReportFiles| -> Vec<Vec<u8>> {
            files
                .figures
                .iter()
                .chain([&files.html])
                .map(|p| std::fs::read(p).unwrap())
                .collect()
        };
        let a = write_report(&dir).unwrap();
        let first = bytes(&a);
        let b = write_report(&dir).unwrap();
        assert_eq!(a, b, "{name}");
        assert!(first == bytes(&b), "{name}");
    }
}

/// Writes `text` into `file` of a copy of `fixture`, runs the report, and returns its error message. Checks that
/// nothing was written.
fn error_after(
    fixture_name: &str,
    file: &str,
    edit: impl FnOnce(String) -> Option<String>,
) -> (ReportError, String) {
    let (_tmp, dir) = fixture(fixture_name);
    let path = dir.join(file);
    match edit(std::fs::read_to_string(&path).unwrap_or_default()) {
        Some(text) => std::fs::write(&path, text).unwrap(),
        None => std::fs::remove_file(&path).unwrap(),
    }
    let err = write_report(&dir).unwrap_err();
    assert!(!dir.join(REPORT_HTML).exists(), "no page after an error");
    assert!(!dir.join("figures").exists(), "no figure after an error");
    let message = err.to_string();
    (err, message)
}

#[test]
fn a_missing_file_is_an_error_naming_it() {
    for (fixture_name, file) in [
        ("run_square", "steps.csv"),
        ("run_square", "scenario.toml"),
        ("mc_square", "mc_steps.csv"),
        ("mc_square", "scenario.toml"),
        ("compare_square", "compare_steps_oc.csv"),
        ("compare_square", "compare_landmarks_ideal.csv"),
        ("compare_square", "scenario.toml"),
        ("compare_mrclam", "compare_steps_fej.csv"),
    ] {
        let (err, msg) = error_after(fixture_name, file, |_| None);
        assert!(matches!(err, ReportError::Read { .. }), "{msg}");
        assert!(msg.contains(file) && msg.contains("cannot read"), "{msg}");
    }
    let (err, msg) = error_after("run_square", "summary.json", |_| None);
    assert!(matches!(err, ReportError::NotAResultFolder { .. }));
    assert!(
        msg.contains("summary.json")
            && msg.contains("mc_summary.json")
            && msg.contains("compare.json"),
        "{msg}"
    );
}

#[test]
fn a_malformed_file_is_an_error_naming_the_file_and_where() {
    let cut_in_half = |t: String| Some(t[..t.len() / 2].to_string());
    type Edit = Box<dyn FnOnce(String) -> Option<String>>;
    let cases: Vec<(&str, &str, Edit, &[&str])> = vec![
        (
            "run_square",
            "summary.json",
            Box::new(cut_in_half),
            &["summary.json", "not valid JSON"],
        ),
        (
            "mc_square",
            "mc_summary.json",
            Box::new(cut_in_half),
            &["mc_summary.json", "not valid JSON"],
        ),
        (
            "run_square",
            "summary.json",
            Box::new(|t: String| Some(t.replacen("\"x\": ", "\"x\": \"east\", \"was\": ", 1))),
            // A key of the flattened totals: named, and placed, all the same.
            &[
                "summary.json",
                "key `landmarks[0].x`",
                "invalid type: string \"east\", expected f64 at line 34",
            ],
        ),
        (
            "run_square",
            "steps.csv",
            Box::new(|t: String| {
                let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
                let est_x = lines[0].split(',').position(|c| c == "est_x").unwrap();
                let mut cells: Vec<&str> = lines[3].split(',').collect();
                cells[est_x] = "abc";
                lines[3] = cells.join(",");
                Some(lines.join("\n"))
            }),
            &[
                "steps.csv:4:",
                "column `est_x`",
                "expected a number, found `abc`",
            ],
        ),
        (
            "run_square",
            "steps.csv",
            Box::new(|t: String| Some(t.replacen("est_x", "estimate_x", 1))),
            &["steps.csv:2: record 1: missing field `est_x`"],
        ),
        (
            "run_square",
            "steps.csv",
            Box::new(|t: String| Some(t.lines().next().unwrap().to_string() + "\n")),
            &["steps.csv", "no rows"],
        ),
        (
            "mc_square",
            "mc_steps.csv",
            Box::new(|t: String| {
                let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
                lines[2].push_str(",1,2,3");
                Some(lines.join("\n"))
            }),
            &["mc_steps.csv", "not a valid CSV file"],
        ),
        (
            "run_square",
            "scenario.toml",
            Box::new(|t: String| Some(t.replacen("[world]", "[world", 1))),
            &["scenario.toml", "not valid TOML"],
        ),
        (
            "run_square",
            "scenario.toml",
            Box::new(|t: String| {
                Some(t.replacen("arena_min = [-0.5, -0.5]", "arena_min = [-0.5]", 1))
            }),
            &[
                "scenario.toml",
                "`world.arena_min`",
                "an array of two numbers",
            ],
        ),
        (
            "run_square",
            "scenario.toml",
            Box::new(|t: String| {
                Some(t.replace(
                    SQUARE_BOUNDARY,
                    &SQUARE_AS_LIST.replace("[0.25, -0.5]", "[0.25]"),
                ))
            }),
            &[
                "scenario.toml",
                "`world.landmarks.points[1]`",
                "an array of two numbers",
            ],
        ),
        (
            "run_square_landmarks",
            "landmarks.csv",
            Box::new(|t: String| Some(t.replacen("\n0,", "\n-1,", 1))),
            &[
                "landmarks.csv:2",
                "column `id`",
                "expected a non-negative integer, found `-1`",
            ],
        ),
        (
            "run_square",
            "timing.json",
            Box::new(|_| Some("[1, 2]".into())),
            &["timing.json", "expected struct TimingReport"],
        ),
        (
            "compare_square",
            "compare.json",
            Box::new(cut_in_half),
            &["compare.json", "not valid JSON"],
        ),
        (
            "compare_square",
            "compare.json",
            Box::new(|t: String| Some(t.replacen("\"filter\": \"fej\"", "\"filter\": 7", 1))),
            &[
                "compare.json",
                "key `rows[1].filter`",
                "invalid type: integer `7`, expected a string",
            ],
        ),
        (
            "compare_square",
            "compare.json",
            // A name from the file becomes part of a file name: no way out of the folder.
            Box::new(|t: String| {
                Some(t.replacen("\"filter\": \"fej\"", "\"filter\": \"../fej\"", 1))
            }),
            &["compare.json", "`rows[1].filter`", "a filter name"],
        ),
        (
            "compare_square",
            "compare.json",
            Box::new(|t: String| Some(t.replacen("\"filter\": \"fej\"", "\"filter\": \"ekf\"", 1))),
            &["compare.json", "`rows[1].filter`", "each filter once"],
        ),
        (
            "compare_square",
            "compare.json",
            Box::new(|t: String| {
                Some(t.replacen("\"pose_anees\": ", "\"pose_anees\": \"big\", \"x\": ", 1))
            }),
            &["compare.json", "key `rows[0].pose_anees`", "expected f64"],
        ),
        (
            "compare_square",
            "compare_steps_fej.csv",
            Box::new(|t: String| Some(t.replacen("step,runs,", "step,run_count,", 1))),
            &["compare_steps_fej.csv:2: record 1: missing field `runs`"],
        ),
        (
            "compare_square",
            "compare_landmarks_oc.csv",
            Box::new(|t: String| Some(t.replacen("\n0,", "\nzero,", 1))),
            &["compare_landmarks_oc.csv:2", "column `id`"],
        ),
        (
            "compare_square",
            "compare_timing.json",
            Box::new(|t: String| {
                Some(t.replacen(
                    "\"seconds_per_step\": ",
                    "\"seconds_per_step\": \"fast\", \"x\": ",
                    1,
                ))
            }),
            &["compare_timing.json", "`filters[0].seconds_per_step`"],
        ),
    ];
    for (fixture_name, file, edit, needles) in cases {
        let (_, msg) = error_after(fixture_name, file, edit);
        for n in needles {
            assert!(msg.contains(n), "`{msg}` should contain `{n}`");
        }
    }
}

#[test]
fn the_ellipse_is_the_95_percent_contour_of_its_covariance() {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    let k = ekfslam_report::ellipse_scale_95();
    let chi2 = ChiSquared::new(2.0).unwrap().inverse_cdf(0.95).sqrt();
    assert!(
        (k - chi2).abs() <= 1e-9 * chi2,
        "k = {k}, √χ²₂(0.95) = {chi2}"
    );
    assert!((k - 2.4477).abs() < 1e-4);
    // Axis-aligned, tilted both ways, nearly degenerate, and large.
    for cov in [
        [4.0, 0.0, 1.0],
        [2.0, 0.9, 1.0],
        [1.0, -0.7, 3.0],
        [1e-6, 0.99e-6, 1e-6],
        [25.0, 10.0, 9.0],
    ] {
        let [a, b, c] = cov;
        let det = a * c - b * b;
        let pts = ekfslam_report::ellipse([3.0, -2.0], cov, k, 64).unwrap();
        assert_eq!(pts.len(), 65, "closed: the last point repeats the first");
        for (x, y) in pts {
            let (dx, dy) = (x - 3.0, y + 2.0);
            // (p − m)ᵀ Σ⁻¹ (p − m) with Σ⁻¹ = [[c, −b], [−b, a]] / det.
            let m = (c * dx * dx - 2.0 * b * dx * dy + a * dy * dy) / det;
            assert!(
                (m - k * k).abs() <= 1e-6 * k * k,
                "cov {cov:?}: Mahalanobis² {m}, want {}",
                k * k
            );
        }
    }
    assert!(
        ekfslam_report::ellipse([0.0, 0.0], [1.0, 2.0, 1.0], k, 8).is_none(),
        "indefinite"
    );
    assert!(
        ekfslam_report::ellipse([0.0, 0.0], [1.0, 0.0, 0.0], k, 8).is_none(),
        "singular"
    );
}

/// The filters of a comparison folder, in its order.
fn compared_filters(dir: &Path) -> Vec<String> {
    let v: serde_json::Value = serde_json::from_str(&read(&dir.join("compare.json"))).unwrap();
    v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["filter"].as_str().unwrap().to_string())
        .collect()
}

/// The report's filter colours, in order (its palette: Tableau 10 without red and grey).
const FILTER_COLORS: [&str; 8] = [
    "#1F77B4", "#FF7F0E", "#2CA02C", "#9467BD", "#8C564B", "#E377C2", "#BCBD22", "#17BECF",
];

#[test]
fn the_compare_nees_figure_has_one_series_per_filter_in_its_own_colour_and_the_bounds() {
    for (name, expected) in [("compare_square", 4), ("compare_mrclam", 2)] {
        let dir = report_of(name);
        let filters = compared_filters(dir);
        assert_eq!(filters.len(), expected, "{name}: the fixture changed");
        let svg = figure(dir, "pose_nees");
        for (i, c) in FILTER_COLORS.iter().enumerate() {
            let lines = elements(&svg, "polyline", &[&stroke(c), "stroke-width=\"2\""]).len();
            if i < filters.len() {
                // The series (one segment: the pose NEES has a value at every step once it has one) and its
                // legend sample.
                assert_eq!(lines, 2, "{name}: filter {} ({c})", filters[i]);
            } else {
                assert_eq!(lines, 0, "{name}: no series beyond the filters ({c})");
            }
        }
        // The lower and the upper bound, and the legend's sample.
        assert_eq!(
            elements(&svg, "polyline", &[&stroke(BOUND)]).len(),
            3,
            "{name}"
        );
        // The legend names every filter, above the chart (its text sits in the header strip, y < 32).
        for f in &filters {
            let label = format!(">\n{f}\n</text>");
            let at = svg
                .find(&label)
                .unwrap_or_else(|| panic!("{name}: no legend entry {f}"));
            let open = &svg[svg[..at].rfind("<text").unwrap()..at];
            let y: f64 = open
                .split("y=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap()
                .parse()
                .unwrap();
            assert!(
                y < 32.0,
                "{name}: legend entry {f} at y = {y}, inside the chart"
            );
        }
    }
    // The other statistics, on panels shared the same way.
    let svg = figure(report_of("compare_square"), "consistency");
    for title in ["position NEES (2 dof)", "map NEES per dof", "NIS per dof"] {
        assert!(svg.contains(title), "no panel {title}");
    }
    assert_eq!(elements(&svg, "polyline", &[&stroke(BOUND)]).len(), 3 * 3);
}

#[test]
fn the_compare_table_has_a_row_per_filter_with_the_files_numbers() {
    for name in ["compare_square", "compare_mrclam"] {
        let dir = report_of(name);
        let html = read(&dir.join(REPORT_HTML));
        let table = &html[html.find("<table class=\"compare\">").unwrap()..];
        let table = &table[..table.find("</table>").unwrap()];
        for header in [
            "pose ANEES",
            "median run",
            "inside bounds",
            "above for good from step",
            "position RMSE [m]",
            "landmark RMSE [m]",
            "µs per step",
        ] {
            assert!(
                table.contains(&format!("<th>{header}</th>")),
                "{name}: no column {header}"
            );
        }
        let rows: Vec<&str> = table.split("<tr><td>").skip(1).collect();
        let filters = compared_filters(dir);
        assert_eq!(rows.len(), filters.len(), "{name}");
        let summary: serde_json::Value =
            serde_json::from_str(&read(&dir.join("compare.json"))).unwrap();
        let timing: serde_json::Value =
            serde_json::from_str(&read(&dir.join("compare_timing.json"))).unwrap();
        for (i, (row, f)) in rows.iter().zip(&filters).enumerate() {
            assert!(
                row.contains(&format!("</span> {f}</td>")),
                "{name}: row {i} is {f}"
            );
            let cells: Vec<f64> = row
                .split("<td>")
                .filter_map(|c| c.split("</td>").next()?.trim_end_matches(" %").parse().ok())
                .collect();
            // Shown to 4 significant digits.
            let shown = |x: f64| cells.iter().any(|c| (c - x).abs() <= 1e-3 * x.abs());
            let json = &summary["rows"][i];
            assert_eq!(json["filter"], f.as_str());
            for key in ["pose_anees", "pose_anees_median_run", "position_rmse_m"] {
                let x = json[key].as_f64().unwrap();
                assert!(shown(x), "{name}: {f}: {key} = {x} not in {cells:?}");
            }
            // Per cent to one decimal.
            let share = 100.0 * json["pose_fraction_in_bounds"].as_f64().unwrap();
            assert!(
                cells.iter().any(|c| (c - share).abs() <= 0.05 + 1e-9),
                "{name}: {f}: inside {share} % not in {cells:?}"
            );
            let us = 1e6 * timing["filters"][i]["seconds_per_step"].as_f64().unwrap();
            assert!(shown(us), "{name}: {f}: {us} µs per step not in {cells:?}");
        }
    }
}

#[test]
fn a_compare_draws_each_filters_map_of_run_0_with_truth_and_ellipses() {
    for name in ["compare_square", "compare_mrclam"] {
        let dir = report_of(name);
        for f in compared_filters(dir) {
            let table = read(&dir.join(format!("compare_landmarks_{f}.csv")));
            let n = table.lines().count() - 1;
            assert!(n > 0, "{name}: {f} mapped landmarks");
            let svg = figure(dir, &format!("map_{f}"));
            // A dot per estimate, a cross (two lines) per true position, an ellipse per estimate; each with
            // its legend sample.
            assert_eq!(
                elements(&svg, "circle", &[&fill(ESTIMATE)]).len(),
                n + 1,
                "{name}: {f}"
            );
            assert_eq!(
                elements(&svg, "line", &[&stroke(TRUTH)]).len(),
                2 * (n + 1),
                "{name}: {f}"
            );
            assert_eq!(
                elements(&svg, "polyline", &[&stroke(ESTIMATE)]).len(),
                n + 1,
                "{name}: {f}"
            );
        }
    }
}

#[test]
fn a_filter_that_mapped_nothing_gets_an_empty_map_not_an_error() {
    let (_tmp, dir) = fixture("compare_square");
    // The harness's CSV writer writes nothing, not even a header, for no rows.
    std::fs::write(dir.join("compare_landmarks_fej.csv"), "").unwrap();
    write_report(&dir).unwrap();
    let svg = figure(&dir, "map_fej");
    assert!(elements(&svg, "circle", &[&fill(ESTIMATE)]).is_empty());
    assert!(read(&dir.join(REPORT_HTML)).contains("fej: 0 estimated landmarks"));
}

#[test]
fn a_run_that_mapped_nothing_gets_an_empty_map_not_an_error() {
    let (_tmp, dir) = fixture("run_square_landmarks");
    // What the run writes for a map without landmarks: no rows, and so no header either.
    std::fs::write(dir.join("landmarks.csv"), "").unwrap();
    write_report(&dir).unwrap();
    let svg = figure(&dir, "map");
    assert!(elements(&svg, "circle", &[&fill(ESTIMATE)]).is_empty());
    assert!(
        read(&dir.join(REPORT_HTML))
            .contains("<p>0 landmarks, from <code>landmarks.csv</code>.</p>")
    );
}

/// Sets the `runs` column of the last `n` rows of a steps file to `runs`.
fn fewer_runs_at_the_end(path: &Path, n: usize, runs: &str) {
    let text = read(path);
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let len = lines.len();
    assert!(lines[0].starts_with("step,runs,"));
    for line in &mut lines[len - n..] {
        let mut cells: Vec<&str> = line.split(',').collect();
        cells[1] = runs;
        *line = cells.join(",");
    }
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

/// The shading of steps with fewer runs: a grey rectangle over the whole panel height.
fn shaded(svg: &str) -> usize {
    elements(svg, "rect", &["fill=\"#787878\""]).len()
}

#[test]
fn steps_averaged_over_fewer_runs_are_shaded_and_named_in_a_sentence() {
    let html = read(&report_of("mc_square").join(REPORT_HTML));
    assert!(html.contains("Every step averages all 4 runs."));
    assert_eq!(shaded(&figure(report_of("mc_square"), "consistency")), 0);

    let (_tmp, dir) = fixture("mc_square");
    fewer_runs_at_the_end(&dir.join("mc_steps.csv"), 3, "3");
    write_report(&dir).unwrap();
    let html = read(&dir.join(REPORT_HTML));
    assert!(
        html.contains(
            "Steps 23–25 (3 of 25) average over fewer than the study&#39;s 4 runs (as few as 3;"
        ),
        "{}",
        &html[html.find("class=\"note\"").unwrap()..][..300]
    );
    // One interval per panel and one legend sample per panel: 4 statistics; errors: 2 RMSE and the runs panel.
    assert_eq!(shaded(&figure(&dir, "consistency")), 2 * 4);
    assert_eq!(shaded(&figure(&dir, "errors")), 2 * 3);

    let (_tmp, dir) = fixture("compare_square");
    for f in compared_filters(&dir) {
        fewer_runs_at_the_end(&dir.join(format!("compare_steps_{f}.csv")), 2, "2");
    }
    write_report(&dir).unwrap();
    assert!(read(&dir.join(REPORT_HTML)).contains("Steps 24–25 (2 of 25) average over fewer"));
    assert_eq!(shaded(&figure(&dir, "pose_nees")), 2);
}

/// The y of the `<text>` element whose content is `label`.
fn text_y(svg: &str, label: &str) -> Option<f64> {
    let at = svg.find(&format!(">\n{label}\n</text>"))?;
    let open = &svg[svg[..at].rfind("<text")?..at];
    open.split("y=\"").nth(1)?.split('"').next()?.parse().ok()
}

#[test]
fn a_legend_too_long_for_one_row_wraps_above_the_chart_instead_of_covering_the_title() {
    let (_tmp, dir) = fixture("compare_square");
    let mut summary = read(&dir.join("compare.json"));
    let mut names = Vec::new();
    for f in compared_filters(&dir) {
        let long = format!("{f}_with_a_name_long_enough_to_fill_a_row");
        summary = summary.replace(
            &format!("\"filter\": \"{f}\""),
            &format!("\"filter\": \"{long}\""),
        );
        for file in ["compare_steps", "compare_landmarks"] {
            std::fs::rename(
                dir.join(format!("{file}_{f}.csv")),
                dir.join(format!("{file}_{long}.csv")),
            )
            .unwrap();
        }
        names.push(long);
    }
    std::fs::write(dir.join("compare.json"), summary).unwrap();
    write_report(&dir).unwrap();
    let svg = figure(&dir, "pose_nees");
    let title = text_y(&svg, "pose NEES (3 dof), mean over 4 runs").expect("the title");
    let rows: Vec<f64> = names
        .iter()
        .map(|n| text_y(&svg, n).unwrap_or_else(|| panic!("no legend entry {n}")))
        .collect();
    // Rows of 32 px from the top: the last entries stay beside the title, the others move to rows below it
    // (before wrapping, all sat on the title's row and ran over it).
    assert_eq!(title, 16.0);
    let mut distinct = rows.clone();
    distinct.dedup();
    assert!(distinct.len() >= 2, "one row only: {rows:?}");
    assert!(rows.iter().all(|y| (y - 16.0) % 32.0 == 0.0), "{rows:?}");
}

/// A run's summary as its writer makes it: the results crate's type, serialised by serde.
fn written_summary() -> ekfslam_results::run::Summary {
    use ekfslam_results::run::{FrameScores, LandmarkResult, Summary, Totals};
    Summary {
        scenario: "typed_square".into(),
        seed: 3595544800446187243,
        source: "simulation".into(),
        totals: Totals {
            steps: 3,
            pose_rmse_m: Some(0.0125),
            heading_rmse_rad: None,
            landmark_mae_m: None,
            landmark_rmse_m: Some(0.5),
            landmarks_mapped: 2,
            final_pose: [0.2, 0.0, 0.0],
            final_pose_nees: Some(2.5),
            mean_pose_nees: Some(3.25),
            median_pose_nees: None,
            mean_nis_per_observation: None,
            median_nis_per_observation: None,
            observations_used: 4,
            landmarks_initialised: 2,
            observations_rejected: 1,
            bumps: 0,
            waypoints_given_up: 0,
            map_nees_failures: 0,
            nis_failures: 0,
            landmarks: vec![
                LandmarkResult {
                    id: 7,
                    x: 1.5,
                    y: -0.25,
                    error_m: Some(0.125),
                },
                LandmarkResult {
                    id: 2,
                    x: -1.0,
                    y: 0.75,
                    error_m: None,
                },
            ],
            frame: FrameScores {
                landmark_rmse_aligned_m: None,
                landmark_alignment_rotation_deg: None,
                landmark_alignment_translation_m: None,
                ate_m: None,
                ate_aligned_m: None,
                ate_alignment_rotation_deg: None,
                label_check: None,
            },
            landmark_report: Vec::new(),
            association: None,
        },
        dataset_notes: vec!["a note of the reader".into()],
        warnings: Vec::new(),
        version: "0.0.0-test".into(),
    }
}

#[test]
fn a_run_folder_written_with_the_writers_types_is_read_back_and_reported() {
    use ekfslam_results::{files, run::StepRow};
    let (_tmp, dir) = fixture("run_square");
    for file in [files::SUMMARY, files::STEPS, files::TIMING] {
        std::fs::remove_file(dir.join(file)).unwrap();
    }
    let summary = serde_json::to_string_pretty(&written_summary()).unwrap();
    std::fs::write(dir.join(files::SUMMARY), summary).unwrap();
    let mut steps = csv::Writer::from_path(dir.join(files::STEPS)).unwrap();
    for step in 1..=3u32 {
        let x = 0.1 * f64::from(step);
        steps
            .serialize(StepRow {
                step: step.into(),
                time: 0.1 * f64::from(step),
                true_x: Some(x),
                true_y: Some(0.0),
                true_theta: Some(0.0),
                est_x: x + 0.01,
                est_y: 0.005,
                sigma_x: 0.02,
                sigma_y: 0.02,
                sigma_theta: 0.01,
                heading_error: Some(0.001),
                pose_nees: Some(2.0 + f64::from(step)),
                position_nees: Some(1.5),
                ..StepRow::default()
            })
            .unwrap();
    }
    steps.flush().unwrap();
    drop(steps);

    write_report(&dir).unwrap();
    let html = read(&dir.join(REPORT_HTML));
    assert!(html.contains("<title>ekfslam report: typed_square</title>"));
    for row in [
        "<tr><td>seed</td><td>3595544800446187243</td></tr>",
        "<tr><td>steps</td><td>3</td></tr>",
        "<tr><td>position RMSE</td><td>0.0125 m</td></tr>",
        "<tr><td>heading RMSE</td><td>—</td></tr>",
        "<tr><td>landmarks mapped</td><td>2</td></tr>",
        "<tr><td>mean pose NEES (3 dof)</td><td>3.25</td></tr>",
        "<tr><td>7</td><td>1.5</td><td>-0.25</td><td>0.125</td></tr>",
        "<li><code>a note of the reader</code></li>",
        "No timing.json in the folder: no timing.",
    ] {
        assert!(html.contains(row), "no `{row}` in the page");
    }
    // A dot per landmark of the summary and the legend's.
    let svg = figure(&dir, "map");
    assert_eq!(elements(&svg, "circle", &[&fill(ESTIMATE)]).len(), 2 + 1);
    assert!(figure(&dir, "consistency").contains("pose NEES (3 dof)"));
}

#[test]
fn a_result_file_without_a_required_field_is_an_error_naming_the_file_and_the_field() {
    let without = |key: &'static str| {
        move |t: String| {
            let mut v: serde_json::Value = serde_json::from_str(&t).unwrap();
            assert!(v.as_object_mut().unwrap().remove(key).is_some(), "{key}");
            Some(serde_json::to_string_pretty(&v).unwrap())
        }
    };
    let (_, msg) = error_after("mc_square", "mc_summary.json", without("quantiles"));
    assert!(
        msg.contains("mc_summary.json: missing field `quantiles` at line"),
        "{msg}"
    );
    // A field of the totals flattened into the summary.
    let (_, msg) = error_after("run_square", "summary.json", without("map_nees_failures"));
    assert!(
        msg.contains("summary.json: missing field `map_nees_failures`"),
        "{msg}"
    );
    let (_, msg) = error_after("run_square", "timing.json", without("wall_s"));
    assert!(msg.contains("timing.json: missing field `wall_s`"), "{msg}");
    let (_, msg) = error_after("compare_square", "compare.json", |t| {
        Some(t.replacen("\"runs_with_bumps\": ", "\"bumped_runs\": ", 1))
    });
    assert!(
        msg.contains("compare.json: key `rows[0]`: missing field `runs_with_bumps`"),
        "{msg}"
    );
    let (_, msg) = error_after("mc_square", "mc_steps.csv", |t| {
        Some(t.replacen(",pose_dof,", ",pose_degrees,", 1))
    });
    assert!(
        msg.contains("mc_steps.csv:2: record 1: missing field `pose_dof`"),
        "{msg}"
    );
}
