//! Feature standardisation and principal component analysis.

use nalgebra::{DMatrix, DVector, RowDVector};
use serde::{Deserialize, Serialize};

use crate::train::{TrainError, check_finite};

/// Standard deviations at or below this are treated as constant features.
const CONSTANT_STD: f64 = 1e-12;

/// Per-feature z-score scaling: `(x - mean) / scale`.
#[derive(Debug, Clone, PartialEq)]
pub struct Scaler {
    mean: DVector<f64>,
    scale: DVector<f64>,
}

impl Scaler {
    /// Fits the scaler to the rows of `x` (one sample per row).
    ///
    /// `scale` is the sample standard deviation (n - 1 denominator); a constant
    /// feature (standard deviation <= 1e-12) gets scale 1, so it stays centred at 0
    /// on the training data instead of blowing up.
    ///
    /// ```
    /// use nalgebra::DMatrix;
    /// use vantage_policy::Scaler;
    /// let x = DMatrix::from_row_slice(3, 2, &[1.0, 5.0, 2.0, 5.0, 3.0, 5.0]);
    /// let s = Scaler::fit(&x).unwrap();
    /// let z = s.transform(&x);
    /// assert!((z[(0, 0)] + 1.0).abs() < 1e-12 && z[(0, 1)] == 0.0);
    /// ```
    pub fn fit(x: &DMatrix<f64>) -> Result<Self, TrainError> {
        let n = x.nrows();
        if n < 2 {
            return Err(TrainError::TooFewSamples {
                found: n,
                required: 2,
            });
        }
        check_finite(x)?;
        let mean = x.row_mean().transpose();
        let mut scale = DVector::zeros(x.ncols());
        for (j, col) in x.column_iter().enumerate() {
            let var = col.iter().map(|v| (v - mean[j]).powi(2)).sum::<f64>() / (n - 1) as f64;
            let std = var.sqrt();
            scale[j] = if std > CONSTANT_STD { std } else { 1.0 };
        }
        Ok(Self { mean, scale })
    }

    /// The feature means.
    pub fn mean(&self) -> &DVector<f64> {
        &self.mean
    }

    /// The feature scales (standard deviations, 1 for constant features).
    pub fn scale(&self) -> &DVector<f64> {
        &self.scale
    }

    /// Scales the rows of `x`.
    pub fn transform(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        let mut z = x.clone();
        for (j, mut col) in z.column_iter_mut().enumerate() {
            col.apply(|v| *v = (*v - self.mean[j]) / self.scale[j]);
        }
        z
    }
}

/// How many principal components [`Pca::fit`] keeps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ComponentRule {
    /// The fewest leading components whose variance is at least this fraction
    /// (in `(0, 1]`) of the total.
    VarianceFraction(f64),
    /// Exactly this many leading components (at least 1, at most the dimension).
    Count(usize),
}

impl Default for ComponentRule {
    /// `VarianceFraction(0.99)`: drops only the directions that carry the last 1 %
    /// of the variance, which on the HAF state are the near-constant cells; what is
    /// left keeps LDA's within-class scatter well conditioned.
    fn default() -> Self {
        ComponentRule::VarianceFraction(0.99)
    }
}

/// Principal component analysis by the symmetric eigendecomposition of the
/// covariance matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Pca {
    mean: DVector<f64>,
    components: DMatrix<f64>,
    variances: Vec<f64>,
}

