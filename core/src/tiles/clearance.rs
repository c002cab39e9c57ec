//! Printing clearance: a tile shrunk so that neighbours printed side by side end `gap` apart.
//!
//! Only the faces a tile shares with another tile move (inward, by `gap / 2` along their
//! normal); the caps and other free faces stay where they are, so a slab keeps its thickness.
//! Connectivity and neighbour tags are kept. Two methods:
//!
//! - **Convex slices** (every loft tile, convex blocks): the tile is sliced at the height of
//!   every vertex, each slice (a convex polygon) is replaced by its exact inward offset, each
//!   edge moved by `gap / 2 / |n_xy|` where `n` is the 3D normal of the face it lies on (so the
//!   face moves `gap / 2` along its own normal), and each vertex follows its edge. Edges that
//!   vanish collapse; nothing folds, whatever the triangulation of the sides. Then each vertex
//!   moves within its slice to `gap / 2` from the tile's interface by the 3D distance, which
//!   the slice offset misses near topology events and on twisted faces (`keep_half_gap`).
//!   A tile whose slices are not convex (two merged loft cells) is sliced too when its shared
//!   faces are walls (within 60 degrees of vertical): each slice traced through the mesh as
//!   one simple polygon and reduced to its corners, offset with mitred reflex corners
//!   (`offset_ring_by`); a result with a vertex short of the gap is refused, and the vertex
//!   offset is the fallback.
//! - **Vertex offset** (any other tile): each vertex moves to the least-squares meeting point of
//!   its moved incident planes (exact at edges and convex corners), and the vertices inside a
//!   smooth or flat region slide along it as the discrete harmonic extension of their region's
//!   boundary motion, so a face's triangles follow its moving edges instead of folding.

use std::collections::{BTreeMap, HashMap};

use glam::{DMat3, DVec2, DVec3};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geom;
use crate::tiles::congruence;
use crate::tiles::{Assembly, Neighbor, RigidMap, ShapeClass, ShapeClasses, Tile, CONGRUENCE_TOLERANCE};

/// Eigenvalues of a vertex's normal matrix, normalised to trace 1 by the fan's area, below
/// which a direction counts as unconstrained (pseudo-inverse): a fan whose normals spread by
/// less than about 3 degrees moves only along its mean normal, never sideways.
const PSEUDO_INVERSE_CUTOFF: f64 = 1e-3;

/// Largest vertex displacement, in gaps: bounds needle-sharp vertices (a cone apex of
/// half-angle below about 7 degrees would otherwise move by more than `4 * gap`).
const MAX_DISPLACEMENT_GAPS: f64 = 4.0;

/// A corner's least-squares point may fall short of a moved plane by this fraction of the
/// largest displacement before the feasible point replaces it.
const CORNER_SLACK: f64 = 1e-4;

/// The slice method corrects a vertex whose moved planes it misses by more than this fraction
/// of the gap (a face that meets the slice at that vertex only); smaller misses are the turn
/// of a twisted face along a slice edge, which correcting would only over-offset.
const SLICE_SLACK: f64 = 1e-4;

/// Sweeps of Dykstra's projections at a corner.
const DYKSTRA_SWEEPS: usize = 500;

/// Rounds of edge collapse after the slice method's correction.
const SLICE_COLLAPSE_ROUNDS: usize = 32;

/// Rounds of edge collapse the vertex offset tries before a gap counts as too large.
const COLLAPSE_ROUNDS: usize = 64;

/// The slice method accepts slivers turned over by less than this many gaps in height (where
/// a slice's edge vanishes: far below any print resolution).
const FOLD_GAPS: f64 = 0.01;

/// Conjugate-gradient iterations and relative residual of the harmonic extension.
const HARMONIC_ITERATIONS: usize = 4000;
const HARMONIC_TOLERANCE: f64 = 1e-10;

/// A slice point farther than this (relative to the tile's largest extent) inside its slice's
/// convex hull makes the slice non-convex. Curved faces meshed within a loft's tolerance
/// (1e-3 of the spacing by default) slice into polylines that bow inward by up to about that
/// much; such points keep their small distance to the moved edge. A real reflex corner (two
/// merged cells, a hole) is far deeper.
const CONVEX_SLACK: f64 = 2e-3;

/// The smallest horizontal part `|n_xy|` of a side face's normal the slice method divides by:
/// a face flatter than about 84 degrees from vertical would need a horizontal move of more
/// than ten times the gap.
const MIN_HORIZONTAL_NORMAL: f64 = 0.1;

/// A printing clearance must be finite and `>= 0` ([`Error::Input`] naming it otherwise).
pub fn check_gap(gap: f64) -> Result<()> {
    if gap.is_finite() && gap >= 0.0 {
        Ok(())
    } else {
        Err(Error::Input(format!("clearance {gap} must be a finite gap >= 0")))
    }
}

/// `assembly` with every tile [`shrink`]ed by `gap` (the CLI's `--clearance`, the front ends'
/// clearance option), one shrink per printed shape ([`shrink_classes`] of
/// [`Assembly::shape_classes`]), so congruent tiles stay congruent; errors name the tile.
pub fn shrink_assembly(assembly: &Assembly, gap: f64) -> Result<Assembly> {
    check_gap(gap)?;
    if gap == 0.0 {
        return Ok(assembly.clone());
    }
    let tolerance = CONGRUENCE_TOLERANCE * assembly.domain.size.length();
    let (tiles, _) =
        shrink_classes(&assembly.tiles, &assembly.shape_classes(), gap, tolerance, |i| format!("tile {i}"))?;
    Ok(Assembly { tiles, ..assembly.clone() })
}

/// `tiles` [`shrink`]ed by `gap`, congruent tiles alike by construction, and their printed
/// shapes: the classes of `shapes` (the tiles' congruence classes, found within `tolerance`)
/// split where the shrink must differ.
///
/// A shrink moves only the faces shared with another tile, so two congruent tiles print
/// alike only when the map between them takes shared faces onto shared faces and free faces
/// (the caps, a vault's outer faces) onto free ones: a corner block of the abeille-flat frame
/// is congruent to an inner one but touches fewer neighbours. Each class is split into
/// groups of such members, in member order (a member joins the first group whose first
/// member, its representative, maps onto it face for face; otherwise it starts a group).
/// Each representative is shrunk once about its centroid, as
/// [`crate::tiles::scene::Scene::plan_shrunk`] shrinks it, and placed onto every member of
/// its group by the map. Where the member is triangulated as the representative and the
/// shrink collapsed no edge, the copy keeps the member's own vertex order, triangles and
/// tags (as shrinking each tile on its own did); otherwise (other diagonals, collapsed
/// edges) it has the representative's triangles (reversed for a mirror image), each face
/// tagged with the neighbour of the member face it lies on (matched through the map's vertex
/// correspondence). The offset's thresholds see rounding, so shrinking each tile on its own
/// would split one shape into several (one mould each); this way a design keeps one printed
/// shape per group. The groups come back as [`ShapeClasses`] of the shrunk tiles, ordered
/// by prototype.
///
/// `gap == 0` returns the tiles and classes as they are. Errors: [`Error::Input`] as
/// [`shrink`], naming the representative by `name`; [`Error::Geometry`] when `shapes` does
/// not fit `tiles`.
pub fn shrink_classes(
    tiles: &[Tile],
    shapes: &ShapeClasses,
    gap: f64,
    tolerance: f64,
    name: impl Fn(usize) -> String + Sync,
) -> Result<(Vec<Tile>, ShapeClasses)> {
    check_gap(gap)?;
    let mut seen = vec![false; tiles.len()];
    for class in &shapes.classes {
        for &(m, _) in &class.members {
            match seen.get_mut(m) {
                Some(slot) if !*slot && class.prototype < tiles.len() => *slot = true,
                _ => {
                    return Err(Error::Geometry(format!(
                        "shape classes do not fit the {} tiles (tile {m} listed twice or missing)",
                        tiles.len()
                    )))
                }
            }
        }
    }
    if let Some(m) = seen.iter().position(|&s| !s) {
        return Err(Error::Geometry(format!("tile {m} belongs to no shape class")));
    }
    if gap == 0.0 {
        return Ok((tiles.to_vec(), shapes.clone()));
    }
    // Per class, its groups: (representative, the class map onto it, members with the map
    // from the representative and the tag relabelling).
    type Member = (usize, RigidMap, Option<Relabel>);
    let grouped: Vec<Vec<(usize, RigidMap, Vec<Member>)>> = shapes
        .classes
        .par_iter()
        .map(|class| {
            let mut groups: Vec<(usize, RigidMap, Vec<Member>)> = Vec::new();
            // The prototype's own symmetries, found when a member first needs them: its map
            // is one of several, and another may match its faces to a representative's.
            let mut symmetries: Option<Vec<RigidMap>> = None;
            for &(m, map) in &class.members {
                let joins = |groups: &Vec<(usize, RigidMap, Vec<Member>)>, map: &RigidMap| {
                    groups.iter().enumerate().find_map(|(g, (rep, rep_map, _))| {
                        let onto = compose(&inverse(rep_map), map);
                        let tags = if *rep == m {
                            None
                        } else {
                            Some(member_tags(&tiles[*rep], &tiles[m], &onto, tolerance)?)
                        };
                        Some((g, onto, tags))
                    })
                };
                let mut joined = joins(&groups, &map);
                if joined.is_none() && !groups.is_empty() {
                    let syms = symmetries
                        .get_or_insert_with(|| congruence::symmetries(&tiles[class.prototype], tolerance));
                    joined = syms.iter().skip(1).find_map(|s| joins(&groups, &compose(s, &map)));
                }
                let joined = joined.map(|(g, onto, tags)| (&mut groups[g].2, onto, tags));
                match joined {
                    Some((members, onto, tags)) => members.push((m, onto, tags)),
                    None => groups.push((m, map, vec![(m, RigidMap::IDENTITY, None)])),
                }
            }
            groups
        })
        .collect();
    let mut groups: Vec<(usize, Vec<Member>)> =
        grouped.into_iter().flatten().map(|(rep, _, members)| (rep, members)).collect();
    groups.sort_by_key(|(rep, _)| *rep);
    // Per group: the representative's centroid and its shrunk mesh about it.
    let shrunk: Vec<(DVec3, Tile)> = groups
        .par_iter()
        .map(|&(rep, _)| {
            let tile = &tiles[rep];
            let centre = tile.centroid();
            let local = shrink(&tile.translated(-centre), gap).map_err(|e| match e {
                Error::Input(reason) => Error::Input(format!("clearance of {}: {reason}", name(rep))),
                other => other,
            })?;
            Ok((centre, local))
        })
        .collect::<Vec<Result<(DVec3, Tile)>>>()
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
    let mut out: Vec<Option<Tile>> = vec![None; tiles.len()];
    let mut class_of = vec![0; tiles.len()];
    let mut classes = Vec::with_capacity(groups.len());
    for (k, ((rep, members), (centre, local))) in groups.iter().zip(&shrunk).enumerate() {
        let placed: Vec<(usize, Tile)> = members
            .par_iter()
            .map(|(m, map, relabel)| {
                let member = &tiles[*m];
                let rep_tile = &tiles[*rep];
                // Where the member is triangulated as the representative (every triangle
                // found on the partner vertices) and the shrink collapsed no edge, the copy
                // keeps the member's own indexing: its triangles and tags as they were, each
                // vertex the placed shrunk partner.
                if let Some(r) = relabel.as_ref().filter(|r| {
                    r.same_faces
                        && local.vertices.len() == rep_tile.vertices.len()
                        && local.triangles == rep_tile.triangles
                }) {
                    let mut vertices = member.vertices.clone();
                    for (v, &j) in local.vertices.iter().zip(&r.partners) {
                        vertices[j as usize] = map.apply(*v + *centre);
                    }
                    let tile = Tile {
                        vertices,
                        triangles: member.triangles.clone(),
                        neighbors: member.neighbors.clone(),
                    };
                    return (*m, tile);
                }
                let mut tile = local.clone();
                for v in &mut tile.vertices {
                    *v = map.apply(*v + *centre);
                }
                if map.is_mirror() {
                    for t in &mut tile.triangles {
                        t.swap(1, 2);
                    }
                }
                if let Some(r) = relabel {
                    for n in &mut tile.neighbors {
                        *n = r.tags.get(n).copied().unwrap_or(*n);
                    }
                }
                (*m, tile)
            })
            .collect();
        for (m, tile) in placed {
            out[m] = Some(tile);
            class_of[m] = k;
        }
        classes.push(ShapeClass {
            prototype: *rep,
            members: members.iter().map(|(m, map, _)| (*m, *map)).collect(),
        });
    }
    let tiles = out
        .into_iter()
        .enumerate()
        .map(|(m, t)| t.ok_or_else(|| Error::Geometry(format!("tile {m} belongs to no shape class"))))
        .collect::<Result<Vec<Tile>>>()?;
    Ok((tiles, ShapeClasses { class_of, classes }))
}

