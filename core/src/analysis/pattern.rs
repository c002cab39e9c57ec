//! The block-sparse pattern both analyses' normal matrices share: one 6 x 6 block per pair of
//! touching free blocks (their six unknowns each), upper triangle, compressed columns, for
//! QDLDL (interlocking) and the block `LDLᵀ` of `block_ldl` (equilibrium).

use clarabel::algebra::CscMatrix;

/// The pattern of a symmetric matrix with 6 x 6 blocks.
pub(crate) struct BlockPattern {
    pub(crate) n: usize,
    pub(crate) colptr: Vec<usize>,
    pub(crate) rowval: Vec<usize>,
    /// For each column block `J`, the blocks `I <= J` it couples to, ascending (`J` last).
    pub(crate) blocks: Vec<Vec<usize>>,
}

impl BlockPattern {
    /// The pattern of `tiles` blocks coupled by `pairs` (in any order, repeats allowed).
    pub(crate) fn new(tiles: usize, pairs: impl IntoIterator<Item = (usize, usize)>) -> BlockPattern {
        let mut blocks: Vec<Vec<usize>> = (0..tiles).map(|j| vec![j]).collect();
        for (a, b) in pairs {
            blocks[a.max(b)].push(a.min(b));
        }
        for list in &mut blocks {
            list.sort_unstable();
            list.dedup();
        }
        let n = 6 * tiles;
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        colptr.push(0);
        for (j, list) in blocks.iter().enumerate() {
            for dj in 0..6 {
                for &i in &list[..list.len() - 1] {
                    rowval.extend(6 * i..6 * i + 6);
                }
                rowval.extend(6 * j..=6 * j + dj);
                colptr.push(rowval.len());
            }
        }
        BlockPattern { n, colptr, rowval, blocks }
    }

    /// The slot of block `i <= j` in column block `j`'s list.
    pub(crate) fn slot(&self, i: usize, j: usize) -> usize {
        self.blocks[j].binary_search(&i).expect("every coupled pair was listed")
    }

    /// The slot of block `j`'s own (diagonal) block.
    pub(crate) fn diagonal_slot(&self, j: usize) -> usize {
        self.blocks[j].len() - 1
    }

    /// Where entry `(6 i + di, 6 j + dj)` (`i < j`, or `i == j` and `di <= dj`) is stored,
    /// `slot` being [`BlockPattern::slot`]`(i, j)`.
    pub(crate) fn index(&self, i: usize, di: usize, j: usize, dj: usize, slot: usize) -> usize {
        debug_assert!(i < j || di <= dj);
        self.colptr[6 * j + dj] + 6 * slot + di
    }

    /// The matrix with values `nz` on this pattern.
    pub(crate) fn matrix(&self, nz: Vec<f64>) -> CscMatrix<f64> {
        CscMatrix::new(self.n, self.n, self.colptr.clone(), self.rowval.clone(), nz)
    }
}
