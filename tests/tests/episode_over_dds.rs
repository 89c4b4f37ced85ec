//! The four node processes on a private domain: episodes started through
//! `/viewpoint_policy/start_episode` end with the `/grasp_result` of the in-process
//! runner for the same object, seed and policy.

use crate::robustness::Episodes;
use crate::same_episode;

use std::sync::Arc;
use std::time::Duration;

use vantage_episode::{EpisodeConfig, run_sim_episode};
use vantage_integration_tests::Nodes;

const DOMAIN: u16 = 31;
const NODES: [&str; 4] = [
    "camera_sim",
    "stitcher",
    "grasp_synthesizer",
    "viewpoint_policy",
];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dds_episodes_equal_in_process_episodes() {
    let mut nodes = Nodes::new("episode_over_dds", DOMAIN).unwrap();
    for n in NODES {
        nodes.spawn(n, &[]).unwrap();
    }
    nodes.wait_for_logs(" up", Duration::from_secs(30)).unwrap();
    let episodes = Episodes::new(DOMAIN, "episode_test");
    let robot = Arc::new(vantage_sim::Robot::default_arm());
    let config = EpisodeConfig::default();
    let mut multi_step = false;
    for (object, seed, policy) in [
        ("drill", 3u64, "heuristic"),
        ("bowl", 5, "heuristic"),
        ("square_prism", 2, "random"),
    ] {
        let mut p = vantage_policy::policy_from_spec(policy, seed).unwrap();
        let want = run_sim_episode(object, seed, p.as_mut(), robot.clone(), &config).unwrap();
        let got = episodes
            .run((object, seed, policy), Duration::from_secs(120))
            .await;
        same_episode::assert_same_episode(&got, &want, &format!("{object} seed {seed} {policy}"));
        multi_step |= want.steps >= 2;
    }
    assert!(multi_step, "no episode took >= 2 steps; pick other seeds");
    assert!(nodes.all_running());
}
