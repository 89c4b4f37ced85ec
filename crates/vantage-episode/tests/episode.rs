//! In-process episodes: determinism, the heuristic's success rate, and the
//! invariants of every trace.

use std::sync::Arc;

use vantage_episode::{EpisodeConfig, EpisodeTrace, SimIo, run_loop, run_sim_episode};
use vantage_policy::{HeuristicPolicy, Policy, RandomPolicy};
use vantage_sim::Robot;

fn robot() -> Arc<Robot> {
    Arc::new(Robot::default_arm())
}

fn run(object: &str, seed: u64, policy: &mut dyn Policy) -> EpisodeTrace {
    run_sim_episode(object, seed, policy, robot(), &EpisodeConfig::default())
        .unwrap_or_else(|e| panic!("episode {object} seed {seed}: {e}"))
}

#[test]
fn an_episode_is_identical_for_the_same_seed() {
    for (object, seed) in [("drill", 3), ("glass", 11), ("bowl", 5)] {
        let a = run(object, seed, &mut RandomPolicy::new(seed));
        let b = run(object, seed, &mut RandomPolicy::new(seed));
        assert_eq!(a, b, "{object} seed {seed}: two runs differ");
    }
}

#[test]
fn different_seeds_give_different_scenes() {
    let a = run("drill", 1, &mut HeuristicPolicy);
    let b = run("drill", 2, &mut HeuristicPolicy);
    assert_ne!(
        (a.views[0].azimuth, a.views[0].fused_points),
        (b.views[0].azimuth, b.views[0].fused_points),
        "seeds 1 and 2 gave the same start view"
    );
}

/// Every trace obeys the loop's rules: one record per view, at most `max_steps`
/// steps, success only at the last view, each step's direction recorded, the
/// fused cloud never shrinking and the unexplored region never growing.
#[test]
fn traces_obey_the_loop_rules() {
    let config = EpisodeConfig::default();
    for seed in 0..12u64 {
        let object = [
            "drill",
            "glass",
            "bowl",
            "square_prism",
            "rectangular_prism",
        ][seed as usize % 5];
        let t = run(object, seed, &mut RandomPolicy::new(seed));
        let context = format!("{object} seed {seed}: {t:#?}");
        assert_eq!(t.views.len() as u32, t.steps + 1, "{context}");
        assert!(t.steps <= config.episode.max_steps, "{context}");
        assert_eq!(t.success, t.views.last().unwrap().success, "{context}");
        assert!(
            t.views[..t.views.len() - 1]
                .iter()
                .all(|v| !v.success && v.taken.is_some()),
            "{context}"
        );
        for w in t.views.windows(2) {
            assert!(
                w[1].fused_points >= w[0].fused_points,
                "fused cloud shrank: {context}"
            );
            assert!(
                w[1].unexplored_points <= w[0].unexplored_points,
                "unexplored region grew: {context}"
            );
        }
        if t.success {
            let g = t.grasp.as_ref().expect("a successful episode has a grasp");
            assert!(g.quality >= config.grasp.quality_threshold, "{context}");
            assert!(g.width <= config.grasp.opening, "{context}");
        } else {
            assert!(!t.reason.is_empty(), "{context}");
        }
    }
}

/// The check: on the built-in drill and glass, the heuristic policy
/// reaches a good grasp within 5 steps from most starts where the first view
/// fails. Prints the count; asserts a majority.
#[test]
fn heuristic_succeeds_on_drill_and_glass_from_most_failing_starts() {
    let robot = robot();
    let config = EpisodeConfig::default();
    for object in ["drill", "glass"] {
        let (mut starts, mut successes) = (0, 0);
        for seed in 0..200u64 {
            if starts == 50 {
                break;
            }
            let mut policy = HeuristicPolicy;
            let (mut io, sphere, start) =
                SimIo::sample(object, seed, robot.clone(), &config).unwrap();
            let trace = run_loop(
                &mut io,
                &mut policy,
                &robot,
                &sphere,
                start,
                &config.episode,
                (object, seed),
            )
            .unwrap();
            if trace.success && trace.steps == 0 {
                continue; // the first view already gives a good grasp: not a start of the protocol
            }
            starts += 1;
            successes += trace.success as u32;
        }
        println!(
            "heuristic on {object}: {successes} of {starts} failing starts reach a good grasp within 5 steps"
        );
        assert_eq!(
            starts, 50,
            "{object}: fewer than 50 failing starts in 200 seeds"
        );
        assert!(
            successes * 2 > starts,
            "{object}: heuristic succeeded from only {successes} of {starts} starts"
        );
    }
}