/// `b` after `a`.
fn compose(a: &RigidMap, b: &RigidMap) -> RigidMap {
    RigidMap { rotation: b.rotation * a.rotation, translation: b.rotation * a.translation + b.translation }
}

/// The inverse of a rigid map (its rotation is orthogonal).
fn inverse(a: &RigidMap) -> RigidMap {
    let rotation = a.rotation.transpose();
    RigidMap { rotation, translation: -(rotation * a.translation) }
}

/// How the neighbour tags of `rep`'s faces read on `member`, which `map` takes it onto, when
/// the two shrink alike: each triangle of `rep` finds the member triangle on its partner
/// vertices ([`congruence::vertex_partners`] within a few `tolerance`s) or, where the member
/// is triangulated differently, the one tag its three partner vertices share (a triangle whose
/// corners all lie where faces meet has none and is skipped). `None` unless
/// every tag of `rep` finds exactly one tag of the member, shared faces (another tile behind
/// them) onto shared faces and free ones (caps, outer faces) onto free ones.
/// How a representative's shrink reads on one member ([`member_tags`]).
struct Relabel {
    /// The member's tag for each of the representative's.
    tags: BTreeMap<Neighbor, Neighbor>,
    /// The member's vertex for each of the representative's.
    partners: Vec<u32>,
    /// Every triangle of the representative is one of the member's, and they have as many.
    same_faces: bool,
}

fn member_tags(rep: &Tile, member: &Tile, map: &RigidMap, tolerance: f64) -> Option<Relabel> {
    let (lo, hi) = member.bounds();
    let rounding = 256.0 * f64::EPSILON * lo.abs().max(hi.abs()).max_element();
    let partners = congruence::vertex_partners(rep, member, map, 4.0 * tolerance + rounding)?;
    let sorted = |mut t: [u32; 3]| {
        t.sort_unstable();
        t
    };
    let faces: HashMap<[u32; 3], Neighbor> =
        member.triangles.iter().zip(&member.neighbors).map(|(t, &n)| (sorted(*t), n)).collect();
    let mut vertex_tags: Vec<Vec<Neighbor>> = vec![Vec::new(); member.vertices.len()];
    for (t, &n) in member.triangles.iter().zip(&member.neighbors) {
        for &v in t {
            if let Some(tags) = vertex_tags.get_mut(v as usize) {
                if !tags.contains(&n) {
                    tags.push(n);
                }
            }
        }
    }
    let shared = |n: &Neighbor| matches!(n, Neighbor::Tile { .. });
    let mut tags: BTreeMap<Neighbor, Neighbor> = BTreeMap::new();
    let mut found = 0;
    for (t, &n) in rep.triangles.iter().zip(&rep.neighbors) {
        let image = t.map(|i| partners.get(i as usize).copied().unwrap_or(u32::MAX));
        let m = match faces.get(&sorted(image)) {
            Some(&m) => {
                found += 1;
                m
            }
            None => {
                let on_all = |tag: &&Neighbor| {
                    image[1..]
                        .iter()
                        .all(|&v| vertex_tags.get(v as usize).is_some_and(|tags| tags.contains(tag)))
                };
                let common: Vec<&Neighbor> =
                    vertex_tags.get(image[0] as usize)?.iter().filter(on_all).collect();
                match common.as_slice() {
                    [only] => **only,
                    // A triangle whose corners all lie where faces meet: no vote.
                    _ => continue,
                }
            }
        };
        if shared(&n) != shared(&m) || *tags.entry(n).or_insert(m) != m {
            return None;
        }
    }
    let same_faces = found == rep.triangles.len() && member.triangles.len() == rep.triangles.len();
    rep.neighbors.iter().all(|n| tags.contains_key(n)).then_some(Relabel { tags, partners, same_faces })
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
    if let Some(slices) = slices_of(tile) {
        if slices.iter().all(|s| s.convex) {
            return shrink_slices(tile, gap, &slices, true);
        }
        // Non-convex slices. For merged loft cells (grouped) the slices keep the caps in their
        // planes, where the vertex offset moves them by 15 % of the gap and folds at 7, 9 and
        // 10 %. GAT tiles slice too (no shared face is horizontal), but their cross-sections
        // change shape between levels in ways the slice offset does not follow (tw2d at 9 %:
        // a tile 0.032 from its neighbour; satin at 1 %: 11 % short): only tiles whose shared
        // faces are walls (lofts) take it, and a result with a vertex short of gap / 2 from
        // the interface is refused; the vertex offset takes over.
        let walls = tile.triangles.iter().zip(&tile.neighbors).all(|(t, neighbor)| {
            !matches!(neighbor, Neighbor::Tile { .. })
                || face_cross(tile, t).normalize_or_zero().truncate().length() >= WALL_HORIZONTAL_NORMAL
        });
        if !walls {
            return shrink_vertices(tile, gap);
        }
        let sliced = shrink_slices(tile, gap, &slices, false).ok().filter(|s| keeps_clear(tile, s, gap));
        if let Some(shrunk) = sliced {
            return Ok(shrunk);
        }
        return shrink_vertices(tile, gap).map_err(|vertex_error| {
            // Both fail: the slices' bound when they take some smaller gap.
            match shrink_slices(tile, gap, &slices, true) {
                Err(e) if e.to_string().contains("takes gaps up to") => e,
                _ => vertex_error,
            }
        });
    }
    shrink_vertices(tile, gap)
}

/// The smallest horizontal part `|n_xy|` of every shared face's normal for a tile with
/// non-convex slices to take the slice method: walls within 60 degrees of vertical. Loft
/// tiles have at least 0.73 (hermite), the GATs' bars 0.24 (pa3d's V skeletons 0.71: they
/// try the slices, and [`keeps_clear`] refuses them).
const WALL_HORIZONTAL_NORMAL: f64 = 0.5;

/// Part of `gap / 2` by which a vertex of a non-convex slice offset may fall short of it
/// before [`keeps_clear`] refuses the result.
const CLEAR_SLACK: f64 = 0.05;

/// Whether every vertex of `shrunk` on a face shared with another tile is at least
/// `(1 - CLEAR_SLACK) * gap / 2` from `tile`'s interface (its shared faces).
fn keeps_clear(tile: &Tile, shrunk: &Tile, gap: f64) -> bool {
    let half = 0.5 * gap;
    let interface = Interface::new(tile, gap);
    let mut on_shared = vec![false; shrunk.vertices.len()];
    for (t, neighbor) in shrunk.triangles.iter().zip(&shrunk.neighbors) {
        if matches!(neighbor, Neighbor::Tile { .. }) {
            t.iter().for_each(|&v| on_shared[v as usize] = true);
        }
    }
    shrunk
        .vertices
        .par_iter()
        .zip(&on_shared)
        .all(|(&p, &shared)| !shared || interface.nearest(p, gap).0 >= (1.0 - CLEAR_SLACK) * half)
}

