//! The sensor: which landmarks are visible from a pose, and their noisy, sometimes missed, sometimes
//! cluttered measurements.

use crate::config::{Landmark, MeasurementKind, SensorConfig};
use crate::world::World;
use crate::{Pose2, Real, wrap_angle};
use rand::RngExt;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha12Rng;
use rand_distr::{Distribution, Poisson, StandardNormal};

/// One measured quantity, in the robot frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Measurement {
    /// Range (m) and bearing (rad, wrapped to (−π, π], counter-clockwise from the robot's heading).
    RangeBearing { range: Real, bearing: Real },
    /// Position in the robot frame: x ahead, y to the left.
    Cartesian { x: Real, y: Real },
}

/// What the filter receives: a measurement and, with known association, the landmark id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    pub id: Option<u32>,
    pub z: Measurement,
}

/// The truth behind a detection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectionSource {
    Landmark(u32),
    Clutter,
}

/// The detections of one scan.
/// `sources[i]` is the truth label of `detections[i]`: the harness keeps it for scoring and never gives it to the filter.
///
/// Order: with ids reported, landmarks by increasing id, then clutter; anonymous detections are shuffled
/// with the detection-order stream, so their position in the list says nothing about what they are.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Scan {
    pub detections: Vec<Detection>,
    pub sources: Vec<DetectionSource>,
}

/// The sensor's random streams.
pub(crate) struct SensorStreams {
    pub sensor: ChaCha12Rng,
    pub clutter: ChaCha12Rng,
    pub order: ChaCha12Rng,
}

/// Per-landmark draws of one scan. Drawn for every landmark, seen or not, so that the noise a landmark gets
/// does not depend on which others are visible, on `p_detect` or on the sensor's geometry.
struct Draws {
    detect: Real,
    noise: [Real; 2],
}

impl SensorStreams {
    fn draws(&mut self, noise_free: bool) -> Draws {
        if noise_free {
            return Draws {
                detect: 0.0,
                noise: [0.0; 2],
            };
        }
        let detect = self.sensor.random::<Real>();
        let noise = [
            StandardNormal.sample(&mut self.sensor),
            StandardNormal.sample(&mut self.sensor),
        ];
        Draws { detect, noise }
    }
}

/// The true range and bearing of `point` seen from `pose`, if the sensor's range and field of view admit it.
pub(crate) fn in_field_of_view(
    config: &SensorConfig,
    pose: Pose2,
    point: [Real; 2],
) -> Option<(Real, Real)> {
    let (dx, dy) = (point[0] - pose.x, point[1] - pose.y);
    let range = dx.hypot(dy);
    let bearing = wrap_angle(dy.atan2(dx) - pose.theta);
    let in_range = range >= config.min_range && range <= config.max_range;
    (in_range && bearing.abs() <= 0.5 * config.fov).then_some((range, bearing))
}

/// One scan from the true `pose`. `landmarks` must be sorted by id.
pub(crate) fn scan(
    config: &SensorConfig,
    noise_free: bool,
    pose: Pose2,
    landmarks: &[Landmark],
    world: &World,
    streams: &mut SensorStreams,
) -> Scan {
    let mut seen: Vec<(Detection, DetectionSource)> = Vec::new();
    for landmark in landmarks {
        let draws = streams.draws(noise_free);
        let Some((range, bearing)) = in_field_of_view(config, pose, landmark.position) else {
            continue;
        };
        let detected = noise_free || draws.detect < config.p_detect;
        if !detected || !world.line_of_sight([pose.x, pose.y], landmark.position) {
            continue;
        }
        let z = measure(config, pose, landmark.position, range, bearing, draws.noise);
        let id = config.report_ids.then_some(landmark.id);
        seen.push((Detection { id, z }, DetectionSource::Landmark(landmark.id)));
    }
    if !noise_free && config.clutter_rate > 0.0 {
        add_clutter(config, &mut streams.clutter, &mut seen);
    }
    if !config.report_ids {
        seen.shuffle(&mut streams.order);
    }
    let (detections, sources) = seen.into_iter().unzip();
    Scan {
        detections,
        sources,
    }
}

/// The noisy measurement of a landmark at `point`, true `range` and `bearing`, with standard-normal draws
/// `noise`.
fn measure(
    config: &SensorConfig,
    pose: Pose2,
    point: [Real; 2],
    range: Real,
    bearing: Real,
    noise: [Real; 2],
) -> Measurement {
    match config.kind {
        MeasurementKind::RangeBearing => {
            let sigma_range = config.sigma_range0 + config.k_range * range;
            Measurement::RangeBearing {
                range: range + sigma_range * noise[0],
                bearing: wrap_angle(bearing + config.sigma_bearing * noise[1]),
            }
        }
        MeasurementKind::Cartesian => {
            // z = R(θ)ᵀ (m − p)
            let (dx, dy) = (point[0] - pose.x, point[1] - pose.y);
            let (s, c) = pose.theta.sin_cos();
            Measurement::Cartesian {
                x: c * dx + s * dy + config.sigma_xy * noise[0],
                y: -s * dx + c * dy + config.sigma_xy * noise[1],
            }
        }
    }
}

/// Appends a Poisson(clutter_rate) number of false detections, uniform in bearing over the field of view and
/// in range over `[min_range, max_range]`.
fn add_clutter(
    config: &SensorConfig,
    rng: &mut ChaCha12Rng,
    seen: &mut Vec<(Detection, DetectionSource)>,
) {
    let Ok(poisson) = Poisson::new(config.clutter_rate) else {
        return;
    };
    let count: Real = poisson.sample(rng);
    for _ in 0..count as usize {
        let range = config.min_range + (config.max_range - config.min_range) * rng.random::<Real>();
        let bearing = wrap_angle(config.fov * (rng.random::<Real>() - 0.5));
        let z = match config.kind {
            MeasurementKind::RangeBearing => Measurement::RangeBearing { range, bearing },
            MeasurementKind::Cartesian => Measurement::Cartesian {
                x: range * bearing.cos(),
                y: range * bearing.sin(),
            },
        };
        seen.push((Detection { id: None, z }, DetectionSource::Clutter));
    }
}
