//! Drawing with plotters: one `Plot` is drawn twice, onto the SVG backend (for the report and the .svg file) and onto
//! an RGB buffer (for the .png file). Text is laid out with an embedded font (Ubuntu Light, from
//! `epaint_default_fonts`), so neither path reads the system's fonts; in the SVG the browser draws the text.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::ReportError;

/// Width of every figure, pixels.
pub const WIDTH: u32 = 960;
const PANEL_HEIGHT: u32 = 250;
pub const FONT: &str = "sans-serif";

pub const TRUTH: RGBColor = RGBColor(20, 20, 20);
pub const ESTIMATE: RGBColor = RGBColor(31, 119, 180);
pub const BOUND: RGBColor = RGBColor(214, 39, 40);
pub const MEDIAN: RGBColor = RGBColor(8, 48, 107);
pub const CONTEXT: RGBColor = RGBColor(150, 150, 150);

pub type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Something that draws itself on any plotters backend.
pub trait Plot {
    fn height(&self) -> u32;
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// One rendered figure.
pub struct Figure {
    /// File name without extension (`map` → `map.svg`, `map.png`).
    pub stem: String,
    pub title: String,
    pub caption: String,
    pub svg: String,
    pub png: Vec<u8>,
}

fn register_font() -> Result<(), ReportError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
            .is_ok()
    });
    if ok { Ok(()) } else { Err(ReportError::Font) }
}

pub fn render(
    stem: impl Into<String>,
    title: impl Into<String>,
    caption: impl Into<String>,
    plot: &impl Plot,
) -> Result<Figure, ReportError> {
    register_font()?;
    let stem = stem.into();
    let draw_error = |e: String| ReportError::Draw {
        figure: stem.clone(),
        message: e,
    };
    let size = (WIDTH, plot.height());
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_error(e.to_string()))?;
        plot.draw(&root).map_err(|e| draw_error(e.to_string()))?;
        root.present().map_err(|e| draw_error(e.to_string()))?;
    }
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_error(e.to_string()))?;
        plot.draw(&root).map_err(|e| draw_error(e.to_string()))?;
        root.present().map_err(|e| draw_error(e.to_string()))?;
    }
    let png = encode_png(&rgb, size).map_err(|e| draw_error(e.to_string()))?;
    Ok(Figure {
        stem,
        title: title.into(),
        caption: caption.into(),
        svg,
        png,
    })
}

fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// A polyline with gaps: each segment is drawn on its own.
pub struct Line {
    pub label: String,
    pub segments: Vec<Vec<(f64, f64)>>,
    pub color: RGBColor,
    pub width: u32,
    pub dashed: bool,
}

/// The lower and upper χ² bounds of a panel as two lines in the bound colour; only the lower one is named, so
/// the legend shows the pair once.
pub fn bound_lines(
    label: String,
    lower: Vec<Vec<(f64, f64)>>,
    upper: Vec<Vec<(f64, f64)>>,
) -> [Line; 2] {
    let line = |label, segments| Line {
        label,
        segments,
        color: BOUND,
        width: 1,
        dashed: false,
    };
    [line(label, lower), line(String::new(), upper)]
}

/// A filled band between two curves, with gaps.
pub struct Band {
    pub label: String,
    /// `(x, lower, upper)` per segment.
    pub segments: Vec<Vec<(f64, f64, f64)>>,
    pub color: RGBAColor,
}

/// One time-series panel.
pub struct Panel {
    pub title: String,
    pub y_label: String,
    pub y_range: (f64, f64),
    pub bands: Vec<Band>,
    pub lines: Vec<Line>,
    /// Intervals of x shaded in grey, with the legend text.
    pub shaded: Option<(String, Vec<(f64, f64)>)>,
    /// A logarithmic y axis (for values that span decades, such as filters from consistent to far optimistic);
    /// `y_range` must then be positive.
    pub log_y: bool,
}

/// Panels stacked vertically over one x axis.
pub struct Panels {
    pub x_label: String,
    pub x_range: (f64, f64),
    pub panels: Vec<Panel>,
}

