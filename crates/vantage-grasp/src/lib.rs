//! Grasp synthesis: antipodal pair scoring and parallel-gripper collision checks.
//!
//! [`synthesize`] implements the grasp synthesis of Calli et al. (Advanced Robotics
//! 2018): the object cloud is downsampled, normals and curvature are estimated, every
//! nearby pair of flat contact points is scored with the antipodal metric
//! [`pair_quality`] (force-moment balance), and the best pairs are tried, best first,
//! with a parallel gripper ([`Gripper`], sized by [`GripperGeometry`]) at several
//! approach directions until one is free of the object, the table and the unexplored
//! space.
//!
//! Frames: the world has `z` up with the table top at `z = 0`; a grasp pose is
//! world <- TCP, the TCP frame being described on [`GripperGeometry`].
//!
//! The pair search alone is [`score_pairs`]. Downsampling, normal estimation and the
//! neighbour grids are `vantage-perception`'s ([`vantage_perception::voxel_downsample`],
//! [`vantage_perception::estimate_normals`], [`vantage_perception::PointGrid`]).

mod gripper;
mod pairs;
mod params;
mod quality;
mod refine;
mod surface;
mod synthesize;

pub use gripper::Gripper;
pub use pairs::{PairScores, ScoredPair, score_pairs};
pub use params::{GraspParams, GripperGeometry, ParamsError};
pub use quality::pair_quality;
pub use refine::{RefinedPair, refine_pair};
pub use synthesize::{FailReason, Grasp, GraspError, GraspOutcome, synthesize};
