//! `vantage_ctl`: what `ros2 service call` and `ros2 topic echo` do for a ROS user, for
//! scripts and tests.
//!
//! ```text
//! vantage_ctl start-episode --object drill --seed 3 [--policy heuristic] [--timeout 60]
//! vantage_ctl echo-result [--timeout 10]
//! ```
//! `start-episode` calls `/viewpoint_policy/start_episode`, waits for the matching
//! `/grasp_result` and prints it as YAML; exit status 0 on success, 1 when the episode
//! found no grasp, 2 when it could not run. `echo-result` prints the latched result.
//! Honours `ROS_DOMAIN_ID`.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::vantage_msgs::{GraspResult, StartEpisode, StartEpisodeRequest};
use vantage_ros::{NoParams, NodeHandle, RosArgs, qos};

#[derive(Parser)]
#[command(about = "Start Vantage episodes and read their results over ROS 2")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Start an episode and wait for its /grasp_result.
    StartEpisode {
        /// Object name (or mesh path); empty = camera_sim's parameter.
        #[arg(long, default_value = "drill")]
        object: String,
        /// Scene seed.
        #[arg(long, default_value_t = 3)]
        seed: u64,
        /// Policy ("heuristic", "random", "learned" or a model path); empty = the node's.
        #[arg(long, default_value = "")]
        policy: String,
        /// Overall timeout, seconds.
        #[arg(long, default_value_t = 60.0)]
        timeout: f64,
    },
    /// Print the last /grasp_result (transient local).
    EchoResult {
        /// How long to wait for it, seconds.
        #[arg(long, default_value_t = 10.0)]
        timeout: f64,
    },
}

/// `GraspResult` for printing: `uint8[]` as a list of numbers (`ros2 topic echo`
/// prints it so; the wire type keeps it as bytes, which YAML cannot express).
#[derive(serde::Serialize)]
struct Printable<'a> {
    header: &'a vantage_msgs::std_msgs::Header,
    success: bool,
    reason: &'a str,
    grasp: &'a vantage_msgs::vantage_msgs::Grasp,
    steps: u32,
    policy: &'a str,
    object: &'a str,
    seed: u64,
    directions: &'a [u8],
    qualities: &'a [f64],
}

/// Prints a message the way `ros2 topic echo` does: YAML, then `---`.
fn echo(m: &GraspResult) {
    let p = Printable {
        header: &m.header,
        success: m.success,
        reason: &m.reason,
        grasp: &m.grasp,
        steps: m.steps,
        policy: &m.policy,
        object: &m.object,
        seed: m.seed,
        directions: &m.directions,
        qualities: &m.qualities,
    };
    match serde_yaml::to_string(&p) {
        Ok(y) => println!("{y}---"),
        Err(e) => eprintln!("cannot print the result: {e}"),
    }
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> ExitCode {
    match run().await {
        Ok(code) => code,
        Err(e) => {
            eprintln!("vantage_ctl: {e:#}");
            ExitCode::from(2)
        }
    }
}

async fn run() -> anyhow::Result<ExitCode> {
    let (rest, args) = RosArgs::from_env()?;
    // `rest` is the command line without the program name and the ROS arguments.
    let cli = Cli::parse_from(std::iter::once("vantage_ctl".to_string()).chain(rest));
    let mut node = NodeHandle::<NoParams>::new("vantage_ctl", &args)?;
    let results = node.subscription::<GraspResult>("/grasp_result", qos::transient_local())?;
    let secs = |t: f64| Duration::try_from_secs_f64(t).unwrap_or(Duration::from_secs(60));
    match cli.command {
        Command::EchoResult { timeout } => {
            let (msg, _) = tokio::time::timeout(secs(timeout), results.async_take())
                .await
                .map_err(|_| anyhow::anyhow!("no /grasp_result within {timeout} s"))??;
            echo(&msg);
            Ok(ExitCode::SUCCESS)
        }
        Command::StartEpisode {
            object,
            seed,
            policy,
            timeout,
        } => {
            let deadline = Instant::now() + secs(timeout);
            let client = node.client::<StartEpisode>("/viewpoint_policy/start_episode")?;
            let asked = Time::now();
            let req = StartEpisodeRequest {
                object: object.clone(),
                seed,
                policy,
            };
            let reply = node.call(&client, req, secs(timeout)).await?;
            if !reply.accepted {
                eprintln!("episode not started: {}", reply.reason);
                return Ok(ExitCode::from(2));
            }
            loop {
                let left = deadline.saturating_duration_since(Instant::now());
                let (msg, _) = tokio::time::timeout(left, results.async_take())
                    .await
                    .map_err(|_| {
                        anyhow::anyhow!(
                            "no /grasp_result for {object} seed {seed} within {timeout} s"
                        )
                    })??;
                if msg.object == object && msg.seed == seed && msg.header.stamp > asked {
                    echo(&msg);
                    return Ok(if msg.success {
                        ExitCode::SUCCESS
                    } else {
                        ExitCode::from(1)
                    });
                }
            }
        }
    }
}
