use nalgebra::Vector3;
use vantage_core::Point;

/// Antipodal quality of a contact pair, in degrees: `180 − (A + B)`.
///
/// `A` (`B`) is the smallest angle between the contact line `p_a → p_b` and the normal
/// `n_a` (`n_b`), in `[0, 90]` degrees, so the sign of either normal does not matter
/// and the result lies in `[0, 180]`: 180 is a perfect antipodal pair (both normals
/// along the contact line), 0 a pair whose normals are both perpendicular to it.
/// Normals need not be unit length. Degenerate input (coincident points, a zero or
/// non-finite normal) scores 0.
///
/// ```
/// use nalgebra::Vector3;
/// use vantage_core::Point;
/// use vantage_grasp::pair_quality;
/// // Opposite faces of a box: a perfect pair, whatever the normals' signs.
/// let (a, b) = (Point::new(-0.02, 0.0, 0.0), Point::new(0.02, 0.0, 0.0));
/// let q = pair_quality(&a, &Vector3::x(), &b, &Vector3::x());
/// assert!((q - 180.0).abs() < 1e-3);
/// // Adjacent faces: both normals 45 degrees off the line.
/// let c = Point::new(0.0, 0.02, 0.0);
/// let q = pair_quality(&a, &-Vector3::x(), &c, &Vector3::y());
/// assert!((q - 90.0).abs() < 1e-3);
/// ```
pub fn pair_quality(p_a: &Point, n_a: &Vector3<f32>, p_b: &Point, n_b: &Vector3<f32>) -> f32 {
    let line = p_b - p_a;
    let d = line.norm();
    let (la, lb) = (n_a.norm(), n_b.norm());
    if !(d > 0.0 && la > 0.0 && lb > 0.0 && (d * la * lb).is_finite()) {
        return 0.0;
    }
    let ca = line.dot(n_a).abs() / (d * la);
    let cb = line.dot(n_b).abs() / (d * lb);
    quality_from_cosines(ca, cb)
}

/// `180 − (acos ca + acos cb)` in degrees, for `|cos|` values of the two angles.
pub(crate) fn quality_from_cosines(ca: f32, cb: f32) -> f32 {
    let a = ca.clamp(0.0, 1.0).acos();
    let b = cb.clamp(0.0, 1.0).acos();
    (180.0 - (a + b).to_degrees()).clamp(0.0, 180.0)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A uniformly random unit vector (rejection sampling), shared by this crate's tests.
    pub(crate) fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f32> {
        loop {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.norm() > 0.1 && v.norm() < 1.0 {
                return v.normalize();
            }
        }
    }

    #[test]
    fn antipodal_box_pairs_score_high_adjacent_faces_low() {
        let h = 0.025;
        // Opposite faces, the contacts 2 mm apart sideways: both angles are atan(2 / 50).
        let q = pair_quality(
            &Point::new(-h, 0.001, 0.0),
            &-Vector3::x(),
            &Point::new(h, -0.001, 0.0),
            &Vector3::x(),
        );
        let expected = 180.0 - 2.0 * (0.002f32 / (2.0 * h)).atan().to_degrees();
        assert!(
            q >= 175.0 && (q - expected).abs() < 0.01,
            "q = {q}, expected {expected}"
        );
        // Adjacent faces, the line running along their shared edge (along both faces).
        let (a, b) = (
            Point::new(-h, h - 0.001, -0.015),
            Point::new(-h + 0.001, h, 0.015),
        );
        let q = pair_quality(&a, &-Vector3::x(), &b, &Vector3::y());
        assert!(q <= 5.0, "q = {q}");
        // Adjacent faces, the line across the edge: A + B = 90 whatever the split.
        let (a, b) = (Point::new(-h, 0.0, 0.0), Point::new(-h + 0.04, h, 0.0));
        let q = pair_quality(&a, &-Vector3::x(), &b, &Vector3::y());
        assert!((q - 90.0).abs() < 0.01, "q = {q}");
        // Same face: normals perpendicular to the line.
        let q = pair_quality(
            &Point::new(-h, 0.0, 0.0),
            &Vector3::x(),
            &Point::new(-h, 0.01, 0.0),
            &Vector3::x(),
        );
        assert!(q.abs() < 1e-3, "q = {q}");
    }

    #[test]
    fn degenerate_input_scores_zero() {
        let p = Point::origin();
        assert_eq!(pair_quality(&p, &Vector3::x(), &p, &Vector3::x()), 0.0);
        assert_eq!(
            pair_quality(
                &p,
                &Vector3::zeros(),
                &Point::new(1.0, 0.0, 0.0),
                &Vector3::x()
            ),
            0.0
        );
        let nan = Vector3::new(f32::NAN, 0.0, 0.0);
        assert_eq!(
            pair_quality(&p, &nan, &Point::new(1.0, 0.0, 0.0), &Vector3::x()),
            0.0
        );
    }

    #[test]
    fn randomized_invariances_and_known_angles() {
        let seed = 0x5eed_0001;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for case in 0..500 {
            let a = Point::from(random_unit(&mut rng) * 0.05);
            let b = Point::from(random_unit(&mut rng) * 0.05);
            let (na, nb) = (random_unit(&mut rng), random_unit(&mut rng));
            let q = pair_quality(&a, &na, &b, &nb);
            let ctx = format!("seed {seed} case {case}: a {a:?} na {na:?} b {b:?} nb {nb:?} q {q}");
            assert!((0.0..=180.0).contains(&q), "{ctx}");
            // Normal signs, pair order, normal scale and rigid motions do not matter.
            assert!(
                (pair_quality(&a, &-na, &b, &(nb * 3.0)) - q).abs() < 0.05,
                "{ctx}"
            );
            assert!((pair_quality(&b, &nb, &a, &na) - q).abs() < 0.05, "{ctx}");
            let rot = Rotation3::from_axis_angle(
                &Unit::new_normalize(random_unit(&mut rng)),
                rng.random_range(0.0..std::f32::consts::TAU),
            );
            let t = random_unit(&mut rng);
            let (ra, rb) = (rot * a + t, rot * b + t);
            assert!(
                (pair_quality(&ra, &(rot * na), &rb, &(rot * nb)) - q).abs() < 0.05,
                "{ctx}"
            );
            // Normals at known angles to the line.
            let line = (b - a).normalize();
            let perp = line.cross(&random_unit(&mut rng)).normalize();
            let (ta, tb) = (
                rng.random_range(0.0f32..90.0),
                rng.random_range(0.0f32..90.0),
            );
            let tilt = |deg: f32| line * deg.to_radians().cos() + perp * deg.to_radians().sin();
            let q = pair_quality(&a, &tilt(ta), &b, &-tilt(tb));
            assert!(
                (q - (180.0 - ta - tb)).abs() < 0.05,
                "{ctx}: ta {ta} tb {tb} -> {q}"
            );
        }
    }
}