/// The vertex-offset method of [`shrink`] (module doc), with edge collapse: where a feature
/// is narrower than the gap (a short edge between two corners) the exact offset merges
/// vertices, so the shortest edge of every triangle that would turn over is collapsed (when
/// the mesh stays a closed 2-manifold: the link condition) and the offset is solved again,
/// for up to [`COLLAPSE_ROUNDS`] rounds. Each vertex goes to the least-squares meeting point
/// of the moved planes of its incident original faces.
fn shrink_vertices(tile: &Tile, gap: f64) -> Result<Tile> {
    let n = tile.vertices.len();
    let offset = 0.5 * gap;
    // Per original triangle: unit normal, plane constant, area, how far it moves.
    let planes: Vec<(DVec3, f64, f64, f64)> = tile
        .triangles
        .iter()
        .zip(&tile.neighbors)
        .map(|(t, neighbor)| {
            let [a, b, c] = t.map(|i| tile.vertices[i as usize]);
            let cross = (b - a).cross(c - a);
            let normal = cross.normalize_or_zero();
            let moves = if matches!(neighbor, Neighbor::Tile { .. }) { offset } else { 0.0 };
            (normal, normal.dot(a), 0.5 * cross.length(), moves)
        })
        .collect();
    let mut triangles: Vec<[u32; 3]> = tile.triangles.clone();
    let mut origin: Vec<usize> = (0..triangles.len()).collect();
    let mut reference = tile.vertices.clone();
    let mut rank_of = vec![0usize; n];
    let fold = FOLD_GAPS * gap;
    let limit = MAX_DISPLACEMENT_GAPS * gap;
    for _round in 0..COLLAPSE_ROUNDS {
        let positions = offset_positions(n, &triangles, &origin, &planes, &reference, limit, &mut rank_of);
        let cross = |t: &[u32; 3]| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            (b - a).cross(c - a)
        };
        let flipped: Vec<usize> = (0..triangles.len())
            .filter(|&k| {
                let normal = planes[origin[k]].0;
                if normal == DVec3::ZERO {
                    return false;
                }
                let after = cross(&triangles[k]);
                if after.dot(normal) > 0.0 {
                    return false;
                }
                let [a, b, c] = triangles[k].map(|i| positions[i as usize]);
                let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
                after.length() > fold * longest || after.dot(normal) < -fold * longest
            })
            .collect();
        if flipped.is_empty() {
            return finish_shrunk(tile, gap, &triangles, &origin, &positions);
        }
        // Collapse the shortest edge of each turned triangle; the merged vertex starts from the
        // more constrained one (a corner over an edge point), or the midpoint.
        let (merged, moved) =
            collapse_edges(n, &mut triangles, &mut origin, &flipped, &reference, |a, b, reference| {
                match rank_of[a].cmp(&rank_of[b]) {
                    std::cmp::Ordering::Greater => reference[a],
                    std::cmp::Ordering::Less => reference[b],
                    std::cmp::Ordering::Equal => 0.5 * (reference[a] + reference[b]),
                }
            });
        if merged == 0 {
            break;
        }
        for (a, p) in moved {
            reference[a] = p;
        }
    }
    Err(Error::Input(format!(
        "gap {gap} too large for this tile: its faces fold where features are narrower than the gap \
         (the vertex offset of a tile without convex horizontal slices; try a smaller gap)"
    )))
}

/// Collapse the shortest edge (in `points`) of each triangle of `folded` whose collapse keeps
/// the mesh a closed 2-manifold (the link condition: the edge's ends share exactly the two
/// opposite vertices), at most one per neighbourhood per call: the second end merges into the
/// first, which moves to `place(first, second, points)`; the two triangles of the edge go.
/// Returns how many edges collapsed.
fn collapse_edges(
    n: usize,
    triangles: &mut Vec<[u32; 3]>,
    origin: &mut Vec<usize>,
    folded: &[usize],
    points: &[DVec3],
    place: impl Fn(usize, usize, &[DVec3]) -> DVec3,
) -> (usize, Vec<(usize, DVec3)>) {
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in triangles.iter() {
        for k in 0..3 {
            around[t[k] as usize].push(t[(k + 1) % 3]);
            around[t[k] as usize].push(t[(k + 2) % 3]);
        }
    }
    for list in &mut around {
        list.sort_unstable();
        list.dedup();
    }
    let mut touched = vec![false; n];
    let mut merge: Vec<(u32, u32)> = Vec::new();
    for &k in folded {
        let t = triangles[k];
        let (a, b) = (0..3)
            .map(|e| (t[e], t[(e + 1) % 3]))
            .min_by(|p, q| {
                let lp = points[p.0 as usize].distance(points[p.1 as usize]);
                let lq = points[q.0 as usize].distance(points[q.1 as usize]);
                lp.total_cmp(&lq)
            })
            .expect("three edges");
        if touched[a as usize] || touched[b as usize] {
            continue;
        }
        let common =
            around[a as usize].iter().filter(|v| around[b as usize].binary_search(v).is_ok()).count();
        if common != 2 || triangles.len() <= 4 {
            continue;
        }
        for v in around[a as usize].iter().chain(&around[b as usize]) {
            touched[*v as usize] = true;
        }
        touched[a as usize] = true;
        touched[b as usize] = true;
        merge.push((a, b));
    }
    let mut into: Vec<u32> = (0..n as u32).collect();
    let mut moved = Vec::with_capacity(merge.len());
    for &(a, b) in &merge {
        moved.push((a as usize, place(a as usize, b as usize, points)));
        into[b as usize] = a;
    }
    let mut kept = Vec::with_capacity(triangles.len());
    let mut kept_origin = Vec::with_capacity(triangles.len());
    for (t, &o) in triangles.iter().zip(origin.iter()) {
        let t = t.map(|i| into[i as usize]);
        if t[0] != t[1] && t[1] != t[2] && t[2] != t[0] {
            kept.push(t);
            kept_origin.push(o);
        }
    }
    *triangles = kept;
    *origin = kept_origin;
    (merge.len(), moved)
}

/// The offset positions of [`shrink_vertices`] for the current `triangles` (each with the
/// original face it came from): per vertex the least-squares meeting point of its faces'
/// moved planes (`rank_of` gets the rank used), and inside a flat or smooth region (rank 1)
/// a slide along it that follows the region's edges (the tangential part of the harmonic
/// extension of the constrained vertices' motion).
fn offset_positions(
    n: usize,
    triangles: &[[u32; 3]],
    origin: &[usize],
    planes: &[(DVec3, f64, f64, f64)],
    reference: &[DVec3],
    limit: f64,
    rank_of: &mut [usize],
) -> Vec<DVec3> {
    let mut normal_matrix = vec![DMat3::ZERO; n];
    let mut normal_sum = vec![DVec3::ZERO; n];
    let mut plane_sum = vec![DVec3::ZERO; n];
    let mut weight = vec![0.0; n];
    for (t, &o) in triangles.iter().zip(origin) {
        let (normal, constant, area, moves) = planes[o];
        if area == 0.0 || normal == DVec3::ZERO {
            continue;
        }
        let outer = DMat3::from_cols(normal * normal.x, normal * normal.y, normal * normal.z);
        for &i in t {
            let i = i as usize;
            // The moved plane n . x = c - o, relative to the vertex's reference point.
            let residual = constant - moves - normal.dot(reference[i]);
            normal_matrix[i] += outer * area;
            normal_sum[i] += normal * area;
            plane_sum[i] += normal * (area * residual);
            weight[i] += area;
        }
    }
    let mut motion = vec![DVec3::ZERO; n];
    let mut constrained = vec![false; n];
    let mut planes_at: Vec<Vec<(DVec3, f64)>> = vec![Vec::new(); n];
    for (t, &o) in triangles.iter().zip(origin) {
        let (normal, constant, area, moves) = planes[o];
        if area > 0.0 && normal != DVec3::ZERO {
            for &i in t {
                planes_at[i as usize].push((normal, constant - moves));
            }
        }
    }
    for i in 0..n {
        let (mut delta, rank) = displacement(normal_matrix[i], -plane_sum[i], weight[i]);
        // Where more planes meet than a point can satisfy (a corner of four or more faces,
        // where several tiles meet), the least-squares point leaves some plane short of its
        // offset and its neighbour too close: then the nearest point that satisfies every
        // moved plane (Dykstra's alternating projections), which moves the corner a little
        // farther instead.
        if rank >= 2 {
            let at = reference[i] + delta;
            let slack = CORNER_SLACK * limit;
            if planes_at[i].iter().any(|&(n, level)| n.dot(at) > level + slack) {
                delta = nearest_feasible(reference[i], &planes_at[i]) - reference[i];
            }
        }
        motion[i] = delta.clamp_length_max(limit);
        rank_of[i] = rank;
        constrained[i] = rank >= 2;
    }
    let extension = harmonic_extension(n, triangles, &constrained, &motion);
    for i in (0..n).filter(|&i| !constrained[i] && weight[i] > 0.0) {
        let normal = normal_sum[i].normalize_or_zero();
        let along = extension[i] - normal * normal.dot(extension[i]);
        motion[i] = (motion[i] + along).clamp_length_max(limit);
    }
    (0..n).map(|i| reference[i] + motion[i]).collect()
}

/// The point nearest `start` in the intersection of the half-spaces `n . x <= level`
/// (Dykstra's alternating projections; a few hundred sweeps settle a corner of a dozen
/// planes to far below any print resolution).
fn nearest_feasible(start: DVec3, planes: &[(DVec3, f64)]) -> DVec3 {
    let mut x = start;
    let mut corrections = vec![DVec3::ZERO; planes.len()];
    for _ in 0..DYKSTRA_SWEEPS {
        let mut moved = 0.0_f64;
        for (k, &(n, level)) in planes.iter().enumerate() {
            let y = x + corrections[k];
            let over = n.dot(y) - level;
            let projected = if over > 0.0 { y - n * over } else { y };
            corrections[k] = y - projected;
            moved = moved.max(projected.distance(x));
            x = projected;
        }
        if moved < 1e-15 {
            break;
        }
    }
    x
}

