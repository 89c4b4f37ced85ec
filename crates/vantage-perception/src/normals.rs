//! A uniform-grid neighbour index and PCA normal estimation.

use std::ops::ControlFlow;

use nalgebra::Vector3;
use vantage_core::Point;

use crate::eigen::smallest_eigen;
use crate::error::{PerceptionError, finite_points, positive};

/// The grid holds at most this many cells per point (plus [`MIN_CELL_LIMIT`]); a finer
/// requested cell over a sparse, wide cloud is coarsened by doubling until it fits.
const CELLS_PER_POINT: u128 = 8;
/// Cell budget of tiny clouds.
const MIN_CELL_LIMIT: u128 = 4096;

/// A uniform grid over a point set for fixed-radius neighbour queries.
///
/// Points are bucketed by a counting sort into cells of edge [`PointGrid::cell`]
/// (the requested edge, or a power-of-two multiple of it for clouds that are sparse
/// over a wide extent), stored cell by cell in one flat array. A query visits the
/// cells overlapping the query ball's bounding box; with `cell` equal to the query
/// radius that is 27 cells.
#[derive(Debug, Clone)]
pub struct PointGrid {
    cell: f32,
    inv_cell: f32,
    origin: Point,
    dims: [usize; 3],
    /// `starts[c]..starts[c + 1]` are cell `c`'s entries of `xs`, `ys`, `zs`, `ids`.
    starts: Vec<u32>,
    /// The points' coordinates in cell order (flat arrays for vectorized distances).
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    /// The points' indices in the input, in cell order.
    ids: Vec<u32>,
}

