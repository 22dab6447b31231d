//! The map and trajectory figures: world coordinates, equal scale on both axes.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plot::{
    CONTEXT, DrawResult, ESTIMATE, FONT, HEADER, Key, Line, Plot, TRUTH, WIDTH, header, tick,
};
use crate::scenario::World;

/// One landmark as the report knows it.
#[derive(Clone, Debug, PartialEq)]
pub struct Landmark {
    pub id: u64,
    pub estimate: Option<[f64; 2]>,
    pub truth: Option<[f64; 2]>,
    /// Marginal covariance of the estimate `[xx, xy, yy]`, m².
    pub cov: Option<[f64; 3]>,
    /// Distance from estimate to truth, m.
    pub error_m: Option<f64>,
}

/// √χ²₂(0.95): the scale of the 95 % ellipse of a 2-D Gaussian. For 2 dof the χ² quantile has the closed form
/// −2 ln(1 − p), so k = √(−2 ln 0.05) ≈ 2.4477 (not 1.96, the 1-D value).
pub fn ellipse_scale_95() -> f64 {
    (-2.0 * 0.05f64.ln()).sqrt()
}

/// Points of the ellipse {p : (p − m)ᵀ Σ⁻¹ (p − m) = k²}, or `None` when Σ is not positive definite.
///
/// Σ = [[a, b], [b, c]] has eigenvalues λ₁,₂ = (a + c)/2 ± √(((a − c)/2)² + b²) and its major axis at angle
/// φ = ½ atan2(2b, a − c). With R(φ) the rotation, p(t) = m + R(φ) [k√λ₁ cos t, k√λ₂ sin t]ᵀ: then
/// (p − m)ᵀ Σ⁻¹ (p − m) = k² (cos² t + sin² t) = k², since Σ⁻¹ = R diag(1/λ₁, 1/λ₂) Rᵀ.
pub fn ellipse(
    mean: [f64; 2],
    [a, b, c]: [f64; 3],
    k: f64,
    points: usize,
) -> Option<Vec<(f64, f64)>> {
    let mid = 0.5 * (a + c);
    let radius = (0.25 * (a - c).powi(2) + b * b).sqrt();
    let (l1, l2) = (mid + radius, mid - radius);
    if !(l2 > 0.0 && l1.is_finite()) {
        return None;
    }
    let phi = 0.5 * (2.0 * b).atan2(a - c);
    let (s, co) = phi.sin_cos();
    let (r1, r2) = (k * l1.sqrt(), k * l2.sqrt());
    Some(
        (0..=points)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / points as f64;
                let (u, v) = (r1 * t.cos(), r2 * t.sin());
                (mean[0] + co * u - s * v, mean[1] + s * u + co * v)
            })
            .collect(),
    )
}

/// A plan view: paths, landmarks (estimate as filled dots, truth as crosses, 95 % ellipses).
pub struct MapPlot {
    pub title: String,
    pub paths: Vec<Line>,
    pub landmarks: Vec<Landmark>,
    /// Draw the landmarks small and grey, as context for the paths.
    pub landmarks_as_context: bool,
    /// Walls and obstacles, when the scenario has a simulated world.
    pub world: Option<World>,
}

const MARGIN: u32 = 10;
const X_LABELS: u32 = 40;
const Y_LABELS: u32 = 70;

impl MapPlot {
    fn ellipses(&self) -> Vec<Vec<(f64, f64)>> {
        let k = ellipse_scale_95();
        self.landmarks
            .iter()
            .filter_map(|l| ellipse(l.estimate?, l.cov?, k, 48))
            .collect()
    }