/// The shrunk tile of [`shrink_vertices`]: the used vertices, renumbered in order.
fn finish_shrunk(
    tile: &Tile,
    gap: f64,
    triangles: &[[u32; 3]],
    origin: &[usize],
    positions: &[DVec3],
) -> Result<Tile> {
    let mut index = vec![u32::MAX; positions.len()];
    let mut vertices = Vec::new();
    for t in triangles {
        for &i in t {
            if index[i as usize] == u32::MAX {
                index[i as usize] = vertices.len() as u32;
                vertices.push(positions[i as usize]);
            }
        }
    }
    // Keep the original vertex order when nothing collapsed (the common case).
    let (vertices, triangles) = if triangles.len() == tile.triangles.len() {
        (positions.to_vec(), triangles.to_vec())
    } else {
        (vertices, triangles.iter().map(|t| t.map(|i| index[i as usize])).collect())
    };
    let neighbors = origin.iter().map(|&o| tile.neighbors[o]).collect();
    let shrunk = Tile { vertices, triangles, neighbors };
    let volume = shrunk.volume();
    if volume.is_nan() || volume <= 0.0 {
        return Err(Error::Input(format!("gap {gap} too large for this tile: nothing is left")));
    }
    Ok(shrunk)
}

/// Per vertex, the discrete harmonic extension (uniform weights over mesh edges) of `values`
/// at the `fixed` vertices to the others, by conjugate gradients; zero on a connected part
/// without a fixed vertex.
fn harmonic_extension(n: usize, triangles: &[[u32; 3]], fixed: &[bool], values: &[DVec3]) -> Vec<DVec3> {
    let edges = edges_of(triangles);
    let mut adjacency: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(a, b) in &edges {
        adjacency[a as usize].push(b as usize);
        adjacency[b as usize].push(a as usize);
    }
    let free: Vec<usize> = (0..n).filter(|&i| !fixed[i] && !adjacency[i].is_empty()).collect();
    let mut out: Vec<DVec3> = (0..n).map(|i| if fixed[i] { values[i] } else { DVec3::ZERO }).collect();
    if free.is_empty() {
        return out;
    }
    let mut slot = vec![usize::MAX; n];
    for (k, &i) in free.iter().enumerate() {
        slot[i] = k;
    }
    // L x = b on the free vertices: (L x)_i = deg_i x_i - sum of free neighbours' x.
    let apply = |x: &[DVec3]| -> Vec<DVec3> {
        free.iter()
            .map(|&i| {
                let mut v = x[slot[i]] * adjacency[i].len() as f64;
                for &j in &adjacency[i] {
                    if slot[j] != usize::MAX {
                        v -= x[slot[j]];
                    }
                }
                v
            })
            .collect()
    };
    let b: Vec<DVec3> =
        free.iter().map(|&i| adjacency[i].iter().filter(|&&j| fixed[j]).map(|&j| values[j]).sum()).collect();
    let dot = |u: &[DVec3], v: &[DVec3]| -> f64 { u.iter().zip(v).map(|(a, b)| a.dot(*b)).sum() };
    let norm_b = dot(&b, &b).sqrt();
    if norm_b == 0.0 {
        return out;
    }
    let mut x = vec![DVec3::ZERO; free.len()];
    let mut r = b.clone();
    let mut p = r.clone();
    let mut rr = dot(&r, &r);
    for _ in 0..HARMONIC_ITERATIONS {
        if rr.sqrt() <= HARMONIC_TOLERANCE * norm_b {
            break;
        }
        let ap = apply(&p);
        let alpha = rr / dot(&p, &ap);
        for k in 0..x.len() {
            x[k] += p[k] * alpha;
            r[k] -= ap[k] * alpha;
        }
        let next = dot(&r, &r);
        let beta = next / rr;
        rr = next;
        for k in 0..p.len() {
            p[k] = r[k] + p[k] * beta;
        }
    }
    for (k, &i) in free.iter().enumerate() {
        out[i] = x[k];
    }
    out
}

/// One horizontal slice of a tile, at the height of some of its vertices.
struct Slice {
    z: f64,
    /// The tile's vertices at this height.
    vertices: Vec<u32>,
    /// The slice's polygon, counter-clockwise: its convex hull when `convex`, otherwise its
    /// boundary reduced to its corners ([`slice_polygon`]).
    hull: Vec<DVec2>,
    convex: bool,
}

impl Slice {
    /// The polygon offset inward with edge `k` moved by `offsets[k]`, one point per corner;
    /// `None` when nothing is left (or, for a non-convex slice, the offset is no simple polygon).
    fn offset(&self, offsets: &[f64]) -> Option<Vec<DVec2>> {
        if self.convex {
            offset_polygon_by(&self.hull, offsets)
        } else {
            offset_ring_by(&self.hull, offsets)
        }
    }
}

/// The unique edges of `triangles`.
fn edges_of(triangles: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let mut edges: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges
}

/// The slices of `tile` at the heights of its vertices, when the slice method applies: no face
/// shared with another tile horizontal (a slice cannot move it), and every slice either convex
/// (each of its points on its convex hull, within [`CONVEX_SLACK`]) or one simple polygon
/// traced from the mesh ([`slice_polygon`]: two merged cells, a notched tile). `None`
/// otherwise.
fn slices_of(tile: &Tile) -> Option<Vec<Slice>> {
    for (t, neighbor) in tile.triangles.iter().zip(&tile.neighbors) {
        let normal = face_cross(tile, t).normalize_or_zero();
        if matches!(neighbor, Neighbor::Tile { .. }) && normal.truncate().length() < MIN_HORIZONTAL_NORMAL {
            return None;
        }
    }
    let (lo, hi) = tile.bounds();
    let slack = CONVEX_SLACK * (hi - lo).max_element();
    let mut slices = Vec::new();
    for (z, level, points) in levels(tile) {
        let hull = convex_hull(points.clone());
        if hull.len() < 3 {
            return None;
        }
        let m = hull.len();
        let off_hull = |p: DVec2| {
            (0..m).map(|k| segment_distance(p, hull[k], hull[(k + 1) % m])).fold(f64::INFINITY, f64::min)
        };
        if points.iter().any(|&p| off_hull(p) > slack) {
            let polygon = slice_polygon(tile, z, &hull, slack)?;
            slices.push(Slice { z, vertices: level, hull: polygon, convex: false });
        } else {
            slices.push(Slice { z, vertices: level, hull, convex: true });
        }
    }
    Some(slices)
}

/// A node of a slice's contour: a vertex at the slice's height, or the crossing of an edge.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Node {
    Vertex(u32),
    Edge(u32, u32),
}

/// The boundary of `tile`'s cross-section at the height `z` of some of its vertices, traced
/// through the triangles that meet the plane, counter-clockwise and reduced to its corners: per
/// edge of the convex `hull` (consecutive hull points in the boundary's order) the stretch of
/// boundary between its ends, by Douglas-Peucker within `slack`, so a stretch that keeps to the
/// hull edge is that edge and a pocket (a reflex corner) keeps its corners. `None` when the
/// cross-section is not one simple polygon through every hull point.
fn slice_polygon(tile: &Tile, z: f64, hull: &[DVec2], slack: f64) -> Option<Vec<DVec2>> {
    let side = |v: u32| {
        let h = tile.vertices[v as usize].z;
        (h > z) as i8 - (h < z) as i8
    };
    let edge = |a: u32, b: u32| Node::Edge(a.min(b), a.max(b));
    let mut segments: Vec<(Node, Node)> = Vec::new();
    // Edges in the plane, with the sides (-1, 1; 0 for a triangle in the plane) of their triangles.
    let mut flat: BTreeMap<(u32, u32), Vec<i8>> = BTreeMap::new();
    for t in &tile.triangles {
        let s = t.map(side);
        let zeros = s.iter().filter(|&&x| x == 0).count();
        match zeros {
            0 if s.iter().any(|&x| x > 0) && s.iter().any(|&x| x < 0) => {
                let crossed: Vec<Node> =
                    (0..3).filter(|&k| s[k] != s[(k + 1) % 3]).map(|k| edge(t[k], t[(k + 1) % 3])).collect();
                segments.push((crossed[0], crossed[1]));
            }
            1 => {
                let k = (0..3).find(|&k| s[k] == 0)?;
                let (a, b) = (t[(k + 1) % 3], t[(k + 2) % 3]);
                if s[(k + 1) % 3] != s[(k + 2) % 3] {
                    segments.push((Node::Vertex(t[k]), edge(a, b)));
                }
            }
            2 => {
                let k = (0..3).find(|&k| s[k] != 0)?;
                let (a, b) = (t[(k + 1) % 3], t[(k + 2) % 3]);
                flat.entry((a.min(b), a.max(b))).or_default().push(s[k]);
            }
            3 => {
                for k in 0..3 {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    flat.entry((a.min(b), a.max(b))).or_default().push(0);
                }
            }
            _ => {}
        }
    }
    for ((a, b), sides) in flat {
        // On the boundary where the surface passes through the plane along the edge, or leaves
        // a face lying in it; not where it only touches the plane.
        let (below, above) = (sides.contains(&-1), sides.contains(&1));
        if (below && above) || ((below || above) && sides.contains(&0)) {
            segments.push((Node::Vertex(a), Node::Vertex(b)));
        }
    }
    segments.retain(|(a, b)| a != b);
    segments.sort_unstable();
    segments.dedup();
    let mut around: BTreeMap<Node, Vec<Node>> = BTreeMap::new();
    for &(a, b) in &segments {
        around.entry(a).or_default().push(b);
        around.entry(b).or_default().push(a);
    }
    if around.values().any(|next| next.len() != 2) {
        return None;
    }
    let position = |node: Node| -> DVec2 {
        match node {
            Node::Vertex(v) => tile.vertices[v as usize].truncate(),
            Node::Edge(a, b) => {
                // As `levels` computes it, so the hull's points are found among these.
                let (pa, pb) = (tile.vertices[a as usize], tile.vertices[b as usize]);
                let (lo, hi) = if pa.z < pb.z { (pa, pb) } else { (pb, pa) };
                lo.truncate().lerp(hi.truncate(), (z - lo.z) / (hi.z - lo.z))
            }
        }
    };
    // One cycle through every node.
    let (&start, _) = around.iter().next()?;
    let mut ring = vec![start];
    let (mut previous, mut current) = (start, around[&start][0]);
    while current != start {
        if ring.len() > around.len() {
            return None;
        }
        ring.push(current);
        let next = &around[&current];
        let following = if next[0] == previous { next[1] } else { next[0] };
        (previous, current) = (current, following);
    }
    if ring.len() != around.len() {
        return None;
    }
    let mut points: Vec<DVec2> = ring.into_iter().map(position).collect();
    points.dedup();
    if points.first() == points.last() {
        points.pop();
    }
    let m = points.len();
    let area: f64 = (0..m).map(|k| points[k].perp_dot(points[(k + 1) % m])).sum();
    if area < 0.0 {
        points.reverse();
    }
    // The hull's corners in the boundary's order, each once.
    let mut at: Vec<usize> = Vec::with_capacity(hull.len());
    for corner in hull {
        let found: Vec<usize> = (0..m).filter(|&k| points[k] == *corner).collect();
        if found.len() != 1 {
            return None;
        }
        at.push(found[0]);
    }
    let lowest = *at.iter().min()?;
    let first = at.iter().position(|&k| k == lowest)?;
    at.rotate_left(first);
    if at.windows(2).any(|w| w[0] >= w[1]) {
        return None;
    }
    let mut corners = Vec::new();
    for (j, &from) in at.iter().enumerate() {
        let to = if j + 1 < at.len() { at[j + 1] } else { at[0] + m };
        let stretch: Vec<DVec2> = (from..=to).map(|k| points[k % m]).collect();
        corners.push(stretch[0]);
        douglas_peucker(&stretch, slack, &mut corners);
    }
    (corners.len() >= 3).then_some(corners)
}

