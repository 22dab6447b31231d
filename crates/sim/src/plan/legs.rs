//! Compiling a [`Plan`] into legs, generated lazily.

use super::{CornerStyle, Limits, MAX_SEGMENTS, MAX_WAYPOINTS, Plan, PlanError};
use crate::{Pose2, Real, wrap_angle};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// Heading errors above this (radians) are turned away on the spot before driving on.
pub(crate) const ROTATE_IN_PLACE_ABOVE: Real = 0.15;

/// One piece of a compiled plan.
#[derive(Clone, Copy, Debug, PartialEq)]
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

/// The legs of a plan, generated one at a time as the controller reaches them, so that a plan's memory does
/// not grow with its laps: a route stores one lap and computes its i-th point from it.
#[derive(Clone, Debug)]
pub(crate) struct Legs {
    source: Source,
}

#[derive(Clone, Debug)]
enum Source {
    /// Legs given one by one (circle, schedule): as many as the plan lists.
    Listed(std::vec::IntoIter<Leg>),
    /// Legs along a route; `next` is the route point the next leg is generated for.
    Route {
        route: Route,
        style: Style,
        next: u64,
    },
}

/// How legs follow a route.
#[derive(Clone, Debug)]
enum Style {
    /// Stop at every point (squares and octagons turning on the spot).
    StopEverywhere,
    /// Pass through points, stopping where the route turns sharply and at its end; `heading` is the direction
    /// of the last leg with one.
    Waypoints { heading: Real },
    /// Straight legs to tangent points and open-loop arcs of `radius` at `speed` around every interior point;
    /// `arc` is the arc due after the go-to leg just returned.
    Rounded {
        radius: Real,
        speed: Real,
        arc: Option<Leg>,
    },
}

/// The start point, then `lap` driven `laps` times: point 0 is the start, point i >= 1 is
/// `lap[(i − 1) mod lap.len()]`.
#[derive(Clone, Debug)]
struct Route {
    start: [Real; 2],
    lap: Vec<[Real; 2]>,
    laps: u32,
}

impl Route {
    fn len(&self) -> u64 {
        1 + self.lap.len() as u64 * u64::from(self.laps)
    }

    fn point(&self, i: u64) -> Option<[Real; 2]> {
        if i == 0 {
            return Some(self.start);
        }
        if i >= self.len() {
            return None;
        }
        let n = self.lap.len() as u64;
        self.lap.get(((i - 1) % n) as usize).copied()
    }
}

impl Iterator for Legs {
    type Item = Leg;

    fn next(&mut self) -> Option<Leg> {
        match &mut self.source {
            Source::Listed(legs) => legs.next(),
            Source::Route { route, style, next } => route_leg(route, style, next),
        }
    }
}

impl Legs {
    /// How many legs the plan has in all, without generating them per lap. Every lap after the first yields
    /// the same legs (its points, and the point before each, repeat), so with c₁ and c₂ the counts for one and
    /// two laps, `laps` laps have c₁ + (laps − 1)(c₂ − c₁).
    pub fn total(&self) -> u64 {
        match &self.source {
            Source::Listed(legs) => legs.len() as u64,
            Source::Route { route, style, .. } => {
                let count = |laps: u32| {
                    let mut legs = Legs {
                        source: Source::Route {
                            route: Route {
                                laps,
                                ..route.clone()
                            },
                            style: style.clone(),
                            next: 1,
                        },
                    };
                    std::iter::from_fn(|| legs.next()).count() as u64
                };
                let one = count(1);
                let per_lap = count(2).saturating_sub(one);
                one.saturating_add(u64::from(route.laps - 1).saturating_mul(per_lap))
            }
        }
    }
}

