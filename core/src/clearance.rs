//! Printing clearance: a tile shrunk so that neighbours printed side by side end `gap` apart.
//!
//! Every face plane moves inward by `gap / 2`; each vertex moves to the least-squares meeting
//! point of its moved incident planes (a vertex offset of the polyhedral surface). Where the
//! planes meet in one point (convex corners, edges, flat faces) this is the exact inward
//! offset; elsewhere it is the closest compromise. Connectivity and neighbour tags are kept.

use glam::{DMat3, DVec3};

use crate::error::{Error, Result};
use crate::mesh::Tile;

/// Eigenvalues of a vertex's normal matrix, normalised to trace 1 by the fan's area, below
/// which a direction counts as unconstrained (pseudo-inverse): a fan whose normals spread by
/// less than about 3 degrees moves only along its mean normal, never sideways.
const PSEUDO_INVERSE_CUTOFF: f64 = 1e-3;

/// Largest vertex displacement, in gaps: bounds needle-sharp vertices (a cone apex of
/// half-angle below about 7 degrees would otherwise move by more than `4 * gap`).
const MAX_DISPLACEMENT_GAPS: f64 = 4.0;

/// `tile` with every face offset inward by `gap / 2`, so that two tiles sharing an interface
/// end `gap` apart (clearance for 3D printing an interlocking assembly).
///
/// Errors ([`Error::Input`]): `gap` negative or not finite; a malformed tile (no triangles,
/// indices out of range, non-finite vertices, non-positive volume); or a gap so large that the
/// tile would invert (non-positive volume, or a face turned against its original normal).
/// `gap == 0` returns a clone.
pub fn shrink(tile: &Tile, gap: f64) -> Result<Tile> {
    if !gap.is_finite() || gap < 0.0 {
        return Err(Error::Input(format!("clearance gap {gap} must be finite and non-negative")));
    }
    if gap == 0.0 {
        return Ok(tile.clone());
    }
    validate(tile)?;

    let n = tile.vertices.len();
    let mut normal_matrix = vec![DMat3::ZERO; n];
    let mut normal_sum = vec![DVec3::ZERO; n];
    let mut weight = vec![0.0; n];
    for t in &tile.triangles {
        let [a, b, c] = t.map(|i| tile.vertices[i as usize]);
        let cross = (b - a).cross(c - a);
        let twice_area = cross.length();
        if twice_area == 0.0 {
            continue;
        }
        let normal = cross / twice_area;
        let area = 0.5 * twice_area;
        let outer = DMat3::from_cols(normal * normal.x, normal * normal.y, normal * normal.z);
        for &i in t {
            let i = i as usize;
            normal_matrix[i] += outer * area;
            normal_sum[i] += normal * area;
            weight[i] += area;
        }
    }

    let offset = 0.5 * gap;
    let limit = MAX_DISPLACEMENT_GAPS * gap;
    let vertices = (0..n)
        .map(|i| {
            let delta = displacement(normal_matrix[i], normal_sum[i], weight[i], offset);
            tile.vertices[i] + delta.clamp_length_max(limit)
        })
        .collect();
    let shrunk = Tile { vertices, triangles: tile.triangles.clone(), neighbors: tile.neighbors.clone() };

    let flipped = tile.triangles.iter().any(|t| {
        let before = face_cross(tile, t);
        before != DVec3::ZERO && before.dot(face_cross(&shrunk, t)) <= 0.0
    });
    let volume = shrunk.volume();
    if flipped || volume.is_nan() || volume <= 0.0 {
        let (lo, hi) = tile.bounds();
        let extent = (hi - lo).min_element();
        return Err(Error::Input(format!("gap {gap} too large for this tile (smallest extent {extent})")));
    }
    Ok(shrunk)
}

/// The least-squares vertex motion `d` with `n_f . d = -offset` for every incident face `f`,
/// weighted by face area: `d = -offset * pinv(sum w n n^T) * sum w n`.
fn displacement(normal_matrix: DMat3, normal_sum: DVec3, weight: f64, offset: f64) -> DVec3 {
    if weight <= 0.0 {
        return DVec3::ZERO;
    }
    let (values, vectors) = symmetric_eigen(normal_matrix * weight.recip());
    let rhs = normal_sum * (-offset / weight);
    values
        .iter()
        .zip(vectors)
        .filter(|(&value, _)| value > PSEUDO_INVERSE_CUTOFF)
        .map(|(&value, vector)| vector * (vector.dot(rhs) / value))
        .sum()
}