impl PointGrid {
    /// Indexes `points` in cells of edge `cell` metres (use the query radius).
    ///
    /// # Errors
    /// [`PerceptionError::InvalidParameter`] if `cell` is not positive and finite,
    /// [`PerceptionError::NonFinitePoint`] for a NaN or infinite point and
    /// [`PerceptionError::TooLarge`] beyond `u32::MAX` points.
    ///
    /// ```
    /// use vantage_core::Point;
    /// use vantage_perception::PointGrid;
    /// let pts = [Point::new(0.0, 0.0, 0.0), Point::new(0.01, 0.0, 0.0), Point::new(0.5, 0.0, 0.0)];
    /// let grid = PointGrid::new(&pts, 0.02).unwrap();
    /// let mut found = Vec::new();
    /// grid.for_each_within(&Point::new(0.0, 0.0, 0.0), 0.02, |i| found.push(i));
    /// found.sort();
    /// assert_eq!(found, [0, 1]);
    /// ```
    pub fn new(points: &[Point], cell: f32) -> Result<Self, PerceptionError> {
        positive("cell", cell)?;
        finite_points(points)?;
        if points.len() >= u32::MAX as usize {
            return Err(PerceptionError::TooLarge {
                what: "point grid",
                needed: points.len() as u128,
                limit: u128::from(u32::MAX) - 1,
            });
        }
        let (lo, hi) = match points.first() {
            Some(&first) => points
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
            None => (Point::origin(), Point::origin()),
        };
        let limit = MIN_CELL_LIMIT + CELLS_PER_POINT * points.len() as u128;
        let mut cell = cell;
        let dims = loop {
            let dims: [f64; 3] =
                std::array::from_fn(|a| (f64::from(hi[a] - lo[a]) / f64::from(cell)).floor() + 1.0);
            let total = dims[0] * dims[1] * dims[2];
            if total <= limit as f64 {
                break dims.map(|d| d as usize);
            }
            cell *= 2.0;
        };
        let inv_cell = 1.0 / cell;
        let cell_of = |p: &Point| -> usize {
            let c = |a: usize| (((p[a] - lo[a]) * inv_cell) as usize).min(dims[a] - 1);
            (c(2) * dims[1] + c(1)) * dims[0] + c(0)
        };
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut starts = vec![0u32; n_cells + 1];
        let cells: Vec<u32> = points.iter().map(|p| cell_of(p) as u32).collect();
        for &c in &cells {
            starts[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        let mut ids = vec![0u32; points.len()];
        for (i, &c) in cells.iter().enumerate() {
            let slot = &mut fill[c as usize];
            ids[*slot as usize] = i as u32;
            *slot += 1;
        }
        let coord = |a: usize| ids.iter().map(|&i| points[i as usize][a]).collect();
        Ok(Self {
            cell,
            inv_cell,
            origin: lo,
            dims,
            starts,
            xs: coord(0),
            ys: coord(1),
            zs: coord(2),
            ids,
        })
    }

    /// The cell edge actually used, metres (at least the requested one).
    pub fn cell(&self) -> f32 {
        self.cell
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether no point is indexed.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Calls `f` with the index (into the slice given to [`PointGrid::new`]) of every
    /// point within distance `r` of `p` (inclusive), in no particular order. A negative
    /// or NaN `r` or a non-finite `p` finds nothing.
    pub fn for_each_within(&self, p: &Point, r: f32, mut f: impl FnMut(usize)) {
        self.for_each_within_d2(p, r, |i, _| f(i));
    }

    /// As [`PointGrid::for_each_within`], also passing the squared distance.
    pub fn for_each_within_d2(&self, p: &Point, r: f32, mut f: impl FnMut(usize, f32)) {
        let r2 = r * r;
        self.for_each_range_ball(p, r, |range| {
            for i in range {
                let d2 = self.dist2(i, p);
                if d2 <= r2 {
                    f(self.ids[i] as usize, d2);
                }
            }
        });
    }

    /// Replaces `out` with `(squared distance, sorted slot)` of every point within `r`
    /// of `p`.
    ///
    /// Branch-free over the candidates, which makes it several times faster than
    /// [`PointGrid::for_each_within_d2`] when many candidates fail the distance test.
    fn collect_slots_within(&self, p: &Point, r: f32, out: &mut Vec<(f32, u32)>) {
        out.clear();
        let r2 = r * r;
        self.for_each_range_ball(p, r, |range| {
            let mut len = out.len();
            out.resize(len + range.len(), (0.0, 0));
            for i in range {
                let d2 = self.dist2(i, p);
                out[len] = (d2, i as u32);
                len += usize::from(d2 <= r2);
            }
            out.truncate(len);
        });
    }

    #[inline]
    fn dist2(&self, i: usize, p: &Point) -> f32 {
        let (dx, dy, dz) = (self.xs[i] - p.x, self.ys[i] - p.y, self.zs[i] - p.z);
        dx * dx + dy * dy + dz * dz
    }

    /// Calls `f(i, j, offset)` once for every unordered pair of distinct indexed points
    /// within distance `r` of each other (inclusive), `offset` being `points[j] -
    /// points[i]`. Each pair is visited from one end only, so this does about half the
    /// distance tests of a [`PointGrid::for_each_within_d2`] query per point. The
    /// order of the pairs and of `i`, `j` within a pair is unspecified but
    /// deterministic; consecutive calls mostly share `i`. A negative or NaN `r` finds
    /// nothing.
    ///
    /// ```
    /// use vantage_core::Point;
    /// use vantage_perception::PointGrid;
    /// let pts = [Point::new(0.0, 0.0, 0.0), Point::new(0.01, 0.0, 0.0), Point::new(0.5, 0.0, 0.0)];
    /// let grid = PointGrid::new(&pts, 0.02).unwrap();
    /// let mut pairs = Vec::new();
    /// grid.for_each_pair_within(0.02, |i, j, offset| {
    ///     assert!((offset - (pts[j] - pts[i])).norm() < 1e-9);
    ///     pairs.push((i.min(j), i.max(j)));
    /// });
    /// assert_eq!(pairs, [(0, 1)]);
    /// ```
    pub fn for_each_pair_within(&self, r: f32, mut f: impl FnMut(usize, usize, &Vector3<f32>)) {
        let r2 = r * r;
        self.for_each_pair_slots(r, |s, range| {
            let p = self.point(s);
            let i = self.ids[s] as usize;
            for t in range {
                let d = Vector3::new(self.xs[t] - p.x, self.ys[t] - p.y, self.zs[t] - p.z);
                if d.norm_squared() <= r2 {
                    f(i, self.ids[t] as usize, &d);
                }
            }
        });
    }

    /// The input indices of the points in the grid's storage order: storage slot `s`
    /// holds `points[order()[s]]` of the slice given to [`PointGrid::new`]. Points of
    /// one cell occupy consecutive slots, and cells follow each other along `x`, then
    /// `y`, then `z`.
    pub fn order(&self) -> &[u32] {
        &self.ids
    }

    /// The candidates of [`PointGrid::for_each_pair_within`] as contiguous runs of
    /// storage slots (see [`PointGrid::order`]), for callers that test them in bulk:
    /// calls `f(s, range)` for slot `s` with slots `range`, all above `s`. Every pair of
    /// slots `s < t` whose points lie within distance `r` of each other is in exactly
    /// one call; the candidates are not distance-tested (they are the points of the
    /// cells overlapping the box `points[s] ± r`), so farther pairs come too. Calls come
    /// in increasing `s`, the ranges of one `s` in increasing order, never empty and
    /// never adjacent (cell rows that follow each other in storage are merged into one
    /// range); `for_each_pair_within` visits its pairs in this order. A negative or NaN
    /// `r` finds nothing.
    ///
    /// ```
    /// use vantage_core::Point;
    /// use vantage_perception::PointGrid;
    /// let pts = [Point::new(0.0, 0.0, 0.0), Point::new(0.01, 0.0, 0.0), Point::new(0.5, 0.0, 0.0)];
    /// let grid = PointGrid::new(&pts, 0.02).unwrap();
    /// let mut pairs = Vec::new();
    /// grid.for_each_pair_slots(0.02, |s, range| {
    ///     for t in range {
    ///         let (i, j) = (grid.order()[s] as usize, grid.order()[t] as usize);
    ///         if (pts[j] - pts[i]).norm() <= 0.02 {
    ///             pairs.push((i.min(j), i.max(j)));
    ///         }
    ///     }
    /// });
    /// assert_eq!(pairs, [(0, 1)]);
    /// ```
    pub fn for_each_pair_slots(&self, r: f32, mut f: impl FnMut(usize, std::ops::Range<usize>)) {
        for s in 0..self.ids.len() {
            let p = self.point(s);
            let (lo, hi) = (p.map(|c| c - r), p.map(|c| c + r));
            // Cell rows that follow each other in storage (a box spanning the grid's
            // whole `x` extent) go out as one range.
            let mut run: Option<std::ops::Range<usize>> = None;
            self.for_each_range(&lo, &hi, |range| {
                let first = range.start.max(s + 1);
                if first >= range.end {
                    return;
                }
                match &mut run {
                    Some(run) if run.end == first => run.end = range.end,
                    _ => {
                        if let Some(done) = run.replace(first..range.end) {
                            f(s, done);
                        }
                    }
                }
            });
            if let Some(done) = run {
                f(s, done);
            }
        }
    }

    /// Calls `f(i, point)` for the indexed points inside the axis-aligned box
    /// `[lo, hi]` (inclusive) until `f` breaks, and returns the break (or
    /// `Continue`). The order is unspecified. A box with a NaN corner finds nothing.
    ///
    /// ```
    /// use std::ops::ControlFlow;
    /// use vantage_core::Point;
    /// use vantage_perception::PointGrid;
    /// let pts = [Point::new(0.0, 0.0, 0.0), Point::new(0.01, 0.0, 0.0), Point::new(0.5, 0.0, 0.0)];
    /// let grid = PointGrid::new(&pts, 0.02).unwrap();
    /// let (lo, hi) = (Point::new(0.4, -0.1, -0.1), Point::new(0.6, 0.1, 0.1));
    /// let found = grid.try_for_each_in_box(&lo, &hi, |i, _| ControlFlow::Break(i));
    /// assert_eq!(found, ControlFlow::Break(2));
    /// ```
    pub fn try_for_each_in_box<B>(
        &self,
        lo: &Point,
        hi: &Point,
        mut f: impl FnMut(usize, &Point) -> ControlFlow<B>,
    ) -> ControlFlow<B> {
        let mut out = ControlFlow::Continue(());
        self.for_each_range(lo, hi, |range| {
            if out.is_break() {
                return;
            }
            for i in range {
                let q = self.point(i);
                let inside = (q.x >= lo.x && q.x <= hi.x)
                    & (q.y >= lo.y && q.y <= hi.y)
                    & (q.z >= lo.z && q.z <= hi.z);
                if inside && let ControlFlow::Break(b) = f(self.ids[i] as usize, &q) {
                    out = ControlFlow::Break(b);
                    return;
                }
            }
        });
        out
    }

    /// The point stored at sorted slot `i`.
    #[inline]
    fn point(&self, i: usize) -> Point {
        Point::new(self.xs[i], self.ys[i], self.zs[i])
    }

    /// Calls `f` with each contiguous range of entries of the cells overlapping the box
    /// `[lo, hi]`; nothing for an empty index or a box with a NaN corner.
    fn for_each_range(&self, lo: &Point, hi: &Point, mut f: impl FnMut(std::ops::Range<usize>)) {
        if self.ids.is_empty() {
            return;
        }
        let mut first = [0usize; 3];
        let mut last = [0usize; 3];
        for a in 0..3 {
            let l = ((lo[a] - self.origin[a]) * self.inv_cell).floor();
            let h = ((hi[a] - self.origin[a]) * self.inv_cell).floor();
            let max = (self.dims[a] - 1) as f32;
            // NaN compares as unordered and returns too.
            if l.partial_cmp(&h).is_none_or(|o| o.is_gt()) || h < 0.0 || l > max {
                return;
            }
            first[a] = l.max(0.0) as usize;
            last[a] = h.min(max) as usize;
        }
        for z in first[2]..=last[2] {
            for y in first[1]..=last[1] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let start = self.starts[row + first[0]] as usize;
                let end = self.starts[row + last[0] + 1] as usize;
                if start < end {
                    f(start..end);
                }
            }
        }
    }

    /// [`PointGrid::for_each_range`] over the box `p ± r`; nothing for a negative or NaN
    /// `r` or a non-finite `p`.
    fn for_each_range_ball(&self, p: &Point, r: f32, f: impl FnMut(std::ops::Range<usize>)) {
        if r.is_nan() || r < 0.0 || !p.iter().all(|c| c.is_finite()) {
            return;
        }
        self.for_each_range(&p.map(|c| c - r), &p.map(|c| c + r), f);
    }
}

/// Parameters of [`estimate_normals`] (Open3D's `KDTreeSearchParamHybrid`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalParams {
    /// At most this many nearest neighbours (the point itself included). Default 10.
    pub k: usize,
    /// Neighbours must lie within this distance, metres. Default 0.015.
    pub radius: f32,
}

impl Default for NormalParams {
    fn default() -> Self {
        Self {
            k: 10,
            radius: 0.015,
        }
    }
}

/// The local surface estimate at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalEstimate {
    /// Unit normal, or zero when the neighbours define no plane: fewer than 3 of them,
    /// or all (nearly) coincident or collinear. Its sign is arbitrary until oriented
    /// ([`orient_normals_towards`], [`orient_normals_outward`]).
    pub normal: Vector3<f32>,
    /// Surface variation `λ0 / (λ0 + λ1 + λ2)` of the neighbourhood covariance, in
    /// `[0, 1/3]` (0 on a plane); 0 when not estimated.
    pub curvature: f32,
    /// Neighbours used, the point itself included.
    pub neighbours: u32,
}

