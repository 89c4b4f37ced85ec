//! camera_sim as the simulated arm's `FollowJointTrajectory` controller, over DDS, for
//! what a ros2_control `joint_trajectory_controller` client relies on besides success:
//! a new goal preempts the one executing (that one ends canceled, the new one
//! succeeds), and a cancel request stops the motion and ends the goal canceled.

use std::time::Duration;

use futures::StreamExt;
use vantage_integration_tests::{Nodes, context};
use vantage_msgs::builtin_interfaces::Duration as RosDuration;
use vantage_msgs::control_msgs::{
    DEFAULT_FOLLOW_JOINT_TRAJECTORY_ACTION, FollowJointTrajectory, FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
};
use vantage_msgs::trajectory_msgs::{JointTrajectory, JointTrajectoryPoint};
use vantage_msgs::vantage_msgs::{ResetScene, ResetSceneRequest};
use vantage_ros::ros2_client::action::{GoalId, GoalStatusEnum};
use vantage_ros::ros2_client::builtin_interfaces::Time as RosTime;
use vantage_ros::{ActionClientOf, NoParams, NodeHandle, RosArgs};

const DOMAIN: u16 = 76;
const WAIT: Duration = Duration::from_secs(30);

/// A one-point goal: the arm's home with `offset` rad on the first joint, reached after
/// `secs` seconds.
fn goal(offset: f64, secs: i32) -> FollowJointTrajectoryGoal {
    let robot = vantage_sim::Robot::default_arm();
    let mut positions = robot.home();
    positions[0] += offset;
    FollowJointTrajectoryGoal {
        trajectory: JointTrajectory {
            joint_names: robot.joint_names().to_vec(),
            points: vec![JointTrajectoryPoint {
                positions,
                time_from_start: RosDuration {
                    sec: secs,
                    nanosec: 0,
                },
                ..Default::default()
            }],
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Sends `goal` and returns its id once accepted and executing (its first feedback).
async fn executing(
    client: &ActionClientOf<FollowJointTrajectory>,
    goal: FollowJointTrajectoryGoal,
) -> GoalId {
    let (id, reply) = tokio::time::timeout(WAIT, client.async_send_goal(goal))
        .await
        .expect("a goal response in time")
        .unwrap();
    assert!(reply.accepted);
    let mut feedback = Box::pin(client.feedback_stream(id));
    tokio::time::timeout(WAIT, feedback.next())
        .await
        .expect("feedback of the executing goal")
        .unwrap()
        .unwrap();
    id
}

/// The end of goal `id`: its status and result.
async fn end(
    client: &ActionClientOf<FollowJointTrajectory>,
    id: GoalId,
) -> (GoalStatusEnum, FollowJointTrajectoryResult) {
    tokio::time::timeout(WAIT, client.async_request_result(id))
        .await
        .expect("a result in time")
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_new_goal_preempts_the_executing_one_and_a_cancel_stops_the_arm() {
    let mut nodes = Nodes::new("controller_over_dds", DOMAIN).unwrap();
    nodes
        .spawn("camera_sim", &["-p", "execute_steps:=false"])
        .unwrap();
    nodes.wait_for_logs(" up", WAIT).unwrap();
    let ctx = context(DOMAIN).unwrap();
    let mut node =
        NodeHandle::<NoParams>::with_context(&ctx, "controller_test", &RosArgs::default()).unwrap();
    let reset = node
        .client::<ResetScene>("/camera_sim/reset_scene")
        .unwrap();
    let client = node
        .action_client::<FollowJointTrajectory>(DEFAULT_FOLLOW_JOINT_TRAJECTORY_ACTION)
        .unwrap();
    // Goals before any scene are aborted: the arm has no start pose yet.
    let scene = ResetSceneRequest {
        object: "drill".into(),
        seed: 3,
    };
    let r = node.call_idempotent(&reset, scene, WAIT).await.unwrap();
    assert!(r.success, "{}", r.reason);
    client.goal_client().wait_for_service(node.node()).await;
    client.result_client().wait_for_service(node.node()).await;
    client.cancel_client().wait_for_service(node.node()).await;

    // Preemption: a 5 s motion, then a 1 s one while it executes.
    let long = executing(&client, goal(0.3, 5)).await;
    let short = executing(&client, goal(0.1, 1)).await;
    let (status, result) = end(&client, long).await;
    assert_eq!(status, GoalStatusEnum::Canceled, "{result:?}");
    assert_eq!(result.error_string, "preempted by a new goal");
    let (status, result) = end(&client, short).await;
    assert_eq!(status, GoalStatusEnum::Succeeded, "{result:?}");
    assert_eq!(result.error_code, FollowJointTrajectoryResult::SUCCESSFUL);

    // Cancel: a 5 s motion, canceled while it executes.
    let canceled = executing(&client, goal(-0.3, 5)).await;
    let reply = tokio::time::timeout(WAIT, client.async_cancel_goal(canceled, RosTime::ZERO))
        .await
        .expect("a cancel response in time")
        .unwrap();
    let ids: Vec<GoalId> = reply.goals_canceling.iter().map(|g| g.goal_id).collect();
    assert_eq!(ids, vec![canceled], "{reply:?}");
    let (status, result) = end(&client, canceled).await;
    assert_eq!(status, GoalStatusEnum::Canceled, "{result:?}");
    assert_eq!(result.error_string, "canceled");
    let log = nodes.log("camera_sim");
    assert!(
        log.contains("FollowJointTrajectory canceled; the arm stopped"),
        "{log}"
    );
    assert!(nodes.all_running());
}
