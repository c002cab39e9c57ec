//! Printing clearance: a tile shrunk so that neighbours printed side by side end `gap` apart.
//!
//! Every face plane moves inward by `gap / 2`; each vertex moves to the least-squares meeting
//! point of its moved incident planes (a vertex offset of the polyhedral surface). Where the
//! planes meet in one point (convex corners, edges, flat faces) this is the exact inward
//! offset; elsewhere it is the closest compromise. Connectivity and neighbour tags are kept.

use glam::{DMat3, DVec2, DVec3};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geom;
use crate::tiles::Assembly;
use crate::tiles::Tile;

/// Eigenvalues of a vertex's normal matrix, normalised to trace 1 by the fan's area, below
/// which a direction counts as unconstrained (pseudo-inverse): a fan whose normals spread by
/// less than about 3 degrees moves only along its mean normal, never sideways.
const PSEUDO_INVERSE_CUTOFF: f64 = 1e-3;

/// Largest vertex displacement, in gaps: bounds needle-sharp vertices (a cone apex of
/// half-angle below about 7 degrees would otherwise move by more than `4 * gap`).
const MAX_DISPLACEMENT_GAPS: f64 = 4.0;

/// A printing clearance must be finite and `>= 0` ([`Error::Input`] naming it otherwise).
pub fn check_gap(gap: f64) -> Result<()> {
    if gap.is_finite() && gap >= 0.0 {
        Ok(())
    } else {
        Err(Error::Input(format!("clearance {gap} must be a finite gap >= 0")))
    }
}

/// `assembly` with every tile [`shrink`]ed by `gap` (the CLI's `--clearance`, the front ends'
/// clearance option); errors name the tile.
pub fn shrink_assembly(assembly: &Assembly, gap: f64) -> Result<Assembly> {
    check_gap(gap)?;
    let tiles = assembly
        .tiles
        .par_iter()
        .enumerate()
        .map(|(i, tile)| {
            shrink(tile, gap).map_err(|e| match e {
                Error::Input(reason) => Error::Input(format!("clearance of tile {i}: {reason}")),
                other => other,
            })
        })
        .collect::<Result<Vec<Tile>>>()?;
    Ok(Assembly { tiles, ..assembly.clone() })
}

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
    let (values, vectors) = geom::symmetric_eigen(normal_matrix * weight.recip());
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

/// Sine of the smallest turn that counts as a corner of a cross-section: points along one
/// Voronoi edge (the slice of a triangulated side face) are collinear up to rounding, and their
/// offset lines would meet anywhere along it.
const COLLINEAR: f64 = 1e-7;

/// Relative length (of the polygon's perimeter) below which a polygon edge gives no offset line:
/// its direction is rounding noise, and an offset by any visible gap removes it anyway.
const TINY_EDGE: f64 = 1e-9;

/// `tile` with its side faces offset inward by `gap / 2` in the xy plane only: the hole of a
/// thickened-wall metamaterial (thesis 5.3.3, fig. 5.1), whose neighbouring holes end `gap`
/// apart. Vertices keep their height, so the caps stay in `z = 0` and `z = T`.
///
/// The tile must have convex horizontal cross-sections, as loft tiles do (each is a Voronoi
/// polygon). At the height of every vertex the tile is sliced, the slice (its convex hull)
/// replaced by its exact inward offset (the intersection of its edges' moved half-planes,
/// thesis 5.3.3: "we offset the polygon inside"), and each vertex of that height moved with the
/// edge it lies on: a point at the fraction `t` of an edge goes to the fraction `t` of the
/// moved edge. Where the offset removes an edge, both its ends go to the same point (those
/// faces keep their connectivity with zero area). This needs no particular triangulation of
/// the sides. Connectivity and neighbour tags are kept.
///
/// Errors ([`Error::Input`]): `gap` negative or not finite; a malformed tile; a gap that empties
/// a cross-section or turns a face over. `gap == 0` returns a clone.
pub fn shrink_sides(tile: &Tile, gap: f64) -> Result<Tile> {
    if !gap.is_finite() || gap < 0.0 {
        return Err(Error::Input(format!("wall gap {gap} must be finite and non-negative")));
    }
    if gap == 0.0 {
        return Ok(tile.clone());
    }
    validate(tile)?;
    let offset = 0.5 * gap;
    let mut edges: Vec<(u32, u32)> = tile
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mut by_height: Vec<u32> = (0..tile.vertices.len() as u32).collect();
    by_height.sort_by(|&a, &b| tile.vertices[a as usize].z.total_cmp(&tile.vertices[b as usize].z));
    let mut vertices = tile.vertices.clone();
    for level in by_height.chunk_by(|&a, &b| tile.vertices[a as usize].z == tile.vertices[b as usize].z) {
        let z = tile.vertices[level[0] as usize].z;
        let mut slice: Vec<DVec2> = level.iter().map(|&v| tile.vertices[v as usize].truncate()).collect();
        for &(a, b) in &edges {
            let (pa, pb) = (tile.vertices[a as usize], tile.vertices[b as usize]);
            let (lo, hi) = if pa.z < pb.z { (pa, pb) } else { (pb, pa) };
            if lo.z < z && z < hi.z {
                slice.push(lo.truncate().lerp(hi.truncate(), (z - lo.z) / (hi.z - lo.z)));
            }
        }
        let hull = convex_hull(slice);
        let inner = offset_polygon(&hull, offset).ok_or_else(|| {
            Error::Input(format!("gap {gap} too large for this tile: its cross-section at z = {z} vanishes"))
        })?;
        for &v in level {
            let p = tile.vertices[v as usize].truncate();
            vertices[v as usize] = follow_edge(p, &hull, &inner).extend(z);
        }
    }
    let shrunk = Tile { vertices, triangles: tile.triangles.clone(), neighbors: tile.neighbors.clone() };
    let flipped = tile.triangles.iter().any(|t| face_cross(tile, t).dot(face_cross(&shrunk, t)) < 0.0);
    let volume = shrunk.volume();
    if flipped || volume.is_nan() || volume <= 0.0 {
        return Err(Error::Input(format!("gap {gap} too large for this tile (a side face turns over)")));
    }
    Ok(shrunk)
}

