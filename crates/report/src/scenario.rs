//! `scenario.toml`: kept as text for the page, and the world's walls, obstacles and listed landmarks read for the
//! figures. The scenario is an input, not a result file: its schema lives in the scenario crate, which the report
//! does not depend on, so the few keys read here are named in [`crate::keys::scenario`].

use std::path::Path;

use crate::error::{Problem, ReportError};
use crate::input::read_text;
use crate::keys::scenario as k;

/// `scenario.toml`: parsed to check it is TOML, and kept as text for the report.
pub struct ScenarioFile {
    pub text: String,
    pub description: Option<String>,
    /// The simulated world's walls and obstacles (data sets have none).
    pub world: Option<World>,
}

/// Walls and obstacles of a simulated world, for drawing.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    /// Lower-left and upper-right corners of the arena.
    pub arena: Option<([f64; 2], [f64; 2])>,
    pub obstacles: Vec<Obstacle>,
    /// True landmark positions by id, when the scenario lists them (`layout = "list"`).
    pub landmarks: Vec<(u64, [f64; 2])>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Obstacle {
    Box {
        center: [f64; 2],
        half_extents: [f64; 2],
        angle_rad: f64,
    },
    Circle {
        center: [f64; 2],
        radius: f64,
    },
}

impl Obstacle {
    /// The outline as a closed polygon.
    pub fn outline(&self) -> Vec<(f64, f64)> {
        match *self {
            Obstacle::Box {
                center: [cx, cy],
                half_extents: [hx, hy],
                angle_rad,
            } => {
                let (s, c) = angle_rad.sin_cos();
                [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
                    .iter()
                    .map(|&(u, v)| (cx + c * u - s * v, cy + s * u + c * v))
                    .collect()
            }
            Obstacle::Circle {
                center: [cx, cy],
                radius,
            } => (0..48)
                .map(|i| {
                    let t = std::f64::consts::TAU * f64::from(i) / 48.0;
                    (cx + radius * t.cos(), cy + radius * t.sin())
                })
                .collect(),
        }
    }
}

fn toml_error(
    path: &Path,
    key: String,
    expected: &'static str,
    found: Option<&toml::Value>,
) -> ReportError {
    ReportError::Key {
        path: path.to_path_buf(),
        key,
        problem: match found {
            None => Problem::Missing,
            Some(v) => Problem::WrongType {
                expected,
                found: v.to_string(),
            },
        },
    }
}

fn toml_number(path: &Path, key: &str, v: Option<&toml::Value>) -> Result<f64, ReportError> {
    match v {
        Some(toml::Value::Float(x)) if x.is_finite() => Ok(*x),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        other => Err(toml_error(path, key.to_string(), "a finite number", other)),
    }
}

fn toml_pair(path: &Path, key: &str, v: Option<&toml::Value>) -> Result<[f64; 2], ReportError> {
    match v.and_then(|v| v.as_array()) {
        Some(a) if a.len() == 2 => Ok([
            toml_number(path, &format!("{key}[0]"), a.first())?,
            toml_number(path, &format!("{key}[1]"), a.get(1))?,
        ]),
        _ => Err(toml_error(
            path,
            key.to_string(),
            "an array of two numbers",
            v,
        )),
    }
}

fn read_world(path: &Path, w: &toml::Value) -> Result<World, ReportError> {
    let key = |name: &str| format!("{}.{name}", k::WORLD);
    let arena = match (w.get(k::ARENA_MIN), w.get(k::ARENA_MAX)) {
        (None, None) => None,
        (a, b) => Some((
            toml_pair(path, &key(k::ARENA_MIN), a)?,
            toml_pair(path, &key(k::ARENA_MAX), b)?,
        )),
    };
    let mut obstacles = Vec::new();
    if let Some(list) = w.get(k::OBSTACLES) {
        let list = list
            .as_array()
            .ok_or_else(|| toml_error(path, key(k::OBSTACLES), "an array of tables", Some(list)))?;
        for (i, o) in list.iter().enumerate() {
            let at = |name: &str| format!("{}.{}[{i}].{name}", k::WORLD, k::OBSTACLES);
            let obstacle = match o.get(k::KIND).and_then(|v| v.as_str()) {
                Some(k::BOX) => Obstacle::Box {
                    center: toml_pair(path, &at(k::CENTER), o.get(k::CENTER))?,
                    half_extents: toml_pair(path, &at(k::HALF_EXTENTS), o.get(k::HALF_EXTENTS))?,
                    angle_rad: match o.get(k::ANGLE_DEG) {
                        None => 0.0,
                        v => toml_number(path, &at(k::ANGLE_DEG), v)?.to_radians(),
                    },
                },
                Some(k::CIRCLE) => Obstacle::Circle {
                    center: toml_pair(path, &at(k::CENTER), o.get(k::CENTER))?,
                    radius: toml_number(path, &at(k::RADIUS), o.get(k::RADIUS))?,
                },
                _ => {
                    return Err(toml_error(
                        path,
                        at(k::KIND),
                        "\"box\" or \"circle\"",
                        o.get(k::KIND),
                    ));
                }
            };
            obstacles.push(obstacle);
        }
    }
    Ok(World {
        arena,
        obstacles,
        landmarks: read_listed_landmarks(path, w)?,
    })
}

/// The true positions of a `list` layout: ids are 0, 1, … unless `ids` is given (as the harness reads it).
fn read_listed_landmarks(
    path: &Path,
    w: &toml::Value,
) -> Result<Vec<(u64, [f64; 2])>, ReportError> {
    let Some(l) = w.get(k::LANDMARKS) else {
        return Ok(Vec::new());
    };
    if l.get(k::LAYOUT).and_then(|v| v.as_str()) != Some(k::LIST) {
        return Ok(Vec::new());
    }
    let key = |name: &str| format!("{}.{}.{name}", k::WORLD, k::LANDMARKS);
    let points = l.get(k::POINTS);
    let points = points
        .and_then(|p| p.as_array())
        .ok_or_else(|| toml_error(path, key(k::POINTS), "an array of [x, y] pairs", points))?;
    let ids: Vec<u64> = match l.get(k::IDS) {
        None => (0..points.len() as u64).collect(),
        Some(v) => {
            let ids = v.as_array().filter(|a| a.len() == points.len());
            let ids = ids.and_then(|a| {
                a.iter()
                    .map(|i| u64::try_from(i.as_integer()?).ok())
                    .collect()
            });
            ids.ok_or_else(|| {
                toml_error(
                    path,
                    key(k::IDS),
                    "one non-negative integer id per point",
                    Some(v),
                )
            })?
        }
    };
    ids.into_iter()
        .zip(points)
        .enumerate()
        .map(|(i, (id, p))| {
            Ok((
                id,
                toml_pair(path, &format!("{}[{i}]", key(k::POINTS)), Some(p))?,
            ))
        })
        .collect()
}

impl ScenarioFile {
    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let text = read_text(path)?;
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ReportError::Toml {
                path: path.to_path_buf(),
                message: e.to_string().trim_end().to_string(),
            })?;
        let string = |key: &str| table.get(key).and_then(|v| v.as_str()).map(str::to_string);
        let world = match table.get(k::WORLD) {
            None => None,
            Some(w) => Some(read_world(path, w)?),
        };
        Ok(Self {
            description: string(k::DESCRIPTION),
            text,
            world,
        })
    }
}
