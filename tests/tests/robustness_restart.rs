//! Killing (SIGKILL) and restarting one node mid-episode: the other nodes keep running,
//! the running episode ends with a `/grasp_result` whose reason says what was lost
//! (within the policy's 4 s timeouts, never a hang), and after the restart the next
//! episode equals the in-process one. Killing the policy itself loses its episode (no
//! result); after its restart the next episode succeeds.

use std::time::Duration;

use crate::robustness::{Episodes, in_process, spawn, spawn_all};
use vantage_integration_tests::Nodes;
use vantage_msgs::builtin_interfaces::Time;

/// The in-process episode with the most steps of a few (so a kill lands inside it),
/// and a successful one for after the restart.
fn episodes() -> (
    (&'static str, u64, &'static str),
    (&'static str, u64, &'static str),
) {
    let candidates = [
        ("drill", 3u64, "heuristic"),
        ("bowl", 5, "heuristic"),
        ("square_prism", 2, "random"),
    ];
    let long = candidates
        .into_iter()
        .max_by_key(|(o, s, p)| in_process(o, *s, p).steps)
        .unwrap();
    let ok = candidates
        .into_iter()
        .find(|(o, s, p)| in_process(o, *s, p).success)
        .expect("one of the candidates succeeds in-process");
    (long, ok)
}

/// Kills `victim` right after an episode is accepted, checks the episode's outcome
/// (`lost` in its reason, or no result for the policy), restarts the node and runs a
/// successful episode.
async fn kill_and_restart(domain: u16, victims: &[(&str, Option<&str>)]) {
    let mut nodes = Nodes::new("robustness_restart", domain).unwrap();
    spawn_all(&mut nodes);
    let ep = Episodes::new(domain, "robustness_restart");
    let ((object, seed, policy), ok) = episodes();
    assert!(in_process(object, seed, policy).steps >= 1);
    let ok_trace = in_process(ok.0, ok.1, ok.2);
    for (victim, lost) in victims {
        let asked = Time::now();
        let reply = ep.start(object, seed, policy).await;
        assert!(reply.accepted, "{}", reply.reason);
        nodes
            .wait_for_log("viewpoint_policy", "episode: ", Duration::from_secs(5))
            .unwrap();
        let old_log = nodes.kill(victim).unwrap();
        match lost {
            Some(lost) => {
                let got = ep
                    .result(object, seed, asked, Duration::from_secs(30))
                    .await;
                assert!(!got.success, "{victim} killed, yet {got:?}");
                assert!(got.reason.contains(lost), "{victim} killed: {got:?}");
                nodes
                    .wait_for_log("viewpoint_policy", lost, Duration::from_secs(5))
                    .unwrap();
            }
            None => assert!(old_log.contains("episode: "), "{old_log}"),
        }
        assert!(nodes.all_running(), "another node died with {victim}");
        spawn(&mut nodes, victim);
        nodes
            .wait_for_log(victim, " up", Duration::from_secs(30))
            .unwrap();
        ep.run_and_compare(ok.0, ok.1, ok.2, &ok_trace).await;
    }
    assert!(nodes.all_running());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stitcher_and_grasp_synthesizer_restart_mid_episode() {
    kill_and_restart(
        65,
        &[
            ("stitcher", Some("no fused clouds newer than")),
            (
                "grasp_synthesizer",
                Some("/synthesize_grasp: service call timed out"),
            ),
        ],
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn camera_and_policy_restart_mid_episode() {
    kill_and_restart(
        66,
        &[
            ("camera_sim", Some("no fused clouds newer than")),
            ("viewpoint_policy", None),
        ],
    )
    .await;
}
