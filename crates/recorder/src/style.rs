//! Colours and the correlation colormap: one place to change the look.
//!
//! Picked for the viewer's dark background: truth in light grey, the estimate in orange, sensor rays by what the
//! filter did with them.

use nalgebra::DMatrix;

use crate::{LandmarkEstimate, RayKind, Real, RecorderError, paths};

/// An sRGB colour with alpha.
pub type Rgba = [u8; 4];

pub const WALLS: Rgba = [160, 160, 160, 255];
/// The extent of recorded data: dimmer than a wall, since nothing stops the robot there.
pub const EXTENT: Rgba = [110, 110, 110, 200];
pub const GRID: Rgba = [255, 255, 255, 22];
/// Text labels that explain (grid spacing, correlation rows).
pub const LABEL: Rgba = [170, 170, 170, 255];
pub const OBSTACLES: Rgba = [196, 156, 148, 255];
pub const TRUTH: Rgba = [225, 225, 225, 255];
pub const TRUE_TRAJECTORY: Rgba = [140, 140, 140, 255];
pub const ESTIMATE: Rgba = [255, 127, 14, 255];
pub const ESTIMATE_COV: Rgba = [230, 100, 0, 255];

pub const RAY_UPDATED: Rgba = [44, 160, 44, 200];
pub const RAY_INITIALISED: Rgba = [31, 119, 180, 220];
pub const RAY_REJECTED: Rgba = [214, 39, 40, 220];
pub const RAY_CLUTTER: Rgba = [150, 150, 150, 160];
pub const RAY_WRONG: Rgba = [255, 0, 255, 255];
pub const RAY_TENTATIVE: Rgba = [255, 165, 0, 220];

pub const PLOT_POSITION_ERROR: Rgba = [31, 119, 180, 255];
pub const PLOT_HEADING_ERROR: Rgba = [255, 127, 14, 255];
pub const PLOT_NEES: Rgba = [31, 119, 180, 255];
pub const PLOT_NIS: Rgba = [148, 103, 189, 255];
pub const PLOT_BOUND: Rgba = [150, 150, 150, 255];
pub const PLOT_MC_MEAN: Rgba = [31, 119, 180, 255];
/// Individual Monte-Carlo runs: faint, so that the mean and bounds stay readable over a hundred runs.
pub const PLOT_MC_RUN: Rgba = [170, 170, 170, 60];
/// Steps of a Monte-Carlo mean that average fewer runs than the most.
pub const PLOT_FEWER_RUNS: Rgba = [255, 127, 14, 255];

/// Filters of a comparison, by their position in it (cycled beyond eight): Tableau 10 without the estimate's
/// orange and the truth's grey.
pub const COMPARE: [Rgba; 8] = [
    [31, 119, 180, 255],
    [44, 160, 44, 255],
    [214, 39, 40, 255],
    [148, 103, 189, 255],
    [140, 86, 75, 255],
    [227, 119, 194, 255],
    [188, 189, 34, 255],
    [23, 190, 207, 255],
];

/// The colour of the filter at `index` in a comparison.
pub fn compare_colour(index: usize) -> Rgba {
    COMPARE[index % COMPARE.len()]
}

/// Line widths of time series, in UI points.
pub const WIDTH_SERIES: f32 = 1.5;
pub const WIDTH_MEAN: f32 = 2.5;
pub const WIDTH_BOUND: f32 = 1.0;
pub const WIDTH_RUN: f32 = 0.5;

/// Legend name, colour and width of a single-run time series, by entity path.
pub fn series_style(path: &str) -> (&'static str, Rgba, f32) {
    match path {
        paths::POSITION_ERROR => ("position error", PLOT_POSITION_ERROR, WIDTH_SERIES),
        paths::HEADING_ERROR => ("heading error", PLOT_HEADING_ERROR, WIDTH_SERIES),
        paths::POSE_NEES => ("pose NEES", PLOT_NEES, WIDTH_SERIES),
        paths::POSITION_NEES => ("position NEES", PLOT_NEES, WIDTH_SERIES),
        paths::MAP_NEES => ("map NEES per dof", PLOT_NEES, WIDTH_SERIES),
        paths::NIS => ("stacked NIS", PLOT_NIS, WIDTH_SERIES),
        p if p.ends_with("bound_lo") => ("lower bound", PLOT_BOUND, WIDTH_BOUND),
        p if p.ends_with("bound_hi") => ("upper bound", PLOT_BOUND, WIDTH_BOUND),
        _ => ("value", PLOT_NEES, WIDTH_SERIES),
    }
}