/// Where `p`, on (or next to) the boundary of the convex polygon `hull`, goes when `hull`'s
/// vertices move to `moved`: along the nearest edge, to the same fraction of the moved edge,
/// keeping its small distance off the edge.
fn follow_edge(p: DVec2, hull: &[DVec2], moved: &[DVec2]) -> DVec2 {
    let m = hull.len();
    let mut best = (f64::INFINITY, p);
    for k in 0..m {
        let (a, b) = (hull[k], hull[(k + 1) % m]);
        let d = b - a;
        let t = if d.length_squared() > 0.0 {
            ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let foot = a + d * t;
        let distance = p.distance(foot);
        if distance < best.0 {
            best = (distance, moved[k].lerp(moved[(k + 1) % m], t) + (p - foot));
        }
    }
    best.1
}

/// Convex hull of `points`, counter-clockwise (Andrew's monotone chain), then without corners
/// that turn by less than [`COLLINEAR`] (points along one straight edge, up to rounding).
fn convex_hull(mut points: Vec<DVec2>) -> Vec<DVec2> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let mut hull: Vec<DVec2> = geom::convex_hull(&points, 0.0).into_iter().map(|i| points[i]).collect();
    // Corners of a convex polygon turn left by less than half a turn: a tiny sine with the
    // edges pointing the same way is a straight continuation.
    let mut k = 0;
    while hull.len() > 3 && k < hull.len() {
        let m = hull.len();
        let (a, b, c) = (hull[(k + m - 1) % m], hull[k], hull[(k + 1) % m]);
        let (e1, e2) = (b - a, c - b);
        if e1.dot(e2) > 0.0 && e1.perp_dot(e2) <= COLLINEAR * e1.length() * e2.length() {
            hull.remove(k);
            k = k.saturating_sub(1);
        } else {
            k += 1;
        }
    }
    hull
}

