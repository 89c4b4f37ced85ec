//! PointCloud2 delivery benchmark: `/camera_sim` re-publishes its view at 30 Hz
//! (`publish_rate_hz`), a ros2-client subscriber (sensor-data QoS) counts what arrives
//! and measures latency from the header stamp to receipt (which includes the render
//! time: the node stamps a view before rendering it). 640x480 and 320x240, ~10 s each.
//!
//! `cargo bench -p vantage-integration-tests --bench cloud_delivery -- [seconds]`

use std::time::{Duration, Instant};

use vantage_integration_tests::{Nodes, context, percentile};
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::sensor_msgs::PointCloud2;
use vantage_ros::{NoParams, NodeHandle, RosArgs, qos};

const DOMAIN: u16 = 58;
const OFFERED_HZ: f64 = 30.0;

async fn measure(width: u32, height: u32, secs: f64) -> anyhow::Result<()> {
    let k = vantage_core::Intrinsics::default();
    let s = f64::from(width) / f64::from(k.width);
    let args = [
        format!("publish_rate_hz:={OFFERED_HZ}"),
        format!("camera.intrinsics.width:={width}"),
        format!("camera.intrinsics.height:={height}"),
        format!("camera.intrinsics.fx:={:?}", k.fx * s),
        format!("camera.intrinsics.fy:={:?}", k.fy * s),
        format!("camera.intrinsics.cx:={:?}", k.cx * s),
        format!("camera.intrinsics.cy:={:?}", k.cy * s),
    ];
    let mut ros_args = Vec::new();
    for a in &args {
        ros_args.extend(["-p", a.as_str()]);
    }
    let mut nodes = Nodes::new(&format!("cloud_delivery-{width}x{height}"), DOMAIN)?;
    nodes.spawn("camera_sim", &ros_args)?;
    nodes.wait_for_logs(" up", Duration::from_secs(30))?;
    let ctx = context(DOMAIN)?;
    let mut node =
        NodeHandle::<NoParams>::with_context(&ctx, "cloud_delivery", &RosArgs::default())?;
    let sub = node.subscription::<PointCloud2>("/camera/depth/points", qos::sensor_data())?;
    // Discovery and the first sample.
    tokio::time::timeout(Duration::from_secs(30), sub.async_take())
        .await
        .map_err(|_| anyhow::anyhow!("no cloud within 30 s"))??;
    let t0 = Instant::now();
    let mut latencies = Vec::new();
    let mut bytes = 0usize;
    let mut bad_size = 0usize;
    while t0.elapsed().as_secs_f64() < secs {
        let left = Duration::from_secs_f64(secs).saturating_sub(t0.elapsed());
        let Ok(r) = tokio::time::timeout(left, sub.async_take()).await else {
            break;
        };
        let (m, _) = r?;
        let now = Time::now().as_nanos();
        latencies.push((now - m.header.stamp.as_nanos()) as f64 / 1e6);
        bytes += m.data.len();
        bad_size += usize::from((m.width, m.height) != (width, height));
    }
    let elapsed = t0.elapsed().as_secs_f64();
    latencies.sort_by(f64::total_cmp);
    println!(
        "{width}x{height}: {} clouds in {elapsed:.1} s = {:.1} Hz of {OFFERED_HZ} offered ({:.1} MB/s); \
         latency p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms{}",
        latencies.len(),
        latencies.len() as f64 / elapsed,
        bytes as f64 / elapsed / 1e6,
        percentile(&latencies, 0.5),
        percentile(&latencies, 0.99),
        latencies.last().copied().unwrap_or(f64::NAN),
        if bad_size > 0 {
            format!(" ({bad_size} of the wrong size!)")
        } else {
            String::new()
        }
    );
    Ok(())
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> anyhow::Result<()> {
    let secs: f64 = match std::env::args().skip(1).find(|a| a != "--bench") {
        Some(s) => s
            .parse()
            .map_err(|e| anyhow::anyhow!("seconds {s:?}: {e}"))?,
        None => 10.0,
    };
    for (w, h) in [(640, 480), (320, 240)] {
        measure(w, h, secs).await?;
    }
    Ok(())
}
