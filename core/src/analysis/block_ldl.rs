//! A sparse `LDLᵀ` factorisation of a symmetric matrix on a [`BlockPattern`] (6 x 6 blocks,
//! one per pair of touching free blocks), done block by block: the fill-reducing order (AMD)
//! and the elimination are on the graph of blocks, and every update is a dense 6 x 6 product,
//! where a scalar sparse factorisation (QDLDL) spends its time on indirect indexing.
//!
//! It computes the scalar `LDLᵀ` without pivoting in the order of the blocks (six
//! consecutive unknowns per block): `L` unit lower triangular, `D` diagonal. In exact
//! arithmetic that is the factorisation QDLDL computes for the same order, so it needs what
//! QDLDL needs: a matrix that is positive definite, or at least has no zero pivot in this
//! order (the equilibrium's normal matrix, with its diagonal shift). A zero or non-finite
//! pivot is an error, never a panic.
//!
//! Layout, in the permuted order of blocks: per block column `k`, the blocks `i > k` of
//! `L`'s column (ascending), each a full 6 x 6 block (row-major); the diagonal block's unit
//! lower triangle and `D`'s six entries. The symbolic analysis (order, elimination tree, the
//! column structures, where every entry of the input goes) is done once per pattern;
//! [`BlockLdl::factor`] is then called with new values as often as wanted.

use super::pattern::BlockPattern;

/// Entries of one 6 x 6 block.
const B: usize = 36;

/// Why a factorisation failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FactorError {
    /// A pivot was zero or not finite (the matrix is singular in this order, or overflowed).
    Pivot,
}

/// The symbolic analysis and the numeric factor of a matrix on a [`BlockPattern`].
pub(crate) struct BlockLdl {
    /// Number of blocks.
    blocks: usize,
    /// `perm[k]`: the block at position `k` of the order.
    perm: Vec<usize>,
    /// Column structure of `L` (permuted block indices `> k`, ascending) in CSC form.
    colptr: Vec<usize>,
    rowind: Vec<usize>,
    /// For each column `k`, the columns `j < k` whose structure holds `k`, with the position
    /// of `k` in column `j`'s list (CSC form over `k`).
    rowptr: Vec<usize>,
    rowcol: Vec<(usize, usize)>,
    /// Where each stored block of the input goes: per column `k`, the input's slots (in the
    /// pattern's column block `j`, slot `s`) with the target (`None`: the diagonal) and
    /// whether the input block is transposed there.
    sources: Vec<Vec<Source>>,
    /// Off-diagonal blocks of `L`, aligned with `rowind`.
    lx: Vec<[f64; B]>,
    /// Unit lower triangle of each diagonal block (row-major; diagonal and above unused).
    ld: Vec<[f64; B]>,
    /// `D`, six entries per block.
    d: Vec<[f64; 6]>,
}

/// One stored block of the input matrix and where it lands in a column of the factor.
#[derive(Clone, Copy, Debug)]
struct Source {
    /// The pattern's column block and slot.
    column: usize,
    slot: usize,
    /// Position in the column's structure, `None` for the diagonal block.
    target: Option<usize>,
    /// The input block (rows of its row block, columns of its column block) is stored
    /// transposed at the target.
    transpose: bool,
}

