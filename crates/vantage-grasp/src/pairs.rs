use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::Vector3;
use vantage_core::Point;

use crate::quality::quality_from_cosines;
use vantage_perception::PointGrid;

use crate::{GraspError, GraspParams};

/// A contact pair and its antipodal quality.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoredPair {
    /// Index of the first contact (`a < b`).
    pub a: usize,
    /// Index of the second contact.
    pub b: usize,
    /// [`pair_quality`](crate::pair_quality) of the pair, degrees.
    pub quality: f32,
}

/// What [`score_pairs`] found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PairScores {
    /// The best pairs at or above `quality_threshold`, best first, at most
    /// `max_candidates` of them (ties in a fixed, input-dependent order).
    pub best: Vec<ScoredPair>,
    /// The best pair of all, whatever its quality; `None` when no pair is in the
    /// width range.
    pub best_overall: Option<ScoredPair>,
    /// Pairs in the width range `[min_width, opening - 2 * finger_clearance]`.
    pub pairs_scored: usize,
}

/// Scores every pair of oriented points between `params.min_width` and
/// `params.max_width()` apart with the antipodal metric, visiting only nearby pairs
/// through a uniform grid ([`vantage_perception::PointGrid::for_each_pair_within`]),
/// and keeps the best.
///
/// Normals need not be unit length; points with a non-finite coordinate or a zero or
/// non-finite normal take part in no pair.
///
/// ```
/// use nalgebra::Vector3;
/// use vantage_core::Point;
/// use vantage_grasp::{GraspParams, score_pairs};
/// let points = [Point::new(0.0, 0.0, 0.0), Point::new(0.04, 0.0, 0.0), Point::new(0.0, 0.03, 0.0)];
/// let normals = [-Vector3::x(), Vector3::x(), Vector3::y()];
/// let scores = score_pairs(&points, &normals, &GraspParams::default()).unwrap();
/// assert_eq!(scores.pairs_scored, 3);
/// assert_eq!((scores.best.len(), scores.best[0].a, scores.best[0].b), (1, 0, 1));
/// ```
pub fn score_pairs(
    points: &[Point],
    normals: &[Vector3<f32>],
    params: &GraspParams,
) -> Result<PairScores, GraspError> {
    params.validate()?;
    if points.len() != normals.len() {
        return Err(GraspError::LengthMismatch {
            points: points.len(),
            normals: normals.len(),
        });
    }
    let mut kept = Vec::with_capacity(points.len());
    let (mut kept_points, mut kept_normals) = (Vec::new(), Vec::new());
    for (i, (p, n)) in points.iter().zip(normals).enumerate() {
        let len = n.norm();
        if p.iter().all(|c| c.is_finite()) && len.is_finite() && len > 0.0 {
            kept.push(i);
            kept_points.push(*p);
            kept_normals.push(n / len);
        }
    }
    let mut scores = score_unit_pairs(&kept_points, &kept_normals, params)?;
    let remap = |s: &mut ScoredPair| (s.a, s.b) = (kept[s.a], kept[s.b]);
    scores.best.iter_mut().for_each(remap);
    scores.best_overall.iter_mut().for_each(remap);
    Ok(scores)
}

