//! Turning a [`LandmarkLayout`] into landmarks.

use crate::Real;
use crate::config::{Landmark, LandmarkLayout, WorldConfig};
use crate::error::SimError;
use crate::world::World;
use rand::RngExt;
use rand_chacha::ChaCha12Rng;
use std::f64::consts::TAU;

/// Rejection-sampling attempts allowed per random landmark.
const ATTEMPTS_PER_LANDMARK: usize = 1000;

/// The landmarks of `config.landmarks`; `rng` (the landmark stream) is used only by the random layout.
pub(crate) fn generate(
    config: &WorldConfig,
    world: &World,
    rng: &mut ChaCha12Rng,
) -> Result<Vec<Landmark>, SimError> {
    let numbered = |points: Vec<[Real; 2]>| -> Vec<Landmark> {
        points
            .into_iter()
            .enumerate()
            .map(|(i, position)| Landmark {
                id: i as u32,
                position,
            })
            .collect()
    };
    let landmarks = match &config.landmarks {
        LandmarkLayout::List(list) => list.clone(),
        LandmarkLayout::Boundary { count, inset } => {
            numbered(boundary(config.arena_min, config.arena_max, *count, *inset))
        }
        LandmarkLayout::Ring {
            center,
            radius,
            count,
        } => numbered(
            (0..*count)
                .map(|k| {
                    let a = TAU * k as Real / *count as Real;
                    [center[0] + radius * a.cos(), center[1] + radius * a.sin()]
                })
                .collect(),
        ),
        LandmarkLayout::Grid { min, max, nx, ny } => {
            let axis = |lo: Real, hi: Real, n: usize, i: usize| {
                if n == 1 {
                    0.5 * (lo + hi)
                } else {
                    lo + (hi - lo) * i as Real / (n - 1) as Real
                }
            };
            numbered(
                (0..*ny)
                    .flat_map(|j| (0..*nx).map(move |i| (i, j)))
                    .map(|(i, j)| [axis(min[0], max[0], *nx, i), axis(min[1], max[1], *ny, j)])
                    .collect(),
            )
        }
        LandmarkLayout::Random {
            count,
            min_spacing,
            margin,
        } => numbered(random(config, world, rng, *count, *min_spacing, *margin)?),
    };
    world.check_landmarks(&landmarks)?;
    Ok(landmarks)
}

/// Huang, Mourikis and Roumeliotis's map rule (2010, §VI) for a circular path of `radius` about `center`:
/// landmark i at an angle drawn uniformly in [0, 2π) and a distance d drawn uniformly in `offset` = [d_min, d_max]
/// from the path, inside it (radius − d) for even i and outside (radius + d) for odd i, so half are on each side.
/// Draws from the landmark stream of `seed` ([`crate::rng::RngStream::Landmarks`]), two numbers per landmark (angle, then
/// distance), so a seed gives one map forever. Used to write a scenario's `list` layout once (the
/// `huang_map` example), never at run time: every run and every tool then sees the same map.
pub fn ring_band(
    seed: u64,
    center: [Real; 2],
    radius: Real,
    count: usize,
    offset: [Real; 2],
) -> Vec<[Real; 2]> {
    let mut rng = crate::RngStream::Landmarks.rng(seed);
    (0..count)
        .map(|i| {
            let angle = TAU * rng.random::<Real>();
            let d = offset[0] + (offset[1] - offset[0]) * rng.random::<Real>();
            let r = if i % 2 == 0 { radius - d } else { radius + d };
            [center[0] + r * angle.cos(), center[1] + r * angle.sin()]
        })
        .collect()
}

/// `count` points evenly spaced along the perimeter of the arena shrunk by `inset`, starting at its lower-left
/// corner and running counter-clockwise.
fn boundary(min: [Real; 2], max: [Real; 2], count: usize, inset: Real) -> Vec<[Real; 2]> {
    let (x0, y0) = (min[0] + inset, min[1] + inset);
    let (w, h) = (max[0] - min[0] - 2.0 * inset, max[1] - min[1] - 2.0 * inset);
    let perimeter = 2.0 * (w + h);
    (0..count)
        .map(|k| {
            let s = perimeter * k as Real / count as Real;
            if s < w {
                [x0 + s, y0]
            } else if s < w + h {
                [x0 + w, y0 + (s - w)]
            } else if s < 2.0 * w + h {
                [x0 + w - (s - w - h), y0 + h]
            } else {
                [x0, y0 + h - (s - 2.0 * w - h)]
            }
        })
        .collect()
}