impl BlockLdl {
    /// The symbolic analysis of `pattern`: an approximate minimum degree order of its graph of
    /// blocks and the structure of the factor.
    pub(crate) fn new(pattern: &BlockPattern) -> BlockLdl {
        let nb = pattern.blocks.len();
        // The graph of blocks, both triangles, for AMD.
        let mut adjacency: Vec<Vec<usize>> = vec![Vec::new(); nb];
        for (j, list) in pattern.blocks.iter().enumerate() {
            for &i in list {
                if i != j {
                    adjacency[i].push(j);
                    adjacency[j].push(i);
                }
            }
        }
        // AMD's input holds the diagonal too: AMD ignores it, but amd 0.2 checks (in debug
        // builds, by a subtraction that overflows) that the entries are at least the columns.
        let mut a_p = Vec::with_capacity(nb + 1);
        let mut a_i = Vec::new();
        a_p.push(0);
        for (j, list) in adjacency.iter_mut().enumerate() {
            list.sort_unstable();
            list.dedup();
            let at = list.partition_point(|&i| i < j);
            a_i.extend_from_slice(&list[..at]);
            a_i.push(j);
            a_i.extend_from_slice(&list[at..]);
            a_p.push(a_i.len());
        }
        let perm = if nb == 0 {
            Vec::new()
        } else {
            // AMD fails only on an invalid pattern, which this construction cannot give; the
            // natural order is a correct (if slower) fallback.
            amd::order(nb, &a_p, &a_i, &amd::Control::default())
                .map(|(p, _, _)| p)
                .unwrap_or_else(|_| (0..nb).collect())
        };
        let mut iperm = vec![0; nb];
        for (k, &b) in perm.iter().enumerate() {
            iperm[b] = k;
        }
        // Column structures by the elimination tree: struct(k) = the neighbours after k, and
        // the structures of k's children, without k.
        let mut structure: Vec<Vec<usize>> = vec![Vec::new(); nb];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); nb];
        for k in 0..nb {
            let mut s: Vec<usize> = adjacency[perm[k]].iter().map(|&b| iperm[b]).filter(|&i| i > k).collect();
            for &c in &children[k] {
                s.extend(structure[c].iter().copied().filter(|&i| i > k));
            }
            s.sort_unstable();
            s.dedup();
            if let Some(&parent) = s.first() {
                children[parent].push(k);
            }
            structure[k] = s;
        }
        let mut colptr = Vec::with_capacity(nb + 1);
        let mut rowind = Vec::new();
        colptr.push(0);
        for s in &structure {
            rowind.extend_from_slice(s);
            colptr.push(rowind.len());
        }
        // Row structures (which columns update column k), with k's position in each.
        let mut counts = vec![0usize; nb + 1];
        for &i in &rowind {
            counts[i + 1] += 1;
        }
        for k in 0..nb {
            counts[k + 1] += counts[k];
        }
        let rowptr = counts.clone();
        let mut rowcol = vec![(0, 0); rowind.len()];
        let mut next = counts;
        for j in 0..nb {
            for (position, &i) in rowind[colptr[j]..colptr[j + 1]].iter().enumerate() {
                rowcol[next[i]] = (j, position);
                next[i] += 1;
            }
        }
        // Where the input's blocks go.
        let mut sources: Vec<Vec<Source>> = vec![Vec::new(); nb];
        for (j, list) in pattern.blocks.iter().enumerate() {
            for (slot, &i) in list.iter().enumerate() {
                let (pi, pj) = (iperm[i], iperm[j]);
                let (column, row) = (pi.min(pj), pi.max(pj));
                let target = if row == column {
                    None
                } else {
                    let s = &rowind[colptr[column]..colptr[column + 1]];
                    Some(s.binary_search(&row).expect("every entry of the matrix is in the factor"))
                };
                // The stored block has rows of block i and columns of block j; at (row,
                // column) the factor wants rows of `row`'s block: transposed when that is j.
                sources[column].push(Source { column: j, slot, target, transpose: pi < pj });
            }
        }
        let len = rowind.len();
        BlockLdl {
            blocks: nb,
            perm,
            colptr,
            rowind,
            rowptr,
            rowcol,
            sources,
            lx: vec![[0.0; B]; len],
            ld: vec![[0.0; B]; nb],
            d: vec![[0.0; 6]; nb],
        }
    }

    /// Blocks of `L` below the diagonal (the fill included).
    #[cfg(test)]
    pub(crate) fn factor_blocks(&self) -> usize {
        self.rowind.len()
    }

    /// Factorises the matrix whose upper triangle `nz` holds in `pattern`'s layout (the
    /// pattern this was built from).
    #[allow(clippy::needless_range_loop)] // dense 6 x 6 index arithmetic
    pub(crate) fn factor(&mut self, pattern: &BlockPattern, nz: &[f64]) -> Result<(), FactorError> {
        let nb = self.blocks;
        // Workspace: the column being formed, one block per entry of its structure, and
        // where each permuted block sits in it.
        let mut work: Vec<[f64; B]> = Vec::new();
        let mut position = vec![usize::MAX; nb];
        for k in 0..nb {
            let (start, end) = (self.colptr[k], self.colptr[k + 1]);
            work.clear();
            work.resize(end - start, [0.0; B]);
            for (p, &i) in self.rowind[start..end].iter().enumerate() {
                position[i] = p;
            }
            // Gather column k of the permuted matrix (lower triangle, full diagonal block).
            let mut diagonal = [0.0; B];
            for source in &self.sources[k] {
                let j = source.column;
                match source.target {
                    None => {
                        for dj in 0..6 {
                            let at = pattern.index(j, 0, j, dj, source.slot);
                            for di in 0..=dj {
                                let v = nz[at + di];
                                diagonal[6 * di + dj] = v;
                                diagonal[6 * dj + di] = v;
                            }
                        }
                    }
                    Some(t) => {
                        let block = &mut work[t];
                        for dj in 0..6 {
                            let at = pattern.colptr[6 * j + dj] + 6 * source.slot;
                            for di in 0..6 {
                                let v = nz[at + di];
                                // Input entry (row di of block i, column dj of block j).
                                if source.transpose {
                                    block[6 * dj + di] = v;
                                } else {
                                    block[6 * di + dj] = v;
                                }
                            }
                        }
                    }
                }
            }
            // Updates from every column j < k whose structure holds k: W_i -= L_ij D_j L_kjᵀ
            // for the rows i >= k of column j.
            for &(j, at) in &self.rowcol[self.rowptr[k]..self.rowptr[k + 1]] {
                let jstart = self.colptr[j];
                let lkj = &self.lx[jstart + at];
                let dj = &self.d[j];
                // F = D_j L_kjᵀ (6 x 6): F[a][b] = d_a L_kj[b][a].
                let mut f = [0.0; B];
                for a in 0..6 {
                    for b in 0..6 {
                        f[6 * a + b] = dj[a] * lkj[6 * b + a];
                    }
                }
                subtract_product(&mut diagonal, lkj, &f);
                for q in jstart + at + 1..self.colptr[j + 1] {
                    let i = self.rowind[q];
                    subtract_product(&mut work[position[i]], &self.lx[q], &f);
                }
            }
            // The diagonal block: scalar LDLᵀ without pivoting.
            let (mut l, mut d) = ([0.0; B], [0.0; 6]);
            for c in 0..6 {
                let mut pivot = diagonal[6 * c + c];
                for e in 0..c {
                    pivot -= l[6 * c + e] * l[6 * c + e] * d[e];
                }
                if pivot == 0.0 || !pivot.is_finite() {
                    return Err(FactorError::Pivot);
                }
                d[c] = pivot;
                l[6 * c + c] = 1.0;
                for r in c + 1..6 {
                    let mut v = diagonal[6 * r + c];
                    for e in 0..c {
                        v -= l[6 * r + e] * l[6 * c + e] * d[e];
                    }
                    l[6 * r + c] = v / pivot;
                }
            }
            // The column below: L_ik = W_i L_kk⁻ᵀ D_k⁻¹ (each row x solves L_kk xᵀ = wᵀ).
            for (block, out) in work.iter().zip(&mut self.lx[start..end]) {
                for r in 0..6 {
                    let mut x = [0.0; 6];
                    for c in 0..6 {
                        let mut v = block[6 * r + c];
                        for e in 0..c {
                            v -= l[6 * c + e] * x[e];
                        }
                        x[c] = v;
                    }
                    for c in 0..6 {
                        out[6 * r + c] = x[c] / d[c];
                    }
                }
            }
            self.ld[k] = l;
            self.d[k] = d;
        }
        Ok(())
    }

    /// Solves `M x = b` in place with the last factorisation.
    #[allow(clippy::needless_range_loop)] // dense 6 x 6 index arithmetic
    pub(crate) fn solve(&self, b: &mut [f64]) {
        let nb = self.blocks;
        let mut y = vec![[0.0; 6]; nb];
        for (k, &orig) in self.perm.iter().enumerate() {
            y[k].copy_from_slice(&b[6 * orig..6 * orig + 6]);
        }
        // L y = b.
        for k in 0..nb {
            let l = &self.ld[k];
            let mut v = y[k];
            for r in 1..6 {
                for e in 0..r {
                    v[r] -= l[6 * r + e] * v[e];
                }
            }
            y[k] = v;
            for q in self.colptr[k]..self.colptr[k + 1] {
                let (i, lik) = (self.rowind[q], &self.lx[q]);
                for r in 0..6 {
                    y[i][r] -= (0..6).map(|c| lik[6 * r + c] * v[c]).sum::<f64>();
                }
            }
        }
        // D.
        for (v, d) in y.iter_mut().zip(&self.d) {
            for r in 0..6 {
                v[r] /= d[r];
            }
        }
        // Lᵀ x = y.
        for k in (0..nb).rev() {
            let mut v = y[k];
            for q in self.colptr[k]..self.colptr[k + 1] {
                let (i, lik) = (self.rowind[q], &self.lx[q]);
                for c in 0..6 {
                    v[c] -= (0..6).map(|r| lik[6 * r + c] * y[i][r]).sum::<f64>();
                }
            }
            let l = &self.ld[k];
            for r in (0..6).rev() {
                for e in r + 1..6 {
                    v[r] -= l[6 * e + r] * v[e];
                }
            }
            y[k] = v;
        }
        for (k, v) in y.iter().enumerate() {
            let orig = self.perm[k];
            b[6 * orig..6 * orig + 6].copy_from_slice(v);
        }
    }
}