/// The leg for route point `*next` (advancing it), as the eager expansion of the whole route produced it.
fn route_leg(route: &Route, style: &mut Style, next: &mut u64) -> Option<Leg> {
    let len = route.len();
    match style {
        Style::StopEverywhere => {
            let goal = route.point(*next)?;
            *next += 1;
            Some(Leg::GoTo { goal, stop: true })
        }
        Style::Waypoints { heading } => {
            let i = *next;
            let (previous, goal) = (route.point(i.checked_sub(1)?)?, route.point(i)?);
            *next += 1;
            let incoming = direction(previous, goal).unwrap_or(*heading);
            *heading = incoming;
            let stop = match route.point(i + 1).and_then(|after| direction(goal, after)) {
                Some(outgoing) => wrap_angle(outgoing - incoming).abs() > ROTATE_IN_PLACE_ABOVE,
                None => i + 1 == len,
            };
            Some(Leg::GoTo { goal, stop })
        }
        Style::Rounded { radius, speed, arc } => {
            if let Some(leg) = arc.take() {
                return Some(leg);
            }
            // Interior points 1..len−1 get a tangent point and an arc; the last gets a stop.
            while *next + 1 < len {
                let i = *next;
                *next += 1;
                let (Some(before), Some(corner), Some(after)) =
                    (route.point(i - 1), route.point(i), route.point(i + 1))
                else {
                    return None;
                };
                let (Some(a), Some(b)) = (direction(before, corner), direction(corner, after))
                else {
                    continue;
                };
                let turn = wrap_angle(b - a);
                let tangent = *radius * (0.5 * turn.abs()).tan();
                let entry = [corner[0] - tangent * a.cos(), corner[1] - tangent * a.sin()];
                let length = *radius * turn.abs();
                if length > 0.0 {
                    *arc = Some(Leg::Drive {
                        v: *speed,
                        omega: turn.signum() * *speed / *radius,
                        duration: length / *speed,
                    });
                }
                return Some(Leg::GoTo {
                    goal: entry,
                    stop: false,
                });
            }
            if *next + 1 == len {
                let goal = route.point(*next)?;
                *next += 1;
                return Some(Leg::GoTo { goal, stop: true });
            }
            None
        }
    }
}

pub(crate) fn compile(plan: &Plan, start: Pose2, limits: &Limits) -> Result<Legs, PlanError> {
    if let Some(v) = plan.violations(limits).first() {
        return Err(PlanError::from_violation(v));
    }
    let along = |route: Route, style: Style| Legs {
        source: Source::Route {
            route,
            style,
            next: 1,
        },
    };
    match plan {
        Plan::Square {
            side,
            laps,
            corners,
            counter_clockwise,
        } => {
            let route = polygon(start, *side, FRAC_PI_2, 4, *laps, *counter_clockwise);
            match corners {
                CornerStyle::RotateInPlace => Ok(along(route, Style::StopEverywhere)),
                CornerStyle::Round { radius } => {
                    let speed = limits.v_max.min(limits.omega_max * radius);
                    Ok(along(
                        route,
                        Style::Rounded {
                            radius: *radius,
                            speed,
                            arc: None,
                        },
                    ))
                }
            }
        }
        Plan::Octagon {
            side,
            laps,
            counter_clockwise,
        } => Ok(along(
            polygon(start, *side, FRAC_PI_4, 8, *laps, *counter_clockwise),
            Style::StopEverywhere,
        )),
        Plan::Circle { v, omega, duration } => Ok(listed(vec![Leg::Drive {
            v: *v,
            omega: *omega,
            duration: *duration,
        }])),
        Plan::Waypoints { points, laps } => {
            if points.len() > MAX_WAYPOINTS {
                return Err(PlanError::invalid(
                    "plan.points",
                    format!(
                        "{} points exceed the limit of {MAX_WAYPOINTS}",
                        points.len()
                    ),
                ));
            }
            let route = Route {
                start: start.position(),
                lap: points.clone(),
                laps: *laps,
            };
            Ok(along(
                route,
                Style::Waypoints {
                    heading: start.theta,
                },
            ))
        }
        Plan::Schedule { segments } => {
            if segments.len() > MAX_SEGMENTS {
                return Err(PlanError::invalid(
                    "plan.segments",
                    format!(
                        "{} segments exceed the limit of {MAX_SEGMENTS}",
                        segments.len()
                    ),
                ));
            }
            Ok(listed(
                segments
                    .iter()
                    .map(|g| Leg::Drive {
                        v: g.v,
                        omega: g.omega,
                        duration: g.duration,
                    })
                    .collect(),
            ))
        }
    }
}

/// Checks that every point the plan drives to (a waypoint; a polygon's vertex, rounded corners staying inside
/// the polygon) leaves the robot disc inside the arena: a point closer to a wall than the robot's radius cannot
/// be reached, and the robot would push against the wall until the leg is given up. Open-loop plans (circle,
/// schedule) have no points and are not checked. `plan` must have compiled.
pub(crate) fn check_inside(
    plan: &Plan,
    start: Pose2,
    arena_min: [Real; 2],
    arena_max: [Real; 2],
    radius: Real,
) -> Result<(), PlanError> {
    let lo = [arena_min[0] + radius, arena_min[1] + radius];
    let hi = [arena_max[0] - radius, arena_max[1] - radius];
    let inside = |p: &[Real; 2]| (0..2).all(|k| p[k] >= lo[k] && p[k] <= hi[k]);
    let refuse = |field: String, what: &str, p: [Real; 2]| {
        Err(PlanError::invalid(
            &field,
            format!(
                "{what} ({}, {}) is outside the part of the arena the robot's centre can reach, \
                 [{}, {}] × [{}, {}] (arena less the robot radius {radius})",
                p[0], p[1], lo[0], hi[0], lo[1], hi[1]
            ),
        ))
    };
    let (field, vertices) = match plan {
        Plan::Waypoints { points, .. } => {
            return match points.iter().position(|p| !inside(p)) {
                Some(i) => refuse(format!("plan.points[{i}]"), "the point", points[i]),
                None => Ok(()),
            };
        }
        Plan::Square {
            side,
            counter_clockwise,
            ..
        } => (
            "plan.side",
            polygon(start, *side, FRAC_PI_2, 4, 1, *counter_clockwise),
        ),
        Plan::Octagon {
            side,
            counter_clockwise,
            ..
        } => (
            "plan.side",
            polygon(start, *side, FRAC_PI_4, 8, 1, *counter_clockwise),
        ),
        Plan::Circle { .. } | Plan::Schedule { .. } => return Ok(()),
    };
    match vertices.lap.iter().find(|p| !inside(p)) {
        Some(p) => refuse(field.into(), "the vertex", *p),
        None => Ok(()),
    }
}

