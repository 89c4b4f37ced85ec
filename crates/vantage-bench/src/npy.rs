//! Minimal writer of NumPy `.npy` files (format 1.0, little-endian `f32`, C order).

use std::io::{self, Write};

/// A shape whose element count differs from the data length.
#[derive(Debug, thiserror::Error)]
pub enum NpyError {
    /// `shape` describes `expected` elements but `got` were given.
    #[error("shape {shape:?} holds {expected} elements, got {got}")]
    ShapeMismatch {
        /// The shape given.
        shape: Vec<usize>,
        /// Its element count.
        expected: usize,
        /// Elements given.
        got: usize,
    },
    /// Writing failed.
    #[error(transparent)]
    Io(#[from] io::Error),
}

/// Writes `data` as a `.npy` array of `shape` (`<f4`, C order) to `out`.
///
/// ```
/// let mut out = Vec::new();
/// vantage_bench::npy::write_f32(&mut out, &[2, 3], &[0.0; 6]).unwrap();
/// assert_eq!(&out[..6], b"\x93NUMPY");
/// assert_eq!(out.len() % 64, (6 * 4) % 64); // header padded to 64 bytes
/// ```
pub fn write_f32(mut out: impl Write, shape: &[usize], data: &[f32]) -> Result<(), NpyError> {
    let expected: usize = shape.iter().product();
    if expected != data.len() {
        return Err(NpyError::ShapeMismatch {
            shape: shape.to_vec(),
            expected,
            got: data.len(),
        });
    }
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let tuple = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {tuple}, }}");
    // Magic (6) + version (2) + header length (2) + header + '\n', padded to 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let len = u16::try_from(header.len())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "npy header over 65535 bytes"))?;
    let mut bytes = Vec::with_capacity(10 + header.len() + 4 * data.len());
    bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
    bytes.extend_from_slice(&len.to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for v in data {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    out.write_all(&bytes)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_describes_the_shape_and_data_follows_aligned() {
        let data: Vec<f32> = (0..12).map(|i| i as f32 * 0.5 - 1.0).collect();
        let mut out = Vec::new();
        write_f32(&mut out, &[4, 3], &data).unwrap();
        let header_len = u16::from_le_bytes([out[8], out[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0, "data must start 64-byte aligned");
        let header = std::str::from_utf8(&out[10..10 + header_len]).unwrap();
        assert!(header.contains("'shape': (4, 3)"), "{header}");
        assert!(header.ends_with('\n'));
        let body: Vec<f32> = out[10 + header_len..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        assert_eq!(body, data);
    }

    #[test]
    fn one_dimensional_shape_is_a_one_tuple() {
        let mut out = Vec::new();
        write_f32(&mut out, &[2], &[1.0, f32::NAN]).unwrap();
        let header_len = u16::from_le_bytes([out[8], out[9]]) as usize;
        let header = std::str::from_utf8(&out[10..10 + header_len]).unwrap();
        assert!(header.contains("'shape': (2,)"), "{header}");
    }

    #[test]
    fn mismatched_shape_is_an_error() {
        let err = write_f32(Vec::new(), &[2, 3], &[0.0; 5]).unwrap_err();
        assert!(matches!(
            err,
            NpyError::ShapeMismatch {
                expected: 6,
                got: 5,
                ..
            }
        ));
    }
}
