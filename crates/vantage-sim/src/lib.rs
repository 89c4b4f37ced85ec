//! Simulation: URDF arm kinematics, viewsphere, objects, scenes and depth rendering.
//!
//! - [`robot`]: the arm from `urdf/vantage_arm.urdf` (urdf-rs), FK of every link, TF
//!   lists, and a fast numerical IK of the camera optical frame.
//! - [`viewsphere`]: viewpoints on the sphere around the object, steps in image
//!   directions, and reaching a viewpoint with the arm.
//! - [`mesh`] and [`objects`]: triangle meshes (OBJ / STL I/O) and the built-in objects.
//! - [`scene`]: an object posed on the table, random object poses and start viewpoints.
//! - [`camera`]: the z-buffer depth camera.

pub mod camera;
pub mod mesh;
pub mod objects;
pub mod robot;
pub mod scene;
pub mod viewsphere;

pub use camera::{CameraError, DepthCamera, DepthImage};
pub use mesh::{Mesh, MeshError, load_mesh, write_obj};
pub use objects::{BuiltinObject, ObjectSpecError, ParseObjectError, object_mesh};
pub use robot::{FrameTransform, IkError, JointLimits, Robot, RobotError};
pub use scene::{PoseSampling, SampleError, Scene, TableSpec, sample_object_pose, sample_start};
pub use viewsphere::{Viewpoint, Viewsphere, WorkspaceViolation, reach};
