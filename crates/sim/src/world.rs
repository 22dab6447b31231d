//! The static world and the robot's body in rapier2d, and the geometric queries the simulator needs.
//!
//! No physics pipeline is stepped: the world is static, so its colliders go into a broad-phase BVH once, and
//! every step only asks scene queries of it (a shape cast for motion, ray casts for line of sight). The robot
//! is a kinematic body with a disc collider, kept out of the BVH and excluded from queries; its pose is set from
//! what the queries allowed.

use crate::config::{Landmark, Obstacle, WorldConfig};
use crate::error::{PoseSource, SimError};
use crate::{Pose2, Real};
use rapier2d_f64::parry::query::{DefaultQueryDispatcher, ShapeCastOptions};
use rapier2d_f64::prelude::{
    Ball, BroadPhaseBvh, ColliderBuilder, ColliderHandle, ColliderSet, IntegrationParameters, Pose,
    QueryFilter, QueryPipeline, Ray, RigidBodyBuilder, RigidBodyHandle, RigidBodySet, Vector,
};

/// Gap the robot keeps to whatever it bumps into, metres. Keeping it apart by a hair lets the next step start
/// clear of contact, so motion along or away from a wall is never blocked.
pub(crate) const CONTACT_SKIN: Real = 1e-6;

/// How far the robot disc may overlap a wall or obstacle through rounding, metres.
pub(crate) const PENETRATION_TOLERANCE: Real = 1e-9;

/// A ray hit this close to the landmark (metres) is the landmark's own surface (a tag on a wall), not an
/// occluder.
const LANDMARK_SURFACE_EPS: Real = 1e-6;

/// A point this deep inside an obstacle (metres) counts as inside; on its boundary it does not.
const INSIDE_DEPTH_EPS: Real = 1e-9;

/// The largest turn (radians) one straight shape cast stands for when sweeping along an arc; the arc bulges
/// from such a chord by at most 1/80 of the chord length.
const MAX_CHORD_TURN: Real = 0.1;

pub(crate) struct World {
    arena_min: [Real; 2],
    arena_max: [Real; 2],
    bodies: RigidBodySet,
    colliders: ColliderSet,
    broad_phase: BroadPhaseBvh,
    dispatcher: DefaultQueryDispatcher,
    /// `obstacles[i]` is the collider of `WorldConfig::obstacles[i]`.
    obstacles: Vec<ColliderHandle>,
    robot_body: RigidBodyHandle,
    robot_collider: ColliderHandle,
    robot_shape: Ball,
}

/// Where a sweep of the robot along its motion ended.
pub(crate) struct Sweep {
    pub position: [Real; 2],
    pub bumped: bool,
}

impl World {
    /// Builds the walls, obstacles and robot. The config's fields must already be valid.
    pub fn new(config: &WorldConfig, robot_radius: Real, start: Pose2) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut broad_phase = BroadPhaseBvh::new();
        let params = IntegrationParameters::default();
        let mut add_static = |colliders: &mut ColliderSet, builder: ColliderBuilder| {
            let handle = colliders.insert(builder);
            if let Some(collider) = colliders.get(handle) {
                broad_phase.set_aabb(&params, handle, collider.compute_aabb());
            }
            handle
        };
        for wall in wall_builders(config.arena_min, config.arena_max) {
            add_static(&mut colliders, wall);
        }
        let obstacles = config
            .obstacles
            .iter()
            .map(|o| add_static(&mut colliders, obstacle_builder(o)))
            .collect();

