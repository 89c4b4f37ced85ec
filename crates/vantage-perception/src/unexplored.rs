//! The unexplored region: virtual points filling the space around the object that no
//! view has yet seen through.

use vantage_core::{Cloud, Point, Pose};

use crate::error::{PerceptionError, finite_points, positive};

/// A region may hold at most this many virtual points.
const MAX_REGION_POINTS: u128 = 4_000_000;
/// The z-buffer of one view may hold at most this many bins; a view needing more
/// (an extremely wide view at a tiny bin) is binned coarser, by doubling the bin.
const MAX_BINS: u128 = 1 << 22;
/// Camera points nearer than this along the optical axis are ignored (metres).
const MIN_DEPTH: f32 = 1e-6;

/// Parameters of [`UnexploredRegion`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UnexploredParams {
    /// Spacing of the virtual points' regular grid, metres. Default 0.01.
    pub spacing: f32,
    /// The region is the object's first-view bounding box scaled by this horizontally
    /// (about its centre) and vertically up to `scale * top height`. Default 1.5.
    pub scale: f32,
    /// A virtual point is carved only when the view's surface lies more than this
    /// beyond it along the optical axis, metres. Default 0.01.
    pub margin: f32,
    /// Lowest virtual point height above the table top (z = 0), metres. Default 0.005.
    pub min_height: f32,
    /// Angular bin of the view's z-buffer (tangent-plane coordinates `x/z`, `y/z`),
    /// radians. Default 0.004 (about two pixels of a 640x480, 69 degree camera). It should
    /// be at least the camera's angular pixel pitch: bins no pixel falls in are empty and
    /// keep their virtual points.
    pub bin: f32,
}

impl Default for UnexploredParams {
    fn default() -> Self {
        Self {
            spacing: 0.01,
            scale: 1.5,
            margin: 0.01,
            min_height: 0.005,
            bin: 0.004,
        }
    }
}

impl UnexploredParams {
    fn validate(&self) -> Result<(), PerceptionError> {
        positive("spacing", self.spacing)?;
        positive("scale", self.scale)?;
        positive("bin", self.bin)?;
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(PerceptionError::InvalidParameter {
                name: "margin",
                value: f64::from(self.margin),
                expected: "a non-negative finite number",
            });
        }
        if !self.min_height.is_finite() {
            return Err(PerceptionError::InvalidParameter {
                name: "min_height",
                value: f64::from(self.min_height),
                expected: "a finite number",
            });
        }
        Ok(())
    }
}

/// Virtual points (world frame) marking space around the object not yet seen through.
///
/// Created once from the first view's object points ([`UnexploredRegion::init`]) and
/// carved by every view ([`UnexploredRegion::carve`]); it only ever shrinks.
#[derive(Debug, Clone)]
pub struct UnexploredRegion {
    params: UnexploredParams,
    points: Vec<Point>,
    /// The z-buffer of the last carve, reused.
    zbuf: Vec<f32>,
}

