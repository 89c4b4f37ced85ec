//! The grasp-specific glue around the `vantage-perception` primitives: the object's
//! downsampling (grid anchored at the cloud, non-finite points dropped), its centroid,
//! bounds and major axis.

use nalgebra::Vector3;
use vantage_core::Point;
use vantage_perception::{PerceptionError, largest_eigen, voxel_downsample};

/// Axis-aligned bounds, `None` when empty.
pub(crate) fn bounds(points: &[Point]) -> Option<(Point, Point)> {
    let first = *points.first()?;
    Some(
        points
            .iter()
            .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
    )
}

/// Replaces the points of each occupied voxel (edge `voxel`, grid anchored at the
/// cloud's minimum corner) by their centroid, through
/// [`vantage_perception::voxel_downsample`]. Non-finite points are dropped. The output
/// order is deterministic (by voxel).
///
/// # Errors
/// [`PerceptionError::OutOfVoxelRange`] for a point more than about a million voxels
/// from the minimum corner, and as `voxel_downsample` for a bad `voxel`.
pub(crate) fn downsample(points: &[Point], voxel: f32) -> Result<Vec<Point>, PerceptionError> {
    let mut shifted: Vec<Point> = points
        .iter()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .copied()
        .collect();
    let Some((lo, _)) = bounds(&shifted) else {
        return Ok(Vec::new());
    };
    for p in &mut shifted {
        *p -= lo.coords;
    }
    let mut out = voxel_downsample(&shifted, voxel)?;
    for p in &mut out {
        *p += lo.coords;
    }
    Ok(out)
}

/// Mean of the points (summed in `f64`), `None` when empty.
pub(crate) fn centroid(points: &[Point]) -> Option<Point> {
    if points.is_empty() {
        return None;
    }
    let sum = points.iter().fold(Vector3::<f64>::zeros(), |acc, p| {
        acc + p.coords.cast::<f64>()
    });
    Some(Point::from((sum / points.len() as f64).cast::<f32>()))
}

/// The unit major (largest principal) axis of a cloud, `None` for an empty cloud or
/// one whose points all coincide.
pub(crate) fn principal_axis(points: &[Point]) -> Option<Vector3<f32>> {
    let mean = centroid(points)?.coords.cast::<f64>();
    let mut cov = [[0.0f64; 3]; 3];
    for p in points {
        let d = p.coords.cast::<f64>() - mean;
        for r in 0..3 {
            for c in r..3 {
                cov[r][c] += d[r] * d[c];
            }
        }
    }
    cov[1][0] = cov[0][1];
    cov[2][0] = cov[0][2];
    cov[2][1] = cov[1][2];
    let (values, axis) = largest_eigen(&cov);
    (values[2] > 0.0).then(|| axis.cast::<f32>().normalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downsample_keeps_one_centroid_per_voxel_anchored_at_the_cloud() {
        // Anchored at the origin, 0.009 and 0.011 would fall in different voxels; the
        // grid starts at the minimum corner 0.009 instead.
        let pts = vec![
            Point::new(0.009, 0.001, 0.001),
            Point::new(0.011, 0.001, 0.001),
            Point::new(0.025, 0.001, 0.001),
            Point::new(f32::NAN, 0.0, 0.0),
        ];
        let out = downsample(&pts, 0.01).unwrap();
        assert_eq!(out.len(), 2, "{out:?}");
        assert!(
            (out[0] - Point::new(0.010, 0.001, 0.001)).norm() < 1e-6,
            "{out:?}"
        );
        assert!((out[1] - pts[2]).norm() < 1e-6, "{out:?}");
        assert!(downsample(&[], 0.01).unwrap().is_empty());
        assert!(downsample(&pts[3..], 0.01).unwrap().is_empty());
        let far = [Point::origin(), Point::new(1.0e5, 0.0, 0.0)];
        assert!(matches!(
            downsample(&far, 0.01),
            Err(PerceptionError::OutOfVoxelRange { index: 1, .. })
        ));
    }

    #[test]
    fn principal_axis_of_a_rod() {
        let pts: Vec<Point> = (0..100)
            .map(|i| Point::new(0.001 * (i % 3) as f32, i as f32 * 0.01, 0.0))
            .collect();
        let axis = principal_axis(&pts).unwrap();
        assert!(axis.y.abs() > 0.999, "{axis:?}");
        assert!(principal_axis(&[]).is_none());
        assert!(principal_axis(&[Point::new(0.1, 0.2, 0.3); 4]).is_none());
    }
}