fn listed(legs: Vec<Leg>) -> Legs {
    Legs {
        source: Source::Listed(legs.into_iter()),
    }
}

/// The route of a regular polygon walked `laps` times: the start point, then one vertex per side, each side
/// turning `turn` from the previous one (left when counter-clockwise), the first along the start heading. Each
/// lap closes exactly on the start point instead of on accumulated rounding, so every lap is the same.
fn polygon(start: Pose2, side: Real, turn: Real, sides: u32, laps: u32, ccw: bool) -> Route {
    let turn = if ccw { turn } else { -turn };
    let mut lap = Vec::with_capacity(sides as usize);
    let mut heading = start.theta;
    let mut p = start.position();
    for _ in 1..sides {
        p = [p[0] + side * heading.cos(), p[1] + side * heading.sin()];
        heading += turn;
        lap.push(p);
    }
    lap.push(start.position());
    Route {
        start: start.position(),
        lap,
        laps,
    }
}

fn direction(from: [Real; 2], to: [Real; 2]) -> Option<Real> {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    (dx != 0.0 || dy != 0.0).then(|| dy.atan2(dx))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The eager expansion the lazy legs replaced, verbatim: every lap compiled into a list up front.
    mod eager {
        use super::super::*;

        pub fn compile(plan: &Plan, start: Pose2, limits: &Limits) -> Result<Vec<Leg>, PlanError> {
            if let Some(v) = plan.violations(limits).first() {
                return Err(PlanError::from_violation(v));
            }
            match plan {
                Plan::Square {
                    side,
                    laps,
                    corners,
                    counter_clockwise,
                } => {
                    let vertices = polygon(start, *side, FRAC_PI_2, 4, *laps, *counter_clockwise);
                    match corners {
                        CornerStyle::RotateInPlace => Ok(stop_at_every_vertex(&vertices)),
                        CornerStyle::Round { radius } => Ok(rounded(&vertices, *radius, limits)),
                    }
                }
                Plan::Octagon {
                    side,
                    laps,
                    counter_clockwise,
                } => Ok(stop_at_every_vertex(&polygon(
                    start,
                    *side,
                    FRAC_PI_4,
                    8,
                    *laps,
                    *counter_clockwise,
                ))),
                Plan::Circle { v, omega, duration } => Ok(vec![Leg::Drive {
                    v: *v,
                    omega: *omega,
                    duration: *duration,
                }]),
                Plan::Waypoints { points, laps } => {
                    let route: Vec<[Real; 2]> = std::iter::once(start.position())
                        .chain((0..*laps).flat_map(|_| points.iter().copied()))
                        .collect();
                    Ok(waypoint_legs(&route, start.theta))
                }
                Plan::Schedule { segments } => Ok(segments
                    .iter()
                    .map(|g| Leg::Drive {
                        v: g.v,
                        omega: g.omega,
                        duration: g.duration,
                    })
                    .collect()),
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
    }

    fn limits() -> Limits {
        Limits {
            v_max: 0.3,
            omega_max: 1.2,
            goal_tolerance: 0.01,
        }
    }

    fn route_plans(laps: u32) -> Vec<Plan> {
        let square = |corners, counter_clockwise| Plan::Square {
            side: 1.7,
            laps,
            corners,
            counter_clockwise,
        };
        vec![
            square(CornerStyle::RotateInPlace, true),
            square(CornerStyle::RotateInPlace, false),
            square(CornerStyle::Round { radius: 0.4 }, true),
            square(CornerStyle::Round { radius: 0.85 }, false),
            Plan::Octagon {
                side: 0.7,
                laps,
                counter_clockwise: true,
            },
            Plan::Octagon {
                side: 1e-3,
                laps,
                counter_clockwise: false,
            },
            // Repeated points (no direction), a point equal to the start, sharp and gentle turns.
            Plan::Waypoints {
                points: vec![
                    [0.3, 0.1],
                    [1.0, 0.0],
                    [1.0, 0.0],
                    [2.0, 0.05],
                    [2.0, 1.0],
                    [0.3, 0.1],
                ],
                laps,
            },
            Plan::Waypoints {
                points: vec![[0.3, 0.1]],
                laps,
            },
            Plan::Waypoints {
                points: vec![[-1.0, 2.0], [-1.0, 2.0]],
                laps,
            },
        ]
    }

    #[test]
    fn lazy_legs_equal_the_eager_expansion_and_their_count() {
        for start in [Pose2::new(0.3, 0.1, 0.4), Pose2::new(-2.0, 5.0, -3.0)] {
            for laps in [1, 2, 3, 7] {
                for plan in route_plans(laps) {
                    let want = eager::compile(&plan, start, &limits()).unwrap();
                    let legs = compile(&plan, start, &limits()).unwrap();
                    assert_eq!(legs.total(), want.len() as u64, "{plan:?}");
                    let got: Vec<Leg> = legs.collect();
                    assert_eq!(got.len(), want.len(), "{plan:?}");
                    for (k, (a, b)) in got.iter().zip(&want).enumerate() {
                        assert_eq!(bits(a), bits(b), "{plan:?} leg {k}: {a:?} vs {b:?}");
                    }
                }
            }
        }
    }

    fn bits(leg: &Leg) -> Vec<u64> {
        match *leg {
            Leg::GoTo { goal, stop } => vec![goal[0].to_bits(), goal[1].to_bits(), u64::from(stop)],
            Leg::Drive { v, omega, duration } => {
                vec![v.to_bits(), omega.to_bits(), duration.to_bits()]
            }
        }
    }

    #[test]
    fn the_leg_count_of_the_longest_plans_is_exact_and_cheap() {
        let start = Pose2::new(0.0, 0.0, 0.0);
        let laps = u64::from(u32::MAX);
        let plans = route_plans(u32::MAX);
        let want = [4, 4, 8, 8, 8, 8, 6, 1, 2].map(|per_lap| per_lap * laps);
        for (plan, want) in plans.iter().zip(want) {
            let legs = compile(plan, start, &limits()).unwrap();
            // The rounded squares' last lap ends with one stop instead of a rounded closing corner.
            let want = if matches!(
                plan,
                Plan::Square {
                    corners: CornerStyle::Round { .. },
                    ..
                }
            ) {
                want - 1
            } else {
                want
            };
            assert_eq!(legs.total(), want, "{plan:?}");
        }
    }

    #[test]
    fn square_vertices_follow_the_start_heading_and_close_each_lap() {
        let start = Pose2::new(1.0, 2.0, FRAC_PI_2);
        let route = polygon(start, 0.5, FRAC_PI_2, 4, 2, true);
        assert_eq!(route.len(), 9);
        let expected = [[1.0, 2.0], [1.0, 2.5], [0.5, 2.5], [0.5, 2.0], [1.0, 2.0]];
        for (i, e) in expected.iter().chain(expected[1..].iter()).enumerate() {
            let p = route.point(i as u64).unwrap();
            assert!(
                (p[0] - e[0]).abs() < 1e-12 && (p[1] - e[1]).abs() < 1e-12,
                "{p:?} vs {e:?}"
            );
        }
        assert_eq!(route.point(9), None);
        let cw = polygon(start, 0.5, FRAC_PI_2, 4, 1, false);
        let p = cw.point(2).unwrap();
        assert!((p[0] - 1.5).abs() < 1e-12, "clockwise turns right: {p:?}");
    }

    #[test]
    fn octagon_is_regular_and_closed() {
        let side = 1.0 / (1.0 + 2f64.sqrt());
        let route = polygon(Pose2::new(0.0, 0.0, 0.0), side, FRAC_PI_4, 8, 1, true);
        let v: Vec<[Real; 2]> = (0..route.len()).filter_map(|i| route.point(i)).collect();
        assert_eq!(v.len(), 9);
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
        let legs: Vec<Leg> = compile(&plan, Pose2::new(0.0, 0.0, 0.0), &limits)
            .unwrap()
            .collect();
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
        let plan = Plan::Waypoints {
            points: vec![[1.0, 0.0], [2.0, 0.05], [2.0, 1.0]],
            laps: 1,
        };
        let stops: Vec<bool> = compile(&plan, Pose2::new(0.0, 0.0, 0.0), &limits())
            .unwrap()
            .map(|l| matches!(l, Leg::GoTo { stop: true, .. }))
            .collect();
        assert_eq!(stops, [false, true, true]);
    }
}
