//! The kernel's time for a preset, without Python: the baseline of `ffi/python/bench.py`.
//!
//! `cargo run --release -p tessera-python --example kernel -- PRESET RUNS [key=value]...`
//! prints one JSON line `{"preset", "runs", "median_s", "min_s", "tiles", "triangles"}`.

use std::time::Instant;

use tessera_core::job::Control;
use tessera_core::preset::{self, Params};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "hex-quad-hex".into());
    let runs: usize = args.next().map_or(Ok(20), |r| r.parse())?;
    let mut params = Params::new();
    for setting in args {
        let (key, value) = setting.split_once('=').ok_or("settings are key=value")?;
        params.insert(key.to_string(), value.parse()?);
    }
    // Warm up (thread pool, allocator), as bench.py does on the Python side.
    for _ in 0..2 {
        preset::generate(&name, &params, Control::default())?;
    }
    let mut times = Vec::with_capacity(runs);
    let mut shape = (0, 0);
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        let (assembly, _) = preset::generate(&name, &params, Control::default())?;
        times.push(start.elapsed().as_secs_f64());
        shape = (assembly.tiles.len(), assembly.triangle_count());
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"preset\": {name:?}, \"runs\": {}, \"median_s\": {}, \"min_s\": {}, \"tiles\": {}, \"triangles\": {}}}",
        times.len(),
        times[times.len() / 2],
        times[0],
        shape.0,
        shape.1
    );
    Ok(())
}
