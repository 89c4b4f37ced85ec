//! Small numeric helpers of the hot loops.

/// `floor(x)` as an integer when `|x| < limit` (`limit <= 2^31`), else `None` (also for
/// NaN).
///
/// Unlike `f32::floor`, which is a libm call on baseline x86-64 (no SSE4.1), this
/// compiles to a conversion and a compare.
#[inline]
pub(crate) fn floor_within(x: f32, limit: f32) -> Option<i32> {
    if x.abs() < limit {
        Some(floor_i32(x))
    } else {
        None
    }
}

/// `floor(x)` for `|x| < 2^31`, branch-free (a conversion, a compare and a subtract);
/// saturates outside that range and gives 0 for NaN.
#[inline]
pub(crate) fn floor_i32(x: f32) -> i32 {
    let t = x as i32;
    t - i32::from((t as f32) > x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_floor() {
        for x in [
            -2.5f32,
            -2.0,
            -1e-7,
            0.0,
            1e-7,
            0.999_999,
            1.0,
            3.7,
            -1_000_000.5,
            1_048_575.9,
        ] {
            assert_eq!(floor_within(x, 2e6), Some(x.floor() as i32), "{x}");
        }
        assert_eq!(floor_within(f32::NAN, 2e6), None);
        assert_eq!(floor_within(-3e6, 2e6), None);
        assert_eq!(floor_within(f32::INFINITY, 2e6), None);
    }
}