impl NormalEstimate {
    /// No estimate: zero normal, curvature and neighbours.
    const NONE: NormalEstimate = NormalEstimate {
        normal: Vector3::new(0.0, 0.0, 0.0),
        curvature: 0.0,
        neighbours: 0,
    };

    /// Whether the neighbours defined a normal (at least 3 of them, spanning a plane).
    pub fn is_valid(&self) -> bool {
        self.normal != Vector3::zeros()
    }
}

/// Estimates a normal at every point from the PCA of its `k` nearest neighbours within
/// `radius` (the normal is the covariance's smallest eigenvector, from a closed-form
/// symmetric 3x3 solver). A point whose neighbours span no plane (fewer than 3, or
/// all nearly coincident or collinear) gets a zero normal (see
/// [`NormalEstimate::is_valid`]).
///
/// # Errors
/// [`PerceptionError::InvalidParameter`] for `k == 0` or a bad radius and
/// [`PerceptionError::NonFinitePoint`].
///
/// ```
/// use vantage_core::Point;
/// use vantage_perception::{NormalParams, estimate_normals};
/// let pts: Vec<Point> = (0..100).map(|i| Point::new((i % 10) as f32 * 0.005, (i / 10) as f32 * 0.005, 0.0)).collect();
/// let normals = estimate_normals(&pts, &NormalParams::default()).unwrap();
/// assert!(normals.iter().all(|n| n.normal.z.abs() > 0.999 && n.neighbours == 10));
/// ```
pub fn estimate_normals(
    points: &[Point],
    params: &NormalParams,
) -> Result<Vec<NormalEstimate>, PerceptionError> {
    if params.k == 0 {
        return Err(PerceptionError::InvalidParameter {
            name: "k",
            value: 0.0,
            expected: "at least 1",
        });
    }
    positive("radius", params.radius)?;
    // Cells of half the radius: the visited boxes hug the query ball more tightly.
    let grid = PointGrid::new(points, params.radius * 0.5)?;
    let mut near: Vec<(f32, u32)> = Vec::with_capacity(256);
    let mut out = vec![NormalEstimate::NONE; points.len()];
    // When a smaller ball already holds k points, the k nearest are all inside it, so
    // each query first tries a ball slightly larger than the previous query's k-th
    // neighbour distance and falls back to the full radius only when it holds fewer
    // than k points. The result is exact; only the work depends on the guess.
    // Queries run in the grid's cell order: consecutive queries then share their
    // neighbours (hot in cache) and their k-th neighbour distance (a good guess).
    let mut guess = params.radius;
    for slot in 0..grid.len() {
        let p = grid.point(slot);
        grid.collect_slots_within(&p, guess, &mut near);
        if near.len() < params.k && guess < params.radius {
            grid.collect_slots_within(&p, params.radius, &mut near);
        }
        if near.len() >= params.k {
            near.select_nth_unstable_by(params.k - 1, |a, b| a.0.total_cmp(&b.0));
            near.truncate(params.k);
            let kth = near[params.k - 1].0.sqrt();
            guess = (kth * 1.25).min(params.radius);
        }
        out[grid.ids[slot] as usize] = estimate_one(&grid, &p, &near);
    }
    Ok(out)
}