/// Most row labels drawn beside the correlation image; more landmarks are labelled every k-th. With 24, the
/// labels of a 60-landmark map overlapped in the layout's correlation panel (about 200 px high at 1400×900).
const MAX_CORRELATION_LABELS: usize = 10;

/// Row labels of an n×n correlation image of the state `[x, y, θ, m₁ₓ, m₁ᵧ, …]`, in the image's pixel
/// coordinates (y down), left of the image: "pose x y θ" at the middle pose row, then "L`id`" at each
/// landmark's first row (ids from
/// `landmarks` when it lists one per state pair — the runner passes them in slot order — else the slot index).
pub fn correlation_labels(
    n: usize,
    landmarks: &[LandmarkEstimate],
) -> (Vec<[f32; 2]>, Vec<String>) {
    let at = |row: usize| [-1.5, row as f32 + 0.5];
    let mut positions = Vec::new();
    let mut labels = Vec::new();
    // One label for the three pose rows: a row is a pixel or two on screen, too narrow for one label each.
    if n >= 3 {
        positions.push(at(1));
        labels.push("pose x y θ".to_owned());
    }
    let count = n.saturating_sub(3) / 2;
    let every = count.div_ceil(MAX_CORRELATION_LABELS).max(1);
    let ids_match = landmarks.len() == count;
    // A thinned map starts half a stride in, so that its first label does not sit on the pose label.
    for slot in (every / 2..count).step_by(every) {
        positions.push(at(3 + 2 * slot));
        labels.push(if ids_match {
            format!("L{}", landmarks[slot].id)
        } else {
            format!("slot {slot}")
        });
    }
    (positions, labels)
}

/// The colour of a sensor ray.
pub fn ray_color(kind: RayKind) -> Rgba {
    match kind {
        RayKind::Updated => RAY_UPDATED,
        RayKind::Wrong => RAY_WRONG,
        RayKind::Tentative => RAY_TENTATIVE,
        RayKind::Initialised => RAY_INITIALISED,
        RayKind::Rejected => RAY_REJECTED,
        RayKind::Clutter => RAY_CLUTTER,
    }
}

const CORR_NEGATIVE: [Real; 3] = [33.0, 102.0, 172.0];
const CORR_ZERO: [Real; 3] = [247.0, 247.0, 247.0];
const CORR_POSITIVE: [Real; 3] = [178.0, 24.0, 43.0];
/// Entries whose correlation is undefined (a non-positive or non-finite variance).
pub const CORR_UNDEFINED: [u8; 3] = [0, 0, 0];

/// Diverging colormap for a correlation ρ ∈ [−1, 1]: blue at −1, near-white at 0, red at +1 (clamped).
pub fn correlation_color(rho: Real) -> [u8; 3] {
    let t = rho.clamp(-1.0, 1.0);
    let end = if t < 0.0 {
        CORR_NEGATIVE
    } else {
        CORR_POSITIVE
    };
    let w = t.abs();
    let mix = |i: usize| (CORR_ZERO[i] + w * (end[i] - CORR_ZERO[i])).round() as u8;
    [mix(0), mix(1), mix(2)]
}