        let robot_body =
            bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(to_rapier(start)));
        let robot_collider = colliders.insert_with_parent(
            ColliderBuilder::ball(robot_radius),
            robot_body,
            &mut bodies,
        );
        let mut world = Self {
            arena_min: config.arena_min,
            arena_max: config.arena_max,
            bodies,
            colliders,
            broad_phase,
            dispatcher: DefaultQueryDispatcher,
            obstacles,
            robot_body,
            robot_collider,
            robot_shape: Ball::new(robot_radius),
        };
        world.set_robot_pose(start);
        world
    }

    /// Moves the robot's rapier body (and its collider) to `pose`.
    pub fn set_robot_pose(&mut self, pose: Pose2) {
        let pose = to_rapier(pose);
        if let Some(body) = self.bodies.get_mut(self.robot_body) {
            body.set_position(pose, false);
        }
        if let Some(collider) = self.colliders.get_mut(self.robot_collider) {
            collider.set_position(pose);
        }
    }

    /// The robot pose as rapier holds it.
    pub fn robot_pose(&self) -> Option<Pose2> {
        let pose = self.bodies.get(self.robot_body)?.position();
        Some(Pose2::new(
            pose.translation.x,
            pose.translation.y,
            pose.rotation.angle(),
        ))
    }

    /// Checks that the robot disc at `pose` lies inside the arena and clear of every obstacle.
    pub fn check_start(&self, pose: Pose2, which: PoseSource) -> Result<(), SimError> {
        let r = self.robot_shape.radius;
        let (x, y) = (pose.x, pose.y);
        let fits = x - r >= self.arena_min[0]
            && x + r <= self.arena_max[0]
            && y - r >= self.arena_min[1]
            && y + r <= self.arena_max[1];
        if !fits {
            return Err(SimError::StartOutsideArena {
                which,
                x,
                y,
                radius: r,
            });
        }
        let centre = Vector::new(x, y);
        for (obstacle, handle) in self.obstacles.iter().enumerate() {
            let Some(collider) = self.colliders.get(*handle) else {
                continue;
            };
            let shape = collider.shape();
            if shape.contains_point(collider.position(), centre) {
                return Err(SimError::StartInsideObstacle {
                    which,
                    x,
                    y,
                    obstacle,
                });
            }
            if shape.distance_to_point(collider.position(), centre, true) < r {
                return Err(SimError::StartOverlapsObstacle {
                    which,
                    x,
                    y,
                    radius: r,
                    obstacle,
                });
            }
        }
        Ok(())
    }

    /// The index of the obstacle `point` lies strictly inside of (on a face does not count), if any.
    pub fn obstacle_containing(&self, point: [Real; 2]) -> Option<usize> {
        let p = Vector::new(point[0], point[1]);
        self.obstacles.iter().position(|handle| {
            // Without `solid`, the distance is negative inside.
            self.colliders.get(*handle).is_some_and(|c| {
                c.shape().distance_to_point(c.position(), p, false) < -INSIDE_DEPTH_EPS
            })
        })
    }

    /// Whether `point` lies inside the arena (its boundary included).
    pub fn in_arena(&self, point: [Real; 2]) -> bool {
        (0..2).all(|k| point[k] >= self.arena_min[k] && point[k] <= self.arena_max[k])
    }

    /// Checks that every landmark is inside the arena and not buried in an obstacle.
    pub fn check_landmarks(&self, landmarks: &[Landmark]) -> Result<(), SimError> {
        for l in landmarks {
            let [x, y] = l.position;
            if !self.in_arena(l.position) {
                return Err(SimError::LandmarkOutsideArena { id: l.id, x, y });
            }
            if let Some(obstacle) = self.obstacle_containing(l.position) {
                return Err(SimError::LandmarkInsideObstacle {
                    id: l.id,
                    x,
                    y,
                    obstacle,
                });
            }
        }
        Ok(())
    }

    /// Whether the segment from `from` to the point `to` is free of walls and obstacles. Hits within a small
    /// distance of `to` are the surface the point sits on and do not block.
    pub fn line_of_sight(&self, from: [Real; 2], to: [Real; 2]) -> bool {
        let delta = Vector::new(to[0] - from[0], to[1] - from[1]);
        let distance = delta.length();
        let reach = distance - LANDMARK_SURFACE_EPS;
        if reach <= 0.0 {
            return true;
        }
        let ray = Ray::new(Vector::new(from[0], from[1]), delta / distance);
        self.query().cast_ray(&ray, reach, true).is_none()
    }

    /// Sweeps the robot disc along the arc from `start` (the positions `path(s)` for s in [0, 1], with
    /// `path(1)` the arc's end) and returns where it stops: the end of the arc, or just short of the first
    /// contact. The arc is cast as chords, each turning at most `MAX_CHORD_TURN` and no longer than the robot's
    /// radius.
    ///
    /// Each chord is a rapier shape cast; the robot backs off `CONTACT_SKIN` along the chord from the contact.
    /// As a safety net against a missed contact, a chord end that would leave the disc overlapping anything by
    /// more than `PENETRATION_TOLERANCE` is refused and the robot stays at the chord's start.
    pub fn sweep(&self, start: Pose2, turn: Real, path: impl Fn(Real) -> [Real; 2]) -> Sweep {
        // No chord longer than the robot's radius: a disc clear at both ends of such a chord cannot have passed
        // through anything, so the end-of-chord check below also guards against a contact the cast missed.
        let by_turn = (turn.abs() / MAX_CHORD_TURN).ceil().clamp(1.0, 64.0) as usize;
        let mut length = 0.0;
        let mut previous = [start.x, start.y];
        for i in 1..=by_turn {
            let p = path(i as Real / by_turn as Real);
            length += (p[0] - previous[0]).hypot(p[1] - previous[1]);
            previous = p;
        }
        let by_length = (length / self.robot_shape.radius).ceil();
        let chords = (by_turn as Real).max(by_length).min(4096.0) as usize;
        let query = self.query();
        let options = ShapeCastOptions {
            max_time_of_impact: 1.0,
            target_distance: 0.0,
            stop_at_penetration: false,
            compute_impact_geometry_on_penetration: false,
        };
        let mut from = [start.x, start.y];
        for i in 1..=chords {
            let to = path(i as Real / chords as Real);
            let motion = Vector::new(to[0] - from[0], to[1] - from[1]);
            let length = motion.length();
            if length == 0.0 {
                continue;
            }
            let origin = Pose::translation(from[0], from[1]);
            let hit = query.cast_shape(&origin, motion, &self.robot_shape, options);
            let (end, bumped) = match hit {
                Some((_, hit)) => {
                    let t = (hit.time_of_impact - CONTACT_SKIN / length).clamp(0.0, 1.0);
                    ([from[0] + t * motion.x, from[1] + t * motion.y], true)
                }
                None => (to, false),
            };
            if !self.is_clear(&query, end) {
                return Sweep {
                    position: from,
                    bumped: true,
                };
            }
            if bumped {
                return Sweep {
                    position: end,
                    bumped,
                };
            }
            from = to;
        }
        Sweep {
            position: from,
            bumped: false,
        }
    }

    /// Whether the robot disc centred at `centre` overlaps nothing by more than `PENETRATION_TOLERANCE`.
    fn is_clear(&self, query: &QueryPipeline<'_>, centre: [Real; 2]) -> bool {
        let reach = self.robot_shape.radius - PENETRATION_TOLERANCE;
        query
            .project_point(Vector::new(centre[0], centre[1]), reach, true)
            .is_none_or(|(_, projection)| {
                (projection.point - Vector::new(centre[0], centre[1])).length() >= reach
                    && !projection.is_inside
            })
    }

    fn query(&self) -> QueryPipeline<'_> {
        self.broad_phase.as_query_pipeline(
            &self.dispatcher,
            &self.bodies,
            &self.colliders,
            QueryFilter::default().exclude_rigid_body(self.robot_body),
        )
    }
}

