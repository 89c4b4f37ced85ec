//! Contact refinement: scoring a pair at the contacts inside its two surface patches.

use nalgebra::Vector3;
use vantage_core::Point;

use crate::pair_quality;

/// A contact pair after [`refine_pair`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefinedPair {
    /// The first contact.
    pub a: Point,
    /// The second contact.
    pub b: Point,
    /// [`pair_quality`] of the two contacts with their normals, degrees.
    pub quality: f32,
}

/// The best-scoring version of the pair `(a, b)` whose contacts stay within their
/// surface patches: the pair itself, or one contact slid by at most `max_offset` in
/// its tangent plane (through the point, perpendicular to its normal) to where the
/// line along the other contact's normal meets that plane. The slid pair's line runs
/// along one normal, so its quality is `180` minus the angle between the two normals'
/// lines. A slid pair must keep a width within `[min_width, max_width]`. Normals
/// need not be unit length; `a` keeps its role as the first contact.
///
/// Why: a downsampled point is the centroid of a voxel-sized patch. On a thin wall the
/// centroids of the two faces can sit several millimetres apart sideways, a few
/// millimetres apart across, so the line joining them is far off both normals even
/// though the faces are parallel; fingers closing along the normal meet both patches.
/// Only surface that was seen is used: the contact moves within its own patch, not
/// into unseen space.
///
/// ```
/// use nalgebra::Vector3;
/// use vantage_core::Point;
/// use vantage_grasp::{pair_quality, refine_pair};
/// // The two faces of a 4 mm wall, their points 3 mm apart sideways.
/// let (a, b) = (Point::new(0.0, 0.0, 0.05), Point::new(0.004, 0.003, 0.05));
/// let (na, nb) = (-Vector3::x(), Vector3::x());
/// assert!(pair_quality(&a, &na, &b, &nb) < 110.0);
/// let refined = refine_pair(&a, &na, &b, &nb, 0.00375, 0.002, 0.07);
/// assert!((refined.quality - 180.0).abs() < 1e-3);
/// assert!((refined.b - Point::new(0.004, 0.0, 0.05)).norm() < 1e-6);
/// // Beyond the offset the pair stays as it is.
/// let kept = refine_pair(&a, &na, &b, &nb, 0.002, 0.002, 0.07);
/// assert_eq!((kept.a, kept.b), (a, b));
/// ```
pub fn refine_pair(
    a: &Point,
    na: &Vector3<f32>,
    b: &Point,
    nb: &Vector3<f32>,
    max_offset: f32,
    min_width: f32,
    max_width: f32,
) -> RefinedPair {
    let mut best = RefinedPair {
        a: *a,
        b: *b,
        quality: pair_quality(a, na, b, nb),
    };
    let (Some(u), Some(v)) = (na.try_normalize(0.0), nb.try_normalize(0.0)) else {
        return best;
    };
    let cos = u.dot(&v);
    // Nearly perpendicular normals: the line meets the plane far away, if at all.
    if cos.abs() < 1e-3 {
        return best;
    }
    // Slide `to` (unit normal `n_to`) onto the line through `from` along `n_from`.
    let slide = |from: &Point, n_from: &Vector3<f32>, to: &Point, n_to: &Vector3<f32>| {
        let t = (to - from).dot(n_to) / cos;
        let hit = from + n_from * t;
        let width = t.abs();
        ((hit - to).norm() <= max_offset && (min_width..=max_width).contains(&width)).then_some(hit)
    };
    if let Some(b2) = slide(a, &u, b, &v) {
        let q = pair_quality(a, na, &b2, nb);
        if q > best.quality {
            best = RefinedPair {
                a: *a,
                b: b2,
                quality: q,
            };
        }
    }
    if let Some(a2) = slide(b, &v, a, &u) {
        let q = pair_quality(&a2, na, b, nb);
        if q > best.quality {
            best = RefinedPair {
                a: a2,
                b: *b,
                quality: q,
            };
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::tests::random_unit;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn refinement_never_lowers_quality_and_keeps_contacts_in_their_patches() {
        let seed = 0x5eed_00f1;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (min_w, max_w, off) = (0.002, 0.07, 0.00375);
        for case in 0..2000 {
            let a = Point::new(
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.05..0.05),
                rng.random_range(0.0..0.1),
            );
            let na = random_unit(&mut rng);
            // Often a near-antipodal partner, sometimes anything.
            let nb = if rng.random_bool(0.7) {
                (-na + 0.2 * random_unit(&mut rng)).normalize()
            } else {
                random_unit(&mut rng)
            };
            let b = a + na * rng.random_range(0.002..0.07) + 0.004 * random_unit(&mut rng);
            let ctx = format!("seed {seed} case {case}: a {a:?} na {na:?} b {b:?} nb {nb:?}");
            let raw = pair_quality(&a, &na, &b, &nb);
            let r = refine_pair(&a, &na, &b, &nb, off, min_w, max_w);
            assert!(r.quality >= raw, "{ctx}: {r:?} below {raw}");
            assert!(
                (pair_quality(&r.a, &na, &r.b, &nb) - r.quality).abs() < 1e-3,
                "{ctx}"
            );
            // At most one contact moved, by at most the offset, within its plane.
            let (da, db) = (r.a - a, r.b - b);
            assert!(da.norm() == 0.0 || db.norm() == 0.0, "{ctx}: both moved");
            assert!(da.norm() <= off + 1e-6 && db.norm() <= off + 1e-6, "{ctx}");
            assert!(
                da.dot(&na).abs() < 1e-5 && db.dot(&nb).abs() < 1e-5,
                "{ctx}"
            );
            if da.norm() > 0.0 || db.norm() > 0.0 {
                let w = (r.b - r.a).norm();
                assert!(
                    (min_w - 1e-6..=max_w + 1e-6).contains(&w),
                    "{ctx}: width {w}"
                );
            }
        }
    }

    #[test]
    fn perpendicular_or_degenerate_normals_leave_the_pair_alone() {
        let (a, b) = (Point::new(0.0, 0.0, 0.0), Point::new(0.03, 0.001, 0.0));
        let r = refine_pair(&a, &Vector3::x(), &b, &Vector3::y(), 0.00375, 0.002, 0.07);
        assert_eq!((r.a, r.b), (a, b));
        let r = refine_pair(
            &a,
            &Vector3::zeros(),
            &b,
            &Vector3::x(),
            0.00375,
            0.002,
            0.07,
        );
        assert_eq!((r.a, r.b, r.quality), (a, b, 0.0));
        // A zero offset keeps every pair as it is.
        let r = refine_pair(&a, &Vector3::x(), &b, &Vector3::x(), 0.0, 0.002, 0.07);
        assert_eq!((r.a, r.b), (a, b));
    }
}
