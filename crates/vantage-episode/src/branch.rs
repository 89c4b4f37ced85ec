//! Shared helpers of data generation, the oracle and the evaluation: seed mixing,
//! scenes of generated shapes, and one branched step of an episode.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vantage_core::Direction;
use vantage_grasp::GraspOutcome;
use vantage_sim::{
    PoseSampling, Robot, Scene, TableSpec, Viewpoint, Viewsphere, reach, sample_start,
};

use crate::shapes::{GENERATED_PREFIX, generated_shape};
use crate::{EpisodeConfig, EpisodeError, EpisodeIo, Observation, SimIo, ViewTarget};

/// SplitMix64 of `a` combined with `b`: independent, well-spread seeds for every
/// (run seed, object, sample, ...) tuple, whatever order they are computed in.
pub(crate) fn mix_seed(a: u64, b: u64) -> u64 {
    let mut z = a ^ b
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const SHAPE_SALT: u64 = 0x5_4A9E;
const POSE_SALT: u64 = 0x9_05E;
const START_SALT: u64 = 0x57_A27;

/// A sampled world: the I/O, its viewsphere and the start (viewpoint, joints).
pub(crate) type World = (SimIo, Viewsphere, (Viewpoint, Vec<f64>));

/// A scene for `spec` (a built-in object, a mesh path, or `gen:<kind>` for a random
/// generated shape) from `seed`: the object's name, the world and the start.
pub(crate) fn scene_of(
    spec: &str,
    seed: u64,
    robot: &Arc<Robot>,
    config: &EpisodeConfig,
) -> Result<World, EpisodeError> {
    let setup = |e: &dyn std::fmt::Display| EpisodeError::Setup(format!("{spec} seed {seed}: {e}"));
    let (name, mesh) = match spec.strip_prefix(GENERATED_PREFIX) {
        Some(kind) => generated_shape(kind, &mut ChaCha8Rng::seed_from_u64(seed ^ SHAPE_SALT))
            .ok_or_else(|| setup(&format!("unknown generated shape kind {kind:?}")))?,
        None => (
            spec.to_string(),
            vantage_sim::object_mesh(spec).map_err(|e| setup(&e))?,
        ),
    };
    let sampling = PoseSampling {
        opening: f64::from(config.grasp.opening),
        standing_probability: config.scene.standing_probability,
        xy_range: config.scene.xy_range,
    };
    let pose = vantage_sim::sample_object_pose(
        &mesh,
        &mut ChaCha8Rng::seed_from_u64(seed ^ POSE_SALT),
        &sampling,
    )
    .map_err(|e| setup(&e))?;
    let scene = Scene {
        object_name: name,
        object: mesh,
        object_pose: pose,
        table: TableSpec::default(),
    };
    let sphere = Viewsphere {
        centre: scene.viewsphere_centre(),
        radius: config.scene.radius,
        max_polar: config.scene.max_polar_deg.to_radians(),
    };
    let start = sample_start(
        robot,
        &sphere,
        &mut ChaCha8Rng::seed_from_u64(seed ^ START_SALT),
    )
    .map_err(|e| setup(&e))?;
    let io = SimIo::new(scene, robot.clone(), config, seed)?;
    Ok((io, sphere, start))
}

/// The view one step in `dir` from `from`, if the arm can reach it.
pub(crate) fn next_target(
    robot: &Robot,
    sphere: &Viewsphere,
    from: &ViewTarget,
    dir: Direction,
    step_rad: f64,
) -> Option<ViewTarget> {
    let vp = sphere.step(from.viewpoint, dir, step_rad);
    let joints = reach(robot, sphere, vp, &from.joints).ok()?;
    Some(ViewTarget {
        viewpoint: vp,
        joints,
        direction: Some(dir),
        step_index: from.step_index + 1,
    })
}

/// Observes `target` with `io` and synthesizes a grasp on the result.
pub(crate) fn view(
    io: &mut SimIo,
    target: &ViewTarget,
) -> Result<(Observation, GraspOutcome), EpisodeError> {
    let obs = io.observe(target)?;
    let outcome = io.synthesize(&obs, target.step_index)?;
    Ok((obs, outcome))
}

/// The quality of an outcome's best pair, 0 if none was scored.
pub(crate) fn quality(outcome: &GraspOutcome) -> f32 {
    outcome.grasp.as_ref().map_or(0.0, |g| g.quality)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixed_seeds_differ_and_repeat() {
        let a: Vec<u64> = (0..100).map(|i| mix_seed(7, i)).collect();
        let mut sorted = a.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 100);
        assert_eq!(a[5], mix_seed(7, 5));
        assert_ne!(mix_seed(7, 5), mix_seed(8, 5));
    }
}