fn to_rapier(pose: Pose2) -> Pose {
    Pose::new(Vector::new(pose.x, pose.y), pose.theta)
}

/// Four walls just outside the arena, as thick as the arena is large (so nothing tunnels through them) and
/// overlapping at the corners.
fn wall_builders(min: [Real; 2], max: [Real; 2]) -> [ColliderBuilder; 4] {
    let size = [max[0] - min[0], max[1] - min[1]];
    let t = size[0].max(size[1]);
    let centre = [0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1])];
    let half_x = 0.5 * size[0] + t;
    let half_y = 0.5 * size[1] + t;
    let wall = |cx: Real, cy: Real, hx: Real, hy: Real| {
        ColliderBuilder::cuboid(hx, hy).translation(Vector::new(cx, cy))
    };
    [
        wall(min[0] - 0.5 * t, centre[1], 0.5 * t, half_y),
        wall(max[0] + 0.5 * t, centre[1], 0.5 * t, half_y),
        wall(centre[0], min[1] - 0.5 * t, half_x, 0.5 * t),
        wall(centre[0], max[1] + 0.5 * t, half_x, 0.5 * t),
    ]
}

fn obstacle_builder(obstacle: &Obstacle) -> ColliderBuilder {
    match obstacle {
        Obstacle::Box {
            center,
            half_extents,
            angle,
        } => ColliderBuilder::cuboid(half_extents[0], half_extents[1])
            .translation(Vector::new(center[0], center[1]))
            .rotation(*angle),
        Obstacle::Circle { center, radius } => {
            ColliderBuilder::ball(*radius).translation(Vector::new(center[0], center[1]))
        }
    }
}