    /// The view: the bounding box of everything drawn, padded, stretched to the pixel aspect ratio.
    fn view(&self) -> ((f64, f64), (f64, f64), u32) {
        let mut pts: Vec<(f64, f64)> = Vec::new();
        if let Some(w) = &self.world {
            pts.extend(
                w.arena
                    .iter()
                    .flat_map(|(a, b)| [(a[0], a[1]), (b[0], b[1])]),
            );
            pts.extend(w.obstacles.iter().flat_map(|o| o.outline()));
        }
        pts.extend(
            self.paths
                .iter()
                .flat_map(|l| l.segments.iter().flatten().copied()),
        );
        for l in &self.landmarks {
            pts.extend(l.estimate.iter().chain(&l.truth).map(|p| (p[0], p[1])));
        }
        pts.extend(self.ellipses().into_iter().flatten());
        let fold = |f: fn(f64, f64) -> f64, init: f64, pick: fn(&(f64, f64)) -> f64| {
            pts.iter().map(pick).fold(init, f)
        };
        let (mut x0, mut x1) = (
            fold(f64::min, f64::INFINITY, |p| p.0),
            fold(f64::max, f64::NEG_INFINITY, |p| p.0),
        );
        let (mut y0, mut y1) = (
            fold(f64::min, f64::INFINITY, |p| p.1),
            fold(f64::max, f64::NEG_INFINITY, |p| p.1),
        );
        if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
            (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
        }
        let span = (x1 - x0).max(y1 - y0).max(1e-6);
        let pad = 0.06 * span;
        (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
        let plot_w = f64::from(WIDTH - 2 * MARGIN - Y_LABELS);
        let plot_h = (plot_w * (y1 - y0) / (x1 - x0)).clamp(320.0, 760.0);
        // Widen whichever range is too narrow for an equal scale.
        let metres_per_px = ((x1 - x0) / plot_w).max((y1 - y0) / plot_h);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (hw, hh) = (0.5 * metres_per_px * plot_w, 0.5 * metres_per_px * plot_h);
        let height = plot_h.round() as u32 + MARGIN + HEADER + X_LABELS;
        ((cx - hw, cx + hw), (cy - hh, cy + hh), height)
    }
}

impl Plot for MapPlot {
    fn height(&self) -> u32 {
        self.view().2
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let ((x0, x1), (y0, y1), _) = self.view();
        let truths: Vec<(f64, f64)> = self
            .landmarks
            .iter()
            .filter_map(|l| l.truth)
            .map(|p| (p[0], p[1]))
            .collect();
        let estimates: Vec<(f64, f64)> = self
            .landmarks
            .iter()
            .filter_map(|l| l.estimate)
            .map(|p| (p[0], p[1]))
            .collect();
        let ellipses = if self.landmarks_as_context {
            Vec::new()
        } else {
            self.ellipses()
        };
        let wall = RGBColor(110, 110, 110);
        let obstacle = RGBColor(200, 200, 200).filled();
        let ellipse_style = ESTIMATE.mix(0.7).stroke_width(1);
        let truth_style = TRUTH.stroke_width(2);
        let (dot, dot_r) = if self.landmarks_as_context {
            (CONTEXT.filled(), 3)
        } else {
            (ESTIMATE.filled(), 4)
        };

        let mut keys = Vec::new();
        if let Some(w) = &self.world {
            if w.arena.is_some() {
                keys.push(("walls".to_string(), Key::Line(wall.stroke_width(2))));
            }
            if !w.obstacles.is_empty() {
                keys.push(("obstacles".to_string(), Key::Fill(obstacle)));
            }
        }
        for p in &self.paths {
            keys.push((p.label.clone(), Key::Line(p.color.stroke_width(p.width))));
        }
        if !ellipses.is_empty() {
            keys.push(("95 % ellipse".to_string(), Key::Line(ellipse_style)));
        }
        if !truths.is_empty() && !self.landmarks_as_context {
            keys.push(("landmark (truth)".to_string(), Key::Cross(truth_style)));
        }
        if !estimates.is_empty() {
            keys.push(("landmark (estimate)".to_string(), Key::Dot(dot, dot_r)));
        }
        let body = header(root, &self.title, &keys)?;
        let mut chart = ChartBuilder::on(&body)
            .margin_left(MARGIN)
            .margin_right(MARGIN)
            .margin_bottom(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .max_light_lines(1)
            .light_line_style(RGBColor(242, 242, 242))
            .bold_line_style(RGBColor(222, 222, 222))
            .draw()?;

        if let Some(w) = &self.world {
            chart.draw_series(
                w.obstacles
                    .iter()
                    .map(|o| Polygon::new(o.outline(), obstacle)),
            )?;
            if let Some((a, b)) = w.arena {
                let corners = vec![
                    (a[0], a[1]),
                    (b[0], a[1]),
                    (b[0], b[1]),
                    (a[0], b[1]),
                    (a[0], a[1]),
                ];
                chart.draw_series(std::iter::once(PathElement::new(
                    corners,
                    wall.stroke_width(2),
                )))?;
            }
        }
        for line in &self.paths {
            let style = line.color.stroke_width(line.width);
            for seg in &line.segments {
                chart.draw_series(LineSeries::new(seg.iter().copied(), style))?;
            }
        }
        chart.draw_series(
            ellipses
                .into_iter()
                .map(|e| PathElement::new(e, ellipse_style)),
        )?;
        if !self.landmarks_as_context {
            chart.draw_series(truths.iter().map(|&p| Cross::new(p, 5, truth_style)))?;
        }
        chart.draw_series(estimates.iter().map(|&p| Circle::new(p, dot_r, dot)))?;
        if !self.landmarks_as_context {
            let font = (FONT, 13).into_font().color(&RGBColor(60, 60, 60));
            chart.draw_series(self.landmarks.iter().filter_map(|l| {
                let p = l.estimate?;
                Some(
                    EmptyElement::at((p[0], p[1]))
                        + Text::new(l.id.to_string(), (6, -14), font.clone()),
                )
            }))?;
        }
        Ok(())
    }
}
