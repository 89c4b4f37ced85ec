//! The BFS oracle: the fewest steps to a good grasp from a start, by brute force.

use vantage_core::Direction;
use vantage_sim::{Robot, Viewsphere};

use crate::branch::{next_target, view};
use crate::{EpisodeError, SimIo, ViewTarget};

/// What the oracle found from one start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OracleResult {
    /// The fewest steps to a good grasp, `None` if none within the depth limit.
    pub steps: Option<u32>,
    /// Views rendered and synthesized (the oracle's cost).
    pub views: u64,
}

/// Breadth-first search over the 8 directions from `start` (whose view `io` has not
/// yet fused), stopping at the first view with a good grasp.
///
/// Every node is the whole fused state after its path (fusion depends on the path,
/// so this is a tree of up to 8^depth leaves, not a graph). Directions are expanded
/// in index order, so the result is deterministic. The cost is bounded by
/// `max_depth`: at most 8 + 64 + ... + 8^max_depth views (584 for depth 3), and at
/// most 8^(max_depth - 1) fused states held at once. A start whose fewest steps
/// exceed `max_depth` is reported as `None`, so beyond `max_depth` the oracle's
/// success rate is a lower bound.
///
/// ```no_run
/// use std::sync::Arc;
/// use vantage_episode::{EpisodeConfig, SimIo, ViewTarget, bfs_oracle};
/// let robot = Arc::new(vantage_sim::Robot::default_arm());
/// let config = EpisodeConfig::default();
/// let (io, sphere, (viewpoint, joints)) = SimIo::sample("drill", 3, robot.clone(), &config).unwrap();
/// let start = ViewTarget { viewpoint, joints, direction: None, step_index: 0 };
/// let r = bfs_oracle(io, &robot, &sphere, start, config.episode.step_deg.to_radians(), 3).unwrap();
/// println!("fewest steps: {:?} ({} views)", r.steps, r.views);
/// ```
pub fn bfs_oracle(
    mut io: SimIo,
    robot: &Robot,
    sphere: &Viewsphere,
    start: ViewTarget,
    step_rad: f64,
    max_depth: u32,
) -> Result<OracleResult, EpisodeError> {
    let (_, outcome) = view(&mut io, &start)?;
    let mut views = 1;
    if outcome.success {
        return Ok(OracleResult {
            steps: Some(0),
            views,
        });
    }
    let mut frontier = vec![(io, start)];
    for depth in 1..=max_depth {
        let last = depth == max_depth;
        let mut next = Vec::new();
        for (io, at) in &frontier {
            for dir in Direction::ALL {
                let Some(target) = next_target(robot, sphere, at, dir, step_rad) else {
                    continue;
                };
                let mut child = io.clone();
                let (_, outcome) = view(&mut child, &target)?;
                views += 1;
                if outcome.success {
                    return Ok(OracleResult {
                        steps: Some(depth),
                        views,
                    });
                }
                if !last {
                    next.push((child, target));
                }
            }
        }
        frontier = next;
    }
    Ok(OracleResult { steps: None, views })
}
