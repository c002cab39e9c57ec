//! Weaves (thesis 4.2, figs. 4.2–4.5): an `n x m` binary weave matrix, `1` where the warp
//! (along y) lies over the weft (along x), tiling the plane; each crossing becomes the
//! skeleton of one Generalized Abeille Tile.
//!
//! # Crossing skeleton
//!
//! Crossing `(r, c)` sits in the square cell `[c a, (c + 1) a] x [r a, (r + 1) a]` of side
//! `a`. Its two perpendicular *Abeille lines* (bars) are centred on the cell's axis: the top
//! bar at `z = T (1 - inset)`, the bottom bar at `z = T inset`, each `bar * a` long. Where the
//! matrix is `1` the top bar runs along y (the warp is on top) and the bottom bar along x;
//! where it is `0` the other way round — so neighbouring crossings of a plain weave are the
//! two mirrored, 90° rotated halves of Abeille's block (fig. 4.2g/h). The bars are joined:
//!
//! - [`Join::T`] (fig. 4.3b): a vertical stem between the bars' midpoints;
//! - [`Join::V`] (fig. 4.4b): four arms from the centre `(cx, cy, T/2)` up to the top bar and
//!   down to the bottom bar, each at `angle / 2` from the vertical, ending on the bar (at
//!   most at its end): two mirrored V shapes rotated by 90°;
//! - [`Join::Triangles`] (fig. 4.3a): two filled triangles, each a bar with the centre.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::Domain;
use crate::input::Skeleton;

/// Largest weave matrix side (rows or columns).
pub const MAX_SIDE: usize = 256;

/// A binary weave matrix, row-major: `get(r, c) == 1` where the warp lies over the weft.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct WeaveMatrix {
    rows: usize,
    cols: usize,
    cells: Vec<u8>,
}

impl WeaveMatrix {
    /// A checked matrix: not empty, rectangular, entries 0 or 1, at most [`MAX_SIDE`] a side.
    pub fn new(rows: &[Vec<i64>]) -> Result<WeaveMatrix> {
        if rows.is_empty() || rows[0].is_empty() {
            return Err(Error::Weave("the matrix is empty: give at least one row of 0s and 1s".into()));
        }
        let cols = rows[0].len();
        if rows.len() > MAX_SIDE || cols > MAX_SIDE {
            return Err(Error::Weave(format!(
                "{} x {cols} is larger than {MAX_SIDE} x {MAX_SIDE}",
                rows.len()
            )));
        }
        let mut cells = Vec::with_capacity(rows.len() * cols);
        for (r, row) in rows.iter().enumerate() {
            if row.len() != cols {
                return Err(Error::Weave(format!("row {r} has {} entries, row 0 has {cols}", row.len())));
            }
            for (c, &v) in row.iter().enumerate() {
                if v != 0 && v != 1 {
                    return Err(Error::Weave(format!("entry ({r}, {c}) = {v} is not 0 or 1")));
                }
                cells.push(v as u8);
            }
        }
        Ok(WeaveMatrix { rows: rows.len(), cols, cells })
    }

    fn from_fn(rows: usize, cols: usize, f: impl Fn(usize, usize) -> bool) -> WeaveMatrix {
        let cells = (0..rows * cols).map(|k| u8::from(f(k / cols, k % cols))).collect();
        WeaveMatrix { rows, cols, cells }
    }

    /// Plain weave `[[1, 0], [0, 1]]`.
    pub fn plain() -> WeaveMatrix {
        Self::from_fn(2, 2, |r, c| r == c)
    }

    /// Twill `2/under` (`under` = 1 or 2): rows `[1, 1, 0, (0)]` shifted right by the row index.
    pub fn twill(under: usize) -> WeaveMatrix {
        let n = 2 + under.clamp(1, 2);
        Self::from_fn(n, n, |r, c| (c + n - r % n) % n < 2)
    }

    /// Five-end satin, move number 2: `1` iff `c == 2 r mod 5`.
    pub fn satin5() -> WeaveMatrix {
        Self::from_fn(5, 5, |r, c| c == (2 * r) % 5)
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Entry `(r, c)`, indices taken modulo the matrix size (the weave tiles the plane).
    pub fn get(&self, r: usize, c: usize) -> u8 {
        self.cells[(r % self.rows) * self.cols + c % self.cols]
    }
}

/// How the two bars of a crossing are joined (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Join {
    /// A vertical stem between the bars' midpoints (fig. 4.3b).
    T,
    /// Four arms from the centre to the bars (fig. 4.4b).
    V,
    /// Two filled triangles, each a bar with the centre (fig. 4.3a).
    Triangles,
}

/// The shape of the crossing skeletons (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    /// Side `a` of a crossing's square cell.
    pub cell: f64,
    /// Thickness `T` of the shell.
    pub thickness: f64,
    /// Bar length as a fraction of `a`, in `(0, 1)`.
    pub bar: f64,
    /// Distance of the bars from the top and bottom faces, as a fraction of `T`, in `[0, 0.5)`.
    pub inset: f64,
    /// Opening angle of the V arms, degrees, in `(0, 180)`.
    pub angle: f64,
    /// How the bars are joined.
    pub join: Join,
}

