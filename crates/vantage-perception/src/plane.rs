//! RANSAC plane segmentation and table removal.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vantage_core::{Cloud, Point};

use crate::eigen::smallest_eigen;
use crate::error::{PerceptionError, finite_points, positive};

/// Parameters of [`segment_plane`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RansacParams {
    /// Candidate planes drawn (each from 3 random points). Default 1000.
    pub iterations: u32,
    /// Inlier distance threshold, metres. Default 0.005.
    pub distance: f32,
    /// Seed of the `ChaCha8Rng` that draws samples. Default 0.
    pub seed: u64,
    /// Early stop: with `Some(p)` (0 < p < 1) the search ends once, at the best inlier
    /// fraction `w` found so far, `log(1 - p) / log(1 - w^3)` iterations have run (as
    /// Open3D's `probability`). `None` (default) always runs `iterations`.
    pub probability: Option<f64>,
    /// Candidates are scored on a random subsample of this many points and only the
    /// winner on the full set; `0` scores every candidate on every point. Default 20 000
    /// (the inlier fraction's standard error is then below 0.4 %).
    pub score_sample: usize,
}

impl Default for RansacParams {
    fn default() -> Self {
        Self {
            iterations: 1000,
            distance: 0.005,
            seed: 0,
            probability: None,
            score_sample: 20_000,
        }
    }
}

impl RansacParams {
    fn validate(&self) -> Result<(), PerceptionError> {
        if self.iterations == 0 {
            return Err(PerceptionError::InvalidParameter {
                name: "iterations",
                value: 0.0,
                expected: "at least 1",
            });
        }
        positive("distance", self.distance)?;
        if let Some(p) = self.probability
            && !(p > 0.0 && p < 1.0)
        {
            return Err(PerceptionError::InvalidParameter {
                name: "probability",
                value: p,
                expected: "a number in (0, 1)",
            });
        }
        Ok(())
    }
}

/// A plane `normal · p + d = 0` with the indices of the points within the threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneFit {
    /// Unit normal, oriented with non-negative z.
    pub normal: Vector3<f32>,
    /// Offset: the signed distance of a point is `normal · p + d`.
    pub d: f32,
    /// Indices (ascending) of the input points within the distance threshold.
    pub inliers: Vec<usize>,
}

impl PlaneFit {
    /// Signed distance of `p` from the plane, positive on the normal's side.
    pub fn signed_distance(&self, p: &Point) -> f32 {
        self.normal.dot(&p.coords) + self.d
    }
}

/// Finds the plane with the most points within `params.distance` by RANSAC, then
/// refits it by least squares (PCA) on its inliers.
///
/// The returned inliers are the points within the threshold of the returned plane: the
/// refitted one, or the RANSAC one if the refit would have fewer inliers.
/// Deterministic for a given seed.
///
/// # Errors
/// [`PerceptionError::TooFewPoints`] below 3 points, [`PerceptionError::NonFinitePoint`],
/// [`PerceptionError::InvalidParameter`] for bad params and [`PerceptionError::NoPlane`]
/// when every sample was degenerate (collinear points).
///
/// ```
/// use vantage_core::Point;
/// use vantage_perception::{RansacParams, segment_plane};
/// let mut pts: Vec<Point> = (0..400).map(|i| Point::new((i % 20) as f32 * 0.01, (i / 20) as f32 * 0.01, 0.0)).collect();
/// pts.push(Point::new(0.05, 0.05, 0.3)); // an outlier
/// let fit = segment_plane(&pts, &RansacParams::default()).unwrap();
/// assert!(fit.normal.z > 0.999 && fit.d.abs() < 1e-4);
/// assert_eq!(fit.inliers.len(), 400);
/// ```
pub fn segment_plane(points: &[Point], params: &RansacParams) -> Result<PlaneFit, PerceptionError> {
    ransac(points, params, |_| true)
}