/// Twice the area vector of triangle `t` of `tile`.
fn face_cross(tile: &Tile, t: &[u32; 3]) -> DVec3 {
    let [a, b, c] = t.map(|i| tile.vertices[i as usize]);
    (b - a).cross(c - a)
}

/// A tile that can be offset: triangles, indices in range, finite vertices, positive volume.
fn validate(tile: &Tile) -> Result<()> {
    if tile.triangles.is_empty() {
        return Err(Error::Input("cannot shrink a tile without triangles".into()));
    }
    let n = tile.vertices.len();
    for (t, triangle) in tile.triangles.iter().enumerate() {
        if let Some(&i) = triangle.iter().find(|&&i| i as usize >= n) {
            return Err(Error::Input(format!(
                "cannot shrink: triangle {t} uses vertex {i} but the tile has {n} vertices"
            )));
        }
    }
    if let Some(v) = tile.vertices.iter().position(|v| !v.is_finite()) {
        return Err(Error::Input(format!("cannot shrink: vertex {v} is not finite")));
    }
    let volume = tile.volume();
    if volume.is_nan() || volume <= 0.0 {
        return Err(Error::Input(format!(
            "cannot shrink a tile of volume {volume} (it must be closed and outward)"
        )));
    }
    Ok(())
}

/// Eigenvalues and unit eigenvectors of a symmetric 3x3 matrix, by cyclic Jacobi rotations
/// (Numerical Recipes 11.1): unconditionally stable, and exact enough for a pseudo-inverse.
fn symmetric_eigen(m: DMat3) -> ([f64; 3], [DVec3; 3]) {
    let mut a = m.to_cols_array_2d();
    let mut v = DMat3::IDENTITY.to_cols_array_2d();
    for _ in 0..32 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let diagonal = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2);
        if off <= f64::EPSILON.powi(2) * diagonal {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + theta.hypot(1.0));
            let c = (t * t + 1.0).sqrt().recip();
            let s = t * c;
            rotate_columns(&mut a, p, q, c, s);
            let (row_p, row_q) = (a[p], a[q]);
            a[p] = std::array::from_fn(|k| c * row_p[k] - s * row_q[k]);
            a[q] = std::array::from_fn(|k| s * row_p[k] + c * row_q[k]);
            rotate_columns(&mut v, p, q, c, s);
        }
    }
    let values = [a[0][0], a[1][1], a[2][2]];
    let vectors = [0, 1, 2].map(|k| DVec3::new(v[0][k], v[1][k], v[2][k]));
    (values, vectors)
}

