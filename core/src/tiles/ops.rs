//! Operations that make new tiles from an assembly's tiles: merging neighbours into one tile
//! (grouped lofts, thesis 3.7.4) and hollowing tiles into walls (metamaterials, thesis 5.3.3).

use std::collections::HashMap;

use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::tiles::clearance;
use crate::tiles::{Assembly, Neighbor, Tile, TopologyEvent};

/// Relative distance (of the domain diagonal) within which [`merge_tiles`] welds the vertices
/// of two tiles' shared interface: far above the rounding of a lattice translation (~1e-16),
/// far below the smallest feature the loft engine emits (~1e-9 of the site spacing).
const INTERFACE_WELD: f64 = 1e-11;

/// Merge the tiles of `assembly` into one tile per group (thesis 3.7.4, grouping of lofts).
///
/// `groups` must partition the tiles; the tiles of a group must be connected through their
/// interfaces. The first tile of a group stays in place and the others join it through the
/// lattice translations of their interfaces; interface triangles between members of a group
/// (exact mirrors) are removed, their vertices welded (within `1e-11` of the domain diagonal),
/// and the other faces' neighbour tags remapped to group ids and offsets between groups.
/// Topology events name groups instead of sites. Tile `g` of the result is group `g`.
///
/// Errors: [`Error::Input`] for groups that do not partition the tiles or are not connected;
/// [`Error::Geometry`] if a merged tile is not a closed 2-manifold in one piece (tiles that
/// touch along more than one patch, or only at a vertex).
pub fn merge_tiles(assembly: &Assembly, groups: &[Vec<usize>]) -> Result<Assembly> {
    let n = assembly.tiles.len();
    let mut group_of = vec![usize::MAX; n];
    for (g, members) in groups.iter().enumerate() {
        if members.is_empty() {
            return Err(Error::Input(format!("group {g} is empty")));
        }
        for &m in members {
            if m >= n {
                return Err(Error::Input(format!(
                    "group {g}: tile {m} does not exist (there are {n} tiles)"
                )));
            }
            if group_of[m] != usize::MAX {
                return Err(Error::Input(format!("tile {m} is in group {} and group {g}", group_of[m])));
            }
            group_of[m] = g;
        }
    }
    if let Some(t) = group_of.iter().position(|&g| g == usize::MAX) {
        return Err(Error::Input(format!("tile {t} is in no group")));
    }
    // Lattice cell of each member in its group's frame.
    let mut place: Vec<Option<[i32; 3]>> = vec![None; n];
    for (g, members) in groups.iter().enumerate() {
        place[members[0]] = Some([0, 0, 0]);
        let mut queue = vec![members[0]];
        while let Some(m) = queue.pop() {
            let at = place[m].unwrap_or_default();
            for nb in &assembly.tiles[m].neighbors {
                if let Neighbor::Tile { id, offset } = *nb {
                    if group_of[id] == g && place[id].is_none() {
                        place[id] = Some(add3(at, offset));
                        queue.push(id);
                    }
                }
            }
        }
        if let Some(&m) = members.iter().find(|&&m| place[m].is_none()) {
            return Err(Error::Input(format!(
                "group {g}: tile {m} does not touch the other tiles of its group"
            )));
        }
    }
    let place: Vec<[i32; 3]> = place.into_iter().map(Option::unwrap_or_default).collect();
    let tiles = groups
        .par_iter()
        .enumerate()
        .map(|(g, members)| merge_group(assembly, g, members, &group_of, &place))
        .collect::<Vec<Result<Tile>>>()
        .into_iter()
        .collect::<Result<Vec<Tile>>>()?;
    let events = assembly
        .events
        .iter()
        .map(|e| {
            let mut sites: Vec<usize> =
                e.sites.iter().map(|&s| group_of.get(s).copied().unwrap_or(s)).collect();
            sites.sort_unstable();
            sites.dedup();
            TopologyEvent { sites, ..e.clone() }
        })
        .collect();
    let mut merged = assembly.clone();
    merged.tiles = tiles;
    merged.events = events;
    Ok(merged)
}

