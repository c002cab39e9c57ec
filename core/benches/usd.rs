//! Criterion benches of the USD export (issue 6: export time and file size of an 8x8
//! assembly as usda and usdc, with and without instancing), beside OBJ of the same tiles.
//! Run: `cargo bench -p tessera-core --features usd --ignore-rust-version --bench usd`;
//! file sizes are printed once per case before the timings.
#![allow(missing_docs)] // criterion_group! defines an undocumented public function

use std::hint::black_box;
use std::io::Write;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use tessera_core::export;
use tessera_core::export::usd::{self, Layout, Origin, UsdOptions};
use tessera_core::job::Control;
use tessera_core::preset::{self, Params};

fn export_8x8(c: &mut Criterion) {
    let mut group = c.benchmark_group("usd_export_8x8");
    group.sample_size(10);
    for name in ["hex-quad-hex", "scutoid"] {
        let (mut assembly, recipe) =
            preset::generate(name, &Params::new(), Control::default()).expect("preset");
        assembly.set_grid(8, 8).expect("8x8 fits the budget");
        let shapes = assembly.shape_classes().classes.len();
        let placed = assembly.placed_tiles();
        let dir = tempfile::tempdir().expect("temp dir");
        let obj = dir.path().join("tiles.obj");
        export::write_meshes(&obj, &placed).expect("obj");
        let obj_size = std::fs::metadata(&obj).expect("obj written").len();
        eprintln!("{name} 8x8: {} tiles, {shapes} shapes; obj {obj_size} bytes", placed.len());
        group.bench_function(BenchmarkId::new("obj", name), |b| {
            b.iter(|| export::write_meshes(black_box(&obj), black_box(&placed)).expect("obj"))
        });
        for layout in Layout::ALL {
            for extension in ["usda", "usdc"] {
                let options =
                    UsdOptions { layout, origin: Origin::Preset(recipe.clone()), ..UsdOptions::default() };
                let path = dir.path().join(format!("tiles.{extension}"));
                usd::write(&path, &assembly, &options).expect("usd");
                let size = std::fs::metadata(&path).expect("usd written").len();
                eprintln!("{name} 8x8: {extension} {} {size} bytes", layout.name());
                let id = BenchmarkId::new(format!("{extension}-{}", layout.name()), name);
                group.bench_function(id, |b| {
                    b.iter(|| usd::write(black_box(&path), black_box(&assembly), &options).expect("usd"))
                });
            }
        }
        std::io::stderr().flush().ok();
    }
    group.finish();
}

criterion_group!(benches, export_8x8);
criterion_main!(benches);