/// RANSAC over candidates whose unit normal passes `accept`.
fn ransac(
    points: &[Point],
    params: &RansacParams,
    accept: impl Fn(&Vector3<f32>) -> bool,
) -> Result<PlaneFit, PerceptionError> {
    params.validate()?;
    let n = points.len();
    if n < 3 {
        return Err(PerceptionError::TooFewPoints { needed: 3, got: n });
    }
    finite_points(points)?;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    // Score set as flat coordinate arrays (vectorizes well).
    let (xs, ys, zs): (Vec<f32>, Vec<f32>, Vec<f32>) =
        if params.score_sample == 0 || params.score_sample >= n {
            (
                points.iter().map(|p| p.x).collect(),
                points.iter().map(|p| p.y).collect(),
                points.iter().map(|p| p.z).collect(),
            )
        } else {
            let mut idx = rand::seq::index::sample(&mut rng, n, params.score_sample).into_vec();
            idx.sort_unstable();
            (
                idx.iter().map(|&i| points[i].x).collect(),
                idx.iter().map(|&i| points[i].y).collect(),
                idx.iter().map(|&i| points[i].z).collect(),
            )
        };
    let m = xs.len();
    let t = params.distance;
    let mut best: Option<(Vector3<f32>, f32, usize)> = None;
    let mut iterations = 0;
    while iterations < params.iterations {
        iterations += 1;
        // Three distinct indices.
        let i = rng.random_range(0..n);
        let mut j = rng.random_range(0..n - 1);
        j += usize::from(j >= i);
        let (lo, hi) = (i.min(j), i.max(j));
        let mut k = rng.random_range(0..n - 2);
        k += usize::from(k >= lo);
        k += usize::from(k >= hi);
        let (a, b, c) = (points[i], points[j], points[k]);
        let cross = (b - a).cross(&(c - a));
        let len = cross.norm();
        if len.is_nan() || len <= 1e-12 {
            continue;
        }
        let normal = cross / len;
        if !accept(&normal) {
            continue;
        }
        let d = -normal.dot(&a.coords);
        let count = count_within(&xs, &ys, &zs, &normal, d, t);
        if best.is_none_or(|(_, _, c)| count > c) {
            best = Some((normal, d, count));
        }
        if let (Some(p), Some((_, _, c))) = (params.probability, best) {
            let w = c as f64 / m as f64;
            let needed = (1.0 - p).ln() / (1.0 - w * w * w).ln();
            if f64::from(iterations) >= needed {
                break;
            }
        }
    }
    let (normal, d, _) = best.ok_or(PerceptionError::NoPlane { iterations })?;
    let inliers = inliers_of(points, &normal, d, t);
    // The refit is kept unless it loses inliers (a degenerate inlier set, e.g. collinear).
    let (normal, d, inliers) = match refit(points, &inliers) {
        Some((rn, rd)) => {
            let refit_inliers = inliers_of(points, &rn, rd, t);
            if refit_inliers.len() >= inliers.len() {
                (rn, rd, refit_inliers)
            } else {
                (normal, d, inliers)
            }
        }
        None => (normal, d, inliers),
    };
    let (normal, d) = if normal.z < 0.0 {
        (-normal, -d)
    } else {
        (normal, d)
    };
    Ok(PlaneFit { normal, d, inliers })
}

/// Number of points of the flat arrays within `t` of the plane.
fn count_within(xs: &[f32], ys: &[f32], zs: &[f32], n: &Vector3<f32>, d: f32, t: f32) -> usize {
    let (nx, ny, nz) = (n.x, n.y, n.z);
    xs.iter()
        .zip(ys)
        .zip(zs)
        .map(|((x, y), z)| u32::from((nx * x + ny * y + nz * z + d).abs() <= t))
        .sum::<u32>() as usize
}

fn inliers_of(points: &[Point], n: &Vector3<f32>, d: f32, t: f32) -> Vec<usize> {
    points
        .iter()
        .enumerate()
        .filter(|(_, p)| (n.dot(&p.coords) + d).abs() <= t)
        .map(|(i, _)| i)
        .collect()
}

/// Least-squares plane through the selected points, or `None` below 3 of them.
fn refit(points: &[Point], sel: &[usize]) -> Option<(Vector3<f32>, f32)> {
    if sel.len() < 3 {
        return None;
    }
    let inv = 1.0 / sel.len() as f64;
    let mean = sel.iter().fold(Vector3::<f64>::zeros(), |s, &i| {
        s + points[i].coords.cast::<f64>()
    }) * inv;
    let mut c = [[0.0f64; 3]; 3];
    for &i in sel {
        let v = points[i].coords.cast::<f64>() - mean;
        for r in 0..3 {
            for col in r..3 {
                c[r][col] += v[r] * v[col];
            }
        }
    }
    c[1][0] = c[0][1];
    c[2][0] = c[0][2];
    c[2][1] = c[1][2];
    let (_, normal) = smallest_eigen(&c);
    let d = -normal.dot(&mean);
    Some((normal.cast::<f32>(), d as f32))
}

