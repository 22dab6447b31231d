//! Compiling a [`Plan`] into legs.

use super::{CornerStyle, Limits, Plan, PlanError, Segment};
use crate::{Pose2, Real, wrap_angle};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// Heading errors above this (radians) are turned away on the spot before driving on.
pub(crate) const ROTATE_IN_PLACE_ABOVE: Real = 0.15;

/// One piece of a compiled plan.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Leg {
    /// Drive to `goal`, closed loop. With `stop` the robot slows down to arrive; without it passes through.
    GoTo { goal: [Real; 2], stop: bool },
    /// Hold (v, ω) for `duration` seconds, open loop.
    Drive {
        v: Real,
        omega: Real,
        duration: Real,
    },
}

pub(crate) fn compile(plan: &Plan, start: Pose2, limits: &Limits) -> Result<Vec<Leg>, PlanError> {
    check_limits(limits)?;
    match plan {
        Plan::Square {
            side,
            laps,
            corners,
            counter_clockwise,
        } => {
            check_positive("plan.side", *side)?;
            check_laps(*laps)?;
            let vertices = polygon(start, *side, FRAC_PI_2, 4, *laps, *counter_clockwise);
            match corners {
                CornerStyle::RotateInPlace => Ok(stop_at_every_vertex(&vertices)),
                CornerStyle::Round { radius } => {
                    check_positive("plan.corners.radius", *radius)?;
                    if *radius > 0.5 * side {
                        return Err(PlanError::invalid(
                            "plan.corners.radius",
                            format!("{radius} must not exceed half the side ({})", 0.5 * side),
                        ));
                    }
                    Ok(rounded(&vertices, *radius, limits))
                }
            }
        }
        Plan::Octagon {
            side,
            laps,
            counter_clockwise,
        } => {
            check_positive("plan.side", *side)?;
            check_laps(*laps)?;
            Ok(stop_at_every_vertex(&polygon(
                start,
                *side,
                FRAC_PI_4,
                8,
                *laps,
                *counter_clockwise,
            )))
        }
        Plan::Circle { v, omega, duration } => Ok(vec![drive(
            &Segment {
                v: *v,
                omega: *omega,
                duration: *duration,
            },
            "plan",
            limits,
        )?]),
        Plan::Waypoints { points, laps } => {
            check_laps(*laps)?;
            if points.is_empty() {
                return Err(PlanError::invalid(
                    "plan.points",
                    "needs at least one point",
                ));
            }
            if let Some(i) = points
                .iter()
                .position(|p| !(p[0].is_finite() && p[1].is_finite()))
            {
                return Err(PlanError::invalid(
                    &format!("plan.points[{i}]"),
                    "must be finite",
                ));
            }
            let route: Vec<[Real; 2]> = std::iter::once(start.position())
                .chain((0..*laps).flat_map(|_| points.iter().copied()))
                .collect();
            Ok(waypoint_legs(&route, start.theta))
        }
        Plan::Schedule { segments } => segments
            .iter()
            .enumerate()
            .map(|(i, s)| drive(s, &format!("plan.segments[{i}]"), limits))
            .collect(),
    }
}

/// The vertices of a regular polygon walked `laps` times: the start point, then one vertex per side, each
/// side turning `turn` from the previous one (left when counter-clockwise), the first along the start heading.
fn polygon(
    start: Pose2,
    side: Real,
    turn: Real,
    sides: u32,
    laps: u32,
    ccw: bool,
) -> Vec<[Real; 2]> {
    let turn = if ccw { turn } else { -turn };
    let mut vertices = vec![start.position()];
    let mut heading = start.theta;
    let mut p = start.position();
    for _ in 0..laps {
        for k in 0..sides {
            p = [p[0] + side * heading.cos(), p[1] + side * heading.sin()];
            heading += turn;
            // Close each lap exactly on the start point instead of on accumulated rounding.
            let closing = k + 1 == sides;
            vertices.push(if closing { start.position() } else { p });
            if closing {
                p = start.position();
                heading = start.theta;
            }
        }
    }
    vertices
}

fn stop_at_every_vertex(vertices: &[[Real; 2]]) -> Vec<Leg> {
    vertices[1..]
        .iter()
        .map(|&goal| Leg::GoTo { goal, stop: true })
        .collect()
}

/// Legs along a route (its first point is the start): stop where the route turns by more than the
/// rotate-in-place threshold, and at its end; pass through elsewhere.
fn waypoint_legs(route: &[[Real; 2]], start_heading: Real) -> Vec<Leg> {
    let mut legs = Vec::with_capacity(route.len());
    let mut heading = start_heading;
    for i in 1..route.len() {
        let incoming = direction(route[i - 1], route[i]).unwrap_or(heading);
        heading = incoming;
        let stop = match route.get(i + 1).and_then(|&next| direction(route[i], next)) {
            Some(outgoing) => wrap_angle(outgoing - incoming).abs() > ROTATE_IN_PLACE_ABOVE,
            None => i + 1 == route.len(),
        };
        legs.push(Leg::GoTo {
            goal: route[i],
            stop,
        });
    }
    legs
}

