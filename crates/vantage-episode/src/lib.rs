//! The viewpoint-optimization episode of Calli et al. (2018), in-process.
//!
//! The loop itself ([`run_loop`]) is generic over its I/O ([`EpisodeIo`]): the
//! in-process runner ([`SimIo`]) renders, fuses and synthesizes by direct calls,
//! and the `viewpoint_policy` node drives the very same loop over DDS. The
//! [`Stitcher`] is the fusion pipeline shared by the in-process runner and the
//! `stitcher` node.

mod config;
mod runner;
mod sim_io;
mod stitch;

pub use config::{EpisodeConfig, LoopConfig, SceneConfig};
pub use runner::{
    EpisodeError, EpisodeIo, EpisodeTrace, Observation, StepRecord, ViewTarget, run_loop,
};
pub use sim_io::{SimIo, run_sim_episode, sample_scene};
pub use stitch::{StitchConfig, StitchError, Stitcher};
