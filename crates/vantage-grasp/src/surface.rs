//! Local stand-ins for the `vantage-perception` primitives the grasp synthesis needs:
//! a uniform-grid neighbour search, voxel downsampling and PCA normals. Each is one
//! function (or type) so that it can be swapped for the perception version later.

use std::ops::ControlFlow;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use vantage_core::Point;

/// Upper bound on the number of cells of a [`Grid`]; sparse, widely spread clouds get
/// coarser cells instead of a huge cell table.
const MAX_CELLS: usize = 1 << 18;

/// Points bucketed into a uniform grid of cubic cells (a counting sort: flat arrays,
/// no hashing). Queries visit the cells overlapping an axis-aligned box.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    origin: Point,
    inv_cell: f32,
    dims: [usize; 3],
    /// `starts[c]..starts[c + 1]` are the sorted slots of cell `c`.
    starts: Vec<u32>,
    /// Points in cell order.
    points: Vec<Point>,
    /// Original index of each sorted point.
    ids: Vec<u32>,
}

impl Grid {
    /// Buckets `points` into cells of edge `cell` (enlarged when the bounds would need
    /// more than [`MAX_CELLS`] cells). Points must be finite; `cell` positive.
    pub(crate) fn build(points: &[Point], cell: f32) -> Grid {
        let (lo, hi) = bounds(points).unwrap_or((Point::origin(), Point::origin()));
        let extent = hi - lo;
        let mut cell = cell;
        let count = |cell: f32| extent.map(|e| ((e / cell) as usize).saturating_add(1));
        let mut dims = count(cell);
        while dims.iter().fold(1usize, |a, &d| a.saturating_mul(d)) > MAX_CELLS {
            cell *= 1.5;
            dims = count(cell);
        }
        let dims = [dims.x, dims.y, dims.z];
        let mut grid = Grid {
            origin: lo,
            inv_cell: 1.0 / cell,
            dims,
            starts: vec![0; dims[0] * dims[1] * dims[2] + 1],
            points: vec![Point::origin(); points.len()],
            ids: vec![0; points.len()],
        };
        let cells: Vec<u32> = points.iter().map(|p| grid.cell_of(p) as u32).collect();
        for &c in &cells {
            grid.starts[c as usize + 1] += 1;
        }
        for c in 1..grid.starts.len() {
            grid.starts[c] += grid.starts[c - 1];
        }
        let mut next = grid.starts.clone();
        for (i, (&c, p)) in cells.iter().zip(points).enumerate() {
            let slot = next[c as usize] as usize;
            next[c as usize] += 1;
            grid.points[slot] = *p;
            grid.ids[slot] = i as u32;
        }
        grid
    }

    /// The points in cell order with their original indices.
    pub(crate) fn sorted(&self) -> impl Iterator<Item = (u32, &Point)> {
        self.ids.iter().copied().zip(&self.points)
    }

    fn axis_cell(&self, v: f32, axis: usize) -> usize {
        // Saturating float -> int cast, then clamped into the grid.
        let c = ((v - self.origin[axis]) * self.inv_cell).floor().max(0.0) as usize;
        c.min(self.dims[axis] - 1)
    }

