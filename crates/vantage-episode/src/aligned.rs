//! A richer state beyond the paper: the same 52 numbers, computed in a frame that
//! turns with the camera, and the learned policy that reads it.
//!
//! The paper's state ([`vantage_perception::state_vector`]) bins the clouds on a
//! grid aligned with the world's x and y axes, while the 8 directions it must choose
//! between are defined in the camera image. With a random start azimuth the same
//! scene seen from two azimuths gives rotated grids but the same best image
//! direction, which a linear classifier cannot untangle. Rotating the clouds about
//! the vertical by minus the camera's azimuth first makes the grid's axes the
//! camera's (horizontal forward and image-right), so the features mean the same
//! thing relative to the directions at every azimuth.

use std::sync::Arc;

use nalgebra::{Rotation3, Vector3};
use vantage_core::{Cloud, Direction, Pose};
use vantage_perception::{STATE_LEN, state_vector};
use vantage_policy::{Decision, Model, Policy, ViewGeometry};

/// The camera-aligned state: the clouds rotated about world z by minus the camera's
/// azimuth (read from its optical axis), then [`state_vector`] with the viewpoint
/// relative to the start (`rel`). Zeros when the object has no usable extent, as in
/// the episode loop.
///
/// ```
/// use vantage_core::{Cloud, Point, Pose};
/// use vantage_episode::aligned_state;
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

/// The learned policy over the camera-aligned state ([`aligned_state`]): the same
/// model type and pipeline as [`vantage_policy::LearnedPolicy`], trained on the
/// aligned representation of the same raw data.
#[derive(Debug, Clone)]
pub struct AlignedLearnedPolicy {
    model: Arc<Model>,
    name: String,
    haf: Option<[f32; STATE_LEN]>,
}

impl AlignedLearnedPolicy {
    /// A policy over `model` (trained with `vantage train --state aligned`), named `name`.
    pub fn new(model: Arc<Model>, name: impl Into<String>) -> Self {
        Self {
            model,
            name: name.into(),
            haf: None,
        }
    }
}

impl Policy for AlignedLearnedPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, _seed: u64) {
        self.haf = None;
    }

    fn wants_geometry(&self) -> bool {
        true
    }

    fn observe(&mut self, view: &ViewGeometry<'_>) {
        self.haf = Some(aligned_state(
            view.object,
            view.unexplored,
            &view.camera,
            (0.0, 0.0),
        ));
    }

    fn decide(&mut self, ctx: &Decision<'_>) -> Direction {
        // The relative viewpoint comes from the loop's state; without geometry (a
        // caller that does not call `observe`) the paper's state is used as is.
        let mut state = self.haf.take().unwrap_or(*ctx.state);
        state[STATE_LEN - 2] = ctx.state[STATE_LEN - 2];
        state[STATE_LEN - 1] = ctx.state[STATE_LEN - 1];
        self.model.predict(&state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use vantage_core::Point;
    use vantage_sim::{Viewpoint, Viewsphere};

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
            let sphere = Viewsphere::default();
            let vp = Viewpoint::new(rng.random_range(0.0..6.0), rng.random_range(0.3..1.2));
            // A quarter turn keeps grid cells exact.
            let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
            let turned = |c: &Cloud| Cloud {
                points: c.points.iter().map(|p| turn.cast::<f32>() * p).collect(),
            };
            let vp2 = Viewpoint::new(vp.azimuth + std::f64::consts::FRAC_PI_2, vp.polar);
            let a = aligned_state(&object, &unexplored, &sphere.camera_pose(vp), (0.0, 0.0));
            let b = aligned_state(
                &turned(&object),
                &turned(&unexplored),
                &sphere.camera_pose(vp2),
                (0.0, 0.0),
            );
            for i in 0..STATE_LEN {
                assert!(
                    (a[i] - b[i]).abs() < 1e-4,
                    "seed {seed} vp {vp:?}: feature {i}: {} vs {}",
                    a[i],
                    b[i]
                );
            }
        }
    }
}