/// The inner corners of the polyline `points` (its ends excluded) that Douglas-Peucker keeps
/// within `slack`, in order, appended to `out`.
fn douglas_peucker(points: &[DVec2], slack: f64, out: &mut Vec<DVec2>) {
    if points.len() < 3 {
        return;
    }
    let (a, b) = (points[0], points[points.len() - 1]);
    let (k, far) = (1..points.len() - 1)
        .map(|k| (k, segment_distance(points[k], a, b)))
        .fold((0, f64::NEG_INFINITY), |best, x| if x.1 > best.1 { x } else { best });
    if far <= slack {
        return;
    }
    douglas_peucker(&points[..=k], slack, out);
    out.push(points[k]);
    douglas_peucker(&points[k..], slack, out);
}

/// `tile` cut at the height of every vertex, from the bottom up: the height, the vertices at
/// it, and the cut's points (those vertices and the crossings of the edges that span it).
fn levels(tile: &Tile) -> Vec<(f64, Vec<u32>, Vec<DVec2>)> {
    let edges = edges_of(&tile.triangles);
    let mut by_height: Vec<u32> = (0..tile.vertices.len() as u32).collect();
    by_height.sort_by(|&a, &b| tile.vertices[a as usize].z.total_cmp(&tile.vertices[b as usize].z));
    by_height
        .chunk_by(|&a, &b| tile.vertices[a as usize].z == tile.vertices[b as usize].z)
        .map(|level| {
            let z = tile.vertices[level[0] as usize].z;
            let mut points: Vec<DVec2> =
                level.iter().map(|&v| tile.vertices[v as usize].truncate()).collect();
            for &(a, b) in &edges {
                let (pa, pb) = (tile.vertices[a as usize], tile.vertices[b as usize]);
                let (lo, hi) = if pa.z < pb.z { (pa, pb) } else { (pb, pa) };
                if lo.z < z && z < hi.z {
                    points.push(lo.truncate().lerp(hi.truncate(), (z - lo.z) / (hi.z - lo.z)));
                }
            }
            (z, level.to_vec(), points)
        })
        .collect()
}

/// Distance from `p` to the segment `a b`.
fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let t =
        if d.length_squared() > 0.0 { ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + d * t)
}

/// Distance from `p` to the triangle `a b c`.
fn triangle_distance(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    p.distance(closest_on_triangle(p, a, b, c))
}

/// The point of the triangle `a b c` nearest to `p` (Ericson, Real-Time Collision Detection
/// 5.1.5).
fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// The slice method of [`shrink`] (module doc).
fn shrink_slices(tile: &Tile, gap: f64, slices: &[Slice], explain: bool) -> Result<Tile> {
    // The side triangles (not horizontal): normal, height range, whether they are shared.
    let sides: Vec<(usize, DVec3, f64, f64, bool)> = tile
        .triangles
        .iter()
        .zip(&tile.neighbors)
        .enumerate()
        .filter_map(|(k, (t, neighbor))| {
            let normal = face_cross(tile, t).normalize_or_zero();
            if normal.truncate().length() < MIN_HORIZONTAL_NORMAL {
                return None;
            }
            let zs = t.map(|i| tile.vertices[i as usize].z);
            let (lo, hi) = (zs[0].min(zs[1]).min(zs[2]), zs[0].max(zs[1]).max(zs[2]));
            Some((k, normal, lo, hi, matches!(neighbor, Neighbor::Tile { .. })))
        })
        .collect();
    let (lo, hi) = tile.bounds();
    let near = 1e-9 * (hi - lo).max_element();
    // Per slice, per hull edge: the horizontal move (per unit gap) of the face it lies on.
    let rates: Vec<Vec<f64>> = slices
        .iter()
        .map(|slice| {
            let m = slice.hull.len();
            (0..m)
                .map(|k| {
                    let mid = (0.5 * (slice.hull[k] + slice.hull[(k + 1) % m])).extend(slice.z);
                    let found: Vec<(f64, DVec3, bool)> = sides
                        .iter()
                        .filter(|s| s.2 - near <= slice.z && slice.z <= s.3 + near)
                        .map(|&(t, normal, _, _, shared)| {
                            let [a, b, c] = tile.triangles[t].map(|i| tile.vertices[i as usize]);
                            (triangle_distance(mid, a, b, c), normal, shared)
                        })
                        .collect();
                    let closest = found.iter().map(|f| f.0).fold(f64::INFINITY, f64::min);
                    let on: Vec<&(f64, DVec3, bool)> =
                        found.iter().filter(|f| f.0 <= closest + near).collect();
                    if !on.iter().any(|f| f.2) {
                        return 0.0;
                    }
                    let normal: DVec3 = on.iter().map(|f| f.1).sum::<DVec3>().normalize_or_zero();
                    0.5 / normal.truncate().length().max(MIN_HORIZONTAL_NORMAL)
                })
                .collect()
        })
        .collect();
    let offsets = |slice: usize, g: f64| -> Vec<f64> { rates[slice].iter().map(|r| r * g).collect() };
    // Per vertex, the moved planes of its faces (shared faces by gap / 2, others not at all),
    // for the correction below.
    let offset = 0.5 * gap;
    let mut planes_at: Vec<Vec<(DVec3, f64)>> = vec![Vec::new(); tile.vertices.len()];
    for (t, neighbor) in tile.triangles.iter().zip(&tile.neighbors) {
        let [a, b, c] = t.map(|i| tile.vertices[i as usize]);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        if normal == DVec3::ZERO {
            continue;
        }
        let moves = if matches!(neighbor, Neighbor::Tile { .. }) { offset } else { 0.0 };
        for &v in t {
            planes_at[v as usize].push((normal, normal.dot(a) - moves));
        }
    }
    let attempt = |correct: bool| -> Result<Tile> {
        let mut vertices = tile.vertices.clone();
        for (k, slice) in slices.iter().enumerate() {
            let Some(inner) = slice.offset(&offsets(k, gap)) else {
                if !explain {
                    return Err(Error::Input(format!("gap {gap} too large for this tile's cross-sections")));
                }
                // The largest gap every slice takes (bisection: a slice's offset only shrinks).
                let fits = |g: f64| (0..slices.len()).all(|j| slices[j].offset(&offsets(j, g)).is_some());
                let (mut ok, mut bad) = (0.0, gap);
                for _ in 0..40 {
                    let mid = 0.5 * (ok + bad);
                    if fits(mid) {
                        ok = mid;
                    } else {
                        bad = mid;
                    }
                }
                // The representative is shrunk about its centroid: say the height in the tile.
                let height = slice.z - lo.z;
                if ok <= 0.0 {
                    return Err(Error::Input(format!(
                        "gap {gap} too large for this tile: its cross-section at {height:.4} above its bottom \
                         has no inward offset"
                    )));
                }
                return Err(Error::Input(format!(
                    "gap {gap} too large for this tile: its cross-section at {height:.4} above its bottom \
                     vanishes (it takes gaps up to {ok:.4})"
                )));
            };
            for &v in &slice.vertices {
                let p = tile.vertices[v as usize].truncate();
                vertices[v as usize] = follow_edge(p, &slice.hull, &inner).extend(slice.z);
            }
        }
        if correct {
            // A face that meets a slice at a vertex only (where it starts or ends: a topology
            // event) is no slice edge, so the slice offset does not move the vertex off it by
            // gap / 2: such a vertex moves, within its slice, to the nearest point that
            // keeps every one of its faces' moved planes.
            let slack = SLICE_SLACK * gap;
            for (v, planes) in planes_at.iter().enumerate() {
                let at = vertices[v];
                if planes.iter().any(|&(n, level)| n.dot(at) > level + slack) {
                    let flat: Vec<(DVec3, f64)> = planes
                        .iter()
                        .filter(|(n, _)| n.truncate().length() >= MIN_HORIZONTAL_NORMAL)
                        .map(|&(n, level)| {
                            // n_xy . x_xy <= level - n_z z, as a unit normal.
                            let h = n.truncate().length();
                            (n.truncate().extend(0.0) / h, (level - n.z * at.z) / h)
                        })
                        .collect();
                    let moved = nearest_feasible(at, &flat);
                    vertices[v] = DVec3::new(moved.x, moved.y, at.z);
                }
            }
        }
        // Where an edge of a slice vanishes its ends meet, and the strip triangles around the
        // meeting point collapse to slivers that may turn over by a hair: a fold lower than
        // FOLD_GAPS x gap is accepted. A corrected vertex can tuck a small triangle beside it
        // under its neighbour: those collapse (their shortest edge, to its midpoint).
        let fold = FOLD_GAPS * gap;
        let mut triangles = tile.triangles.clone();
        let mut origin: Vec<usize> = (0..triangles.len()).collect();
        let folded = |triangles: &[[u32; 3]], origin: &[usize], vertices: &[DVec3]| -> Vec<usize> {
            (0..triangles.len())
                .filter(|&k| {
                    let t = &triangles[k];
                    let [a, b, c] = t.map(|i| vertices[i as usize]);
                    let after = (b - a).cross(c - a);
                    if face_cross(tile, &tile.triangles[origin[k]]).dot(after) >= 0.0 {
                        return false;
                    }
                    let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
                    after.length() > fold * longest
                })
                .collect()
        };
        let mut turned = folded(&triangles, &origin, &vertices);
        for _ in 0..if correct { SLICE_COLLAPSE_ROUNDS } else { 0 } {
            if turned.is_empty() {
                break;
            }
            let n = vertices.len();
            // The merged vertex: the nearest point to the edge's midpoint that keeps both ends'
            // moved planes.
            let (merged, moved) =
                collapse_edges(n, &mut triangles, &mut origin, &turned, &vertices, |a, b, p| {
                    let both: Vec<(DVec3, f64)> = planes_at[a].iter().chain(&planes_at[b]).copied().collect();
                    nearest_feasible(0.5 * (p[a] + p[b]), &both)
                });
            if merged == 0 {
                break;
            }
            for (a, p) in moved {
                vertices[a] = p;
            }
            turned = folded(&triangles, &origin, &vertices);
        }
        if !turned.is_empty() {
            return Err(Error::Input(format!("gap {gap} too large for this tile (a side face turns over)")));
        }
        finish_shrunk(tile, gap, &triangles, &origin, &vertices)
    };
    // The correction makes the gap hold at topology events; where it would fold a strip, the
    // plain slice offset.
    let shrunk = attempt(true).or_else(|_| attempt(false))?;
    Ok(keep_half_gap(tile, shrunk, gap))
}