impl Plot for Panels {
    fn height(&self) -> u32 {
        PANEL_HEIGHT * self.panels.len().max(1) as u32
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for (panel, area) in self.panels.iter().zip(&areas) {
            draw_panel(area, panel, &self.x_label, self.x_range)?;
        }
        Ok(())
    }
}

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
pub enum Key {
    Line(ShapeStyle),
    Dashed(ShapeStyle),
    Fill(ShapeStyle),
    Dot(ShapeStyle, i32),
    Cross(ShapeStyle),
}

/// Height of a row of the strip above a chart that holds its title (left) and its legend (right), so that no
/// legend covers the data.
pub const HEADER: u32 = 32;

const LEGEND_FONT: u32 = 15;
/// Width of a legend entry's sample and the gaps around it, pixels.
const SAMPLE: i32 = 28;
const GAP: i32 = 16;

/// A row of the legend: each entry's index and the x of its sample's left end.
type LegendRow = Vec<(usize, i32)>;

/// The legend entries laid out right-aligned into rows, the first row beside the title.
fn legend_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    keys: &[(String, Key)],
) -> Result<Vec<LegendRow>, DrawingAreaErrorKind<DB::ErrorType>> {
    let width = area.dim_in_pixel().0 as i32;
    let (title_w, _) = area.estimate_text_size(title, &(FONT, 20).into_font().color(&BLACK))?;
    let font = (FONT, LEGEND_FONT).into_font().color(&BLACK);
    let mut rows: Vec<LegendRow> = vec![Vec::new()];
    let mut right = width - 12;
    let mut left_limit = 12 + title_w as i32 + GAP;
    for (i, (label, _)) in keys.iter().enumerate().rev() {
        let (w, _) = area.estimate_text_size(label, &font)?;
        let start = right - w as i32 - SAMPLE;
        let row_is_empty = rows.last().is_some_and(Vec::is_empty);
        if start < left_limit && !row_is_empty {
            rows.push(Vec::new());
            right = width - 12;
            left_limit = 12;
        }
        let start = right - w as i32 - SAMPLE;
        if let Some(row) = rows.last_mut() {
            row.push((i, start));
        }
        right = start - GAP;
    }
    Ok(rows)
}

/// Draws the title and the legend in a strip at the top of `area` (one row, or more when the legend does not fit
/// beside the title) and returns the rest.
pub fn header<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    keys: &[(String, Key)],
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let rows = legend_rows(area, title, keys)?;
    let (strip, body) = area.split_vertically(HEADER * rows.len() as u32);
    let mid = (HEADER / 2) as i32;
    let title_font = (FONT, 20)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    strip.draw_text(title, &title_font, (12, mid))?;
    let font = (FONT, LEGEND_FONT)
        .into_font()
        .color(&RGBColor(50, 50, 50))
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (r, row) in rows.iter().enumerate() {
        let mid = mid + (r as u32 * HEADER) as i32;
        for &(i, x0) in row {
            let (label, key) = &keys[i];
            let x1 = x0 + SAMPLE - 6;
            strip.draw_text(label, &font, (x0 + SAMPLE, mid))?;
            match *key {
                Key::Line(style) => {
                    strip.draw(&PathElement::new(vec![(x0, mid), (x1, mid)], style))?
                }
                Key::Dashed(style) => {
                    strip.draw(&PathElement::new(vec![(x0, mid), (x0 + 7, mid)], style))?;
                    strip.draw(&PathElement::new(vec![(x1 - 7, mid), (x1, mid)], style))?;
                }
                Key::Fill(style) => {
                    strip.draw(&Rectangle::new([(x0, mid - 6), (x1, mid + 6)], style))?
                }
                Key::Dot(style, r) => strip.draw(&Circle::new(((x0 + x1) / 2, mid), r, style))?,
                Key::Cross(style) => strip.draw(&Cross::new(((x0 + x1) / 2, mid), 5, style))?,
            }
        }
    }
    Ok(body)
}

/// A tick label: no trailing zeros, no `-0`.
pub fn tick(v: &f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    if r == 0.0 { "0".into() } else { format!("{r}") }
}