/// [`score_pairs`] for finite points with unit normals and valid `params`.
///
/// # Errors
/// [`GraspError::Perception`] only beyond `u32::MAX` points (the grid's limit).
pub(crate) fn score_unit_pairs(
    points: &[Point],
    normals: &[Vector3<f32>],
    params: &GraspParams,
) -> Result<PairScores, GraspError> {
    // Heap entries order by quality (the bit pattern of a non-negative float orders
    // like its value), then by indices: a min-heap of the best `max_candidates`.
    type Entry = Reverse<(u32, u32, u32)>;
    let (min_w, max_w) = (params.min_width, params.max_width());
    let (min2, max2) = (min_w * min_w, max_w * max_w);
    let threshold = params.quality_threshold;
    // Cells of half the widest pair: a query box then spans 4-5 cells per axis and
    // holds few points beyond the query sphere.
    let grid = PointGrid::new(points, 0.5 * max_w)?;
    let mut heap: BinaryHeap<Entry> = BinaryHeap::with_capacity(params.max_candidates + 1);
    // Best pair so far as (quality, a, b).
    let mut best: Option<(f32, u32, u32)> = None;
    let mut scored = 0usize;
    // A pair can only matter if its quality reaches `gate`; it needs both angles below
    // `180 - gate`, i.e. both |cosines| at least `cos(180 - gate)`. That bound, on
    // squares, lets most pairs skip the square root and the two `acos`.
    let cos_gate = |gate: f32| (180.0 - gate).clamp(0.0, 180.0).to_radians().cos() - 1e-4;
    let mut gate = f32::NEG_INFINITY;
    // `min_cos` squared, negative (always passing) while no bound applies.
    let mut min_cos2 = -1.0f32;
    grid.for_each_pair_within(max_w, |i, j, line| {
        let d2 = line.norm_squared();
        if d2 < min2 || d2 > max2 {
            return;
        }
        scored += 1;
        // The quality is symmetric in the two contacts; `i` is the side that stays the
        // same across consecutive calls.
        let da = line.dot(&normals[i]);
        if da * da < min_cos2 * d2 {
            return;
        }
        let db = line.dot(&normals[j]);
        if db * db < min_cos2 * d2 {
            return;
        }
        let (a, b) = (i.min(j), i.max(j));
        let inv = 1.0 / d2.sqrt();
        let q = quality_from_cosines(da.abs() * inv, db.abs() * inv);
        if best.is_none_or(|(bq, ..)| q > bq) {
            best = Some((q, a as u32, b as u32));
        }
        if q >= threshold {
            let entry = Reverse((q.to_bits(), a as u32, b as u32));
            if heap.len() < params.max_candidates {
                heap.push(entry);
            } else if heap.peek().is_some_and(|worst| entry < *worst) {
                heap.pop();
                heap.push(entry);
            }
        }
        let new_gate = if heap.len() >= params.max_candidates {
            heap.peek()
                .map_or(threshold, |Reverse((bits, ..))| f32::from_bits(*bits))
        } else {
            best.map_or(f32::NEG_INFINITY, |(bq, ..)| bq.min(threshold))
        };
        if new_gate != gate {
            gate = new_gate;
            let c = cos_gate(gate);
            min_cos2 = if c > 0.0 { c * c } else { -1.0 };
        }
    });
    let pair = |q: f32, a: u32, b: u32| ScoredPair {
        a: a as usize,
        b: b as usize,
        quality: q,
    };
    Ok(PairScores {
        best: heap
            .into_sorted_vec()
            .into_iter()
            .map(|Reverse((bits, i, j))| pair(f32::from_bits(bits), i, j))
            .collect(),
        best_overall: best.map(|(q, i, j)| pair(q, i, j)),
        pairs_scored: scored,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pair_quality;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Brute-force reference: every pair, exact quality.
    fn all_pairs(
        points: &[Point],
        normals: &[Vector3<f32>],
        params: &GraspParams,
    ) -> Vec<ScoredPair> {
        let mut out = Vec::new();
        for a in 0..points.len() {
            for b in a + 1..points.len() {
                let d = (points[b] - points[a]).norm();
                if d >= params.min_width && d <= params.max_width() {
                    out.push(ScoredPair {
                        a,
                        b,
                        quality: pair_quality(&points[a], &normals[a], &points[b], &normals[b]),
                    });
                }
            }
        }
        out
    }

    #[test]
    fn randomized_grid_scoring_matches_brute_force() {
        let seed = 0x5eed_0004;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for case in 0..20 {
            let n = rng.random_range(2..300);
            let scale = rng.random_range(0.02..0.2);
            let params = GraspParams {
                max_candidates: rng.random_range(1..50),
                quality_threshold: rng.random_range(100.0..170.0),
                ..Default::default()
            };
            let mut c = || rng.random_range(-scale..scale);
            let points: Vec<Point> = (0..n).map(|_| Point::new(c(), c(), c())).collect();
            let normals: Vec<Vector3<f32>> = (0..n).map(|_| Vector3::new(c(), c(), c())).collect();
            let ctx = format!("seed {seed} case {case}: n {n} scale {scale} params {params:?}");
            let got = score_pairs(&points, &normals, &params).unwrap();
            let mut want = all_pairs(&points, &normals, &params);
            assert_eq!(got.pairs_scored, want.len(), "{ctx}");
            want.sort_by(|x, y| y.quality.total_cmp(&x.quality));
            let top = want.first().map_or(0.0, |p| p.quality);
            assert!(
                got.best_overall
                    .is_some_and(|p| (p.quality - top).abs() < 0.01)
                    || want.is_empty(),
                "{ctx}"
            );
            let above: Vec<_> = want
                .iter()
                .filter(|p| p.quality >= params.quality_threshold)
                .collect();
            // Allow a quality within float noise of the threshold to fall either way.
            let expected = above.len().min(params.max_candidates);
            assert!(
                got.best.len().abs_diff(expected) <= 1,
                "{ctx}: {} vs {expected}",
                got.best.len()
            );
            for (k, p) in got.best.iter().enumerate() {
                let exact = pair_quality(&points[p.a], &normals[p.a], &points[p.b], &normals[p.b]);
                assert!(
                    (exact - p.quality).abs() < 0.01 && p.a < p.b,
                    "{ctx}: {p:?} exact {exact}"
                );
                if let Some(w) = want.get(k) {
                    assert!(
                        (w.quality - p.quality).abs() < 0.01,
                        "{ctx}: rank {k}: {p:?} vs {w:?}"
                    );
                }
                if k > 0 {
                    assert!(
                        got.best[k - 1].quality >= p.quality,
                        "{ctx}: not sorted at {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_faces_of_a_thin_rim_pair_up_by_default() {
        // The two faces of a 4 mm wall as their voxel centroids can be: 3 mm apart, one
        // of them a little off the other's normal (atan(0.5 / 3) = 9.5 degrees).
        let points = [Point::new(0.0, 0.0, 0.05), Point::new(0.003, 0.0005, 0.05)];
        let normals = [-Vector3::x(), Vector3::x()];
        let scores = score_pairs(&points, &normals, &GraspParams::default()).unwrap();
        assert_eq!(scores.pairs_scored, 1);
        let best = scores.best.first().expect("a good pair");
        assert!(best.quality > 160.0 && best.quality < 162.0, "{best:?}");
        // Closer than the minimum width: one face sampled twice, not a pair.
        let twice = [points[0], Point::new(0.0015, 0.0, 0.05)];
        let scores = score_pairs(&twice, &normals, &GraspParams::default()).unwrap();
        assert_eq!((scores.pairs_scored, scores.best.len()), (0, 0));
    }

    #[test]
    fn bad_inputs_are_rejected_or_skipped() {
        let p = GraspParams::default();
        let pts = [
            Point::origin(),
            Point::new(0.03, 0.0, 0.0),
            Point::new(0.0, 0.03, 0.0),
        ];
        assert!(matches!(
            score_pairs(&pts, &[Vector3::x()], &p),
            Err(GraspError::LengthMismatch {
                points: 3,
                normals: 1
            })
        ));
        let normals = [Vector3::x(), Vector3::x(), Vector3::new(f32::NAN, 0.0, 0.0)];
        let s = score_pairs(&pts, &normals, &p).unwrap();
        assert_eq!(s.pairs_scored, 1);
        assert_eq!(
            s.best.iter().map(|s| (s.a, s.b)).collect::<Vec<_>>(),
            vec![(0, 1)]
        );
    }
}
