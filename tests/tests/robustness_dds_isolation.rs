//! DDS isolation: two node sets on one machine at the same time, on different
//! `ROS_DOMAIN_ID`s with `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (what `Nodes` gives
//! every child), never see each other: each domain's subscriber gets only its own
//! camera's clouds (told apart by image size), and each domain's `/synthesize_grasp`
//! answers only there.

use std::time::{Duration, Instant};

use vantage_integration_tests::{Nodes, context};
use vantage_msgs::sensor_msgs::PointCloud2;
use vantage_msgs::vantage_msgs::{SynthesizeGrasp, SynthesizeGraspRequest};
use vantage_ros::{NoParams, NodeHandle, RosArgs, qos};

const DOMAINS: [(u16, u32); 2] = [(67, 64), (68, 80)];

fn camera_args(width: u32) -> Vec<String> {
    let k = vantage_core::Intrinsics::default();
    let s = f64::from(width) / f64::from(k.width);
    [
        "publish_rate_hz:=5.0".to_string(),
        format!("camera.intrinsics.width:={width}"),
        format!("camera.intrinsics.height:={}", width * 3 / 4),
        format!("camera.intrinsics.fx:={:?}", k.fx * s),
        format!("camera.intrinsics.fy:={:?}", k.fy * s),
        format!("camera.intrinsics.cx:={:?}", (f64::from(width) - 1.0) / 2.0),
        format!(
            "camera.intrinsics.cy:={:?}",
            (f64::from(width * 3 / 4) - 1.0) / 2.0
        ),
    ]
    .into_iter()
    .flat_map(|a| ["-p".to_string(), a])
    .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_domains_on_one_host_do_not_see_each_other() {
    let mut sets = Vec::new();
    for (domain, width) in DOMAINS {
        let mut nodes = Nodes::new("robustness_dds_isolation", domain).unwrap();
        let args = camera_args(width);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        nodes.spawn("camera_sim", &args).unwrap();
        nodes.spawn("grasp_synthesizer", &[]).unwrap();
        sets.push(nodes);
    }
    for nodes in &mut sets {
        nodes.wait_for_logs(" up", Duration::from_secs(30)).unwrap();
    }
    let mut probes = Vec::new();
    for (domain, width) in DOMAINS {
        let ctx = context(domain).unwrap();
        let name = format!("isolation_probe_{domain}");
        let mut node =
            NodeHandle::<NoParams>::with_context(&ctx, &name, &RosArgs::default()).unwrap();
        let sub = node
            .subscription::<PointCloud2>("/camera/depth/points", qos::sensor_data())
            .unwrap();
        let client = node.client::<SynthesizeGrasp>("/synthesize_grasp").unwrap();
        probes.push((domain, width, ctx, node, sub, client));
    }
    // Each domain: clouds for 3 s, all of its own camera's size.
    for (domain, width, _, node, sub, client) in &probes {
        let t0 = Instant::now();
        let mut sizes = Vec::new();
        while t0.elapsed() < Duration::from_secs(3) {
            if let Ok(r) = tokio::time::timeout(Duration::from_millis(500), sub.async_take()).await
            {
                let (m, _) = r.unwrap();
                sizes.push(m.width);
            }
        }
        assert!(
            sizes.len() >= 3,
            "domain {domain}: only {} clouds",
            sizes.len()
        );
        assert!(
            sizes.iter().all(|w| w == width),
            "domain {domain} saw another domain's camera: widths {sizes:?}"
        );
        // Its service answers (discovery works within the domain).
        let r = node
            .call_idempotent(
                client,
                SynthesizeGraspRequest::default(),
                Duration::from_secs(20),
            )
            .await
            .unwrap();
        assert_eq!(r.reason, "object cloud is empty");
    }
    // Kill domain 67's grasp synthesizer: domain 67 then has no server, even though
    // domain 68's is running on the same host.
    let domain = probes[0].0;
    let mut first = sets.remove(0);
    drop(first.kill("grasp_synthesizer").unwrap());
    // Its dead server's match ends with its lease; a fresh client sees no server at all.
    let ctx = context(domain).unwrap();
    let mut fresh =
        NodeHandle::<NoParams>::with_context(&ctx, "isolation_fresh", &RosArgs::default()).unwrap();
    let fresh_client = fresh
        .client::<SynthesizeGrasp>("/synthesize_grasp")
        .unwrap();
    let r = fresh
        .call(
            &fresh_client,
            SynthesizeGraspRequest::default(),
            Duration::from_secs(3),
        )
        .await;
    assert!(
        r.is_err(),
        "domain {domain} reached another domain's server: {r:?}"
    );
    assert!(first.all_running() && sets[0].all_running());
}