/// A tick label of a logarithmic axis: only at 1, 2 and 5 times a power of ten (the axis has a line at every
/// integer multiple; labelling them all crowds the decade's top).
pub fn log_tick(v: &f64) -> String {
    let mantissa = v / 10f64.powf(v.log10().floor());
    if [1.0, 2.0, 5.0, 10.0]
        .iter()
        .any(|m| (mantissa - m).abs() < 1e-6)
    {
        tick(v)
    } else {
        String::new()
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x_label: &str,
    (x0, x1): (f64, f64),
) -> DrawResult<DB> {
    let (y0, y1) = panel.y_range;
    let grey = RGBColor(120, 120, 120).mix(0.15);
    let mut keys = Vec::new();
    if let Some((label, _)) = &panel.shaded {
        keys.push((label.clone(), Key::Fill(grey.filled())));
    }
    for band in &panel.bands {
        keys.push((band.label.clone(), Key::Fill(band.color.filled())));
    }
    for line in panel.lines.iter().filter(|l| !l.label.is_empty()) {
        let style = line.color.stroke_width(line.width);
        keys.push((
            line.label.clone(),
            if line.dashed {
                Key::Dashed(style)
            } else {
                Key::Line(style)
            },
        ));
    }
    let body = header(area, &panel.title, &keys)?;
    let builder = || {
        let mut b = ChartBuilder::on(&body);
        b.margin_left(8)
            .margin_right(16)
            .margin_bottom(6)
            .x_label_area_size(40)
            .y_label_area_size(70);
        b
    };
    if panel.log_y {
        let mut chart = builder().build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
        draw_panel_series(&mut chart, panel, x_label, (x0, x1), grey)
    } else {
        let mut chart = builder().build_cartesian_2d(x0..x1, y0..y1)?;
        draw_panel_series(&mut chart, panel, x_label, (x0, x1), grey)
    }
}

/// The mesh, shading, bands and lines of a panel, on a linear or a logarithmic y axis.
fn draw_panel_series<DB, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, Y>>,
    panel: &Panel,
    x_label: &str,
    x_range: (f64, f64),
    grey: RGBAColor,
) -> DrawResult<DB>
where
    DB: DrawingBackend,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (y0, y1) = panel.y_range;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(&panel.y_label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .x_label_formatter(&tick)
        .y_label_formatter(if panel.log_y { &log_tick } else { &tick })
        // On a logarithmic axis plotters draws the integer multiples of each power of ten only when asked for
        // many labels; `log_tick` then labels the 1-2-5 ones.
        .y_labels(if panel.log_y { 40 } else { 10 })
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(220, 220, 220))
        .draw()?;

    if let Some((_, intervals)) = &panel.shaded {
        chart.draw_series(
            intervals
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], grey.filled())),
        )?;
    }
    for band in &panel.bands {
        let style = band.color.filled();
        chart.draw_series(band.segments.iter().map(|seg| {
            let seg = thin_band(seg, x_range, THIN_BUCKETS);
            let outline: Vec<(f64, f64)> = seg
                .iter()
                .map(|&(x, lo, _)| (x, lo))
                .chain(seg.iter().rev().map(|&(x, _, hi)| (x, hi)))
                .collect();
            Polygon::new(outline, style)
        }))?;
    }
    for line in &panel.lines {
        let style = line.color.stroke_width(line.width);
        for seg in &line.segments {
            let seg = thin(seg, x_range, THIN_BUCKETS);
            if line.dashed {
                chart.draw_series(DashedLineSeries::new(seg.iter().copied(), 6, 4, style))?;
            } else {
                chart.draw_series(LineSeries::new(seg.iter().copied(), style))?;
            }
        }
    }
    Ok(())
}

/// Columns of a panel's x range over which a long series is thinned: about one per pixel of the plot.
const THIN_BUCKETS: usize = 1000;

fn bucket(x: f64, (x0, x1): (f64, f64), buckets: usize) -> usize {
    let t = if x1 > x0 { (x - x0) / (x1 - x0) } else { 0.0 };
    ((t * buckets as f64).floor().max(0.0) as usize).min(buckets - 1)
}

