use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::ops::Range;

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
/// through a uniform grid ([`vantage_perception::PointGrid::for_each_pair_slots`]),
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

/// Candidates tested per step of the pair kernel ([`lane`]): a fixed-size, branch-free
/// block that the compiler vectorizes (two SSE registers of `f32`).
const LANES: usize = 8;

/// The contacts in the grid's storage order (see [`PointGrid::order`]) as flat arrays,
/// padded with [`LANES`] zeros so that a block starting at any slot stays in bounds.
struct Slots<'a> {
    ids: &'a [u32],
    /// Coordinates, then normal components.
    columns: [Vec<f32>; 6],
}

/// [`LANES`] consecutive slots' columns (see [`Slots`]).
type Block<'b> = [&'b [f32; LANES]; 6];

impl<'a> Slots<'a> {
    fn new(grid: &'a PointGrid, points: &[Point], normals: &[Vector3<f32>]) -> Self {
        let ids = grid.order();
        let column = |a: usize| -> Vec<f32> {
            ids.iter()
                .map(|&i| {
                    let i = i as usize;
                    if a < 3 {
                        points[i][a]
                    } else {
                        normals[i][a - 3]
                    }
                })
                .chain([0.0; LANES])
                .collect()
        };
        Self {
            ids,
            columns: std::array::from_fn(column),
        }
    }

    /// Point and normal of slot `s`.
    #[inline(always)]
    fn at(&self, s: usize) -> ([f32; 3], [f32; 3]) {
        let c = &self.columns;
        ([c[0][s], c[1][s], c[2][s]], [c[3][s], c[4][s], c[5][s]])
    }

    /// The `count` blocks of [`LANES`] slots from `start` on.
    #[inline(always)]
    fn blocks(&self, start: usize, count: usize) -> impl Iterator<Item = Block<'_>> {
        let column = |a: usize| {
            let column: &[f32] = &self.columns[a];
            column[start..start + count * LANES]
                .as_chunks::<LANES>()
                .0
                .iter()
        };
        let [x, y, z, nx, ny, nz] = [0, 1, 2, 3, 4, 5].map(column);
        x.zip(y)
            .zip(z)
            .zip(nx)
            .zip(ny)
            .zip(nz)
            .map(|(((((x, y), z), nx), ny), nz)| [x, y, z, nx, ny, nz])
    }
}

/// The bounds a pair must pass to reach the exact quality (see [`lane`]).
#[derive(Clone, Copy)]
struct Bounds {
    /// Squared width range.
    min2: f32,
    max2: f32,
    /// `c = cos(180 - gate) - 1e-4`.
    cos_gate: f32,
    /// `2 c`.
    two_cos: f32,
    /// `1 - c^2 - 1e-5`.
    sin2_floor: f32,
}

impl Bounds {
    /// The bounds of the width range `[min_w, max_w]` and `gate`.
    fn new(min_w: f32, max_w: f32, gate: f32) -> Self {
        let b = Self {
            min2: min_w * min_w,
            max2: max_w * max_w,
            cos_gate: 0.0,
            two_cos: 0.0,
            sin2_floor: 0.0,
        };
        b.with_gate(gate)
    }

    /// The same width range with `gate`.
    fn with_gate(self, gate: f32) -> Self {
        let c = (180.0 - gate).clamp(0.0, 180.0).to_radians().cos() - 1e-4;
        Self {
            cos_gate: c,
            two_cos: 2.0 * c,
            sin2_floor: 1.0 - c * c - 1e-5,
            ..self
        }
    }
}

/// One candidate pair `(s, t)`: its offset's squared length and dot products with both
/// normals, and whether it is in the width range and may reach the gate.
#[derive(Clone, Copy)]
struct Lane {
    d2: f32,
    da: f32,
    db: f32,
    in_range: bool,
    pass: bool,
}

