//! Checked conversions between `sensor_msgs/PointCloud2` and in-memory clouds.
//!
//! Encoding writes fields `x`, `y`, `z` as little-endian `float32` at offsets 0, 4, 8 with
//! `point_step` 16: 4 bytes of padding per point, as `depth_image_proc` and PCL's
//! `PointXYZ` do, so consumers that expect 16-byte aligned points (PCL, RViz) read them
//! without a copy.
//!
//! Decoding validates everything a peer can get wrong before touching `data` (with
//! checked arithmetic; no size computation can overflow), reads `float32` or `float64`
//! coordinates in either byte order, ignores other fields (rgb, intensity, ...) and drops
//! non-finite points, reporting how many.

use vantage_core::{Cloud, Point};

use crate::sensor_msgs::{PointCloud2, PointField};
use crate::std_msgs::Header;

/// Bytes per point written by [`encode_xyz`] (x, y, z float32 + 4 bytes padding).
pub const XYZ_POINT_STEP: u32 = 16;

/// The default [`DecodeOptions::max_points`]: 10 million points (160 MB of xyz).
pub const DEFAULT_MAX_POINTS: u64 = 10_000_000;

/// Why a cloud cannot be encoded or decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CloudError {
    /// `width * height` (or another size) does not fit the integer type.
    #[error("cloud size overflows: {what}")]
    Overflow {
        /// Which computation overflowed.
        what: &'static str,
    },
    /// The number of points given to the encoder is not `width * height`.
    #[error("{points} points given for a {width}x{height} cloud")]
    PointCountMismatch {
        /// Points given.
        points: usize,
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// More points than the configured limit.
    #[error("cloud of {points} points exceeds the limit of {max}")]
    TooManyPoints {
        /// `width * height`.
        points: u64,
        /// The limit.
        max: u64,
    },
    /// A row is shorter than its points.
    #[error("row_step {row_step} is less than width {width} * point_step {point_step}")]
    RowStepTooSmall {
        /// row_step given.
        row_step: u32,
        /// width given.
        width: u32,
        /// point_step given.
        point_step: u32,
    },
    /// `data` is not `row_step * height` bytes.
    #[error("data holds {actual} bytes, expected row_step * height = {expected}")]
    DataLength {
        /// `row_step * height`.
        expected: u64,
        /// `data.len()`.
        actual: usize,
    },
    /// A coordinate field is missing.
    #[error("field {name:?} is missing (fields: {present:?})")]
    MissingField {
        /// `x`, `y` or `z`.
        name: &'static str,
        /// The field names present.
        present: Vec<String>,
    },
    /// A coordinate field has a datatype other than FLOAT32 or FLOAT64.
    #[error("field {name:?} has datatype {datatype}; only FLOAT32 (7) and FLOAT64 (8) are decoded")]
    UnsupportedDatatype {
        /// The field.
        name: &'static str,
        /// Its datatype.
        datatype: u8,
    },
    /// A coordinate field has count 0.
    #[error("field {name:?} has count 0")]
    ZeroCount {
        /// The field.
        name: &'static str,
    },
    /// A coordinate field does not lie within a point.
    #[error(
        "field {name:?} at offset {offset} with size {size} does not fit point_step {point_step}"
    )]
    FieldOutOfBounds {
        /// The field.
        name: &'static str,
        /// Its offset.
        offset: u32,
        /// Its element size.
        size: u32,
        /// point_step given.
        point_step: u32,
    },
}

/// Limits for [`decode_xyz`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeOptions {
    /// Reject clouds with more than this many points (before allocating).
    pub max_points: u64,
}

impl Default for DecodeOptions {
    fn default() -> Self {
        Self {
            max_points: DEFAULT_MAX_POINTS,
        }
    }
}

/// A decoded cloud: the finite points and what was dropped.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DecodedCloud {
    /// The finite points, in row-major order.
    pub cloud: Cloud,
    /// Width of the message.
    pub width: u32,
    /// Height of the message (1 = unorganized).
    pub height: u32,
    /// Points dropped because a coordinate was NaN or infinite.
    pub dropped_non_finite: usize,
}

impl TryFrom<&PointCloud2> for DecodedCloud {
    type Error = CloudError;
    /// [`decode_xyz`] with the default [`DecodeOptions`].
    fn try_from(msg: &PointCloud2) -> Result<Self, CloudError> {
        decode_xyz(msg, &DecodeOptions::default())
    }
}

/// The three xyz fields of a PointCloud2 message.
fn xyz_fields() -> Vec<PointField> {
    ["x", "y", "z"]
        .iter()
        .zip([0u32, 4, 8])
        .map(|(name, offset)| PointField {
            name: (*name).to_string(),
            offset,
            datatype: PointField::FLOAT32,
            count: 1,
        })
        .collect()
}