/// A line of more points than `buckets` columns of x could show, thinned to the first, lowest, highest and last
/// point of each column, in their order: the drawn line keeps every extreme (a spike stays a spike) and the file
/// stays small (a data set has 10⁵ steps).
pub fn thin(seg: &[(f64, f64)], x_range: (f64, f64), buckets: usize) -> Vec<(f64, f64)> {
    if seg.len() <= 4 * buckets {
        return seg.to_vec();
    }
    let mut out = Vec::with_capacity(4 * buckets);
    let same_column = |a: &(f64, f64), c: &(f64, f64)| {
        bucket(a.0, x_range, buckets) == bucket(c.0, x_range, buckets)
    };
    for column in seg.chunk_by(same_column) {
        let by_y = |a: &&(f64, f64), c: &&(f64, f64)| a.1.total_cmp(&c.1);
        let lowest = column.iter().enumerate().min_by(|a, c| by_y(&a.1, &c.1));
        let highest = column.iter().enumerate().max_by(|a, c| by_y(&a.1, &c.1));
        let mut keep = vec![0, column.len() - 1];
        keep.extend(lowest.map(|(i, _)| i));
        keep.extend(highest.map(|(i, _)| i));
        keep.sort_unstable();
        keep.dedup();
        out.extend(keep.into_iter().map(|i| column[i]));
    }
    out
}

/// A band thinned like [`thin`]: per column, its lowest lower and highest upper value at the column's first and
/// last x (the drawn band covers every point of the original).
pub fn thin_band(
    seg: &[(f64, f64, f64)],
    x_range: (f64, f64),
    buckets: usize,
) -> Vec<(f64, f64, f64)> {
    if seg.len() <= 4 * buckets {
        return seg.to_vec();
    }
    let mut out = Vec::with_capacity(2 * buckets);
    let same_column = |a: &(f64, f64, f64), c: &(f64, f64, f64)| {
        bucket(a.0, x_range, buckets) == bucket(c.0, x_range, buckets)
    };
    for column in seg.chunk_by(same_column) {
        let lo = column.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let hi = column.iter().map(|p| p.2).fold(f64::NEG_INFINITY, f64::max);
        out.push((column[0].0, lo, hi));
        if column.len() > 1 {
            out.push((column[column.len() - 1].0, lo, hi));
        }
    }
    out
}

