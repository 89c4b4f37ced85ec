//! A small TF buffer: the latest transforms per child frame with a short history, static
//! transforms forever, and lookups that compose the tree root to leaf.

use std::collections::VecDeque;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use vantage_core::Pose;
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::geometry_msgs::Transform;
use vantage_msgs::tf2_msgs::TFMessage;

/// Dynamic transforms kept per child frame.
pub const HISTORY: usize = 32;

/// A transform that cannot be stored or looked up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    /// A transform with non-finite numbers or a zero quaternion.
    #[error("transform {parent} -> {child}: {reason}")]
    BadTransform {
        /// Parent frame.
        parent: String,
        /// Child frame.
        child: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// No chain of transforms connects the frames (yet).
    #[error("no transform {target} <- {from}: frame {missing:?} has no parent")]
    Unconnected {
        /// Target frame.
        target: String,
        /// Source frame.
        from: String,
        /// The frame where the chain stopped.
        missing: String,
    },
    /// The chain exists but a dynamic link has no transform at the stamp (not yet
    /// received, or already forgotten).
    #[error("no transform {parent} -> {child} at {sec}.{nanosec:09}")]
    NotAtStamp {
        /// Parent frame.
        parent: String,
        /// Child frame.
        child: String,
        /// Stamp seconds.
        sec: i32,
        /// Stamp nanoseconds.
        nanosec: u32,
    },
    /// The parent links form a cycle.
    #[error("the TF tree has a cycle through {frame:?}")]
    Cycle {
        /// A frame on the cycle.
        frame: String,
    },
}

#[derive(Debug, Clone)]
struct Link {
    child: String,
    parent: String,
    is_static: bool,
    /// Oldest first; a static link holds one entry.
    history: VecDeque<(Time, Pose)>,
}

/// The transforms received on `/tf` and `/tf_static`.
#[derive(Debug, Clone, Default)]
pub struct TfBuffer {
    links: Vec<Link>,
}

/// The message's transform as an isometry, bit for bit: a quaternion that is unit to
/// within 1e-9 is used as is (re-normalizing would change its last bits and the lookup
/// would no longer equal the publisher's pose); others are normalized.
pub fn pose_of(t: &Transform) -> Option<Pose> {
    let v = [
        t.translation.x,
        t.translation.y,
        t.translation.z,
        t.rotation.x,
        t.rotation.y,
        t.rotation.z,
        t.rotation.w,
    ];
    if v.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let q = Quaternion::new(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
    let n2 = q.norm_squared();
    let rotation = if (n2 - 1.0).abs() < 1e-9 {
        UnitQuaternion::new_unchecked(q)
    } else if n2 > 1e-12 {
        UnitQuaternion::new_normalize(q)
    } else {
        return None;
    };
    Some(Isometry3::from_parts(
        Translation3::new(t.translation.x, t.translation.y, t.translation.z),
        rotation,
    ))
}

impl TfBuffer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.links.clear();
    }

    /// Stores every transform of `msg`; `is_static` for `/tf_static`. Bad transforms
    /// are skipped and reported; the others are stored.
    pub fn insert(&mut self, msg: &TFMessage, is_static: bool) -> Vec<TfError> {
        let mut errors = Vec::new();
        for t in &msg.transforms {
            let Some(pose) = pose_of(&t.transform) else {
                errors.push(TfError::BadTransform {
                    parent: t.header.frame_id.clone(),
                    child: t.child_frame_id.clone(),
                    reason: "non-finite numbers or a zero quaternion",
                });
                continue;
            };
            let parent = t.header.frame_id.trim_start_matches('/');
            let child = t.child_frame_id.trim_start_matches('/');
            let stamp = t.header.stamp;
            let link = match self.links.iter_mut().position(|l| l.child == child) {
                Some(i) => &mut self.links[i],
                None => {
                    self.links.push(Link {
                        child: child.to_string(),
                        parent: parent.to_string(),
                        is_static,
                        history: VecDeque::new(),
                    });
                    let last = self.links.len() - 1;
                    &mut self.links[last]
                }
            };
            if link.parent != parent || link.is_static != is_static {
                // Re-parented or moved between /tf and /tf_static: start over.
                link.parent = parent.to_string();
                link.is_static = is_static;
                link.history.clear();
            }
            if is_static {
                link.history.clear();
                link.history.push_back((stamp, pose));
                continue;
            }
            // Keep the history sorted by stamp (messages may arrive out of order).
            let at = link.history.partition_point(|(s, _)| *s <= stamp);
            if at > 0 && link.history[at - 1].0 == stamp {
                link.history[at - 1].1 = pose;
            } else {
                link.history.insert(at, (stamp, pose));
            }
            while link.history.len() > HISTORY {
                link.history.pop_front();
            }
        }
        errors
    }

    /// `target <- source` at `stamp`.
    ///
    /// Walks from `source` up the parent links to `target`, then composes the
    /// parent-from-child transforms root to leaf (`acc = acc * T`, starting from the
    /// identity), the order in which forward kinematics accumulates a chain. A dynamic
    /// link uses its transform at `stamp` exactly if there is one, else the latest one
    /// before `stamp` provided a later one exists (no extrapolation into the future:
    /// that is [`TfError::NotAtStamp`], and the caller may wait and retry).
    ///
    /// ```
    /// use stitcher::tf::TfBuffer;
    /// use vantage_msgs::{builtin_interfaces::Time, geometry_msgs::*, std_msgs::Header};
    /// use vantage_msgs::tf2_msgs::TFMessage;
    /// let t = |parent: &str, child: &str, x: f64| TransformStamped {
    ///     header: Header::new(Time { sec: 1, nanosec: 0 }, parent),
    ///     child_frame_id: child.into(),
    ///     transform: Transform { translation: Vector3 { x, y: 0.0, z: 0.0 }, ..Default::default() },
    /// };
    /// let mut tf = TfBuffer::new();
    /// tf.insert(&TFMessage { transforms: vec![t("world", "base", 1.0)] }, true);
    /// tf.insert(&TFMessage { transforms: vec![t("base", "cam", 0.5)] }, false);
    /// let pose = tf.lookup("world", "cam", Time { sec: 1, nanosec: 0 }).unwrap();
    /// assert_eq!(pose.translation.x, 1.5);
    /// assert!(tf.lookup("world", "cam", Time { sec: 2, nanosec: 0 }).is_err());
    /// ```
    pub fn lookup(&self, target: &str, source: &str, stamp: Time) -> Result<Pose, TfError> {
        let target = target.trim_start_matches('/');
        let source = source.trim_start_matches('/');
        // Leaf to root.
        let mut chain: Vec<Pose> = Vec::new();
        let mut frame = source;
        while frame != target {
            if chain.len() > self.links.len() {
                return Err(TfError::Cycle {
                    frame: frame.to_string(),
                });
            }
            let Some(link) = self.links.iter().find(|l| l.child == frame) else {
                return Err(TfError::Unconnected {
                    target: target.to_string(),
                    from: source.to_string(),
                    missing: frame.to_string(),
                });
            };
            chain.push(link.at(stamp)?);
            frame = &link.parent;
        }
        let mut acc = Pose::identity();
        for t in chain.iter().rev() {
            acc *= t;
        }
        Ok(acc)
    }
}