/// `m * J` for the Jacobi rotation `J` in the `(p, q)` plane (`J[p][q] = s`, `J[q][p] = -s`).
fn rotate_columns(m: &mut [[f64; 3]; 3], p: usize, q: usize, c: f64, s: f64) {
    for row in m.iter_mut() {
        let (kp, kq) = (row[p], row[q]);
        row[p] = c * kp - s * kq;
        row[q] = s * kp + c * kq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::fixtures::{box_tile, unit_cube};
    use crate::mesh::Neighbor;

    fn assert_valid(tile: &Tile) {
        let check = tile.check();
        assert!(check.closed && check.manifold && check.outward, "{check:?}");
    }

    /// The tetrahedron `(0,0,0), (1,0,0), (0,1,0), (0,0,1)`, outward.
    fn corner_tetrahedron() -> Tile {
        Tile {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
            neighbors: vec![Neighbor::Bottom, Neighbor::Top, Neighbor::Bottom, Neighbor::Top],
        }
    }

    #[test]
    fn unit_cube_shrinks_to_the_inner_cube() {
        let cube = unit_cube();
        let shrunk = shrink(&cube, 0.1).expect("small gap");
        assert_valid(&shrunk);
        assert!((shrunk.volume() - 0.9f64.powi(3)).abs() < 1e-9, "{}", shrunk.volume());
        let (lo, hi) = shrunk.bounds();
        assert!((lo - DVec3::splat(0.05)).abs().max_element() < 1e-12, "{lo}");
        assert!((hi - DVec3::splat(0.95)).abs().max_element() < 1e-12, "{hi}");
        assert_eq!(shrunk.triangles, cube.triangles);
        assert_eq!(shrunk.neighbors, cube.neighbors);
    }

    #[test]
    fn neighbouring_boxes_end_one_gap_apart() {
        let gap = 0.2;
        let left = shrink(&box_tile(DVec3::ZERO, DVec3::new(2.0, 1.0, 1.0)), gap).expect("left");
        let right =
            shrink(&box_tile(DVec3::new(2.0, 0.0, 0.0), DVec3::new(3.0, 1.0, 1.0)), gap).expect("right");
        assert_valid(&left);
        assert!((left.volume() - 1.8 * 0.8 * 0.8).abs() < 1e-9, "{}", left.volume());
        let apart = right.bounds().0.x - left.bounds().1.x;
        assert!((apart - gap).abs() < 1e-12, "{apart}");
    }

    #[test]
    fn tetrahedron_shrinks_about_its_incentre() {
        let tetrahedron = corner_tetrahedron();
        let inradius = 3.0 * tetrahedron.volume() / tetrahedron.area();
        for gap in [0.01, 0.05, 0.2, 0.4] {
            let shrunk = shrink(&tetrahedron, gap).expect("gap below the inradius");
            assert_valid(&shrunk);
            let ratio = shrunk.volume() / tetrahedron.volume();
            let expected = ((inradius - 0.5 * gap) / inradius).powi(3);
            assert!((ratio - expected).abs() < 1e-9, "gap {gap}: {ratio} vs {expected}");
        }
    }

    #[test]
    fn nearly_coplanar_fan_moves_along_its_normal() {
        // The top face of the cube split into four triangles around an off-centre vertex
        // raised by a hair: a fan whose planes almost, but not exactly, agree.
        let mut tile = unit_cube();
        let top: Vec<usize> =
            (0..tile.triangles.len()).filter(|&t| tile.neighbors[t] == Neighbor::Top).collect();
        for &t in top.iter().rev() {
            tile.triangles.remove(t);
            tile.neighbors.remove(t);
        }
        tile.vertices.push(DVec3::new(0.3, 0.6, 1.0 + 1e-9));
        for [a, b] in [[4, 5], [5, 7], [7, 6], [6, 4]] {
            tile.triangles.push([a, b, 8]);
            tile.neighbors.push(Neighbor::Top);
        }
        assert_valid(&tile);
        let shrunk = shrink(&tile, 0.1).expect("small gap");
        assert_valid(&shrunk);
        let motion = shrunk.vertices[8] - tile.vertices[8];
        assert!((motion - DVec3::new(0.0, 0.0, -0.05)).length() < 1e-6, "{motion}");
        assert!((shrunk.volume() - 0.9f64.powi(3)).abs() < 1e-6, "{}", shrunk.volume());
    }

    #[test]
    fn gap_too_large_is_an_error() {
        for gap in [1.0, 1.5, 10.0] {
            match shrink(&unit_cube(), gap) {
                Err(Error::Input(message)) => {
                    assert!(message.contains("too large"), "{message}");
                    assert!(message.contains("smallest extent 1"), "{message}");
                }
                other => panic!("gap {gap}: expected an input error, got {other:?}"),
            }
        }
        let tetrahedron = corner_tetrahedron();
        let inradius = 3.0 * tetrahedron.volume() / tetrahedron.area();
        assert!(shrink(&tetrahedron, 2.0 * inradius * 1.01).is_err());
    }

    #[test]
    fn invalid_gaps_are_errors() {
        for gap in [-0.1, -0.0001, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(shrink(&unit_cube(), gap), Err(Error::Input(_))), "gap {gap}");
        }
    }

    #[test]
    fn zero_gap_is_a_clone() {
        let cube = unit_cube();
        assert_eq!(shrink(&cube, 0.0).expect("zero gap"), cube);
    }

    #[test]
    fn malformed_tiles_are_errors_not_panics() {
        let mut out_of_range = unit_cube();
        out_of_range.triangles[0][2] = 99;
        let mut inside_out = unit_cube();
        inside_out.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        for tile in [Tile::default(), out_of_range, inside_out] {
            assert!(matches!(shrink(&tile, 0.1), Err(Error::Input(_))));
        }
    }

    #[test]
    fn jacobi_eigen_decomposes_symmetric_matrices() {
        let cases = [
            DMat3::from_cols_array(&[2.0, 1.0, 0.5, 1.0, 3.0, -0.25, 0.5, -0.25, 1.0]),
            DMat3::from_cols_array(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            DMat3::from_cols_array(&[1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1e-12]),
        ];
        for m in cases {
            let (values, vectors) = symmetric_eigen(m);
            let mut rebuilt = DMat3::ZERO;
            for (value, v) in values.iter().zip(vectors) {
                assert!((v.length() - 1.0).abs() < 1e-12);
                assert!((m * v - v * *value).length() < 1e-12, "{m} {v} {value}");
                rebuilt += DMat3::from_cols(v * v.x, v * v.y, v * v.z) * *value;
            }
            assert!(rebuilt.abs_diff_eq(m, 1e-12), "{rebuilt} vs {m}");
        }
    }
}
