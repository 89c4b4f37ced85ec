//! The example external policy (policies/external/heuristic.py, run by `python3`)
//! reproduces the built-in heuristic exactly through the external interface: the
//! same trace, view for view, including workspace violations, and the committed
//! evaluation's heuristic outcomes.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use vantage_episode::{
    EpisodeConfig, EpisodeError, EpisodeTrace, EvalParams, LoopConfig, Method, ResultsFile, SimIo,
    run_loop, run_method,
};
use vantage_policy::{
    DecideError, ExternalCommand, ExternalPolicy, HeuristicPolicy, Policy, PolicySpec,
};
use vantage_sim::Robot;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn heuristic_py() -> ExternalCommand {
    let script = repo().join("policies/external/heuristic.py");
    ExternalCommand::parse(&format!("python3 {}", script.display())).unwrap()
}

fn episode(
    object: &str,
    seed: u64,
    policy: &mut dyn Policy,
    robot: &Arc<Robot>,
) -> Result<EpisodeTrace, EpisodeError> {
    episode_in(object, seed, policy, robot, &LoopConfig::default())
}

/// [`episode`] with this loop (the committed results ran the paper's).
fn episode_in(
    object: &str,
    seed: u64,
    policy: &mut dyn Policy,
    robot: &Arc<Robot>,
    episode: &LoopConfig,
) -> Result<EpisodeTrace, EpisodeError> {
    let config = EpisodeConfig {
        episode: episode.clone(),
        ..EpisodeConfig::default()
    };
    let (mut io, sphere, start) = SimIo::sample(object, seed, robot.clone(), &config)?;
    run_loop(
        &mut io,
        policy,
        robot,
        &sphere,
        start,
        &config.episode,
        (object, seed),
    )
}

/// A workspace violation: the proposed step was replaced.
fn replaced(trace: &EpisodeTrace) -> bool {
    trace
        .views
        .iter()
        .any(|v| v.taken.is_some() && v.taken != v.proposed)
}

#[test]
fn external_heuristic_reproduces_the_builtin_heuristic_exactly() {
    let robot = Arc::new(Robot::default_arm());
    let reference = ResultsFile::load(repo().join("results/2026-12-13/results.json"))
        .unwrap()
        .report;
    let heuristic = reference
        .methods
        .iter()
        .position(|m| m == "heuristic")
        .unwrap();
    // The first 2 starts of each object, and every 100th start.
    let mut picked: Vec<usize> = Vec::new();
    for object in &reference.params.objects {
        picked.extend(
            (0..reference.starts.len())
                .filter(|&i| &reference.starts[i].object == object)
                .take(2),
        );
    }
    picked.extend((0..reference.starts.len()).step_by(100));
    picked.sort_unstable();
    picked.dedup();
    let checked: Vec<bool> = picked
        .par_iter()
        .map(|&i| {
            let start = &reference.starts[i];
            // The project's loop (no revisits): the same trace through the interface.
            let builtin = episode(&start.object, start.seed, &mut HeuristicPolicy, &robot).unwrap();
            let mut external = ExternalPolicy::new(heuristic_py());
            let mut via_ext = episode(&start.object, start.seed, &mut external, &robot).unwrap();
            assert_eq!(via_ext.policy, format!("ext:{}", heuristic_py()));
            via_ext.policy = builtin.policy.clone();
            assert_eq!(via_ext, builtin, "start {i} {start:?}");
            // The paper's loop, which the committed results ran.
            let paper = LoopConfig::paper();
            let builtin = episode_in(
                &start.object,
                start.seed,
                &mut HeuristicPolicy,
                &robot,
                &paper,
            )
            .unwrap();
            let mut via_ext =
                episode_in(&start.object, start.seed, &mut external, &robot, &paper).unwrap();
            via_ext.policy = builtin.policy.clone();
            assert_eq!(via_ext, builtin, "start {i} {start:?} (paper's loop)");
            let want = &reference.results[heuristic][i];
            assert_eq!(
                (via_ext.success, via_ext.steps),
                (want.success, want.steps),
                "start {i} {start:?} against the committed results"
            );
            replaced(&builtin)
        })
        .collect();
    let violations = checked.iter().filter(|&&r| r).count();
    assert!(
        violations > 0,
        "none of the {} starts had a workspace violation: pick starts that do",
        picked.len()
    );
}

#[test]
fn an_external_method_runs_through_the_evaluation_like_the_builtin_one() {
    let robot = Arc::new(Robot::default_arm());
    let config = EpisodeConfig::default();
    let spec = format!("ext:{}", heuristic_py());
    let PolicySpec::External(command) = PolicySpec::parse(&spec, None).unwrap() else {
        panic!("{spec} is not an external spec")
    };
    let external = Method::External {
        name: spec.clone(),
        command,
    };
    assert_eq!(external.name(), spec);
    let start = vantage_episode::Start {
        object: "rectangular_prism".into(),
        pose: 0,
        seed: vantage_episode::pose_seed(0, 0),
    };
    assert_eq!(
        run_method(&external, &start, &robot, &config, &EvalParams::default()).unwrap(),
        run_method(
            &Method::Heuristic,
            &start,
            &robot,
            &config,
            &EvalParams::default()
        )
        .unwrap()
    );
}

#[test]
fn a_failing_external_program_fails_the_episode_with_its_reason() {
    let robot = Arc::new(Robot::default_arm());
    // Answers garbage to the first request.
    let command = ExternalCommand {
        program: "python3".into(),
        args: vec!["-c".into(), "input(); print('not json', flush=True)".into()],
    };
    let mut policy = ExternalPolicy::new(command);
    // Pose 0 of the rectangular prism is a start: its first view has no good grasp.
    let err = episode(
        "rectangular_prism",
        vantage_episode::pose_seed(0, 0),
        &mut policy,
        &robot,
    )
    .unwrap_err();
    match &err {
        EpisodeError::Policy {
            step_index: 0,
            source: DecideError::BadAnswer { line, .. },
        } => assert_eq!(line, "not json"),
        other => panic!("{other}"),
    }
    // The reason is in the error's chain of causes, as `{:#}` prints it.
    let chain = vantage_core::error_chain(&err);
    assert!(
        chain.contains("policy at view 0") && chain.contains("not json"),
        "{chain}"
    );
}
