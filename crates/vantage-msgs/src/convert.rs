//! Conversions between wire geometry and nalgebra (`vantage_core` uses `f64` poses and
//! `f32` cloud points).

use nalgebra::{
    Isometry3, Point3, Quaternion as NaQuaternion, Translation3, UnitQuaternion,
    Vector3 as NaVector3,
};

use crate::geometry_msgs::{Point, Pose, Quaternion, Transform, Vector3};

impl From<&Isometry3<f64>> for Pose {
    fn from(iso: &Isometry3<f64>) -> Self {
        Pose {
            position: Point::from(Point3::from(iso.translation.vector)),
            orientation: Quaternion::from(&iso.rotation),
        }
    }
}

impl From<&Pose> for Isometry3<f64> {
    /// The quaternion is normalized; a zero quaternion (all fields 0, which some publishers
    /// send for "unset") becomes the identity rotation.
    fn from(p: &Pose) -> Self {
        Isometry3::from_parts(
            Translation3::new(p.position.x, p.position.y, p.position.z),
            unit_quaternion(&p.orientation),
        )
    }
}

impl From<&Isometry3<f64>> for Transform {
    fn from(iso: &Isometry3<f64>) -> Self {
        Transform {
            translation: Vector3::from(iso.translation.vector),
            rotation: Quaternion::from(&iso.rotation),
        }
    }
}

impl From<&Transform> for Isometry3<f64> {
    /// Normalizes the rotation as `From<&Pose>` does.
    fn from(t: &Transform) -> Self {
        Isometry3::from_parts(
            Translation3::new(t.translation.x, t.translation.y, t.translation.z),
            unit_quaternion(&t.rotation),
        )
    }
}

impl From<&UnitQuaternion<f64>> for Quaternion {
    fn from(q: &UnitQuaternion<f64>) -> Self {
        Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }
    }
}

/// The unit quaternion of a wire quaternion (identity for a zero or non-finite one).
pub fn unit_quaternion(q: &Quaternion) -> UnitQuaternion<f64> {
    let raw = NaQuaternion::new(q.w, q.x, q.y, q.z);
    let n = raw.norm();
    if n.is_finite() && n > 0.0 {
        UnitQuaternion::new_normalize(raw)
    } else {
        UnitQuaternion::identity()
    }
}

impl From<Point3<f64>> for Point {
    fn from(p: Point3<f64>) -> Self {
        Point {
            x: p.x,
            y: p.y,
            z: p.z,
        }
    }
}

impl From<Point3<f32>> for Point {
    fn from(p: Point3<f32>) -> Self {
        Point {
            x: f64::from(p.x),
            y: f64::from(p.y),
            z: f64::from(p.z),
        }
    }
}

impl From<Point> for Point3<f64> {
    fn from(p: Point) -> Self {
        Point3::new(p.x, p.y, p.z)
    }
}

impl From<NaVector3<f64>> for Vector3 {
    fn from(v: NaVector3<f64>) -> Self {
        Vector3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<Vector3> for NaVector3<f64> {
    fn from(v: Vector3) -> Self {
        NaVector3::new(v.x, v.y, v.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn isometry_round_trips_through_pose_and_transform() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let t = NaVector3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            );
            let axis = NaVector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let iso = Isometry3::new(t, axis);
            let p = Point3::new(0.3, -0.2, 0.9);
            let via_pose = Isometry3::from(&Pose::from(&iso));
            let via_tf = Isometry3::from(&Transform::from(&iso));
            let err_pose = (via_pose * p - iso * p).norm();
            let err_tf = (via_tf * p - iso * p).norm();
            assert!(
                err_pose < 1e-12 && err_tf < 1e-12,
                "iso {iso:?}: errors {err_pose} {err_tf}"
            );
        }
    }

    #[test]
    fn zero_quaternion_is_identity_and_unnormalized_is_normalized() {
        let zero = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert_eq!(unit_quaternion(&zero), UnitQuaternion::identity());
        let q = unit_quaternion(&Quaternion {
            x: 0.0,
            y: 0.0,
            z: 2.0,
            w: 2.0,
        });
        assert!((q.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn points_and_vectors_convert() {
        let p = Point::from(Point3::new(1.5f32, -2.0, 0.25));
        assert_eq!(
            p,
            Point {
                x: 1.5,
                y: -2.0,
                z: 0.25
            }
        );
        assert_eq!(Point3::from(p), Point3::new(1.5, -2.0, 0.25));
        let v = Vector3::from(NaVector3::new(0.0, 1.0, -1.0));
        assert_eq!(NaVector3::from(v), NaVector3::new(0.0, 1.0, -1.0));
    }
}