impl Pca {
    /// Fits PCA to the rows of `x` (one sample per row).
    ///
    /// Components are the covariance eigenvectors in order of decreasing variance,
    /// each signed so that its largest-magnitude entry is positive (a deterministic
    /// choice among the two equivalent signs).
    ///
    /// Errors: fewer than 2 samples, non-finite input, zero total variance, an
    /// invalid [`ComponentRule`].
    ///
    /// ```
    /// use nalgebra::DMatrix;
    /// use vantage_policy::{ComponentRule, Pca};
    /// // Points on the line y = 2x: one component explains everything.
    /// let x = DMatrix::from_row_slice(4, 2, &[0.0, 0.0, 1.0, 2.0, 2.0, 4.0, 3.0, 6.0]);
    /// let pca = Pca::fit(&x, ComponentRule::VarianceFraction(0.99)).unwrap();
    /// assert_eq!(pca.n_components(), 1);
    /// let c = pca.components().row(0);
    /// assert!((c[1] / c[0] - 2.0).abs() < 1e-9);
    /// ```
    pub fn fit(x: &DMatrix<f64>, rule: ComponentRule) -> Result<Self, TrainError> {
        let (n, d) = x.shape();
        if n < 2 {
            return Err(TrainError::TooFewSamples {
                found: n,
                required: 2,
            });
        }
        check_finite(x)?;
        match rule {
            ComponentRule::VarianceFraction(f) if !(f > 0.0 && f <= 1.0) => {
                return Err(TrainError::InvalidParam {
                    name: "pca variance fraction",
                    value: f,
                    expected: "in (0, 1]",
                });
            }
            ComponentRule::Count(k) if k == 0 || k > d => {
                return Err(TrainError::InvalidParam {
                    name: "pca component count",
                    value: k as f64,
                    expected: "between 1 and the feature dimension",
                });
            }
            _ => {}
        }
        let mean = x.row_mean().transpose();
        let mut centred = x.clone();
        for mut row in centred.row_iter_mut() {
            row -= mean.transpose();
        }
        let cov = centred.tr_mul(&centred) / (n - 1) as f64;
        let eig = cov.symmetric_eigen();
        let mut order: Vec<usize> = (0..d).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let variances: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i].max(0.0)).collect();
        let total: f64 = variances.iter().sum();
        if total.is_nan() || total <= 0.0 {
            return Err(TrainError::Degenerate {
                stage: "pca",
                reason: "the samples have zero variance",
            });
        }
        let k = match rule {
            ComponentRule::Count(k) => k,
            ComponentRule::VarianceFraction(f) => {
                let mut acc = 0.0;
                let mut k = d;
                for (i, v) in variances.iter().enumerate() {
                    acc += v;
                    // A relative tolerance so that f = 1.0 is reached despite rounding.
                    if acc >= f * total * (1.0 - 1e-12) {
                        k = i + 1;
                        break;
                    }
                }
                k
            }
        };
        let mut components = DMatrix::zeros(k, d);
        for (r, &i) in order.iter().take(k).enumerate() {
            let v = eig.eigenvectors.column(i);
            components.set_row(r, &signed(v.transpose()));
        }
        Ok(Self {
            mean,
            components,
            variances: variances[..k].to_vec(),
        })
    }

    /// Number of kept components.
    pub fn n_components(&self) -> usize {
        self.components.nrows()
    }

    /// The training mean that is subtracted before projecting.
    pub fn mean(&self) -> &DVector<f64> {
        &self.mean
    }

    /// The kept components, one unit vector per row.
    pub fn components(&self) -> &DMatrix<f64> {
        &self.components
    }

    /// The variance along each kept component.
    pub fn variances(&self) -> &[f64] {
        &self.variances
    }

    /// Projects the rows of `x` onto the components (`n x k`).
    pub fn transform(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        let mut centred = x.clone();
        for mut row in centred.row_iter_mut() {
            row -= self.mean.transpose();
        }
        centred * self.components.transpose()
    }
}

/// `v` or `-v`, whichever has a positive largest-magnitude entry.
pub(crate) fn signed(v: RowDVector<f64>) -> RowDVector<f64> {
    let pivot = v
        .iter()
        .copied()
        .fold(0.0f64, |m, e| if e.abs() > m.abs() { e } else { m });
    if pivot < 0.0 { -v } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn components_are_orthonormal_and_sorted() {
        let seed = 77;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let scales = [5.0, 3.0, 1.0, 0.2];
        let x = DMatrix::from_fn(400, 4, |_, j| scales[j] * (rng.random::<f64>() - 0.5));
        let pca = Pca::fit(&x, ComponentRule::Count(4)).unwrap();
        let c = pca.components();
        let gram = c * c.transpose();
        assert!(
            (gram - DMatrix::identity(4, 4)).amax() < 1e-9,
            "seed {seed}"
        );
        let v = pca.variances();
        assert!(v.windows(2).all(|w| w[0] >= w[1]), "seed {seed}: {v:?}");
        // The leading component is the axis with the largest spread.
        assert!(c[(0, 0)].abs() > 0.99, "seed {seed}: {c}");
    }

    #[test]
    fn variance_fraction_keeps_fewest_components() {
        let seed = 5;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Variances 100, 4, 0.0001 along the axes: 99 % needs 2 components (100/104 < 0.99).
        let scales = [10.0, 2.0, 0.01];
        let x = DMatrix::from_fn(2000, 3, |_, j| {
            scales[j] * if rng.random::<bool>() { 1.0 } else { -1.0 }
        });
        let keep = |f| {
            Pca::fit(&x, ComponentRule::VarianceFraction(f))
                .unwrap()
                .n_components()
        };
        assert_eq!(keep(0.5), 1, "seed {seed}");
        assert_eq!(keep(0.99), 2, "seed {seed}");
        assert_eq!(keep(1.0), 3, "seed {seed}");
    }

    #[test]
    fn rejects_bad_input() {
        let x = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 1.0, 2.0]);
        assert!(matches!(
            Pca::fit(&x, ComponentRule::default()),
            Err(TrainError::Degenerate { stage: "pca", .. })
        ));
        let y = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0]);
        assert!(matches!(
            Pca::fit(&y, ComponentRule::Count(3)),
            Err(TrainError::InvalidParam { .. })
        ));
        assert!(matches!(
            Pca::fit(&y, ComponentRule::VarianceFraction(0.0)),
            Err(TrainError::InvalidParam { .. })
        ));
        let z = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 3.0, 4.0]);
        assert!(matches!(
            Pca::fit(&z, ComponentRule::default()),
            Err(TrainError::NonFinite {
                sample: 0,
                feature: 1
            })
        ));
        assert!(matches!(
            Scaler::fit(&DMatrix::zeros(1, 3)),
            Err(TrainError::TooFewSamples { found: 1, .. })
        ));
    }
}
