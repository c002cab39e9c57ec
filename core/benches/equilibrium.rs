//! Criterion benches of the equilibrium analysis (issue 14: solve time for 3x3, 7x7 and 15x15
//! assemblies of hex-quad-hex and pa2d; goal 7x7 < 0.5 s), the normal-equations method
//! against clarabel's general solver on the same blocks in the same run (the ratio is the
//! figure). Blocks and contacts are built once per size, outside the timing; weight only, the
//! outer ring of cells fixed.
// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use tessera_core::analysis::blocks::Blocks;
use tessera_core::analysis::equilibrium::{analyse_blocks, analyse_blocks_with_clarabel, Options};
use tessera_core::job::Control;
use tessera_core::{build, Source};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("equilibrium");
    group.sample_size(10);
    let options = Options::default();
    for preset in ["hex-quad-hex", "pa2d"] {
        for grid in [3, 7, 15] {
            let assembly =
                build(&Source::preset(preset), [grid, grid], Control::default()).expect("build").assembly;
            let blocks = Blocks::from_assembly(&assembly).expect("blocks");
            group.throughput(Throughput::Elements(blocks.names().len() as u64));
            let size = format!("{grid}x{grid}");
            group.bench_with_input(
                BenchmarkId::new(format!("{preset}/normal-equations"), &size),
                &blocks,
                |b, k| {
                    b.iter(|| black_box(analyse_blocks(k, &options, Control::default()).expect("analysis")))
                },
            );
            // clarabel at 15x15 takes minutes and gigabytes per run: 3x3 and 7x7 only.
            if grid <= 7 {
                group.bench_with_input(
                    BenchmarkId::new(format!("{preset}/clarabel"), &size),
                    &blocks,
                    |b, k| {
                        b.iter(|| {
                            black_box(
                                analyse_blocks_with_clarabel(k, &options, Control::default())
                                    .expect("analysis"),
                            )
                        })
                    },
                );
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
