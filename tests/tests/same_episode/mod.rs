//! What the episode-over-DDS tests share: starting an episode (re-sent while lost) and
//! taking its `/grasp_result`, and the check that it is the in-process runner's episode
//! for the same object, seed and policy.

use std::time::{Duration, Instant};

use vantage_episode::EpisodeTrace;
use vantage_msgs::RosService;
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::vantage_msgs::{
    GraspResult, StartEpisode, StartEpisodeRequest, StartEpisodeResponse,
};
use vantage_ros::ros2_client::{Client, Subscription};
use vantage_ros::{NoParams, NodeHandle, RosError};

/// A `/viewpoint_policy/start_episode` client.
pub type StartClient =
    Client<<StartEpisode as RosService>::Request, <StartEpisode as RosService>::Response>;

/// Calls `start_episode` with `req` within `budget` (discovery included). A request can
/// be lost (one sent just after the policy restarted: the dead server's match keeps
/// `wait_for_service` satisfied and the new one has not matched this client yet; or one
/// from a participant that has not discovered the server's reader, docs/ROBUSTNESS.md),
/// so it is re-sent after 2 s, 4 s, ...; a refusal "already running" of a re-sent one
/// means an earlier one got through (its reply was lost) and counts as accepted.
pub async fn start_episode(
    node: &NodeHandle<NoParams>,
    client: &StartClient,
    req: StartEpisodeRequest,
    budget: Duration,
) -> StartEpisodeResponse {
    let deadline = Instant::now() + budget;
    let mut attempt = Duration::from_secs(2);
    let mut resent = false;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match node.call(client, req.clone(), attempt.min(left)).await {
            Ok(r) if resent && r.reason == "an episode is already running" => {
                return StartEpisodeResponse {
                    accepted: true,
                    reason: String::new(),
                };
            }
            Ok(r) => return r,
            Err(RosError::Timeout { .. }) if attempt < left => {
                attempt *= 2;
                resent = true;
            }
            Err(e) => panic!("start_episode {} {}: {e}", req.object, req.seed),
        }
    }
}

/// Starts the episode `object`, `seed`, `policy` through `client` and returns its
/// `/grasp_result` from `results` (the first newer than the request for that object and
/// seed), waiting up to `result_timeout` for each result message.
pub async fn run_episode(
    node: &NodeHandle<NoParams>,
    client: &StartClient,
    results: &Subscription<GraspResult>,
    (object, seed, policy): (&str, u64, &str),
    result_timeout: Duration,
) -> GraspResult {
    let asked = Time::now();
    let req = StartEpisodeRequest {
        object: object.into(),
        seed,
        policy: policy.into(),
    };
    let reply = start_episode(node, client, req, Duration::from_secs(60)).await;
    assert!(reply.accepted, "{object} {seed}: {}", reply.reason);
    loop {
        let (m, _) = tokio::time::timeout(result_timeout, results.async_take())
            .await
            .expect("a /grasp_result in time")
            .unwrap();
        if m.header.stamp > asked && m.object == object && m.seed == seed {
            return m;
        }
    }
}

/// Asserts that `got` (over DDS) is `want` (in process): success, steps, policy,
/// directions, qualities (within 1e-3 degrees) and the grasp position (within 0.1 mm,
/// summed over the axes). `ctx` names the episode in the failure message.
pub fn assert_same_episode(got: &GraspResult, want: &EpisodeTrace, ctx: &str) {
    let ctx = format!("{ctx}: dds {got:?}\nin-process {want:?}");
    assert_eq!(got.success, want.success, "{ctx}");
    assert_eq!(got.steps, want.steps, "{ctx}");
    assert_eq!(got.policy, want.policy, "{ctx}");
    let dirs: Vec<u8> = want.directions().iter().map(|d| d.index() as u8).collect();
    assert_eq!(got.directions, dirs, "{ctx}");
    let q = want.qualities();
    assert_eq!(got.qualities.len(), q.len(), "{ctx}");
    for (a, b) in got.qualities.iter().zip(&q) {
        assert!((a - f64::from(*b)).abs() < 1e-3, "{ctx}");
    }
    if let Some(g) = &want.grasp {
        let p = &got.grasp.pose.pose.position;
        let d = (p.x - g.pose.translation.x).abs()
            + (p.y - g.pose.translation.y).abs()
            + (p.z - g.pose.translation.z).abs();
        assert!(d < 1e-4, "{ctx}");
    }
}
