//! The joint trajectory of one viewsphere step on a real arm: waypoints along the great
//! circle the step follows, each solved by IK from the one before (so the arm stays on
//! one IK branch), timed by a trapezoidal velocity profile within the velocity and
//! acceleration limits (docs/ARCHITECTURE.md, "The real-arm path").

use serde::{Deserialize, Serialize};

use crate::robot::{Robot, RobotError};
use crate::viewsphere::{Viewpoint, Viewsphere, WorkspaceViolation, reach};

/// The shortest trajectory [`plan_step`] sends, s: a step that moves no joint still
/// takes this long (controllers reject a point at time 0).
pub const MIN_DURATION_S: f64 = 0.1;

/// How a step's trajectory is built ([`plan_step`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepMotion {
    /// Largest joint speed, rad/s; every joint also keeps its URDF velocity limit.
    pub max_velocity: f64,
    /// Largest joint acceleration, rad/s^2 (of the path's time scaling).
    pub max_acceleration: f64,
    /// Spacing of the waypoints on the great circle, degrees.
    pub waypoint_deg: f64,
    /// Largest change of any joint between consecutive waypoints, radians: a larger
    /// one is an IK branch change (a wrist or elbow flip), refused.
    pub max_joint_jump: f64,
}

impl Default for StepMotion {
    fn default() -> Self {
        Self {
            max_velocity: 0.5,
            max_acceleration: 1.0,
            waypoint_deg: 2.0,
            max_joint_jump: 0.5,
        }
    }
}

/// One waypoint of a [`StepPlan`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPoint {
    /// Joint positions, in [`Robot::joint_names`] order.
    pub positions: Vec<f64>,
    /// Time from the trajectory's start, s.
    pub time_from_start: f64,
}

/// The trajectory of one step: the waypoints after the start, the last one the
/// target's IK solution.
#[derive(Debug, Clone, PartialEq)]
pub struct StepPlan {
    /// Waypoints in time order; times increase strictly.
    pub points: Vec<PlannedPoint>,
    /// The time of the last point, s.
    pub duration: f64,
    /// The velocity limit the timing used, rad/s.
    pub velocity: f64,
}

/// Why [`plan_step`] found no trajectory.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The start joints are unusable.
    #[error("start joints")]
    Start(#[source] RobotError),
    /// A waypoint (or the target, the last one) cannot be reached.
    #[error("waypoint {index} of {count} unreachable")]
    Unreachable {
        /// 1-based waypoint index; `count` is the target, 0 the sphere's pose at the
        /// start's viewpoint (for a start off the sphere).
        index: usize,
        /// Waypoints in all.
        count: usize,
        /// Why.
        #[source]
        source: WorkspaceViolation,
    },
    /// Consecutive waypoints on different IK branches.
    #[error(
        "IK branch change between waypoints {from} and {} of {count}: joint {joint} jumps {jump:.3} rad (max {max} rad)",
        from + 1
    )]
    BranchJump {
        /// Waypoint before the jump (0 = the start).
        from: usize,
        /// Waypoints in all.
        count: usize,
        /// The joint's name.
        joint: String,
        /// Its change, rad.
        jump: f64,
        /// [`StepMotion::max_joint_jump`].
        max: f64,
    },
    /// A setting that cannot work.
    #[error("bad motion settings: {reason}")]
    BadMotion {
        /// What is wrong.
        reason: String,
    },
}

impl StepMotion {
    /// Checks that every number is finite and positive.
    ///
    /// ```
    /// let mut m = vantage_sim::StepMotion::default();
    /// assert!(m.validate().is_ok());
    /// m.max_velocity = 0.0;
    /// assert!(m.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), PlanError> {
        for (name, v) in [
            ("max_velocity", self.max_velocity),
            ("max_acceleration", self.max_acceleration),
            ("waypoint_deg", self.waypoint_deg),
            ("max_joint_jump", self.max_joint_jump),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PlanError::BadMotion {
                    reason: format!("{name} = {v}: must be finite and > 0"),
                });
            }
        }
        Ok(())
    }
}

