//! The episode loop's integration tests, one test binary: in-process episodes, the
//! external policy, no-revisit, the oracle's pruning, the protocol's reproduction and
//! the noisy camera. Each module is one subject.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a test reports a failure by panicking with its message"
)]

mod camera_noise;
mod episode;
mod external_policy;
mod no_revisit;
mod oracle_pruning;
mod protocol_reproduction;
