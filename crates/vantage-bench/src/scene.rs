//! The benchmark scene: the table with a square prism and a glass standing on it, and
//! the viewpoints it is seen from.

use nalgebra::{Point3, Translation3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vantage_core::{Direction, Pose};
use vantage_sim::{
    BuiltinObject, Mesh, PoseSampling, SampleError, TableSpec, Viewpoint, Viewsphere,
    sample_object_pose,
};

/// The objects on the table and where their footprints are centred (world x, y), m.
pub const OBJECTS: [(BuiltinObject, [f64; 2]); 2] = [
    (BuiltinObject::SquarePrism, [0.0, -0.06]),
    (BuiltinObject::Glass, [0.0, 0.06]),
];

/// The main viewpoint (azimuth 0: the camera on the +x side, 40 degrees from the
/// vertical), from which every single-view operation is timed.
pub const VIEWPOINT: Viewpoint = Viewpoint {
    azimuth: 0.0,
    polar: 0.7,
};

/// Step between the views fused for grasp synthesis, radians (the paper's 20 degrees).
pub const STEP: f64 = 0.349_065_850_398_865_9;

/// The table, the objects and the viewsphere around them.
#[derive(Debug, Clone)]
pub struct BenchScene {
    /// Table top and both posed objects as one world-frame mesh.
    pub mesh: Mesh,
    /// The viewsphere (default radius) around the objects' common bounding box.
    pub sphere: Viewsphere,
}

impl BenchScene {
    /// Builds the scene: each object standing, with a seeded random yaw.
    ///
    /// # Errors
    /// Whatever [`sample_object_pose`] returns (it cannot fail for the built-ins).
    ///
    /// ```
    /// let scene = vantage_bench::BenchScene::new().unwrap();
    /// let (lo, hi) = scene.mesh.bounds().unwrap();
    /// assert!(lo.z.abs() < 1e-6 && hi.z > 0.15);
    /// ```
    pub fn new() -> Result<Self, SampleError> {
        let mut mesh = TableSpec::default().mesh();
        let mut objects = Mesh::default();
        let sampling = PoseSampling {
            standing_probability: 1.0,
            xy_range: 0.0,
            ..PoseSampling::default()
        };
        for (seed, (object, [x, y])) in OBJECTS.into_iter().enumerate() {
            let shape = object.mesh();
            let mut rng = ChaCha8Rng::seed_from_u64(seed as u64 + 1);
            let pose = sample_object_pose(&shape, &mut rng, &sampling)?;
            objects.append(&shape.transformed(&(Translation3::new(x, y, 0.0) * pose)));
        }
        let centre = objects
            .bounds()
            .map(|(lo, hi)| nalgebra::center(&lo, &hi).cast())
            .unwrap_or_else(Point3::origin);
        mesh.append(&objects);
        Ok(Self {
            mesh,
            sphere: Viewsphere::around(centre),
        })
    }

    /// world <- camera optical frame at the main viewpoint.
    pub fn camera_pose(&self) -> Pose {
        self.sphere.camera_pose(VIEWPOINT)
    }

    /// The three views fused for grasp synthesis: the main viewpoint and one step to
    /// either side of it (image east and west).
    pub fn fusion_poses(&self) -> [Pose; 3] {
        [None, Some(Direction::E), Some(Direction::W)].map(|d| {
            let vp = d.map_or(VIEWPOINT, |d| self.sphere.step(VIEWPOINT, d, STEP));
            self.sphere.camera_pose(vp)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vantage_sim::DepthCamera;

    #[test]
    fn both_objects_stand_on_the_table_where_placed() {
        let scene = BenchScene::new().unwrap();
        let table_vertices = TableSpec::default().mesh().vertices.len();
        let objects = &scene.mesh.vertices[table_vertices..];
        for (_, [x, y]) in OBJECTS {
            let near: Vec<_> = objects
                .iter()
                .filter(|v| (f64::from(v.x) - x).hypot(f64::from(v.y) - y) < 0.05)
                .collect();
            assert!(!near.is_empty(), "no object vertex near ({x}, {y})");
            let lowest = near.iter().map(|v| v.z).fold(f32::INFINITY, f32::min);
            assert!(
                lowest.abs() < 1e-5,
                "object at ({x}, {y}) floats at {lowest}"
            );
        }
    }

    #[test]
    fn the_main_view_sees_both_objects_and_fills_the_image_with_table() {
        let scene = BenchScene::new().unwrap();
        let camera = DepthCamera::default();
        let image = camera.render(&scene.mesh, &scene.camera_pose(), 0).unwrap();
        let world = image.cloud().transformed(&scene.camera_pose());
        let total = (camera.intrinsics.width * camera.intrinsics.height) as usize;
        assert!(
            world.len() * 10 >= total * 9,
            "{} of {total} hit",
            world.len()
        );
        for (_, [x, y]) in OBJECTS {
            let on_object = world
                .points
                .iter()
                .filter(|p| p.z > 0.01 && (f64::from(p.x) - x).hypot(f64::from(p.y) - y) < 0.05)
                .count();
            assert!(
                on_object > 1000,
                "{on_object} points on the object at ({x}, {y})"
            );
        }
    }

    #[test]
    fn fusion_views_are_distinct_and_on_the_sphere() {
        let scene = BenchScene::new().unwrap();
        let poses = scene.fusion_poses();
        for (i, p) in poses.iter().enumerate() {
            let r = (Point3::from(p.translation.vector) - scene.sphere.centre).norm();
            assert!(
                (r - scene.sphere.radius).abs() < 1e-9,
                "view {i} at radius {r}"
            );
            for q in &poses[i + 1..] {
                let d = (p.translation.vector - q.translation.vector).norm();
                assert!(d > 0.1, "views only {d} m apart");
            }
        }
    }
}