/// The correlation matrix ρᵢⱼ = Σᵢⱼ / √(Σᵢᵢ Σⱼⱼ) of a covariance, as a row-major RGB image (row i at the top)
/// with its `[width, height]`.
///
/// Only the lower triangle of `cov` (diagonal included) is read, and mirrored: the filter keeps Σ by that
/// triangle, and building the whole matrix for an image would cost several passes over it. For a symmetric
/// matrix the image is the same bit for bit (`si · sj` and `sj · si` round alike).
///
/// Correlation rather than covariance, because its scale is fixed: the checkerboard of an EKF-SLAM map (x with
/// x, y with y strongly correlated) shows whatever the units and uncertainties.
pub fn correlation_image(cov: &DMatrix<Real>) -> Result<(Vec<u8>, [u32; 2]), RecorderError> {
    let (rows, cols) = cov.shape();
    let n = u32::try_from(rows)
        .ok()
        .filter(|_| rows == cols)
        .ok_or(RecorderError::NonSquareCovariance { rows, cols })?;
    let std_dev: Vec<Option<Real>> = (0..rows)
        .map(|i| {
            let v = cov[(i, i)];
            (v.is_finite() && v > 0.0).then(|| v.sqrt())
        })
        .collect();
    let mut rgb = Vec::with_capacity(rows * cols * 3);
    for i in 0..rows {
        for j in 0..cols {
            let lower = if i >= j { cov[(i, j)] } else { cov[(j, i)] };
            let rho = match (std_dev[i], std_dev[j]) {
                (Some(si), Some(sj)) => Some(lower / (si * sj)).filter(|r| r.is_finite()),
                _ => None,
            };
            rgb.extend_from_slice(&rho.map_or(CORR_UNDEFINED, correlation_color));
        }
    }
    Ok((rgb, [n, n]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colormap_ends_and_middle() {
        assert_eq!(correlation_color(-1.0), [33, 102, 172]);
        assert_eq!(correlation_color(0.0), [247, 247, 247]);
        assert_eq!(correlation_color(1.0), [178, 24, 43]);
        assert_eq!(correlation_color(7.0), correlation_color(1.0));
        // Halfway to red.
        assert_eq!(correlation_color(0.5), [213, 136, 145]);
    }

    #[test]
    fn the_image_reads_only_the_lower_triangle() {
        // A symmetric matrix with correlations of both signs, and the same with NaN above the diagonal.
        let n = 7;
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 3) % 7) as Real - 2.5);
        let cov = &a * a.transpose() + DMatrix::identity(n, n);
        let spoiled = DMatrix::from_fn(n, n, |i, j| if i < j { Real::NAN } else { cov[(i, j)] });
        let (full, _) = correlation_image(&cov).expect("square");
        let (lower, _) = correlation_image(&spoiled).expect("square");
        assert_eq!(full, lower);
        assert!(full.chunks(3).any(|p| p != CORR_UNDEFINED));
    }

    #[test]
    fn correlation_image_of_a_known_covariance() {
        // Variances 4 and 9, covariance −6: ρ = −6 / (2·3) = −1. Third state has zero variance.
        let cov = DMatrix::from_row_slice(3, 3, &[4.0, -6.0, 0.0, -6.0, 9.0, 0.0, 0.0, 0.0, 0.0]);
        let (rgb, size) = correlation_image(&cov).expect("square");
        assert_eq!(size, [3, 3]);
        assert_eq!(rgb.len(), 27);
        let pixel = |i: usize, j: usize| {
            [
                rgb[(i * 3 + j) * 3],
                rgb[(i * 3 + j) * 3 + 1],
                rgb[(i * 3 + j) * 3 + 2],
            ]
        };
        assert_eq!(pixel(0, 0), correlation_color(1.0));
        assert_eq!(pixel(1, 1), correlation_color(1.0));
        assert_eq!(pixel(0, 1), correlation_color(-1.0));
        assert_eq!(pixel(1, 0), correlation_color(-1.0));
        assert_eq!(pixel(2, 2), CORR_UNDEFINED);
        assert_eq!(pixel(0, 2), CORR_UNDEFINED);
    }

    #[test]
    fn non_square_covariance_is_an_error() {
        let cov = DMatrix::<Real>::zeros(2, 3);
        assert!(matches!(
            correlation_image(&cov),
            Err(RecorderError::NonSquareCovariance { rows: 2, cols: 3 })
        ));
    }

    #[test]
    fn correlation_rows_are_labelled_robot_first_then_landmark_ids() {
        let lm = |id| LandmarkEstimate {
            id,
            mean: [0.0; 2],
            cov: [[1.0, 0.0], [0.0, 1.0]],
        };
        let (positions, labels) = correlation_labels(7, &[lm(4), lm(9)]);
        assert_eq!(labels, ["pose x y θ", "L4", "L9"]);
        // Each label sits at the middle of its row: landmark 9's first row is state index 5.
        assert_eq!(positions[0], [-1.5, 1.5]);
        assert_eq!(positions[2], [-1.5, 5.5]);
        // Without matching ids the slot is named; a large map is thinned to at most 10 landmark labels.
        let (_, labels) = correlation_labels(7, &[]);
        assert_eq!(labels[1..], ["slot 0", "slot 1"]);
        let (_, labels) = correlation_labels(3 + 2 * 100, &[]);
        assert_eq!(labels.len(), 1 + 10);
        assert_eq!(labels[1..3], ["slot 5", "slot 15"]);
    }

    #[test]
    fn empty_covariance_is_an_empty_image() {
        let (rgb, size) = correlation_image(&DMatrix::<Real>::zeros(0, 0)).expect("square");
        assert!(rgb.is_empty());
        assert_eq!(size, [0, 0]);
    }
}
