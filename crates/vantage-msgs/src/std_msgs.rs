//! `std_msgs`: Header, String, ColorRGBA.

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;
use crate::ros_type;

/// `std_msgs/msg/Header`: a stamp and the frame the data is expressed in.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// Acquisition time.
    pub stamp: Time,
    /// Coordinate frame of the data.
    pub frame_id: String,
}
ros_type!(
    Header,
    "std_msgs/msg/Header",
    [("stamp", "builtin_interfaces/Time"), ("frame_id", "string")]
);

impl Header {
    /// A header in `frame_id` stamped `stamp`.
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Self {
        Self {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}

/// `std_msgs/msg/String` (named `StringMsg` so it does not shadow `std::string::String`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}
ros_type!(StringMsg, "std_msgs/msg/String", [("data", "string")]);

/// `std_msgs/msg/ColorRGBA`, components in `0..=1`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRGBA {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Alpha (1 = opaque).
    pub a: f32,
}
ros_type!(
    ColorRGBA,
    "std_msgs/msg/ColorRGBA",
    [
        ("r", "float32"),
        ("g", "float32"),
        ("b", "float32"),
        ("a", "float32")
    ]
);