/// Tests lane `k` of `block` against the slot with point `p` and normal `n`, without
/// branches; `live` false makes the lane neither in range nor passing.
///
/// `d2`, `da`, `db` are computed with the same operations in the same order as
/// `line.norm_squared()`, `line.dot(n_s)` and `line.dot(n_t)` on nalgebra vectors
/// (`line = p_t - p_s`), so they are bit-identical to them.
///
/// The gate: a pair's quality `180 - (A + B)` reaches `gate` only if `A + B <= t = 180 -
/// gate`, i.e. `cos(A + B) = ca cb - sa sb >= cos t` (cosine decreases on `[0, 180]`),
/// with `ca = |da| / d`, `sa = sqrt(1 - ca^2)` and likewise for `b`. With `c <= cos t`
/// that holds only if `ca cb >= c` and, squaring `ca cb - c >= sa sb`, `ca^2 + cb^2 -
/// 2 c ca cb >= 1 - c^2`; multiplied by `d2`: `|da db| >= c d2` and `da^2 + db^2 - 2 c
/// |da db| >= (1 - c^2) d2`. Both carry slack for rounding, so the test only ever lets
/// through more pairs than reach the gate: `c` is 1e-4 below `cos t` (as an angle, at
/// least 0.0057 degrees, well beyond the float error of the quality) and `1 - c^2` is
/// lowered by 1e-5 (the rounding error of the left side is below 1e-6 `d2`). A cosine
/// above 1 (a normal a little longer than unit) is clamped to 1 in the quality; the
/// test still passes every such pair that reaches the gate.
#[inline(always)]
fn lane(block: &Block<'_>, k: usize, p: [f32; 3], n: [f32; 3], live: bool, b: Bounds) -> Lane {
    let [x, y, z, nx, ny, nz] = block;
    let (lx, ly, lz) = (x[k] - p[0], y[k] - p[1], z[k] - p[2]);
    let d2 = lx * lx + ly * ly + lz * lz;
    let da = lx * n[0] + ly * n[1] + lz * n[2];
    let db = lx * nx[k] + ly * ny[k] + lz * nz[k];
    let in_range = live & (d2 >= b.min2) & (d2 <= b.max2);
    let cc = (da * db).abs();
    let reaches =
        (cc >= b.cos_gate * d2) & (da * da + db * db - b.two_cos * cc >= b.sin2_floor * d2);
    Lane {
        d2,
        da,
        db,
        in_range,
        pass: in_range & reaches,
    }
}

/// The best pairs so far: the bounded heap of [`PairScores::best`] and the best pair
/// of all, with the gate a new pair must reach to change either.
struct Best {
    /// Entries order by quality (the bit pattern of a non-negative float orders like
    /// its value), then by indices: a min-heap of the best `max_candidates`.
    heap: BinaryHeap<Reverse<(u32, u32, u32)>>,
    max_candidates: usize,
    threshold: f32,
    /// Best pair so far as (quality, a, b); the first one seen among equal qualities.
    overall: Option<(f32, u32, u32)>,
}

impl Best {
    /// Offers the pair `(a, b)` of quality `q`.
    fn offer(&mut self, q: f32, a: u32, b: u32) {
        if self.overall.is_none_or(|(bq, ..)| q > bq) {
            self.overall = Some((q, a, b));
        }
        if q >= self.threshold {
            let entry = Reverse((q.to_bits(), a, b));
            if self.heap.len() < self.max_candidates {
                self.heap.push(entry);
            } else if let Some(mut worst) = self.heap.peek_mut()
                && entry < *worst
            {
                *worst = entry;
            }
        }
    }

    /// The lowest quality that can still change the heap or the best pair: never
    /// decreases. A pair below it changes neither: while the heap is not full, it is
    /// below the threshold (no entry) and below the best pair; once full, below its
    /// worst entry.
    fn gate(&self) -> f32 {
        if self.heap.len() >= self.max_candidates {
            self.heap
                .peek()
                .map_or(self.threshold, |Reverse((bits, ..))| f32::from_bits(*bits))
        } else {
            self.overall
                .map_or(f32::NEG_INFINITY, |(bq, ..)| bq.min(self.threshold))
        }
    }
}

/// One run of [`score_unit_pairs`].
struct Search<'a> {
    slots: &'a Slots<'a>,
    best: Best,
    /// The gate of `best` when `bounds` was last set.
    gate: f32,
    bounds: Bounds,
    /// Pairs in the width range so far.
    scored: usize,
}

