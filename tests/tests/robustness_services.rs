//! Services under bad requests and load, over DDS:
//! - `/synthesize_grasp` answers empty and malformed clouds with `success = false` and a
//!   reason, then 8 concurrent clients x 100 calls each get every reply, each equal to
//!   the in-process answer to their own request (no lost, crossed or wrong replies);
//! - a client that reads its reply late (after 300 replies to another client) still
//!   gets it, and so does an action client reading its goal response after 300 goals of
//!   another;
//! - `start_episode` while an episode runs is refused with a reason;
//! - a `/camera_sim/reset_scene` by another client during an episode: the camera applies
//!   it and ignores the old episode's next step, that episode fails with a clear reason
//!   (no views within `observe_timeout_s`), and the next episode succeeds.

use std::time::{Duration, Instant};

use crate::robustness::{Episodes, in_process, spawn_all};
use grasp_synthesizer::{GraspService, GraspSynthesizerParams};
use vantage_integration_tests::{Nodes, context, cube_surface};
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::control_msgs::{
    DEFAULT_FOLLOW_JOINT_TRAJECTORY_ACTION, FollowJointTrajectory, FollowJointTrajectoryGoal,
};
use vantage_msgs::encode_cloud;
use vantage_msgs::sensor_msgs::PointCloud2;
use vantage_msgs::std_msgs::Header;
use vantage_msgs::vantage_msgs::{
    ResetScene, ResetSceneRequest, SynthesizeGrasp, SynthesizeGraspRequest, SynthesizeGraspResponse,
};
use vantage_ros::{ActionClientOf, NoParams, NodeHandle, RosArgs};

const CLIENTS: usize = 8;
const CALLS: usize = 100;

/// The surface of a cube of edge `edge` (9 x 9 points a face) at `(x, 0, edge / 2)`.
fn box_cloud(x: f32, edge: f32) -> PointCloud2 {
    let header = Header::new(Time { sec: 5, nanosec: 0 }, "world");
    encode_cloud(header, &cube_surface(x, edge, 9)).unwrap()
}

/// A load-test request about object `object` (0..8, placed apart) of kind `kind`: a
/// 4 cm cube without and with a quality threshold, or a 12 cm cube wider than the
/// gripper opens (no grasp: a reason).
fn request(object: usize, kind: usize) -> SynthesizeGraspRequest {
    let x = 0.01 * object as f32;
    SynthesizeGraspRequest {
        use_latest: false,
        object_points: box_cloud(x, [0.04, 0.04, 0.12][kind]),
        quality_threshold: [0.0, 120.0, 0.0][kind],
        ..Default::default()
    }
}

/// The reply without its stamp (the server stamps it with its clock).
fn unstamped(mut r: SynthesizeGraspResponse) -> SynthesizeGraspResponse {
    r.grasp.pose.header.stamp = Time::default();
    r
}

/// A request sent just after discovery can be lost (docs/ROBUSTNESS.md): warms a client
/// up with an idempotent request, re-sent for up to 20 s.
async fn warm_up(node: &NodeHandle<NoParams>, client: &Client<SynthesizeGrasp>) {
    if let Err(e) = node
        .call_idempotent(
            client,
            SynthesizeGraspRequest::default(),
            Duration::from_secs(20),
        )
        .await
    {
        panic!("{}: no reply within 20 s: {e}", node.name());
    }
}

/// A `/synthesize_grasp` client of this crate's nodes.
type Client<S> = vantage_ros::ros2_client::Client<
    <S as vantage_msgs::RosService>::Request,
    <S as vantage_msgs::RosService>::Response,
