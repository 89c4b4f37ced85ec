//! The error type of every fallible perception call.

/// Why a perception call could not produce a result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    /// A numeric parameter is outside its valid range.
    #[error("parameter {name} = {value} is invalid: expected {expected}")]
    InvalidParameter {
        /// The parameter's name (as spelled in its params struct).
        name: &'static str,
        /// The value given.
        value: f64,
        /// What a valid value looks like.
        expected: &'static str,
    },
    /// An input point has a NaN or infinite coordinate.
    #[error("point {index} has a non-finite coordinate")]
    NonFinitePoint {
        /// Index of the offending point in the input.
        index: usize,
    },
    /// A point lies too far from the origin for the voxel key to represent it.
    #[error(
        "point {index} is outside the voxel key range (|coordinate| / voxel must be below {limit})"
    )]
    OutOfVoxelRange {
        /// Index of the offending point in the input.
        index: usize,
        /// The largest representable voxel index magnitude.
        limit: i64,
    },
    /// The input has too few points for the algorithm.
    #[error("{needed} points are needed, {got} were given")]
    TooFewPoints {
        /// Minimum number of points.
        needed: usize,
        /// Number given.
        got: usize,
    },
    /// RANSAC drew no acceptable plane (all samples degenerate or none horizontal enough).
    #[error("no acceptable plane candidate in {iterations} RANSAC iterations")]
    NoPlane {
        /// Iterations run.
        iterations: u32,
    },
    /// The refitted table plane tilts more than allowed.
    #[error(
        "the table plane tilts {tilt} rad from horizontal, more than the allowed {max_tilt} rad"
    )]
    PlaneTooTilted {
        /// Angle between the plane normal and world z, radians.
        tilt: f32,
        /// The allowed maximum, radians.
        max_tilt: f32,
    },
    /// Two slices that must pair up element by element have different lengths.
    #[error("{points} points but {normals} normals")]
    LengthMismatch {
        /// Number of points.
        points: usize,
        /// Number of normals.
        normals: usize,
    },
    /// A buffer would exceed its size limit (a region or z-buffer far too fine or too large).
    #[error("{what} would need {needed} cells, more than the limit {limit}")]
    TooLarge {
        /// Which buffer.
        what: &'static str,
        /// Cells it would need.
        needed: u128,
        /// The limit.
        limit: u128,
    },
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f32) -> Result<(), PerceptionError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PerceptionError::InvalidParameter {
            name,
            value: f64::from(value),
            expected: "a positive finite number",
        })
    }
}

/// Checks that every point is finite.
pub(crate) fn finite_points(points: &[vantage_core::Point]) -> Result<(), PerceptionError> {
    match points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        Some(index) => Err(PerceptionError::NonFinitePoint { index }),
        None => Ok(()),
    }
}
