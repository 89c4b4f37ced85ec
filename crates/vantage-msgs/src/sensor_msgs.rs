//! `sensor_msgs`: PointField, PointCloud2, JointState, CompressedImage.
//!
//! Checked conversions between `PointCloud2` and in-memory clouds are in
//! [`crate::pointcloud`].

use serde::{Deserialize, Serialize};

use crate::ros_type;
use crate::std_msgs::Header;

/// `sensor_msgs/msg/PointField`: one field of a `PointCloud2` point.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointField {
    /// Field name (`x`, `rgb`, `intensity`, ...).
    pub name: String,
    /// Byte offset of the field within a point.
    pub offset: u32,
    /// One of the datatype constants ([`PointField::FLOAT32`], ...).
    pub datatype: u8,
    /// Number of elements of the field.
    pub count: u32,
}
ros_type!(
    PointField,
    "sensor_msgs/msg/PointField",
    [
        ("name", "string"),
        ("offset", "uint32"),
        ("datatype", "uint8"),
        ("count", "uint32")
    ]
);

impl PointField {
    /// `int8`.
    pub const INT8: u8 = 1;
    /// `uint8`.
    pub const UINT8: u8 = 2;
    /// `int16`.
    pub const INT16: u8 = 3;
    /// `uint16`.
    pub const UINT16: u8 = 4;
    /// `int32`.
    pub const INT32: u8 = 5;
    /// `uint32`.
    pub const UINT32: u8 = 6;
    /// `float32`.
    pub const FLOAT32: u8 = 7;
    /// `float64`.
    pub const FLOAT64: u8 = 8;

    /// Size in bytes of one element of `datatype`, or `None` for an unknown datatype.
    pub fn datatype_size(datatype: u8) -> Option<u32> {
        match datatype {
            Self::INT8 | Self::UINT8 => Some(1),
            Self::INT16 | Self::UINT16 => Some(2),
            Self::INT32 | Self::UINT32 | Self::FLOAT32 => Some(4),
            Self::FLOAT64 => Some(8),
            _ => None,
        }
    }
}

/// `sensor_msgs/msg/PointCloud2`: a (possibly organized) cloud of packed points.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    /// Stamp and frame of the points.
    pub header: Header,
    /// Rows (1 for an unorganized cloud).
    pub height: u32,
    /// Points per row.
    pub width: u32,
    /// Layout of one point.
    pub fields: Vec<PointField>,
    /// Byte order of `data`.
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row (at least `width * point_step`).
    pub row_step: u32,
    /// `row_step * height` bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    /// True when no point is invalid (non-finite).
    pub is_dense: bool,
}
ros_type!(
    PointCloud2,
    "sensor_msgs/msg/PointCloud2",
    [
        ("header", "std_msgs/Header"),
        ("height", "uint32"),
        ("width", "uint32"),
        ("fields", "sensor_msgs/PointField[]"),
        ("is_bigendian", "bool"),
        ("point_step", "uint32"),
        ("row_step", "uint32"),
        ("data", "uint8[]"),
        ("is_dense", "bool"),
    ]
);

/// `sensor_msgs/msg/JointState`: names with positions (and optionally velocities and
/// efforts; empty when not known).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp (frame unused).
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, radians or metres.
    pub position: Vec<f64>,
    /// Velocities.
    pub velocity: Vec<f64>,
    /// Efforts.
    pub effort: Vec<f64>,
}
ros_type!(
    JointState,
    "sensor_msgs/msg/JointState",
    [
        ("header", "std_msgs/Header"),
        ("name", "string[]"),
        ("position", "float64[]"),
        ("velocity", "float64[]"),
        ("effort", "float64[]"),
    ]
);

/// `sensor_msgs/msg/CompressedImage` (needed by `visualization_msgs/Marker`'s texture).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Stamp and optical frame.
    pub header: Header,
    /// `jpeg`, `png`, ...
    pub format: String,
    /// The compressed image.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}
ros_type!(
    CompressedImage,
    "sensor_msgs/msg/CompressedImage",
    [
        ("header", "std_msgs/Header"),
        ("format", "string"),
        ("data", "uint8[]")
    ]
);
