//! Serde through CDR (the `cdr-encoding` crate RustDDS uses): round trips, and byte
//! lengths of known messages against hand-computed CDR layouts.
//!
//! CDR (the XCDR1 encoding ROS 2 uses) aligns every primitive to its own size relative to
//! the start of the payload (after the 4-byte encapsulation header, which RustDDS adds);
//! strings are a u32 length including the NUL, the bytes and the NUL; sequences are a u32
//! count and the elements.

use byteorder::LittleEndian;
use vantage_core::Point;
use vantage_msgs::builtin_interfaces::Time;
use vantage_msgs::std_msgs::Header;
use vantage_msgs::vantage_msgs::{GraspResult, ViewsphereStep};
use vantage_msgs::visualization_msgs::{Marker, MarkerArray};
use vantage_msgs::{RosType, encode_xyz, std_srvs::TriggerRequest};

fn to_cdr<T: RosType>(v: &T) -> Vec<u8> {
    cdr_encoding::to_vec::<T, LittleEndian>(v).expect("serializes")
}

fn round_trip<T: RosType + PartialEq + std::fmt::Debug>(v: &T) -> Vec<u8> {
    let bytes = to_cdr(v);
    let (back, used) = cdr_encoding::from_bytes::<T, LittleEndian>(&bytes).expect("deserializes");
    assert_eq!(&back, v, "{} round trip", T::TYPE_NAME);
    assert_eq!(used, bytes.len(), "{} consumed", T::TYPE_NAME);
    bytes
}

fn align(pos: usize, to: usize) -> usize {
    pos.div_ceil(to) * to
}

/// Length of a CDR string starting at `pos`.
fn string_end(pos: usize, s: &str) -> usize {
    align(pos, 4) + 4 + s.len() + 1
}

#[test]
fn header_layout() {
    let h = Header::new(
        Time {
            sec: 12,
            nanosec: 34,
        },
        "world",
    );
    let bytes = round_trip(&h);
    // sec @0..4, nanosec @4..8, frame_id: len u32 @8..12 = 6, "world\0" @12..18.
    assert_eq!(bytes.len(), 18);
    assert_eq!(&bytes[0..4], &12i32.to_le_bytes());
    assert_eq!(&bytes[8..12], &6u32.to_le_bytes());
    assert_eq!(&bytes[12..18], b"world\0");
}

#[test]
fn pointcloud2_layout() {
    let pts = [
        Point::new(1.0, 2.0, 3.0),
        Point::new(-1.0, 0.5, 9.0),
        Point::new(0.0, 0.0, 1.0),
    ];
    let msg = encode_xyz(
        Header::new(Time::default(), "camera_depth_optical_frame"),
        &pts,
        3,
        1,
    )
    .unwrap();
    let bytes = round_trip(&msg);
    let mut pos = string_end(8, "camera_depth_optical_frame"); // header
    pos = align(pos, 4) + 4 + 4; // height, width
    pos = align(pos, 4) + 4; // fields count
    for f in &msg.fields {
        pos = string_end(pos, &f.name);
        pos = align(pos, 4) + 4; // offset
        pos += 1; // datatype
        pos = align(pos, 4) + 4; // count
    }
    pos += 1; // is_bigendian
    pos = align(pos, 4) + 4 + 4; // point_step, row_step
    pos = align(pos, 4) + 4 + msg.data.len(); // data
    pos += 1; // is_dense
    assert_eq!(bytes.len(), pos);
    // The data block sits right before is_dense: the first point's x is there.
    let data_start = bytes.len() - 1 - msg.data.len();
    assert_eq!(&bytes[data_start..data_start + 4], &1.0f32.to_le_bytes());
    assert_eq!(&bytes[data_start - 4..data_start], &48u32.to_le_bytes());
}

#[test]
fn trigger_request_is_one_byte_like_rosidl() {
    assert_eq!(round_trip(&TriggerRequest::default()).len(), 1);
}

#[test]
fn nested_messages_round_trip() {
    let result = GraspResult {
        success: true,
        reason: String::new(),
        steps: 3,
        policy: "heuristic".into(),
        object: "drill".into(),
        seed: 99,
        directions: vec![0, 4, 7],
        qualities: vec![10.0, 150.5, 171.0, 179.0],
        ..Default::default()
    };
    round_trip(&result);
    round_trip(&ViewsphereStep {
        direction: ViewsphereStep::SE,
        step_deg: 20.0,
        step_index: 2,
        ..Default::default()
    });
    let marker = Marker {
        ns: "grasps".into(),
        id: 3,
        type_: Marker::ARROW,
        text: "q=170".into(),
        ..Default::default()
    };
    round_trip(&MarkerArray {
        markers: vec![marker.clone(), marker],
    });
}