impl Search<'_> {
    /// Tests the candidates `range` of slot `s` a block of [`LANES`] at a time ([`lane`]:
    /// branch-free within a block). The few that pass get the exact quality
    /// ([`Search::exact`]); after them the gate is refreshed for the next blocks.
    #[inline(always)]
    fn scan(&mut self, s: usize, range: Range<usize>) {
        let slots = self.slots;
        let (p, n) = slots.at(s);
        let len = range.len();
        let mut count = [0u32; LANES];
        for (b, block) in slots.blocks(range.start, len.div_ceil(LANES)).enumerate() {
            // Lanes from `live` on are past the range (only in its last block).
            let live = (len - b * LANES).min(LANES) as u32;
            let bounds = self.bounds;
            let mut pass = [0u32; LANES];
            for k in 0..LANES {
                let l = lane(&block, k, p, n, (k as u32) < live, bounds);
                count[k] += u32::from(l.in_range);
                pass[k] = u32::from(l.pass);
            }
            if pass.iter().fold(0, |a, &m| a | m) != 0 {
                for k in (0..LANES).filter(|&k| pass[k] != 0) {
                    let t = range.start + b * LANES + k;
                    self.exact(s, t, lane(&block, k, p, n, true, bounds));
                }
                let gate = self.best.gate();
                if gate != self.gate {
                    self.gate = gate;
                    self.bounds = self.bounds.with_gate(gate);
                }
            }
        }
        self.scored += count.iter().map(|&c| c as usize).sum::<usize>();
    }

    /// Scores the pair of slots `s`, `t` exactly.
    #[inline(never)]
    fn exact(&mut self, s: usize, t: usize, l: Lane) {
        let (i, j) = (self.slots.ids[s], self.slots.ids[t]);
        let inv = 1.0 / l.d2.sqrt();
        let q = quality_from_cosines(l.da.abs() * inv, l.db.abs() * inv);
        self.best.offer(q, i.min(j), i.max(j));
    }
}

