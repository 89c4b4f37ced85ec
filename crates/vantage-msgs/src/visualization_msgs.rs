//! `visualization_msgs`: Marker (the full Jazzy field list, with the texture and
//! embedded-mesh fields) and MarkerArray.

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Duration;
use crate::geometry_msgs::{Point, Pose, Vector3};
use crate::ros_type;
use crate::sensor_msgs::CompressedImage;
use crate::std_msgs::{ColorRGBA, Header};

/// `visualization_msgs/msg/UVCoordinate`: a texture coordinate in `[0, 1]`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct UVCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}
ros_type!(
    UVCoordinate,
    "visualization_msgs/msg/UVCoordinate",
    [("u", "float32"), ("v", "float32")]
);

/// `visualization_msgs/msg/MeshFile`: a mesh embedded in a marker.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name (its extension selects the parser).
    pub filename: String,
    /// The raw file.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}
ros_type!(
    MeshFile,
    "visualization_msgs/msg/MeshFile",
    [("filename", "string"), ("data", "uint8[]")]
);

/// `visualization_msgs/msg/Marker` (Jazzy).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Stamp and frame of `pose`.
    pub header: Header,
    /// Namespace; (`ns`, `id`) identifies a marker.
    pub ns: String,
    /// Id within `ns`.
    pub id: i32,
    /// Shape: [`Marker::ARROW`], [`Marker::SPHERE`], ...
    #[serde(rename = "type")]
    pub type_: i32,
    /// [`Marker::ADD`], [`Marker::DELETE`] or [`Marker::DELETEALL`].
    pub action: i32,
    /// Pose of the marker in `header.frame_id`.
    pub pose: Pose,
    /// Size (meaning depends on `type_`).
    pub scale: Vector3,
    /// Colour of the whole marker.
    pub color: ColorRGBA,
    /// How long the marker lasts; zero = forever.
    pub lifetime: Duration,
    /// Re-transform into the current frame every update.
    pub frame_locked: bool,
    /// Points of list and strip types.
    pub points: Vec<Point>,
    /// Per-point colours (empty or one per point).
    pub colors: Vec<ColorRGBA>,
    /// Texture URI (`embedded://name` uses `texture`).
    pub texture_resource: String,
    /// Embedded texture image.
    pub texture: CompressedImage,
    /// Texture coordinate of each vertex.
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text of `TEXT_VIEW_FACING` markers.
    pub text: String,
    /// Mesh URI of `MESH_RESOURCE` markers (`embedded://name` uses `mesh_file`).
    pub mesh_resource: String,
    /// Embedded mesh.
    pub mesh_file: MeshFile,
    /// Use the mesh's own materials.
    pub mesh_use_embedded_materials: bool,
}
ros_type!(
    Marker,
    "visualization_msgs/msg/Marker",
    [
        ("header", "std_msgs/Header"),
        ("ns", "string"),
        ("id", "int32"),
        ("type", "int32"),
        ("action", "int32"),
        ("pose", "geometry_msgs/Pose"),
        ("scale", "geometry_msgs/Vector3"),
        ("color", "std_msgs/ColorRGBA"),
        ("lifetime", "builtin_interfaces/Duration"),
        ("frame_locked", "bool"),
        ("points", "geometry_msgs/Point[]"),
        ("colors", "std_msgs/ColorRGBA[]"),
        ("texture_resource", "string"),
        ("texture", "sensor_msgs/CompressedImage"),
        ("uv_coordinates", "visualization_msgs/UVCoordinate[]"),
        ("text", "string"),
        ("mesh_resource", "string"),
        ("mesh_file", "visualization_msgs/MeshFile"),
        ("mesh_use_embedded_materials", "bool"),
    ]
);

impl Marker {
    /// Arrow.
    pub const ARROW: i32 = 0;
    /// Cube.
    pub const CUBE: i32 = 1;
    /// Sphere.
    pub const SPHERE: i32 = 2;
    /// Cylinder.
    pub const CYLINDER: i32 = 3;
    /// Line strip through `points`.
    pub const LINE_STRIP: i32 = 4;
    /// Line segments between pairs of `points`.
    pub const LINE_LIST: i32 = 5;
    /// A cube at each point.
    pub const CUBE_LIST: i32 = 6;
    /// A sphere at each point.
    pub const SPHERE_LIST: i32 = 7;
    /// Points.
    pub const POINTS: i32 = 8;
    /// Text facing the viewer.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// Mesh from `mesh_resource`.
    pub const MESH_RESOURCE: i32 = 10;
    /// Triangles from consecutive point triples.
    pub const TRIANGLE_LIST: i32 = 11;
    /// Add or modify.
    pub const ADD: i32 = 0;
    /// Same as ADD.
    pub const MODIFY: i32 = 0;
    /// Delete (`ns`, `id`).
    pub const DELETE: i32 = 2;
    /// Delete every marker of this display (of `ns` if set).
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}
ros_type!(
    MarkerArray,
    "visualization_msgs/msg/MarkerArray",
    [("markers", "visualization_msgs/Marker[]")]
);
