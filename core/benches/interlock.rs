//! Criterion benches of the interlocking analysis (issue 7: solve time for 3x3, 7x7 and
//! 15x15 assemblies; goal 7x7 < 200 ms). The assembly is generated once per size, outside the
//! timing; the analysis runs with the outer ring of cells fixed.
// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use tessera_core::analysis::interlock::{analyse, Fixed, Options};
use tessera_core::job::Control;
use tessera_core::preset::{self, Params};
use tessera_core::Assembly;

/// hex-quad-hex with `n` sites per row and `rows` rows per domain, repeated `grid x grid`.
fn hex_quad_hex(n: f64, rows: f64, grid: usize) -> Assembly {
    let params: Params = [("n".to_string(), n), ("rows".to_string(), rows)].into_iter().collect();
    let (mut assembly, _) = preset::generate("hex-quad-hex", &params, Control::default()).expect("preset");
    assembly.set_grid(grid, grid).expect("grid");
    assembly
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("interlock");
    group.sample_size(10);
    // The smallest hex-quad-hex domain (2 x 2 sites): 4 tiles per grid cell.
    for grid in [3, 7, 15] {
        let assembly = hex_quad_hex(2.0, 2.0, grid);
        let tiles = assembly.instances().len() as u64;
        group.throughput(Throughput::Elements(tiles));
        for (label, single) in [("global", false), ("global+single", true)] {
            let options = Options { fixed: Fixed::Ring, single };
            group.bench_with_input(
                BenchmarkId::new(format!("hqh-2x2/{label}"), format!("{grid}x{grid}")),
                &assembly,
                |b, a| b.iter(|| black_box(analyse(a, &options, Control::default()).expect("analysis"))),
            );
        }
    }
    // The default domain (4 x 4 sites): 16 tiles per grid cell.
    for grid in [3, 7] {
        let assembly = hex_quad_hex(4.0, 4.0, grid);
        group.throughput(Throughput::Elements(assembly.instances().len() as u64));
        let options = Options { fixed: Fixed::Ring, single: true };
        group.bench_with_input(
            BenchmarkId::new("hqh-4x4/global+single", format!("{grid}x{grid}")),
            &assembly,
            |b, a| b.iter(|| black_box(analyse(a, &options, Control::default()).expect("analysis"))),
        );
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
