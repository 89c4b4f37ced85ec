//! Out-of-process policies: any program that answers the line-based JSON protocol
//! [`PROTOCOL`] on its stdin/stdout decides the next direction (docs/POLICY_PROTOCOL.md).
//!
//! One program runs per episode: it is started at the episode's first decision,
//! gets one request line per decision and must print one answer line
//! (`{"direction": "W"}`) within the timeout. It is killed when the episode ends
//! ([`Policy::reset`] or drop). Its stderr is kept (the last
//! [`STDERR_TAIL`] bytes) for the error message when it fails.

use std::fmt;
use std::fs;
use std::io::{self, BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use vantage_core::{Direction, ParseDirectionError, Pose, write_ply};

use crate::policy::{Decision, Policy, ViewGeometry};

/// Name and version of the request/answer protocol, sent in every request.
pub const PROTOCOL: &str = "vantage-policy/1";

/// The prefix of an external policy spec: `ext:python3 my_policy.py`.
pub const EXTERNAL_PREFIX: &str = "ext:";

/// How long a program may take to answer one request (its start-up included).
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(30);

/// Bytes of the program's stderr kept for error messages.
pub const STDERR_TAIL: usize = 2000;

/// How long an exited program's status is waited for after its stdout closed.
const EXIT_GRACE: Duration = Duration::from_secs(1);

/// A program and its arguments (no shell: the words of the spec, split on
/// whitespace).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExternalCommand {
    /// The program (looked up on `PATH` unless it is a path).
    pub program: String,
    /// Its arguments.
    pub args: Vec<String>,
}

impl ExternalCommand {
    /// A command from its words; `None` for an empty command.
    ///
    /// ```
    /// use vantage_policy::ExternalCommand;
    /// let c = ExternalCommand::parse(" python3  policies/external/heuristic.py ").unwrap();
    /// assert_eq!((c.program.as_str(), c.args.len()), ("python3", 1));
    /// assert_eq!(c.to_string(), "python3 policies/external/heuristic.py");
    /// assert!(ExternalCommand::parse("  ").is_none());
    /// ```
    pub fn parse(command: &str) -> Option<Self> {
        let mut words = command.split_whitespace().map(str::to_string);
        let program = words.next()?;
        Some(Self {
            program,
            args: words.collect(),
        })
    }
}

impl fmt::Display for ExternalCommand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.program)?;
        for a in &self.args {
            write!(f, " {a}")?;
        }
        Ok(())
    }
}

/// Where a decision failed: the command, the episode's seed and the step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct At {
    /// The command.
    pub command: String,
    /// The episode's seed ([`Policy::reset`]).
    pub seed: u64,
    /// The step being decided (0 = the first step).
    pub step: usize,
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "external policy `{}` (seed {}, step {})",
            self.command, self.seed, self.step
        )
    }
}