impl Crossing {
    /// Check the shape parameters.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: &str, v: f64, range: &str| {
            Err(Error::Input(format!("crossing {what} = {v} must be {range}")))
        };
        if !(self.cell.is_finite() && self.cell > 0.0) {
            return bad("cell", self.cell, "finite and > 0");
        }
        if !(self.thickness.is_finite() && self.thickness > 0.0) {
            return bad("thickness", self.thickness, "finite and > 0");
        }
        if !(self.bar > 0.0 && self.bar < 1.0) {
            return bad("bar", self.bar, "in (0, 1): bars of neighbouring crossings must not touch");
        }
        if !(self.inset >= 0.0 && self.inset < 0.5) {
            return bad("inset", self.inset, "in [0, 0.5): the bottom bar must stay below the top bar");
        }
        if !(self.angle > 0.0 && self.angle < 180.0) {
            return bad("angle", self.angle, "in (0, 180) degrees");
        }
        Ok(())
    }
}

/// The domain and one skeleton per crossing of `matrix` repeated `repeat = [nx, ny]` times
/// (columns along x, rows along y), crossing `(r, c)` at index `r * (nx cols) + c`.
pub fn skeletons(
    matrix: &WeaveMatrix,
    repeat: [usize; 2],
    crossing: &Crossing,
) -> Result<(Domain, Vec<Skeleton>)> {
    crossing.validate()?;
    let (cols, rows) = (matrix.cols() * repeat[0].max(1), matrix.rows() * repeat[1].max(1));
    let a = crossing.cell;
    let t = crossing.thickness;
    let domain = Domain::new(cols as f64 * a, rows as f64 * a, t)?;
    let half = 0.5 * crossing.bar * a;
    let (z_bot, z_top) = (t * crossing.inset, t * (1.0 - crossing.inset));
    let reach = ((0.5 * t - z_bot) * (0.5 * crossing.angle.to_radians()).tan()).min(half);
    let mut out = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            let (cx, cy) = ((c as f64 + 0.5) * a, (r as f64 + 0.5) * a);
            let (top_dir, bot_dir) =
                if matrix.get(r, c) == 1 { (DVec3::Y, DVec3::X) } else { (DVec3::X, DVec3::Y) };
            let top_mid = DVec3::new(cx, cy, z_top);
            let bot_mid = DVec3::new(cx, cy, z_bot);
            let centre = DVec3::new(cx, cy, 0.5 * t);
            let top = [top_mid - top_dir * half, top_mid + top_dir * half];
            let bot = [bot_mid - bot_dir * half, bot_mid + bot_dir * half];
            let skeleton = match crossing.join {
                Join::T => Skeleton { segments: vec![top, bot, [bot_mid, top_mid]], triangles: Vec::new() },
                Join::V => {
                    let mut segments = vec![top, bot];
                    for (mid, dir) in [(top_mid, top_dir), (bot_mid, bot_dir)] {
                        segments.push([centre, mid - dir * reach]);
                        segments.push([centre, mid + dir * reach]);
                    }
                    Skeleton { segments, triangles: Vec::new() }
                }
                Join::Triangles => Skeleton {
                    segments: Vec::new(),
                    triangles: vec![[top[0], top[1], centre], [bot[0], bot[1], centre]],
                },
            };
            out.push(skeleton);
        }
    }
    Ok((domain, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_matrices_match_their_definitions() {
        let p = WeaveMatrix::plain();
        assert_eq!((p.get(0, 0), p.get(0, 1), p.get(1, 0), p.get(1, 1)), (1, 0, 0, 1));
        let t = WeaveMatrix::twill(2);
        assert_eq!((0..4).map(|c| t.get(0, c)).collect::<Vec<_>>(), [1, 1, 0, 0]);
        assert_eq!((0..4).map(|c| t.get(1, c)).collect::<Vec<_>>(), [0, 1, 1, 0]);
        let t = WeaveMatrix::twill(1);
        assert_eq!((0..3).map(|c| t.get(2, c)).collect::<Vec<_>>(), [1, 0, 1]);
        let s = WeaveMatrix::satin5();
        for r in 0..5 {
            assert_eq!((0..5).map(|c| s.get(r, c) as usize).sum::<usize>(), 1);
            assert_eq!(s.get(r, (2 * r) % 5), 1);
        }
    }

    #[test]
    fn bad_matrices_are_weave_errors() {
        assert!(matches!(WeaveMatrix::new(&[]), Err(Error::Weave(m)) if m.contains("empty")));
        assert!(matches!(WeaveMatrix::new(&[vec![]]), Err(Error::Weave(m)) if m.contains("empty")));
        assert!(
            matches!(WeaveMatrix::new(&[vec![1, 0], vec![1]]), Err(Error::Weave(m)) if m.contains("row 1"))
        );
        assert!(matches!(WeaveMatrix::new(&[vec![1, 2]]), Err(Error::Weave(m)) if m.contains("(0, 1) = 2")));
    }
}