fn add3(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub3(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The tile of group `g`: its members' meshes in the group frame, shared interfaces removed.
fn merge_group(
    assembly: &Assembly,
    g: usize,
    members: &[usize],
    group_of: &[usize],
    place: &[[i32; 3]],
) -> Result<Tile> {
    let size = assembly.domain.size;
    let frame =
        |cell: [i32; 3]| DVec3::new(f64::from(cell[0]), f64::from(cell[1]), f64::from(cell[2])) * size;
    let mut vertices: Vec<DVec3> = Vec::new();
    let mut owner: Vec<usize> = Vec::new();
    let mut kept: Vec<([u32; 3], Neighbor)> = Vec::new();
    let mut seam: Vec<u32> = Vec::new();
    for (k, &m) in members.iter().enumerate() {
        let tile = &assembly.tiles[m];
        let base = vertices.len() as u32;
        let shift = frame(place[m]);
        vertices.extend(tile.vertices.iter().map(|&v| v + shift));
        owner.extend(std::iter::repeat_n(k, tile.vertices.len()));
        for (t, nb) in tile.triangles.iter().zip(&tile.neighbors) {
            let tri = t.map(|v| v + base);
            match *nb {
                Neighbor::Tile { id, offset } if group_of[id] == g && place[id] == add3(place[m], offset) => {
                    seam.extend(tri);
                }
                Neighbor::Tile { id, offset } => {
                    let offset = sub3(add3(offset, place[m]), place[id]);
                    kept.push((tri, Neighbor::Tile { id: group_of[id], offset }));
                }
                other => kept.push((tri, other)),
            }
        }
    }
    // Weld the seam vertices of different members that coincide.
    let tolerance = INTERFACE_WELD * size.length();
    let mut parent: Vec<u32> = (0..vertices.len() as u32).collect();
    fn root(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            parent[v as usize] = parent[parent[v as usize] as usize];
            v = parent[v as usize];
        }
        v
    }
    seam.sort_unstable();
    seam.dedup();
    let cell_of = |p: DVec3| (p / tolerance).floor().as_i64vec3().to_array();
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for &v in &seam {
        grid.entry(cell_of(vertices[v as usize])).or_default().push(v);
    }
    for &v in &seam {
        let c = cell_of(vertices[v as usize]);
        for d in 0..27i64 {
            let key = [c[0] + d % 3 - 1, c[1] + (d / 3) % 3 - 1, c[2] + d / 9 - 1];
            for &w in grid.get(&key).into_iter().flatten() {
                if w > v
                    && owner[w as usize] != owner[v as usize]
                    && vertices[v as usize].distance(vertices[w as usize]) <= tolerance
                {
                    let (a, b) = (root(&mut parent, v), root(&mut parent, w));
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
        }
    }
    // Compact: the kept triangles' vertices, welded, in order of first use.
    let mut index: HashMap<u32, u32> = HashMap::new();
    let mut tile = Tile::default();
    for (tri, nb) in kept {
        let ids = tri.map(|v| {
            let r = root(&mut parent, v);
            *index.entry(r).or_insert_with(|| {
                tile.vertices.push(vertices[r as usize]);
                (tile.vertices.len() - 1) as u32
            })
        });
        tile.triangles.push(ids);
        tile.neighbors.push(nb);
    }
    let check = tile.check();
    if !(check.closed && check.manifold && check.components == 1 && check.volume > 0.0) {
        return Err(Error::Geometry(format!(
            "group {g} (tiles {members:?}): the merged tile is not one closed 2-manifold solid \
             (closed {}, manifold {}, {} components): do its tiles touch along one interface patch?",
            check.closed, check.manifold, check.components
        )));
    }
    Ok(tile)
}

/// The thickened-wall metamaterial of `assembly` (thesis 5.3.3): every tile replaced by its
/// [`wall_piece`].
pub fn walls(assembly: &Assembly, wall: f64) -> Result<Assembly> {
    let tiles = assembly
        .tiles
        .par_iter()
        .enumerate()
        .map(|(i, tile)| wall_piece(tile, i, wall).map_err(|e| annotate(e, i)))
        .collect::<Vec<Result<Tile>>>()
        .into_iter()
        .collect::<Result<Vec<Tile>>>()?;
    let mut out = assembly.clone();
    out.tiles = tiles;
    Ok(out)
}

fn annotate(e: Error, tile: usize) -> Error {
    match e {
        Error::Input(m) => Error::Input(format!("tile {tile}: {m}")),
        Error::Geometry(m) => Error::Geometry(format!("tile {tile}: {m}")),
        other => other,
    }
}

/// The wall piece of loft tile `tile` (index `id` in its assembly) for walls of thickness
/// `wall` (thesis 5.3.3, fig. 5.1): the tile minus its hole, the hole being the tile's side
/// faces offset inward by `wall / 2` in each layer ([`clearance::shrink_sides`]), open at the
/// top and bottom. A closed genus-1 tube: the tile's side faces, the hole's side faces turned
/// inside out, and annular caps joining the tile's cap rings to the hole's.
///
/// Neighbour tags: the outer faces keep theirs (the wall pieces of neighbouring tiles share
/// them); the annuli are [`Neighbor::Bottom`] and [`Neighbor::Top`]; the hole's faces are
/// tagged as facing the tile itself with zero offset (`Tile { id, offset: [0, 0, 0] }`), which
/// no interface ever is. Its volume is the tile's minus the hole's.
///
/// Errors: those of [`clearance::shrink_sides`] (a wall too thick for the tile);
/// [`Error::Geometry`] if a cap of the tile is not one polygon or the piece is not closed.
pub fn wall_piece(tile: &Tile, id: usize, wall: f64) -> Result<Tile> {
    let hole = clearance::shrink_sides(tile, wall)?;
    let n0 = tile.vertices.len() as u32;
    let mut out = Tile { vertices: tile.vertices.clone(), ..Tile::default() };
    out.vertices.extend(&hole.vertices);
    let inner = Neighbor::Tile { id, offset: [0, 0, 0] };
    for (t, nb) in tile.triangles.iter().zip(&tile.neighbors) {
        if matches!(nb, Neighbor::Tile { .. }) {
            out.triangles.push(*t);
            out.neighbors.push(*nb);
            out.triangles.push([t[0] + n0, t[2] + n0, t[1] + n0]);
            out.neighbors.push(inner);
        }
    }
    for cap in [Neighbor::Bottom, Neighbor::Top] {
        let ring = cap_ring(tile, cap)?;
        let m = ring.len();
        for k in 0..m {
            let (o0, o1) = (ring[k], ring[(k + 1) % m]);
            let (i0, i1) = (o0 + n0, o1 + n0);
            let pair = if cap == Neighbor::Top {
                [[o0, o1, i1], [o0, i1, i0]]
            } else {
                [[o0, i1, o1], [o0, i0, i1]]
            };
            for tri in pair {
                out.triangles.push(tri);
                out.neighbors.push(cap);
            }
        }
    }
    let check = out.check();
    if !(check.closed && check.manifold && check.volume > 0.0) {
        return Err(Error::Geometry(format!(
            "the wall piece is not a closed outward 2-manifold (closed {}, manifold {}, volume {})",
            check.closed, check.manifold, check.volume
        )));
    }
    Ok(out)
}

/// The boundary of the tile's `cap` triangles, counter-clockwise seen from `+z`.
fn cap_ring(tile: &Tile, cap: Neighbor) -> Result<Vec<u32>> {
    let mut edges: HashMap<u32, u32> = HashMap::new();
    let faces: Vec<&[u32; 3]> =
        tile.triangles.iter().zip(&tile.neighbors).filter(|(_, nb)| **nb == cap).map(|(t, _)| t).collect();
    let directed: std::collections::HashSet<(u32, u32)> =
        faces.iter().flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3]))).collect();
    for &(a, b) in &directed {
        if !directed.contains(&(b, a)) && edges.insert(a, b).is_some() {
            return Err(Error::Geometry(format!("the {cap:?} cap touches itself at vertex {a}")));
        }
    }
    let Some(&start) = edges.keys().min() else {
        return Err(Error::Geometry(format!("the tile has no {cap:?} cap")));
    };
    let mut ring = vec![start];
    let mut v = start;
    while let Some(&w) = edges.get(&v) {
        if w == start {
            break;
        }
        if ring.len() > edges.len() {
            return Err(Error::Geometry(format!("the {cap:?} cap boundary does not close")));
        }
        ring.push(w);
        v = w;
    }
    if ring.len() != edges.len() || edges.get(&v) != Some(&start) {
        return Err(Error::Geometry(format!("the {cap:?} cap is not one polygon")));
    }
    // Top caps face +z, so their boundary runs counter-clockwise; bottom caps the other way.
    if cap == Neighbor::Bottom {
        ring.reverse();
    }
    Ok(ring)
}
