//! `tf2_msgs`: TFMessage, the type of `/tf` and `/tf_static`.

use serde::{Deserialize, Serialize};

use crate::geometry_msgs::TransformStamped;
use crate::ros_type;

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}
ros_type!(
    TFMessage,
    "tf2_msgs/msg/TFMessage",
    [("transforms", "geometry_msgs/TransformStamped[]")]
);