/// The viewpoint of the camera at `joints` on `sphere` (the direction from the centre
/// to the camera; the camera need not be on the sphere).
fn viewpoint_of(
    robot: &Robot,
    sphere: &Viewsphere,
    joints: &[f64],
) -> Result<Viewpoint, RobotError> {
    let p = robot.camera_pose(joints)?.translation.vector;
    let d = p - sphere.centre.coords;
    let polar = (d.z / d.norm()).clamp(-1.0, 1.0).acos();
    let azimuth = d.y.atan2(d.x).rem_euclid(std::f64::consts::TAU);
    Ok(Viewpoint { azimuth, polar })
}

/// How far a camera pose may be from the sphere's pose at its viewpoint and still count
/// as on the sphere: 1 mm, and 0.01 rad about any axis (an IK solution is within 1e-4).
const ON_SPHERE_M: f64 = 1e-3;
const ON_SPHERE_RAD: f64 = 1e-2;

/// Why [`approach`] failed: the start joints, or the sphere's pose at the start.
enum Approach {
    Start(RobotError),
    Unreachable(WorkspaceViolation),
}

/// The joint-space line from `start` onto the sphere's camera pose at `from` (IK seeded
/// from `start`), as points after `start` at most `max_joint_jump` apart in any joint;
/// `None` when the camera at `start` already is on the sphere there.
fn approach(
    robot: &Robot,
    sphere: &Viewsphere,
    from: Viewpoint,
    start: &[f64],
    motion: &StepMotion,
) -> Result<Option<Vec<Vec<f64>>>, Approach> {
    let have = robot.camera_pose(start).map_err(Approach::Start)?;
    let want = sphere.camera_pose(from);
    let moved = (have.translation.vector - want.translation.vector).norm();
    let turned = have.rotation.angle_to(&want.rotation);
    if moved <= ON_SPHERE_M && turned <= ON_SPHERE_RAD {
        return Ok(None);
    }
    let on = reach(robot, sphere, from, start).map_err(Approach::Unreachable)?;
    let gap = start
        .iter()
        .zip(&on)
        .map(|(a, b)| (b - a).abs())
        .fold(0.0, f64::max);
    let n = ((gap / motion.max_joint_jump).ceil() as usize).max(1);
    let line = (1..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            start
                .iter()
                .zip(&on)
                .map(|(a, b)| a + t * (b - a))
                .collect()
        })
        .collect();
    Ok(Some(line))
}

