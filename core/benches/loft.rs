//! Criterion benches of the loft engine (issue: layers/s and tiles/s on 1, 16, 64, 256 sites;
//! the kernel against spade's raw triangulation of the same layers; 8x8 at tolerance 1e-3;
//! random sets of 100 and 1000 sites drifting 0.35 of the spacing at tolerance 1e-3 against
//! one spade triangulation of the same sites, and 10 000 with `TESSERA_BENCH_10K=1`).
// criterion_group! generates an undocumented function.
#![allow(missing_docs)]
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec2;
use spade::{DelaunayTriangulation, Point2, Triangulation};
use tessera_core::input::ControlCurve;
use tessera_core::Domain;
use tessera_core::{
    job::Control,
    loft::{build, LoftOptions},
};

/// The hex-quad-hex curves of docs/presets.md (`n` per row, `rows` rows, spacing 1, T = 1), or
/// one sheared line for a single site.
fn hex_quad_hex(n: usize, rows: usize) -> (Domain, Vec<ControlCurve>) {
    if n * rows == 1 {
        let d = Domain::new(1.0, 1.0, 1.0).expect("domain");
        return (d, vec![ControlCurve::line(DVec2::new(0.3, 0.4), DVec2::new(0.8, 0.4), 1.0)]);
    }
    let h = 3f64.sqrt() / 2.0;
    let d = Domain::new(n as f64, rows as f64 * h, 1.0).expect("domain");
    let mut curves = Vec::new();
    for r in 0..rows {
        for i in 0..n {
            let (x0, dx) = if r % 2 == 0 { (i as f64, 0.5) } else { (i as f64 + 0.5, -0.5) };
            let y = r as f64 * h;
            curves.push(ControlCurve::line(DVec2::new(x0, y), DVec2::new(x0 + dx, y), 1.0));
        }
    }
    (d, curves)
}

/// spade alone on the same layers: the images a periodic triangulation needs (3x3 copies).
fn spade_layers(domain: &Domain, curves: &[ControlCurve], layers: &[f64]) -> usize {
    let mut faces = 0;
    for &z in layers {
        let mut pts = Vec::with_capacity(curves.len() * 9);
        for c in curves {
            let p = c.eval(z, domain.thickness());
            for b in -1..=1 {
                for a in -1..=1 {
                    let q = p + domain.lattice(a, b);
                    pts.push(Point2::new(q.x, q.y));
                }
            }
        }
        let t = DelaunayTriangulation::<Point2<f64>>::bulk_load(pts).expect("spade");
        faces += t.num_inner_faces();
    }
    faces
}

fn sizes(c: &mut Criterion) {
    let mut group = c.benchmark_group("hex-quad-hex");
    group.sample_size(10);
    for (n, rows) in [(1, 1), (4, 4), (8, 8), (16, 16)] {
        let (domain, curves) = hex_quad_hex(n, rows);
        let options = LoftOptions::default();
        let asm = build(domain, &curves, &options, Control::default()).expect("builds");
        let sites = curves.len();
        println!("hex-quad-hex {sites} sites: {} layers, {} events", asm.layers.len(), asm.events.len());
        group.throughput(Throughput::Elements(sites as u64));
        group.bench_with_input(BenchmarkId::new("kernel (tiles)", sites), &curves, |b, curves| {
            b.iter(|| build(domain, black_box(curves), &options, Control::default()).expect("builds"))
        });
        group.throughput(Throughput::Elements(asm.layers.len() as u64));
        group.bench_with_input(BenchmarkId::new("kernel (layers)", sites), &curves, |b, curves| {
            b.iter(|| build(domain, black_box(curves), &options, Control::default()).expect("builds"))
        });
        group.bench_with_input(BenchmarkId::new("spade raw (layers)", sites), &curves, |b, curves| {
            b.iter(|| spade_layers(&domain, black_box(curves), &asm.layers))
        });
    }
    group.finish();
}

fn goal_8x8(c: &mut Criterion) {
    let (domain, curves) = hex_quad_hex(8, 8);
    let options = LoftOptions { tolerance: Some(1e-3), ..LoftOptions::default() };
    c.bench_function("hex-quad-hex 8x8 tolerance 1e-3", |b| {
        b.iter(|| build(domain, black_box(&curves), &options, Control::default()).expect("builds"))
    });
}

fn scaling_layers(c: &mut Criterion) {
    let mut group = c.benchmark_group("scaling: initial layers (8x8 sites)");
    group.sample_size(10);
    let (domain, curves) = hex_quad_hex(8, 8);
    for layers in [4, 16, 64, 256] {
        let options = LoftOptions { min_layers: layers, ..LoftOptions::default() };
        group.throughput(Throughput::Elements(layers as u64));
        group.bench_with_input(BenchmarkId::from_parameter(layers), &options, |b, options| {
            b.iter(|| build(domain, black_box(&curves), options, Control::default()).expect("builds"))
        });
    }
    group.finish();
}

/// `n` random linear curves in the unit domain, each drifting 0.35 of the mean spacing in a
/// random direction (issue 12's random sets; a fixed seed).
fn random_set(n: usize, seed: u64) -> (Domain, Vec<ControlCurve>) {
    let mut state = seed;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let d = Domain::new(1.0, 1.0, 1.0).expect("domain");
    let drift = 0.35 * (1.0 / n as f64).sqrt();
    let curves = (0..n)
        .map(|_| {
            let p = DVec2::new(next(), next());
            let a = std::f64::consts::TAU * next();
            ControlCurve::line(p, p + drift * DVec2::new(a.cos(), a.sin()), 1.0)
        })
        .collect();
    (d, curves)
}

/// One spade triangulation of the sites at `z = 0` with the 3x3 images a periodic one needs.
fn spade_once(domain: &Domain, curves: &[ControlCurve]) -> usize {
    spade_layers(domain, curves, &[0.0])
}

fn random_sets(c: &mut Criterion) {
    let mut group = c.benchmark_group("random sets, drift 0.35, tolerance 1e-3");
    group.sample_size(10);
    let mut sizes = vec![100, 1000];
    if std::env::var_os("TESSERA_BENCH_10K").is_some() {
        sizes.push(10_000);
    }
    for n in sizes {
        let (domain, curves) = random_set(n, 0x5eed + n as u64);
        let options = LoftOptions { tolerance: Some(1e-3), ..LoftOptions::default() };
        let asm = build(domain, &curves, &options, Control::default()).expect("builds");
        println!(
            "random {n} sites: {} events, {} layers, {} triangles (n + events = {})",
            asm.events.len(),
            asm.layers.len(),
            asm.triangle_count(),
            n + asm.events.len()
        );
        group.bench_with_input(BenchmarkId::new("kernel", n), &curves, |b, curves| {
            b.iter(|| build(domain, black_box(curves), &options, Control::default()).expect("builds"))
        });
        group.bench_with_input(BenchmarkId::new("spade, one layer", n), &curves, |b, curves| {
            b.iter(|| spade_once(&domain, black_box(curves)))
        });
    }
    group.finish();
}

criterion_group!(benches, sizes, goal_8x8, scaling_layers, random_sets);
criterion_main!(benches);
