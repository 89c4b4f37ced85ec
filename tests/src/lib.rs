//! Helpers of the cross-process tests and the delivery benchmark: the release node
//! binaries, child processes on a private ROS domain (stopped on drop), and a DDS
//! context on the same domain for the test's own node.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use vantage_ros::ros2_client::Context;
use vantage_ros::{DdsSettings, DiscoveryRange};

/// The `p` quantile (0..=1) of `sorted` (ascending), nearest rank; NaN when empty.
/// For the benchmarks' latency figures.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted
        .get(((sorted.len().saturating_sub(1)) as f64 * p).round() as usize)
        .copied()
        .unwrap_or(f64::NAN)
}

/// The surface of an axis-aligned cube of edge `edge` standing on the table (bottom
/// 1 mm above z = 0) at `(x, 0)`, with `n` x `n` points on each face (`n >= 2`).
pub fn cube_surface(x: f32, edge: f32, n: usize) -> vantage_core::Cloud {
    let h = 0.5 * edge;
    let at = |i: usize| -h + edge * i as f32 / (n - 1) as f32;
    let mut pts = Vec::with_capacity(6 * n * n);
    for i in 0..n {
        for j in 0..n {
            for (a, b, c) in [
                (at(i), at(j), -h),
                (at(i), at(j), h),
                (at(i), -h, at(j)),
                (at(i), h, at(j)),
                (-h, at(i), at(j)),
                (h, at(i), at(j)),
            ] {
                pts.push(vantage_core::Point::new(x + a, b, h + 0.001 + c));
            }
        }
    }
    vantage_core::Cloud::from_points_lossy(pts)
}

/// The workspace root.
pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// A release binary of the workspace, or an error saying how to build it.
pub fn release_bin(name: &str) -> anyhow::Result<PathBuf> {
    let path = workspace().join("target/release").join(name);
    if path.is_file() {
        Ok(path)
    } else {
        anyhow::bail!(
            "{} is missing: build the node binaries first (`cargo build --release --bins`, \
             which tests/run_all.sh does)",
            path.display()
        )
    }
}

/// A DDS context on `domain_id`, this host only (as the children get).
pub fn context(domain_id: u16) -> anyhow::Result<Context> {
    Ok(DdsSettings::new(domain_id, DiscoveryRange::Localhost).context()?)
}

/// Node processes on one ROS domain; each child's stderr goes to `<log_dir>/<name>.log`.
/// Dropping it sends SIGTERM, waits up to 5 s, then kills what is left.
pub struct Nodes {
    domain_id: u16,
    log_dir: PathBuf,
    children: Vec<(String, Child)>,
}

impl Nodes {
    /// No processes yet; logs go to `out/test-logs/<test>-<domain>/`.
    pub fn new(test: &str, domain_id: u16) -> anyhow::Result<Self> {
        let log_dir = workspace()
            .join("out/test-logs")
            .join(format!("{test}-{domain_id}"));
        std::fs::create_dir_all(&log_dir)?;
        Ok(Self {
            domain_id,
            log_dir,
            children: Vec::new(),
        })
    }

    /// Starts release binary `name` with `--ros-args` and `ros_args` (e.g. `-p`).
    pub fn spawn(&mut self, name: &str, ros_args: &[&str]) -> anyhow::Result<()> {
        let bin = release_bin(name)?;
        let log = self.log_path(name);
        let stderr = std::fs::File::create(&log)?;
        let child = Command::new(&bin)
            .arg("--ros-args")
            .args(ros_args)
            .current_dir(workspace())
            .env("ROS_DOMAIN_ID", self.domain_id.to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .map_err(|e| anyhow::anyhow!("cannot start {}: {e}", bin.display()))?;
        self.children.push((name.to_string(), child));
        Ok(())
    }

    /// The stderr log of node `name`.
    pub fn log_path(&self, name: &str) -> PathBuf {
        self.log_dir.join(format!("{name}.log"))
    }

    /// The stderr of node `name` so far.
    pub fn log(&self, name: &str) -> String {
        std::fs::read_to_string(self.log_path(name)).unwrap_or_default()
    }

    /// Waits until every node's log has `needle` (their "up" line); errors if one exits.
    pub fn wait_for_logs(&mut self, needle: &str, timeout: Duration) -> anyhow::Result<()> {
        let deadline = Instant::now() + timeout;
        loop {
            let mut missing = Vec::new();
            for (name, child) in &mut self.children {
                if let Some(status) = child.try_wait()? {
                    anyhow::bail!(
                        "{name} exited with {status}; its log:\n{}",
                        std::fs::read_to_string(self.log_dir.join(format!("{name}.log")))
                            .unwrap_or_default()
                    );
                }
                let log = std::fs::read_to_string(self.log_dir.join(format!("{name}.log")))
                    .unwrap_or_default();
                if !log.contains(needle) {
                    missing.push(name.clone());
                }
            }
            if missing.is_empty() {
                return Ok(());
            }
            if Instant::now() > deadline {
                anyhow::bail!("{missing:?} did not log {needle:?} within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// SIGKILLs node `name` (no clean shutdown, as a crash) and waits for it; its log
    /// is kept as `<name>.killed.log` and returned, so a restarted node logs afresh.
    pub fn kill(&mut self, name: &str) -> anyhow::Result<String> {
        let i = self
            .children
            .iter()
            .position(|(n, _)| n == name)
            .ok_or_else(|| anyhow::anyhow!("no node {name} running"))?;
        let (_, mut child) = self.children.remove(i);
        child.kill()?;
        child.wait()?;
        let killed = self.log_dir.join(format!("{name}.killed.log"));
        std::fs::rename(self.log_path(name), &killed)?;
        Ok(std::fs::read_to_string(killed)?)
    }

    /// The process id of node `name`, if it runs.
    pub fn pid(&self, name: &str) -> Option<u32> {
        self.children
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| c.id())
    }

    /// Waits until node `name`'s log has `needle`; errors (with the log) on timeout or
    /// if the node exits.
    pub fn wait_for_log(
        &mut self,
        name: &str,
        needle: &str,
        timeout: Duration,
    ) -> anyhow::Result<()> {
        let deadline = Instant::now() + timeout;
        loop {
            if self.log(name).contains(needle) {
                return Ok(());
            }
            if let Some((_, child)) = self.children.iter_mut().find(|(n, _)| n == name)
                && let Some(status) = child.try_wait()?
            {
                anyhow::bail!("{name} exited with {status}; its log:\n{}", self.log(name));
            }
            if Instant::now() > deadline {
                anyhow::bail!(
                    "{name} did not log {needle:?} within {timeout:?}; its log:\n{}",
                    self.log(name)
                );
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Whether every child is still running.
    pub fn all_running(&mut self) -> bool {
        self.children
            .iter_mut()
            .all(|(_, c)| matches!(c.try_wait(), Ok(None)))
    }
}

impl Drop for Nodes {
    fn drop(&mut self) {
        for (_, child) in &self.children {
            let _ = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status();
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        for (_, child) in &mut self.children {
            while matches!(child.try_wait(), Ok(None)) && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(50));
            }
            if matches!(child.try_wait(), Ok(None)) {
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}
