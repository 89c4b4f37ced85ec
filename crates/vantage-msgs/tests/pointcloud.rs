//! PointCloud2 encode/decode: round trips and every validation failure class.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vantage_core::{Cloud, Point};
use vantage_msgs::sensor_msgs::{PointCloud2, PointField};
use vantage_msgs::std_msgs::Header;
use vantage_msgs::{CloudError, DecodeOptions, DecodedCloud, decode_xyz, encode_cloud, encode_xyz};

fn random_points(rng: &mut ChaCha8Rng, n: usize, nan_every: usize) -> Vec<Point> {
    (0..n)
        .map(|i| {
            if nan_every > 0 && i % nan_every == 0 {
                Point::new(f32::NAN, f32::NAN, f32::NAN)
            } else {
                Point::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(0.1..3.0),
                )
            }
        })
        .collect()
}

fn field(name: &str, offset: u32, datatype: u8) -> PointField {
    PointField {
        name: name.into(),
        offset,
        datatype,
        count: 1,
    }
}

fn valid() -> PointCloud2 {
    encode_xyz(
        Header::default(),
        &[Point::new(1.0, 2.0, 3.0), Point::new(4.0, 5.0, 6.0)],
        2,
        1,
    )
    .unwrap()
}

#[test]
fn organized_round_trip_drops_nans() {
    let seed = 11;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = (32u32, 24u32);
    let pts = random_points(&mut rng, (w * h) as usize, 7);
    let msg = encode_xyz(Header::default(), &pts, w, h).unwrap();
    assert_eq!(
        (msg.width, msg.height, msg.point_step, msg.row_step),
        (w, h, 16, 16 * w)
    );
    assert!(!msg.is_dense);
    let back = DecodedCloud::try_from(&msg).unwrap();
    let finite: Vec<Point> = pts.iter().copied().filter(|p| p.x.is_finite()).collect();
    assert_eq!(back.cloud.points, finite, "seed {seed}");
    assert_eq!(back.dropped_non_finite, pts.len() - finite.len());
    assert_eq!((back.width, back.height), (w, h));
}

#[test]
fn unorganized_round_trip_is_dense() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let cloud = Cloud::from_points_lossy(random_points(&mut rng, 500, 0));
    let msg = encode_cloud(Header::default(), &cloud).unwrap();
    assert!(msg.is_dense);
    assert_eq!((msg.height, msg.width), (1, 500));
    let back = DecodedCloud::try_from(&msg).unwrap();
    assert_eq!(back.cloud, cloud);
    assert_eq!(back.dropped_non_finite, 0);
}

#[test]
fn empty_cloud_round_trips() {
    let msg = encode_cloud(Header::default(), &Cloud::new()).unwrap();
    assert!(msg.data.is_empty());
    assert!(DecodedCloud::try_from(&msg).unwrap().cloud.is_empty());
}

/// A cloud written the way another producer might: given fields, step, padding, order.
fn foreign(
    points: &[[f64; 3]],
    fields: Vec<PointField>,
    point_step: u32,
    row_pad: u32,
    big_endian: bool,
) -> PointCloud2 {
    let width = points.len() as u32;
    let row_step = width * point_step + row_pad;
    let mut data = vec![0xAAu8; row_step as usize];
    for (i, p) in points.iter().enumerate() {
        let base = i * point_step as usize;
        for (axis, v) in ["x", "y", "z"].iter().zip(p) {
            let f = fields.iter().find(|f| f.name == *axis).unwrap();
            let at = base + f.offset as usize;
            let bytes: Vec<u8> = match (f.datatype, big_endian) {
                (PointField::FLOAT64, false) => v.to_le_bytes().to_vec(),
                (PointField::FLOAT64, true) => v.to_be_bytes().to_vec(),
                (_, false) => (*v as f32).to_le_bytes().to_vec(),
                (_, true) => (*v as f32).to_be_bytes().to_vec(),
            };
            data[at..at + bytes.len()].copy_from_slice(&bytes);
        }
    }
    PointCloud2 {
        header: Header::default(),
        height: 1,
        width,
        fields,
        is_bigendian: big_endian,
        point_step,
        row_step,
        data,
        is_dense: true,
    }
}

const PTS: [[f64; 3]; 3] = [[0.5, -0.25, 1.0], [1.5, 2.0, -3.0], [0.0, 0.125, 7.0]];

fn expected() -> Vec<Point> {
    PTS.iter()
        .map(|p| Point::new(p[0] as f32, p[1] as f32, p[2] as f32))
        .collect()
}