/// Relative size `λ1 / (λ0 + λ1 + λ2)` below which a neighbourhood is taken as a line
/// or a single point (no plane, no normal). Well above the rounding noise of the `f32`
/// covariance sums (about 1e-7), well below any real surface patch (a strip 1000 times
/// longer than wide is at 1e-6).
const MIN_PLANARITY: f64 = 1e-6;

/// PCA of the neighbours `near` (sorted slots of `grid`) around `p`.
fn estimate_one(grid: &PointGrid, p: &Point, near: &[(f32, u32)]) -> NormalEstimate {
    let count = near.len() as u32;
    let none = NormalEstimate {
        neighbours: count,
        ..NormalEstimate::NONE
    };
    if count < 3 {
        return none;
    }
    // Offsets from the query point keep the f32 sums well conditioned.
    let mut s = [0.0f32; 3];
    let mut ss = [0.0f32; 6];
    for &(_, i) in near {
        let i = i as usize;
        let v = [grid.xs[i] - p.x, grid.ys[i] - p.y, grid.zs[i] - p.z];
        s[0] += v[0];
        s[1] += v[1];
        s[2] += v[2];
        ss[0] += v[0] * v[0];
        ss[1] += v[0] * v[1];
        ss[2] += v[0] * v[2];
        ss[3] += v[1] * v[1];
        ss[4] += v[1] * v[2];
        ss[5] += v[2] * v[2];
    }
    let inv = 1.0 / f64::from(count);
    let m = s.map(|v| f64::from(v) * inv);
    let c = |k: usize, a: usize, b: usize| f64::from(ss[k]) * inv - m[a] * m[b];
    let (c01, c02, c12) = (c(1, 0, 1), c(2, 0, 2), c(4, 1, 2));
    let cov = [
        [c(0, 0, 0), c01, c02],
        [c01, c(3, 1, 1), c12],
        [c02, c12, c(5, 2, 2)],
    ];
    let (vals, v) = smallest_eigen(&cov);
    let vals = vals.map(|l| l.max(0.0));
    let total = vals[0] + vals[1] + vals[2];
    // Coincident or collinear neighbours span no plane.
    if !(total > 0.0 && vals[1] > MIN_PLANARITY * total) {
        return none;
    }
    NormalEstimate {
        normal: v.cast::<f32>(),
        curvature: (vals[0] / total) as f32,
        neighbours: count,
    }
}