/// [`score_pairs`] for finite points with unit normals and valid `params`.
///
/// Pairs are visited in the order of [`PointGrid::for_each_pair_slots`], a branch-free
/// block of candidates at a time ([`Search::scan`]); the few that may reach the gate
/// of [`Best`] get the exact quality. A stale (lower) gate only lets more pairs through
/// to the exact check, and a pair below the current gate changes nothing, so the
/// result does not depend on when the gate is refreshed.
///
/// # Errors
/// [`GraspError::Perception`] only beyond `u32::MAX` points (the grid's limit).
pub(crate) fn score_unit_pairs(
    points: &[Point],
    normals: &[Vector3<f32>],
    params: &GraspParams,
) -> Result<PairScores, GraspError> {
    let max_w = params.max_width();
    // Cells of half the widest pair: a query box then spans 4-5 cells per axis and
    // holds few points beyond the query sphere.
    let grid = PointGrid::new(points, 0.5 * max_w)?;
    let best = Best {
        heap: BinaryHeap::with_capacity(params.max_candidates + 1),
        max_candidates: params.max_candidates,
        threshold: params.quality_threshold,
        overall: None,
    };
    let gate = best.gate();
    let slots = Slots::new(&grid, points, normals);
    let mut search = Search {
        slots: &slots,
        best,
        gate,
        bounds: Bounds::new(params.min_width, max_w, gate),
        scored: 0,
    };
    grid.for_each_pair_slots(max_w, |s, range| search.scan(s, range));
    let pair = |q: f32, a: u32, b: u32| ScoredPair {
        a: a as usize,
        b: b as usize,
        quality: q,
    };
    // Entries are distinct (one per pair), so sorting them is their heap order.
    let mut sorted = search.best.heap.into_vec();
    sorted.sort_unstable();
    Ok(PairScores {
        best: sorted
            .into_iter()
            .map(|Reverse((bits, i, j))| pair(f32::from_bits(bits), i, j))
            .collect(),
        best_overall: search.best.overall.map(|(q, i, j)| pair(q, i, j)),
        pairs_scored: search.scored,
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

    /// The straightforward search that [`score_unit_pairs`] replaced, kept as its
    /// reference: every pair from `for_each_pair_within` through the width test and a
    /// looser gate (both angles below `180 - gate`), refreshed after every exact score.
    fn reference(points: &[Point], normals: &[Vector3<f32>], params: &GraspParams) -> PairScores {
        type Entry = Reverse<(u32, u32, u32)>;
        let (min_w, max_w) = (params.min_width, params.max_width());
        let (min2, max2) = (min_w * min_w, max_w * max_w);
        let threshold = params.quality_threshold;
        let grid = PointGrid::new(points, 0.5 * max_w).unwrap();
        let mut heap: BinaryHeap<Entry> = BinaryHeap::new();
        let mut best: Option<(f32, u32, u32)> = None;
        let mut scored = 0usize;
        let cos_gate = |gate: f32| (180.0 - gate).clamp(0.0, 180.0).to_radians().cos() - 1e-4;
        let mut gate = f32::NEG_INFINITY;
        let mut min_cos2 = -1.0f32;
        grid.for_each_pair_within(max_w, |i, j, line| {
            let d2 = line.norm_squared();
            if d2 < min2 || d2 > max2 {
                return;
            }
            scored += 1;
            let da = line.dot(&normals[i]);
            let db = line.dot(&normals[j]);
            if da * da < min_cos2 * d2 || db * db < min_cos2 * d2 {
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
        let pair = |(bits, a, b): (u32, u32, u32)| ScoredPair {
            a: a as usize,
            b: b as usize,
            quality: f32::from_bits(bits),
        };
        PairScores {
            best: heap
                .into_sorted_vec()
                .into_iter()
                .map(|Reverse(e)| pair(e))
                .collect(),
            best_overall: best.map(|(q, a, b)| pair((q.to_bits(), a, b))),
            pairs_scored: scored,
        }
    }

    /// A random cloud of one of several kinds, with (nearly) unit normals.
    fn random_contacts(rng: &mut ChaCha8Rng, n: usize) -> (Vec<Point>, Vec<Vector3<f32>>) {
        let kind = rng.random_range(0..4);
        let scale = [0.003, 0.03, 0.1, 0.5][rng.random_range(0..4)];
        let mut points = Vec::with_capacity(n);
        let mut normals = Vec::with_capacity(n);
        let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
        for _ in 0..n {
            let (p, normal) = match kind {
                // A lattice with axis normals: many pairs of exactly equal quality.
                0 => {
                    let mut c = || rng.random_range(-8i32..8) as f32 * 0.005;
                    let p = Point::new(c(), c(), c());
                    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                    (p, axes[rng.random_range(0..3)] * sign)
                }
                // Box faces with jittered normals, as on a scanned object.
                1 => {
                    let axis = rng.random_range(0..3);
                    let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                    let mut p = Point::new(
                        rng.random_range(-scale..scale),
                        rng.random_range(-scale..scale),
                        rng.random_range(-scale..scale),
                    );
                    p[axis] = side * scale;
                    let jitter = Vector3::new(
                        rng.random_range(-0.1..0.1),
                        rng.random_range(-0.1..0.1),
                        rng.random_range(-0.1..0.1),
                    );
                    (p, axes[axis] * side + jitter)
                }
                // Uniform points and directions.
                _ => {
                    let mut c = || rng.random_range(-scale..scale);
                    let p = Point::new(c(), c(), c());
                    let mut v = Vector3::new(c(), c(), c());
                    if v.norm() == 0.0 {
                        v = Vector3::x();
                    }
                    (p, v)
                }
            };
            // Kind 3: normals a little off unit length, as estimated normals can be.
            let len = if kind == 3 {
                rng.random_range(0.999..1.001)
            } else {
                1.0
            };
            points.push(p);
            normals.push(normal.normalize() * len);
        }
        (points, normals)
    }

    #[test]
    fn randomized_block_search_matches_the_reference_exactly() {
        let seed = 0x5eed_0005;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for case in 0..300 {
            let n = match case % 10 {
                0 => rng.random_range(0..4),
                1 => rng.random_range(1000..2500),
                _ => rng.random_range(4..400),
            };
            let (points, normals) = random_contacts(&mut rng, n);
            let params = GraspParams {
                max_candidates: [1, 2, 10, 200, 2000][rng.random_range(0..5)],
                quality_threshold: if rng.random_bool(0.5) {
                    [0.0, 90.0, 150.0, 170.0, 180.0][rng.random_range(0..5)]
                } else {
                    rng.random_range(0.0..180.0)
                },
                min_width: rng.random_range(0.0001..0.02),
                opening: rng.random_range(0.03..0.3),
                ..Default::default()
            };
            let got = score_unit_pairs(&points, &normals, &params).unwrap();
            let want = reference(&points, &normals, &params);
            assert!(
                got == want,
                "seed {seed} case {case}: n {n}, params {params:?}\n\
                 points {points:?}\nnormals {normals:?}\ngot {got:?}\nwant {want:?}"
            );
        }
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
