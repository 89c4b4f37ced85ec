//! The URDF loader: arbitrary text (and the built-in URDF with a byte range of it
//! replaced by the input, to get past the XML parser) must load or give an error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use vantage_sim::Robot;
use vantage_sim::robot::DEFAULT_URDF;

fuzz_target!(|bytes: &[u8]| {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let _ = Robot::from_urdf_str(text);
    // Splice the input into the real URDF at a char boundary picked by its length.
    let base = DEFAULT_URDF;
    let mut at = (text.len() * 7919) % base.len();
    while !base.is_char_boundary(at) {
        at -= 1;
    }
    let mut end = (at + text.len() % 200).min(base.len());
    while !base.is_char_boundary(end) {
        end -= 1;
    }
    let spliced = format!("{}{text}{}", &base[..at], &base[end..]);
    if let Ok(robot) = Robot::from_urdf_str(&spliced) {
        let _ = robot.camera_pose(&robot.home());
        let _ = robot.frame_transforms(&robot.home());
    }
});
