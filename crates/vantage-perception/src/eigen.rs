//! Closed-form eigen decomposition of symmetric 3x3 matrices (covariances).

use nalgebra::Vector3;

/// A symmetric 3x3 matrix's eigenvalues, ascending, and a unit eigenvector of the
/// smallest one (for a covariance: the normal of the best-fit plane).
///
/// Uses the trigonometric solution of the characteristic cubic (Smith 1961) and takes
/// the eigenvector as the largest cross product of two rows of `A - λ0 I`. When the
/// smallest eigenvalue is repeated the eigenvector is any unit vector of its
/// eigenspace; an all-zero (or non-finite) matrix gives zero eigenvalues and `+z`.
/// Only the upper triangle's values matter if `a` is symmetric, which it must be.
///
/// ```
/// use vantage_perception::smallest_eigen;
/// let (values, v) = smallest_eigen(&[[2.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 1.0]]);
/// assert!((values[0] - 1.0).abs() < 1e-12 && (values[2] - 3.0).abs() < 1e-12);
/// assert!(v.z.abs() > 1.0 - 1e-12);
/// ```
pub fn smallest_eigen(a: &[[f64; 3]; 3]) -> ([f64; 3], Vector3<f64>) {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return ([0.0; 3], Vector3::z());
    }
    let m = a.map(|row| row.map(|v| v / scale));
    let q = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
    let (b00, b11, b22) = (m[0][0] - q, m[1][1] - q, m[2][2] - q);
    let (b01, b02, b12) = (m[0][1], m[0][2], m[1][2]);
    let p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (b01 * b01 + b02 * b02 + b12 * b12);
    let p = (p2 / 6.0).sqrt();
    if p < 1e-15 {
        // A multiple of the identity: every vector is an eigenvector.
        return ([q * scale; 3], Vector3::z());
    }
    let det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
        + b02 * (b01 * b12 - b11 * b02);
    let r = (det / (2.0 * p * p * p)).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let l2 = q + 2.0 * p * phi.cos();
    let l0 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let l1 = 3.0 * q - l2 - l0;
    let rows = [
        Vector3::new(m[0][0] - l0, m[0][1], m[0][2]),
        Vector3::new(m[0][1], m[1][1] - l0, m[1][2]),
        Vector3::new(m[0][2], m[1][2], m[2][2] - l0),
    ];
    let crosses = [
        rows[0].cross(&rows[1]),
        rows[0].cross(&rows[2]),
        rows[1].cross(&rows[2]),
    ];
    let best = crosses
        .iter()
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))
        .copied()
        .unwrap_or_else(Vector3::z);
    let v = if best.norm_squared() > 1e-24 {
        best.normalize()
    } else {
        // Rank <= 1: the eigenspace of λ0 is the plane orthogonal to the largest row.
        let row = rows
            .iter()
            .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))
            .copied()
            .unwrap_or_else(Vector3::z);
        let axis = if row.x.abs() <= row.y.abs() && row.x.abs() <= row.z.abs() {
            Vector3::x()
        } else if row.y.abs() <= row.z.abs() {
            Vector3::y()
        } else {
            Vector3::z()
        };
        let c = row.cross(&axis);
        if c.norm_squared() > 0.0 {
            c.normalize()
        } else {
            Vector3::z()
        }
    };
    ([l0 * scale, l1 * scale, l2 * scale], v)
}

/// A symmetric 3x3 matrix's eigenvalues, ascending, and a unit eigenvector of the
/// largest one (for a covariance: the major principal axis).
///
/// The smallest eigenpair of `-a` through [`smallest_eigen`], so the same caveats
/// apply: a repeated largest eigenvalue gives any unit vector of its eigenspace.
///
/// ```
/// use vantage_perception::largest_eigen;
/// let (values, v) = largest_eigen(&[[2.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 1.0]]);
/// assert!((values[0] - 1.0).abs() < 1e-12 && (values[2] - 3.0).abs() < 1e-12);
/// assert!(v.y.abs() > 1.0 - 1e-12);
/// ```
pub fn largest_eigen(a: &[[f64; 3]; 3]) -> ([f64; 3], Vector3<f64>) {
    let (neg, v) = smallest_eigen(&a.map(|row| row.map(|x| -x)));
    ([-neg[2], -neg[1], -neg[0]], v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn matches_known_decompositions() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for case in 0..500 {
            let axis = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                1.0,
            );
            let rot = Rotation3::from_scaled_axis(axis.normalize() * rng.random_range(0.0..3.0));
            let mut ev = [
                rng.random_range(0.0..1e-4),
                rng.random_range(1e-3..1.0),
                rng.random_range(1e-3..1.0),
            ];
            if case % 5 == 0 {
                ev[2] = ev[1]; // repeated larger eigenvalue
            }
            let a = rot.matrix()
                * Matrix3::from_diagonal(&Vector3::from(ev))
                * rot.matrix().transpose();
            let arr = [
                [a[(0, 0)], a[(0, 1)], a[(0, 2)]],
                [a[(1, 0)], a[(1, 1)], a[(1, 2)]],
                [a[(2, 0)], a[(2, 1)], a[(2, 2)]],
            ];
            let (vals, v) = smallest_eigen(&arr);
            let mut sorted = ev;
            sorted.sort_by(f64::total_cmp);
            for (got, want) in vals.iter().zip(sorted) {
                // The trigonometric solution loses ~half the digits on repeated roots.
                assert!(
                    (got - want).abs() < 1e-7,
                    "case {case}: eigenvalues {vals:?} vs {sorted:?}, axis {axis:?}"
                );
            }
            let expected = rot.matrix().column(0).into_owned();
            assert!(
                v.dot(&expected).abs() > 1.0 - 1e-6,
                "case {case}: vector {v:?} vs {expected:?}, values {ev:?}"
            );
            if sorted[2] - sorted[1] > 0.05 {
                // A well-separated largest eigenvalue: its eigenvector is determined.
                let (big_vals, big) = largest_eigen(&arr);
                let (k, _) = ev
                    .iter()
                    .enumerate()
                    .max_by(|x, y| x.1.total_cmp(y.1))
                    .unwrap_or((0, &0.0));
                let want = rot.matrix().column(k).into_owned();
                assert!(
                    big.dot(&want).abs() > 1.0 - 1e-6
                        && big_vals.iter().zip(vals).all(|(x, y)| (x - y).abs() < 1e-9),
                    "case {case}: largest {big:?} vs {want:?}, values {ev:?}"
                );
            }
        }
    }

    #[test]
    fn degenerate_matrices_give_unit_vectors() {
        let (vals, v) = smallest_eigen(&[[0.0; 3]; 3]);
        assert_eq!(vals, [0.0; 3]);
        assert_eq!(v, Vector3::z());
        // Rank one (points on a line along x): the smallest eigenspace is the y-z plane.
        let (vals, v) = smallest_eigen(&[[2.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
        assert!(
            vals[0].abs() < 1e-7 && vals[1].abs() < 1e-7 && (vals[2] - 2.0).abs() < 1e-7,
            "{vals:?}"
        );
        assert!((v.norm() - 1.0).abs() < 1e-12 && v.x.abs() < 1e-12);
    }
}