/// A horizontal disc of the world's x-y plane.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roi {
    /// Centre `(x, y)`, metres.
    pub centre_xy: (f32, f32),
    /// Radius, metres.
    pub radius: f32,
}

/// Parameters of [`split_table`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TableParams {
    /// The plane search ([`RansacParams::default`]: 1000 iterations, 5 mm threshold).
    pub ransac: RansacParams,
    /// Largest angle between a candidate plane's normal and world +z, radians.
    /// Default 15 degrees.
    pub max_tilt: f32,
    /// Object points must lie more than this above the plane, metres. Default 0.006.
    pub margin: f32,
    /// Object points must lie within this horizontal disc. Default `None` (no limit).
    pub roi: Option<Roi>,
}

impl Default for TableParams {
    fn default() -> Self {
        Self {
            ransac: RansacParams::default(),
            max_tilt: 15f32.to_radians(),
            margin: 0.006,
            roi: None,
        }
    }
}

/// The result of [`split_table`].
#[derive(Debug, Clone, PartialEq)]
pub struct TableSplit {
    /// Points above the table by more than the margin (and inside the ROI).
    pub object: Cloud,
    /// The table plane's inliers.
    pub table: Cloud,
    /// The table plane (normal up); its inliers index the input cloud.
    pub plane: PlaneFit,
}

