//! First-call benchmark (docs/ROBUSTNESS.md, "Services"): `trials` fresh starts, each a
//! new `grasp_synthesizer` process and a new client participant (LOCALHOST) created
//! once the node is up. Per trial: how long `wait_for_service` took, and whether the
//! single first `/synthesize_grasp` call that follows (sent once, no retry) was
//! answered within 5 s, and how fast. Then the same with 4 clients of the service in
//! ONE participant, each making one call. Prints p50/p99/max and the losses.
//!
//! `cargo bench -p vantage-integration-tests --bench first_call -- [trials]`

use std::time::{Duration, Instant};

use vantage_integration_tests::{Nodes, context, percentile};
use vantage_msgs::vantage_msgs::{SynthesizeGrasp, SynthesizeGraspRequest};
use vantage_ros::{NoParams, NodeHandle, RosArgs};

const DOMAIN: u16 = 57;
const CALL_TIMEOUT: Duration = Duration::from_secs(5);
const SHARED_CLIENTS: usize = 4;

/// What one trial measured: discovery and the first call's reply, seconds (`None`: not
/// discovered within 10 s, or no reply within [`CALL_TIMEOUT`]).
struct Trial {
    discovery: Option<f64>,
    replies: Vec<Option<f64>>,
}

/// Starts a fresh server, then `clients` clients in one new participant; each waits for
/// the service, then all send their first call at once.
async fn trial(i: usize, clients: usize) -> anyhow::Result<Trial> {
    let mut nodes = Nodes::new(&format!("first_call_{clients}_{i}"), DOMAIN)?;
    nodes.spawn("grasp_synthesizer", &[])?;
    nodes.wait_for_logs(" up", Duration::from_secs(30))?;
    let ctx = context(DOMAIN)?;
    let mut handles = Vec::new();
    for c in 0..clients {
        let mut node =
            NodeHandle::<NoParams>::with_context(&ctx, &format!("first_{c}"), &RosArgs::default())?;
        let client = node.client::<SynthesizeGrasp>("/synthesize_grasp")?;
        handles.push((node, client));
    }
    let t0 = Instant::now();
    for (node, client) in &handles {
        let found = tokio::time::timeout(
            Duration::from_secs(10),
            client.wait_for_service(node.node()),
        )
        .await;
        if found.is_err() {
            return Ok(Trial {
                discovery: None,
                replies: vec![None; clients],
            });
        }
    }
    let discovery = t0.elapsed().as_secs_f64();
    let calls = handles.iter().map(|(_, client)| async move {
        let sent = Instant::now();
        let id = client
            .async_send_request(SynthesizeGraspRequest::default())
            .await
            .ok()?;
        tokio::time::timeout(CALL_TIMEOUT, client.async_receive_response(id))
            .await
            .ok()?
            .ok()
            .map(|_| sent.elapsed().as_secs_f64())
    });
    let replies = futures::future::join_all(calls).await;
    Ok(Trial {
        discovery: Some(discovery),
        replies,
    })
}

fn summary(label: &str, trials: &[Trial]) {
    let mut disc: Vec<f64> = trials.iter().filter_map(|t| t.discovery).collect();
    let mut lat: Vec<f64> = trials
        .iter()
        .flat_map(|t| t.replies.iter().flatten().copied())
        .collect();
    let calls: usize = trials.iter().map(|t| t.replies.len()).sum();
    disc.sort_by(f64::total_cmp);
    lat.sort_by(f64::total_cmp);
    let ms = |s: f64| s * 1e3;
    println!(
        "{label}: {} trials, {}/{} discovered within 10 s (wait_for_service p50 {:.0} ms, p99 {:.0} ms); \
         first calls answered {}/{} within {:?}: p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        trials.len(),
        disc.len(),
        trials.len(),
        ms(percentile(&disc, 0.5)),
        ms(percentile(&disc, 0.99)),
        lat.len(),
        calls,
        CALL_TIMEOUT,
        ms(percentile(&lat, 0.5)),
        ms(percentile(&lat, 0.99)),
        ms(lat.last().copied().unwrap_or(f64::NAN)),
    );
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> anyhow::Result<()> {
    let trials: usize = match std::env::args().skip(1).find(|a| a != "--bench") {
        Some(s) => s
            .parse()
            .map_err(|e| anyhow::anyhow!("trials {s:?}: {e}"))?,
        None => 50,
    };
    let mut one = Vec::new();
    for i in 0..trials {
        one.push(trial(i, 1).await?);
    }
    summary("one client per participant", &one);
    let mut shared = Vec::new();
    for i in 0..trials.div_ceil(5) {
        shared.push(trial(i, SHARED_CLIENTS).await?);
    }
    summary(
        &format!("{SHARED_CLIENTS} clients in one participant"),
        &shared,
    );
    Ok(())
}
