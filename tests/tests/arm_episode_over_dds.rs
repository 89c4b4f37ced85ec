//! The real-arm path on a private domain: camera_sim moves only through its
//! `FollowJointTrajectory` action (`execute_steps: false`) and `arm_commander` executes
//! `/viewsphere/step`; episodes end with the in-process runner's `/grasp_result`, and a
//! step the arm cannot execute ends the episode with the executor's reason.

use crate::robustness::Episodes;
use crate::same_episode;

use std::sync::Arc;
use std::time::Duration;

use vantage_episode::{EpisodeConfig, run_sim_episode};
use vantage_integration_tests::{Nodes, context};
use vantage_msgs::vantage_msgs::{GraspResult, StepStatus};
use vantage_ros::{NoParams, NodeHandle, RosArgs, qos};

const EQUAL_DOMAIN: u16 = 73;
const FAIL_DOMAIN: u16 = 74;
const IK_DOMAIN: u16 = 75;
const STALL_DOMAIN: u16 = 77;
const NODES: [&str; 3] = ["stitcher", "grasp_synthesizer", "viewpoint_policy"];

/// The node set with camera_sim as the arm's controller only, and arm_commander with
/// `arm_args`.
fn start(test: &str, domain: u16, arm_args: &[&str]) -> Nodes {
    let mut nodes = Nodes::new(test, domain).unwrap();
    nodes
        .spawn("camera_sim", &["-p", "execute_steps:=false"])
        .unwrap();
    for n in NODES {
        nodes.spawn(n, &[]).unwrap();
    }
    nodes.spawn("arm_commander", arm_args).unwrap();
    nodes.wait_for_logs(" up", Duration::from_secs(30)).unwrap();
    nodes
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn episodes_through_the_trajectory_action_equal_in_process_episodes() {
    let mut nodes = start("arm_episode_over_dds", EQUAL_DOMAIN, &[]);
    let mut episodes = Episodes::new(EQUAL_DOMAIN, "arm_episode_test");
    let statuses = episodes
        .node
        .subscription::<StepStatus>("/arm_commander/status", qos::default())
        .unwrap();
    let robot = Arc::new(vantage_sim::Robot::default_arm());
    let config = EpisodeConfig::default();
    let mut multi_step = false;
    for (object, seed, policy) in [("drill", 3u64, "heuristic"), ("bowl", 5, "heuristic")] {
        let mut p = vantage_policy::policy_from_spec(policy, seed).unwrap();
        let want = run_sim_episode(object, seed, p.as_mut(), robot.clone(), &config).unwrap();
        let got = episodes
            .run((object, seed, policy), Duration::from_secs(180))
            .await;
        same_episode::assert_same_episode(&got, &want, &format!("{object} seed {seed} {policy}"));
        // Every step went through the action and arrived.
        for k in 1..=got.steps {
            let (s, _) = tokio::time::timeout(Duration::from_secs(5), statuses.async_take())
                .await
                .expect("a status per step")
                .unwrap();
            assert!(s.success && s.step_index == k, "{object}: {s:?}");
        }
        multi_step |= want.steps >= 2;
    }
    assert!(multi_step, "no episode took >= 2 steps; pick other seeds");
    let log = nodes.log("camera_sim");
    assert!(log.contains("FollowJointTrajectory: "), "{log}");
    assert!(nodes.all_running());
}

/// Runs drill 3 (its start view has no good grasp, so it needs a step) with
/// arm_commander given `arm_args`, and returns its `/grasp_result`, how long it took and
/// the node set; asserts the episode failed and every node still runs.
async fn failed_first_step(
    test: &str,
    domain: u16,
    arm_args: &[&str],
) -> (GraspResult, Duration, Nodes) {
    let mut nodes = start(test, domain, arm_args);
    let episodes = Episodes::new(domain, test);
    let asked = std::time::Instant::now();
    let got = episodes
        .run(("drill", 3, "heuristic"), Duration::from_secs(180))
        .await;
    let took = asked.elapsed();
    assert!(!got.success, "{got:?}");
    assert!(nodes.all_running());
    (got, took, nodes)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_step_without_an_action_server_ends_the_episode_with_the_reason() {
    let arm_args = [
        "-p",
        "follow_joint_trajectory_action:=/nobody/follow_joint_trajectory",
        "-p",
        "server_timeout_s:=1.0",
    ];
    let (got, took, nodes) = failed_first_step("arm_episode_failure", FAIL_DOMAIN, &arm_args).await;
    assert!(
        got.reason.contains("the arm did not execute step 1")
            && got
                .reason
                .contains("no FollowJointTrajectory server /nobody/follow_joint_trajectory"),
        "{}",
        got.reason
    );
    // Ended by the report, not by the policy's 10 s observe timeout.
    assert!(took < Duration::from_secs(9), "{took:?}");
    let log = nodes.log("arm_commander");
    assert!(
        log.contains("step 1 failed: no FollowJointTrajectory server"),
        "{log}"
    );
}

/// A target the arm cannot reach without an IK branch change (here: any joint moving
/// more than 0.01 rad between 2-degree waypoints) fails in planning, before any goal.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unreachable_step_ends_the_episode_with_the_planning_reason() {
    let arm_args = ["-p", "motion.max_joint_jump:=0.01"];
    let (got, took, nodes) =
        failed_first_step("arm_episode_unreachable", IK_DOMAIN, &arm_args).await;
    assert!(
        got.reason.contains("the arm did not execute step 1")
            && got
                .reason
                .contains("IK: target unreachable or no continuous path"),
        "{}",
        got.reason
    );
    assert!(took < Duration::from_secs(9), "{took:?}");
    let log = nodes.log("arm_commander");
    assert!(log.contains("step 1 failed: IK"), "{log}");
    // No goal reached the controller (camera_sim logs every motion it starts).
    let camera = nodes.log("camera_sim");
    assert!(!camera.contains("FollowJointTrajectory: "), "{camera}");
}

/// A controller that accepts every goal and never finishes one (a stalled arm): the
/// step times out after its trajectory's duration times `timeout_slack`, arm_commander
/// cancels the goal, and the episode ends with the timeout as its reason.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_goal_that_never_finishes_times_out_is_canceled_and_ends_the_episode() {
    use vantage_msgs::control_msgs::FollowJointTrajectory;
    use vantage_ros::ros2_client::AsyncActionServer;

    const STALLED: &str = "/stalled/follow_joint_trajectory";
    let ctx = context(STALL_DOMAIN).unwrap();
    let mut controller =
        NodeHandle::<NoParams>::with_context(&ctx, "stalled_controller", &RosArgs::default())
            .unwrap();
    let server = AsyncActionServer::new(
        controller
            .action_server::<FollowJointTrajectory>(STALLED)
            .unwrap(),
    );
    let (canceled_tx, canceled_rx) = tokio::sync::oneshot::channel();
    let stalled = tokio::spawn(async move {
        let _controller = controller;
        let mut executing = Vec::new();
        let mut canceled_tx = Some(canceled_tx);
        loop {
            tokio::select! {
                new = server.receive_new_goal() => {
                    let handle = new.unwrap();
                    let accepted = server.accept_goal(handle).await.unwrap();
                    executing.push(server.start_executing_goal(accepted).await.unwrap());
                }
                cancel = server.receive_cancel_request() => {
                    let cancel = cancel.unwrap();
                    let ids: Vec<_> = executing.iter().map(|g| g.goal_id()).collect();
                    let hit: Vec<_> = ids.iter().copied().filter(|id| cancel.contains_goal(id)).collect();
                    server.respond_to_cancel_requests(&cancel, hit.iter().copied()).await.unwrap();
                    if !hit.is_empty()
                        && let Some(tx) = canceled_tx.take()
                    {
                        let _ = tx.send(());
                    }
                }
            }
        }
    });
    let arm_args = [
        "-p",
        "follow_joint_trajectory_action:=/stalled/follow_joint_trajectory",
        "-p",
        "timeout_slack:=1.0",
    ];
    let (got, _, nodes) = failed_first_step("arm_episode_stalled", STALL_DOMAIN, &arm_args).await;
    assert!(
        got.reason.contains("the arm did not execute step 1")
            && got
                .reason
                .contains("goal timed out on /stalled/follow_joint_trajectory"),
        "{}",
        got.reason
    );
    tokio::time::timeout(Duration::from_secs(10), canceled_rx)
        .await
        .expect("arm_commander canceled the timed-out goal")
        .unwrap();
    let log = nodes.log("arm_commander");
    assert!(log.contains("step 1 failed: goal timed out"), "{log}");
    stalled.abort();
}