fn random(
    config: &WorldConfig,
    world: &World,
    rng: &mut ChaCha12Rng,
    count: usize,
    min_spacing: Real,
    margin: Real,
) -> Result<Vec<[Real; 2]>, SimError> {
    let lo = [config.arena_min[0] + margin, config.arena_min[1] + margin];
    let hi = [config.arena_max[0] - margin, config.arena_max[1] - margin];
    let attempts = count.saturating_mul(ATTEMPTS_PER_LANDMARK);
    let spacing2 = min_spacing * min_spacing;
    let mut points: Vec<[Real; 2]> = Vec::with_capacity(count);
    let mut grid = SpacingGrid::new(lo, hi, min_spacing, count);
    for _ in 0..attempts {
        if points.len() == count {
            break;
        }
        let p = [
            lo[0] + (hi[0] - lo[0]) * rng.random::<Real>(),
            lo[1] + (hi[1] - lo[1]) * rng.random::<Real>(),
        ];
        let spaced = grid
            .neighbours(p)
            .all(|i| (p[0] - points[i][0]).powi(2) + (p[1] - points[i][1]).powi(2) >= spacing2);
        if spaced && world.obstacle_containing(p).is_none() {
            grid.insert(p, points.len());
            points.push(p);
        }
    }
    if points.len() < count {
        return Err(SimError::LandmarkPlacement {
            count,
            placed: points.len(),
            min_spacing,
            attempts,
        });
    }
    Ok(points)
}

/// The placed points by grid cell, so that a candidate is checked against the points near it only, not against
/// all of them (a failing placement of 10⁴ landmarks made 10⁷ attempts against thousands of points each).
///
/// Cells are at least `min_spacing` wide, and [`Self::neighbours`] yields every point within two cells in each
/// axis. A point farther away is more than 2·min_spacing off in one coordinate (less rounding far below that),
/// so the spacing check would pass it anyway: the accept/reject decisions, and so the layout, are those of
/// checking every point. Points of a cell form a linked list (`head` per cell, `next` per point).
struct SpacingGrid {
    origin: [Real; 2],
    cell: Real,
    /// Cells per axis; 0 when `min_spacing` is 0 and no point can be too close.
    dims: [usize; 2],
    head: Vec<usize>,
    next: Vec<usize>,
}

const EMPTY: usize = usize::MAX;

/// Cells per axis at most: the grid takes at most 512² words.
const MAX_CELLS_PER_AXIS: usize = 512;

impl SpacingGrid {
    fn new(lo: [Real; 2], hi: [Real; 2], min_spacing: Real, count: usize) -> Self {
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(0.0);
        let cell = min_spacing.max(extent / MAX_CELLS_PER_AXIS as Real);
        let dims = if min_spacing > 0.0 {
            let per_axis = |k: usize| ((hi[k] - lo[k]).max(0.0) / cell).floor() as usize + 1;
            [per_axis(0), per_axis(1)]
        } else {
            [0, 0]
        };
        Self {
            origin: lo,
            cell,
            dims,
            head: vec![EMPTY; dims[0] * dims[1]],
            next: Vec::with_capacity(if dims[0] == 0 { 0 } else { count }),
        }
    }

    /// The cell of `p`, clamped into the grid (a point on the far edge lies in the last cell).
    fn cell_of(&self, p: [Real; 2]) -> [usize; 2] {
        let index = |k: usize| {
            let i = ((p[k] - self.origin[k]) / self.cell).floor();
            (i.max(0.0) as usize).min(self.dims[k] - 1)
        };
        [index(0), index(1)]
    }

    fn insert(&mut self, p: [Real; 2], index: usize) {
        if self.dims[0] == 0 {
            return;
        }
        let [i, j] = self.cell_of(p);
        let cell = j * self.dims[0] + i;
        self.next.push(self.head[cell]);
        self.head[cell] = index;
    }