>;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn synthesize_grasp_rejects_bad_clouds_and_serves_8_concurrent_clients() {
    const DOMAIN: u16 = 63;
    let mut nodes = Nodes::new("robustness_services", DOMAIN).unwrap();
    nodes.spawn("grasp_synthesizer", &[]).unwrap();
    nodes.wait_for_logs(" up", Duration::from_secs(30)).unwrap();
    // One DDS participant per client, as separate processes would be: several clients
    // of one service in one participant get no replies (RustDDS / ros2-client).
    let contexts: Vec<_> = (0..CLIENTS).map(|_| context(DOMAIN).unwrap()).collect();
    let mut client_nodes: Vec<_> = contexts
        .iter()
        .enumerate()
        .map(|(c, ctx)| {
            let name = format!("robustness_client_{c}");
            NodeHandle::<NoParams>::with_context(ctx, &name, &RosArgs::default()).unwrap()
        })
        .collect();
    let clients: Vec<_> = client_nodes
        .iter_mut()
        .map(|n| n.client::<SynthesizeGrasp>("/synthesize_grasp").unwrap())
        .collect();

    for (n, c) in client_nodes.iter().zip(&clients) {
        warm_up(n, c).await;
    }

    // Empty and malformed requests: a reason each, and the service keeps answering.
    let good = box_cloud(0.0, 0.04);
    let mut camera = good.clone();
    camera.header.frame_id = "camera_depth_optical_frame".into();
    let bad = [
        (SynthesizeGraspRequest::default(), "object cloud is empty"),
        (
            SynthesizeGraspRequest {
                use_latest: true,
                ..Default::default()
            },
            "no fused clouds received yet",
        ),
        (
            SynthesizeGraspRequest {
                object_points: PointCloud2 {
                    fields: Vec::new(),
                    ..good.clone()
                },
                ..Default::default()
            },
            "object_points: malformed cloud: field \"x\" is missing",
        ),
        (
            SynthesizeGraspRequest {
                object_points: good.clone(),
                unexplored_points: PointCloud2 {
                    width: 50_000_000,
                    ..good.clone()
                },
                ..Default::default()
            },
            "unexplored_points: malformed cloud: cloud of 50000000 points exceeds the limit of 4000000",
        ),
        (
            SynthesizeGraspRequest {
                object_points: PointCloud2 {
                    row_step: 3,
                    ..good.clone()
                },
                ..Default::default()
            },
            "object_points: malformed cloud: row_step 3 is less than",
        ),
        (
            SynthesizeGraspRequest {
                object_points: camera,
                ..Default::default()
            },
            "object_points: frame \"camera_depth_optical_frame\" is not the world frame",
        ),
    ];
    let service = GraspService::new(GraspSynthesizerParams::default());
    for (req, want) in bad {
        let r = client_nodes[0]
            .call(&clients[0], req.clone(), Duration::from_secs(30))
            .await
            .unwrap();
        assert!(!r.success && r.reason.starts_with(want), "{want}: {r:?}");
        // Still answering, and right: a good request gets the in-process answer.
        let ok = request(1, 0);
        let r = client_nodes[0]
            .call(&clients[0], ok.clone(), Duration::from_secs(30))
            .await
            .unwrap();
        let expected = service.handle(&ok, Time::default()).response;
        assert_eq!(unstamped(r), unstamped(expected), "after {want}");
    }

    // Load: client c asks about object c, cycling through the thresholds; every reply
    // must be the in-process answer to that very request.
    let expected: Vec<Vec<SynthesizeGraspResponse>> = (0..CLIENTS)
        .map(|c| {
            (0..3)
                .map(|t| unstamped(service.handle(&request(c, t), Time::default()).response))
                .collect()
        })
        .collect();
    let all = expected.iter().flatten();
    assert!(
        all.clone().any(|r| r.success) && all.clone().any(|r| !r.success),
        "the load mixes good grasps and failures: {:?}",
        all.clone()
            .map(|r| (r.success, r.grasp.quality, &r.reason))
            .collect::<Vec<_>>()
    );
    let t0 = Instant::now();
    let mut tasks = tokio::task::JoinSet::new();
    for (c, ((client, node), want)) in clients
        .into_iter()
        .zip(client_nodes)
        .zip(expected)
        .enumerate()
    {
        tasks.spawn(async move {
            let mut wrong = Vec::new();
            for i in 0..CALLS {
                let req = request(c, i % 3);
                let want = &want[i % 3];
                match node.call(&client, req, Duration::from_secs(30)).await {
                    Ok(r) if unstamped(r.clone()) == *want => {}
                    Ok(r) => wrong.push(format!("client {c} call {i}: {r:?}, want {want:?}")),
                    Err(e) => wrong.push(format!("client {c} call {i}: {e}")),
                }
            }
            wrong
        });
    }
    let mut wrong = Vec::new();
    while let Some(r) = tasks.join_next().await {
        wrong.extend(r.unwrap());
    }
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "{CLIENTS} clients x {CALLS} calls of /synthesize_grasp: {secs:.2} s, {:.0} calls/s",
        (CLIENTS * CALLS) as f64 / secs
    );
    assert!(
        wrong.is_empty(),
        "{} bad replies, e.g. {:?}",
        wrong.len(),
        &wrong[..wrong.len().min(3)]
    );
    assert!(nodes.all_running());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn start_while_running_is_refused_and_a_reset_during_an_episode_fails_it_clearly() {
    const DOMAIN: u16 = 64;
    let mut nodes = Nodes::new("robustness_episode_services", DOMAIN).unwrap();
    spawn_all(&mut nodes);
    let episodes = Episodes::new(DOMAIN, "robustness_episode_services");
    let mut node = NodeHandle::<NoParams>::with_context(
        &context(DOMAIN).unwrap(),
        "robustness_resetter",
        &RosArgs::default(),
    )
    .unwrap();
    let reset_scene = node
        .client::<ResetScene>("/camera_sim/reset_scene")
        .unwrap();

    // The longest of a few in-process episodes, so the reset lands inside it.
    let (object, seed, policy) = [
        ("drill", 3u64, "heuristic"),
        ("bowl", 5, "heuristic"),
        ("square_prism", 2, "random"),
    ]
    .into_iter()
    .max_by_key(|(o, s, p)| in_process(o, *s, p).steps)
    .unwrap();
    let want = in_process(object, seed, policy);
    assert!(want.steps >= 2, "{object} {seed}: {want:?}");

    let asked = Time::now();
    let reply = episodes.start(object, seed, policy).await;
    assert!(reply.accepted, "{}", reply.reason);
    let again = episodes.start("glass", 1, "heuristic").await;
    assert!(!again.accepted, "a second episode was accepted");
    assert_eq!(again.reason, "an episode is already running");
    let other = ResetSceneRequest {
        object: "glass".into(),
        seed: 8,
    };
    let r = node
        .call(&reset_scene, other, Duration::from_secs(10))
        .await
        .unwrap();
    assert!(r.success, "{}", r.reason);
    let got = episodes
        .result(object, seed, asked, Duration::from_secs(30))
        .await;
    assert!(!got.success, "the episode ignored the reset: {got:?}");
    assert!(got.reason.contains("no fused clouds newer than"), "{got:?}");
    nodes
        .wait_for_log(
            "camera_sim",
            "the scene was reset since; step ignored",
            Duration::from_secs(5),
        )
        .unwrap();

    // The next episode runs as in-process.
    let (object, seed, policy) = ("drill", 3, "heuristic");
    episodes
        .run_and_compare(object, seed, policy, &in_process(object, seed, policy))
        .await;
    assert!(nodes.all_running());
}

