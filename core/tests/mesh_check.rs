//! `Tile::check` against a reference written the plain way (maps of directed edges and of
//! the triangles around each vertex, as the check was first written), on closed meshes and
//! on meshes broken at random: holes, flipped and doubled triangles, welded vertices,
//! pinched (bow-tie) vertices, extra pieces.

use std::collections::{BTreeMap, BTreeSet};

use glam::DVec3;
use proptest::prelude::*;
use tessera_core::Tile;

/// (closed, manifold, components) by the reference.
fn reference(tile: &Tile) -> (bool, bool, usize) {
    let tris = &tile.triangles;
    let mut directed: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    let mut degenerate = false;
    for t in tris {
        degenerate |= t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let closed = !degenerate
        && !tris.is_empty()
        && directed.iter().all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1));
    let mut manifold = closed;
    if closed {
        let mut next: BTreeMap<(u32, u32), u32> = BTreeMap::new();
        let mut around: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for t in tris {
            for k in 0..3 {
                next.insert((t[k], t[(k + 1) % 3]), t[(k + 2) % 3]);
                around.entry(t[k]).or_default().push(t[(k + 1) % 3]);
            }
        }
        manifold = around.iter().all(|(&v, starts)| {
            let mut seen = BTreeSet::new();
            let mut cur = starts[0];
            while seen.insert(cur) {
                cur = next[&(v, cur)];
            }
            cur == starts[0] && seen.len() == starts.len()
        });
    }
    // Components: flood fill over shared vertices.
    let mut by_vertex: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for (i, t) in tris.iter().enumerate() {
        for &v in t {
            by_vertex.entry(v).or_default().push(i);
        }
    }
    let mut seen = vec![false; tris.len()];
    let mut components = 0;
    for s in 0..tris.len() {
        if seen[s] {
            continue;
        }
        components += 1;
        let mut stack = vec![s];
        seen[s] = true;
        while let Some(i) = stack.pop() {
            for v in tris[i] {
                for &j in &by_vertex[&v] {
                    if !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
    }
    (closed, manifold, components)
}

/// A closed, outward `n x n`-per-face cube surface with shared vertices (a valid mesh).
fn cube(n: u32, at: DVec3) -> Tile {
    let mut tile = Tile::default();
    let mut index: BTreeMap<[u32; 3], u32> = BTreeMap::new();
    let mut id = |tile: &mut Tile, p: [u32; 3]| -> u32 {
        *index.entry(p).or_insert_with(|| {
            tile.vertices.push(at + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) / n as f64);
            (tile.vertices.len() - 1) as u32
        })
    };
    for axis in 0..3 {
        for side in [0, n] {
            for i in 0..n {
                for j in 0..n {
                    let corner = |di: u32, dj: u32| {
                        let mut p = [0; 3];
                        p[axis] = side;
                        p[(axis + 1) % 3] = i + di;
                        p[(axis + 2) % 3] = j + dj;
                        p
                    };
                    let q =
                        [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)].map(|p| id(&mut tile, p));
                    // (axis+1, axis+2) is right-handed with `axis`: counter-clockwise seen
                    // from +axis, so the top side keeps it and the bottom reverses it.
                    let (a, b, c, d) =
                        if side == n { (q[0], q[1], q[2], q[3]) } else { (q[0], q[3], q[2], q[1]) };
                    tile.triangles.push([a, b, c]);
                    tile.triangles.push([a, c, d]);
                }
            }
        }
    }
    tile
}

#[derive(Clone, Debug)]
enum Break {
    Remove(usize),
    Flip(usize),
    Double(usize),
    Weld(usize, usize),
    /// Move vertex `v`'s triangles on one side of it to a new vertex (one vertex becomes two
    /// coincident ones: still closed only if the cut is a whole fan).
    Split(usize, usize),
    /// Another cube glued to this one at vertex `v` (a bow-tie vertex).
    Pinch(usize),
    /// Another cube apart from this one.
    Apart,
}

