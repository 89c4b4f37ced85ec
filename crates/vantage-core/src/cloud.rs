use std::io::{self, Write};

use nalgebra::{Isometry3, Point3};

/// A 3-D point of a cloud, in metres.
pub type Point = Point3<f32>;

/// An unorganized point cloud whose points are all finite.
///
/// Producers that have organized data with invalid pixels (depth images) drop the
/// invalid ones when building a `Cloud`; see `vantage_msgs` for the wire form,
/// which may be organized and carry NaNs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cloud {
    /// The points; every coordinate is finite.
    pub points: Vec<Point>,
}

impl Cloud {
    /// An empty cloud.
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds a cloud from points, dropping any point with a non-finite coordinate.
    ///
    /// ```
    /// use vantage_core::{Cloud, Point};
    /// let c = Cloud::from_points_lossy(vec![Point::new(0.0, 0.0, 1.0), Point::new(f32::NAN, 0.0, 0.0)]);
    /// assert_eq!(c.len(), 1);
    /// ```
    pub fn from_points_lossy(points: impl IntoIterator<Item = Point>) -> Self {
        Self {
            points: points
                .into_iter()
                .filter(|p| p.iter().all(|c| c.is_finite()))
                .collect(),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the cloud has no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The cloud with every point mapped through `pose` (`target <- source`).
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Cloud {
        let iso: Isometry3<f32> = pose.cast();
        Cloud {
            points: self.points.iter().map(|p| iso * p).collect(),
        }
    }

    /// Axis-aligned bounds `(min, max)`, or `None` for an empty cloud.
    pub fn bounds(&self) -> Option<(Point, Point)> {
        let first = *self.points.first()?;
        Some(
            self.points
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
        )
    }

    /// Centroid, or `None` for an empty cloud.
    pub fn centroid(&self) -> Option<Point> {
        if self.points.is_empty() {
            return None;
        }
        let sum = self
            .points
            .iter()
            .fold(nalgebra::Vector3::<f64>::zeros(), |acc, p| {
                acc + p.coords.cast::<f64>()
            });
        Some(Point::from((sum / self.points.len() as f64).cast::<f32>()))
    }
}

/// Writes points as an ASCII PLY file (opens in MeshLab, CloudCompare, Open3D, ...).
///
/// ```
/// use vantage_core::{Point, write_ply};
/// let mut out = Vec::new();
/// write_ply(&mut out, &[Point::new(1.0, 2.0, 3.0)]).unwrap();
/// assert!(String::from_utf8(out).unwrap().contains("element vertex 1"));
/// ```
pub fn write_ply(mut out: impl Write, points: &[Point]) -> io::Result<()> {
    let mut w = io::BufWriter::new(&mut out);
    writeln!(w, "ply\nformat ascii 1.0\ncomment written by vantage")?;
    writeln!(w, "element vertex {}", points.len())?;
    writeln!(
        w,
        "property float x\nproperty float y\nproperty float z\nend_header"
    )?;
    for p in points {
        writeln!(w, "{} {} {}", p.x, p.y, p.z)?;
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_and_centroid_of_two_points() {
        let c = Cloud::from_points_lossy([Point::new(0.0, 0.0, 0.0), Point::new(2.0, -2.0, 4.0)]);
        let (lo, hi) = c.bounds().unwrap();
        assert_eq!(lo, Point::new(0.0, -2.0, 0.0));
        assert_eq!(hi, Point::new(2.0, 0.0, 4.0));
        assert_eq!(c.centroid().unwrap(), Point::new(1.0, -1.0, 2.0));
        assert!(Cloud::new().bounds().is_none());
    }

    #[test]
    fn transform_moves_points() {
        let c = Cloud::from_points_lossy([Point::new(1.0, 0.0, 0.0)]);
        let pose = Isometry3::translation(0.0, 0.0, 1.0);
        assert_eq!(c.transformed(&pose).points[0], Point::new(1.0, 0.0, 1.0));
    }
}
