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
    for _ in 0..attempts {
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
        return Err(SimError::LandmarkPlacement {
            count,
            placed: points.len(),
            min_spacing,
            attempts,
        });
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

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