impl UnexploredRegion {
    /// Fills the region around the object with a regular grid of virtual points.
    ///
    /// With the object's axis-aligned bounds `lo..hi` (world frame), the region spans
    /// x in `cx ± scale * (hi.x - lo.x) / 2` (likewise y) about the bounds' centre and
    /// z from `min_height` up to `scale * hi.z` (at least one layer at `min_height`).
    /// Points sit every `spacing` metres, centred horizontally in that box, with the
    /// bottom layer at `min_height`; ordered by z, then y, then x.
    ///
    /// # Errors
    /// [`PerceptionError::TooFewPoints`] for an empty object,
    /// [`PerceptionError::InvalidParameter`] for bad params and
    /// [`PerceptionError::TooLarge`] beyond 4 million virtual points.
    ///
    /// ```
    /// use vantage_core::{Cloud, Point};
    /// use vantage_perception::{UnexploredParams, UnexploredRegion};
    /// let object = Cloud::from_points_lossy([Point::new(-0.02, -0.02, 0.0), Point::new(0.02, 0.02, 0.04)]);
    /// let region = UnexploredRegion::init(&object, &UnexploredParams::default()).unwrap();
    /// // 0.06 m wide at 1 cm: 7 x 7 columns; z from 0.005 to 0.06: 6 layers.
    /// assert_eq!(region.len(), 7 * 7 * 6);
    /// ```
    pub fn init(object_world: &Cloud, params: &UnexploredParams) -> Result<Self, PerceptionError> {
        params.validate()?;
        finite_points(&object_world.points)?;
        let (lo, hi) = object_world
            .bounds()
            .ok_or(PerceptionError::TooFewPoints { needed: 1, got: 0 })?;
        let s = f64::from(params.spacing);
        let count = |extent: f64| (extent / s).floor() + 1.0;
        let half = |a: usize| f64::from(hi[a] - lo[a]) * 0.5 * f64::from(params.scale);
        let top = (f64::from(params.scale) * f64::from(hi.z)).max(f64::from(params.min_height));
        let n = [
            count(2.0 * half(0)),
            count(2.0 * half(1)),
            count(top - f64::from(params.min_height)),
        ];
        let total = n[0] * n[1] * n[2];
        if total > MAX_REGION_POINTS as f64 {
            return Err(PerceptionError::TooLarge {
                what: "unexplored region",
                needed: total as u128,
                limit: MAX_REGION_POINTS,
            });
        }
        let n = n.map(|v| v as usize);
        let start = |a: usize| f64::from(lo[a] + hi[a]) * 0.5 - (n[a] - 1) as f64 * s * 0.5;
        let (x0, y0, z0) = (start(0), start(1), f64::from(params.min_height));
        let mut points = Vec::with_capacity(n[0] * n[1] * n[2]);
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    points.push(Point::new(
                        (x0 + i as f64 * s) as f32,
                        (y0 + j as f64 * s) as f32,
                        (z0 + k as f64 * s) as f32,
                    ));
                }
            }
        }
        Ok(Self {
            params: *params,
            points,
            zbuf: Vec::new(),
        })
    }

    /// Removes the virtual points this view saw through; returns how many.
    ///
    /// `view_points_camera` is the view's own cloud in its camera optical frame (z
    /// forward) and `world_from_camera` the camera pose. The view is rasterised into a
    /// z-buffer over tangent-plane coordinates `(x/z, y/z)` binned at `params.bin`,
    /// keeping the nearest depth per bin, which needs no intrinsics. A virtual point is
    /// removed when its bin's depth exceeds the point's own depth by more than `margin`
    /// (the ray passed beyond it through free space); it is kept when it is behind or
    /// within `margin` of the surface, when its bin is empty (no return, or outside the
    /// view) and when it is behind the camera. Points of the view with non-positive
    /// depth are ignored.
    ///
    /// ```
    /// use vantage_core::{Cloud, Point, Pose};
    /// use vantage_perception::{UnexploredParams, UnexploredRegion};
    /// let object = Cloud::from_points_lossy([Point::new(-0.02, -0.02, 0.0), Point::new(0.02, 0.02, 0.04)]);
    /// let mut region = UnexploredRegion::init(&object, &UnexploredParams::default()).unwrap();
    /// // A camera at z = 1 looking down (optical z = world -z) sees a floor at z = -0.5
    /// // behind the whole region: everything is carved.
    /// let pose = Pose::from_parts(nalgebra::Translation3::new(0.0, 0.0, 1.0),
    ///     nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI));
    /// let floor: Vec<Point> = (0..200 * 200)
    ///     .map(|i| Point::new((i % 200) as f32 * 0.001 - 0.1, (i / 200) as f32 * 0.001 - 0.1, 1.5))
    ///     .collect();
    /// let before = region.len();
    /// assert_eq!(region.carve(&Cloud::from_points_lossy(floor), &pose), before);
    /// assert!(region.is_empty());
    /// ```
    pub fn carve(&mut self, view_points_camera: &Cloud, world_from_camera: &Pose) -> usize {
        let view = &view_points_camera.points;
        let visible = || view.iter().filter(|p| p.z > MIN_DEPTH);
        let Some((umin, umax, vmin, vmax)) =
            visible().fold(None, |acc: Option<(f32, f32, f32, f32)>, p| {
                let iz = 1.0 / p.z;
                let (u, v) = (p.x * iz, p.y * iz);
                if !(u.is_finite() && v.is_finite()) {
                    return acc;
                }
                Some(match acc {
                    None => (u, u, v, v),
                    Some((a, b, c, d)) => (a.min(u), b.max(u), c.min(v), d.max(v)),
                })
            })
        else {
            return 0;
        };
        let mut bin = self.params.bin;
        let (nu, nv) = loop {
            let nu = ((f64::from(umax) - f64::from(umin)) / f64::from(bin)).floor() + 1.0;
            let nv = ((f64::from(vmax) - f64::from(vmin)) / f64::from(bin)).floor() + 1.0;
            if nu * nv <= MAX_BINS as f64 {
                break (nu as usize, nv as usize);
            }
            bin *= 2.0;
        };
        let inv = 1.0 / bin;
        let (nu_f, nv_f) = (nu as f32, nv as f32);
        // The bin of camera-frame point `q` (depth > 0); truncation is floor here since
        // the offsets are checked non-negative first (NaN fails the checks too).
        let bin_of = |q: &Point| -> Option<usize> {
            let iz = 1.0 / q.z;
            let bu = (q.x * iz - umin) * inv;
            let bv = (q.y * iz - vmin) * inv;
            (bu >= 0.0 && bv >= 0.0 && bu < nu_f && bv < nv_f)
                .then(|| bv as usize * nu + bu as usize)
        };
        self.zbuf.clear();
        self.zbuf.resize(nu * nv, f32::INFINITY);
        for p in visible() {
            if let Some(b) = bin_of(p) {
                let slot = &mut self.zbuf[b];
                *slot = slot.min(p.z);
            }
        }
        let camera_from_world: nalgebra::Isometry3<f32> = world_from_camera.inverse().cast();
        let margin = self.params.margin;
        let zbuf = &self.zbuf;
        let before = self.points.len();
        self.points.retain(|p| {
            let q = camera_from_world * p;
            if q.z <= MIN_DEPTH {
                return true;
            }
            match bin_of(&q) {
                // An empty bin holds +inf and must keep the point: compare finite only.
                Some(b) => !(zbuf[b].is_finite() && zbuf[b] > q.z + margin),
                None => true,
            }
        });
        before - self.points.len()
    }

    /// The remaining virtual points, world frame.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// The remaining virtual points as a cloud.
    pub fn cloud(&self) -> Cloud {
        Cloud {
            points: self.points.clone(),
        }
    }

    /// Number of remaining virtual points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether every virtual point has been carved.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The parameters the region was created with.
    pub fn params(&self) -> &UnexploredParams {
        &self.params
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cube(half: f32, height: f32) -> Cloud {
        Cloud {
            points: vec![
                Point::new(-half, -half, 0.0),
                Point::new(half, half, height),
            ],
        }
    }

    /// The pose of a camera at `eye` whose optical axes are the world vectors x, y, z.
    fn pose(eye: Vector3<f64>, x: Vector3<f64>, y: Vector3<f64>, z: Vector3<f64>) -> Pose {
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        Pose::from_parts(
            Translation3::from(eye),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    #[test]
    fn init_fills_the_scaled_box() {
        let params = UnexploredParams::default();
        let region = UnexploredRegion::init(&cube(0.05, 0.1), &params).unwrap();
        let (lo, hi) = region.cloud().bounds().unwrap();
        // x, y: 0.15 m at 1 cm is 16 columns centred on 0; z: 0.005..=0.145, 15 layers.
        assert_eq!(region.len(), 16 * 16 * 15);
        assert!(
            (lo.x + 0.075).abs() < 1e-6 && (hi.x - 0.075).abs() < 1e-6,
            "{lo:?} {hi:?}"
        );
        assert!(
            (lo.z - 0.005).abs() < 1e-6 && hi.z <= 0.15 && hi.z > 0.14,
            "{lo:?} {hi:?}"
        );
        assert!(region.points().iter().all(|p| p.z >= params.min_height));
        let flat = UnexploredRegion::init(&cube(0.05, 0.0), &params).unwrap();
        assert_eq!(flat.len(), 16 * 16);
    }

    #[test]
    fn init_rejects_bad_input() {
        let p = UnexploredParams::default();
        assert!(matches!(
            UnexploredRegion::init(&Cloud::new(), &p),
            Err(PerceptionError::TooFewPoints { .. })
        ));
        for bad in [
            UnexploredParams { spacing: 0.0, ..p },
            UnexploredParams { bin: f32::NAN, ..p },
            UnexploredParams { margin: -0.01, ..p },
        ] {
            assert!(matches!(
                UnexploredRegion::init(&cube(0.05, 0.1), &bad),
                Err(PerceptionError::InvalidParameter { .. })
            ));
        }
        let huge = UnexploredParams { spacing: 1e-4, ..p };
        assert!(matches!(
            UnexploredRegion::init(&cube(0.05, 0.1), &huge),
            Err(PerceptionError::TooLarge { .. })
        ));
    }

    #[test]
    fn wall_behind_region_carves_exactly_the_free_space() {
        let params = UnexploredParams::default();
        let window = 0.08f32; // the view's half extent in tangent-plane coordinates
        for seed in 0..8u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let yaw = rng.random_range(-0.1..0.1f64);
            let eye = Vector3::new(
                rng.random_range(-0.02..0.02),
                -0.6,
                rng.random_range(0.03..0.07),
            );
            let depth = 0.6 + rng.random_range(-0.03..0.03f32);
            let forward = Vector3::new(yaw.sin(), yaw.cos(), 0.0);
            let right = Vector3::new(yaw.cos(), -yaw.sin(), 0.0);
            let world_from_camera = pose(eye, right, -Vector3::z(), forward);
            let steps = (2.0 * window / 0.001).round() as usize;
            let wall: Vec<Point> = (0..=steps)
                .flat_map(|i| (0..=steps).map(move |j| (i, j)))
                .map(|(i, j)| {
                    let (u, v) = (i as f32 * 0.001 - window, j as f32 * 0.001 - window);
                    Point::new(u * depth, v * depth, depth)
                })
                .collect();
            let mut region = UnexploredRegion::init(&cube(0.03, 0.06), &params).unwrap();
            let before = region.points().to_vec();
            let removed = region.carve(&Cloud { points: wall }, &world_from_camera);
            let ctx = format!("seed {seed}: yaw {yaw}, eye {eye:?}, wall depth {depth}");
            assert_eq!(removed, before.len() - region.len(), "{ctx}");
            assert!(
                removed > 0 && !region.is_empty(),
                "{ctx}: removed {removed} of {}",
                before.len()
            );
            let camera_from_world: nalgebra::Isometry3<f32> = world_from_camera.inverse().cast();
            let kept: std::collections::HashSet<[u32; 3]> = region
                .points()
                .iter()
                .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                .collect();
            let (mut checked_removed, mut checked_kept) = (0, 0);
            for p in &before {
                let q = camera_from_world * p;
                let (u, v) = (q.x / q.z, q.y / q.z);
                let is_kept = kept.contains(&[p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]);
                let inside = u.abs() <= window - params.bin && v.abs() <= window - params.bin;
                let outside = u.abs() > window + params.bin || v.abs() > window + params.bin;
                if outside || q.z > depth - params.margin + 1e-4 {
                    assert!(
                        is_kept,
                        "{ctx}: point {p:?} (camera {q:?}) outside the view or behind the wall was carved"
                    );
                    checked_kept += 1;
                } else if inside && q.z < depth - params.margin - 1e-4 {
                    assert!(
                        !is_kept,
                        "{ctx}: point {p:?} (camera {q:?}) in front of the wall was kept"
                    );
                    checked_removed += 1;
                }
            }
            assert!(
                checked_removed > 20 && checked_kept > 20,
                "{ctx}: {checked_removed} / {checked_kept}"
            );
        }
    }

    /// Depth camera (`w` x `h`, 69 degree horizontal field of view) looking at a box
    /// `lo..hi` on a 1 m table at z = 0: the camera-frame points of every hit pixel.
    fn render(
        world_from_camera: &Pose,
        lo: Vector3<f64>,
        hi: Vector3<f64>,
        w: usize,
        h: usize,
    ) -> Cloud {
        let f = w as f64 / 2.0 / (34.5f64.to_radians()).tan();
        let rot = world_from_camera.rotation;
        let eye = world_from_camera.translation.vector;
        let mut points = Vec::new();
        for j in 0..h {
            for i in 0..w {
                let d_cam = Vector3::new(
                    (i as f64 - w as f64 / 2.0) / f,
                    (j as f64 - h as f64 / 2.0) / f,
                    1.0,
                );
                let d = rot * d_cam;
                // Slab test against the box.
                let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
                for a in 0..3 {
                    let (ta, tb) = ((lo[a] - eye[a]) / d[a], (hi[a] - eye[a]) / d[a]);
                    t0 = t0.max(ta.min(tb));
                    t1 = t1.min(ta.max(tb));
                }
                let mut t = if t0 <= t1 { t0 } else { f64::INFINITY };
                if d.z < 0.0 {
                    let tt = -eye.z / d.z;
                    let hit = eye + d * tt;
                    if hit.x.abs() <= 0.5 && hit.y.abs() <= 0.5 {
                        t = t.min(tt);
                    }
                }
                if t.is_finite() {
                    let p = d_cam * t;
                    points.push(Point::new(p.x as f32, p.y as f32, p.z as f32));
                }
            }
        }
        Cloud { points }
    }

    /// The viewsphere pose (see docs/ARCHITECTURE.md) at `(azimuth, polar)`, radius 0.4.
    fn view_pose(centre: Vector3<f64>, azimuth: f64, polar: f64) -> Pose {
        let eye = centre
            + 0.4
                * Vector3::new(
                    polar.sin() * azimuth.cos(),
                    polar.sin() * azimuth.sin(),
                    polar.cos(),
                );
        let z = (centre - eye).normalize();
        let y = Vector3::new(
            polar.cos() * azimuth.cos(),
            polar.cos() * azimuth.sin(),
            -polar.sin(),
        );
        pose(eye, y.cross(&z), y, z)
    }

    #[test]
    fn region_shrinks_monotonically_around_a_box_and_keeps_its_inside() {
        let params = UnexploredParams::default();
        for seed in 0..3u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let half = Vector3::new(
                rng.random_range(0.02..0.05),
                rng.random_range(0.02..0.05),
                0.0,
            );
            let height = rng.random_range(0.04..0.1);
            let (lo, hi) = (-half, half + Vector3::new(0.0, 0.0, height));
            let centre = Vector3::new(0.0, 0.0, height / 2.0);
            let start_az = rng.random_range(0.0..std::f64::consts::TAU);
            let ctx = format!("seed {seed}: box {lo:?}..{hi:?}, start azimuth {start_az}");
            let first = view_pose(centre, start_az, 0.8);
            let first_view = render(&first, lo, hi, 640, 480);
            let object = first_view
                .transformed(&first)
                .points
                .into_iter()
                .filter(|p| p.z > 0.006)
                .collect();
            let mut region = UnexploredRegion::init(&Cloud { points: object }, &params).unwrap();
            let inside = |p: &Point| {
                (0..3).all(|a| f64::from(p[a]) > lo[a] + 0.005 && f64::from(p[a]) < hi[a] - 0.005)
            };
            let n_inside = region.points().iter().filter(|p| inside(p)).count();
            let mut sizes = vec![region.len()];
            for k in 0..8 {
                let pose = view_pose(
                    centre,
                    start_az + k as f64 * std::f64::consts::FRAC_PI_4,
                    0.8,
                );
                let view = if k == 0 {
                    first_view.clone()
                } else {
                    render(&pose, lo, hi, 640, 480)
                };
                let before = region.len();
                let removed = region.carve(&view, &pose);
                assert_eq!(before - removed, region.len(), "{ctx}");
                sizes.push(region.len());
                assert_eq!(
                    region.points().iter().filter(|p| inside(p)).count(),
                    n_inside,
                    "{ctx}: view {k} carved the box's inside"
                );
            }
            assert!(sizes.windows(2).all(|w| w[1] <= w[0]), "{ctx}: {sizes:?}");
            assert!(
                sizes[1] < sizes[0] && sizes[8] < sizes[1],
                "{ctx}: {sizes:?}"
            );
            // After views all around, only points within the margin band of a surface (the
            // box or the table) or inside the box remain.
            let clearance = 2.0 * f64::from(params.margin);
            for p in region.points() {
                let outside = (0..3).map(|a| {
                    (lo[a] - f64::from(p[a]))
                        .max(f64::from(p[a]) - hi[a])
                        .max(0.0)
                });
                let to_box = outside.map(|d| d * d).sum::<f64>().sqrt();
                assert!(
                    to_box <= clearance || f64::from(p.z) <= clearance,
                    "{ctx}: free point {p:?} kept, {sizes:?}"
                );
            }
        }
    }

    #[test]
    fn empty_or_behind_views_carve_nothing() {
        let mut region =
            UnexploredRegion::init(&cube(0.03, 0.06), &UnexploredParams::default()).unwrap();
        let n = region.len();
        assert_eq!(region.carve(&Cloud::new(), &Pose::identity()), 0);
        // The camera at the origin looks down -z... of the camera frame the region is behind it.
        let behind = pose(
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::x(),
            -Vector3::y(),
            Vector3::z(),
        );
        let floor = Cloud {
            points: vec![Point::new(0.0, 0.0, 2.0); 10],
        };
        assert_eq!(region.carve(&floor, &behind), 0);
        assert_eq!(region.len(), n);
        // Extreme view points (tangent coordinates overflowing to infinity or spanning
        // the whole f32 range) neither hang nor carve anything here.
        let extreme = Cloud {
            points: vec![
                Point::new(3e38, 0.0, 1e-5),
                Point::new(-3e38, 3e38, 1.0),
                Point::new(3e38, -3e38, 1.0),
            ],
        };
        let front = pose(
            Vector3::new(0.0, -1.0, 0.03),
            Vector3::x(),
            -Vector3::z(),
            Vector3::y(),
        );
        assert_eq!(region.carve(&extreme, &front), 0);
        assert_eq!(region.len(), n);
    }
}