fn apply(tile: &mut Tile, b: &Break) {
    let m = tile.triangles.len();
    let n = tile.vertices.len();
    match *b {
        Break::Remove(i) => {
            tile.triangles.remove(i % m);
        }
        Break::Flip(i) => tile.triangles[i % m].swap(1, 2),
        Break::Double(i) => {
            let t = tile.triangles[i % m];
            tile.triangles.push(t);
        }
        Break::Weld(a, b) => {
            let (a, b) = ((a % n) as u32, (b % n) as u32);
            for t in &mut tile.triangles {
                for v in t.iter_mut() {
                    if *v == b {
                        *v = a;
                    }
                }
            }
        }
        Break::Split(v, k) => {
            let v = (v % n) as u32;
            let at = tile.vertices[v as usize];
            tile.vertices.push(at);
            let new = (tile.vertices.len() - 1) as u32;
            let holding: Vec<usize> = (0..m).filter(|&i| tile.triangles[i].contains(&v)).collect();
            for &i in holding.iter().take(1 + k % holding.len().max(1)) {
                for c in tile.triangles[i].iter_mut() {
                    if *c == v {
                        *c = new;
                    }
                }
            }
        }
        Break::Pinch(v) => {
            let at = tile.vertices[v % n];
            let other = cube(1, at);
            let shift = tile.vertices.len() as u32;
            tile.vertices.extend(&other.vertices[1..]);
            // `other`'s vertex 0 is at `at`: it becomes vertex `v`.
            for t in other.triangles {
                tile.triangles.push(t.map(|i| if i == 0 { (v % n) as u32 } else { i - 1 + shift }));
            }
        }
        Break::Apart => {
            let other = cube(1, DVec3::splat(5.0));
            let shift = tile.vertices.len() as u32;
            tile.vertices.extend(&other.vertices);
            tile.triangles.extend(other.triangles.iter().map(|t| t.map(|i| i + shift)));
        }
    }
}

fn breaks() -> impl Strategy<Value = Break> {
    prop_oneof![
        any::<usize>().prop_map(Break::Remove),
        any::<usize>().prop_map(Break::Flip),
        any::<usize>().prop_map(Break::Double),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Break::Weld(a, b)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Break::Split(a, b)),
        any::<usize>().prop_map(Break::Pinch),
        Just(Break::Apart),
    ]
}

#[test]
fn closed_cubes_pass_every_check() {
    for n in 1..4 {
        let tile = cube(n, DVec3::ZERO);
        let c = tile.check();
        assert!(c.closed && c.manifold && c.outward, "cube {n}: {c:?}");
        assert_eq!(c.components, 1);
        assert!((c.volume - 1.0).abs() < 1e-12 && (c.area - 6.0).abs() < 1e-12, "cube {n}: {c:?}");
        assert_eq!(reference(&tile), (true, true, 1));
    }
}

#[test]
fn each_break_is_seen() {
    let fresh = || cube(2, DVec3::ZERO);
    let check = |b: Break| {
        let mut t = fresh();
        apply(&mut t, &b);
        t.check()
    };
    assert!(!check(Break::Remove(3)).closed);
    let flipped = check(Break::Flip(3));
    assert!(!flipped.closed && flipped.outward);
    assert!(!check(Break::Double(0)).closed);
    let pinched = check(Break::Pinch(0));
    assert!(pinched.closed && !pinched.manifold && pinched.components == 1, "{pinched:?}");
    let apart = check(Break::Apart);
    assert!(apart.closed && apart.manifold && apart.components == 2, "{apart:?}");
    let mut inside_out = fresh();
    inside_out.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    let c = inside_out.check();
    assert!(c.closed && c.manifold && !c.outward && c.volume < 0.0);
    let mut past = fresh();
    past.triangles[0][1] = past.vertices.len() as u32;
    let c = past.check();
    assert!(!c.closed && !c.manifold && c.volume.is_nan(), "{c:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn check_agrees_with_the_reference(n in 1u32..4, list in prop::collection::vec(breaks(), 0..4)) {
        let mut tile = cube(n, DVec3::ZERO);
        for b in &list {
            if tile.triangles.is_empty() {
                break;
            }
            apply(&mut tile, b);
        }
        let c = tile.check();
        let (closed, manifold, components) = reference(&tile);
        prop_assert_eq!((c.closed, c.manifold, c.components), (closed, manifold, components), "{:?}", list);
        prop_assert!(c.manifold <= c.closed);
        let volume: f64 = tile.volume();
        prop_assert_eq!(c.volume.to_bits(), volume.to_bits());
        prop_assert_eq!(c.area.to_bits(), tile.area().to_bits());
    }
}
