//! `std_srvs`: Trigger.

use serde::{Deserialize, Serialize};

use crate::{ros_service, ros_type};

/// `std_srvs/srv/Trigger` request: no fields.
///
/// rosidl gives every empty message one `uint8 structure_needs_at_least_one_member`
/// (C and C++ have no empty structs) and rclcpp/rclpy put that byte on the wire, so
/// this type carries it too.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerRequest {
    /// Always 0; rosidl's placeholder member.
    pub structure_needs_at_least_one_member: u8,
}
ros_type!(
    TriggerRequest,
    "std_srvs/srv/Trigger_Request",
    [("structure_needs_at_least_one_member", "uint8")]
);

/// `std_srvs/srv/Trigger` response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether the trigger succeeded.
    pub success: bool,
    /// Informational, e.g. an error message.
    pub message: String,
}
ros_type!(
    TriggerResponse,
    "std_srvs/srv/Trigger_Response",
    [("success", "bool"), ("message", "string")]
);

ros_service!(
    /// `std_srvs/srv/Trigger`.
    Trigger,
    "std_srvs/srv/Trigger",
    TriggerRequest,
    TriggerResponse
);