/// Encodes `width * height` points (row-major) as an xyz `float32` PointCloud2 with
/// `point_step` [`XYZ_POINT_STEP`].
///
/// `height > 1` gives an organized cloud, in which invalid pixels are NaN points;
/// `is_dense` is true exactly when every coordinate is finite.
///
/// ```
/// use vantage_core::Point;
/// use vantage_msgs::{DecodedCloud, encode_xyz, std_msgs::Header};
/// let pts = [Point::new(0.0, 0.0, 1.0), Point::new(f32::NAN, 0.0, 0.0)];
/// let msg = encode_xyz(Header::default(), &pts, 2, 1).unwrap();
/// assert_eq!((msg.point_step, msg.data.len(), msg.is_dense), (16, 32, false));
/// let back = DecodedCloud::try_from(&msg).unwrap();
/// assert_eq!((back.cloud.len(), back.dropped_non_finite), (1, 1));
/// ```
pub fn encode_xyz(
    header: Header,
    points: &[Point],
    width: u32,
    height: u32,
) -> Result<PointCloud2, CloudError> {
    let n = u64::from(width) * u64::from(height); // u32 * u32 fits u64
    if u64::try_from(points.len()).ok() != Some(n) {
        return Err(CloudError::PointCountMismatch {
            points: points.len(),
            width,
            height,
        });
    }
    let row_step = width
        .checked_mul(XYZ_POINT_STEP)
        .ok_or(CloudError::Overflow {
            what: "width * point_step",
        })?;
    let bytes = u64::from(row_step) * u64::from(height);
    let bytes = usize::try_from(bytes).map_err(|_| CloudError::Overflow {
        what: "row_step * height",
    })?;
    let mut data = vec![0u8; bytes];
    let mut is_dense = true;
    for (p, out) in points
        .iter()
        .zip(data.chunks_exact_mut(XYZ_POINT_STEP as usize))
    {
        is_dense &= p.x.is_finite() && p.y.is_finite() && p.z.is_finite();
        out[0..4].copy_from_slice(&p.x.to_le_bytes());
        out[4..8].copy_from_slice(&p.y.to_le_bytes());
        out[8..12].copy_from_slice(&p.z.to_le_bytes());
    }
    Ok(PointCloud2 {
        header,
        height,
        width,
        fields: xyz_fields(),
        is_bigendian: false,
        point_step: XYZ_POINT_STEP,
        row_step,
        data,
        is_dense,
    })
}

/// Encodes an in-memory cloud as an unorganized (`height` 1) xyz PointCloud2.
///
/// ```
/// use vantage_core::{Cloud, Point};
/// use vantage_msgs::{encode_cloud, std_msgs::Header};
/// let msg = encode_cloud(Header::default(), &Cloud::from_points_lossy([Point::new(1.0, 2.0, 3.0)])).unwrap();
/// assert!(msg.is_dense && msg.width == 1 && msg.height == 1);
/// ```
pub fn encode_cloud(header: Header, cloud: &Cloud) -> Result<PointCloud2, CloudError> {
    let width = u32::try_from(cloud.len()).map_err(|_| CloudError::Overflow {
        what: "point count exceeds u32",
    })?;
    encode_xyz(header, &cloud.points, width, 1)
}

/// How to read one coordinate.
#[derive(Debug, Clone, Copy)]
struct Axis {
    offset: usize,
    f64: bool,
}

/// Finds and checks one coordinate field.
fn axis(msg: &PointCloud2, name: &'static str) -> Result<Axis, CloudError> {
    let field =
        msg.fields
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| CloudError::MissingField {
                name,
                present: msg.fields.iter().map(|f| f.name.clone()).collect(),
            })?;
    let size = match field.datatype {
        PointField::FLOAT32 => 4u32,
        PointField::FLOAT64 => 8u32,
        datatype => return Err(CloudError::UnsupportedDatatype { name, datatype }),
    };
    if field.count == 0 {
        return Err(CloudError::ZeroCount { name });
    }
    let end = u64::from(field.offset) + u64::from(size);
    if end > u64::from(msg.point_step) {
        return Err(CloudError::FieldOutOfBounds {
            name,
            offset: field.offset,
            size,
            point_step: msg.point_step,
        });
    }
    // offset < point_step <= u32::MAX, and usize is at least 32 bits on supported targets.
    let offset = usize::try_from(field.offset).map_err(|_| CloudError::Overflow {
        what: "field offset",
    })?;
    Ok(Axis {
        offset,
        f64: size == 8,
    })
}

/// The validated row layout of a cloud's data.
struct Rows<'a> {
    data: &'a [u8],
    row_step: usize,
    row_bytes: usize,
    step: usize,
}