/// Splits a world-frame scene into the table (the dominant near-horizontal plane) and
/// the object (the points above it).
///
/// Only candidate planes whose normal is within `max_tilt` of world z are considered,
/// so a large vertical face of the object cannot win. The table is the plane's inliers;
/// the object is every point more than `margin` above the plane and inside `roi`;
/// points below the plane or between the inlier band and the margin are dropped.
///
/// # Errors
/// As [`segment_plane`], plus [`PerceptionError::NoPlane`] if no horizontal candidate
/// was drawn, [`PerceptionError::PlaneTooTilted`] if the least-squares refit tilts past
/// `max_tilt`, and [`PerceptionError::InvalidParameter`] for a bad margin, tilt or ROI.
///
/// ```
/// use vantage_core::{Cloud, Point};
/// use vantage_perception::{TableParams, split_table};
/// let mut pts: Vec<Point> = (0..900).map(|i| Point::new((i % 30) as f32 * 0.01 - 0.15, (i / 30) as f32 * 0.01 - 0.15, 0.0)).collect();
/// pts.extend((0..50).map(|i| Point::new(0.0, 0.0, 0.01 + i as f32 * 0.002)));
/// let split = split_table(&Cloud::from_points_lossy(pts), &TableParams::default()).unwrap();
/// assert_eq!((split.table.len(), split.object.len()), (900, 50));
/// ```
pub fn split_table(
    cloud_world: &Cloud,
    params: &TableParams,
) -> Result<TableSplit, PerceptionError> {
    if !(params.max_tilt.is_finite()
        && (0.0..=std::f32::consts::FRAC_PI_2).contains(&params.max_tilt))
    {
        return Err(PerceptionError::InvalidParameter {
            name: "max_tilt",
            value: f64::from(params.max_tilt),
            expected: "an angle in [0, pi/2] radians",
        });
    }
    if !params.margin.is_finite() {
        return Err(PerceptionError::InvalidParameter {
            name: "margin",
            value: f64::from(params.margin),
            expected: "a finite number",
        });
    }
    if let Some(roi) = params.roi {
        positive("roi.radius", roi.radius)?;
        if !(roi.centre_xy.0.is_finite() && roi.centre_xy.1.is_finite()) {
            return Err(PerceptionError::InvalidParameter {
                name: "roi.centre_xy",
                value: f64::from(if roi.centre_xy.0.is_finite() {
                    roi.centre_xy.1
                } else {
                    roi.centre_xy.0
                }),
                expected: "finite coordinates",
            });
        }
    }
    let min_cos = params.max_tilt.cos();
    let plane = ransac(&cloud_world.points, &params.ransac, |n| {
        n.z.abs() >= min_cos
    })?;
    let tilt = plane.normal.z.clamp(-1.0, 1.0).acos();
    if tilt > params.max_tilt {
        return Err(PerceptionError::PlaneTooTilted {
            tilt,
            max_tilt: params.max_tilt,
        });
    }
    let table = Cloud {
        points: plane
            .inliers
            .iter()
            .map(|&i| cloud_world.points[i])
            .collect(),
    };
    let in_roi = |p: &Point| {
        params.roi.is_none_or(|r| {
            let (dx, dy) = (p.x - r.centre_xy.0, p.y - r.centre_xy.1);
            dx * dx + dy * dy <= r.radius * r.radius
        })
    };
    let object = Cloud {
        points: cloud_world
            .points
            .iter()
            .filter(|p| plane.signed_distance(p) > params.margin && in_roi(p))
            .copied()
            .collect(),
    };
    Ok(TableSplit {
        object,
        table,
        plane,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A noisy square patch of the plane through `origin` with normal `rot * z`.
    fn noisy_plane(
        rng: &mut ChaCha8Rng,
        rot: &Rotation3<f32>,
        origin: Point,
        n: usize,
        half: f32,
        noise: f32,
    ) -> Vec<Point> {
        (0..n)
            .map(|_| {
                let local = Vector3::new(
                    rng.random_range(-half..half),
                    rng.random_range(-half..half),
                    rng.random_range(-noise..=noise),
                );
                origin + rot * local
            })
            .collect()
    }

    #[test]
    fn finds_noisy_tilted_table_with_its_inliers() {
        for seed in 0..6u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let axis = Unit::new_normalize(Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                0.0,
            ));
            let tilt = rng.random_range(0.0..0.35f32);
            let rot = Rotation3::from_axis_angle(&axis, tilt);
            let origin = Point::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
            );
            let n_table = 6000;
            let mut pts = noisy_plane(&mut rng, &rot, origin, n_table, 0.4, 0.002);
            // Clutter well off the plane.
            pts.extend((0..3000).map(|_| {
                origin
                    + rot
                        * Vector3::new(
                            rng.random_range(-0.1..0.1),
                            rng.random_range(-0.1..0.1),
                            rng.random_range(0.02..0.2),
                        )
            }));
            let ctx = format!("seed {seed}: axis {axis:?}, tilt {tilt}, origin {origin:?}");
            for score_sample in [0, 2000] {
                let params = RansacParams {
                    seed,
                    score_sample,
                    ..Default::default()
                };
                let fit = segment_plane(&pts, &params).unwrap();
                let truth = rot * Vector3::z();
                let truth = if truth.z < 0.0 { -truth } else { truth };
                assert!(
                    fit.normal.dot(&truth) > 1f32.to_radians().cos(),
                    "{ctx}: normal {:?} vs {truth:?}",
                    fit.normal
                );
                assert!(
                    (fit.d + truth.dot(&origin.coords)).abs() < 1e-3,
                    "{ctx}: d {}",
                    fit.d
                );
                assert!((fit.normal.norm() - 1.0).abs() < 1e-5, "{ctx}");
                // Table points are the inliers, clutter is not.
                assert_eq!(
                    fit.inliers.len(),
                    n_table,
                    "{ctx}, score_sample {score_sample}"
                );
                assert!(fit.inliers.iter().all(|&i| i < n_table), "{ctx}");
                assert!(fit.inliers.windows(2).all(|w| w[0] < w[1]), "{ctx}");
            }
        }
    }

    #[test]
    fn is_deterministic_and_stops_early_when_asked() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let pts = noisy_plane(
            &mut rng,
            &Rotation3::identity(),
            Point::origin(),
            5000,
            0.3,
            0.001,
        );
        let p = RansacParams {
            seed: 9,
            ..Default::default()
        };
        assert_eq!(
            segment_plane(&pts, &p).unwrap(),
            segment_plane(&pts, &p).unwrap()
        );
        let early = segment_plane(
            &pts,
            &RansacParams {
                probability: Some(0.999),
                ..p
            },
        )
        .unwrap();
        assert_eq!(early.inliers.len(), 5000);
    }

    #[test]
    fn rejects_degenerate_input() {
        let line: Vec<Point> = (0..50)
            .map(|i| Point::new(i as f32 * 0.01, 0.0, 0.0))
            .collect();
        assert_eq!(
            segment_plane(&line, &RansacParams::default()),
            Err(PerceptionError::NoPlane { iterations: 1000 })
        );
        assert_eq!(
            segment_plane(&line[..2], &RansacParams::default()),
            Err(PerceptionError::TooFewPoints { needed: 3, got: 2 })
        );
        let bad = RansacParams {
            iterations: 0,
            ..Default::default()
        };
        assert!(matches!(
            segment_plane(&line, &bad),
            Err(PerceptionError::InvalidParameter {
                name: "iterations",
                ..
            })
        ));
        let bad = RansacParams {
            probability: Some(1.0),
            ..Default::default()
        };
        assert!(matches!(
            segment_plane(&line, &bad),
            Err(PerceptionError::InvalidParameter {
                name: "probability",
                ..
            })
        ));
    }

    /// Points on the surface of an axis-aligned box (no bottom) every `step` metres.
    fn box_surface(lo: Point, hi: Point, step: f32) -> Vec<Point> {
        let mut out = Vec::new();
        let n = |a: usize| ((hi[a] - lo[a]) / step).round() as usize;
        for i in 0..=n(0) {
            for j in 0..=n(1) {
                for k in 0..=n(2) {
                    let p = Point::new(
                        lo.x + i as f32 * step,
                        lo.y + j as f32 * step,
                        lo.z + k as f32 * step,
                    );
                    let on_side = i == 0 || i == n(0) || j == 0 || j == n(1);
                    if on_side || k == n(2) {
                        out.push(p);
                    }
                }
            }
        }
        out
    }

    #[test]
    fn split_table_separates_a_box_on_a_table() {
        for seed in 0..4u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let table = noisy_plane(
                &mut rng,
                &Rotation3::identity(),
                Point::origin(),
                20_000,
                0.25,
                0.001,
            );
            let (cx, cy) = (rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
            let object = box_surface(
                Point::new(cx - 0.04, cy - 0.03, 0.0),
                Point::new(cx + 0.04, cy + 0.03, 0.08),
                0.004,
            );
            // A tall wall with more points than the table (must not be taken as the table),
            // a distractor outside the ROI and some points below the table.
            let wall: Vec<Point> = (0..30_000)
                .map(|_| {
                    Point::new(
                        0.3,
                        rng.random_range(-0.25..0.25),
                        rng.random_range(0.01..0.5),
                    )
                })
                .collect();
            let below: Vec<Point> = (0..100)
                .map(|i| Point::new(0.0, i as f32 * 0.001, -0.05))
                .collect();
            let cloud = Cloud {
                points: [table.clone(), object.clone(), wall, below].concat(),
            };
            let params = TableParams {
                roi: Some(Roi {
                    centre_xy: (cx, cy),
                    radius: 0.15,
                }),
                ransac: RansacParams {
                    seed,
                    ..Default::default()
                },
                ..Default::default()
            };
            let ctx = format!("seed {seed}: box centre ({cx}, {cy})");
            let split = split_table(&cloud, &params).unwrap();
            assert!(
                split.plane.normal.z > 0.9999,
                "{ctx}: {:?}",
                split.plane.normal
            );
            // The box's bottom ring is within the inlier band, so it joins the table.
            let ring = object
                .iter()
                .filter(|p| p.z <= params.ransac.distance)
                .count();
            assert_eq!(split.table.len(), table.len() + ring, "{ctx}");
            let expected: Vec<Point> = object.iter().filter(|p| p.z > 0.006).copied().collect();
            assert_eq!(split.object.points, expected, "{ctx}");
        }
    }

    #[test]
    fn split_table_validates_params() {
        let cloud = Cloud {
            points: vec![Point::origin(); 10],
        };
        let bad = TableParams {
            max_tilt: -0.1,
            ..Default::default()
        };
        assert!(matches!(
            split_table(&cloud, &bad),
            Err(PerceptionError::InvalidParameter {
                name: "max_tilt",
                ..
            })
        ));
        let bad = TableParams {
            roi: Some(Roi {
                centre_xy: (0.0, 0.0),
                radius: 0.0,
            }),
            ..Default::default()
        };
        assert!(matches!(
            split_table(&cloud, &bad),
            Err(PerceptionError::InvalidParameter {
                name: "roi.radius",
                ..
            })
        ));
        // Only a vertical wall: no horizontal candidate exists.
        let wall: Vec<Point> = (0..400)
            .map(|i| Point::new(0.0, (i % 20) as f32 * 0.01, (i / 20) as f32 * 0.01))
            .collect();
        assert!(matches!(
            split_table(&Cloud { points: wall }, &TableParams::default()),
            Err(PerceptionError::NoPlane { .. })
        ));
    }
}