/// `out -= a f` for 6 x 6 row-major blocks.
#[inline]
fn subtract_product(out: &mut [f64; B], a: &[f64; B], f: &[f64; B]) {
    for r in 0..6 {
        let mut row = [0.0; 6];
        for e in 0..6 {
            let x = a[6 * r + e];
            for c in 0..6 {
                row[c] += x * f[6 * e + c];
            }
        }
        for c in 0..6 {
            out[6 * r + c] -= row[c];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

    /// A small deterministic generator (the tests need no crate for it).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    /// A random symmetric positive semi-definite matrix on a random pattern of `nb` blocks,
    /// built as the equilibrium's normal matrix is: `Σ_e c_e c_eᵀ` over random "contacts" `e`
    /// coupling one or two blocks, three columns each, plus `shift` on the diagonal. Returns
    /// the pattern, its upper-triangle values and the dense matrix.
    fn random(nb: usize, contacts: usize, shift: f64, seed: u64) -> (BlockPattern, Vec<f64>, Vec<f64>) {
        let mut rng = Lcg(seed);
        let mut pairs = Vec::new();
        let mut columns = Vec::new();
        for e in 0..contacts {
            let a = ((rng.next() + 1.0) * 0.5 * nb as f64) as usize % nb;
            // Mostly near neighbours in index (a banded, grid-like graph), some far.
            let b = if e % 7 == 0 {
                ((rng.next() + 1.0) * 0.5 * nb as f64) as usize % nb
            } else {
                (a + 1 + (((rng.next() + 1.0) * 2.0) as usize)) % nb
            };
            pairs.push((a, b));
            // Three columns per contact, each with entries in the rows of a and b.
            for _ in 0..3 {
                let mut col = vec![0.0; 12];
                col.iter_mut().for_each(|v| *v = rng.next());
                columns.push((a, b, col));
            }
        }
        let pattern = BlockPattern::new(nb, pairs.iter().copied());
        let n = 6 * nb;
        let mut dense = vec![0.0; n * n];
        for (a, b, col) in &columns {
            let rows: Vec<(usize, f64)> = (0..6)
                .map(|r| (6 * a + r, col[r]))
                .chain((0..6).map(|r| (6 * b + r, if a == b { 0.0 } else { col[6 + r] })))
                .collect();
            for &(i, x) in &rows {
                for &(j, y) in &rows {
                    dense[i * n + j] += x * y;
                }
            }
        }
        for i in 0..n {
            dense[i * n + i] += shift;
        }
        let mut nz = vec![0.0; pattern.rowval.len()];
        for col in 0..n {
            for k in pattern.colptr[col]..pattern.colptr[col + 1] {
                nz[k] = dense[pattern.rowval[k] * n + col];
            }
        }
        (pattern, nz, dense)
    }

    /// Dense Gaussian elimination with partial pivoting: the oracle.
    fn dense_solve(mut a: Vec<f64>, mut b: Vec<f64>) -> Vec<f64> {
        let n = b.len();
        for c in 0..n {
            let p = (c..n).max_by(|&x, &y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs())).unwrap_or(c);
            for k in 0..n {
                a.swap(c * n + k, p * n + k);
            }
            b.swap(c, p);
            for r in c + 1..n {
                let f = a[r * n + c] / a[c * n + c];
                for k in c..n {
                    a[r * n + k] -= f * a[c * n + k];
                }
                b[r] -= f * b[c];
            }
        }
        let mut x = vec![0.0; n];
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|k| a[r * n + k] * x[k]).sum();
            x[r] = (b[r] - s) / a[r * n + r];
        }
        x
    }

    #[test]
    fn solves_like_dense_elimination_on_random_block_patterns() {
        for (seed, nb, contacts) in [(1, 1, 2), (2, 5, 9), (3, 30, 80), (4, 60, 200), (5, 17, 17)] {
            let (pattern, nz, dense) = random(nb, contacts, 1e-3, seed);
            let mut factor = BlockLdl::new(&pattern);
            factor.factor(&pattern, &nz).expect("positive definite");
            let mut rng = Lcg(seed + 100);
            let rhs: Vec<f64> = (0..6 * nb).map(|_| rng.next()).collect();
            let mut x = rhs.clone();
            factor.solve(&mut x);
            let want = dense_solve(dense.clone(), rhs.clone());
            let scale = want.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
            for (a, b) in x.iter().zip(&want) {
                assert!((a - b).abs() <= 1e-8 * scale, "seed {seed}: {a} vs {b}");
            }
            // Refactorised with other values on the same pattern (as every iteration does).
            let doubled: Vec<f64> = nz.iter().map(|v| 2.0 * v).collect();
            factor.factor(&pattern, &doubled).expect("positive definite");
            let mut y = rhs.clone();
            factor.solve(&mut y);
            for (a, b) in y.iter().zip(&want) {
                assert!((2.0 * a - b).abs() <= 1e-8 * scale, "seed {seed}, refactorised: {a} vs {b}");
            }
        }
    }

    #[test]
    fn agrees_with_qdldl_when_nearly_singular() {
        // Fewer contacts than unknowns: singular but for the shift (a block held along a line).
        let (pattern, nz, _) = random(12, 6, 1e-10, 9);
        let mut factor = BlockLdl::new(&pattern);
        factor.factor(&pattern, &nz).expect("the shift keeps it factorisable");
        let settings = QDLDLSettingsBuilder::default().regularize_enable(false).build().expect("settings");
        let mut qdldl =
            QDLDLFactorisation::new(&pattern.matrix(nz.clone()), Some(settings)).expect("qdldl factorises");
        let mut rng = Lcg(5);
        let rhs: Vec<f64> = (0..72).map(|_| rng.next()).collect();
        let (mut a, mut b) = (rhs.clone(), rhs.clone());
        factor.solve(&mut a);
        qdldl.solve(&mut b);
        // Residuals of both against the matrix: small relative to |M| |x|.
        let residual = |x: &[f64]| {
            let (colptr, rowval) = (&pattern.colptr, &pattern.rowval);
            let mut out = vec![0.0; 72];
            for col in 0..72 {
                for k in colptr[col]..colptr[col + 1] {
                    let row = rowval[k];
                    out[row] += nz[k] * x[col];
                    if row != col {
                        out[col] += nz[k] * x[row];
                    }
                }
            }
            let big = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            out.iter().zip(&rhs).map(|(o, r)| (o - r).abs()).fold(0.0, f64::max) / big
        };
        let (ra, rb) = (residual(&a), residual(&b));
        assert!(ra <= 10.0 * rb.max(1e-15), "block LDLᵀ residual {ra:e} vs QDLDL {rb:e}");
    }

    #[test]
    fn a_zero_pivot_is_an_error_not_a_panic() {
        let pattern = BlockPattern::new(2, [(0, 1)]);
        let nz = vec![0.0; pattern.rowval.len()];
        let mut factor = BlockLdl::new(&pattern);
        assert_eq!(factor.factor(&pattern, &nz), Err(FactorError::Pivot));
        let nan = vec![f64::NAN; pattern.rowval.len()];
        assert_eq!(factor.factor(&pattern, &nan), Err(FactorError::Pivot));
    }

    #[test]
    fn the_order_reduces_fill_on_a_grid() {
        // A 20 x 20 grid of blocks, numbered row by row: the natural order fills the band
        // (about 20 blocks per column); AMD's stays well below.
        let n = 20;
        let mut pairs = Vec::new();
        for r in 0..n {
            for c in 0..n {
                if c + 1 < n {
                    pairs.push((r * n + c, r * n + c + 1));
                }
                if r + 1 < n {
                    pairs.push((r * n + c, (r + 1) * n + c));
                }
            }
        }
        let pattern = BlockPattern::new(n * n, pairs);
        let factor = BlockLdl::new(&pattern);
        assert!(factor.factor_blocks() < 12 * n * n, "{} blocks below the diagonal", factor.factor_blocks());
    }
}
