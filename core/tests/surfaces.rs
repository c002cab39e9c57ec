//! `Blocks::surfaces`: block surfaces split into patches for a finite element model. The
//! checks are geometric and computed here: patches tile each surface, every contact is seen
//! from both sides with the same area, a patch is flat where the blocks are (a cube has six),
//! and the top face is where the block is highest.

use glam::DVec3;
use tessera_core::analysis::blocks::{Blocks, MeshBlock};
use tessera_core::analysis::interlock::Fixed;
use tessera_core::analysis::surfaces::Surface;
use tessera_core::job::Control;
use tessera_core::preset::{self, Params};

fn boxed(name: &str, lo: DVec3, hi: DVec3) -> MeshBlock {
    let v = |x: bool, y: bool, z: bool| {
        DVec3::new(if x { hi.x } else { lo.x }, if y { hi.y } else { lo.y }, if z { hi.z } else { lo.z })
    };
    let vertices = vec![
        v(false, false, false),
        v(true, false, false),
        v(true, true, false),
        v(false, true, false),
        v(false, false, true),
        v(true, false, true),
        v(true, true, true),
        v(false, true, true),
    ];
    let quads = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]];
    let triangles = quads.iter().flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]]).collect();
    MeshBlock { name: name.into(), vertices, triangles }
}

fn triangle_area(s: &Surface, t: usize) -> f64 {
    let [a, b, c] = s.triangles[t].map(|i| s.vertices[i as usize]);
    0.5 * (b - a).cross(c - a).length()
}

/// Area of block `a`'s patches that touch block `b`.
fn touching_area(surfaces: &[Surface], a: usize, b: usize) -> f64 {
    surfaces[a].patches.iter().filter(|p| p.partners.contains(&b)).map(|p| p.area).sum()
}

fn check_patches(surfaces: &[Surface]) {
    for (i, s) in surfaces.iter().enumerate() {
        assert_eq!(s.patch.len(), s.triangles.len());
        // Patch areas are the sums of their triangles'.
        let mut areas = vec![0.0; s.patches.len()];
        for (t, &p) in s.patch.iter().enumerate() {
            areas[p as usize] += triangle_area(s, t);
        }
        for (p, a) in s.patches.iter().zip(&areas) {
            assert!(
                (p.area - a).abs() <= 1e-12 * a.max(1.0),
                "{}: patch area {} against {a}",
                s.name,
                p.area
            );
            assert!(!p.partners.contains(&i), "{} touches itself", s.name);
        }
        assert_eq!(s.patches.iter().filter(|p| p.top).count(), 1, "{}: one top face", s.name);
        // Every block here has a flat top (a box's, a tile's cap): the top face is it.
        let top = s.patches.iter().find(|p| p.top).expect("a top face");
        let highest = s.vertices.iter().map(|v| v.z).fold(f64::NEG_INFINITY, f64::max);
        assert!(
            (top.centroid.z - highest).abs() <= 1e-9 * highest.abs().max(1.0),
            "{}: top at {}",
            s.name,
            top.centroid.z
        );
        assert!(top.normal.z > 1.0 - 1e-9, "{}: top face normal {}", s.name, top.normal);
        // Contacts are seen from both sides, with the same area.
        for p in &s.patches {
            for &j in &p.partners {
                let (ab, ba) = (touching_area(surfaces, i, j), touching_area(surfaces, j, i));
                assert!(ba > 0.0, "{} touches {} but not the other way", s.name, surfaces[j].name);
                assert!((ab - ba).abs() <= 1e-9 * ab, "{} / {}: {ab} against {ba}", s.name, surfaces[j].name);
            }
        }
    }
}

#[test]
fn a_cube_on_a_slab_has_six_faces_and_one_contact() {
    let blocks = Blocks::from_meshes(
        vec![
            boxed("slab", DVec3::new(-1.0, -1.0, -1.0), DVec3::new(2.0, 2.0, 0.0)),
            boxed("cube", DVec3::ZERO, DVec3::ONE),
        ],
        None,
    )
    .expect("blocks");
    let surfaces = blocks.surfaces(&Fixed::List(vec!["slab".into()])).expect("surfaces");
    assert!(surfaces[0].fixed && !surfaces[1].fixed);
    let cube = &surfaces[1];
    assert_eq!(cube.patches.len(), 6);
    let contact: Vec<_> = cube.patches.iter().filter(|p| !p.partners.is_empty()).collect();
    assert_eq!(contact.len(), 1);
    assert_eq!(contact[0].partners, vec![0]);
    assert!((contact[0].normal - DVec3::NEG_Z).length() < 1e-12 && (contact[0].area - 1.0).abs() < 1e-12);
    let top = cube.patches.iter().find(|p| p.top).expect("a top face");
    assert!((top.centroid - DVec3::new(0.5, 0.5, 1.0)).length() < 1e-12);
    // The slab's top face touches the cube on part of it: the whole face is the patch.
    let slab_contact: Vec<_> = surfaces[0].patches.iter().filter(|p| p.partners == vec![1]).collect();
    assert_eq!(slab_contact.len(), 1);
    assert!((slab_contact[0].area - 9.0).abs() < 1e-12);
}

#[test]
fn generated_assemblies_pair_every_interface() {
    for name in ["hex-quad-hex", "pent-quad-pent", "pa3d"] {
        let (mut assembly, _) = preset::generate(name, &Params::new(), Control::default()).expect(name);
        assembly.set_grid(3, 3).expect("3x3");
        let blocks = Blocks::from_assembly(&assembly).expect("blocks");
        let surfaces = blocks.surfaces(&Fixed::Ring).expect("surfaces");
        assert_eq!(surfaces.len(), blocks.names().len());
        assert!(surfaces.iter().any(|s| s.fixed) && surfaces.iter().any(|s| !s.fixed));
        check_patches(&surfaces);
        // A free tile is surrounded: its interfaces are all inside the grid.
        let tiles = assembly.tiles.len();
        for s in surfaces.iter().filter(|s| !s.fixed) {
            let free_area: f64 = s.patches.iter().filter(|p| p.partners.is_empty()).map(|p| p.area).sum();
            let total: f64 = s.patches.iter().map(|p| p.area).sum();
            assert!(free_area < total, "{name} {}", s.name);
        }
        assert_eq!(surfaces.iter().filter(|s| !s.fixed).count(), tiles, "{name}: the central cell is free");
    }
}

#[test]
fn named_fixed_blocks_must_exist() {
    let blocks = Blocks::from_meshes(vec![boxed("a", DVec3::ZERO, DVec3::ONE)], None).expect("blocks");
    let err = blocks.surfaces(&Fixed::List(vec!["b".into()])).expect_err("an error").to_string();
    assert!(err.contains('b'), "{err}");
    assert!(blocks.surfaces(&Fixed::Ring).is_err());
}