/// The trajectory that moves the camera from its pose at `start` (joints) to viewpoint
/// `target` of `sphere`: waypoints every [`StepMotion::waypoint_deg`] on the great circle
/// between the two viewpoints, each solved by IK ([`reach`]) from the previous one;
/// the target itself solved from `start`, exactly as the simulator and the in-process
/// runner solve a step (so the arm arrives where they put it). A camera at `start` that
/// is not on the sphere (beyond 1 mm or 0.01 rad of its pose there) first moves onto it
/// in a straight line in joint space, and the rest is solved from there. Consecutive waypoints
/// must stay within [`StepMotion::max_joint_jump`] of each other (one IK branch, no
/// flip). Timing: a trapezoidal profile along the path (its length the sum over
/// segments of the largest joint change) with the velocity limit
/// `min(max_velocity, every joint's URDF limit)` and `max_acceleration`, so no joint
/// moves faster than either limit between waypoints; at least [`MIN_DURATION_S`].
///
/// ```
/// use vantage_core::Direction;
/// use vantage_sim::{plan_step, reach, Robot, StepMotion, Viewpoint, Viewsphere};
/// let robot = Robot::default_arm();
/// let sphere = Viewsphere::around(nalgebra::Point3::new(0.0, 0.0, 0.08));
/// let start = Viewpoint::new(std::f64::consts::PI, 0.6);
/// let q0 = reach(&robot, &sphere, start, &robot.home()).unwrap();
/// let target = sphere.step(start, Direction::W, 20f64.to_radians());
/// let plan = plan_step(&robot, &sphere, &q0, target, &StepMotion::default()).unwrap();
/// assert!(plan.points.len() >= 10); // every 2 degrees (or a hair less)
/// let last = &plan.points.last().unwrap().positions;
/// assert_eq!(*last, reach(&robot, &sphere, target, &q0).unwrap());
/// assert!(plan.duration > 0.5);
/// ```
pub fn plan_step(
    robot: &Robot,
    sphere: &Viewsphere,
    start: &[f64],
    target: Viewpoint,
    motion: &StepMotion,
) -> Result<StepPlan, PlanError> {
    motion.validate()?;
    let from = viewpoint_of(robot, sphere, start).map_err(PlanError::Start)?;
    let (d0, d1) = (from.direction(), target.direction());
    let angle = d0.angle(&d1);
    let count = ((angle / motion.waypoint_deg.to_radians()).ceil() as usize).max(1);
    let mut joints: Vec<Vec<f64>> = vec![start.to_vec()];
    // A camera off the sphere's pose at `from` (a start the simulator never has: the
    // arm's home, a real arm moved by hand) first moves onto it along a straight line in
    // joint space, in sub-steps within `max_joint_jump` (a line in joint space changes no
    // IK branch); the great circle and the target then continue from there.
    let line = approach(robot, sphere, from, start, motion).map_err(|e| match e {
        Approach::Start(e) => PlanError::Start(e),
        Approach::Unreachable(source) => PlanError::Unreachable {
            index: 0,
            count,
            source,
        },
    })?;
    let seed = match line {
        Some(line) => {
            joints.extend(line);
            joints.last().cloned().unwrap_or_else(|| start.to_vec())
        }
        None => start.to_vec(),
    };
    for i in 1..count {
        let t = i as f64 / count as f64;
        let d = (d0 * ((1.0 - t) * angle).sin() + d1 * (t * angle).sin()) / angle.sin();
        let vp = Viewpoint {
            polar: d.z.clamp(-1.0, 1.0).acos(),
            azimuth: d.y.atan2(d.x).rem_euclid(std::f64::consts::TAU),
        };
        let q =
            reach(robot, sphere, vp, &joints[i - 1]).map_err(|source| PlanError::Unreachable {
                index: i,
                count,
                source,
            })?;
        joints.push(q);
    }
    let last = reach(robot, sphere, target, &seed).map_err(|source| PlanError::Unreachable {
        index: count,
        count,
        source,
    })?;
    joints.push(last);

    // Path parameter: the largest joint change, summed over segments.
    let segments = joints.len() - 1;
    let mut lengths = Vec::with_capacity(segments);
    for (k, pair) in joints.windows(2).enumerate() {
        let (jump, j) = pair[0]
            .iter()
            .zip(&pair[1])
            .map(|(a, b)| (b - a).abs())
            .enumerate()
            .fold(
                (0.0, 0),
                |best, (j, d)| if d > best.0 { (d, j) } else { best },
            );
        if jump > motion.max_joint_jump {
            return Err(PlanError::BranchJump {
                from: k,
                count: segments,
                joint: robot.joint_names()[j].clone(),
                jump,
                max: motion.max_joint_jump,
            });
        }
        lengths.push(jump);
    }
    let velocity = robot
        .joint_limits()
        .iter()
        .map(|l| l.velocity)
        .fold(motion.max_velocity, f64::min);
    let profile = Trapezoid::new(lengths.iter().sum(), velocity, motion.max_acceleration);
    let mut points: Vec<PlannedPoint> = Vec::with_capacity(segments);
    let mut s = 0.0;
    for (q, len) in joints.into_iter().skip(1).zip(&lengths) {
        s += len;
        let time_from_start = profile.time_at(s).max(MIN_DURATION_S);
        // A segment that moves no joint adds no time: keep only its later point.
        if points
            .last()
            .is_some_and(|p| p.time_from_start >= time_from_start)
        {
            points.pop();
        }
        points.push(PlannedPoint {
            positions: q,
            time_from_start,
        });
    }
    let duration = points.last().map_or(MIN_DURATION_S, |p| p.time_from_start);
    Ok(StepPlan {
        points,
        duration,
        velocity,
    })
}

