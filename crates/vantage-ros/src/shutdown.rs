//! Clean shutdown on SIGINT / SIGTERM.

/// Which signal ended the wait.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT (Ctrl-C).
    Interrupt,
    /// SIGTERM (`kill`, launch scripts, containers).
    Terminate,
}

/// Resolves on the first SIGINT or SIGTERM; nodes `select!` on it next to their work and
/// then drop their `NodeHandle` (which stops the spinner and unregisters the node).
///
/// Installing the handlers fails only if the process cannot register signal handlers.
pub async fn shutdown_signal() -> std::io::Result<Signal> {
    use tokio::signal::unix::{SignalKind, signal};
    let mut term = signal(SignalKind::terminate())?;
    let mut int = signal(SignalKind::interrupt())?;
    tokio::select! {
        _ = int.recv() => Ok(Signal::Interrupt),
        _ = term.recv() => Ok(Signal::Terminate),
    }
}
