//! The contact matrix `N` (one row per contact point, six columns per free tile) and the
//! sparse `LDLᵀ` factorisation of the normal equations `NᵀWN + D` that both solvers use.

use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};
use glam::DVec3;
use nalgebra::DMatrix;
use rayon::prelude::*;

use crate::analysis::blocks::Blocks;
use crate::analysis::pattern::BlockPattern;
use crate::error::{Error, Result};

/// One row of the contact matrix: one or two tiles' six coefficients (stored inline: the
/// solvers sweep hundreds of thousands of rows per iteration).
#[derive(Clone, Debug)]
pub(super) struct Row {
    pub(super) contact: usize,
    pub(super) items: [(usize, [f64; 6]); 2],
    pub(super) count: usize,
}

impl Row {
    pub(super) fn new(contact: usize, entries: &[(usize, [f64; 6])]) -> Row {
        let mut items = [(0, [0.0; 6]); 2];
        items[..entries.len()].copy_from_slice(entries);
        Row { contact, items, count: entries.len() }
    }

    /// The free tiles (column blocks) of the row and their coefficients.
    pub(super) fn entries(&self) -> &[(usize, [f64; 6])] {
        &self.items[..self.count]
    }
}

/// The rows of the contact matrix that involve a free tile.
pub(super) struct System {
    pub(super) rows: Vec<Row>,
}

impl System {
    /// Rows for every contact point; `column[i]` is the free index of instance `i` (or
    /// `usize::MAX` when fixed). Coefficients act on `(v, θ = ℓ ω)`.
    pub(super) fn build(all: &Blocks, column: &[usize]) -> System {
        let mut rows = Vec::new();
        for (k, c) in all.contacts.iter().enumerate() {
            if column[c.a] == usize::MAX && column[c.b] == usize::MAX {
                continue;
            }
            for &p in &c.points {
                let mut entries: Vec<(usize, [f64; 6])> = Vec::with_capacity(2);
                for (tile, sign) in [(c.a, -1.0), (c.b, 1.0)] {
                    if column[tile] != usize::MAX {
                        entries.push((
                            column[tile],
                            coefficients(p, c.normal, all.references[tile], all.length, sign),
                        ));
                    }
                }
                rows.push(Row::new(k, &entries));
            }
        }
        System { rows }
    }
}

/// `sign * n · (v + ω × (p - c))` as coefficients of `(v, θ)` with `θ = ℓ ω`.
pub(super) fn coefficients(p: DVec3, n: DVec3, c: DVec3, length: f64, sign: f64) -> [f64; 6] {
    let arm = ((p - c) / length).cross(n);
    [sign * n.x, sign * n.y, sign * n.z, sign * arm.x, sign * arm.y, sign * arm.z]
}

pub(super) fn row_times(row: &Row, x: &[f64]) -> f64 {
    row.entries().iter().map(|(col, coef)| (0..6).map(|d| coef[d] * x[6 * col + d]).sum::<f64>()).sum()
}

/// The pattern of `NᵀWN + D` (upper triangle, 6x6 blocks per pair of touching free tiles) and
/// where each row's products land in it.
pub(super) struct Normal {
    pub(super) pattern: BlockPattern,
    /// For each row with two tiles, the slot of the smaller tile in the larger one's list.
    pub(super) slot: Vec<usize>,
}

impl Normal {
    pub(super) fn new(rows: &[Row], tiles: usize) -> Normal {
        let pairs = rows.iter().filter_map(|row| match *row.entries() {
            [(i, _), (j, _)] => Some((i, j)),
            _ => None,
        });
        let pattern = BlockPattern::new(tiles, pairs);
        let slot = rows
            .iter()
            .map(|row| match *row.entries() {
                [(i, _), (j, _)] => pattern.slot(i.min(j), i.max(j)),
                _ => usize::MAX,
            })
            .collect();
        Normal { pattern, slot }
    }

    fn index(&self, i: usize, di: usize, j: usize, dj: usize, slot: usize) -> usize {
        self.pattern.index(i, di, j, dj, slot)
    }

    /// The values of `Σ_r w_r r rᵀ + diag(d)`.
    pub(super) fn values(&self, rows: &[Row], w: &[f64], d: &[f64]) -> Vec<f64> {
        let mut nz = vec![0.0; self.pattern.rowval.len()];
        for (r, row) in rows.iter().enumerate() {
            let wr = w[r];
            for (i, ci) in row.entries() {
                let diag = self.pattern.diagonal_slot(*i);
                for dj in 0..6 {
                    for di in 0..=dj {
                        nz[self.index(*i, di, *i, dj, diag)] += wr * ci[di] * ci[dj];
                    }
                }
            }
            if let [(a, ca), (b, cb)] = row.entries() {
                let ((i, ci), (j, cj)) = if a < b { ((*a, ca), (*b, cb)) } else { ((*b, cb), (*a, ca)) };
                for dj in 0..6 {
                    for di in 0..6 {
                        nz[self.index(i, di, j, dj, self.slot[r])] += wr * ci[di] * cj[dj];
                    }
                }
            }
        }
        for (k, dk) in d.iter().enumerate() {
            let (j, dj) = (k / 6, k % 6);
            nz[self.index(j, dj, j, dj, self.pattern.diagonal_slot(j))] += dk;
        }
        nz
    }
}

