//! The opening test: the linear program `max Σ (N x)  s.t.  N x >= 0, -1 <= x <= 1`, by a
//! primal-dual interior-point method on the normal equations.

use super::system::{row_times, times, transpose_times, NormalSolver, Row};
use crate::error::{Error, Result};

/// Longest step `α <= 1` keeping `v + α dv >= 0`.
pub(super) fn step_to_boundary(v: &[f64], dv: &[f64]) -> f64 {
    v.iter().zip(dv).filter(|(_, d)| **d < 0.0).fold(1.0, |a, (x, d)| a.min(-x / d))
}

/// Iterations of the interior-point method before it gives up.
pub(super) const IPM_ITERATIONS: usize = 200;
/// Relative residual and gap at which the interior-point method stops.
pub(super) const IPM_TOLERANCE: f64 = 1e-10;
/// Complementarity, relative to the objective's size, below which the method has stalled
/// (no step improves it further: it is at the rounding level of the objective).
const IPM_STALLED: f64 = 1e-16;
/// Relative dual residual accepted once the method has stalled with the gap closed.
const IPM_DUAL_FLOOR: f64 = 1e-6;
/// Dual residual, relative to the size of the sum `Gᵀz` it is the rounding error of, accepted
/// once the method has stalled with the gap closed. Many contact points on one interface
/// admit self-equilibrated force states: the duals grow along them without bound while the
/// twist has converged, and the residual is then the rounding of terms of that size.
const IPM_DUAL_ROUNDING: f64 = 1e-12;