    fn cell_of(&self, p: &Point) -> usize {
        let (x, y, z) = (
            self.axis_cell(p.x, 0),
            self.axis_cell(p.y, 1),
            self.axis_cell(p.z, 2),
        );
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// Calls `f(id, point)` for every point in the cells overlapping `[lo, hi]`
    /// (a superset of the points inside the box) until `f` breaks.
    pub(crate) fn visit(
        &self,
        lo: &Point,
        hi: &Point,
        mut f: impl FnMut(u32, &Point) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        if self.points.is_empty() {
            return ControlFlow::Continue(());
        }
        let (x0, x1) = (self.axis_cell(lo.x, 0), self.axis_cell(hi.x, 0));
        let (y0, y1) = (self.axis_cell(lo.y, 1), self.axis_cell(hi.y, 1));
        let (z0, z1) = (self.axis_cell(lo.z, 2), self.axis_cell(hi.z, 2));
        for z in z0..=z1 {
            for y in y0..=y1 {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let (s, e) = (
                    self.starts[row + x0] as usize,
                    self.starts[row + x1 + 1] as usize,
                );
                for slot in s..e {
                    f(self.ids[slot], &self.points[slot])?;
                }
            }
        }
        ControlFlow::Continue(())
    }

    /// Like [`visit`](Self::visit), but only over the points stored after sorted slot
    /// `after` (see [`sorted`](Self::sorted)), so that each unordered pair is seen once.
    /// `f` gets the slot and the point.
    pub(crate) fn visit_after(
        &self,
        after: usize,
        lo: &Point,
        hi: &Point,
        mut f: impl FnMut(usize, &Point),
    ) {
        if self.points.is_empty() {
            return;
        }
        let (x0, x1) = (self.axis_cell(lo.x, 0), self.axis_cell(hi.x, 0));
        let (y0, y1) = (self.axis_cell(lo.y, 1), self.axis_cell(hi.y, 1));
        let (z0, z1) = (self.axis_cell(lo.z, 2), self.axis_cell(hi.z, 2));
        for z in z0..=z1 {
            for y in y0..=y1 {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let s = (self.starts[row + x0] as usize).max(after + 1);
                let e = self.starts[row + x1 + 1] as usize;
                for slot in s..e {
                    f(slot, &self.points[slot]);
                }
            }
        }
    }

    /// The original index of the point in sorted slot `slot`.
    pub(crate) fn id(&self, slot: usize) -> u32 {
        self.ids[slot]
    }
}

/// Axis-aligned bounds, `None` when empty.
pub(crate) fn bounds(points: &[Point]) -> Option<(Point, Point)> {
    let first = *points.first()?;
    Some(
        points
            .iter()
            .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
    )
}

/// Replaces the points of each occupied voxel (edge `voxel`, grid anchored at the
/// cloud's minimum corner) by their centroid. Non-finite points are dropped. The
/// output order is deterministic (by voxel). Points more than 2^21 voxels from the
/// minimum corner along an axis share the last voxel of that axis.
pub(crate) fn voxel_downsample(points: &[Point], voxel: f32) -> Vec<Point> {
    const AXIS_BITS: u32 = 21;
    const AXIS_MAX: u64 = (1 << AXIS_BITS) - 1;
    let finite: Vec<Point> = points
        .iter()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .copied()
        .collect();
    let Some((lo, _)) = bounds(&finite) else {
        return Vec::new();
    };
    let inv = 1.0 / voxel;
    let mut keyed: Vec<(u64, u32)> = finite
        .iter()
        .enumerate()
        .map(|(i, p)| {
            // Saturating float -> int casts, clamped to 21 bits per axis.
            let k = (p - lo).map(|c| ((c * inv).floor() as u64).min(AXIS_MAX));
            (
                k.x | (k.y << AXIS_BITS) | (k.z << (2 * AXIS_BITS)),
                i as u32,
            )
        })
        .collect();
    keyed.sort_unstable();
    let mut out = Vec::new();
    for run in keyed.chunk_by(|a, b| a.0 == b.0) {
        let sum = run.iter().fold(Vector3::<f64>::zeros(), |acc, &(_, i)| {
            acc + finite[i as usize].coords.cast::<f64>()
        });
        out.push(Point::from((sum / run.len() as f64).cast::<f32>()));
    }
    out
}

/// A point's surface estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SurfacePoint {
    /// Unit normal, oriented away from the cloud's centroid.
    pub(crate) normal: Vector3<f32>,
    /// Surface variation `λ_min / (λ_0 + λ_1 + λ_2)` of the neighbourhood.
    pub(crate) curvature: f32,
    /// Other points within the search radius.
    pub(crate) neighbours: usize,
}

/// PCA normals and curvature from the `k` nearest points (the point itself included)
/// within `radius`. `None` for points with fewer than 3 such points or a degenerate
/// neighbourhood.
pub(crate) fn estimate_normals(
    points: &[Point],
    k: usize,
    radius: f32,
) -> Vec<Option<SurfacePoint>> {
    let mut out = vec![None; points.len()];
    let Some(centroid) = centroid(points) else {
        return out;
    };
    let grid = Grid::build(points, radius);
    let r2 = radius * radius;
    let reach = Vector3::repeat(radius);
    let mut near: Vec<(f32, u32)> = Vec::with_capacity(64);
    for (id, p) in grid.sorted() {
        near.clear();
        let _ = grid.visit(&(p - reach), &(p + reach), |j, q| {
            let d2 = (q - p).norm_squared();
            if d2 <= r2 {
                near.push((d2, j));
            }
            ControlFlow::Continue(())
        });
        let neighbours = near.len().saturating_sub(1);
        if near.len() > k {
            near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            near.truncate(k);
        }
        if near.len() < 3 {
            continue;
        }
        let Some((normal, curvature)) = pca_normal(near.iter().map(|&(_, j)| &points[j as usize]))
        else {
            continue;
        };
        let normal = if normal.dot(&(p - centroid)) < 0.0 {
            -normal
        } else {
            normal
        };
        out[id as usize] = Some(SurfacePoint {
            normal,
            curvature,
            neighbours,
        });
    }
    out
}

fn centroid(points: &[Point]) -> Option<Point> {
    if points.is_empty() {
        return None;
    }
    let sum = points.iter().fold(Vector3::<f64>::zeros(), |acc, p| {
        acc + p.coords.cast::<f64>()
    });
    Some(Point::from((sum / points.len() as f64).cast::<f32>()))
}

/// Covariance eigen-decomposition of a point set, eigenvalues ascending.
fn covariance_eigen<'a>(
    points: impl Iterator<Item = &'a Point> + Clone,
) -> Option<([f64; 3], Matrix3<f64>)> {
    let n = points.clone().count();
    if n == 0 {
        return None;
    }
    let mean = points
        .clone()
        .fold(Vector3::<f64>::zeros(), |a, p| a + p.coords.cast::<f64>())
        / n as f64;
    let cov = points.fold(Matrix3::<f64>::zeros(), |a, p| {
        let d = p.coords.cast::<f64>() - mean;
        a + d * d.transpose()
    }) / n as f64;
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let values = order.map(|i| eig.eigenvalues[i].max(0.0));
    let vectors = Matrix3::from_columns(&order.map(|i| eig.eigenvectors.column(i).into_owned()));
    Some((values, vectors))
}