/// Straight legs between tangent points and open-loop arcs of `radius` at every interior vertex; the route
/// ends with a stop on its last vertex.
fn rounded(vertices: &[[Real; 2]], radius: Real, limits: &Limits) -> Vec<Leg> {
    let mut legs = Vec::new();
    let speed = limits.v_max.min(limits.omega_max * radius);
    for i in 1..vertices.len() - 1 {
        let (Some(a), Some(b)) = (
            direction(vertices[i - 1], vertices[i]),
            direction(vertices[i], vertices[i + 1]),
        ) else {
            continue;
        };
        let turn = wrap_angle(b - a);
        let tangent = radius * (0.5 * turn.abs()).tan();
        let entry = [
            vertices[i][0] - tangent * a.cos(),
            vertices[i][1] - tangent * a.sin(),
        ];
        legs.push(Leg::GoTo {
            goal: entry,
            stop: false,
        });
        let length = radius * turn.abs();
        if length > 0.0 {
            legs.push(Leg::Drive {
                v: speed,
                omega: turn.signum() * speed / radius,
                duration: length / speed,
            });
        }
    }
    if let Some(&last) = vertices.last() {
        legs.push(Leg::GoTo {
            goal: last,
            stop: true,
        });
    }
    legs
}

fn direction(from: [Real; 2], to: [Real; 2]) -> Option<Real> {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    (dx != 0.0 || dy != 0.0).then(|| dy.atan2(dx))
}

fn drive(segment: &Segment, field: &str, limits: &Limits) -> Result<Leg, PlanError> {
    let Segment { v, omega, duration } = *segment;
    let slack = 1.0 + 1e-12;
    if !(v.is_finite() && v.abs() <= limits.v_max * slack) {
        return Err(PlanError::invalid(
            &format!("{field}.v"),
            format!("{v} exceeds limits.v_max ({})", limits.v_max),
        ));
    }
    if !(omega.is_finite() && omega.abs() <= limits.omega_max * slack) {
        return Err(PlanError::invalid(
            &format!("{field}.omega"),
            format!("{omega} exceeds limits.omega_max ({})", limits.omega_max),
        ));
    }
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(PlanError::invalid(
            &format!("{field}.duration"),
            format!("{duration} must be >= 0 seconds"),
        ));
    }
    Ok(Leg::Drive { v, omega, duration })
}

fn check_limits(limits: &Limits) -> Result<(), PlanError> {
    check_positive("limits.v_max", limits.v_max)?;
    check_positive("limits.omega_max", limits.omega_max)?;
    check_positive("limits.goal_tolerance", limits.goal_tolerance)
}

fn check_positive(field: &str, value: Real) -> Result<(), PlanError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PlanError::invalid(
            field,
            format!("{value} must be positive"),
        ))
    }
}

fn check_laps(laps: u32) -> Result<(), PlanError> {
    if laps == 0 {
        Err(PlanError::invalid("plan.laps", "must be >= 1"))
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_vertices_follow_the_start_heading_and_close_each_lap() {
        let start = Pose2::new(1.0, 2.0, FRAC_PI_2);
        let v = polygon(start, 0.5, FRAC_PI_2, 4, 2, true);
        assert_eq!(v.len(), 9);
        let expected = [[1.0, 2.0], [1.0, 2.5], [0.5, 2.5], [0.5, 2.0], [1.0, 2.0]];
        for (p, e) in v.iter().zip(expected.iter().chain(expected[1..].iter())) {
            assert!(
                (p[0] - e[0]).abs() < 1e-12 && (p[1] - e[1]).abs() < 1e-12,
                "{p:?} vs {e:?}"
            );
        }
        let cw = polygon(start, 0.5, FRAC_PI_2, 4, 1, false);
        assert!(
            (cw[2][0] - 1.5).abs() < 1e-12,
            "clockwise turns right: {cw:?}"
        );
    }

    #[test]
    fn octagon_is_regular_and_closed() {
        let side = 1.0 / (1.0 + 2f64.sqrt());
        let v = polygon(Pose2::new(0.0, 0.0, 0.0), side, FRAC_PI_4, 8, 1, true);
        for w in v.windows(2) {
            let d = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            assert!((d - side).abs() < 1e-12, "side {d}");
        }
        assert_eq!(v[8], [0.0, 0.0]);
    }

    #[test]
    fn rounded_square_has_arcs_of_a_quarter_turn() {
        let limits = Limits {
            v_max: 0.2,
            omega_max: 1.0,
            goal_tolerance: 0.01,
        };
        let plan = Plan::Square {
            side: 1.0,
            laps: 1,
            corners: CornerStyle::Round { radius: 0.1 },
            counter_clockwise: true,
        };
        let legs = compile(&plan, Pose2::new(0.0, 0.0, 0.0), &limits).unwrap();
        let arcs: Vec<_> = legs
            .iter()
            .filter_map(|l| match l {
                Leg::Drive { v, omega, duration } => Some((*v, *omega, *duration)),
                _ => None,
            })
            .collect();
        assert_eq!(
            arcs.len(),
            3,
            "the last corner, at the start point, is not rounded"
        );
        for (v, omega, duration) in arcs {
            assert!((omega * duration - FRAC_PI_2).abs() < 1e-12);
            assert!((v / omega - 0.1).abs() < 1e-12);
        }
        assert!(
            matches!(legs[0], Leg::GoTo { goal, stop: false } if (goal[0] - 0.9).abs() < 1e-12)
        );
    }

    #[test]
    fn waypoints_stop_only_at_sharp_turns_and_the_end() {
        let route = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.05], [2.0, 1.0]];
        let legs = waypoint_legs(&route, 0.0);
        let stops: Vec<bool> = legs
            .iter()
            .map(|l| matches!(l, Leg::GoTo { stop: true, .. }))
            .collect();
        assert_eq!(stops, [false, true, true]);
    }
}