/// Newton steps per vertex of [`keep_half_gap`]'s projection.
const PROJECT_ROUNDS: usize = 8;
/// Rounds of [`keep_half_gap`]'s push of the triangles still short of the gap.
const PUSH_ROUNDS: usize = 4;
/// Part of `gap / 2` that [`keep_half_gap`] leaves as it is.
const HALF_GAP_SLACK: f64 = 1e-4;
/// `1 - cos` of the smallest angle between two faces around a vertex that makes it a mitre
/// point for [`keep_half_gap`] (about 2.6 degrees; the triangles of one twisted face turn
/// less).
const MITRE_TURN: f64 = 1e-3;

/// The shared triangles of a tile in a uniform grid of cells (each triangle in every cell its
/// bounding box meets), for the nearest point of the interface to a point.
struct Interface {
    triangles: Vec<[DVec3; 3]>,
    origin: DVec3,
    cell: f64,
    dims: [usize; 3],
    /// Per cell, `members[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    members: Vec<u32>,
}

impl Interface {
    fn new(tile: &Tile, reach: f64) -> Interface {
        let triangles: Vec<[DVec3; 3]> = tile
            .triangles
            .iter()
            .zip(&tile.neighbors)
            .filter(|(_, n)| matches!(n, Neighbor::Tile { .. }))
            .map(|(t, _)| t.map(|i| tile.vertices[i as usize]))
            .collect();
        let (lo, hi) = tile.bounds();
        let (origin, extent) = (lo - DVec3::splat(reach), hi - lo + DVec3::splat(2.0 * reach));
        // About as many cells as triangles, none smaller than the reach.
        let cell = (extent.x * extent.y * extent.z / triangles.len().max(1) as f64).cbrt().max(reach);
        let dims = (extent / cell).ceil().max(DVec3::ONE).to_array().map(|d| (d as usize).min(256));
        let cell_of = |p: DVec3| -> [usize; 3] {
            let c = (p - origin) / cell;
            [0, 1, 2].map(|k| (c[k].max(0.0) as usize).min(dims[k] - 1))
        };
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (k, t) in triangles.iter().enumerate() {
            let (a, b) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
            let (ca, cb) = (cell_of(a), cell_of(b));
            for z in ca[2]..=cb[2] {
                for y in ca[1]..=cb[1] {
                    for x in ca[0]..=cb[0] {
                        pairs.push((((z * dims[1] + y) * dims[0] + x) as u32, k as u32));
                    }
                }
            }
        }
        pairs.sort_unstable();
        let cells = dims[0] * dims[1] * dims[2];
        let mut start = vec![0u32; cells + 1];
        for &(c, _) in &pairs {
            start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let members = pairs.into_iter().map(|(_, k)| k).collect();
        Interface { triangles, origin, cell, dims, start, members }
    }

    /// The distance from `p` to the interface and the nearest point, when it is within
    /// `reach`; `(f64::INFINITY, p)` otherwise.
    fn nearest(&self, p: DVec3, reach: f64) -> (f64, DVec3) {
        let span = |k: usize, v: f64| -> (usize, usize) {
            let lo = ((v - reach - self.origin[k]) / self.cell).floor().max(0.0) as usize;
            let hi = ((v + reach - self.origin[k]) / self.cell).floor().max(0.0) as usize;
            (lo.min(self.dims[k] - 1), hi.min(self.dims[k] - 1))
        };
        let ((x0, x1), (y0, y1), (z0, z1)) = (span(0, p.x), span(1, p.y), span(2, p.z));
        let mut best = (f64::INFINITY, p);
        for z in z0..=z1 {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = (z * self.dims[1] + y) * self.dims[0] + x;
                    for &k in &self.members[self.start[c] as usize..self.start[c + 1] as usize] {
                        let [a, b, t] = self.triangles[k as usize];
                        let q = closest_on_triangle(p, a, b, t);
                        let d = p.distance(q);
                        // Ties go to the first found, in a fixed order of cells.
                        if d < best.0 {
                            best = (d, q);
                        }
                    }
                }
            }
        }
        if best.0 > reach {
            (f64::INFINITY, p)
        } else {
            best
        }
    }
}

/// The slice offset moves each face by `gap / 2` within its slice, but near a topology event
/// (where a face starts or ends at a point, or a short edge vanishes) the nearest point of the
/// interface to a slice's vertex lies at another height, so the vertex ends up to 12 % of the
/// gap closer to it (the correction by the moved planes would fold there), and on twisted
/// faces split into triangles it ends up farther (1.3 % of the gap on pent-quad-pent at 10 %).
/// The shrunk surface of a tile is the set of points `gap / 2` from its interface (the faces
/// it shares with other tiles; the neighbour's is as far on the other side, so the two end
/// `gap` apart), so here:
///
/// 1. each vertex of `shrunk` moves within its slice, along the direction the slice offset
///    moved it in, until it is `gap / 2` from the interface (Newton steps on the distance);
/// 2. each shared triangle whose centroid is still closer than `gap / 2` (it spans a concave
///    part of the interface) pushes its vertices on along their directions by what it
///    lacks, for a few rounds.
///
/// Vertices on a free face that is not horizontal stay. When a move would turn a triangle
/// over, `shrunk` is kept as it was.
fn keep_half_gap(tile: &Tile, shrunk: Tile, gap: f64) -> Tile {
    match half_gap_moves(tile, &shrunk, gap, true).or_else(|| half_gap_moves(tile, &shrunk, gap, false)) {
        Some(vertices) => Tile { vertices, ..shrunk },
        None => shrunk,
    }
}