impl Rows<'_> {
    /// Appends every finite point read by `get` to `out`, counting the others.
    ///
    /// Callers guarantee `row_step >= row_bytes`, `step > 0` (a field lies within it) and
    /// `row_step > 0` (there is at least one point).
    #[inline]
    fn decode(&self, out: &mut DecodedCloud, get: impl Fn(&[u8]) -> Point) {
        for row in self.data.chunks_exact(self.row_step) {
            for p in row[..self.row_bytes].chunks_exact(self.step) {
                let q = get(p);
                if q.x.is_finite() && q.y.is_finite() && q.z.is_finite() {
                    out.cloud.points.push(q);
                } else {
                    out.dropped_non_finite += 1;
                }
            }
        }
    }
}

/// Reads one coordinate of a point whose bytes are `p` (bounds checked by [`axis`]).
#[inline]
fn read(p: &[u8], a: Axis, big_endian: bool) -> f32 {
    if a.f64 {
        let mut b = [0u8; 8];
        b.copy_from_slice(&p[a.offset..a.offset + 8]);
        (if big_endian {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        }) as f32
    } else {
        let mut b = [0u8; 4];
        b.copy_from_slice(&p[a.offset..a.offset + 4]);
        if big_endian {
            f32::from_be_bytes(b)
        } else {
            f32::from_le_bytes(b)
        }
    }
}

/// Decodes the xyz coordinates of a PointCloud2, dropping non-finite points.
///
/// Checks, before reading any point: `width * height` fits and is at most
/// `opts.max_points`; `row_step >= width * point_step`; `data.len() == row_step *
/// height` (row padding is allowed only as declared by `row_step`); fields `x`, `y`, `z`
/// exist with datatype FLOAT32 or FLOAT64, count >= 1 and lie within `point_step`.
/// Big-endian data (`is_bigendian`) is decoded; `float64` coordinates are narrowed to
/// `f32`.
///
/// ```
/// use vantage_msgs::{DecodeOptions, decode_xyz, sensor_msgs::PointCloud2};
/// let empty = PointCloud2::default();
/// assert!(decode_xyz(&empty, &DecodeOptions::default()).is_err()); // no x/y/z fields
/// ```
pub fn decode_xyz(msg: &PointCloud2, opts: &DecodeOptions) -> Result<DecodedCloud, CloudError> {
    let n = u64::from(msg.width) * u64::from(msg.height); // u32 * u32 fits u64
    if n > opts.max_points {
        return Err(CloudError::TooManyPoints {
            points: n,
            max: opts.max_points,
        });
    }
    let min_row = msg
        .width
        .checked_mul(msg.point_step)
        .ok_or(CloudError::Overflow {
            what: "width * point_step",
        })?;
    if msg.row_step < min_row {
        return Err(CloudError::RowStepTooSmall {
            row_step: msg.row_step,
            width: msg.width,
            point_step: msg.point_step,
        });
    }
    let expected = u64::from(msg.row_step) * u64::from(msg.height);
    if u64::try_from(msg.data.len()).ok() != Some(expected) {
        return Err(CloudError::DataLength {
            expected,
            actual: msg.data.len(),
        });
    }
    let (ax, ay, az) = (axis(msg, "x")?, axis(msg, "y")?, axis(msg, "z")?);
    let mut out = DecodedCloud {
        cloud: Cloud::new(),
        width: msg.width,
        height: msg.height,
        dropped_non_finite: 0,
    };
    if n == 0 {
        return Ok(out);
    }
    let n = usize::try_from(n).map_err(|_| CloudError::Overflow {
        what: "point count exceeds usize",
    })?;
    let row_step =
        usize::try_from(msg.row_step).map_err(|_| CloudError::Overflow { what: "row_step" })?;
    let row_bytes =
        usize::try_from(min_row).map_err(|_| CloudError::Overflow { what: "row bytes" })?;
    let step =
        usize::try_from(msg.point_step).map_err(|_| CloudError::Overflow { what: "point_step" })?;
    let be = msg.is_bigendian;
    out.cloud.points.reserve_exact(n);
    let rows = Rows {
        data: &msg.data,
        row_step,
        row_bytes,
        step,
    };
    if !be && !ax.f64 && !ay.f64 && !az.f64 {
        // The common layout (float32, little endian): a loop without per-value branches.
        let f = |p: &[u8], a: Axis| {
            let mut b = [0u8; 4];
            b.copy_from_slice(&p[a.offset..a.offset + 4]);
            f32::from_le_bytes(b)
        };
        rows.decode(&mut out, |p| Point::new(f(p, ax), f(p, ay), f(p, az)));
    } else {
        rows.decode(&mut out, |p| {
            Point::new(read(p, ax, be), read(p, ay, be), read(p, az, be))
        });
    }
    Ok(out)
}
