//! Bad clouds and frames on `/camera/depth/points`, over DDS: for every class the
//! stitcher logs one error naming the cloud's stamp and the problem, and then still
//! fuses a valid cloud (it keeps serving). Other layouts (float64 with rgb/intensity,
//! big-endian, organized/unorganized, row padding, partly NaN/Inf) are fused.
//!
//! A cloud is "fused" when `/stitcher/object_points` arrives with its stamp: the test
//! re-publishes the camera's latest `/tf` at that stamp, so the lookup succeeds.

use std::time::{Duration, Instant};

use vantage_integration_tests::{Nodes, context};
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::sensor_msgs::{PointCloud2, PointField};
use vantage_msgs::std_msgs::Header;
use vantage_msgs::tf2_msgs::TFMessage;
use vantage_msgs::vantage_msgs::{ResetScene, ResetSceneRequest};
use vantage_ros::ros2_client::{Publisher, Subscription};
use vantage_ros::{NoParams, NodeHandle, RosArgs, qos};

const DOMAIN: u16 = 62;
const CAMERA_FRAME: &str = "camera_depth_optical_frame";
/// The stitcher's `max_points` in this test (the default is 4 000 000).
const MAX_POINTS: u64 = 1_000_000;

/// One field of a test cloud: name, offset, datatype, count.
type Field = (&'static str, u32, u8, u32);

const XYZ32: [Field; 3] = [
    ("x", 0, PointField::FLOAT32, 1),
    ("y", 4, PointField::FLOAT32, 1),
    ("z", 8, PointField::FLOAT32, 1),
];

/// A cloud whose x/y/z are written per `fields` (float32 or float64, other datatypes as
/// float32 bits), in the given byte order, `point_step` bytes per point and
/// `row_pad` bytes of padding per row; other bytes are 0xAB (rgb, intensity, padding).
fn cloud(
    sec: i32,
    fields: &[Field],
    point_step: u32,
    big_endian: bool,
    (width, height, row_pad): (u32, u32, u32),
    point: impl Fn(u32) -> [f64; 3],
) -> PointCloud2 {
    let row_step = width * point_step + row_pad;
    let mut data = vec![0xABu8; (row_step * height) as usize];
    for i in 0..width * height {
        let base = ((i / width) * row_step + (i % width) * point_step) as usize;
        let p = point(i);
        for (name, offset, datatype, _) in fields {
            let axis = match *name {
                "x" => 0,
                "y" => 1,
                "z" => 2,
                _ => continue,
            };
            let at = base + *offset as usize;
            let bytes: Vec<u8> = match (*datatype, big_endian) {
                (PointField::FLOAT64, false) => p[axis].to_le_bytes().to_vec(),
                (PointField::FLOAT64, true) => p[axis].to_be_bytes().to_vec(),
                (_, false) => (p[axis] as f32).to_le_bytes().to_vec(),
                (_, true) => (p[axis] as f32).to_be_bytes().to_vec(),
            };
            if let Some(dst) = data.get_mut(at..at + bytes.len()) {
                dst.copy_from_slice(&bytes);
            }
        }
    }
    PointCloud2 {
        header: Header::new(Time { sec, nanosec: 0 }, CAMERA_FRAME),
        height,
        width,
        fields: fields
            .iter()
            .map(|(name, offset, datatype, count)| PointField {
                name: (*name).into(),
                offset: *offset,
                datatype: *datatype,
                count: *count,
            })
            .collect(),
        is_bigendian: big_endian,
        point_step,
        row_step,
        data,
        is_dense: false,
    }
}

/// A 10 x 10 patch 0.4 m in front of the camera (on the object), point `i` of it.
fn patch(i: u32) -> [f64; 3] {
    let (u, v) = (f64::from(i % 10), f64::from((i / 10) % 10));
    [-0.01 + 0.002 * u, -0.01 + 0.002 * v, 0.4]
}

fn good(sec: i32) -> PointCloud2 {
    cloud(sec, &XYZ32, 16, false, (100, 1, 0), patch)
}

fn rss_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

struct Probe {
    nodes: Nodes,
    clouds: Publisher<PointCloud2>,
    tf: Publisher<TFMessage>,
    object: Subscription<PointCloud2>,
    /// The camera's `/tf` of its current view, re-stamped per test cloud.
    tf_template: TFMessage,
}

impl Probe {
    /// Publishes `msg` (best effort) every 200 ms until the stitcher logs `needle`.
    async fn expect_error(&self, msg: &PointCloud2, needle: &str) {
        let deadline = Instant::now() + Duration::from_secs(15);
        while !self.nodes.log("stitcher").contains(needle) {
            assert!(
                Instant::now() < deadline,
                "stitcher never logged {needle:?}; log:\n{}",
                self.nodes.log("stitcher")
            );
            self.clouds.publish(msg.clone()).unwrap();
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    }

    /// Publishes `/tf` at the cloud's stamp and then the cloud until its fused
    /// `/stitcher/object_points` arrives.
    async fn expect_fused(&self, msg: &PointCloud2, what: &str) {
        let stamp = msg.header.stamp;
        let mut tf = self.tf_template.clone();
        for t in &mut tf.transforms {
            t.header.stamp = stamp;
        }
        self.tf.publish(tf).unwrap();
        let deadline = Instant::now() + Duration::from_secs(15);
        loop {
            self.clouds.publish(msg.clone()).unwrap();
            let left = deadline.saturating_duration_since(Instant::now());
            assert!(
                !left.is_zero(),
                "{what}: no fused cloud at {}.{:09}; stitcher log:\n{}",
                stamp.sec,
                stamp.nanosec,
                self.nodes.log("stitcher")
            );
            let wait = left.min(Duration::from_millis(300));
            if let Ok(r) = tokio::time::timeout(wait, self.object.async_take()).await {
                let (m, _) = r.unwrap();
                if m.header.stamp == stamp {
                    assert_eq!(m.header.frame_id, "world", "{what}");
                    return;
                }
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_clouds_are_rejected_with_a_reason_and_the_stitcher_keeps_fusing() {
    let mut nodes = Nodes::new("robustness_clouds", DOMAIN).unwrap();
    let max = format!("max_points:={MAX_POINTS}");
    nodes.spawn("stitcher", &["-p", &max]).unwrap();
    nodes.wait_for_logs(" up", Duration::from_secs(30)).unwrap();
    let ctx = context(DOMAIN).unwrap();
    let mut node =
        NodeHandle::<NoParams>::with_context(&ctx, "robustness_clouds", &RosArgs::default())
            .unwrap();
    let clouds = node
        .publisher::<PointCloud2>("/camera/depth/points", qos::sensor_data())
        .unwrap();
    let tf = node.publisher::<TFMessage>("/tf", qos::default()).unwrap();
    let tf_in = node
        .subscription::<TFMessage>("/tf", qos::default())
        .unwrap();
    let object = node
        .subscription::<PointCloud2>("/stitcher/object_points", qos::reliable_keep_last(1))
        .unwrap();
    let reset_scene = node
        .client::<ResetScene>("/camera_sim/reset_scene")
        .unwrap();

    // Frame unknown to /tf: no camera yet, so the TF tree is empty.
    let mut probe = Probe {
        nodes,
        clouds,
        tf,
        object,
        tf_template: TFMessage::default(),
    };
    probe
        .expect_error(
            &good(2999),
            "no transform world <- camera_depth_optical_frame at 2999.000000000 after",
        )
        .await;
    assert!(
        probe
            .nodes
            .log("stitcher")
            .contains("frame \"camera_depth_optical_frame\" has no parent"),
        "{}",
        probe.nodes.log("stitcher")
    );

    // The camera: /tf_static, and its /tf as the template for the test's stamps.
    probe.nodes.spawn("camera_sim", &[]).unwrap();
    probe
        .nodes
        .wait_for_logs(" up", Duration::from_secs(30))
        .unwrap();
    let req = ResetSceneRequest {
        object: "drill".into(),
        seed: 3,
    };
    let reply = node
        .call_idempotent(&reset_scene, req, Duration::from_secs(20))
        .await
        .unwrap();
    assert!(reply.success, "{}", reply.reason);
    let (template, _) = tokio::time::timeout(Duration::from_secs(20), tf_in.async_take())
        .await
        .expect("the camera's /tf after a reset")
        .unwrap();
    assert!(!template.transforms.is_empty());
    probe.tf_template = template;
    // The test's stamps follow the camera's (wall clock): the stitcher keeps a link's
    // transforms tf_cache_s back from its newest, so stamps from 1970 would be
    // forgotten at once, as tf2 forgets them.
    let base = Time::now().sec + 1;
    probe.expect_fused(&good(base), "xyz float32").await;

    let mut sec = base;
    let mut next = || {
        sec += 1;
        sec
    };
    let stamp = |s: i32| format!("at {s}.000000000");

    // Layouts that are accepted.
    let s = next();
    let f64_rgb: [Field; 5] = [
        ("x", 0, PointField::FLOAT64, 1),
        ("y", 8, PointField::FLOAT64, 1),
        ("z", 16, PointField::FLOAT64, 1),
        ("rgb", 24, PointField::FLOAT32, 1),
        ("intensity", 28, PointField::FLOAT32, 1),
    ];
    let accepted = [
        (
            "float64 xyz with rgb and intensity",
            cloud(s, &f64_rgb, 32, false, (100, 1, 0), patch),
        ),
        (
            "big-endian float32",
            cloud(next(), &XYZ32, 16, true, (100, 1, 0), patch),
        ),
        (
            "big-endian float64 with rgb",
            cloud(next(), &f64_rgb, 32, true, (100, 1, 0), patch),
        ),
        (
            "organized 10x10 with NaN and Inf pixels",
            cloud(next(), &XYZ32, 16, false, (10, 10, 0), |i| match i % 7 {
                0 => [f64::NAN; 3],
                1 => [0.0, f64::INFINITY, 0.4],
                _ => patch(i),
            }),
        ),
        (
            "unorganized with row padding",
            cloud(next(), &XYZ32, 12, false, (100, 1, 4), patch),
        ),
    ];
    for (what, msg) in &accepted {
        probe.expect_fused(msg, what).await;
    }

    // Rejected clouds: one error naming the stamp and the problem, then still fusing.
    let mut rejected: Vec<(&str, PointCloud2, String)> = Vec::new();
    let s = next();
    rejected.push((
        "missing z",
        cloud(s, &XYZ32[..2], 16, false, (100, 1, 0), patch),
        format!("malformed cloud {}: field \"z\" is missing", stamp(s)),
    ));
    let s = next();
    let upper: [Field; 3] = [
        ("X", 0, PointField::FLOAT32, 1),
        ("Y", 4, PointField::FLOAT32, 1),
        ("Z", 8, PointField::FLOAT32, 1),
    ];
    rejected.push((
        "wrong field names",
        cloud(s, &upper, 16, false, (100, 1, 0), patch),
        format!("malformed cloud {}: field \"x\" is missing", stamp(s)),
    ));
    let s = next();
    let int_x: [Field; 3] = [("x", 0, PointField::INT32, 1), XYZ32[1], XYZ32[2]];
    rejected.push((
        "int32 x",
        cloud(s, &int_x, 16, false, (100, 1, 0), patch),
        format!("malformed cloud {}: field \"x\" has datatype 5", stamp(s)),
    ));
    let s = next();
    let zero: [Field; 3] = [XYZ32[0], ("y", 4, PointField::FLOAT32, 0), XYZ32[2]];
    rejected.push((
        "count 0",
        cloud(s, &zero, 16, false, (100, 1, 0), patch),
        format!("malformed cloud {}: field \"y\" has count 0", stamp(s)),
    ));
    let s = next();
    let outside: [Field; 3] = [XYZ32[0], XYZ32[1], ("z", 14, PointField::FLOAT32, 1)];
    rejected.push((
        "z beyond point_step",
        cloud(s, &outside, 16, false, (100, 1, 0), patch),
        format!("malformed cloud {}: field \"z\" at offset 14", stamp(s)),
    ));
    let s = next();
    let mut m = good(s);
    m.row_step = 100;
    rejected.push((
        "row_step < width * point_step",
        m,
        format!(
            "malformed cloud {}: row_step 100 is less than width 100",
            stamp(s)
        ),
    ));
    let s = next();
    let mut m = good(s);
    m.data.truncate(1000);
    rejected.push((
        "data shorter than row_step * height",
        m,
        format!("malformed cloud {}: data holds 1000 bytes", stamp(s)),
    ));
    let s = next();
    let mut m = good(s);
    m.point_step = 0;
    m.row_step = 0;
    m.data.clear();
    rejected.push((
        "point_step 0",
        m,
        format!(
            "malformed cloud {}: field \"x\" at offset 0 with size 4 does not fit point_step 0",
            stamp(s)
        ),
    ));
    let s = next();
    let mut m = good(s);
    (m.width, m.height) = (u32::MAX, u32::MAX);
    rejected.push((
        "width * height overflows u32",
        m,
        format!(
            "malformed cloud {}: cloud of 18446744065119617025 points exceeds the limit of {MAX_POINTS}",
            stamp(s)
        ),
    ));
    let s = next();
    rejected.push((
        "all NaN",
        cloud(s, &XYZ32, 16, false, (100, 1, 0), |_| [f64::NAN; 3]),
        format!(
            "cloud {} has no finite points (100x1, 100 non-finite)",
            stamp(s)
        ),
    ));
    let s = next();
    rejected.push((
        "all Inf",
        cloud(s, &XYZ32, 16, false, (10, 10, 0), |_| {
            [f64::INFINITY, 0.0, -f64::INFINITY]
        }),
        format!(
            "cloud {} has no finite points (10x10, 100 non-finite)",
            stamp(s)
        ),
    ));
    let s = next();
    rejected.push((
        "zero points",
        cloud(s, &XYZ32, 16, false, (0, 0, 0), patch),
        format!(
            "cloud {} has no finite points (0x0, 0 non-finite)",
            stamp(s)
        ),
    ));
    let s = next();
    let mut m = good(s);
    m.header.frame_id = "lens_frame".into();
    rejected.push((
        "another frame than the camera's",
        m,
        format!(
            "cloud {} in frame \"lens_frame\" rejected: only \"{CAMERA_FRAME}\"",
            stamp(s)
        ),
    ));
    let s = next();
    rejected.push((
        "all points beyond the camera's range",
        cloud(s, &XYZ32, 16, false, (100, 1, 0), |i| {
            let p = patch(i);
            [p[0] * 1e4, p[1] * 1e4, 1e4]
        }),
        format!(
            "cloud {} has no points within the depth range (0, 3] m (100 finite points outside it)",
            stamp(s)
        ),
    ));
    for (what, msg, needle) in &rejected {
        probe.expect_error(msg, needle).await;
        let ok = good(next());
        probe.expect_fused(&ok, &format!("after {what}")).await;
    }

    // A transform older than the cloud: the cloud waits tf_wait_s, then is dropped.
    let future = Time::now().sec + 1000;
    let mut m = good(future);
    m.header.stamp.nanosec = 0;
    probe
        .expect_error(
            &m,
            &format!(
                "no transform world <- {CAMERA_FRAME} {} after",
                stamp(future)
            ),
        )
        .await;
    probe
        .expect_fused(&good(next()), "after a future stamp")
        .await;

    // Size limits: a header claiming 50 million points is rejected without allocating
    // them (the stitcher's resident memory stays put), and so is a real message of
    // 1.2 million points (19 MB) over the configured limit.
    let pid = probe.nodes.pid("stitcher").unwrap();
    let before = rss_kb(pid);
    let s = next();
    let mut m = good(s);
    m.width = 50_000_000;
    m.row_step = 50_000_000 * 16;
    probe
        .expect_error(
            &m,
            &format!(
                "malformed cloud {}: cloud of 50000000 points exceeds the limit of {MAX_POINTS}",
                stamp(s)
            ),
        )
        .await;
    let after = rss_kb(pid);
    assert!(
        after < before + 50_000,
        "a 50M-point header grew the stitcher from {before} kB to {after} kB"
    );
    let s = next();
    let big = cloud(s, &XYZ32, 16, false, (1_200_000, 1, 0), |i| patch(i % 100));
    probe
        .expect_error(
            &big,
            &format!(
                "malformed cloud {}: cloud of 1200000 points exceeds the limit of {MAX_POINTS}",
                stamp(s)
            ),
        )
        .await;
    let after_big = rss_kb(pid);
    // A real message over the transport's size limit (1.2 million 48-byte points, 58 MB,
    // above cloud_sample_bytes(MAX_POINTS) = 49 MB) is dropped by DDS at its first
    // fragment: nothing is allocated for it, the node says so, and twenty of them do not
    // grow the stitcher by even one message's size.
    let huge = cloud(next(), &XYZ32, 48, false, (1_200_000, 1, 0), |i| {
        patch(i % 100)
    });
    assert!(huge.data.len() > vantage_ros::context::cloud_sample_bytes(MAX_POINTS));
    probe
        .expect_error(&huge, "incoming sample(s) larger than the size limit")
        .await;
    for _ in 0..20 {
        probe.clouds.publish(huge.clone()).unwrap();
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let after_huge = rss_kb(pid);
    println!(
        "stitcher RSS: {before} kB before the 50M header, {after} kB after, {after_big} kB after \
         the 1.2M-point cloud, {after_huge} kB after 21 clouds over the transport limit"
    );
    assert!(
        after_huge < after_big + 40_000,
        "58 MB clouds over the transport limit grew the stitcher from {after_big} kB to {after_huge} kB"
    );
    probe
        .expect_fused(&good(next()), "after the size limits")
        .await;
    assert!(probe.nodes.all_running(), "a node died");
}
