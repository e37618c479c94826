//! Natural frequencies and mode shapes at a frozen configuration (crank rotation held):
//! K(theta) phi = omega^2 M phi on the free dofs, solved densely through the Cholesky factor
//! of M (L^-1 K L^-T y = omega^2 y, phi = L^-T y).

use nalgebra::{DMatrix, DVector};

use super::assembly::{ElasticLinkage, FemError};

/// One vibration mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Natural frequency \[Hz\].
    pub frequency: f64,
    /// Mass-normalized shape on the free dofs (phi^T M phi = 1) [m, rad per sqrt(kg)].
    pub shape: DVector<f64>,
}

/// All modes of the model at its current configuration, lowest first.
pub fn natural_modes(model: &ElasticLinkage) -> Result<Vec<Mode>, FemError> {
    let (m, k) = model.dense_matrices();
    generalized_modes(&m, &k)
}

/// Modes of the pencil (K, M) for dense symmetric K and positive-definite M.
pub fn generalized_modes(m: &DMatrix<f64>, k: &DMatrix<f64>) -> Result<Vec<Mode>, FemError> {
    let chol = m
        .clone()
        .cholesky()
        .ok_or_else(|| FemError::Eigen("the mass matrix is not positive definite".into()))?;
    let l = chol.l();
    let l_inv = l
        .clone()
        .try_inverse()
        .ok_or_else(|| FemError::Eigen("the mass matrix is singular".into()))?;
    let mut a = &l_inv * k * l_inv.transpose();
    a = (&a + a.transpose()) * 0.5;
    let eigen = a.symmetric_eigen();
    let mut order: Vec<usize> = (0..eigen.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]));
    let lt_inv = l_inv.transpose();
    Ok(order
        .into_iter()
        .map(|i| {
            let lambda = eigen.eigenvalues[i].max(0.0);
            Mode {
                frequency: lambda.sqrt() / (2.0 * std::f64::consts::PI),
                shape: &lt_inv * eigen.eigenvectors.column(i),
            }
        })
        .collect())
}