    /// The indices of the placed points within two cells of `p`'s.
    fn neighbours(&self, p: [Real; 2]) -> impl Iterator<Item = usize> + '_ {
        let (cells_i, cells_j) = if self.dims[0] == 0 {
            (0..0, 0..0)
        } else {
            let [i, j] = self.cell_of(p);
            (
                i.saturating_sub(2)..(i + 3).min(self.dims[0]),
                j.saturating_sub(2)..(j + 3).min(self.dims[1]),
            )
        };
        cells_j
            .flat_map(move |j| cells_i.clone().map(move |i| j * self.dims[0] + i))
            .flat_map(move |cell| {
                let mut at = self.head[cell];
                std::iter::from_fn(move || {
                    (at != EMPTY).then(|| {
                        let point = at;
                        at = self.next[point];
                        point
                    })
                })
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Pose2;
    use crate::config::{LandmarkLayout, Obstacle};
    use rand::SeedableRng;

    /// The placement before the grid: every candidate checked against every placed point.
    fn random_checking_all(
        config: &WorldConfig,
        world: &World,
        rng: &mut ChaCha12Rng,
        count: usize,
        min_spacing: Real,
        margin: Real,
    ) -> Result<Vec<[Real; 2]>, usize> {
        let lo = [config.arena_min[0] + margin, config.arena_min[1] + margin];
        let hi = [config.arena_max[0] - margin, config.arena_max[1] - margin];
        let spacing2 = min_spacing * min_spacing;
        let mut points: Vec<[Real; 2]> = Vec::new();
        for _ in 0..count * ATTEMPTS_PER_LANDMARK {
            if points.len() == count {
                break;
            }
            let p = [
                lo[0] + (hi[0] - lo[0]) * rng.random::<Real>(),
                lo[1] + (hi[1] - lo[1]) * rng.random::<Real>(),
            ];
            let spaced = points
                .iter()
                .all(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) >= spacing2);
            if spaced && world.obstacle_containing(p).is_none() {
                points.push(p);
            }
        }
        if points.len() < count {
            Err(points.len())
        } else {
            Ok(points)
        }
    }

    #[test]
    fn the_spacing_grid_places_exactly_what_checking_every_point_places() {
        let world_config = |half: Real| WorldConfig {
            arena_min: [-half, -half * 0.6],
            arena_max: [half, half],
            obstacles: vec![Obstacle::Circle {
                center: [0.3 * half, 0.0],
                radius: 0.2 * half,
            }],
            landmarks: LandmarkLayout::List(vec![]),
        };
        let mut cases = 0;
        for half in [2.0, 7.0, 400.0] {
            let config = world_config(half);
            let world = World::new(&config, 0.1, Pose2::new(-0.9 * half, 0.0, 0.0));
            for (count, spacing) in [
                (50, 0.0),
                (300, 1e-9),
                (200, 0.2),
                (400, 0.5),
                (120, half / 8.0),
                (60, half),
            ] {
                for seed in 0..3 {
                    let mut a = ChaCha12Rng::seed_from_u64(seed);
                    let mut b = ChaCha12Rng::seed_from_u64(seed);
                    let grid = random(&config, &world, &mut a, count, spacing, 0.05);
                    let all = random_checking_all(&config, &world, &mut b, count, spacing, 0.05);
                    match (grid, all) {
                        (Ok(g), Ok(e)) => {
                            assert_eq!(g, e, "half {half} count {count} spacing {spacing}");
                            cases += 1;
                        }
                        (Err(SimError::LandmarkPlacement { placed, .. }), Err(e)) => {
                            assert_eq!(placed, e)
                        }
                        (g, e) => panic!(
                            "{half} {count} {spacing}: {:?} vs {e:?}",
                            g.map(|g| g.len())
                        ),
                    }
                }
            }
        }
        assert!(cases > 20, "{cases} successful layouts compared");
    }

    #[test]
    fn ring_band_puts_half_the_landmarks_inside_and_half_outside_within_the_band() {
        let (c, radius) = ([0.0, 10.0], 10.0);
        let points = ring_band(3, c, radius, 20, [0.5, 5.0]);
        assert_eq!(points.len(), 20);
        for (i, p) in points.iter().enumerate() {
            let r = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt();
            let d = r - radius;
            if i % 2 == 0 {
                assert!((-5.0..=-0.5).contains(&d), "landmark {i} inside: {d}");
            } else {
                assert!((0.5..=5.0).contains(&d), "landmark {i} outside: {d}");
            }
        }
        assert_eq!(points, ring_band(3, c, radius, 20, [0.5, 5.0]));
        assert_ne!(points, ring_band(4, c, radius, 20, [0.5, 5.0]));
    }

    #[test]
    fn boundary_of_the_course_arena_puts_tags_on_corners_and_midpoints() {
        let points = boundary([0.0, 0.0], [1.5, 1.5], 8, 0.0);
        let expected = [
            [0.0, 0.0],
            [0.75, 0.0],
            [1.5, 0.0],
            [1.5, 0.75],
            [1.5, 1.5],
            [0.75, 1.5],
            [0.0, 1.5],
            [0.0, 0.75],
        ];
        for (p, e) in points.iter().zip(expected.iter()) {
            assert!(
                (p[0] - e[0]).abs() < 1e-12 && (p[1] - e[1]).abs() < 1e-12,
                "{p:?} vs {e:?}"
            );
        }
    }

    #[test]
    fn boundary_respects_the_inset() {
        for p in boundary([-1.0, 0.0], [3.0, 2.0], 13, 0.25) {
            let on_x_side = (p[0] - -0.75).abs() < 1e-12 || (p[0] - 2.75).abs() < 1e-12;
            let on_y_side = (p[1] - 0.25).abs() < 1e-12 || (p[1] - 1.75).abs() < 1e-12;
            assert!(
                on_x_side || on_y_side,
                "{p:?} is not on the inset rectangle"
            );
            assert!((-0.75..=2.75).contains(&p[0]) && (0.25..=1.75).contains(&p[1]));
        }
    }
}
