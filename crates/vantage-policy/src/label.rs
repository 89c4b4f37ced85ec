//! Label assignment for automatically generated training samples (the paper's
//! Appendix A).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vantage_core::Direction;

/// What exploring from one sample's viewpoint in one first direction achieved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirectionOutcome {
    /// The fewest steps (counting the first step in this direction) after which a
    /// good grasp was found, `None` if none was found within the step limit.
    pub steps: Option<u32>,
    /// The quality of that grasp, or the best quality seen if none was good.
    pub quality: f32,
}

/// The label of a sample: the direction that reaches a good grasp in the fewest
/// steps.
///
/// - A direction that never reached a good grasp, or reached one only after more
///   than `step_limit` steps, counts as `step_limit + 1` steps: it loses to every
///   direction that reached one, and when no direction did the label falls to the
///   best quality seen.
/// - Ties in steps are broken by the higher quality (a NaN quality counts as the
///   lowest).
/// - Directions still tied (the same steps and exactly the same quality) are drawn
///   from uniformly with `ChaCha8Rng::seed_from_u64(tie_seed)` (datagen passes the
///   sample's seed), so the label is deterministic but does not favour an index.
///   Exact ties are common: refined contacts of a prism's opposite faces score
///   exactly 180 from several directions, and taking the lowest index sent those
///   samples to N.
///
/// ```
/// use vantage_policy::{Direction, DirectionOutcome, assign_label};
/// let miss = DirectionOutcome { steps: None, quality: 0.2 };
/// let mut outcomes = [miss; 8];
/// outcomes[Direction::E.index()] = DirectionOutcome { steps: Some(3), quality: 0.9 };
/// outcomes[Direction::S.index()] = DirectionOutcome { steps: Some(2), quality: 0.7 };
/// assert_eq!(assign_label(&outcomes, 5, 0), Direction::S);
/// ```
pub fn assign_label(outcomes: &[DirectionOutcome; 8], step_limit: u32, tie_seed: u64) -> Direction {
    let unreached = step_limit.saturating_add(1);
    let key = |o: &DirectionOutcome| {
        let steps = o.steps.map_or(unreached, |s| s.min(unreached));
        let quality = if o.quality.is_nan() {
            f32::NEG_INFINITY
        } else {
            o.quality
        };
        (steps, quality)
    };
    let keys = outcomes.map(|o| key(&o));
    let better = |k: (u32, f32), than: (u32, f32)| k.0 < than.0 || (k.0 == than.0 && k.1 > than.1);
    let best = keys
        .iter()
        .fold(keys[0], |b, &k| if better(k, b) { k } else { b });
    let tied: Vec<usize> = (0..8).filter(|&i| keys[i] == best).collect();
    let pick = match tied.len() {
        1 => tied[0],
        n => tied[ChaCha8Rng::seed_from_u64(tie_seed).random_range(0..n)],
    };
    Direction::ALL[pick]
}

#[cfg(test)]
mod tests {
    use super::*;

    const MISS: DirectionOutcome = DirectionOutcome {
        steps: None,
        quality: 0.1,
    };

    fn with(entries: &[(Direction, Option<u32>, f32)]) -> [DirectionOutcome; 8] {
        let mut o = [MISS; 8];
        for &(d, steps, quality) in entries {
            o[d.index()] = DirectionOutcome { steps, quality };
        }
        o
    }

    #[test]
    fn fewest_steps_wins_over_quality() {
        let o = with(&[
            (Direction::NW, Some(4), 0.99),
            (Direction::SE, Some(1), 0.61),
        ]);
        assert_eq!(assign_label(&o, 5, 0), Direction::SE);
    }

    #[test]
    fn equal_steps_tie_broken_by_quality() {
        let o = with(&[
            (Direction::N, Some(2), 0.7),
            (Direction::W, Some(2), 0.95),
            (Direction::E, Some(2), 0.8),
        ]);
        assert_eq!(assign_label(&o, 5, 0), Direction::W);
    }

    #[test]
    fn full_ties_are_drawn_from_by_the_seed() {
        let o = with(&[
            (Direction::E, Some(2), 0.8),
            (Direction::SW, Some(2), 0.8),
            (Direction::N, Some(2), 0.7),
        ]);
        let mut counts = [0usize; 8];
        for seed in 0..400 {
            let label = assign_label(&o, 5, seed);
            assert_eq!(label, assign_label(&o, 5, seed), "seed {seed}");
            counts[label.index()] += 1;
        }
        // Only the two tied directions, each about half of the time.
        let (e, sw) = (counts[Direction::E.index()], counts[Direction::SW.index()]);
        assert_eq!(e + sw, 400, "{counts:?}");
        assert!((150..=250).contains(&e), "{counts:?}");
        // All identical: any of the 8, depending on the seed.
        let all: std::collections::HashSet<_> = (0..200)
            .map(|seed| assign_label(&[MISS; 8], 5, seed))
            .collect();
        assert_eq!(all.len(), 8);
    }

    #[test]
    fn none_reached_takes_best_quality_seen() {
        let o = with(&[(Direction::S, None, 0.4), (Direction::NE, None, 0.45)]);
        assert_eq!(assign_label(&o, 5, 0), Direction::NE);
    }

    #[test]
    fn reached_beats_unreached_even_with_lower_quality() {
        let o = with(&[(Direction::S, None, 0.9), (Direction::W, Some(5), 0.6)]);
        assert_eq!(assign_label(&o, 5, 0), Direction::W);
    }

    #[test]
    fn steps_beyond_limit_count_as_unreached() {
        // Reached only after 7 steps with a limit of 5: same as not reached, so the
        // higher quality of the unreached S wins.
        let o = with(&[(Direction::S, None, 0.5), (Direction::W, Some(7), 0.4)]);
        assert_eq!(assign_label(&o, 5, 0), Direction::S);
    }

    #[test]
    fn nan_quality_ranks_lowest() {
        let o = with(&[
            (Direction::N, Some(1), f32::NAN),
            (Direction::E, Some(1), 0.3),
        ]);
        assert_eq!(assign_label(&o, 5, 0), Direction::E);
    }
}
