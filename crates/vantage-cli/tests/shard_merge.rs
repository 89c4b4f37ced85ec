//! `vantage datagen --shard K/N` and `vantage evaluate --shard K/N` run as 3 separate
//! processes of the built CLI, merged with `vantage merge`, equal the unsharded run
//! except for the wall-clock fields (`DATASET_WALL_CLOCK`, `RESULTS_WALL_CLOCK`).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use vantage_episode::{
    DATASET_WALL_CLOCK, Dataset, RESULTS_WALL_CLOCK, ResultsFile, Shard,
    dataset_without_wall_clock, results_without_wall_clock,
};

const SHARDS: usize = 3;
/// Each process must finish within this (a run here takes seconds).
const TIMEOUT: Duration = Duration::from_secs(600);

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh scratch directory for `name`.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// The started CLI processes; any still running are killed when dropped (on failure).
struct Running(Vec<(String, Child)>);

impl Running {
    fn start(&mut self, args: &[String]) {
        let child = Command::new(env!("CARGO_BIN_EXE_vantage"))
            .args(args)
            .current_dir(repo())
            // One thread each: the shards run side by side, as on a batch engine.
            .env("RAYON_NUM_THREADS", "1")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        self.0.push((args.join(" "), child));
    }

    /// Waits for every process (each within [`TIMEOUT`]) and checks it succeeded.
    fn wait_all(&mut self) {
        let deadline = Instant::now() + TIMEOUT;
        for (what, child) in &mut self.0 {
            let status = loop {
                if let Some(s) = child.try_wait().unwrap() {
                    break s;
                }
                assert!(Instant::now() < deadline, "vantage {what}: timed out");
                std::thread::sleep(Duration::from_millis(50));
            };
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            assert!(status.success(), "vantage {what}: {status}\n{err}");
        }
        self.0.clear();
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        for (_, child) in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// Runs `command` with `args` once whole (into `dir/whole`) and as 3 shards side by
/// side (into `dir/shard_K`), then merges the shards into `dir/merged`.
fn run_whole_and_shards(dir: &Path, command: &str, args: &[&str]) -> (PathBuf, PathBuf) {
    let out = |name: &str| dir.join(name).display().to_string();
    let mut running = Running(Vec::new());
    let mut whole = strings(&[command, "--out", &out("whole")]);
    whole.extend(strings(args));
    running.start(&whole);
    let mut shards = Vec::new();
    for k in 0..SHARDS {
        let name = format!("shard_{k}");
        let mut a = strings(&[command, "--out", &out(&name), "--shard"]);
        a.push(format!("{k}/{SHARDS}"));
        a.extend(strings(args));
        running.start(&a);
        shards.push(out(&name));
    }
    running.wait_all();
    // Shards in reverse order: the merge orders them itself.
    let mut merge = strings(&["merge", "--out", &out("merged")]);
    merge.extend(shards.into_iter().rev());
    running.start(&merge);
    running.wait_all();
    (dir.join("whole"), dir.join("merged"))
}

fn bytes(path: PathBuf) -> Vec<u8> {
    fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn sharded_datagen_merges_into_the_unsharded_data_set() {
    let dir = scratch("shard_merge_datagen");
    // 2 objects x 2 samples: shards of 2, 1 and 1 samples.
    let args = [
        "--objects",
        "train_square_prism,train_bowl",
        "--samples",
        "2",
        "--searches",
        "2",
        "--seed",
        "7",
    ];
    let (whole, merged) = run_whole_and_shards(&dir, "datagen", &args);
    for k in 0..SHARDS {
        let shard = Dataset::load(&dir.join(format!("shard_{k}"))).unwrap();
        let expected = Shard::new(k, SHARDS).unwrap();
        assert_eq!(shard.provenance.shard, Some(expected));
        assert_eq!(shard.samples.len(), expected.jobs(4));
    }
    // No wall-clock field in the labels or the clouds: byte for byte.
    for file in ["labels.json", "clouds.f32"] {
        assert!(
            bytes(whole.join(file)) == bytes(merged.join(file)),
            "{file} differs"
        );
    }
    let (a, b) = (
        Dataset::load(&whole).unwrap(),
        Dataset::load(&merged).unwrap(),
    );
    assert_eq!(a.samples.len(), 4);
    assert_eq!(b.provenance.shard, None);
    assert_eq!(
        dataset_without_wall_clock(&a),
        dataset_without_wall_clock(&b),
        "the manifests differ beyond {DATASET_WALL_CLOCK:?}"
    );
}

#[test]
fn sharded_evaluation_merges_into_the_unsharded_results() {
    let dir = scratch("shard_merge_evaluate");
    // 2 objects x 4 poses: shards of 3, 3 and 2 poses.
    let args = [
        "--objects",
        "drill,bowl",
        "--poses",
        "4",
        "--seed",
        "11",
        "--methods",
        "random,heuristic,oracle",
        "--oracle-depth",
        "1",
    ];
    let (whole, merged) = run_whole_and_shards(&dir, "evaluate", &args);
    let load = |d: &Path| ResultsFile::load(d.join("results.json")).unwrap();
    let parts: Vec<ResultsFile> = (0..SHARDS)
        .map(|k| load(&dir.join(format!("shard_{k}"))))
        .collect();
    let (a, b) = (load(&whole), load(&merged));
    assert!(!a.report.starts.is_empty());
    assert!(
        parts
            .iter()
            .all(|p| p.shard.is_some() && p.report.starts.len() < a.report.starts.len()),
        "every shard runs a part of the starts"
    );
    assert_eq!(b.shard, None);
    assert_eq!(
        results_without_wall_clock(&a),
        results_without_wall_clock(&b),
        "the results differ beyond {RESULTS_WALL_CLOCK:?}"
    );
    assert!(
        bytes(whole.join("results.csv")) == bytes(merged.join("results.csv")),
        "results.csv differs"
    );
}