/// A trapezoidal (or triangular) velocity profile over a distance.
#[derive(Debug, Clone, Copy)]
struct Trapezoid {
    length: f64,
    peak: f64,
    acceleration: f64,
    duration: f64,
}

impl Trapezoid {
    fn new(length: f64, velocity: f64, acceleration: f64) -> Self {
        let peak = velocity.min((length * acceleration).sqrt());
        let duration = if peak > 0.0 {
            length / peak + peak / acceleration
        } else {
            0.0
        };
        Self {
            length,
            peak,
            acceleration,
            duration,
        }
    }

    /// When distance `s` is reached.
    fn time_at(&self, s: f64) -> f64 {
        if self.peak <= 0.0 {
            return 0.0;
        }
        let ramp = self.peak * self.peak / (2.0 * self.acceleration);
        if s <= ramp {
            (2.0 * s / self.acceleration).sqrt()
        } else if s < self.length - ramp {
            self.peak / self.acceleration + (s - ramp) / self.peak
        } else {
            self.duration - (2.0 * (self.length - s).max(0.0) / self.acceleration).sqrt()
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Point3;
    use vantage_core::Direction;

    use super::*;

    fn setup() -> (Robot, Viewsphere, Viewpoint, Vec<f64>) {
        let robot = Robot::default_arm();
        let sphere = Viewsphere::around(Point3::new(0.02, -0.03, 0.08));
        let start = Viewpoint::new(2.5, 0.7);
        let q0 = reach(&robot, &sphere, start, &robot.home()).unwrap();
        (robot, sphere, start, q0)
    }

    #[test]
    fn waypoints_follow_the_great_circle_and_end_at_the_targets_ik() {
        let (robot, sphere, start, q0) = setup();
        for d in Direction::ALL {
            let target = sphere.step(start, d, 20f64.to_radians());
            let plan = plan_step(&robot, &sphere, &q0, target, &StepMotion::default()).unwrap();
            // 20 degrees every 2 degrees: 10 waypoints, 11 when the start (an IK
            // solution, on the sphere within the IK tolerance) is a hair further away.
            assert!((10..=11).contains(&plan.points.len()), "{d:?}");
            let want = reach(&robot, &sphere, target, &q0).unwrap();
            assert_eq!(plan.points.last().unwrap().positions, want, "{d:?}");
            // Every waypoint's camera is on the sphere, on the plane of the great circle.
            let normal = start.direction().cross(&target.direction()).normalize();
            for p in &plan.points {
                let cam = robot.camera_pose(&p.positions).unwrap().translation.vector;
                let r = cam - sphere.centre.coords;
                assert!((r.norm() - sphere.radius).abs() < 1e-4, "{d:?}");
                assert!(r.normalize().dot(&normal).abs() < 1e-4, "{d:?}");
            }
        }
    }

    #[test]
    fn no_joint_moves_faster_than_the_limits() {
        let (robot, sphere, start, q0) = setup();
        let target = sphere.step(start, Direction::NE, 20f64.to_radians());
        for max_velocity in [0.2, 0.5, 100.0] {
            let motion = StepMotion {
                max_velocity,
                ..StepMotion::default()
            };
            let plan = plan_step(&robot, &sphere, &q0, target, &motion).unwrap();
            // 100 rad/s is above the URDF's 3.14: the URDF limit wins.
            let want = if max_velocity < 3.0 {
                max_velocity.to_string()
            } else {
                "3.14".to_string() // the URDF's shoulder limit
            };
            assert_eq!(plan.velocity.to_string(), want);
            let mut prev = (0.0, q0.clone());
            let mut fastest: f64 = 0.0;
            for p in &plan.points {
                let dt = p.time_from_start - prev.0;
                assert!(dt > 0.0);
                for (a, b) in prev.1.iter().zip(&p.positions) {
                    fastest = fastest.max((b - a).abs() / dt);
                }
                prev = (p.time_from_start, p.positions.clone());
            }
            assert!(
                fastest <= plan.velocity * (1.0 + 1e-9),
                "{fastest} > {}",
                plan.velocity
            );
            // The limit is reached (the profile is not needlessly slow) when there is room.
            if max_velocity < 1.0 {
                assert!(fastest > 0.5 * plan.velocity, "{fastest}");
            }
        }
        let slow = StepMotion {
            max_acceleration: 0.1,
            ..StepMotion::default()
        };
        let fast = plan_step(&robot, &sphere, &q0, target, &StepMotion::default()).unwrap();
        let slower = plan_step(&robot, &sphere, &q0, target, &slow).unwrap();
        assert!(slower.duration > fast.duration);
    }

    #[test]
    fn a_branch_change_and_an_unreachable_target_are_refused() {
        let (robot, sphere, start, q0) = setup();
        let target = sphere.step(start, Direction::S, 20f64.to_radians());
        let tight = StepMotion {
            max_joint_jump: 1e-3,
            ..StepMotion::default()
        };
        let e = plan_step(&robot, &sphere, &q0, target, &tight).unwrap_err();
        assert!(matches!(e, PlanError::BranchJump { from: 0, .. }), "{e}");
        // Below the table: the target (the last waypoint) is out of the workspace.
        let below = Viewpoint::new(start.azimuth, 1.6);
        let e = plan_step(&robot, &sphere, &q0, below, &StepMotion::default()).unwrap_err();
        assert!(matches!(e, PlanError::Unreachable { .. }), "{e}");
        // A start the robot does not have.
        let e = plan_step(&robot, &sphere, &q0[..3], target, &StepMotion::default()).unwrap_err();
        assert!(matches!(e, PlanError::Start(_)), "{e}");
    }

    /// Regression: from a start whose camera is not on the sphere (here the arm's home;
    /// the UR driver's home needed `max_joint_jump` 3.2), the first waypoint was refused
    /// as an IK branch change. Now the arm first moves onto the sphere in a straight line
    /// in joint space, every sub-step within the jump limit, then along the great circle.
    #[test]
    fn regression_a_start_off_the_sphere_was_refused_as_a_branch_jump() {
        let (robot, sphere, start, _) = setup();
        let home = robot.home();
        let motion = StepMotion::default();
        let from = viewpoint_of(&robot, &sphere, &home).unwrap();
        let on = reach(&robot, &sphere, from, &home).unwrap();
        let gap = home
            .iter()
            .zip(&on)
            .map(|(a, b)| (b - a).abs())
            .fold(0.0, f64::max);
        assert!(gap > motion.max_joint_jump, "home is on the sphere: {gap}");
        let target = sphere.step(from, Direction::W, 20f64.to_radians());
        let plan = plan_step(&robot, &sphere, &home, target, &motion).unwrap();
        let mut prev = home.clone();
        for (k, p) in plan.points.iter().enumerate() {
            let jump = prev
                .iter()
                .zip(&p.positions)
                .map(|(a, b)| (b - a).abs())
                .fold(0.0, f64::max);
            assert!(jump <= motion.max_joint_jump + 1e-12, "point {k}: {jump}");
            prev.clone_from(&p.positions);
        }
        let want = reach(&robot, &sphere, target, &on).unwrap();
        assert_eq!(plan.points.last().unwrap().positions, want);
        // A start on the sphere keeps its plan: no approach points.
        let q0 = reach(&robot, &sphere, start, &home).unwrap();
        let s2 = sphere.step(start, Direction::W, 20f64.to_radians());
        let on_plan = plan_step(&robot, &sphere, &q0, s2, &motion).unwrap();
        assert!((10..=11).contains(&on_plan.points.len()));
    }

    #[test]
    fn staying_put_is_one_short_point() {
        let (robot, sphere, start, q0) = setup();
        let plan = plan_step(&robot, &sphere, &q0, start, &StepMotion::default()).unwrap();
        assert_eq!(plan.points.len(), 1);
        assert_eq!(plan.duration, MIN_DURATION_S);
    }
}