fn check_lengths(points: &[Point], normals: &[NormalEstimate]) -> Result<(), PerceptionError> {
    if points.len() == normals.len() {
        Ok(())
    } else {
        Err(PerceptionError::LengthMismatch {
            points: points.len(),
            normals: normals.len(),
        })
    }
}

/// Flips every normal that points away from `viewpoint` (a camera position), so that
/// `normal · (viewpoint - p) >= 0`.
///
/// # Errors
/// [`PerceptionError::LengthMismatch`] if the slices differ in length.
///
/// ```
/// use nalgebra::Vector3;
/// use vantage_core::Point;
/// use vantage_perception::{NormalEstimate, orient_normals_towards};
/// let pts = [Point::origin()];
/// let mut n = [NormalEstimate { normal: Vector3::new(0.0, 0.0, -1.0), curvature: 0.0, neighbours: 10 }];
/// orient_normals_towards(&pts, &mut n, &Point::new(0.0, 0.0, 1.0)).unwrap();
/// assert_eq!(n[0].normal.z, 1.0);
/// ```
pub fn orient_normals_towards(
    points: &[Point],
    normals: &mut [NormalEstimate],
    viewpoint: &Point,
) -> Result<(), PerceptionError> {
    check_lengths(points, normals)?;
    for (p, n) in points.iter().zip(normals.iter_mut()) {
        if n.normal.dot(&(viewpoint - p)) < 0.0 {
            n.normal = -n.normal;
        }
    }
    Ok(())
}

