//! The integration tests, one test binary (one link of the node crates and DDS
//! instead of one per file): the nodes as processes over DDS on private domains
//! (episodes, the real-arm path and its simulated controller, robustness, malformed
//! input, isolation), the parameters file, the deploy files, and the nodes' logic
//! chained without DDS. Each module is one subject; the two helper modules are shared
//! by the episode tests.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a test reports a failure by panicking with its message"
)]

mod arm_episode_over_dds;
mod controller_over_dds;
mod deploy_files;
mod episode_over_dds;
mod malformed_input;
mod params_file;
mod pipeline_without_dds;
mod robustness;
mod robustness_clouds;
mod robustness_dds_isolation;
mod robustness_restart;
mod robustness_services;
mod robustness_startup;
mod ros_smoke;
mod same_episode;
