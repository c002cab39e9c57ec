//! The interlocking analysis on small assemblies a user could bring, with an oracle where one
//! is known.
//!
//! - **Boxes** (first byte even): 1-8 axis-aligned boxes on a 3 x 3 x 3 lattice of unit cells,
//!   some cells merged into longer bars, some fixed. A stack of boxes never interlocks while a
//!   free box has nothing (fixed or free) above its footprint: it lifts off. The analysis must
//!   agree, give a witness that penetrates no contact, and list every block as fixed or free.
//! - **OBJ text** (first byte odd): the rest is an OBJ file read by `Blocks::from_obj`: a named
//!   error, or an analysis whose verdict and witness agree.
#![no_main]

use glam::DVec3;
use libfuzzer_sys::fuzz_target;
use tessera_core::analysis::blocks::{Blocks, MeshBlock};
use tessera_core::analysis::interlock::{analyse_blocks, Analysis, Fixed, Options};
use tessera_core::job::Control;
use tessera_core::Error;

/// Verdict, frame and witness agree with each other.
fn consistent(blocks: &Blocks, analysis: &Analysis) {
    let mut names: Vec<&String> = analysis.fixed.iter().chain(&analysis.free).collect();
    names.sort();
    let mut all: Vec<&String> = blocks.names().iter().collect();
    all.sort();
    assert_eq!(names, all, "every block is fixed or free, once");
    assert_eq!(analysis.interlocked, analysis.witness.is_none(), "a witness exactly when not interlocked");
    if let Some(w) = &analysis.witness {
        assert!(!w.moving.is_empty(), "a witness moves something");
        assert!(w.penetration.is_finite() && w.penetration <= 1e-6, "the witness penetrates: {}", w.penetration);
        for m in &w.moving {
            assert!(analysis.free.contains(&m.tile), "a fixed tile moves: {}", m.tile);
        }
    }
    assert!(analysis.max_opening.is_finite() && analysis.max_opening >= 0.0, "{}", analysis.max_opening);
    assert!(analysis.sliding_margin.is_finite() && analysis.sliding_margin >= 0.0, "{}", analysis.sliding_margin);
}

fn boxes(data: &[u8]) {
    // Each box: a cell (27), a length 1-2 along an axis, fixed or not.
    let mut occupied = [[[false; 3]; 3]; 3];
    let mut blocks = Vec::new();
    let mut footprints = Vec::new();
    let mut fixed = Vec::new();
    for (k, chunk) in data.chunks_exact(2).take(8).enumerate() {
        let cell = usize::from(chunk[0]) % 27;
        let (x, y, z) = (cell % 3, cell / 3 % 3, cell / 9);
        let axis = usize::from(chunk[1] >> 1) % 4; // 3: a unit cube
        let mut hi = [x + 1, y + 1, z + 1];
        if axis < 3 && hi[axis] < 3 {
            hi[axis] += 1;
        }
        let lo = [x, y, z];
        let cells: Vec<[usize; 3]> = (lo[0]..hi[0])
            .flat_map(|i| (lo[1]..hi[1]).flat_map(move |j| (lo[2]..hi[2]).map(move |l| [i, j, l])))
            .collect();
        if cells.iter().any(|c| occupied[c[0]][c[1]][c[2]]) {
            continue;
        }
        for c in &cells {
            occupied[c[0]][c[1]][c[2]] = true;
        }
        let name = format!("b{k}");
        if chunk[1] & 1 == 1 {
            fixed.push(name.clone());
        }
        let to = |v: [usize; 3]| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
        blocks.push(MeshBlock::cuboid(name, to(lo), to(hi)));
        footprints.push((lo, hi, chunk[1] & 1 == 1));
    }
    if blocks.is_empty() || fixed.is_empty() {
        return;
    }
    let built = match Blocks::from_meshes(blocks, None) {
        Ok(b) => b,
        Err(e) => panic!("boxes on a lattice are valid blocks: {e}"),
    };
    let options = Options { fixed: Fixed::List(fixed), single: data.len() % 2 == 0 };
    match analyse_blocks(&built, &options, Control::default()) {
        Ok(analysis) => {
            consistent(&built, &analysis);
            // Oracle: a free box with nothing above its footprint lifts off.
            let lifts = footprints.iter().any(|&(lo, hi, is_fixed)| {
                !is_fixed
                    && !footprints.iter().any(|&(l2, h2, _)| {
                        l2[2] >= hi[2] && l2[0] < hi[0] && lo[0] < h2[0] && l2[1] < hi[1] && lo[1] < h2[1]
                    })
            });
            if lifts {
                assert!(!analysis.interlocked, "a free box with nothing above it was called interlocked");
            }
        }
        Err(e) => named(e),
    }
}

/// Every error but an engine invariant failure (`Error::Geometry`) is a named answer.
fn named(e: Error) {
    if let Error::Geometry(reason) = e {
        panic!("engine failure: {reason}");
    }
}

fn obj_text(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = std::env::temp_dir().join(format!("tessera-fuzz-{}.obj", std::process::id()));
    std::fs::write(&path, text).expect("write the temporary OBJ");
    let built = Blocks::from_obj(&path, None);
    let Ok(built) = built else { return };
    for fixed in [Fixed::Boundary, Fixed::List(built.names().iter().take(1).cloned().collect())] {
        match analyse_blocks(&built, &Options { fixed, single: true }, Control::default()) {
            Ok(analysis) => consistent(&built, &analysis),
            Err(e) => named(e),
        }
    }
}

fuzz_target!(|data: &[u8]| {
    match data.split_first() {
        Some((mode, rest)) if mode % 2 == 0 => boxes(rest),
        Some((_, rest)) => obj_text(rest),
        None => {}
    }
});