/// The vertices of [`keep_half_gap`], each moved along a `fixed` direction (the slice offset's)
/// or, when not `fixed`, away from its nearest point at every step (which reaches further
/// before a triangle turns over: hex-quad-hex at 10 % of the spacing, but jumps where two parts
/// of the interface are about as near, so rotated copies shrink up to 1 % of the gap apart:
/// congruent tiles of an assembly stay congruent only because [`shrink_classes`] shrinks one
/// prototype per class); `None` when a triangle would turn over.
fn half_gap_moves(tile: &Tile, shrunk: &Tile, gap: f64, fixed: bool) -> Option<Vec<DVec3>> {
    let half = 0.5 * gap;
    // Far enough to see the nearest point of a vertex that the slice offset left up to twice
    // too far or too near.
    let reach = 2.0 * gap;
    let interface = Interface::new(tile, reach);
    let mut pinned = vec![false; shrunk.vertices.len()];
    for (t, neighbor) in shrunk.triangles.iter().zip(&shrunk.neighbors) {
        if !matches!(neighbor, Neighbor::Tile { .. })
            && face_cross(shrunk, t).normalize_or_zero().truncate().length() >= MIN_HORIZONTAL_NORMAL
        {
            t.iter().for_each(|&v| pinned[v as usize] = true);
        }
    }
    let (lo, hi) = tile.bounds();
    let tiny = 1e-12 * (hi - lo).max_element();
    let slack = HALF_GAP_SLACK * half;
    // Each vertex moves along one horizontal direction: the one the slice offset moved it in
    // (or, where it did not move it, away from its nearest point of the interface). A fixed
    // direction makes the result continuous in the input: the nearest point itself jumps
    // where two parts of the interface are about as near, and a rotated copy of a tile would
    // then shrink to another shape (congruent tiles must stay congruent).
    let same_vertices = shrunk.vertices.len() == tile.vertices.len();
    let directions: Vec<Option<DVec2>> = (0..shrunk.vertices.len())
        .into_par_iter()
        .map(|v| {
            let p = shrunk.vertices[v];
            let moved = if same_vertices && fixed { (p - tile.vertices[v]).truncate() } else { DVec2::ZERO };
            if moved.length() > tiny {
                return Some(moved.normalize());
            }
            let (d, q) = interface.nearest(p, reach);
            let away = (p - q).truncate();
            (d.is_finite() && away.length() > tiny).then(|| away.normalize())
        })
        .collect();
    // The distance from the interface of `p` and its rate of change along `u` (the unit
    // gradient's component along it, at least a tenth so that a step stays bounded).
    let probe = |p: DVec3, u: DVec2| -> (f64, f64) {
        let (d, q) = interface.nearest(p, reach);
        let rate = if d > tiny { ((p - q).truncate().dot(u) / d).max(0.1) } else { 1.0 };
        (d, rate)
    };
    let mut vertices = shrunk.vertices.clone();
    // A vertex on the moved plane of every shared face around it (a mitre point) is where the
    // offset faces meet; beyond `gap / 2` from the interface it is at a reflex edge, whose
    // exact offset is rounded: pulling the vertex in would bend its flat faces towards the
    // interface (the push below would then push their other corners too far).
    let mut planes_at: Vec<Vec<(DVec3, f64)>> = vec![Vec::new(); shrunk.vertices.len()];
    if same_vertices {
        for (t, neighbor) in tile.triangles.iter().zip(&tile.neighbors) {
            let normal = face_cross(tile, t).normalize_or_zero();
            if normal != DVec3::ZERO && matches!(neighbor, Neighbor::Tile { .. }) {
                let level = normal.dot(tile.vertices[t[0] as usize]) - half;
                t.iter().for_each(|&v| planes_at[v as usize].push((normal, level)));
            }
        }
    }
    let mitre = |v: usize, p: DVec3| {
        let planes = &planes_at[v];
        planes.len() > 1
            && planes.iter().all(|&(n, level)| (n.dot(p) - level).abs() <= slack)
            && planes.iter().any(|&(n, _)| n.dot(planes[0].0) < 1.0 - MITRE_TURN)
    };
    vertices.par_iter_mut().enumerate().filter(|(v, _)| !pinned[*v]).for_each(|(v, p)| {
        let Some(mut u) = directions[v] else { return };
        if mitre(v, *p) && interface.nearest(*p, reach).0 > half {
            return;
        }
        for _ in 0..PROJECT_ROUNDS {
            if !fixed {
                // Away from the nearest point, wherever it is now.
                let (d, q) = interface.nearest(*p, reach);
                let away = (*p - q).truncate();
                if !d.is_finite() || away.length() <= tiny {
                    break;
                }
                u = away.normalize();
            }
            let (d, rate) = probe(*p, u);
            if !d.is_finite() || (d - half).abs() <= slack {
                break;
            }
            *p += (u * ((half - d) / rate).clamp(-half, half)).extend(0.0);
        }
    });
    for _ in 0..PUSH_ROUNDS {
        let mut push = vec![0.0f64; vertices.len()];
        let mut short = false;
        for (t, neighbor) in shrunk.triangles.iter().zip(&shrunk.neighbors) {
            if !matches!(neighbor, Neighbor::Tile { .. }) {
                continue;
            }
            let c = t.iter().map(|&i| vertices[i as usize]).sum::<DVec3>() / 3.0;
            let (d, _) = interface.nearest(c, reach);
            if d >= half - slack {
                continue;
            }
            for &v in t {
                if !pinned[v as usize] && directions[v as usize].is_some() && half - d > push[v as usize] {
                    push[v as usize] = half - d;
                    short = true;
                }
            }
        }
        if !short {
            break;
        }
        for ((p, step), u) in vertices.iter_mut().zip(&push).zip(&directions) {
            if let Some(u) = u {
                *p += (*u * *step).extend(0.0);
            }
        }
    }
    // A sliver that turns over by less than FOLD_GAPS x gap (as the slice offset allows) is
    // no fold.
    let fold = FOLD_GAPS * gap;
    let turned = shrunk.triangles.iter().any(|t| {
        let before = face_cross(shrunk, t);
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        let after = (b - a).cross(c - a);
        let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
        after.dot(before) < 0.0 && after.length() > fold * longest
    });
    (!turned).then_some(vertices)
}

