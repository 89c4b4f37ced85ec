//! PointCloud2 decoding: arbitrary headers, field tables and data (built from the input,
//! so sizes and offsets hit their edge cases), and arbitrary CDR bytes as a peer would
//! send them. `decode_xyz` must return `Ok` or `Err`, never panic or allocate beyond
//! the data it was given; an `Ok` cloud holds only finite points.
#![no_main]

use byteorder::LittleEndian;
use libfuzzer_sys::fuzz_target;
use vantage_msgs::sensor_msgs::{PointCloud2, PointField};
use vantage_msgs::{DecodeOptions, decode_xyz};

/// Reads little-endian integers off the front of the input.
struct Input<'a>(&'a [u8]);

impl Input<'_> {
    fn u32(&mut self) -> u32 {
        let (head, rest) = self.0.split_at(self.0.len().min(4));
        self.0 = rest;
        let mut b = [0u8; 4];
        b[..head.len()].copy_from_slice(head);
        u32::from_le_bytes(b)
    }
    fn u8(&mut self) -> u8 {
        self.u32() as u8
    }
}

fn check(msg: &PointCloud2, max_points: u64) {
    if let Ok(d) = decode_xyz(msg, &DecodeOptions { max_points }) {
        assert!(d.cloud.len() as u64 <= u64::from(d.width) * u64::from(d.height));
        assert!(d.cloud.len() * msg.point_step as usize <= msg.data.len());
        assert!(
            d.cloud
                .points
                .iter()
                .all(|p| p.x.is_finite() && p.y.is_finite() && p.z.is_finite())
        );
    }
}

fuzz_target!(|bytes: &[u8]| {
    let Some((&mode, rest)) = bytes.split_first() else {
        return;
    };
    if mode & 1 == 1 {
        // The wire: CDR bytes as RustDDS hands them to the subscription.
        if let Ok((msg, _)) = cdr_encoding::from_bytes::<PointCloud2, LittleEndian>(rest) {
            check(&msg, 1 << 20);
        }
        return;
    }
    let mut input = Input(rest);
    // Small sizes mostly, so data lengths can match; the top bit gives huge ones.
    let size = |v: u32| if v & 0x8000_0000 != 0 { v } else { v % 64 };
    let width = size(input.u32());
    let height = size(input.u32());
    let point_step = size(input.u32());
    let row_step = size(input.u32());
    let is_bigendian = input.u8() & 1 == 1;
    let names = ["x", "y", "z", "rgb", "intensity", "X"];
    let fields = (0..input.u8() % 6)
        .map(|_| PointField {
            name: names[usize::from(input.u8()) % names.len()].to_string(),
            offset: size(input.u32()),
            datatype: input.u8() % 10,
            count: input.u32() % 3,
        })
        .collect();
    let max_points = u64::from(input.u32());
    let msg = PointCloud2 {
        width,
        height,
        point_step,
        row_step,
        is_bigendian,
        fields,
        data: input.0.to_vec(),
        ..Default::default()
    };
    check(&msg, max_points);
});
