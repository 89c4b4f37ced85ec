//! The command line's integration tests, one test binary: sharded runs and a user's
//! own mesh.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a test reports a failure by panicking with its message"
)]

mod shard_merge;
mod user_mesh;