/// Why a policy could not decide. Only external programs fail; the built-in
/// policies always decide.
#[derive(Debug, thiserror::Error)]
pub enum DecideError {
    /// The program could not be started.
    #[error("{at}: cannot start the program")]
    Spawn {
        /// Where.
        at: At,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// The fused clouds could not be written for the program.
    #[error("{at}: writing the clouds to {}", path.display())]
    Clouds {
        /// Where.
        at: At,
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
    /// The request could not be sent (the program is running but its stdin failed).
    #[error("{at}: sending the request")]
    Send {
        /// Where.
        at: At,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
    /// The program exited (or closed its stdout) without answering.
    #[error(
        "{at}: the program exited without answering ({status}){}",
        stderr_suffix(stderr)
    )]
    Exited {
        /// Where.
        at: At,
        /// Its exit status, or what is known of it.
        status: String,
        /// The tail of its stderr.
        stderr: String,
    },
    /// No answer within the timeout (the program is killed).
    #[error("{at}: no answer within {seconds} s{}", stderr_suffix(stderr))]
    Timeout {
        /// Where.
        at: At,
        /// The timeout.
        seconds: f64,
        /// The tail of its stderr.
        stderr: String,
    },
    /// The answer line is not `{"direction": "<name>"}`.
    #[error("{at}: answer {line:?} is not {{\"direction\": \"<N|NW|W|SW|S|SE|E|NE>\"}}")]
    BadAnswer {
        /// Where.
        at: At,
        /// The line printed.
        line: String,
        /// What is wrong with it.
        #[source]
        source: serde_json::Error,
    },
    /// The answer names no direction.
    #[error("{at}: answer {line:?}")]
    BadDirection {
        /// Where.
        at: At,
        /// The line printed.
        line: String,
        /// The unknown name.
        #[source]
        source: ParseDirectionError,
    },
}

fn stderr_suffix(stderr: &str) -> String {
    let s = stderr.trim();
    if s.is_empty() {
        String::new()
    } else {
        format!("; its stderr ends with: {s}")
    }
}

/// A camera pose in a request: world <- camera optical frame (z forward, x right,
/// y down), metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
struct CameraPose {
    position: [f64; 3],
    quaternion_xyzw: [f64; 4],
}

impl From<&Pose> for CameraPose {
    fn from(p: &Pose) -> Self {
        let t = p.translation.vector;
        let q = p.rotation.coords;
        Self {
            position: [t.x, t.y, t.z],
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
        }
    }
}

/// The PLY files of one view's fused clouds (world frame).
#[derive(Debug, Clone, PartialEq, Serialize)]
struct CloudFiles {
    object: PathBuf,
    unexplored: PathBuf,
}

/// What [`Policy::observe`] saw of the current view.
#[derive(Debug, Clone, PartialEq)]
struct ViewData {
    camera: CameraPose,
    candidates: [Option<CameraPose>; 8],
    clouds: CloudFiles,
}

/// One earlier decision of the episode, as sent in `history`.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct HistoryEntry {
    step: usize,
    relative_viewpoint: [f32; 2],
    camera: Option<CameraPose>,
    clouds: Option<CloudFiles>,
    answered: Direction,
    taken: Option<Direction>,
}

/// One request line.
#[derive(Serialize)]
struct Request<'a> {
    protocol: &'static str,
    seed: u64,
    step: usize,
    state: &'a [f32],
    previous: Option<Direction>,
    allowed: Vec<Direction>,
    camera: Option<CameraPose>,
    candidates: Option<[Option<CameraPose>; 8]>,
    clouds: Option<&'a CloudFiles>,
    history: &'a [HistoryEntry],
}

/// One answer line (other keys are ignored).
#[derive(Deserialize)]
struct Answer {
    direction: String,
}

/// A temporary directory, removed on drop.
#[derive(Debug)]
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> io::Result<Self> {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("vantage-ext-policy-{}-{n}", std::process::id()));
        fs::create_dir_all(&dir)?;
        Ok(Self(dir))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// The running program: killed (and waited for) on drop.
struct Running {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<io::Result<String>>,
    stderr: Arc<Mutex<String>>,
    /// The thread filling `stderr`: finished once the program's stderr is closed.
    stderr_reader: thread::JoinHandle<()>,
}

