//! Plans and the controller that executes them.
//!
//! A plan is compiled once, from the start pose, into a sequence of legs: *go to* a point (closed loop on the
//! pose the caller supplies each step — the estimate or the truth, the harness decides) or *drive* a fixed
//! (v, ω) for a time (open loop). Legs are generated as the controller reaches them, from one stored lap, so a
//! plan's memory does not grow with its laps (a run of 2³² − 1 laps is bounded by the caller's step count). The
//! controller's only state is which leg is current and how much of a timed leg is left.

mod controller;
mod legs;

pub use controller::Controller;

use crate::Real;
use crate::config::Rule;

/// The most points a waypoint plan may list (each is a leg per lap; far beyond any hand-written route).
pub const MAX_WAYPOINTS: usize = 100_000;

/// The most segments a schedule may list.
pub const MAX_SEGMENTS: usize = 100_000;

/// How a square turns at its corners.
#[derive(Clone, Debug, PartialEq)]
pub enum CornerStyle {
    /// Stop at the corner and turn on the spot.
    RotateInPlace,
    /// Cut the corner with a circular arc of `radius` metres, tangent to both sides (radius <= side / 2).
    Round { radius: Real },
}

/// A constant command held for `duration` seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub v: Real,
    pub omega: Real,
    pub duration: Real,
}

/// What to drive.
#[derive(Clone, Debug, PartialEq)]
pub enum Plan {
    /// A square of `side` metres, `laps` times, starting at the start pose with the first side along the start
    /// heading, turning left when `counter_clockwise`; it ends back at the start point.
    Square {
        side: Real,
        laps: u32,
        corners: CornerStyle,
        counter_clockwise: bool,
    },
    /// A regular octagon of `side` metres (turning π/4 at each corner, on the spot), otherwise as the square.
    Octagon {
        side: Real,
        laps: u32,
        counter_clockwise: bool,
    },
    /// Constant (v, ω) for `duration` seconds: a circle of radius v/ω, open loop.
    Circle {
        v: Real,
        omega: Real,
        duration: Real,
    },
    /// Visit `points` in order; with `laps` > 1 the list is driven again from its first point (a closed
    /// loop), `laps` times in all. It ends at the last point.
    Waypoints { points: Vec<[Real; 2]>, laps: u32 },
    /// The segments in order, open loop.
    Schedule { segments: Vec<Segment> },
}

/// What the controller may command, and how close counts as arrived at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Largest forward speed, m/s.
    pub v_max: Real,
    /// Largest turn rate, rad/s.
    pub omega_max: Real,
    /// A point is reached when the supplied pose is within this distance, metres.
    pub goal_tolerance: Real,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
}

impl Plan {
    /// Checks that every point the plan drives to, laid out from `start`, leaves a robot of `robot_radius`
    /// inside the arena `[arena_min, arena_max]`: waypoints, and the vertices of squares and octagons (their
    /// rounded corners stay inside). A point the robot cannot reach would hold it against a wall until the leg's
    /// time budget runs out. Open-loop plans (circle, schedule) are not checked. Call it after
    /// [`Controller::new`] accepted the plan.
    pub fn check_inside_arena(
        &self,
        start: crate::Pose2,
        arena_min: [Real; 2],
        arena_max: [Real; 2],
        robot_radius: Real,
    ) -> Result<(), PlanError> {
        legs::check_inside(self, start, arena_min, arena_max, robot_radius)
    }
}

/// One broken plan rule: the field (as the simulator spells it: `plan.segments[2].omega`, `limits.v_max`), the value
/// found, the rule, and the field a bound of the rule comes from (`limits.v_max` for a speed).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanViolation {
    pub field: String,
    pub value: Real,
    pub rule: Rule,
    pub bound_from: Option<&'static str>,
}