/// The late-reply tests' set-up: node `server` on `domain`, and two test nodes, "late"
/// and "busy", each its own DDS participant (as two processes would be).
fn late_and_busy(
    test: &str,
    domain: u16,
    server: &str,
) -> (Nodes, NodeHandle<NoParams>, NodeHandle<NoParams>) {
    let mut nodes = Nodes::new(test, domain).unwrap();
    nodes.spawn(server, &[]).unwrap();
    nodes.wait_for_logs(" up", Duration::from_secs(30)).unwrap();
    let node = |name: &str| {
        let ctx = context(domain).unwrap();
        NodeHandle::<NoParams>::with_context(&ctx, name, &RosArgs::default()).unwrap()
    };
    (nodes, node("late"), node("busy"))
}

/// Regression: a client that read its reply after more than 100 replies to another
/// client had arrived never got it (every client's reader receives every client's
/// replies, and its keep-last history evicted the unread one). Seen in CI as 1 to 5
/// timed-out calls of the 8-client load test above; here made deterministic: the
/// late client reads only after 300 replies to the busy one.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reply_read_after_300_replies_to_another_client_is_not_lost() {
    const DOMAIN: u16 = 69;
    const OTHER_REPLIES: usize = 300;
    let (mut nodes, mut late, mut busy) =
        late_and_busy("robustness_late_reply", DOMAIN, "grasp_synthesizer");
    let late_client = late.client::<SynthesizeGrasp>("/synthesize_grasp").unwrap();
    let busy_client = busy.client::<SynthesizeGrasp>("/synthesize_grasp").unwrap();
    warm_up(&late, &late_client).await;
    warm_up(&busy, &busy_client).await;

    let id = late_client
        .async_send_request(SynthesizeGraspRequest::default())
        .await
        .unwrap();
    for i in 0..OTHER_REPLIES {
        let r = busy
            .call(
                &busy_client,
                SynthesizeGraspRequest::default(),
                Duration::from_secs(30),
            )
            .await
            .unwrap_or_else(|e| panic!("busy call {i}: {e}"));
        assert_eq!(r.reason, "object cloud is empty", "busy call {i}");
    }
    let r = tokio::time::timeout(
        Duration::from_secs(10),
        late_client.async_receive_response(id),
    )
    .await
    .unwrap_or_else(|_| panic!("no reply {OTHER_REPLIES} replies to another client later"))
    .unwrap();
    assert!(!r.success && r.reason == "object cloud is empty", "{r:?}");
    assert!(nodes.all_running());
}

