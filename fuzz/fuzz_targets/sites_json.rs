//! Sites files through the one kernel entry point (parse, validate, build a 1 x 1 grid):
//! either a named error, or a design whose tiles are closed, manifold and outward. Seed the
//! corpus with the shipped sites files (examples/*.json, tests/data/*.json) so the mutations
//! start from valid input.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tessera_core::job::Control;
use tessera_core::{build, Source};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(design) = build(&Source::SitesJson(text.to_string()), [1, 1], Control::default()) else { return };
    for (i, tile) in design.assembly.tiles.iter().enumerate() {
        let c = tile.check();
        assert!(c.closed && c.manifold && c.outward, "tile {i}: {c:?}");
    }
});
