//! Errors of building a simulator. Every message names the configuration field at fault.

use crate::Real;
use std::fmt;

/// Which pose a start-position error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseSource {
    /// The configured μ0.
    Configured,
    /// The true start drawn from N(μ0, Σ0).
    Drawn,
}

impl fmt::Display for PoseSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PoseSource::Configured => "robot.initial_pose",
            PoseSource::Drawn => {
                "the true initial pose drawn from N(robot.initial_pose, robot.initial_cov)"
            }
        })
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("{field}: {reason}")]
    InvalidValue { field: String, reason: String },
    #[error("world.landmarks: the landmark set is empty")]
    NoLandmarks,
    #[error("world.landmarks: id {id} appears more than once")]
    DuplicateLandmarkId { id: u32 },
    #[error("world.landmarks: landmark {id} at ({x}, {y}) is outside the arena")]
    LandmarkOutsideArena { id: u32, x: Real, y: Real },
    #[error(
        "world.landmarks: landmark {id} at ({x}, {y}) is inside obstacle {obstacle} and could never be seen"
    )]
    LandmarkInsideObstacle {
        id: u32,
        x: Real,
        y: Real,
        obstacle: usize,
    },
    #[error(
        "world.landmarks: placed only {placed} of {count} random landmarks (min_spacing {min_spacing}, clear of \
         obstacles) in {attempts} attempts; lower the count or the spacing"
    )]
    LandmarkPlacement {
        count: usize,
        placed: usize,
        min_spacing: Real,
        attempts: usize,
    },
    #[error("{which} ({x}, {y}) is inside obstacle {obstacle}")]
    StartInsideObstacle {
        which: PoseSource,
        x: Real,
        y: Real,
        obstacle: usize,
    },
    #[error("{which} ({x}, {y}): the robot (radius {radius}) overlaps obstacle {obstacle}")]
    StartOverlapsObstacle {
        which: PoseSource,
        x: Real,
        y: Real,
        radius: Real,
        obstacle: usize,
    },
    #[error("{which} ({x}, {y}): the robot (radius {radius}) does not fit inside the arena")]
    StartOutsideArena {
        which: PoseSource,
        x: Real,
        y: Real,
        radius: Real,
    },
    #[error("robot.initial_cov is not a symmetric positive semi-definite matrix: {reason}")]
    InitialCovNotPsd { reason: String },
}