impl Plan {
    /// Every broken field rule of the plan and the limits, in field order: the one statement of the plan's rules
    /// (the controller refuses a plan with the first; a front end reports them all at its own keys). The count
    /// limits ([`MAX_WAYPOINTS`], [`MAX_SEGMENTS`]) and reachability inside the arena are checked apart.
    pub fn violations(&self, limits: &Limits) -> Vec<PlanViolation> {
        let mut out = Vec::new();
        let mut check =
            |field: String, value: Real, rule: Rule, bound_from: Option<&'static str>| {
                if !rule.holds(value) {
                    out.push(PlanViolation {
                        field,
                        value,
                        rule,
                        bound_from,
                    });
                }
            };
        check("limits.v_max".into(), limits.v_max, Rule::Positive, None);
        check(
            "limits.omega_max".into(),
            limits.omega_max,
            Rule::Positive,
            None,
        );
        check(
            "limits.goal_tolerance".into(),
            limits.goal_tolerance,
            Rule::Positive,
            None,
        );
        let laps = |laps: u32| Real::from(laps);
        let drive =
            |prefix: &str,
             g: &Segment,
             check: &mut dyn FnMut(String, Real, Rule, Option<&'static str>)| {
                check(
                    format!("{prefix}v"),
                    g.v,
                    Rule::MagnitudeAtMost(limits.v_max),
                    Some("limits.v_max"),
                );
                check(
                    format!("{prefix}omega"),
                    g.omega,
                    Rule::MagnitudeAtMost(limits.omega_max),
                    Some("limits.omega_max"),
                );
                check(
                    format!("{prefix}duration"),
                    g.duration,
                    Rule::NonNegative,
                    None,
                );
            };
        match self {
            Plan::Square {
                side,
                laps: n,
                corners,
                ..
            } => {
                check("plan.side".into(), *side, Rule::Positive, None);
                check("plan.laps".into(), laps(*n), Rule::AtLeast(1.0), None);
                if let CornerStyle::Round { radius } = corners {
                    let half = if side.is_finite() && *side > 0.0 {
                        0.5 * side
                    } else {
                        Real::INFINITY
                    };
                    check(
                        "plan.corners.radius".into(),
                        *radius,
                        Rule::PositiveUpTo(half),
                        Some("plan.side"),
                    );
                }
            }
            Plan::Octagon { side, laps: n, .. } => {
                check("plan.side".into(), *side, Rule::Positive, None);
                check("plan.laps".into(), laps(*n), Rule::AtLeast(1.0), None);
            }
            Plan::Circle { v, omega, duration } => drive(
                "plan.",
                &Segment {
                    v: *v,
                    omega: *omega,
                    duration: *duration,
                },
                &mut check,
            ),
            Plan::Waypoints { points, laps: n } => {
                check("plan.laps".into(), laps(*n), Rule::AtLeast(1.0), None);
                check(
                    "plan.points".into(),
                    points.len() as Real,
                    Rule::AtLeast(1.0),
                    None,
                );
                for (i, p) in points.iter().enumerate() {
                    for (k, v) in p.iter().enumerate() {
                        check(format!("plan.points[{i}][{k}]"), *v, Rule::Finite, None);
                    }
                }
            }
            Plan::Schedule { segments } => {
                check(
                    "plan.segments".into(),
                    segments.len() as Real,
                    Rule::AtLeast(1.0),
                    None,
                );
                for (i, g) in segments.iter().enumerate() {
                    drive(&format!("plan.segments[{i}]."), g, &mut check);
                }
            }
        }
        out
    }
}

impl PlanError {
    /// The error for a broken rule, as the controller reports it: `field: value rule`.
    pub fn from_violation(v: &PlanViolation) -> Self {
        let bound = v.bound_from.map(|b| format!(" ({b})")).unwrap_or_default();
        PlanError::invalid(
            &v.field,
            format!("{} {}{bound}", v.value, v.rule.describe(1.0)),
        )
    }

    fn invalid(field: &str, reason: impl Into<String>) -> Self {
        PlanError::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
