use nalgebra::{Point2, Point3};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics of a depth camera (no distortion), pixels.
///
/// The default is a 640x480 depth stream of an Intel RealSense D435-class sensor
/// (about 69 x 54 degrees field of view): fx = fy = 462, cx = 319.5, cy = 239.5.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels (pixel centres are at integer coordinates).
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl Default for Intrinsics {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fx: 462.0,
            fy: 462.0,
            cx: 319.5,
            cy: 239.5,
        }
    }
}

/// Intrinsics that cannot describe a camera.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntrinsicsError {
    /// Width or height is zero.
    #[error("image size {width}x{height} is empty")]
    EmptyImage {
        /// Width given.
        width: u32,
        /// Height given.
        height: u32,
    },
    /// A focal length is not a positive finite number.
    #[error("focal length {name} = {value} must be positive and finite")]
    BadFocal {
        /// `fx` or `fy`.
        name: &'static str,
        /// Value given.
        value: f64,
    },
    /// The principal point is not finite.
    #[error("principal point ({cx}, {cy}) must be finite")]
    BadPrincipal {
        /// cx given.
        cx: f64,
        /// cy given.
        cy: f64,
    },
}

impl Intrinsics {
    /// The default intrinsics scaled to another resolution (same field of view).
    ///
    /// ```
    /// use vantage_core::Intrinsics;
    /// let half = Intrinsics::default().scaled(320, 240);
    /// assert_eq!(half.fx, 231.0);
    /// ```
    pub fn scaled(&self, width: u32, height: u32) -> Intrinsics {
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        Intrinsics {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
        }
    }

    /// Checks the values describe a camera.
    pub fn validate(&self) -> Result<(), IntrinsicsError> {
        if self.width == 0 || self.height == 0 {
            return Err(IntrinsicsError::EmptyImage {
                width: self.width,
                height: self.height,
            });
        }
        for (name, value) in [("fx", self.fx), ("fy", self.fy)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(IntrinsicsError::BadFocal { name, value });
            }
        }
        if !(self.cx.is_finite() && self.cy.is_finite()) {
            return Err(IntrinsicsError::BadPrincipal {
                cx: self.cx,
                cy: self.cy,
            });
        }
        Ok(())
    }

    /// Projects a point of the optical frame to pixel coordinates; `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        (p.z > 0.0)
            .then(|| Point2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// The optical-frame point at pixel `(u, v)` and depth `z` (along the optical axis).
    pub fn unproject(&self, u: f64, v: f64, z: f64) -> Point3<f64> {
        Point3::new((u - self.cx) / self.fx * z, (v - self.cy) / self.fy * z, z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_unproject_round_trip() {
        let k = Intrinsics::default();
        let p = Point3::new(0.1, -0.05, 0.7);
        let uv = k.project(&p).unwrap();
        let back = k.unproject(uv.x, uv.y, p.z);
        assert!((back - p).norm() < 1e-12);
        assert!(k.project(&Point3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn validate_rejects_bad_values() {
        assert!(Intrinsics::default().validate().is_ok());
        let k = Intrinsics {
            fx: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            k.validate(),
            Err(IntrinsicsError::BadFocal { name: "fx", .. })
        ));
        let k = Intrinsics {
            width: 0,
            ..Default::default()
        };
        assert!(k.validate().is_err());
    }
}