/// Solves with `Σ_r w_r r rᵀ + diag(d)`: sparse `LDLᵀ` (AMD ordering, symbolic analysis once)
/// for the assembly, dense Cholesky for one tile.
pub(super) enum NormalSolver<'a> {
    Sparse { pattern: Normal, ldl: Option<Box<QDLDLFactorisation<f64>>>, rows: &'a [Row] },
    Dense { matrix: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>, rows: &'a [Row], n: usize },
}

impl<'a> NormalSolver<'a> {
    pub(super) fn new(rows: &'a [Row], n: usize) -> NormalSolver<'a> {
        if n <= 6 {
            NormalSolver::Dense { matrix: None, rows, n }
        } else {
            NormalSolver::Sparse { pattern: Normal::new(rows, n / 6), ldl: None, rows }
        }
    }

    pub(super) fn factor(&mut self, w: &[f64], d: &[f64]) -> Result<()> {
        match self {
            NormalSolver::Sparse { pattern, ldl, rows } => {
                let nz = pattern.values(rows, w, d);
                // As for one tile below: near the optimum the weights span many decades and a
                // shift of the order of the rounding keeps the factorisation positive (found
                // by the interlock_blocks fuzz target: two stacked bars in a frame of boxes).
                let n = pattern.pattern.n;
                let diagonal: Vec<usize> = (0..n)
                    .map(|k| pattern.index(k / 6, k % 6, k / 6, k % 6, pattern.pattern.diagonal_slot(k / 6)))
                    .collect();
                let top = diagonal.iter().map(|&i| nz[i]).fold(0.0, f64::max);
                let mut last = String::new();
                for shift in [0.0, 1e-14, 1e-12, 1e-10] {
                    let mut shifted = nz.clone();
                    for &i in &diagonal {
                        shifted[i] += shift * top;
                    }
                    match ldl {
                        Some(f) => {
                            let all: Vec<usize> = (0..shifted.len()).collect();
                            f.update_values(&all, &shifted);
                            match f.refactor() {
                                Ok(()) => return Ok(()),
                                Err(e) => last = format!("interlocking: refactorising: {e}"),
                            }
                        }
                        None => {
                            let settings =
                                QDLDLSettingsBuilder::default().regularize_enable(false).build().map_err(
                                    |e| Error::Geometry(format!("interlocking: LDL settings: {e}")),
                                )?;
                            match QDLDLFactorisation::new(&pattern.pattern.matrix(shifted), Some(settings)) {
                                Ok(factor) => {
                                    *ldl = Some(Box::new(factor));
                                    return Ok(());
                                }
                                Err(e) => last = format!("interlocking: factorising {n} unknowns: {e}"),
                            }
                        }
                    }
                }
                Err(Error::Geometry(last))
            }
            NormalSolver::Dense { matrix, rows, n } => {
                let mut m = DMatrix::<f64>::from_diagonal(&nalgebra::DVector::from_column_slice(d));
                for (row, wr) in rows.iter().zip(w) {
                    for (col, c) in row.entries() {
                        for a in 0..6 {
                            for b in 0..6 {
                                m[(6 * col + a, 6 * col + b)] += wr * c[a] * c[b];
                            }
                        }
                    }
                }
                debug_assert_eq!(m.nrows(), *n);
                // Near the optimum the weights span many decades; a shift of the order of
                // the rounding keeps the factorisation positive.
                let top = (0..*n).map(|k| m[(k, k)]).fold(0.0, f64::max);
                for shift in [0.0, 1e-14, 1e-12, 1e-10] {
                    let mut shifted = m.clone();
                    for k in 0..*n {
                        shifted[(k, k)] += shift * top;
                    }
                    if let Some(c) = shifted.cholesky() {
                        *matrix = Some(c);
                        return Ok(());
                    }
                }
                Err(Error::Geometry("interlocking: the single-block normal matrix is not positive".into()))
            }
        }
    }

    pub(super) fn solve(&mut self, b: &mut [f64]) {
        match self {
            NormalSolver::Sparse { ldl, .. } => ldl.as_mut().expect("factorised before solving").solve(b),
            NormalSolver::Dense { matrix, .. } => {
                let x = matrix
                    .as_ref()
                    .expect("factorised before solving")
                    .solve(&nalgebra::DVector::from_column_slice(b));
                b.copy_from_slice(x.as_slice());
            }
        }
    }
}

/// Rows per work item of the parallel products: fixed, so that sums are taken in the same
/// order whatever the thread count (determinism).
pub(super) const CHUNK: usize = 4096;

/// `N x` for the rows.
pub(super) fn times(rows: &[Row], x: &[f64]) -> Vec<f64> {
    rows.par_iter().map(|r| row_times(r, x)).collect()
}

/// `Nᵀ y` for the rows: partial sums per fixed chunk of rows, added in chunk order.
pub(super) fn transpose_times(rows: &[Row], y: &[f64], n: usize) -> Vec<f64> {
    let partial = |(rows, y): (&[Row], &[f64])| {
        let mut out = vec![0.0; n];
        for (row, &yr) in rows.iter().zip(y) {
            for (col, coef) in row.entries() {
                for d in 0..6 {
                    out[6 * col + d] += coef[d] * yr;
                }
            }
        }
        out
    };
    let parts: Vec<Vec<f64>> = rows.par_chunks(CHUNK).zip(y.par_chunks(CHUNK)).map(partial).collect();
    let mut out = vec![0.0; n];
    for part in parts {
        for (o, p) in out.iter_mut().zip(part) {
            *o += p;
        }
    }
    out
}
