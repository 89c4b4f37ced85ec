//! Perception: voxel fusion, table removal, normals, unexplored region and the HAF state.
//!
//! Every function here is a plain library call on [`vantage_core::Cloud`]s and point
//! slices (finite `f32` points, metres). The world frame has the table top at z = 0,
//! z up. Nothing here allocates per point in a hot loop or uses a hash map: spatial
//! structures are flat sorted arrays and uniform grids.

mod error;
mod voxel;

pub use error::PerceptionError;
pub use voxel::{DEFAULT_VOXEL, Fusion, voxel_downsample};
