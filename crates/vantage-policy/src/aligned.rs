//! A richer state beyond the paper: the same 52 numbers, computed in a frame that
//! turns with the camera.
//!
//! The paper's state ([`vantage_perception::state_vector`]) bins the clouds on a
//! grid aligned with the world's x and y axes, while the 8 directions it must choose
//! between are defined in the camera image. With a random start azimuth the same
//! scene seen from two azimuths gives rotated grids but the same best image
//! direction, which a linear classifier cannot untangle. Rotating the clouds about
//! the vertical by minus the camera's azimuth first makes the grid's axes the
//! camera's (horizontal forward and image-right), so the features mean the same
//! thing relative to the directions at every azimuth. A model trained on this state
//! says so in its provenance (`"state": "aligned"` in `params`, see
//! [`StateKind::of`]); [`crate::LearnedPolicy`] then computes it itself from the
//! view's geometry.

use nalgebra::{Rotation3, Vector3};
use vantage_core::{Cloud, Pose};
use vantage_perception::state_vector;

use crate::STATE_LEN;
use crate::model::Model;

/// Which state representation a model reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateKind {
    /// The paper's world-aligned state, as the episode loop computes it.
    Paper,
    /// [`aligned_state`].
    Aligned,
}

impl StateKind {
    /// The representation recorded in a model's provenance parameters (`"state"`);
    /// [`StateKind::Paper`] when absent.
    pub fn of(model: &Model) -> StateKind {
        match model
            .provenance()
            .params
            .get("state")
            .and_then(|s| s.as_str())
        {
            Some("aligned") => StateKind::Aligned,
            _ => StateKind::Paper,
        }
    }
}

/// The camera-aligned state: the clouds rotated about world z by minus the camera's
/// azimuth (read from its optical axis), then [`state_vector`] with the viewpoint
/// relative to the start (`rel`). Zeros when the object has no usable extent, as in
/// the episode loop.
///
/// ```
/// use vantage_core::{Cloud, Point, Pose};
/// use vantage_policy::aligned_state;
/// let object = Cloud { points: vec![Point::new(0.0, 0.0, 0.1), Point::new(0.05, 0.02, 0.05)] };
/// let s = aligned_state(&object, &Cloud::new(), &Pose::identity(), (0.1, 0.2));
/// assert_eq!((s[50], s[51]), (0.1, 0.2));
/// ```
pub fn aligned_state(
    object: &Cloud,
    unexplored: &Cloud,
    camera: &Pose,
    rel: (f64, f64),
) -> [f32; STATE_LEN] {
    let forward = camera.rotation * Vector3::z();
    // The camera sits at the azimuth opposite to where it looks.
    let azimuth = if forward.x.hypot(forward.y) < 1e-9 {
        0.0
    } else {
        (-forward.y).atan2(-forward.x)
    };
    let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), -azimuth).cast::<f32>();
    let turn = |c: &Cloud| Cloud {
        points: c.points.iter().map(|p| rot * p).collect(),
    };
    state_vector(&turn(object), &turn(unexplored), rel.0, rel.1)
        .map(|s| s.0)
        .unwrap_or([0.0; STATE_LEN])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use vantage_core::Point;

    /// A camera on the unit sphere at (azimuth, polar) looking at the origin (the
    /// viewsphere's convention: image-down along increasing polar angle).
    fn camera(az: f64, polar: f64) -> Pose {
        let (sp, cp) = polar.sin_cos();
        let (sa, ca) = az.sin_cos();
        let out = Vector3::new(sp * ca, sp * sa, cp);
        let z = -out;
        let y = Vector3::new(cp * ca, cp * sa, -sp);
        let x = y.cross(&z);
        let rot = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
        Pose::from_parts(
            nalgebra::Translation3::from(out),
            nalgebra::UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    #[test]
    fn aligned_state_does_not_depend_on_the_azimuth() {
        // Turning the scene and the camera together about the vertical leaves the
        // aligned state unchanged (up to the HAF grid's binning of rounding errors).
        for seed in 0..10u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let cloud = |rng: &mut ChaCha8Rng, n| Cloud {
                points: (0..n)
                    .map(|_| {
                        Point::new(
                            rng.random_range(-0.04..0.03),
                            rng.random_range(-0.02..0.05),
                            rng.random_range(0.0..0.15),
                        )
                    })
                    .collect(),
            };
            let (object, unexplored) = (cloud(&mut rng, 200), cloud(&mut rng, 100));
            let az: f64 = rng.random_range(0.0..6.0);
            let polar: f64 = rng.random_range(0.3..1.2);
            // A quarter turn keeps grid cells exact.
            let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
            let turned = |c: &Cloud| Cloud {
                points: c.points.iter().map(|p| turn.cast::<f32>() * p).collect(),
            };
            let a = aligned_state(&object, &unexplored, &camera(az, polar), (0.0, 0.0));
            let b = aligned_state(
                &turned(&object),
                &turned(&unexplored),
                &camera(az + std::f64::consts::FRAC_PI_2, polar),
                (0.0, 0.0),
            );
            for i in 0..STATE_LEN {
                assert!(
                    (a[i] - b[i]).abs() < 1e-4,
                    "seed {seed} azimuth {az} polar {polar}: feature {i}: {} vs {}",
                    a[i],
                    b[i]
                );
            }
        }
    }

    #[test]
    fn learned_policy_uses_the_aligned_state_of_an_aligned_model() {
        use crate::{
            Decision, Direction, LearnedPolicy, Policy, TrainParams, TrainingSample, ViewGeometry,
            train,
        };
        // Label W when the first HAF cell is high, E when it is low.
        let samples: Vec<TrainingSample> = (0..40)
            .map(|i| {
                let mut state = [0.0f32; STATE_LEN];
                state[0] = if i % 2 == 0 { 1.0 } else { 0.0 };
                state[7] = (i as f32 * 0.61).sin() * 0.1;
                let label = if i % 2 == 0 {
                    Direction::W
                } else {
                    Direction::E
                };
                TrainingSample { state, label }
            })
            .collect();
        let mut model = train(&samples, &TrainParams::default()).unwrap();
        let paper = LearnedPolicy::new(model.clone());
        assert!(!paper.wants_geometry());
        if let serde_json::Value::Object(map) = &mut model.provenance_mut().params {
            map.insert("state".into(), "aligned".into());
        }
        assert_eq!(StateKind::of(&model), StateKind::Aligned);
        let mut policy = LearnedPolicy::new(model);
        assert!(policy.wants_geometry());
        // The loop's (paper) state says E; the geometry puts the object's top in the
        // first cell of the aligned grid (camera at azimuth 0 looking down -x), which
        // says W.
        let paper_state = [0.0f32; STATE_LEN];
        let ctx = Decision {
            state: &paper_state,
            step_index: 0,
            previous: None,
        };
        assert_eq!(policy.decide(&ctx), Direction::E);
        let object = Cloud {
            points: vec![
                Point::new(-0.05, -0.05, 0.2),
                Point::new(0.05, 0.05, 0.1),
                Point::new(0.0, 0.0, 0.05),
            ],
        };
        let view = ViewGeometry {
            object: &object,
            unexplored: &Cloud::new(),
            camera: camera(0.0, 1.0),
            candidates: &[None; 8],
        };
        let aligned = aligned_state(&object, &Cloud::new(), &camera(0.0, 1.0), (0.0, 0.0));
        assert_eq!(aligned[0], 1.0, "{aligned:?}");
        policy.observe(&view);
        assert_eq!(policy.decide(&ctx), Direction::W);
        policy.reset(0);
        assert_eq!(policy.decide(&ctx), Direction::E);
    }
}
