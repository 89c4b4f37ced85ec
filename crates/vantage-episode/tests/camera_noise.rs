//! The evaluation with a realistic camera (docs/EVALUATION.md, "A realistic
//! camera"): off by default it is the committed evaluation; on, a view's noise is a
//! function of the scene seed and the view index only, and a noisy evaluation keeps
//! the noise-free run's starts and gives the same outcomes whole and in shards.

use std::path::Path;
use std::sync::Arc;

use vantage_episode::{
    EpisodeConfig, EpisodeIo, EvalParams, EvalReport, LoadedProtocol, Method, ResultsFile, Shard,
    SimIo, StartCamera, ViewTarget, evaluate, evaluate_shard, merge_results, method_from_name,
    run_method,
};
use vantage_sim::{CameraModel, NoiseModel, Robot};

fn protocol(name: &str) -> LoadedProtocol {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../protocols/{name}.toml"));
    LoadedProtocol::load(path).unwrap()
}

/// The start view's object cloud of `scene_seed`'s scene of `object`, its noise
/// drawn from `noise_seed`, as view `view` of an episode.
fn start_cloud(
    object: &str,
    scene_seed: u64,
    noise_seed: u64,
    view: u32,
    config: &EpisodeConfig,
) -> Vec<[u32; 3]> {
    let robot = Arc::new(Robot::default_arm());
    let (io, _, (viewpoint, joints)) = SimIo::sample(object, scene_seed, robot.clone(), config)
        .expect("the scene of a committed start");
    let mut io = SimIo::new((*io.scene).clone(), robot, config, noise_seed).unwrap();
    let obs = io
        .observe(&ViewTarget {
            viewpoint,
            joints,
            direction: None,
            step_index: view,
        })
        .unwrap();
    assert!(obs.object.len() > 100, "{object} {scene_seed}: object seen");
    obs.object
        .points
        .iter()
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

#[test]
fn noise_off_keeps_the_committed_outcomes() {
    // The default configuration renders through the noise model's path with the
    // model off; the paper protocol's committed per-start outcomes must stay.
    let paper = protocol("paper");
    let config = paper.config();
    assert_eq!(config.noise, NoiseModel::off());
    assert_eq!(paper.params().start_camera, StartCamera::Reference);
    let committed = ResultsFile::load(paper.reference_results().unwrap()).unwrap();
    let report = &committed.report;
    let robot = Arc::new(Robot::default_arm());
    let params = paper.params();
    // A few starts of every object (the starts are in object order).
    let picks: Vec<usize> = (0..report.starts.len()).step_by(97).collect();
    assert!(picks.len() >= 8, "{picks:?}");
    for name in ["random", "heuristic", "learned"] {
        let m = report.methods.iter().position(|n| n == name).unwrap();
        let method = method_from_name(name, &[]).unwrap();
        for &i in &picks {
            let start = &report.starts[i];
            let got = run_method(&method, start, &robot, &config, &params).unwrap();
            let want = report.results[m][i];
            assert_eq!(
                got,
                (want.success, want.steps),
                "{name} from start {i} ({} seed {})",
                start.object,
                start.seed
            );
        }
    }
}

#[test]
fn a_view_with_noise_depends_on_the_seed_and_the_view_only() {
    let off = EpisodeConfig::default();
    let on = EpisodeConfig {
        noise: NoiseModel::kinect(),
        ..EpisodeConfig::default()
    };
    let (object, seed) = ("drill", 3);
    let clean = start_cloud(object, seed, seed, 0, &off);
    // Off, the noise seed and the view index change nothing.
    assert_eq!(start_cloud(object, seed, seed + 11, 2, &off), clean);
    // On: the same seed and view give the same cloud, bit for bit ...
    let noisy = start_cloud(object, seed, seed, 0, &on);
    assert_eq!(start_cloud(object, seed, seed, 0, &on), noisy);
    assert_ne!(noisy, clean, "the noise model changes the cloud");
    // ... another seed, or the same viewpoint as another view, another cloud.
    assert_ne!(start_cloud(object, seed, seed + 1, 0, &on), noisy);
    assert_ne!(start_cloud(object, seed, seed, 1, &on), noisy);
    // View k of seed s draws from s + k (the camera_sim node's rule).
    assert_eq!(start_cloud(object, seed, seed + 1, 0, &on), {
        start_cloud(object, seed, seed, 1, &on)
    });
    // The D435 depth camera with its noise: deterministic as well, and another cloud.
    let mut d435 = EpisodeConfig::default();
    d435.camera.intrinsics = CameraModel::D435Depth.intrinsics();
    d435.noise = NoiseModel::d435(&d435.camera.intrinsics);
    let depth = start_cloud(object, seed, seed, 0, &d435);
    assert_eq!(start_cloud(object, seed, seed, 0, &d435), depth);
    assert_ne!(depth, noisy);
}

fn outcomes(r: &EvalReport) -> Vec<Vec<(bool, u32)>> {
    r.results
        .iter()
        .map(|m| m.iter().map(|e| (e.success, e.steps)).collect())
        .collect()
}

#[test]
fn a_noisy_evaluation_has_the_reference_starts_and_is_the_same_in_shards() {
    let robot = Arc::new(Robot::default_arm());
    let params = EvalParams {
        objects: vec!["bowl".into(), "rectangular_prism".into()],
        poses_per_object: 4,
        seed: 3,
        oracle_depth: 1,
        oracle_prune: true,
        start_camera: StartCamera::Reference,
    };
    let kinect = protocol("paper_kinect").config();
    assert_eq!(kinect.noise, NoiseModel::kinect());
    let methods = [Method::Heuristic, Method::Oracle];
    let noisy = evaluate(&params, &methods, &robot, &kinect, &|| {}).unwrap();
    let clean = evaluate(
        &params,
        &methods,
        &robot,
        &protocol("paper").config(),
        &|| {},
    )
    .unwrap();
    assert_eq!(noisy.starts, clean.starts, "the noise-free run's starts");
    assert!(noisy.starts.len() >= 4, "{:?}", noisy.starts);
    assert_eq!(
        (noisy.noise, clean.noise),
        (kinect.noise, NoiseModel::off())
    );
    // Two shards (other threads, other episodes beside each), merged in reverse
    // order: the whole run's starts and outcomes.
    let count = 2;
    let shards: Vec<ResultsFile> = (0..count)
        .rev()
        .map(|index| ResultsFile {
            code_version: "test".into(),
            created: String::new(),
            models: Vec::new(),
            protocol: None,
            report: evaluate_shard(
                &params,
                Shard { index, count },
                &methods,
                &robot,
                &kinect,
                &|| {},
            )
            .unwrap(),
            seconds: 0.0,
            shard: Some(Shard { index, count }),
        })
        .collect();
    let merged = merge_results(shards).unwrap().report;
    assert_eq!(merged.starts, noisy.starts);
    assert_eq!(outcomes(&merged), outcomes(&noisy));
    assert_eq!((merged.camera, merged.noise), (noisy.camera, noisy.noise));
    // Filtered with the episodes' own noisy camera, no start's first (noisy) view
    // has a good grasp: no success after 0 steps.
    let own = EvalParams {
        start_camera: StartCamera::Episode,
        ..params.clone()
    };
    let own_run = evaluate(&own, &[Method::Heuristic], &robot, &kinect, &|| {}).unwrap();
    assert!(own_run.results[0].iter().all(|e| e.steps > 0 || !e.success));
}
