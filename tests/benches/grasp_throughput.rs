//! `/synthesize_grasp` throughput benchmark: one `grasp_synthesizer` process, 8
//! concurrent clients (one DDS participant each, as 8 processes would be) making
//! `calls` calls each with an object cloud (a cube's surface; small: 486 points, dense:
//! 2 400), reporting calls/s and per-call latency percentiles. Every reply must equal
//! the first reply to the same request (stamps aside).
//!
//! `cargo bench -p vantage-integration-tests --bench grasp_throughput -- [calls]`

use std::time::{Duration, Instant};

use vantage_integration_tests::{Nodes, context, cube_surface, percentile};
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::encode_cloud;
use vantage_msgs::std_msgs::Header;
use vantage_msgs::vantage_msgs::{SynthesizeGrasp, SynthesizeGraspRequest};
use vantage_ros::{NoParams, NodeHandle, RosArgs};

const DOMAIN: u16 = 59;
const CLIENTS: usize = 8;

/// A 4 cm cube's surface with `n` x `n` points a face.
fn request(n: usize) -> anyhow::Result<SynthesizeGraspRequest> {
    let header = Header::new(Time { sec: 1, nanosec: 0 }, "world");
    Ok(SynthesizeGraspRequest {
        object_points: encode_cloud(header, &cube_surface(0.0, 0.04, n))?,
        ..Default::default()
    })
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> anyhow::Result<()> {
    let calls: usize = match std::env::args().skip(1).find(|a| a != "--bench") {
        Some(s) => s.parse().map_err(|e| anyhow::anyhow!("calls {s:?}: {e}"))?,
        None => 100,
    };
    let mut nodes = Nodes::new("grasp_throughput", DOMAIN)?;
    nodes.spawn("grasp_synthesizer", &[])?;
    nodes.wait_for_logs(" up", Duration::from_secs(30))?;
    let mut clients = Vec::new();
    for c in 0..CLIENTS {
        let ctx = context(DOMAIN)?;
        let mut node =
            NodeHandle::<NoParams>::with_context(&ctx, &format!("bench_{c}"), &RosArgs::default())?;
        let client = node.client::<SynthesizeGrasp>("/synthesize_grasp")?;
        // Warm up (discovery; a first request can be lost until the server matched us).
        let deadline = Instant::now() + Duration::from_secs(20);
        while node
            .call(
                &client,
                SynthesizeGraspRequest::default(),
                Duration::from_secs(1),
            )
            .await
            .is_err()
        {
            anyhow::ensure!(Instant::now() < deadline, "client {c}: no reply in 20 s");
        }
        clients.push((ctx, node, client));
    }
    for (label, n) in [("small (486 points)", 9), ("dense (2400 points)", 20)] {
        let req = request(n)?;
        let mut want = clients[0]
            .1
            .call(&clients[0].2, req.clone(), Duration::from_secs(30))
            .await?;
        want.grasp.pose.header.stamp = Time::default();
        let t0 = Instant::now();
        let mut tasks = tokio::task::JoinSet::new();
        for (ctx, node, client) in clients.drain(..) {
            let (req, want) = (req.clone(), want.clone());
            tasks.spawn(async move {
                let mut lat = Vec::with_capacity(calls);
                let mut wrong = 0usize;
                for _ in 0..calls {
                    let t = Instant::now();
                    match node
                        .call(&client, req.clone(), Duration::from_secs(30))
                        .await
                    {
                        Ok(mut r) => {
                            r.grasp.pose.header.stamp = Time::default();
                            wrong += usize::from(r != want);
                        }
                        Err(_) => wrong += 1,
                    }
                    lat.push(t.elapsed().as_secs_f64() * 1e3);
                }
                (ctx, node, client, lat, wrong)
            });
        }
        let mut lat = Vec::new();
        let mut wrong = 0;
        while let Some(r) = tasks.join_next().await {
            let (ctx, node, client, l, w) = r?;
            clients.push((ctx, node, client));
            lat.extend(l);
            wrong += w;
        }
        let secs = t0.elapsed().as_secs_f64();
        lat.sort_by(f64::total_cmp);
        println!(
            "{label}: {CLIENTS} clients x {calls} calls in {secs:.2} s = {:.0} calls/s; \
             latency p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms; {wrong} lost or wrong",
            (CLIENTS * calls) as f64 / secs,
            percentile(&lat, 0.5),
            percentile(&lat, 0.99),
            lat.last().copied().unwrap_or(f64::NAN),
        );
    }
    Ok(())
}