/// Flips every normal that points towards `centre`, so that `normal · (p - centre) >= 0`
/// (outward for a roughly convex object around `centre`).
///
/// # Errors
/// [`PerceptionError::LengthMismatch`] if the slices differ in length.
///
/// ```
/// use nalgebra::Vector3;
/// use vantage_core::Point;
/// use vantage_perception::{NormalEstimate, orient_normals_outward};
/// let pts = [Point::new(1.0, 0.0, 0.0)];
/// let mut n = [NormalEstimate { normal: Vector3::new(-1.0, 0.0, 0.0), curvature: 0.0, neighbours: 10 }];
/// orient_normals_outward(&pts, &mut n, &Point::origin()).unwrap();
/// assert_eq!(n[0].normal.x, 1.0);
/// ```
pub fn orient_normals_outward(
    points: &[Point],
    normals: &mut [NormalEstimate],
    centre: &Point,
) -> Result<(), PerceptionError> {
    check_lengths(points, normals)?;
    for (p, n) in points.iter().zip(normals.iter_mut()) {
        if n.normal.dot(&(p - centre)) < 0.0 {
            n.normal = -n.normal;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn unit(rng: &mut ChaCha8Rng) -> Vector3<f32> {
        loop {
            let v = Vector3::<f32>::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }

    #[test]
    fn grid_queries_match_brute_force() {
        for seed in 0..10u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let n = rng.random_range(1..3000);
            // Odd seeds: a sparse, wide cloud with a tiny cell, which forces coarsening.
            let (half, cell) = if seed % 2 == 1 {
                (50.0, 0.001)
            } else {
                (0.2, rng.random_range(0.005..0.05))
            };
            let pts: Vec<Point> = (0..n)
                .map(|_| Point::from(unit(&mut rng) * rng.random_range(0.0..half)))
                .collect();
            let grid = PointGrid::new(&pts, cell).unwrap();
            assert!(grid.cell() >= cell && grid.len() == n);
            for q in 0..50 {
                let p = Point::from(unit(&mut rng) * rng.random_range(0.0..1.3 * half));
                let r = [0.0, cell, 2.5 * cell, half * 0.3][q % 4];
                let mut got = Vec::new();
                grid.for_each_within(&p, r, |i| got.push(i));
                got.sort_unstable();
                let want: Vec<usize> = (0..n)
                    .filter(|&i| (pts[i] - p).norm_squared() <= r * r)
                    .collect();
                assert_eq!(
                    got, want,
                    "seed {seed}: n {n}, cell {cell}, query {p:?}, r {r}"
                );
            }
        }
        let grid = PointGrid::new(&[], 0.01).unwrap();
        let mut calls = 0;
        grid.for_each_within(&Point::origin(), 1.0, |_| calls += 1);
        assert_eq!(calls, 0);
        assert!(PointGrid::new(&[Point::new(f32::NAN, 0.0, 0.0)], 0.01).is_err());
    }

    #[test]
    fn pair_and_box_queries_match_brute_force() {
        for seed in 0..8u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
            let n = rng.random_range(1..600);
            let half = rng.random_range(0.02..0.3);
            let cell = rng.random_range(0.005..0.05);
            let pts: Vec<Point> = (0..n)
                .map(|_| Point::from(unit(&mut rng) * rng.random_range(0.0..half)))
                .collect();
            let grid = PointGrid::new(&pts, cell).unwrap();
            let r = rng.random_range(0.0..half);
            let ctx = format!("seed {seed}: n {n}, half {half}, cell {cell}, r {r}");
            let mut got = Vec::new();
            grid.for_each_pair_within(r, |i, j, d| {
                assert_eq!(*d, pts[j] - pts[i], "{ctx}");
                got.push((i.min(j), i.max(j)));
            });
            got.sort_unstable();
            let want: Vec<(usize, usize)> = (0..n)
                .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                .filter(|&(i, j)| (pts[i] - pts[j]).norm_squared() <= r * r)
                .collect();
            assert_eq!(got, want, "{ctx}");
            // The slot ranges behind it: increasing, non-empty, above `s`, never adjacent.
            let mut last: Option<(usize, std::ops::Range<usize>)> = None;
            grid.for_each_pair_slots(r, |s, range| {
                assert!(
                    s < range.start && range.start < range.end,
                    "{ctx}: {s} {range:?}"
                );
                if let Some((ls, lr)) = &last {
                    assert!(
                        *ls < s || (*ls == s && lr.end < range.start),
                        "{ctx}: {ls} {lr:?} {s} {range:?}"
                    );
                }
                last = Some((s, range));
            });
            for _ in 0..20 {
                let c = Point::from(unit(&mut rng) * rng.random_range(0.0..half));
                let e = Vector3::new(
                    rng.random_range(0.0..half),
                    rng.random_range(0.0..half),
                    rng.random_range(0.0..half),
                );
                let (lo, hi) = (c - e, c + e);
                let inside = |p: &Point| (0..3).all(|a| p[a] >= lo[a] && p[a] <= hi[a]);
                let mut found = Vec::new();
                let flow = grid.try_for_each_in_box(&lo, &hi, |i, q| {
                    assert_eq!(*q, pts[i], "{ctx}");
                    found.push(i);
                    ControlFlow::<()>::Continue(())
                });
                assert!(flow.is_continue());
                found.sort_unstable();
                let want: Vec<usize> = (0..n).filter(|&i| inside(&pts[i])).collect();
                assert_eq!(found, want, "{ctx}: box {lo:?} {hi:?}");
                // Breaking stops at the first point found.
                let mut calls = 0;
                let flow = grid.try_for_each_in_box(&lo, &hi, |i, _| {
                    calls += 1;
                    ControlFlow::Break(i)
                });
                assert_eq!(
                    (flow.break_value().is_some(), calls),
                    (!want.is_empty(), usize::from(!want.is_empty())),
                    "{ctx}"
                );
            }
        }
        let grid = PointGrid::new(&[Point::origin()], 0.01).unwrap();
        let nan = Point::new(f32::NAN, 0.0, 0.0);
        let flow = grid.try_for_each_in_box(&nan, &Point::new(1.0, 1.0, 1.0), |_, _| {
            ControlFlow::Break(())
        });
        assert!(flow.is_continue());
    }

    #[test]
    fn collinear_neighbourhoods_have_no_normal() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for case in 0..20 {
            let dir = unit(&mut rng);
            let start = Point::from(unit(&mut rng) * rng.random_range(0.0..1.0));
            let step = rng.random_range(0.001..0.004);
            let pts: Vec<Point> = (0..40).map(|i| start + dir * (i as f32 * step)).collect();
            let e = estimate_normals(&pts, &NormalParams::default()).unwrap();
            let ctx = format!("case {case}: start {start:?}, dir {dir:?}, step {step}");
            assert!(
                e.iter()
                    .all(|n| !n.is_valid() && n.normal == Vector3::zeros() && n.neighbours >= 3),
                "{ctx}: {e:?}"
            );
        }
    }

    #[test]
    fn sphere_normals_point_outward() {
        for seed in 0..4u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let centre = Point::new(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(0.0..0.3),
            );
            let radius = rng.random_range(0.04..0.08);
            let n = 6000;
            let pts: Vec<Point> = (0..n)
                .map(|_| centre + unit(&mut rng) * (radius + rng.random_range(-0.0005..0.0005)))
                .collect();
            let mut normals = estimate_normals(
                &pts,
                &NormalParams {
                    k: 30,
                    radius: 0.015,
                },
            )
            .unwrap();
            orient_normals_outward(&pts, &mut normals, &centre).unwrap();
            let ctx = format!("seed {seed}: centre {centre:?}, radius {radius}");
            let worst = pts
                .iter()
                .zip(&normals)
                .map(|(p, e)| {
                    assert!(e.is_valid() && e.neighbours <= 30, "{ctx}: {e:?}");
                    e.normal
                        .dot(&(p - centre).normalize())
                        .clamp(-1.0, 1.0)
                        .acos()
                        .to_degrees()
                })
                .fold(0.0f32, f32::max);
            assert!(worst < 6.0, "{ctx}: worst normal error {worst} deg");
        }
    }

    #[test]
    fn plane_curvature_is_zero_and_corner_is_not() {
        let pts: Vec<Point> = (0..400)
            .map(|i| Point::new((i % 20) as f32 * 0.004, (i / 20) as f32 * 0.004, 0.0))
            .collect();
        let e = estimate_normals(&pts, &NormalParams::default()).unwrap();
        assert!(
            e.iter()
                .all(|n| n.curvature < 1e-6 && n.normal.z.abs() > 0.9999)
        );
        // A corner of three orthogonal faces is far from flat; by symmetry its normal is
        // the diagonal.
        let mut corner = Vec::new();
        for i in 0..6 {
            for j in 0..6 {
                let (a, b) = (i as f32 * 0.002, j as f32 * 0.002);
                corner.extend([
                    Point::new(a, b, 0.0),
                    Point::new(a, 0.0, b),
                    Point::new(0.0, a, b),
                ]);
            }
        }
        let e = estimate_normals(
            &corner,
            &NormalParams {
                k: 60,
                radius: 0.03,
            },
        )
        .unwrap();
        let diagonal = Vector3::new(1.0f32, 1.0, 1.0).normalize();
        assert!(
            e[0].curvature > 0.1 && e[0].normal.dot(&diagonal).abs() > 0.9999,
            "{:?}",
            e[0]
        );
    }

    #[test]
    fn isolated_points_have_no_normal() {
        let pts = [
            Point::origin(),
            Point::new(1.0, 0.0, 0.0),
            Point::new(1.001, 0.0, 0.0),
        ];
        let e = estimate_normals(&pts, &NormalParams::default()).unwrap();
        assert_eq!(
            e[0],
            NormalEstimate {
                normal: Vector3::zeros(),
                curvature: 0.0,
                neighbours: 1
            }
        );
        assert!(!e[1].is_valid() && e[1].neighbours == 2);
        // Coincident points have no plane either.
        let e = estimate_normals(&[Point::origin(); 5], &NormalParams::default()).unwrap();
        assert!(e.iter().all(|n| !n.is_valid() && n.neighbours == 5));
        assert!(estimate_normals(&pts, &NormalParams { k: 0, radius: 0.01 }).is_err());
        assert!(
            estimate_normals(
                &pts,
                &NormalParams {
                    k: 5,
                    radius: -0.01
                }
            )
            .is_err()
        );
    }

    #[test]
    fn orientation_faces_the_viewpoint() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let pts: Vec<Point> = (0..100)
            .map(|_| Point::from(unit(&mut rng) * 0.1))
            .collect();
        let mut normals: Vec<NormalEstimate> = (0..100)
            .map(|_| NormalEstimate {
                normal: unit(&mut rng),
                curvature: 0.0,
                neighbours: 10,
            })
            .collect();
        let eye = Point::new(0.0, 0.0, 1.0);
        orient_normals_towards(&pts, &mut normals, &eye).unwrap();
        assert!(
            pts.iter()
                .zip(&normals)
                .all(|(p, n)| n.normal.dot(&(eye - p)) >= 0.0)
        );
        assert_eq!(
            orient_normals_towards(&pts[1..], &mut normals, &eye),
            Err(PerceptionError::LengthMismatch {
                points: 99,
                normals: 100
            })
        );
    }
}