#[test]
fn extra_fields_and_row_padding_are_skipped() {
    // PCL PointXYZRGB-like layout: x y z pad rgb(float32 @16) intensity(@20), step 32.
    let fields = vec![
        field("x", 0, PointField::FLOAT32),
        field("y", 4, PointField::FLOAT32),
        field("z", 8, PointField::FLOAT32),
        field("rgb", 16, PointField::FLOAT32),
        field("intensity", 20, PointField::UINT16),
    ];
    let msg = foreign(&PTS, fields, 32, 8, false);
    assert_eq!(
        decode_xyz(&msg, &DecodeOptions::default())
            .unwrap()
            .cloud
            .points,
        expected()
    );
}

#[test]
fn float64_and_big_endian_and_reordered_fields_decode() {
    let fields = vec![
        field("z", 0, PointField::FLOAT64),
        field("x", 8, PointField::FLOAT64),
        field("y", 16, PointField::FLOAT32),
    ];
    for be in [false, true] {
        let msg = foreign(&PTS, fields.clone(), 24, 0, be);
        assert_eq!(
            decode_xyz(&msg, &DecodeOptions::default())
                .unwrap()
                .cloud
                .points,
            expected(),
            "big endian {be}"
        );
    }
}

#[test]
fn multi_row_padding_is_honoured() {
    let fields = vec![
        field("x", 0, PointField::FLOAT32),
        field("y", 4, PointField::FLOAT32),
        field("z", 8, PointField::FLOAT32),
    ];
    let one = foreign(&PTS[..2], fields, 12, 4, false); // 2 points/row, 4 bytes row pad
    let mut msg = one.clone();
    msg.height = 2;
    msg.data.extend_from_slice(&one.data);
    let got = decode_xyz(&msg, &DecodeOptions::default())
        .unwrap()
        .cloud
        .points;
    let e = expected();
    assert_eq!(got, vec![e[0], e[1], e[0], e[1]]);
}

fn err(msg: &PointCloud2) -> CloudError {
    decode_xyz(msg, &DecodeOptions::default()).expect_err("must be rejected")
}

#[test]
fn size_errors() {
    let mut m = valid();
    m.data.pop();
    assert_eq!(
        err(&m),
        CloudError::DataLength {
            expected: 32,
            actual: 31
        }
    );
    let mut m = valid();
    m.data.extend_from_slice(&[0; 16]);
    assert_eq!(
        err(&m),
        CloudError::DataLength {
            expected: 32,
            actual: 48
        }
    );
    let mut m = valid();
    m.row_step = 31;
    assert!(matches!(
        err(&m),
        CloudError::RowStepTooSmall {
            row_step: 31,
            width: 2,
            point_step: 16
        }
    ));
    let mut m = valid();
    m.width = u32::MAX;
    m.height = u32::MAX;
    assert!(matches!(err(&m), CloudError::TooManyPoints { .. }));
    let opts = DecodeOptions {
        max_points: u64::MAX,
    };
    assert_eq!(
        decode_xyz(&m, &opts),
        Err(CloudError::Overflow {
            what: "width * point_step"
        })
    );
    let small = DecodeOptions { max_points: 1 };
    assert_eq!(
        decode_xyz(&valid(), &small),
        Err(CloudError::TooManyPoints { points: 2, max: 1 })
    );
}

#[test]
fn field_errors() {
    let mut m = valid();
    m.fields.retain(|f| f.name != "y");
    assert!(matches!(
        err(&m),
        CloudError::MissingField { name: "y", .. }
    ));
    let mut m = valid();
    m.fields[2].datatype = PointField::UINT16;
    assert_eq!(
        err(&m),
        CloudError::UnsupportedDatatype {
            name: "z",
            datatype: PointField::UINT16
        }
    );
    let mut m = valid();
    m.fields[0].count = 0;
    assert_eq!(err(&m), CloudError::ZeroCount { name: "x" });
    let mut m = valid();
    m.fields[1].offset = 13;
    assert_eq!(
        err(&m),
        CloudError::FieldOutOfBounds {
            name: "y",
            offset: 13,
            size: 4,
            point_step: 16
        }
    );
    let mut m = valid();
    m.fields[0].offset = u32::MAX;
    assert!(matches!(
        err(&m),
        CloudError::FieldOutOfBounds { name: "x", .. }
    ));
    // A zero point_step can hold no field.
    let mut m = valid();
    m.point_step = 0;
    assert!(matches!(
        err(&m),
        CloudError::FieldOutOfBounds { point_step: 0, .. }
    ));
}

#[test]
fn encode_errors() {
    let p = [Point::new(0.0, 0.0, 0.0); 3];
    assert_eq!(
        encode_xyz(Header::default(), &p, 2, 2),
        Err(CloudError::PointCountMismatch {
            points: 3,
            width: 2,
            height: 2
        })
    );
}
