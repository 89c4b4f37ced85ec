//! Bad input over DDS: malformed clouds on `/camera/depth/points` are logged by the
//! stitcher, which keeps serving; `/synthesize_grasp` with bad clouds answers
//! `success = false` with a reason, promptly.

use std::time::{Duration, Instant};

use vantage_integration_tests::{Nodes, context};
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::sensor_msgs::PointCloud2;
use vantage_msgs::std_msgs::Header;
use vantage_msgs::std_srvs::{Trigger, TriggerRequest};
use vantage_msgs::vantage_msgs::{
    ResetScene, ResetSceneRequest, SynthesizeGrasp, SynthesizeGraspRequest,
};
use vantage_msgs::{DecodedCloud, encode_xyz};
use vantage_ros::{NoParams, NodeHandle, RosArgs, qos};

const DOMAIN: u16 = 47;
const CAMERA_FRAME: &str = "camera_depth_optical_frame";

/// Publishes `msg` a few times (best effort) and waits until the stitcher's log has
/// `needle`.
async fn publish_until_logged(
    pubr: &vantage_ros::ros2_client::Publisher<PointCloud2>,
    msg: PointCloud2,
    nodes: &Nodes,
    needle: &str,
) {
    let deadline = Instant::now() + Duration::from_secs(20);
    while !nodes.log("stitcher").contains(needle) {
        assert!(
            Instant::now() < deadline,
            "stitcher never logged {needle:?}; log:\n{}",
            nodes.log("stitcher")
        );
        pubr.publish(msg.clone()).unwrap();
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_clouds_are_logged_and_the_nodes_keep_serving() {
    let mut nodes = Nodes::new("malformed_input", DOMAIN).unwrap();
    nodes.spawn("camera_sim", &[]).unwrap();
    nodes.spawn("stitcher", &[]).unwrap();
    nodes.spawn("grasp_synthesizer", &[]).unwrap();
    nodes.wait_for_logs(" up", Duration::from_secs(30)).unwrap();
    let ctx = context(DOMAIN).unwrap();
    let mut node =
        NodeHandle::<NoParams>::with_context(&ctx, "malformed_test", &RosArgs::default()).unwrap();
    let clouds = node
        .publisher::<PointCloud2>("/camera/depth/points", qos::sensor_data())
        .unwrap();
    let object = node
        .subscription::<PointCloud2>("/stitcher/object_points", qos::reliable_keep_last(1))
        .unwrap();
    let reset = node.client::<Trigger>("/stitcher/reset").unwrap();
    let synth = node.client::<SynthesizeGrasp>("/synthesize_grasp").unwrap();

    // A camera view (reset through the service) is fused: the pipeline works.
    let reset_scene = node
        .client::<ResetScene>("/camera_sim/reset_scene")
        .unwrap();
    let reset_and_fuse = async |seed: u64| {
        let asked = Time::now();
        let req = ResetSceneRequest {
            object: "bowl".into(),
            seed,
        };
        let reply = node
            .call_idempotent(&reset_scene, req, Duration::from_secs(20))
            .await
            .unwrap();
        assert!(reply.success, "{}", reply.reason);
        loop {
            let (m, _) = tokio::time::timeout(Duration::from_secs(20), object.async_take())
                .await
                .expect("the camera's view is fused")
                .unwrap();
            if m.header.stamp > asked {
                return m;
            }
        }
    };
    let first = reset_and_fuse(5).await;
    assert!(DecodedCloud::try_from(&first).unwrap().cloud.len() > 100);

    let stamp = Time {
        sec: 1000,
        nanosec: 1,
    };
    let pts: Vec<_> = (0..64)
        .map(|i| vantage_core::Point::new(0.01 * (i % 8) as f32, 0.01 * (i / 8) as f32, 0.5))
        .collect();
    let good = encode_xyz(Header::new(stamp, CAMERA_FRAME), &pts, 8, 8).unwrap();
    let mut step = good.clone();
    step.point_step = 8;
    step.header.stamp.sec = 1001;
    publish_until_logged(&clouds, step, &nodes, "malformed cloud at 1001.").await;
    let mut short = good.clone();
    short.data.truncate(100);
    short.header.stamp.sec = 1002;
    publish_until_logged(
        &clouds,
        short,
        &nodes,
        "malformed cloud at 1002.000000001: data holds 100 bytes",
    )
    .await;
    let nan = encode_xyz(
        Header::new(
            Time {
                sec: 1003,
                nanosec: 0,
            },
            CAMERA_FRAME,
        ),
        &vec![vantage_core::Point::new(f32::NAN, 0.0, 0.0); 64],
        8,
        8,
    )
    .unwrap();
    publish_until_logged(
        &clouds,
        nan,
        &nodes,
        "cloud at 1003.000000000 has no finite points",
    )
    .await;
    let empty = encode_xyz(
        Header::new(
            Time {
                sec: 1004,
                nanosec: 0,
            },
            CAMERA_FRAME,
        ),
        &[],
        0,
        0,
    )
    .unwrap();
    publish_until_logged(
        &clouds,
        empty,
        &nodes,
        "cloud at 1004.000000000 has no finite points (0x0",
    )
    .await;
    let mut frame = good.clone();
    frame.header.frame_id = "lens_frame".into();
    frame.header.stamp.sec = 1005;
    publish_until_logged(&clouds, frame, &nodes, "in frame \"lens_frame\" rejected").await;
    // A valid cloud at a stamp with no transform: dropped with the TF error.
    publish_until_logged(
        &clouds,
        good,
        &nodes,
        "no transform world <- camera_depth_optical_frame at 1000.000000001",
    )
    .await;

    // Still serving: reset answers, and a valid cloud with a transform is fused.
    let r = node
        .call_idempotent(&reset, TriggerRequest::default(), Duration::from_secs(10))
        .await
        .unwrap();
    assert!(r.success);
    let fused = reset_and_fuse(6).await;
    assert_eq!(fused.header.frame_id, "world");

    // The grasp service: bad clouds fail with a reason, promptly.
    let asks = [
        (SynthesizeGraspRequest::default(), "object cloud is empty"),
        (
            SynthesizeGraspRequest {
                object_points: PointCloud2 {
                    point_step: 4,
                    ..first.clone()
                },
                ..Default::default()
            },
            "object_points: malformed cloud",
        ),
        (
            SynthesizeGraspRequest {
                object_points: first.clone(),
                table_points: PointCloud2 {
                    data: vec![0; 7],
                    ..first.clone()
                },
                ..Default::default()
            },
            "table_points: malformed cloud",
        ),
    ];
    for (req, want) in asks {
        let t0 = Instant::now();
        let r = node
            .call_idempotent(&synth, req, Duration::from_secs(20))
            .await
            .unwrap();
        assert!(
            !r.success && r.reason.starts_with(want),
            "{want}: {}",
            r.reason
        );
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "{want}: took {:?}",
            t0.elapsed()
        );
    }
    assert!(nodes.all_running(), "a node died");
}
