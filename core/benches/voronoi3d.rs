//! Benchmark of the periodic 3D Voronoi engine and the GAT pipeline (a plain binary, no
//! criterion: `scripts/bench_voropp.sh` drives it against voro++ on the same points).
//!
//! ```text
//! cargo bench -p tessera-core --bench voronoi3d -- --points PTS.txt --size L [--threads N] [--repeat R]
//! cargo bench -p tessera-core --bench voronoi3d -- --pa3d     # pa3d time as the spacing shrinks
//! cargo bench -p tessera-core --bench voronoi3d               # 100k random points, 1 and 2 threads
//! ```
//!
//! Cells are computed with their face polygons extracted (vertex positions, per-face vertex
//! lists and neighbours, as `voro++ -c "%v %n %t %P"` has them) and reduced to totals, so the
//! numbers measure the engine, not a file format.
use std::time::Instant;

use glam::DVec3;
use tessera_core::gat::voronoi::{self, VoronoiBox};
use tessera_core::job::Control;
use tessera_core::preset::{self, Params};

fn arg(args: &[String], key: &str) -> Option<String> {
    args.iter().position(|a| a == key).and_then(|i| args.get(i + 1).cloned())
}

fn random_points(n: usize, l: f64) -> Vec<DVec3> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * l
    };
    (0..n).map(|_| DVec3::new(next(), next(), next())).collect()
}

/// Seconds for one diagram of `points` on `threads` threads, and the totals (volume, face
/// vertex references) that prove the work was done.
fn time_diagram(points: &[DVec3], l: f64, threads: usize, repeat: usize) -> (f64, f64, usize) {
    let vbox = VoronoiBox::new(DVec3::splat(l), true).expect("box");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    let mut best = f64::INFINITY;
    let mut totals = (0.0, 0);
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let (wrapped, _) = voronoi::wrap_points(points, &vbox).expect("points in the box");
        let cells = pool
            .install(|| {
                voronoi::map_cells(&wrapped, &vbox, Control::default(), |_, c| {
                    (c.volume(), c.face_vertices.len() + c.vertices.len())
                })
            })
            .expect("diagram");
        let volume: f64 = cells.iter().map(|c| c.0).sum();
        let refs: usize = cells.iter().map(|c| c.1).sum();
        best = best.min(start.elapsed().as_secs_f64());
        totals = (volume, refs);
    }
    (best, totals.0, totals.1)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let threads: usize = arg(&args, "--threads").and_then(|t| t.parse().ok()).unwrap_or(1);
    let repeat: usize = arg(&args, "--repeat").and_then(|t| t.parse().ok()).unwrap_or(1);
    if let Some(path) = arg(&args, "--points") {
        let l: f64 = arg(&args, "--size").and_then(|t| t.parse().ok()).expect("--size L");
        let start = Instant::now();
        let text = std::fs::read_to_string(&path).expect("points file");
        let points = voronoi::parse_points(&text).expect("points");
        let read = start.elapsed().as_secs_f64();
        let (secs, volume, refs) = time_diagram(&points, l, threads, repeat);
        println!(
            "tessera n={} threads={threads} read_s={read:.3} cells_s={secs:.3} total_s={:.3} cells_per_s={:.0} volume_err={:.1e} refs={refs}",
            points.len(),
            read + secs,
            points.len() as f64 / secs,
            (volume - l * l * l).abs() / (l * l * l)
        );
        return;
    }
    if args.iter().any(|a| a == "--pa3d") {
        // nx = 1: the 2 x 2 plain-weave domain (4 tiles) that a 7x7 grid repeats; nx = 4: a
        // domain of 8 x 8 crossings computed as a whole (the nearest periodic size to 7 x 7).
        for nx in [1.0, 4.0] {
            for spacing in [0.1, 0.05, 0.025, 0.0125, 0.00625] {
                let p: Params = [("spacing", spacing), ("nx", nx), ("ny", nx)]
                    .into_iter()
                    .map(|(k, v)| (k.to_string(), v))
                    .collect();
                let start = Instant::now();
                let (mut a, _) = preset::generate("pa3d", &p, Control::default()).expect("pa3d");
                if nx == 1.0 {
                    a.set_grid(7, 7).expect("7x7");
                    let _ = a.placed_tiles();
                }
                let secs = start.elapsed().as_secs_f64();
                let tris: usize = a.tiles.iter().map(|t| t.triangles.len()).sum();
                println!(
                    "pa3d crossings={}x{} spacing={spacing} 1/h={:.0} tiles={} triangles={tris} seconds={secs:.3}",
                    2 * nx as usize,
                    2 * nx as usize,
                    1.0 / spacing,
                    a.tiles.len()
                );
            }
        }
        return;
    }
    let n = 100_000;
    let l = (n as f64).cbrt();
    let points = random_points(n, l);
    for t in [1, 2] {
        let (secs, volume, _) = time_diagram(&points, l, t, 3);
        println!(
            "random n={n} threads={t} seconds={secs:.3} cells_per_s={:.0} volume_err={:.1e}",
            n as f64 / secs,
            (volume - l * l * l).abs() / (l * l * l)
        );
    }
}
