use std::fmt;
use std::str::FromStr;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// One of the paper's 8 viewsphere step directions, defined in the camera's image:
/// N is image-up (-y of the optical frame), E is image-right (+x).
///
/// The discriminants are the wire values of `vantage_msgs/msg/ViewsphereStep`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Direction {
    /// Image up.
    N = 0,
    /// Up and left.
    NW = 1,
    /// Image left.
    W = 2,
    /// Down and left.
    SW = 3,
    /// Image down.
    S = 4,
    /// Down and right.
    SE = 5,
    /// Image right.
    E = 6,
    /// Up and right.
    NE = 7,
}

impl Direction {
    /// All 8 directions in wire order.
    pub const ALL: [Direction; 8] = [
        Direction::N,
        Direction::NW,
        Direction::W,
        Direction::SW,
        Direction::S,
        Direction::SE,
        Direction::E,
        Direction::NE,
    ];

    /// The wire value (0..=7).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The direction of a wire value, or `None` above 7.
    pub fn from_index(i: usize) -> Option<Self> {
        Self::ALL.get(i).copied()
    }

    /// Unit vector of this direction in the camera optical frame (z = 0).
    ///
    /// ```
    /// use vantage_core::Direction;
    /// let n = Direction::N.camera_vector();
    /// assert!((n.y + 1.0).abs() < 1e-12); // image up is -y
    /// ```
    pub fn camera_vector(self) -> Vector3<f64> {
        let angle = (self.index() as f64) * std::f64::consts::FRAC_PI_4;
        // N at angle 0 is image-up (-y); angles grow counter-clockwise as seen by the
        // viewer: N, NW, W, ... so W is -x and E is +x.
        Vector3::new(-angle.sin(), -angle.cos(), 0.0)
    }

    /// The upper-case name (`"NW"`).
    pub fn name(self) -> &'static str {
        ["N", "NW", "W", "SW", "S", "SE", "E", "NE"][self.index()]
    }
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A string that names no direction.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown direction {given:?}: expected one of N, NW, W, SW, S, SE, E, NE")]
pub struct ParseDirectionError {
    /// What was given.
    pub given: String,
}

impl FromStr for Direction {
    type Err = ParseDirectionError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Direction::ALL
            .into_iter()
            .find(|d| d.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| ParseDirectionError {
                given: s.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_vectors_match_names() {
        let eps = 1e-12;
        assert!((Direction::W.camera_vector() - Vector3::new(-1.0, 0.0, 0.0)).norm() < eps);
        assert!((Direction::E.camera_vector() - Vector3::new(1.0, 0.0, 0.0)).norm() < eps);
        assert!((Direction::S.camera_vector() - Vector3::new(0.0, 1.0, 0.0)).norm() < eps);
        let ne = Direction::NE.camera_vector();
        assert!(ne.x > 0.0 && ne.y < 0.0 && (ne.norm() - 1.0).abs() < eps);
    }

    #[test]
    fn names_round_trip() {
        for d in Direction::ALL {
            assert_eq!(d.name().parse::<Direction>().unwrap(), d);
            assert_eq!(Direction::from_index(d.index()), Some(d));
        }
        assert!("up".parse::<Direction>().is_err());
        assert_eq!(Direction::from_index(8), None);
    }
}