/// Splits `(x, y)` pairs into runs without gaps, clamping y into `range` (so a spike stays on the panel; captions
/// say that values are clipped).
pub fn segments(xs: &[f64], ys: &[Option<f64>], (lo, hi): (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current = Vec::new();
    for (&x, y) in xs.iter().zip(ys) {
        match y {
            Some(y) => current.push((x, y.clamp(lo, hi))),
            None if !current.is_empty() => out.push(std::mem::take(&mut current)),
            None => {}
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// Like [`segments`], but one line through every value, across the steps without one.
pub fn joined(xs: &[f64], ys: &[Option<f64>], range: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let (xs, ys): (Vec<f64>, Vec<Option<f64>>) = xs
        .iter()
        .zip(ys)
        .filter(|(_, y)| y.is_some())
        .map(|(&x, &y)| (x, y))
        .unzip();
    segments(&xs, &ys, range)
}

/// Like [`segments`] for a band: a step is in the band when both curves have a value there.
pub fn band_segments(
    xs: &[f64],
    lower: &[Option<f64>],
    upper: &[Option<f64>],
    (lo, hi): (f64, f64),
) -> Vec<Vec<(f64, f64, f64)>> {
    let both: Vec<Option<(f64, f64)>> = lower
        .iter()
        .zip(upper)
        .map(|(a, b)| Some((a.as_ref()?.clamp(lo, hi), b.as_ref()?.clamp(lo, hi))))
        .collect();
    let mut out: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    let mut current = Vec::new();
    for (&x, v) in xs.iter().zip(&both) {
        match v {
            Some((a, b)) => current.push((x, *a, *b)),
            None if !current.is_empty() => out.push(std::mem::take(&mut current)),
            None => {}
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// The `q`-quantile (nearest rank) of the finite values, or `None` when there are none.
pub fn quantile(values: impl IntoIterator<Item = f64>, q: f64) -> Option<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    Some(v[rank - 1])
}

/// The x range of a series of steps (never empty).
pub fn x_range(xs: &[f64]) -> (f64, f64) {
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_split_a_line_and_values_are_clamped_into_the_panel() {
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0];
        let ys = [Some(1.0), Some(50.0), None, Some(-3.0), Some(2.0)];
        assert_eq!(
            segments(&xs, &ys, (0.0, 10.0)),
            vec![vec![(0.0, 1.0), (1.0, 10.0)], vec![(3.0, 0.0), (4.0, 2.0)]]
        );
        let lo = [Some(0.0), None, Some(1.0), Some(1.0), Some(1.0)];
        let hi = [Some(1.0), Some(2.0), Some(2.0), None, Some(3.0)];
        assert_eq!(
            band_segments(&xs, &lo, &hi, (0.0, 10.0)),
            vec![
                vec![(0.0, 0.0, 1.0)],
                vec![(2.0, 1.0, 2.0)],
                vec![(4.0, 1.0, 3.0)]
            ]
        );
    }

    #[test]
    fn a_long_line_is_thinned_to_its_extremes_per_column_in_order() {
        // 10 columns of 100 points; column c peaks at its 37th point and dips at its 71st.
        let seg: Vec<(f64, f64)> = (0..1000)
            .map(|i| {
                let y = match i % 100 {
                    37 => 5.0 + (i / 100) as f64,
                    71 => -5.0,
                    _ => (i as f64).sin() * 0.1,
                };
                (i as f64, y)
            })
            .collect();
        let t = thin(&seg, (0.0, 999.0), 10);
        assert!(t.len() <= 4 * 10, "{} points", t.len());
        assert!(t.windows(2).all(|w| w[0].0 < w[1].0), "in x order");
        for c in 0..10 {
            assert!(t.contains(&seg[c * 100 + 37]), "the peak of column {c}");
            assert!(t.contains(&seg[c * 100 + 71]), "the dip of column {c}");
            assert!(t.contains(&seg[c * 100]) && t.contains(&seg[c * 100 + 99]));
        }
        assert_eq!(
            thin(&seg[..40], (0.0, 999.0), 10),
            seg[..40].to_vec(),
            "short lines are kept"
        );

        let band: Vec<(f64, f64, f64)> = seg.iter().map(|&(x, y)| (x, y - 1.0, y + 1.0)).collect();
        let b = thin_band(&band, (0.0, 999.0), 10);
        assert_eq!(b.len(), 20);
        for c in 0..10 {
            let col = &b[2 * c..2 * c + 2];
            assert_eq!(
                (col[0].0, col[1].0),
                ((c * 100) as f64, (c * 100 + 99) as f64)
            );
            assert_eq!(col[0].1, -6.0);
            assert_eq!(col[0].2, 6.0 + c as f64);
        }
    }

    #[test]
    fn quantile_is_the_nearest_rank() {
        let v = [5.0, 1.0, 3.0, 2.0, 4.0, f64::NAN];
        assert_eq!(quantile(v, 0.0), Some(1.0));
        assert_eq!(quantile(v, 0.5), Some(3.0));
        assert_eq!(quantile(v, 0.99), Some(5.0));
        assert_eq!(quantile([], 0.5), None);
    }

    #[test]
    fn ticks_have_no_trailing_zeros_and_no_negative_zero() {
        assert_eq!(tick(&-0.0), "0");
        assert_eq!(tick(&-1e-9), "0");
        assert_eq!(tick(&100.0), "100");
        assert_eq!(tick(&0.2), "0.2");
        assert_eq!(log_tick(&20.0), "20");
        assert_eq!(log_tick(&0.05), "0.05");
        assert_eq!(log_tick(&1000.0), "1000");
        assert_eq!(log_tick(&3.0), "");
        assert_eq!(log_tick(&70.0), "");
    }
}