/// The exact inward offset by `offset` of the convex counter-clockwise `polygon`, as one point
/// per input vertex: the vertex where the offset lines of its surviving neighbouring edges meet
/// (the ends of an edge that vanishes meet at one point). `None` if nothing is left.
fn offset_polygon(polygon: &[DVec2], offset: f64) -> Option<Vec<DVec2>> {
    let m = polygon.len();
    if m < 3 {
        return None;
    }
    let perimeter: f64 = (0..m).map(|k| polygon[k].distance(polygon[(k + 1) % m])).sum();
    let (lo, hi) = polygon
        .iter()
        .fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let margin = (hi - lo).max_element() + offset + 1.0;
    const BOX: usize = usize::MAX;
    // Vertices with the label of the edge that leaves them (BOX for the starting box).
    let mut clipped: Vec<(DVec2, usize)> = [
        DVec2::new(lo.x - margin, lo.y - margin),
        DVec2::new(hi.x + margin, lo.y - margin),
        DVec2::new(hi.x + margin, hi.y + margin),
        DVec2::new(lo.x - margin, hi.y + margin),
    ]
    .into_iter()
    .map(|p| (p, BOX))
    .collect();
    for k in 0..m {
        let (a, b) = (polygon[k], polygon[(k + 1) % m]);
        let d = b - a;
        if d.length() <= TINY_EDGE * perimeter {
            continue;
        }
        let normal = d.perp() / d.length();
        let level = normal.dot(a) + offset;
        let side = |p: DVec2| normal.dot(p) - level;
        let mut out = Vec::with_capacity(clipped.len() + 1);
        for i in 0..clipped.len() {
            let (s, label) = clipped[i];
            let (e, next_label) = clipped[(i + 1) % clipped.len()];
            let (ds, de) = (side(s), side(e));
            match (ds >= 0.0, de >= 0.0) {
                (true, true) => out.push((e, next_label)),
                (true, false) => out.push((s + (e - s) * (ds / (ds - de)), k)),
                (false, true) => {
                    out.push((s + (e - s) * (ds / (ds - de)), label));
                    out.push((e, next_label));
                }
                (false, false) => {}
            }
        }
        if out.len() < 3 {
            return None;
        }
        clipped = out;
    }
    let area: f64 =
        (0..clipped.len()).map(|i| clipped[i].0.perp_dot(clipped[(i + 1) % clipped.len()].0)).sum();
    if area <= 0.0 || clipped.iter().any(|&(_, label)| label == BOX) {
        return None;
    }
    let start_of = |label: usize| clipped.iter().find(|&&(_, l)| l == label).map(|&(p, _)| p);
    (0..m).map(|k| (0..m).find_map(|step| start_of((k + step) % m))).collect::<Option<Vec<DVec2>>>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::fixtures::{box_tile, unit_cube};
    use crate::job::Control;
    use crate::tiles::Neighbor;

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
    fn shrink_sides_offsets_the_cube_in_plane_only() {
        let cube = unit_cube();
        let hole = shrink_sides(&cube, 0.2).expect("small gap");
        assert_valid(&hole);
        assert!((hole.volume() - 0.64).abs() < 1e-12, "{}", hole.volume());
        let (lo, hi) = hole.bounds();
        assert!((lo - DVec3::new(0.1, 0.1, 0.0)).abs().max_element() < 1e-12, "{lo}");
        assert!((hi - DVec3::new(0.9, 0.9, 1.0)).abs().max_element() < 1e-12, "{hi}");
        assert_eq!(hole.triangles, cube.triangles);
        assert_eq!(shrink_sides(&cube, 0.0).expect("zero gap"), cube);
        assert!(matches!(shrink_sides(&cube, 1.0), Err(Error::Input(m)) if m.contains("too large")));
        for gap in [-0.1, f64::NAN, f64::INFINITY] {
            assert!(matches!(shrink_sides(&cube, gap), Err(Error::Input(_))), "gap {gap}");
        }
    }

    #[test]
    fn offset_polygon_collapses_vanishing_edges() {
        let polygon = [
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 0.95),
            DVec2::new(0.95, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        let inner = offset_polygon(&polygon, 0.1).expect("non-empty");
        let expected = [[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.9, 0.9], [0.1, 0.9]];
        for (p, e) in inner.iter().zip(expected) {
            assert!((*p - DVec2::from(e)).length() < 1e-12, "{inner:?}");
        }
        // A small offset keeps the cut corner: the exact miter points.
        let inner = offset_polygon(&polygon, 0.01).expect("non-empty");
        let miter = 0.01 * (2f64.sqrt() - 1.0);
        assert!((inner[2] - DVec2::new(0.99, 0.95 - miter)).length() < 1e-12, "{inner:?}");
        assert!(offset_polygon(&polygon, 0.6).is_none());
    }

    #[test]
    fn shrink_sides_of_a_hexagonal_prism_loft() {
        use crate::input::ControlCurve;
        use crate::input::Domain;
        use crate::loft::{build, LoftOptions};
        let h = 3f64.sqrt() / 2.0;
        let domain = Domain::new(2.0, 2.0 * h, 1.0).expect("valid domain");
        let sites = [DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0), DVec2::new(0.5, h), DVec2::new(1.5, h)];
        let curves: Vec<ControlCurve> = sites.iter().map(|&p| ControlCurve::line(p, p, 1.0)).collect();
        let assembly = build(domain, &curves, &LoftOptions::default(), Control::default()).expect("prisms");
        // A regular hexagon of inradius r has area 2 sqrt(3) r^2; the offset has inradius r - gap / 2.
        let (r, gap) = (0.5, 0.1);
        for tile in &assembly.tiles {
            let hole = shrink_sides(tile, gap).expect("small gap");
            assert_valid(&hole);
            let expected = 2.0 * 3f64.sqrt() * (r - 0.5 * gap).powi(2);
            assert!((hole.volume() - expected).abs() < 1e-9, "{} vs {expected}", hole.volume());
            let (lo, hi) = hole.bounds();
            assert_eq!((lo.z, hi.z), (0.0, 1.0));
        }
    }
}
