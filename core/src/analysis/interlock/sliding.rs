//! The sliding test: the near-null space of `NᵀN` (motions that keep every contact closed),
//! by inverse subspace iteration with the sparse factorisation and a Rayleigh–Ritz rank test.

use nalgebra::{DMatrix, SymmetricEigen};

use super::system::{times, transpose_times, NormalSolver, Row};
use crate::error::Result;

/// Largest singular value of the contact matrix, relative to the square root of its largest
/// column norm squared (the diagonal of `NᵀN`), that counts as a sliding direction.
pub const NULL_TOLERANCE: f64 = 1e-6;
/// Vectors of the inverse subspace iteration: at most this many sliding modes are counted.
pub const SLIDING_SUBSPACE: usize = 12;
/// Iterations of the inverse subspace iteration (each gains the ratio of the shift to the
/// smallest non-zero eigenvalue, typically below 1e-4).
pub(super) const INVERSE_ITERATIONS: usize = 6;
/// Shift of `NᵀN` (relative to its largest diagonal entry) that makes it positive definite
/// for the factorisation.
pub(super) const SHIFT: f64 = 1e-10;

/// The near-null space of `N` through `K = NᵀN`: the number of sliding modes found, the one
/// with the smallest residual, and the smallest singular value of `N` found (relative to the
/// square root of the largest diagonal entry of `K`).
pub(super) fn sliding_modes(rows: &[Row], unknowns: usize) -> Result<(usize, Option<Vec<f64>>, f64)> {
    let mut diagonal = vec![0.0; unknowns];
    for row in rows {
        for (col, coef) in row.entries() {
            for d in 0..6 {
                diagonal[6 * col + d] += coef[d] * coef[d];
            }
        }
    }
    let scale = diagonal.iter().copied().fold(0.0, f64::max);
    if scale == 0.0 {
        let mut x = vec![0.0; unknowns];
        x[0] = 1.0;
        return Ok((SLIDING_SUBSPACE.min(unknowns), Some(x), 0.0));
    }
    let mut solver = NormalSolver::new(rows, unknowns);
    solver.factor(&vec![1.0; rows.len()], &vec![SHIFT * scale; unknowns])?;

    let width = SLIDING_SUBSPACE.min(unknowns);
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    let mut basis = DMatrix::<f64>::from_fn(unknowns, width, |_, _| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    });
    for _ in 0..INVERSE_ITERATIONS {
        for c in 0..width {
            let mut col: Vec<f64> = basis.column(c).iter().copied().collect();
            solver.solve(&mut col);
            basis.set_column(c, &nalgebra::DVector::from_vec(col));
        }
        basis = basis.qr().q();
    }
    // Rayleigh–Ritz on the unshifted K = NᵀN.
    let mut kv = DMatrix::<f64>::zeros(unknowns, width);
    for c in 0..width {
        let v: Vec<f64> = basis.column(c).iter().copied().collect();
        let k = transpose_times(rows, &times(rows, &v), unknowns);
        kv.set_column(c, &nalgebra::DVector::from_vec(k));
    }
    let h = basis.transpose() * &kv;
    let h = (&h + h.transpose()) * 0.5;
    let eigen = SymmetricEigen::new(h);
    let threshold = NULL_TOLERANCE * NULL_TOLERANCE * scale;
    let mut order: Vec<usize> = (0..width).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    let smallest = (eigen.eigenvalues[order[0]].max(0.0) / scale).sqrt();
    let modes = order.iter().filter(|&&i| eigen.eigenvalues[i] <= threshold).count();
    if modes == 0 {
        return Ok((0, None, smallest));
    }
    let y = eigen.eigenvectors.column(order[0]);
    let x: Vec<f64> = (&basis * y).iter().copied().collect();
    Ok((modes, Some(x), smallest))
}