impl Running {
    fn spawn(command: &ExternalCommand) -> io::Result<Self> {
        let mut child = Command::new(&command.program)
            .args(&command.args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()?;
        let (Some(stdin), Some(stdout), Some(mut err)) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take())
        else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(io::Error::other("the program's stdio pipes are missing"));
        };
        let (tx, lines) = channel();
        thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let tail = Arc::clone(&stderr);
        let stderr_reader = thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = err.read(&mut buf) {
                if n == 0 {
                    break;
                }
                let Ok(mut t) = tail.lock() else { break };
                t.push_str(&String::from_utf8_lossy(&buf[..n]));
                if t.len() > STDERR_TAIL {
                    let mut cut = t.len() - STDERR_TAIL;
                    while !t.is_char_boundary(cut) {
                        cut += 1;
                    }
                    t.drain(..cut);
                }
            }
        });
        Ok(Self {
            child,
            stdin,
            lines,
            stderr,
            stderr_reader,
        })
    }

    fn stderr_tail(&self) -> String {
        self.stderr.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// The exit status once the program has exited (waiting up to [`EXIT_GRACE`]);
    /// `None` if it is still running then.
    fn wait_exit(&mut self) -> Option<Result<ExitStatus, io::Error>> {
        let t0 = Instant::now();
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) => return Some(Ok(status)),
                Ok(None) if t0.elapsed() < EXIT_GRACE => thread::sleep(Duration::from_millis(10)),
                Ok(None) => return None,
                Err(e) => return Some(Err(e)),
            }
        }
    }

    /// The error of a program that exited (or closed its stdout) without answering:
    /// its status and, once its stderr is read to the end (up to [`EXIT_GRACE`]; the
    /// reader thread may still hold the last bytes when the exit is seen), its tail.
    fn exited(&mut self, at: At) -> DecideError {
        let status = match self.wait_exit() {
            Some(Ok(status)) => status.to_string(),
            Some(Err(e)) => format!("status unknown: {e}"),
            None => "still running, but its stdout is closed".into(),
        };
        let t0 = Instant::now();
        while !self.stderr_reader.is_finished() && t0.elapsed() < EXIT_GRACE {
            thread::sleep(Duration::from_millis(5));
        }
        DecideError::Exited {
            status,
            stderr: self.stderr_tail(),
            at,
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A policy run by an external program over [`PROTOCOL`] (see the module docs).
///
/// Each request carries the 52-number state, the step index, the previous direction
/// taken, the directions whose step stays within the viewsphere's polar limit
/// (`allowed`), the current camera pose and the candidate poses one step away, the
/// fused object and unexplored clouds of the view as PLY files (world frame, in a
/// temporary directory removed at the end of the episode), and the history of the
/// episode's earlier decisions. A step the arm cannot reach is replaced by the
/// episode loop's rule, exactly as for the built-in policies; the next request's
/// `previous` and the history's `taken` show the replacement.
///
/// A program that cannot be started, exits, hangs past the timeout or prints
/// anything but an answer line makes [`Policy::try_decide`] fail with that reason
/// (the program is killed; the episode loop ends the episode with the error).
pub struct ExternalPolicy {
    command: ExternalCommand,
    name: String,
    timeout: Duration,
    seed: u64,
    running: Option<Running>,
    dir: Option<TempDir>,
    view: Option<ViewData>,
    history: Vec<HistoryEntry>,
    failure: Option<DecideError>,
    /// The directions not leading back to an observed viewpoint, while a
    /// [`Policy::try_decide_fresh`] is asking.
    fresh: Option<[bool; 8]>,
}

impl ExternalPolicy {
    /// A policy running `command`, with [`DEFAULT_TIMEOUT`]. Nothing is started yet.
    pub fn new(command: ExternalCommand) -> Self {
        let name = format!("{EXTERNAL_PREFIX}{command}");
        Self {
            command,
            name,
            timeout: DEFAULT_TIMEOUT,
            seed: 0,
            running: None,
            dir: None,
            view: None,
            history: Vec::new(),
            failure: None,
            fresh: None,
        }
    }

    /// The same policy with another per-request timeout.
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    fn at(&self, step: usize) -> At {
        At {
            command: self.command.to_string(),
            seed: self.seed,
            step,
        }
    }

    fn write_clouds(&mut self, view: &ViewGeometry<'_>) -> Result<CloudFiles, DecideError> {
        let step = self.history.len();
        let at = self.at(step);
        let fail = |path: &Path, source| DecideError::Clouds {
            at: at.clone(),
            path: path.to_path_buf(),
            source,
        };
        if self.dir.is_none() {
            self.dir = Some(TempDir::new().map_err(|e| fail(&std::env::temp_dir(), e))?);
        }
        let dir = self.dir.as_ref().map(|d| d.0.clone()).unwrap_or_default();
        let files = CloudFiles {
            object: dir.join(format!("view{step}_object.ply")),
            unexplored: dir.join(format!("view{step}_unexplored.ply")),
        };
        for (path, cloud) in [
            (&files.object, view.object),
            (&files.unexplored, view.unexplored),
        ] {
            fs::File::create(path)
                .and_then(|f| write_ply(f, &cloud.points))
                .map_err(|e| fail(path, e))?;
        }
        Ok(files)
    }

    /// Sends one request and reads the answer line.
    fn ask(&mut self, ctx: &Decision<'_>) -> Result<Direction, DecideError> {
        let step = ctx.step_index;
        let at = self.at(step);
        let timeout = self.timeout;
        let running =
            match &mut self.running {
                Some(running) => running,
                idle => idle.insert(Running::spawn(&self.command).map_err(|source| {
                    DecideError::Spawn {
                        at: at.clone(),
                        source,
                    }
                })?),
            };
        if let Some(last) = self.history.last_mut() {
            last.taken = ctx.previous;
        }
        let fresh = self.fresh.unwrap_or([true; 8]);
        let allowed = Direction::ALL
            .into_iter()
            .filter(|d| fresh[d.index()])
            .filter(|d| {
                self.view
                    .as_ref()
                    .is_none_or(|v| v.candidates[d.index()].is_some())
            })
            .collect();
        let request = Request {
            protocol: PROTOCOL,
            seed: self.seed,
            step,
            state: ctx.state,
            previous: ctx.previous,
            allowed,
            camera: self.view.as_ref().map(|v| v.camera),
            candidates: self.view.as_ref().map(|v| v.candidates),
            clouds: self.view.as_ref().map(|v| &v.clouds),
            history: &self.history,
        };
        // Strings, numbers and arrays only (no maps with non-string keys): it cannot fail.
        #[allow(clippy::expect_used, reason = "serializing a Request cannot fail")]
        let line = serde_json::to_string(&request).expect("a request always serializes");
        let sent = writeln!(running.stdin, "{line}").and_then(|()| running.stdin.flush());
        // A program that has exited closes its stdin before the exit can be seen, so a
        // failed send waits for the exit (regression: under load, a program that exited
        // at once was reported as a failed send, without its status and stderr).
        if let Err(source) = sent {
            if running.wait_exit().is_some() {
                return Err(running.exited(at));
            }
            return Err(DecideError::Send { at, source });
        }
        let answer = match running.lines.recv_timeout(timeout) {
            Ok(Ok(line)) => line,
            Ok(Err(_)) | Err(RecvTimeoutError::Disconnected) => {
                return Err(running.exited(at));
            }
            Err(RecvTimeoutError::Timeout) => {
                return Err(DecideError::Timeout {
                    seconds: timeout.as_secs_f64(),
                    stderr: running.stderr_tail(),
                    at,
                });
            }
        };
        let parsed: Answer =
            serde_json::from_str(&answer).map_err(|source| DecideError::BadAnswer {
                at: at.clone(),
                line: answer.clone(),
                source,
            })?;
        let direction =
            parsed
                .direction
                .parse::<Direction>()
                .map_err(|source| DecideError::BadDirection {
                    at,
                    line: answer.clone(),
                    source,
                })?;
        let view = self.view.take();
        self.history.push(HistoryEntry {
            step,
            relative_viewpoint: [
                ctx.state[crate::STATE_LEN - 2],
                ctx.state[crate::STATE_LEN - 1],
            ],
            camera: view.as_ref().map(|v| v.camera),
            clouds: view.map(|v| v.clouds),
            answered: direction,
            taken: None,
        });
        Ok(direction)
    }

    /// Ends the program of the episode and forgets its data.
    fn stop(&mut self) {
        self.running = None;
        self.dir = None;
        self.view = None;
        self.history.clear();
        self.failure = None;
    }
}

impl fmt::Debug for ExternalPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ExternalPolicy")
            .field("command", &self.command)
            .field("timeout", &self.timeout)
            .field("running", &self.running.is_some())
            .finish_non_exhaustive()
    }
}