impl Link {
    fn at(&self, stamp: Time) -> Result<Pose, TfError> {
        let not_at = || TfError::NotAtStamp {
            parent: self.parent.clone(),
            child: self.child.clone(),
            sec: stamp.sec,
            nanosec: stamp.nanosec,
        };
        if self.is_static {
            return self.history.back().map(|(_, p)| *p).ok_or_else(not_at);
        }
        let after = self.history.partition_point(|(s, _)| *s <= stamp);
        match (after, self.history.get(after.wrapping_sub(1))) {
            (_, Some((s, p))) if *s == stamp => Ok(*p),
            (a, Some((_, p))) if a < self.history.len() => Ok(*p),
            _ => Err(not_at()),
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use vantage_msgs::geometry_msgs::TransformStamped;
    use vantage_msgs::std_msgs::Header;
    use vantage_sim::Robot;

    use super::*;

    fn tf_of(robot: &Robot, joints: &[f64], stamp: Time, statics: bool) -> TFMessage {
        TFMessage {
            transforms: robot
                .frame_transforms(joints)
                .unwrap()
                .iter()
                .filter(|f| f.is_static == statics)
                .map(|f| TransformStamped {
                    header: Header::new(stamp, f.parent.clone()),
                    child_frame_id: f.child.clone(),
                    transform: Transform::from(&f.parent_from_child),
                })
                .collect(),
        }
    }

    #[test]
    fn lookup_through_the_urdf_tree_matches_forward_kinematics() {
        let robot = Robot::default_arm();
        let mut tf = TfBuffer::new();
        assert!(
            tf.insert(&tf_of(&robot, &robot.home(), Time::default(), true), true)
                .is_empty()
        );
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for i in 0..50 {
            let joints: Vec<f64> = robot
                .joint_limits()
                .iter()
                .map(|l| rng.random_range(l.lower.max(-3.0)..l.upper.min(3.0)))
                .collect();
            let stamp = Time {
                sec: 10 + i,
                nanosec: 0,
            };
            tf.insert(&tf_of(&robot, &joints, stamp, false), false);
            let got = tf
                .lookup("world", "camera_depth_optical_frame", stamp)
                .unwrap();
            // Bit-identical, not merely close: the DDS episode must fuse exactly the
            // points the in-process one does.
            let want = robot.camera_pose(&joints).unwrap();
            assert_eq!(got, want, "seed 17, sample {i}, joints {joints:?}");
        }
    }

    #[test]
    fn stamps_history_and_missing_frames() {
        let stamped = |sec: i32, x: f64| TFMessage {
            transforms: vec![TransformStamped {
                header: Header::new(Time { sec, nanosec: 0 }, "world"),
                child_frame_id: "cam".into(),
                transform: Transform {
                    translation: vantage_msgs::geometry_msgs::Vector3 { x, y: 0.0, z: 0.0 },
                    ..Default::default()
                },
            }],
        };
        let mut tf = TfBuffer::new();
        tf.insert(&stamped(5, 5.0), false);
        tf.insert(&stamped(3, 3.0), false);
        let at = |tf: &TfBuffer, sec| tf.lookup("world", "cam", Time { sec, nanosec: 0 });
        assert_eq!(at(&tf, 3).unwrap().translation.x, 3.0);
        assert_eq!(at(&tf, 4).unwrap().translation.x, 3.0);
        assert_eq!(at(&tf, 5).unwrap().translation.x, 5.0);
        assert!(matches!(
            at(&tf, 6),
            Err(TfError::NotAtStamp { sec: 6, .. })
        ));
        assert!(matches!(at(&tf, 2), Err(TfError::NotAtStamp { .. })));
        for s in 0..(HISTORY as i32 + 10) {
            tf.insert(&stamped(100 + s, 1.0), false);
        }
        assert!(at(&tf, 5).is_err(), "old stamps are forgotten");
        assert!(matches!(
            tf.lookup("world", "lens", Time::default()),
            Err(TfError::Unconnected { missing, .. }) if missing == "lens"
        ));
        let mut bad = stamped(1, f64::NAN);
        bad.transforms[0].child_frame_id = "other".into();
        assert_eq!(tf.insert(&bad, false).len(), 1);
    }
}