/// The opening linear program `max Σ (N x)  s.t.  N x >= 0, -1 <= x <= 1`, by a primal-dual
/// interior-point method (Mehrotra predictor-corrector) on the normal equations: each step
/// solves with `NᵀWN + D`, which has the sparsity of the tile adjacency (6x6 blocks), so the
/// cost grows with the number of tiles, not of contact points. Returns the twist and the
/// largest opening `max (N x)`.
pub(super) fn opening_lp(rows: &[Row], n: usize) -> Result<(Vec<f64>, f64)> {
    let m = rows.len();
    if m == 0 {
        return Ok((vec![0.0; n], 0.0));
    }
    // min qᵀx  s.t.  G x + s = h, s >= 0, with G = [-N; I; -I], h = [0; 1; 1].
    let q: Vec<f64> = transpose_times(rows, &vec![-1.0; m], n);
    let total = m + 2 * n;
    let g = |x: &[f64]| -> Vec<f64> {
        let nx = times(rows, x);
        nx.iter().map(|v| -v).chain(x.iter().copied()).chain(x.iter().map(|v| -v)).collect()
    };
    let gt = |y: &[f64]| -> Vec<f64> {
        let neg: Vec<f64> = y[..m].iter().map(|v| -v).collect();
        let mut out = transpose_times(rows, &neg, n);
        for k in 0..n {
            out[k] += y[m + k] - y[m + n + k];
        }
        out
    };
    let h: Vec<f64> = std::iter::repeat_n(0.0, m).chain(std::iter::repeat_n(1.0, 2 * n)).collect();
    let mut x = vec![0.0; n];
    let mut s: Vec<f64> = h.iter().map(|v| v.max(1.0)).collect();
    let mut z = vec![1.0; total];
    let mut solver = NormalSolver::new(rows, n);
    let q_norm = q.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let entry = rows
        .iter()
        .flat_map(|r| r.items[..r.count].iter().flat_map(|(_, e)| e.iter()))
        .fold(1.0_f64, |a, v| a.max(v.abs()));
    let mut converged = false;
    for _ in 0..IPM_ITERATIONS {
        let gx = g(&x);
        let r_p: Vec<f64> = (0..total).map(|i| gx[i] + s[i] - h[i]).collect();
        let gtz = gt(&z);
        let r_d: Vec<f64> = (0..n).map(|k| q[k] + gtz[k]).collect();
        let mu = s.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>() / total as f64;
        let primal: f64 = q.iter().zip(&x).map(|(a, b)| a * b).sum();
        let dual: f64 = -h.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>();
        let rp = r_p.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let rd = r_d.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let gap_closed =
            rp <= IPM_TOLERANCE && (primal - dual).abs() <= IPM_TOLERANCE * (1.0 + primal.abs()) * n as f64;
        // Many nearly parallel contact rows (a curved interface as thousands of small
        // triangles) leave the dual residual at the accuracy of the normal equations while
        // the gap closes; once the complementarity has stalled at the rounding level of the
        // objective (a large opening has a large objective), that residual is accepted.
        let z_size = entry * z.iter().map(|v| v.abs()).sum::<f64>();
        // The rounding-level residual proves nothing about optimality, so it is accepted only
        // when the twist itself opens the assembly (a feasible twist that opens is a
        // certificate on its own); a verdict of "interlocked" keeps the strict tests.
        let opens = times(rows, &x).iter().fold(0.0_f64, |a, &v| a.max(v)) > 1e3 * super::OPENING_TOLERANCE;
        let stalled = mu <= IPM_STALLED * (1.0 + primal.abs())
            && (rd <= IPM_DUAL_FLOOR * (1.0 + q_norm) || (opens && rd <= IPM_DUAL_ROUNDING * z_size));
        if gap_closed && (rd <= IPM_TOLERANCE * (1.0 + q_norm) || stalled) {
            converged = true;
            break;
        }
        if !mu.is_finite() {
            break;
        }
        let w: Vec<f64> = (0..total).map(|i| z[i] / s[i]).collect();
        let d: Vec<f64> = (0..n).map(|k| w[m + k] + w[m + n + k]).collect();
        solver.factor(&w[..m], &d)?;
        // One Newton direction for the complementarity target `r_c`.
        let mut direction = |r_c: &[f64]| -> (Vec<f64>, Vec<f64>, Vec<f64>) {
            let y: Vec<f64> = (0..total).map(|i| (r_c[i] - z[i] * r_p[i]) / s[i]).collect();
            let gty = gt(&y);
            let mut dx: Vec<f64> = (0..n).map(|k| -r_d[k] + gty[k]).collect();
            solver.solve(&mut dx);
            let gdx = g(&dx);
            let ds: Vec<f64> = (0..total).map(|i| -r_p[i] - gdx[i]).collect();
            let dz: Vec<f64> = (0..total).map(|i| (-r_c[i] - z[i] * ds[i]) / s[i]).collect();
            (dx, ds, dz)
        };
        let r_c: Vec<f64> = (0..total).map(|i| s[i] * z[i]).collect();
        let (_, ds, dz) = direction(&r_c);
        let alpha = step_to_boundary(&s, &ds).min(step_to_boundary(&z, &dz));
        let mu_aff =
            (0..total).map(|i| (s[i] + alpha * ds[i]) * (z[i] + alpha * dz[i])).sum::<f64>() / total as f64;
        let sigma = (mu_aff / mu).powi(3).min(1.0);
        let r_c: Vec<f64> = (0..total).map(|i| s[i] * z[i] + ds[i] * dz[i] - sigma * mu).collect();
        let (dx, ds, dz) = direction(&r_c);
        let alpha = (0.99 * step_to_boundary(&s, &ds).min(step_to_boundary(&z, &dz))).min(1.0);
        for k in 0..n {
            x[k] += alpha * dx[k];
        }
        for i in 0..total {
            s[i] += alpha * ds[i];
            z[i] += alpha * dz[i];
        }
    }
    if !converged {
        return Err(Error::Geometry(format!(
            "interlocking: the opening LP ({m} contact points, {n} unknowns) did not converge in {IPM_ITERATIONS} iterations"
        )));
    }
    let largest = rows.iter().map(|r| row_times(r, &x)).fold(0.0, f64::max);
    Ok((x, largest))
}