/// Unit normal (smallest principal axis) and surface variation of a neighbourhood.
fn pca_normal<'a>(points: impl Iterator<Item = &'a Point> + Clone) -> Option<(Vector3<f32>, f32)> {
    let (values, vectors) = covariance_eigen(points)?;
    let total: f64 = values.iter().sum();
    // Coincident or collinear points have no plane.
    if !(total > 0.0 && values[1] > 1e-9 * total) {
        return None;
    }
    let normal = vectors.column(0).into_owned().cast::<f32>().normalize();
    normal
        .iter()
        .all(|c| c.is_finite())
        .then_some((normal, (values[0] / total) as f32))
}

/// The unit major (largest principal) axis of a cloud, `None` for an empty or
/// single-point cloud.
pub(crate) fn principal_axis(points: &[Point]) -> Option<Vector3<f32>> {
    let (values, vectors) = covariance_eigen(points.iter())?;
    (values[2] > 0.0).then(|| vectors.column(2).into_owned().cast::<f32>().normalize())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_points(seed: u64, n: usize, scale: f32) -> Vec<Point> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                Point::new(
                    rng.random_range(-scale..scale),
                    rng.random_range(-scale..scale),
                    rng.random_range(-scale..scale),
                )
            })
            .collect()
    }

    #[test]
    fn grid_visit_finds_exactly_the_brute_force_neighbours() {
        for seed in 0..5u64 {
            let pts = random_points(seed, 400, 0.1);
            let grid = Grid::build(&pts, 0.013);
            let r = 0.02f32;
            for (i, p) in pts.iter().enumerate() {
                let mut found = Vec::new();
                let reach = Vector3::repeat(r);
                let _ = grid.visit(&(p - reach), &(p + reach), |j, q| {
                    if (q - p).norm() <= r {
                        found.push(j as usize);
                    }
                    ControlFlow::Continue(())
                });
                found.sort_unstable();
                let brute: Vec<usize> = (0..pts.len())
                    .filter(|&j| (pts[j] - p).norm() <= r)
                    .collect();
                assert_eq!(found, brute, "seed {seed} point {i} {p:?}");
            }
        }
    }

    #[test]
    fn grid_survives_far_outliers() {
        let mut pts = random_points(7, 50, 0.1);
        pts.push(Point::new(1.0e6, -1.0e6, 3.0e5));
        let grid = Grid::build(&pts, 0.001);
        assert!(grid.starts.len() <= MAX_CELLS + 1);
        let mut n = 0;
        let all = Vector3::repeat(2.0e6);
        let _ = grid.visit(&Point::from(-all), &Point::from(all), |_, _| {
            n += 1;
            ControlFlow::Continue(())
        });
        assert_eq!(n, pts.len());
    }

    #[test]
    fn downsample_keeps_one_centroid_per_voxel() {
        let pts = vec![
            Point::new(0.001, 0.001, 0.001),
            Point::new(0.003, 0.001, 0.001),
            Point::new(0.012, 0.0, 0.0),
            Point::new(f32::NAN, 0.0, 0.0),
        ];
        let out = voxel_downsample(&pts, 0.01);
        assert_eq!(out.len(), 2);
        assert!((out[0] - Point::new(0.002, 0.001, 0.001)).norm() < 1e-6);
        assert!(voxel_downsample(&[], 0.01).is_empty());
    }

    #[test]
    fn plane_normals_are_flat_and_point_outwards() {
        // A 10 cm square at z = 0.05 above a centroid pulled below by a far point cluster.
        let mut pts: Vec<Point> = (0..20)
            .flat_map(|i| {
                (0..20).map(move |j| Point::new(i as f32 * 0.005, j as f32 * 0.005, 0.05))
            })
            .collect();
        pts.extend((0..50).map(|i| Point::new(0.05, 0.05, -0.5 - i as f32 * 0.001)));
        let normals = estimate_normals(&pts, 10, 0.015);
        for (p, s) in pts.iter().zip(&normals).take(400) {
            let s = s.expect("plane point has a normal");
            assert!(s.curvature < 1e-4, "{p:?} {s:?}");
            assert!((s.normal - Vector3::z()).norm() < 1e-3, "{p:?} {s:?}");
            assert!(s.neighbours >= 8, "{p:?} {s:?}");
        }
        // The collinear cluster has no plane.
        assert!(normals[400..].iter().all(Option::is_none));
    }

    #[test]
    fn principal_axis_of_a_rod() {
        let pts: Vec<Point> = (0..100)
            .map(|i| Point::new(0.001 * (i % 3) as f32, i as f32 * 0.01, 0.0))
            .collect();
        let axis = principal_axis(&pts).unwrap();
        assert!(axis.y.abs() > 0.999, "{axis:?}");
        assert!(principal_axis(&[]).is_none());
    }
}