/// The least-squares vertex motion `d` with `n_f . d = -o_f` for every incident face `f`
/// (`o_f` its offset), weighted by face area: `d = -pinv(sum w n n^T) * sum w o n`, and the
/// rank of the normal matrix it used (1 inside a flat or smooth region, 2 on an edge, 3 at a
/// corner).
fn displacement(normal_matrix: DMat3, offset_sum: DVec3, weight: f64) -> (DVec3, usize) {
    if weight <= 0.0 {
        return (DVec3::ZERO, 0);
    }
    let (values, vectors) = geom::symmetric_eigen(normal_matrix * weight.recip());
    let rhs = offset_sum * (-1.0 / weight);
    let mut rank = 0;
    let mut d = DVec3::ZERO;
    for (&value, vector) in values.iter().zip(vectors) {
        if value > PSEUDO_INVERSE_CUTOFF {
            rank += 1;
            d += vector * (vector.dot(rhs) / value);
        }
    }
    (d, rank)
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
    let mut vertices = tile.vertices.clone();
    for (z, level, slice) in levels(tile) {
        let hull = convex_hull(slice);
        let inner = offset_polygon(&hull, offset).ok_or_else(|| {
            Error::Input(format!("gap {gap} too large for this tile: its cross-section at z = {z} vanishes"))
        })?;
        for &v in &level {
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
    offset_polygon_by(polygon, &vec![offset; polygon.len()])
}

/// [`offset_polygon`] with edge `k` (from vertex `k` to `k + 1`) moved by `offsets[k]`.
fn offset_polygon_by(polygon: &[DVec2], offsets: &[f64]) -> Option<Vec<DVec2>> {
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
    let margin = (hi - lo).max_element() + offsets.iter().fold(0.0_f64, |a, &o| a.max(o)) + 1.0;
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
    let lines = (0..m)
        .filter_map(|k| {
            let (a, b) = (polygon[k], polygon[(k + 1) % m]);
            let d = b - a;
            if d.length() <= TINY_EDGE * perimeter {
                return None;
            }
            let normal = d.perp() / d.length();
            Some((normal, normal.dot(a) + offsets[k], k))
        })
        .collect::<Vec<_>>();
    for (normal, level, k) in lines {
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

/// [`offset_polygon_by`] for a simple counter-clockwise `polygon` that need not be convex: each
/// edge's line moves inward by its offset and each corner goes where the lines of its
/// surviving neighbouring edges meet (a reflex corner moves deeper in). An edge whose moved
/// line turns it around vanishes, the first to vanish as the offsets grow from zero first,
/// and its ends meet where its neighbours' lines do. `None` when fewer than three edges
/// survive, two surviving neighbours are parallel, or the result is not a simple polygon of
/// positive area (a pocket closing, a part pinched off: the straight skeleton's split events,
/// which this does not follow).
fn offset_ring_by(polygon: &[DVec2], offsets: &[f64]) -> Option<Vec<DVec2>> {
    let m = polygon.len();
    if m < 3 {
        return None;
    }
    let perimeter: f64 = (0..m).map(|k| polygon[k].distance(polygon[(k + 1) % m])).sum();
    let mut alive: Vec<bool> =
        (0..m).map(|k| polygon[k].distance(polygon[(k + 1) % m]) > TINY_EDGE * perimeter).collect();
    let direction: Vec<DVec2> =
        (0..m).map(|k| (polygon[(k + 1) % m] - polygon[k]).normalize_or_zero()).collect();
    // Edge k's line: normal . p = level + scale * offsets[k].
    let line = |k: usize, scale: f64| -> (DVec2, f64) {
        let normal = direction[k].perp();
        (normal, normal.dot(polygon[k]) + scale * offsets[k])
    };
    let meet = |i: usize, j: usize, scale: f64| -> Option<DVec2> {
        let ((ni, ci), (nj, cj)) = (line(i, scale), line(j, scale));
        let det = ni.perp_dot(nj);
        if det.abs() <= COLLINEAR {
            return None;
        }
        Some(DVec2::new(ci * nj.y - cj * ni.y, ni.x * cj - nj.x * ci) / det)
    };
    let moved = loop {
        let live: Vec<usize> = (0..m).filter(|&k| alive[k]).collect();
        let n = live.len();
        if n < 3 {
            return None;
        }
        // Per surviving edge, its start at zero offset and at the full offsets.
        let mut starts = Vec::with_capacity(n);
        for j in 0..n {
            let (p, k) = (live[(j + n - 1) % n], live[j]);
            starts.push((meet(p, k, 0.0)?, meet(p, k, 1.0)?));
        }
        // The edge that vanishes first: where its length, linear in the scale, reaches zero.
        let mut first: Option<(f64, usize)> = None;
        for j in 0..n {
            let k = live[j];
            let (s0, s1) = starts[j];
            let (e0, e1) = starts[(j + 1) % n];
            let (before, after) = ((e0 - s0).dot(direction[k]), (e1 - s1).dot(direction[k]));
            if after <= 0.0 {
                let at = if before > after { before / (before - after) } else { 0.0 };
                if first.is_none_or(|(t, _)| at < t) {
                    first = Some((at, k));
                }
            }
        }
        match first {
            Some((_, k)) => alive[k] = false,
            None => break starts.into_iter().map(|s| s.1).zip(live).collect::<Vec<_>>(),
        }
    };
    let ring: Vec<DVec2> = moved.iter().map(|&(p, _)| p).collect();
    let n = ring.len();
    let area: f64 = (0..n).map(|k| ring[k].perp_dot(ring[(k + 1) % n])).sum();
    if area <= 0.0 {
        return None;
    }
    let crosses = |a: DVec2, b: DVec2, c: DVec2, d: DVec2| {
        let side = |p: DVec2, q: DVec2, r: DVec2| (q - p).perp_dot(r - p);
        side(a, b, c) * side(a, b, d) < 0.0 && side(c, d, a) * side(c, d, b) < 0.0
    };
    for i in 0..n {
        for j in i + 2..n {
            if (j + 1) % n == i {
                continue;
            }
            if crosses(ring[i], ring[(i + 1) % n], ring[j], ring[(j + 1) % n]) {
                return None;
            }
        }
    }
    // Vertex k goes to the start of the first surviving edge from it on.
    let start_of = |k: usize| moved.iter().find(|&&(_, e)| e == k).map(|&(p, _)| p);
    (0..m).map(|k| (0..m).find_map(|step| start_of((k + step) % m))).collect()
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

    /// The tetrahedron `(0,0,0), (1,0,0), (0,1,0), (0,0,1)`, outward, every face shared with a
    /// neighbour.
    fn corner_tetrahedron() -> Tile {
        let shared = |id| Neighbor::Tile { id, offset: [0, 0, 0] };
        Tile {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
            neighbors: vec![shared(1), shared(2), shared(3), shared(4)],
        }
    }

    #[test]
    fn unit_cube_shrinks_in_its_shared_faces_and_keeps_its_caps() {
        // The fixture's four sides are shared with neighbours, its top and bottom are caps.
        let cube = unit_cube();
        let shrunk = shrink(&cube, 0.1).expect("small gap");
        assert_valid(&shrunk);
        assert!((shrunk.volume() - 0.9 * 0.9).abs() < 1e-9, "{}", shrunk.volume());
        let (lo, hi) = shrunk.bounds();
        assert!((lo - DVec3::new(0.05, 0.05, 0.0)).abs().max_element() < 1e-12, "{lo}");
        assert!((hi - DVec3::new(0.95, 0.95, 1.0)).abs().max_element() < 1e-12, "{hi}");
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
        assert!((left.volume() - 1.8 * 0.8 * 1.0).abs() < 1e-9, "{}", left.volume());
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
        // raised by a hair: a fan whose planes almost, but not exactly, agree; shared with a
        // tile above, so it moves (and the cube is no longer sliced: the vertex offset).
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
            tile.neighbors.push(Neighbor::Tile { id: 5, offset: [0, 0, 1] });
        }
        assert_valid(&tile);
        let shrunk = shrink(&tile, 0.1).expect("small gap");
        assert_valid(&shrunk);
        let motion = shrunk.vertices[8] - tile.vertices[8];
        assert!((motion - DVec3::new(0.0, 0.0, -0.05)).length() < 1e-6, "{motion}");
        assert!((shrunk.volume() - 0.9 * 0.9 * 0.95).abs() < 1e-6, "{}", shrunk.volume());
    }

    #[test]
    fn gap_too_large_is_an_error() {
        for gap in [1.0, 1.5, 10.0] {
            match shrink(&unit_cube(), gap) {
                Err(Error::Input(message)) => {
                    assert!(message.contains("too large"), "{message}");
                    // The real limit: the unit square's cross-section vanishes at a gap of 1.
                    assert!(message.contains("takes gaps up to 1.0000"), "{message}");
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

    /// The L-shaped prism over `(0,0) (2,0) (2,1) (1,1) (1,2) (0,2)`, `z` in `[0, 1]`, its walls
    /// shared with neighbours (each wall split into `rows` bands, so the slices have vertices
    /// inside the walls' height) and its caps free.
    fn l_prism(rows: usize) -> Tile {
        let outline =
            [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]].map(DVec2::from);
        let m = outline.len();
        let mut tile = Tile::default();
        for r in 0..=rows {
            let z = r as f64 / rows as f64;
            tile.vertices.extend(outline.iter().map(|p| p.extend(z)));
        }
        let at = |r: usize, k: usize| (r * m + k % m) as u32;
        for r in 0..rows {
            for k in 0..m {
                let (a, b, c, d) = (at(r, k), at(r, k + 1), at(r + 1, k + 1), at(r + 1, k));
                tile.triangles.extend([[a, b, c], [a, c, d]]);
                let shared = Neighbor::Tile { id: k + 1, offset: [0, 0, 0] };
                tile.neighbors.extend([shared, shared]);
            }
        }
        // The caps as fans from the corner (0, 0), which sees every other corner.
        for k in 1..m - 1 {
            tile.triangles.push([at(0, 0), at(0, k + 1), at(0, k)]);
            tile.neighbors.push(Neighbor::Bottom);
            tile.triangles.push([at(rows, 0), at(rows, k), at(rows, k + 1)]);
            tile.neighbors.push(Neighbor::Top);
        }
        tile
    }

    #[test]
    fn a_non_convex_slice_is_traced_to_its_corners() {
        let tile = l_prism(3);
        assert_valid(&tile);
        let slices = slices_of(&tile).expect("the L prism slices");
        assert_eq!(slices.len(), 4);
        let corners =
            [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]].map(DVec2::from);
        for slice in &slices {
            assert!(!slice.convex, "z = {}", slice.z);
            assert_eq!(slice.vertices.len(), 6);
            // The same cycle, counter-clockwise, from some corner on.
            assert_eq!(slice.hull.len(), 6, "{:?}", slice.hull);
            let first = corners.iter().position(|&c| c == slice.hull[0]).expect("a corner");
            for (k, &p) in slice.hull.iter().enumerate() {
                assert_eq!(p, corners[(first + k) % 6], "z = {}: {:?}", slice.z, slice.hull);
            }
        }
        // A convex tile keeps its hulls.
        assert!(slices_of(&unit_cube()).expect("cube").iter().all(|s| s.convex));
    }

    #[test]
    fn the_ring_offset_is_the_convex_offset_on_convex_polygons() {
        // Random convex polygons (points on an ellipse), random per-edge offsets: the mitered
        // offset with edge events and the half-plane intersection agree.
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..200 {
            let m = 3 + case % 9;
            let mut angles: Vec<f64> = (0..m).map(|_| next() * std::f64::consts::TAU).collect();
            angles.sort_by(f64::total_cmp);
            let polygon: Vec<DVec2> = angles.iter().map(|a| DVec2::new(2.0 * a.cos(), a.sin())).collect();
            let offsets: Vec<f64> = (0..m).map(|_| 0.02 + 0.2 * next()).collect();
            let convex = offset_polygon_by(&polygon, &offsets);
            let ring = offset_ring_by(&polygon, &offsets);
            match (convex, ring) {
                (Some(a), Some(b)) => {
                    for (p, q) in a.iter().zip(&b) {
                        assert!(p.distance(*q) < 1e-9, "case {case}: {a:?} vs {b:?}");
                    }
                }
                (None, None) => {}
                (a, b) => panic!("case {case}: {a:?} vs {b:?} for {polygon:?} by {offsets:?}"),
            }
        }
    }

    #[test]
    fn the_ring_offset_mitres_reflex_corners_and_keeps_steps() {
        let l = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]].map(DVec2::from);
        let inner = offset_ring_by(&l, &[0.1; 6]).expect("an L offset");
        // Every corner moves along its bisector; the reflex one (1, 1) into the L.
        let expected = [[0.1, 0.1], [1.9, 0.1], [1.9, 0.9], [0.9, 0.9], [0.9, 1.9], [0.1, 1.9]];
        for (p, e) in inner.iter().zip(expected) {
            assert!(p.distance(DVec2::from(e)) < 1e-12, "{inner:?}");
        }
        // A step shorter than the offset stays a step (its edge never turns around).
        let step =
            [[0.0, 0.0], [3.0, 0.0], [3.0, 2.0], [1.5, 2.0], [1.5, 2.05], [0.0, 2.05]].map(DVec2::from);
        let inner = offset_ring_by(&step, &[0.2; 6]).expect("a step offset");
        assert!(inner[3].distance(DVec2::new(1.3, 1.8)) < 1e-12, "{inner:?}");
        assert!(inner[4].distance(DVec2::new(1.3, 1.85)) < 1e-12, "{inner:?}");
        // A bevel between two reflex-side corners (1.05, 1) and (1, 0.95) of the L's notch
        // grows under the offset: its ends stay apart.
        let cut = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.05, 1.0], [1.0, 0.95], [1.0, 2.0], [0.0, 2.0]]
            .map(DVec2::from);
        let inner = offset_ring_by(&cut, &[0.1; 7]).expect("a notch offset");
        assert!(inner[3].distance(inner[4]) > cut[3].distance(cut[4]), "{inner:?}");
        // A short edge between two convex corners of a non-convex polygon (the L's far end
        // cut at 45 degrees) vanishes: its ends meet where its neighbours' lines do, the
        // mitre of the uncut corner.
        let chamfer = [[0.0, 0.0], [1.95, 0.0], [2.0, 0.05], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]]
            .map(DVec2::from);
        let inner = offset_ring_by(&chamfer, &[0.1; 7]).expect("a chamfered L offset");
        assert!(inner[1].distance(DVec2::new(1.9, 0.1)) < 1e-12, "{inner:?}");
        assert!(inner[2].distance(DVec2::new(1.9, 0.1)) < 1e-12, "{inner:?}");
        assert!(inner[4].distance(DVec2::new(0.9, 0.9)) < 1e-12, "{inner:?}");
        // The L's arm closes at an offset of half its width: nothing simple is left.
        assert!(offset_ring_by(&l, &[0.6; 6]).is_none());
    }

    #[test]
    fn a_prism_with_a_reflex_edge_shrinks_by_slices_to_the_gap() {
        let tile = l_prism(4);
        let slices = slices_of(&tile).expect("slices");
        let gap = 0.1;
        let shrunk = shrink_slices(&tile, gap, &slices, true).expect("the slice offset");
        assert_valid(&shrunk);
        assert_eq!(shrunk.triangles, tile.triangles);
        // Every vertex lies on the plane of each of its walls moved in by gap / 2: the walls
        // stay flat, the corners (the reflex one too) are their mitre points.
        for (t, neighbor) in tile.triangles.iter().zip(&tile.neighbors) {
            if !matches!(neighbor, Neighbor::Tile { .. }) {
                continue;
            }
            let normal = face_cross(&tile, t).normalize();
            let level = normal.dot(tile.vertices[t[0] as usize]) - 0.5 * gap;
            for &v in t {
                let p = shrunk.vertices[v as usize];
                assert!((normal.dot(p) - level).abs() < 1e-12, "vertex {v} at {p} is off its moved wall");
                assert_eq!(p.z, tile.vertices[v as usize].z, "vertex {v} keeps its height");
            }
        }
        for (v, q) in tile.vertices.iter().enumerate() {
            if q.x == 1.0 && q.y == 1.0 {
                assert!((shrunk.vertices[v] - DVec3::new(0.95, 0.95, q.z)).length() < 1e-12);
            }
        }
        // Through the public entry point (walls: the non-convex slice method), the same tile.
        let public = shrink(&tile, gap).expect("shrink");
        assert_eq!(public.vertices, shrunk.vertices);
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