impl Policy for ExternalPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    /// Kills the previous episode's program (if any); the next decision starts a
    /// new one.
    fn reset(&mut self, seed: u64) {
        self.stop();
        self.seed = seed;
    }

    fn wants_geometry(&self) -> bool {
        true
    }

    fn observe(&mut self, view: &ViewGeometry<'_>) {
        if self.failure.is_some() {
            return;
        }
        match self.write_clouds(view) {
            Ok(clouds) => {
                self.view = Some(ViewData {
                    camera: CameraPose::from(&view.camera),
                    candidates: view.candidates.map(|c| c.as_ref().map(CameraPose::from)),
                    clouds,
                });
            }
            Err(e) => self.failure = Some(e),
        }
    }

    /// [`Policy::try_decide`] for callers that cannot handle a failure: on failure
    /// it returns N and keeps the failure for the next [`Policy::try_decide`].
    fn decide(&mut self, ctx: &Decision<'_>) -> Direction {
        match self.try_decide(ctx) {
            Ok(d) => d,
            Err(e) => {
                self.failure = Some(e);
                Direction::N
            }
        }
    }

    /// Sends only the fresh directions as `allowed`; an answer outside them is
    /// replaced by the episode loop.
    fn try_decide_fresh(
        &mut self,
        ctx: &Decision<'_>,
        fresh: &[bool; 8],
    ) -> Result<Direction, DecideError> {
        self.fresh = Some(*fresh);
        let r = self.try_decide(ctx);
        self.fresh = None;
        r
    }

    fn try_decide(&mut self, ctx: &Decision<'_>) -> Result<Direction, DecideError> {
        if let Some(e) = self.failure.take() {
            self.running = None;
            return Err(e);
        }
        let r = self.ask(ctx);
        if r.is_err() {
            // A failed program is not asked again: kill it now.
            self.running = None;
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use vantage_core::{Cloud, Point};

    use super::*;
    use crate::STATE_LEN;

    fn sh(script: &str, args: &[&str]) -> ExternalPolicy {
        let mut all = vec!["-c".to_string(), script.to_string()];
        all.extend(args.iter().map(|a| a.to_string()));
        ExternalPolicy::new(ExternalCommand {
            program: "sh".into(),
            args: all,
        })
        .with_timeout(Duration::from_secs(10))
    }

    fn decide_once(policy: &mut ExternalPolicy) -> Result<Direction, DecideError> {
        let state = [0.25f32; STATE_LEN];
        policy.reset(7);
        policy.try_decide(&Decision {
            state: &state,
            step_index: 0,
            previous: None,
        })
    }

    #[test]
    fn garbage_answer_is_an_error_quoting_the_line() {
        let mut p = sh("read line; echo hello", &[]);
        let err = decide_once(&mut p).unwrap_err();
        assert!(
            matches!(&err, DecideError::BadAnswer { line, .. } if line == "hello"),
            "{err}"
        );
        assert!(err.to_string().contains("seed 7, step 0"), "{err}");
    }

    #[test]
    fn unknown_direction_is_an_error() {
        let mut p = sh(r#"read line; echo '{"direction": "UP"}'"#, &[]);
        let err = decide_once(&mut p).unwrap_err();
        assert!(matches!(err, DecideError::BadDirection { .. }), "{err}");
    }

    #[test]
    fn exit_without_answer_reports_status_and_stderr() {
        let mut p = sh("echo 'no model file' >&2; exit 3", &[]);
        let err = decide_once(&mut p).unwrap_err();
        match &err {
            DecideError::Exited { status, stderr, .. } => {
                assert!(status.contains('3'), "{status}");
                assert!(stderr.contains("no model file"), "{stderr}");
            }
            other => panic!("{other}"),
        }
    }

    /// Regression: a program that closed its stdin and then exited was reported as a
    /// failed send (the write fails before the exit can be seen), without its status
    /// and stderr; seen under load with the program above. Made certain here: the
    /// program answers once, closes its stdin and exits 0.3 s later, and the second
    /// request is written in between (the pause only orders the race: were the write
    /// first, the exit would be seen through stdout instead, and the test would pass).
    #[test]
    fn regression_a_program_exiting_after_closing_stdin_was_a_failed_send() {
        let script = r#"read line; echo '{"direction": "N"}'; exec 0<&-; sleep 0.3; echo 'no model file' >&2; exit 3"#;
        let mut p = sh(script, &[]);
        assert_eq!(decide_once(&mut p).unwrap(), Direction::N);
        std::thread::sleep(Duration::from_millis(100));
        let state = [0.25f32; STATE_LEN];
        let err = p
            .try_decide(&Decision {
                state: &state,
                step_index: 1,
                previous: Some(Direction::N),
            })
            .unwrap_err();
        match &err {
            DecideError::Exited { status, stderr, .. } => {
                assert!(status.contains('3'), "{status}");
                assert!(stderr.contains("no model file"), "{stderr}");
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn a_program_that_does_not_answer_times_out() {
        let mut p = ExternalPolicy::new(ExternalCommand::parse("sleep 30").unwrap())
            .with_timeout(Duration::from_millis(300));
        let t0 = Instant::now();
        let err = decide_once(&mut p).unwrap_err();
        assert!(matches!(err, DecideError::Timeout { .. }), "{err}");
        assert!(t0.elapsed() < Duration::from_secs(5));
        assert!(p.running.is_none(), "a timed-out program is killed");
    }

    #[test]
    fn a_missing_program_cannot_start() {
        let mut p =
            ExternalPolicy::new(ExternalCommand::parse("/nonexistent/vantage-policy").unwrap());
        let err = decide_once(&mut p).unwrap_err();
        assert!(matches!(err, DecideError::Spawn { .. }), "{err}");
    }

    #[test]
    fn the_program_is_killed_at_reset_and_drop() {
        let answer = r#"while read line; do echo '{"direction": "N"}'; done"#;
        let mut p = sh(answer, &[]);
        assert_eq!(decide_once(&mut p).unwrap(), Direction::N);
        let pid = p.running.as_ref().unwrap().child.id();
        let proc_dir = PathBuf::from(format!("/proc/{pid}"));
        assert!(proc_dir.exists());
        p.reset(8);
        assert!(!proc_dir.exists(), "reset kills the episode's program");
        assert_eq!(decide_once(&mut p).unwrap(), Direction::N);
        let pid = p.running.as_ref().unwrap().child.id();
        drop(p);
        assert!(
            !PathBuf::from(format!("/proc/{pid}")).exists(),
            "drop kills it"
        );
    }

    #[test]
    fn request_carries_state_allowed_directions_clouds_and_history() {
        let dir = TempDir::new().unwrap();
        let log = dir.0.join("requests.jsonl");
        // Logs every request, answers W then E.
        let script = r#"read a; printf '%s\n' "$a" >> "$0"; echo '{"direction": "W", "note": 1}'
read b; printf '%s\n' "$b" >> "$0"; echo '{"direction": "E"}'
read c"#;
        let mut p = sh(script, &[log.to_str().unwrap()]);
        p.reset(42);
        let object =
            Cloud::from_points_lossy([Point::new(0.0, 0.0, 0.01), Point::new(0.01, 0.0, 0.02)]);
        let unexplored = Cloud::from_points_lossy([Point::new(0.0, 0.01, 0.03)]);
        let mut candidates = [Some(Pose::identity()); 8];
        candidates[Direction::S.index()] = None;
        let mut state = [0.5f32; STATE_LEN];
        state[STATE_LEN - 2] = 0.1;
        let mut answers = Vec::new();
        let mut cloud_files = Vec::new();
        let mut fresh = [true; 8];
        fresh[Direction::SE.index()] = false;
        for (step, previous) in [(0, None), (1, Some(Direction::SW))] {
            p.observe(&ViewGeometry {
                object: &object,
                unexplored: &unexplored,
                camera: Pose::translation(0.1, 0.2, 0.3),
                candidates: &candidates,
            });
            let files = p.view.as_ref().unwrap().clouds.clone();
            assert!(files.object.exists() && files.unexplored.exists());
            cloud_files.push(files);
            let ctx = Decision {
                state: &state,
                step_index: step,
                previous,
            };
            // The second decision avoids a revisit: SE leads back.
            answers.push(if step == 0 {
                p.try_decide(&ctx).unwrap()
            } else {
                p.try_decide_fresh(&ctx, &fresh).unwrap()
            });
        }
        assert_eq!(answers, [Direction::W, Direction::E]);
        let text = fs::read_to_string(&log).unwrap();
        let requests: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(requests.len(), 2);
        let second = &requests[1];
        assert_eq!(second["protocol"], PROTOCOL);
        assert_eq!(second["seed"], 42);
        assert_eq!(second["step"], 1);
        assert_eq!(second["previous"], "SW");
        assert_eq!(second["state"].as_array().unwrap().len(), STATE_LEN);
        let allowed: Vec<&str> = second["allowed"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_str().unwrap())
            .collect();
        assert_eq!(allowed, ["N", "NW", "W", "SW", "E", "NE"]);
        let first: Vec<&str> = requests[0]["allowed"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_str().unwrap())
            .collect();
        assert_eq!(first, ["N", "NW", "W", "SW", "SE", "E", "NE"]);
        assert!(second["candidates"][Direction::S.index()].is_null());
        assert_eq!(second["camera"]["position"][2], 0.3);
        let object_ply = second["clouds"]["object"].as_str().unwrap();
        let ply = fs::read_to_string(object_ply).unwrap();
        assert!(
            ply.starts_with("ply\n") && ply.contains("element vertex 2"),
            "{ply}"
        );
        // The history: the first decision, answered W, replaced by SW.
        let h = &second["history"][0];
        assert_eq!(
            (
                h["step"].as_u64(),
                h["answered"].as_str(),
                h["taken"].as_str()
            ),
            (Some(0), Some("W"), Some("SW"))
        );
        assert!((h["relative_viewpoint"][0].as_f64().unwrap() - 0.1).abs() < 1e-6);
        p.reset(43);
        for f in &cloud_files {
            assert!(
                !f.object.exists(),
                "the episode's clouds are removed at reset"
            );
        }
    }
}
