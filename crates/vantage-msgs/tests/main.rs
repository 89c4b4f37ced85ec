//! The message types' integration tests, one test binary: CDR, the ROS interface
//! definitions, and PointCloud2 encoding.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a test reports a failure by panicking with its message"
)]

mod cdr;
mod definitions;
mod pointcloud;
