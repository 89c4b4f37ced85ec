//! The in-process episode: simulated arm, scene and camera, direct library calls.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vantage_grasp::{GraspOutcome, synthesize};
use vantage_policy::Policy;
use vantage_sim::{
    DepthCamera, Mesh, PoseSampling, Robot, Scene, TableSpec, Viewpoint, Viewsphere, sample_start,
};

use crate::{
    EpisodeConfig, EpisodeError, EpisodeIo, EpisodeTrace, Observation, Stitcher, ViewTarget,
    run_loop,
};

/// Seed salts, so that pose, start viewpoint and noise draw from independent streams.
const POSE_SALT: u64 = 0x000B_1EC7;
const START_SALT: u64 = 0x0005_7A27;

/// A start view: a reachable viewpoint and the arm joints that reach it.
pub type StartView = (Viewpoint, Vec<f64>);

/// What scene sampling gives: the scene (or the world built on it), the viewsphere
/// around the object, and the start view.
pub type Sampled<T> = (T, Viewsphere, StartView);

/// The simulated world of one episode: scene, arm, camera and the fusion state.
///
/// `Clone` is cheap enough to branch an episode (training-data generation tries
/// each direction from the same state).
#[derive(Clone)]
pub struct SimIo {
    /// The scene (object, pose, table).
    pub scene: Arc<Scene>,
    world_mesh: Arc<Mesh>,
    robot: Arc<Robot>,
    camera: DepthCamera,
    stitcher: Stitcher,
    grasp: vantage_grasp::GraspParams,
    noise_seed: u64,
    last: Option<Observation>,
}

impl SimIo {
    /// Builds the world for `scene`, with an empty fusion state.
    pub fn new(
        scene: Scene,
        robot: Arc<Robot>,
        config: &EpisodeConfig,
        seed: u64,
    ) -> Result<Self, EpisodeError> {
        let stitcher =
            Stitcher::new(config.stitch.clone()).map_err(|e| EpisodeError::Setup(e.to_string()))?;
        let world_mesh = Arc::new(scene.world_mesh());
        Ok(Self {
            scene: Arc::new(scene),
            world_mesh,
            robot,
            camera: config.camera,
            stitcher,
            grasp: config.grasp.clone(),
            noise_seed: seed,
            last: None,
        })
    }

    /// Samples the scene and start viewpoint of `seed` for `object` (see [`sample_scene`]).
    pub fn sample(
        object: &str,
        seed: u64,
        robot: Arc<Robot>,
        config: &EpisodeConfig,
    ) -> Result<Sampled<Self>, EpisodeError> {
        let (scene, sphere, start) = sample_scene(object, seed, &robot, config)?;
        let io = Self::new(scene, robot, config, seed)?;
        Ok((io, sphere, start))
    }

    /// The fused clouds of the latest view, if any.
    pub fn last_observation(&self) -> Option<&Observation> {
        self.last.as_ref()
    }

    /// The arm.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
}

impl EpisodeIo for SimIo {
    fn observe(&mut self, target: &ViewTarget) -> Result<Observation, EpisodeError> {
        let k = target.step_index;
        let fail = |message: String| EpisodeError::Observe {
            step_index: k,
            message,
        };
        let pose = self
            .robot
            .camera_pose(&target.joints)
            .map_err(|e| fail(e.to_string()))?;
        let depth = self
            .camera
            .render(
                &self.world_mesh,
                &pose,
                self.noise_seed.wrapping_add(k as u64),
            )
            .map_err(|e| fail(e.to_string()))?;
        let obs = self
            .stitcher
            .add_view(&depth.cloud(), &pose)
            .map_err(|e| fail(e.to_string()))?;
        self.last = Some(obs.clone());
        Ok(obs)
    }

    fn synthesize(
        &mut self,
        obs: &Observation,
        step_index: u32,
    ) -> Result<GraspOutcome, EpisodeError> {
        synthesize(&obs.object, &obs.table, &obs.unexplored, &self.grasp).map_err(|e| {
            EpisodeError::Synthesize {
                step_index,
                message: e.to_string(),
            }
        })
    }
}

/// Samples the scene of `object` and `seed`: the object pose, the viewsphere around
/// it, and a reachable start viewpoint with its joints.
///
/// The object pose and the start viewpoint come from independent seeded streams,
/// so the same seed gives the same scene whatever the policy. The `camera_sim` node
/// calls this too, so a scene over DDS is the in-process scene of the same seed.
pub fn sample_scene(
    object: &str,
    seed: u64,
    robot: &Robot,
    config: &EpisodeConfig,
) -> Result<Sampled<Scene>, EpisodeError> {
    let setup =
        |e: &dyn std::fmt::Display| EpisodeError::Setup(format!("{object} seed {seed}: {e}"));
    let mesh = vantage_sim::object_mesh(object).map_err(|e| setup(&e))?;
    let sampling = PoseSampling {
        opening: config.grasp.opening as f64,
        standing_probability: config.scene.standing_probability,
        xy_range: config.scene.xy_range,
    };
    let mut pose_rng = ChaCha8Rng::seed_from_u64(seed ^ POSE_SALT);
    let pose =
        vantage_sim::sample_object_pose(&mesh, &mut pose_rng, &sampling).map_err(|e| setup(&e))?;
    let scene = Scene {
        object_name: object.to_string(),
        object: mesh,
        object_pose: pose,
        table: TableSpec::default(),
    };
    let sphere = Viewsphere {
        centre: scene.viewsphere_centre(),
        radius: config.scene.radius,
        max_polar: config.scene.max_polar_deg.to_radians(),
    };
    let mut start_rng = ChaCha8Rng::seed_from_u64(seed ^ START_SALT);
    let start = sample_start(robot, &sphere, &mut start_rng).map_err(|e| setup(&e))?;
    Ok((scene, sphere, start))
}

/// Runs one whole in-process episode of `object` and `seed` with `policy`.
///
/// ```no_run
/// use std::sync::Arc;
/// use vantage_episode::{EpisodeConfig, run_sim_episode};
/// let robot = Arc::new(vantage_sim::Robot::default_arm());
/// let mut policy = vantage_policy::HeuristicPolicy;
/// let trace = run_sim_episode("drill", 3, &mut policy, robot, &EpisodeConfig::default()).unwrap();
/// println!("success {} after {} steps", trace.success, trace.steps);
/// ```
pub fn run_sim_episode(
    object: &str,
    seed: u64,
    policy: &mut dyn Policy,
    robot: Arc<Robot>,
    config: &EpisodeConfig,
) -> Result<EpisodeTrace, EpisodeError> {
    let (mut io, sphere, start) = SimIo::sample(object, seed, robot.clone(), config)?;
    run_loop(
        &mut io,
        policy,
        &robot,
        &sphere,
        start,
        &config.episode,
        (object, seed),
    )
}
