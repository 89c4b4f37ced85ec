//! No method spends a step on a viewpoint already observed (issue 17): with
//! `LoopConfig::no_revisit` (the default), every view of an episode is at least half
//! a step from every earlier view, unless no direction that avoids a revisit was
//! reachable; the paper's loop (`no_revisit = false`) may revisit.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use vantage_core::Direction;
use vantage_episode::{
    EpisodeConfig, EpisodeTrace, LoopConfig, SimIo, pose_seed, revisits, run_loop,
};
use vantage_policy::{
    Decision, Explore3dPolicy, ExternalCommand, ExternalPolicy, HeuristicPolicy, LearnedPolicy,
    Model, Policy, RandomPolicy,
};
use vantage_sim::{Robot, Viewpoint, reach};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The oscillation seen on real meshes (NW, E, NW, E, ...: two viewpoints): W,
/// then always back where it came from.
struct Oscillator;

impl Policy for Oscillator {
    fn name(&self) -> &str {
        "oscillator"
    }

    fn reset(&mut self, _seed: u64) {}

    fn decide(&mut self, ctx: &Decision<'_>) -> Direction {
        ctx.previous
            .and_then(|d| Direction::from_index((d.index() + 4) % 8))
            .unwrap_or(Direction::W)
    }
}

fn policy(name: &str, seed: u64) -> Box<dyn Policy> {
    match name {
        "random" => Box::new(RandomPolicy::new(seed)),
        "heuristic" => Box::new(HeuristicPolicy),
        "learned" => Box::new(LearnedPolicy::new(Model::shipped().unwrap())),
        "learned_paper" => Box::new(LearnedPolicy::new(
            Model::load(repo().join("policies/paper_model.json")).unwrap(),
        )),
        "explore3d" => Box::new(Explore3dPolicy::default()),
        "ext:heuristic.py" => {
            let script = repo().join("policies/external/heuristic.py");
            Box::new(ExternalPolicy::new(
                ExternalCommand::parse(&format!("python3 {}", script.display())).unwrap(),
            ))
        }
        "oscillator" => Box::new(Oscillator),
        other => panic!("{other}"),
    }
}

/// An episode and the views in it that revisit an earlier one although a
/// direction avoiding every earlier view was reachable (replaying the arm).
fn run(name: &str, object: &str, seed: u64, episode: &LoopConfig) -> (EpisodeTrace, Vec<String>) {
    let robot = Arc::new(Robot::default_arm());
    let config = EpisodeConfig {
        episode: episode.clone(),
        ..EpisodeConfig::default()
    };
    let (mut io, sphere, start) = SimIo::sample(object, seed, robot.clone(), &config).unwrap();
    let mut p = policy(name, seed);
    let trace = run_loop(
        &mut io,
        p.as_mut(),
        &robot,
        &sphere,
        start.clone(),
        &config.episode,
        (object, seed),
    )
    .unwrap();
    let step = config.episode.step_deg.to_radians();
    let (mut at, mut joints) = start;
    let mut seen = vec![at];
    let mut bad = Vec::new();
    for v in &trace.views[1..] {
        let vp = Viewpoint::new(v.azimuth, v.polar);
        if revisits(&seen, vp, step / 2.0) {
            let avoidable = Direction::ALL.into_iter().any(|d| {
                let c = sphere.step(at, d, step);
                !revisits(&seen, c, step / 2.0) && reach(&robot, &sphere, c, &joints).is_ok()
            });
            if avoidable {
                bad.push(format!(
                    "{name} {object} seed {seed}: view {} (az {:.1}, polar {:.1} deg) revisits; directions {:?}",
                    v.view,
                    v.azimuth.to_degrees(),
                    v.polar.to_degrees(),
                    trace.directions()
                ));
            }
        }
        joints = reach(&robot, &sphere, vp, &joints).unwrap();
        seen.push(vp);
        at = vp;
    }
    (trace, bad)
}

/// Several seeded starts of three objects (the first poses of the paper's seed).
fn cases(methods: &[&'static str]) -> Vec<(&'static str, &'static str, u64)> {
    let mut cases = Vec::new();
    for &m in methods {
        for object in ["square_prism", "rectangular_prism", "bowl"] {
            for pose in 0..4 {
                cases.push((m, object, pose_seed(0, pose)));
            }
        }
    }
    cases
}

#[test]
fn no_method_revisits_a_viewpoint() {
    let methods = [
        "random",
        "heuristic",
        "learned",
        "learned_paper",
        "explore3d",
        "ext:heuristic.py",
        "oscillator",
    ];
    let episode = LoopConfig::default();
    assert!(episode.no_revisit, "the project's loop avoids revisits");
    let runs: Vec<(&str, EpisodeTrace, Vec<String>)> = cases(&methods)
        .par_iter()
        .map(|&(m, o, s)| {
            let (trace, bad) = run(m, o, s, &episode);
            (m, trace, bad)
        })
        .collect();
    let bad: Vec<&String> = runs.iter().flat_map(|(_, _, b)| b).collect();
    assert!(bad.is_empty(), "{bad:#?}");
    // Every method took steps, so the check had something to check.
    for m in methods {
        let steps: u32 = runs
            .iter()
            .filter(|(name, _, _)| *name == m)
            .map(|(_, t, _)| t.steps)
            .sum();
        assert!(steps >= 8, "{m}: only {steps} steps in all its episodes");
    }
}

/// Regression (issue 17): a policy that alternates between two viewpoints spent
/// its steps on views it had already seen; the paper's loop still lets it.
#[test]
fn an_oscillating_policy_revisits_only_in_the_papers_loop() {
    let cases = cases(&["oscillator"]);
    let revisits_in = |episode: LoopConfig| -> usize {
        cases
            .par_iter()
            .map(|&(m, o, s)| run(m, o, s, &episode).1.len())
            .sum()
    };
    assert!(
        revisits_in(LoopConfig::paper()) > 0,
        "the check finds revisits"
    );
    assert_eq!(revisits_in(LoopConfig::default()), 0);
}
