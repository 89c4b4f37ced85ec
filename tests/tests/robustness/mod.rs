//! Shared by the tests that run whole episodes over DDS (robustness, episode, arm):
//! the node set with short timeouts, and a test node that starts episodes and reads
//! `/grasp_result`.

use std::sync::Arc;
use std::time::Duration;

use vantage_episode::{EpisodeConfig, EpisodeTrace, run_sim_episode};
use vantage_integration_tests::{Nodes, context};
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::vantage_msgs::{
    GraspResult, StartEpisode, StartEpisodeRequest, StartEpisodeResponse,
};
use vantage_ros::ros2_client::Subscription;
use vantage_ros::{NoParams, NodeHandle, RosArgs, qos};

use crate::same_episode::{StartClient, start_episode};

/// The four nodes, in start order.
pub const NODES: [&str; 4] = [
    "camera_sim",
    "stitcher",
    "grasp_synthesizer",
    "viewpoint_policy",
];

/// The policy's timeouts in these tests: a lost node fails the episode in 4 s.
pub const POLICY_ARGS: [&str; 4] = [
    "-p",
    "observe_timeout_s:=4.0",
    "-p",
    "synthesize_timeout_s:=4.0",
];

/// Starts node `name` (the policy with [`POLICY_ARGS`]).
pub fn spawn(nodes: &mut Nodes, name: &str) {
    let args: &[&str] = if name == "viewpoint_policy" {
        &POLICY_ARGS
    } else {
        &[]
    };
    nodes.spawn(name, args).unwrap();
}

/// Starts the four nodes and waits for their "up" lines.
pub fn spawn_all(nodes: &mut Nodes) {
    for n in NODES {
        spawn(nodes, n);
    }
    nodes.wait_for_logs(" up", Duration::from_secs(30)).unwrap();
}

/// The in-process episode of the same object, seed and policy.
pub fn in_process(object: &str, seed: u64, policy: &str) -> EpisodeTrace {
    let mut p = vantage_policy::policy_from_spec(policy, seed).unwrap();
    let robot = Arc::new(vantage_sim::Robot::default_arm());
    run_sim_episode(object, seed, p.as_mut(), robot, &EpisodeConfig::default()).unwrap()
}

/// A test node that starts episodes and reads their results.
pub struct Episodes {
    pub node: NodeHandle<NoParams>,
    results: Subscription<GraspResult>,
    start: StartClient,
}

impl Episodes {
    /// The test node `name` on `domain`.
    pub fn new(domain: u16, name: &str) -> Self {
        let ctx = context(domain).unwrap();
        let mut node =
            NodeHandle::<NoParams>::with_context(&ctx, name, &RosArgs::default()).unwrap();
        let results = node
            .subscription::<GraspResult>("/grasp_result", qos::transient_local())
            .unwrap();
        let start = node
            .client::<StartEpisode>("/viewpoint_policy/start_episode")
            .unwrap();
        Self {
            node,
            results,
            start,
        }
    }

    /// Runs episode `object`, `seed`, `policy` to its `/grasp_result`
    /// ([`run_episode`](crate::same_episode::run_episode)).
    pub async fn run(&self, episode: (&str, u64, &str), result_timeout: Duration) -> GraspResult {
        crate::same_episode::run_episode(
            &self.node,
            &self.start,
            &self.results,
            episode,
            result_timeout,
        )
        .await
    }

    /// Calls `start_episode`, re-sent while lost (discovery included, 30 s at most).
    pub async fn start(&self, object: &str, seed: u64, policy: &str) -> StartEpisodeResponse {
        let req = StartEpisodeRequest {
            object: object.into(),
            seed,
            policy: policy.into(),
        };
        start_episode(&self.node, &self.start, req, Duration::from_secs(30)).await
    }

    /// The first `/grasp_result` of `object`/`seed` stamped after `after`.
    pub async fn result(
        &self,
        object: &str,
        seed: u64,
        after: Time,
        timeout: Duration,
    ) -> GraspResult {
        let wait = async {
            loop {
                let (m, _) = self.results.async_take().await.unwrap();
                if m.header.stamp > after && m.object == object && m.seed == seed {
                    return m;
                }
            }
        };
        tokio::time::timeout(timeout, wait)
            .await
            .unwrap_or_else(|_| panic!("no /grasp_result of {object} {seed} within {timeout:?}"))
    }

    /// Runs one episode to its result and asserts it is the in-process one (success
    /// and steps).
    pub async fn run_and_compare(
        &self,
        object: &str,
        seed: u64,
        policy: &str,
        want: &EpisodeTrace,
    ) {
        let asked = Time::now();
        let reply = self.start(object, seed, policy).await;
        assert!(reply.accepted, "{object} {seed}: {}", reply.reason);
        let got = self
            .result(object, seed, asked, Duration::from_secs(60))
            .await;
        assert_eq!(
            (got.success, got.steps),
            (want.success, want.steps),
            "{object} {seed} {policy}: dds {got:?}"
        );
    }
}