/// An action client's first goal response (discovery included, 20 s at most): goals
/// are re-sent after 2 s without a response, as a lost first request is (an empty goal,
/// which camera_sim accepts and aborts at once, so a repeat changes nothing).
async fn goal_warm_up(node: &NodeHandle<NoParams>, client: &ActionClientOf<FollowJointTrajectory>) {
    client.goal_client().wait_for_service(node.node()).await;
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        let (req, _) = client
            .send_goal(FollowJointTrajectoryGoal::default())
            .unwrap();
        let response = client.goal_client().async_receive_response(req);
        if let Ok(r) = tokio::time::timeout(Duration::from_secs(2), response).await {
            assert!(r.unwrap().accepted, "{}: goal refused", node.name());
            return;
        }
    }
    panic!("{}: no goal response within 20 s", node.name());
}

/// Regression, the same eviction for actions: an action client's goal, result and
/// cancel replies reach every client of the action, and each client's reader kept the
/// services' 100; a goal response read after 100 responses to another client was lost
/// (so arm_commander would report a timeout for a goal the controller had accepted).
/// Here the late client reads its goal response after 300 goals of another client.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_goal_response_read_after_300_goals_of_another_client_is_not_lost() {
    const DOMAIN: u16 = 70;
    const OTHER_GOALS: usize = 300;
    let (mut nodes, mut late, mut busy) =
        late_and_busy("robustness_late_goal_response", DOMAIN, "camera_sim");
    let action = DEFAULT_FOLLOW_JOINT_TRAJECTORY_ACTION;
    let late_client = late.action_client::<FollowJointTrajectory>(action).unwrap();
    let busy_client = busy.action_client::<FollowJointTrajectory>(action).unwrap();
    goal_warm_up(&late, &late_client).await;
    goal_warm_up(&busy, &busy_client).await;

    let (req, _) = late_client
        .send_goal(FollowJointTrajectoryGoal::default())
        .unwrap();
    for i in 0..OTHER_GOALS {
        let sent = busy_client.async_send_goal(FollowJointTrajectoryGoal::default());
        let (_, r) = tokio::time::timeout(Duration::from_secs(30), sent)
            .await
            .unwrap_or_else(|_| panic!("busy goal {i}: no response in 30 s"))
            .unwrap_or_else(|e| panic!("busy goal {i}: {e:?}"));
        assert!(r.accepted, "busy goal {i}");
    }
    let r = tokio::time::timeout(
        Duration::from_secs(10),
        late_client.goal_client().async_receive_response(req),
    )
    .await
    .unwrap_or_else(|_| panic!("no goal response {OTHER_GOALS} goals of another client later"))
    .unwrap();
    assert!(r.accepted, "{r:?}");
    assert!(nodes.all_running());
}
