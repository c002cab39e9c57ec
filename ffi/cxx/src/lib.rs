//! `tessera-cxx`: the C++ API of `tessera-core` through [`cxx`].
//!
//! It only converts: C++ arguments (preset names and parameters, control curves as flat
//! `x, y, z` arrays, sites JSON) into the kernel's inputs, and the kernel's results into
//! shared structs and flat `rust::Vec` arrays. Every bridged function runs the kernel
//! inside [`std::panic::catch_unwind`], so no panic crosses the boundary: kernel errors and
//! caught panics alike come back as `Err`, which `cxx` throws as `rust::Error` (its
//! `what()` is the kernel's message, naming the offending item).
//!
//! C++ sees namespace `tessera` in the generated header
//! `target/cxxbridge/tessera-cxx/src/lib.rs.h`; README.md ("C++") has the build line.
#![deny(clippy::all)]
#![warn(missing_docs)]

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use glam::DVec3;
use tessera_core::export::{self, ExportOptions, Units};
use tessera_core::input::Interpolation;
use tessera_core::job::Control;
use tessera_core::preset;
use tessera_core::shell::{map_assembly, ShellAssembly};
use tessera_core::{CurveSet, Design, Error, Neighbor, Source, Tile};

/// The types and functions C++ sees (namespace `tessera`). The only unsafe code of the
/// crate is what `cxx` generates here.
#[allow(unsafe_code)]
#[cxx::bridge(namespace = "tessera")]
pub mod ffi {
    /// One parameter of a preset.
    #[derive(Clone, Debug)]
    pub struct ParamSpec {
        /// Name, as given to `generate`.
        pub key: String,
        /// Value when not given.
        pub default_value: f64,
        /// Smallest allowed value.
        pub min: f64,
        /// Largest allowed value.
        pub max: f64,
        /// Whether the value must be a whole number.
        pub integer: bool,
        /// The spin-box step: 2 for a count that must be even, 1 for other integers, 0 for reals.
        pub step: f64,
        /// What the parameter does, one line.
        pub doc: String,
    }

    /// A preset of the kernel's registry.
    #[derive(Clone, Debug)]
    pub struct PresetSpec {
        /// Name, as given to `generate`.
        pub name: String,
        /// What it reproduces (thesis section), one paragraph.
        pub description: String,
        /// Whether the result fills space (false e.g. for `metamaterial`).
        pub tiling: bool,
        /// The preset's own parameters first, then `tolerance` and `layers`.
        pub params: Vec<ParamSpec>,
    }

    /// A parameter value given to `generate`.
    #[derive(Clone, Debug)]
    pub struct Param {
        /// Parameter name (see `PresetSpec::params`).
        pub key: String,
        /// Its value (whole for integer parameters).
        pub value: f64,
    }

    /// A control curve: points `x0, y0, z0, x1, y1, z1, ...` with z strictly increasing
    /// from 0 to T.
    #[derive(Clone, Debug)]
    pub struct Curve {
        /// Flat `x, y, z` triples, at least two points.
        pub points: Vec<f64>,
    }

    /// Options of `from_curves`.
    #[derive(Clone, Debug)]
    pub struct CurveOptions {
        /// Largest distance between a Voronoi vertex path and its chord (domain units);
        /// `0` for the kernel's default (1e-3 times the mean site spacing).
        pub tolerance: f64,
        /// Initial uniform layers (>= 1; 4 is the kernel's default).
        pub layers: u32,
        /// Join the points by Hermite (Catmull-Rom in z) instead of straight segments.
        pub hermite: bool,
    }

    /// The invariants of one tile mesh.
    #[derive(Clone, Copy, Debug)]
    pub struct MeshCheck {
        /// Every edge used by exactly two triangles, once in each direction.
        pub closed: bool,
        /// Closed, and the triangles around every vertex form one disc.
        pub manifold: bool,
        /// Positive signed volume.
        pub outward: bool,
        /// Enclosed volume.
        pub volume: f64,
        /// Surface area.
        pub area: f64,
        /// Connected components.
        pub components: usize,
    }

    /// A height where the Delaunay structure changes (thesis 3.2.3.2).
    #[derive(Clone, Debug)]
    pub struct TopologyEvent {
        /// Height of the event layer.
        pub z: f64,
        /// Number of co-circular sites there.
        pub valence: usize,
        /// The co-circular sites.
        pub sites: Vec<usize>,
    }

    /// One placed tile of the grid.
    #[derive(Clone, Debug)]
    pub struct Instance {
        /// Index of the tile in the domain.
        pub tile: usize,
        /// Grid cell x.
        pub gx: usize,
        /// Grid cell y.
        pub gy: usize,
        /// Translation `(gx W, gy H, 0)`, x.
        pub tx: f64,
        /// Translation y.
        pub ty: f64,
        /// Translation z.
        pub tz: f64,
        /// Export name: `tile_<i>` for one domain, `tile_<i>_<gx>_<gy>` in a grid.
        pub name: String,
    }

    /// A member of a congruence class: `p_member = M p_prototype` (homogeneous, column
    /// vectors).
    #[derive(Clone, Debug)]
    pub struct ShapeMember {
        /// Index of the member tile.
        pub tile: usize,
        /// `M`, 4 x 4 row-major (`matrix[4 * row + column]`).
        pub matrix: [f64; 16],
        /// Whether `M` reverses orientation (a mirror image: determinant -1).
        pub mirror: bool,
    }

    /// What `write_voronoi_cells` wrote.
    #[derive(Clone, Copy, Debug)]
    pub struct CellsWritten {
        /// Cells, one per point.
        pub cells: usize,
        /// Sum of the cell volumes (the box's volume, up to rounding).
        pub volume: f64,
    }

    /// Tiles congruent to one prototype (mirror images included): instance the prototype.
    #[derive(Clone, Debug)]
    pub struct ShapeClass {
        /// Index of the tile whose mesh is the prototype.
        pub prototype: usize,
        /// Every member, the prototype included (with the identity).
        pub members: Vec<ShapeMember>,
    }

    extern "Rust" {
        /// The tiles of one periodic domain repeated `nx x ny` times.
        type Assembly;
        /// Worker threads, cancellation and progress of kernel calls; one job may be
        /// cancelled or polled from another thread while a call runs with it.
        type Job;

        /// A job with `threads` worker threads (0: one per core); the result does not
        /// depend on it. Throws for more than 1024 threads.
        fn new_job(threads: usize) -> Result<Box<Job>>;
        /// Ask the calls running with this job to stop: they throw "cancelled". A cancelled
        /// job stays cancelled.
        fn cancel(self: &Job);
        /// Whether `cancel` was called.
        fn cancelled(self: &Job) -> bool;
        /// Fraction done (0..1, non-decreasing) of the calls made with this job.
        fn progress(self: &Job) -> f64;

        /// Every preset of the kernel, in its stable order (never hard-code the names).
        fn presets() -> Result<Vec<PresetSpec>>;
        /// Build preset `name` with `params` (the rest at their defaults), repeated
        /// `nx x ny` times.
        fn generate(name: &str, params: &[Param], nx: usize, ny: usize) -> Result<Box<Assembly>>;
        /// `generate` with the threads and cancellation of `job`.
        fn generate_job(
            name: &str,
            params: &[Param],
            nx: usize,
            ny: usize,
            job: &Job,
        ) -> Result<Box<Assembly>>;
        /// A Delaunay Loft of control curves in the periodic domain `w x h x t`.
        fn from_curves(
            curves: &[Curve],
            w: f64,
            h: f64,
            t: f64,
            options: &CurveOptions,
            nx: usize,
            ny: usize,
        ) -> Result<Box<Assembly>>;
        /// `from_curves` with the threads and cancellation of `job`.
        #[allow(clippy::too_many_arguments)]
        fn from_curves_job(
            curves: &[Curve],
            w: f64,
            h: f64,
            t: f64,
            options: &CurveOptions,
            nx: usize,
            ny: usize,
            job: &Job,
        ) -> Result<Box<Assembly>>;
        /// Tiles from the kernel's sites JSON text (docs/cli.md, "Sites files"): control curves, a
        /// layer stack, skeletons or a weave.
        fn from_sites_json(json: &str, nx: usize, ny: usize) -> Result<Box<Assembly>>;
        /// `from_sites_json` with the threads and cancellation of `job`.
        fn from_sites_json_job(json: &str, nx: usize, ny: usize, job: &Job) -> Result<Box<Assembly>>;
        /// The 3D Voronoi cells of raw points (`x0 y0 z0 x1 y1 z1 ...`) in the box
        /// `domain = [W, H, T]`, periodic in x and y, and in z too when `periodic_z` (else
        /// walls at z = 0 and T), written to `path` (`.json` or `.npz`) exactly as
        /// `tessera voronoi` writes them (docs/cli.md); on `job`'s threads, the file the same
        /// for any number. Points outside the box are wrapped into it. Throws for a bad
        /// extension, box or point count, coincident points, a write error or a cancel; the
        /// file is then not there.
        fn write_voronoi_cells(
            path: &str,
            points: &[f64],
            domain: [f64; 3],
            periodic_z: bool,
            job: &Job,
        ) -> Result<CellsWritten>;

        /// `[W, H, T]` of the periodic domain.
        fn domain(self: &Assembly) -> [f64; 3];
        /// `[nx, ny]`.
        fn grid(self: &Assembly) -> [usize; 2];
        /// Repeat the domain `nx x ny` times; on error the assembly is unchanged.
        fn set_grid(self: &mut Assembly, nx: usize, ny: usize) -> Result<()>;
        /// Whether the tiles fill the domain (the preset's flag; true for curves).
        fn tiling(self: &Assembly) -> bool;
        /// Tiles of one domain.
        fn tile_count(self: &Assembly) -> usize;
        /// Triangles of the tiles of one domain.
        fn triangle_count(self: &Assembly) -> u64;
        /// Total volume of every placed tile.
        fn volume(self: &Assembly) -> f64;
        /// Vertices of tile `tile`: flat `x, y, z` triples (unwrapped coordinates).
        fn tile_vertices(self: &Assembly, tile: usize) -> Result<Vec<f64>>;
        /// Triangles of tile `tile`: flat vertex index triples, counter-clockwise from
        /// outside.
        fn tile_triangles(self: &Assembly, tile: usize) -> Result<Vec<u32>>;
        /// Per triangle `id, dx, dy, dz`: the tile behind the face and the lattice
        /// translation it is seen through; `id` is -1 on the bottom cap, -2 on the top.
        fn tile_neighbors(self: &Assembly, tile: usize) -> Result<Vec<i64>>;
        /// Feature edges of tile `tile`: flat vertex index pairs (smaller first, sorted), the
        /// outline to draw and the edges to shade sharp. Where two faces meet by neighbour,
        /// plus creases beyond 30 degrees for tiles that are not a loft's (whose twisted faces
        /// are smooth).
        fn tile_feature_edges(self: &Assembly, tile: usize) -> Result<Vec<u32>>;
        /// Volume of tile `tile`.
        fn tile_volume(self: &Assembly, tile: usize) -> Result<f64>;
        /// The mesh invariants of tile `tile`.
        fn tile_check(self: &Assembly, tile: usize) -> Result<MeshCheck>;
        /// Volume-weighted centroid of tile `tile`.
        fn tile_centroid(self: &Assembly, tile: usize) -> Result<[f64; 3]>;
        /// Congruence classes of the domain's tiles (for instancing one mesh per class).
        fn shape_classes(self: &Assembly) -> Result<Vec<ShapeClass>>;
        /// Topology events, by increasing height.
        fn events(self: &Assembly) -> Vec<TopologyEvent>;
        /// Every placed tile, cell by cell (x fastest), tile by tile within a cell.
        fn instances(self: &Assembly) -> Vec<Instance>;
        /// The validation report as JSON (the CLI's `--report`).
        fn report_json(self: &Assembly) -> Result<String>;
        /// Write every placed tile to `path` (.obj, .stl, .ply, .3mf) atomically, each tile
        /// shrunk by `clearance` (>= 0; 0 for none). On error nothing is left at `path`.
        fn export_to(self: &Assembly, path: &str, clearance: f64) -> Result<()>;
        /// `export_to` with the length of one model unit (`mm`, `cm`, `m`, `in`, `ft`): the 3MF
        /// model's unit and USD's metersPerUnit; .obj, .stl and .ply are written in millimetres.
        fn export_units(self: &Assembly, path: &str, clearance: f64, units: &str) -> Result<()>;

        /// An assembly mapped onto a curved shell (the CLI's `--shell`).
        type Shell;
        /// The assembly, with its grid, mapped onto the shell `spec` (`KIND:key=value,...`:
        /// `cylinder:radius=3,turn=full`, `sphere:radius=5,angle=60`, `saddle:a=4,b=4`,
        /// `torus:R=4,r=1.5`). Throws the kernel's shell error naming the key at fault.
        fn shell(self: &Assembly, spec: &str) -> Result<Box<Shell>>;
        /// The spec as the kernel reads it back.
        fn spec(self: &Shell) -> String;
        /// Mapped tiles (one per placed tile of the assembly).
        fn tile_count(self: &Shell) -> usize;
        /// Name of mapped tile `tile` (`tile_<i>_<gx>_<gy>`).
        fn tile_name(self: &Shell, tile: usize) -> Result<String>;
        /// Vertices of mapped tile `tile`: flat `x, y, z` triples.
        fn tile_vertices(self: &Shell, tile: usize) -> Result<Vec<f64>>;
        /// Triangles of mapped tile `tile`: flat vertex index triples, counter-clockwise
        /// from outside.
        fn tile_triangles(self: &Shell, tile: usize) -> Result<Vec<u32>>;
        /// Feature edges of mapped tile `tile`, as `Assembly::tile_feature_edges`.
        fn tile_feature_edges(self: &Shell, tile: usize) -> Result<Vec<u32>>;
        /// Total volume of the mapped tiles.
        fn volume(self: &Shell) -> f64;
        /// Triangles of all mapped tiles.
        fn triangle_count(self: &Shell) -> u64;
        /// The checks of the mapped tiles (the `shell` entry of the CLI's report) as JSON.
        fn report_json(self: &Shell) -> Result<String>;
        /// Write every mapped tile to `path` atomically, as the CLI's `generate --shell`.
        fn export_to(self: &Shell, path: &str, clearance: f64) -> Result<()>;
        /// `export_to` with the length of one model unit, as `Assembly::export_units`.
        fn export_units(self: &Shell, path: &str, clearance: f64, units: &str) -> Result<()>;
    }
}

/// A kernel shell (`tessera_core::shell::ShellAssembly`) and the recipe it came from.
pub struct Shell {
    core: ShellAssembly,
    origin: tessera_core::export::usd::Origin,
}

impl Shell {
    fn mesh(&self, tile: usize) -> Result<&Tile, Error> {
        self.core.tiles.get(tile).ok_or_else(|| {
            Error::Input(format!("tile {tile} is past the {} mapped tiles", self.core.tiles.len()))
        })
    }

    fn spec(&self) -> String {
        self.core.shell.to_string()
    }

    fn tile_count(&self) -> usize {
        self.core.tiles.len()
    }

    fn tile_name(&self, tile: usize) -> Result<String, Error> {
        guarded(|| {
            self.mesh(tile)?;
            Ok(self.core.names[tile].clone())
        })
    }

    fn tile_vertices(&self, tile: usize) -> Result<Vec<f64>, Error> {
        guarded(|| Ok(self.mesh(tile)?.vertices.iter().flat_map(|v| v.to_array()).collect()))
    }

    fn tile_triangles(&self, tile: usize) -> Result<Vec<u32>, Error> {
        guarded(|| Ok(self.mesh(tile)?.triangles.iter().flatten().copied().collect()))
    }

    fn tile_feature_edges(&self, tile: usize) -> Result<Vec<u32>, Error> {
        guarded(|| {
            Ok(self.mesh(tile)?.feature_edges(self.core.outline_crease).into_iter().flatten().collect())
        })
    }

    fn volume(&self) -> f64 {
        infallible(0.0, || self.core.volume())
    }

    fn triangle_count(&self) -> u64 {
        infallible(0, || self.core.triangle_count())
    }

    fn report_json(&self) -> Result<String, Error> {
        guarded(|| Ok(self.core.report().to_json()))
    }

    fn export_to(&self, path: &str, gap: f64) -> Result<(), Error> {
        guarded(|| {
            let options =
                ExportOptions { clearance: gap, origin: self.origin.clone(), ..ExportOptions::default() };
            export::export_shell(Path::new(path), &self.core, &options)
        })
    }

    fn export_units(&self, path: &str, gap: f64, units: &str) -> Result<(), Error> {
        guarded(|| {
            let options = ExportOptions {
                clearance: gap,
                origin: self.origin.clone(),
                units: Some(Units::from_name(units)?),
                ..ExportOptions::default()
            };
            export::export_shell(Path::new(path), &self.core, &options)
        })
    }
}

/// A kernel assembly with what the C++ side asks about it: what the kernel's `build` made.
pub struct Assembly {
    design: Design,
}

/// Worker threads, cancellation flag and progress of kernel calls (the kernel's own job
/// control, `tessera_core::job::Job`).
pub struct Job(tessera_core::job::Job);

fn new_job(threads: usize) -> Result<Box<Job>, Error> {
    guarded(|| Ok(Box::new(Job(tessera_core::job::Job::new(Some(threads))?))))
}

/// The job of the calls without one: the global pool, never cancelled.
fn default_job() -> Job {
    Job(tessera_core::job::Job::default())
}

impl Job {
    fn cancel(&self) {
        self.0.cancel();
    }

    fn cancelled(&self) -> bool {
        self.0.cancelled()
    }

    fn progress(&self) -> f64 {
        self.0.progress()
    }
}

/// Bit of the kernel's message returned for a panic caught at the boundary.
const PANIC_PREFIX: &str = "internal error (a bug, please report it): panic in tessera";

/// Run `job`, turning a panic into an error: nothing unwinds into C++.
fn guarded<T>(job: impl FnOnce() -> Result<T, Error>) -> Result<T, Error> {
    match catch_unwind(AssertUnwindSafe(job)) {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(Error::Geometry(format!("{PANIC_PREFIX}: {what}")))
        }
    }
}

/// Run an infallible `job` that must not unwind: a caught panic is logged and `fallback`
/// returned (the accessors below do no more than copy fields, so this never happens).
fn infallible<T>(fallback: T, job: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(job)).unwrap_or_else(|_| {
        eprintln!("{PANIC_PREFIX}: accessor");
        fallback
    })
}

fn presets() -> Result<Vec<ffi::PresetSpec>, Error> {
    guarded(|| {
        Ok(preset::presets()
            .into_iter()
            .map(|p| ffi::PresetSpec {
                name: p.name.into(),
                description: p.description.into(),
                tiling: p.tiling,
                params: p
                    .params
                    .iter()
                    .map(|q| ffi::ParamSpec {
                        key: q.key.into(),
                        default_value: q.default,
                        min: q.min,
                        max: q.max,
                        integer: q.integer,
                        step: q.step,
                        doc: q.doc.into(),
                    })
                    .collect(),
            })
            .collect())
    })
}

/// The kernel's `build` of `source` with `job`, as a boxed `Assembly`.
fn build(source: &Source, nx: usize, ny: usize, job: &Job) -> Result<Box<Assembly>, Error> {
    let design = job.0.run(|control| tessera_core::build(source, [nx, ny], control))?;
    Ok(Box::new(Assembly { design }))
}

fn generate(name: &str, params: &[ffi::Param], nx: usize, ny: usize) -> Result<Box<Assembly>, Error> {
    generate_job(name, params, nx, ny, &default_job())
}

fn generate_job(
    name: &str,
    params: &[ffi::Param],
    nx: usize,
    ny: usize,
    job: &Job,
) -> Result<Box<Assembly>, Error> {
    guarded(|| {
        let params = preset::params_from(name, params.iter().map(|p| (p.key.clone(), p.value)))?;
        build(&Source::Preset { name: name.into(), params }, nx, ny, job)
    })
}

fn from_curves(
    curves: &[ffi::Curve],
    w: f64,
    h: f64,
    t: f64,
    options: &ffi::CurveOptions,
    nx: usize,
    ny: usize,
) -> Result<Box<Assembly>, Error> {
    from_curves_job(curves, w, h, t, options, nx, ny, &default_job())
}

#[allow(clippy::too_many_arguments)]
fn from_curves_job(
    curves: &[ffi::Curve],
    w: f64,
    h: f64,
    t: f64,
    options: &ffi::CurveOptions,
    nx: usize,
    ny: usize,
    job: &Job,
) -> Result<Box<Assembly>, Error> {
    guarded(|| {
        let mut points = Vec::with_capacity(curves.len());
        for (index, curve) in curves.iter().enumerate() {
            if curve.points.len() % 3 != 0 {
                return Err(Error::Curve {
                    index,
                    reason: format!("{} numbers are not x, y, z triples", curve.points.len()),
                });
            }
            points.push(curve.points.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect());
        }
        let set = CurveSet {
            domain: [w, h, t],
            curves: points,
            interpolation: if options.hermite { Interpolation::Hermite } else { Interpolation::Linear },
            // 0 asks for the kernel's default.
            tolerance: (options.tolerance != 0.0).then_some(options.tolerance),
            layers: options.layers as usize,
        };
        build(&Source::Curves(set), nx, ny, job)
    })
}

fn from_sites_json(json: &str, nx: usize, ny: usize) -> Result<Box<Assembly>, Error> {
    from_sites_json_job(json, nx, ny, &default_job())
}

fn from_sites_json_job(json: &str, nx: usize, ny: usize, job: &Job) -> Result<Box<Assembly>, Error> {
    guarded(|| build(&Source::SitesJson(json.into()), nx, ny, job))
}

fn write_voronoi_cells(
    path: &str,
    points: &[f64],
    domain: [f64; 3],
    periodic_z: bool,
    job: &Job,
) -> Result<ffi::CellsWritten, Error> {
    use tessera_core::export::cells;
    use tessera_core::gat::voronoi::VoronoiBox;

    guarded(|| {
        let path = Path::new(path);
        cells::CellsFormat::of(path)?;
        if points.len() % 3 != 0 {
            return Err(Error::Input(format!(
                "{} point coordinates: give x, y, z for each point (a multiple of 3)",
                points.len()
            )));
        }
        let points: Vec<DVec3> = points.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])).collect();
        let vbox = VoronoiBox::new(DVec3::from_array(domain), periodic_z)?;
        let threads = job.0.threads();
        // The cells are computed on a pool of the job's threads, started here (not inside
        // another pool); the job's control reports progress and carries its cancel.
        job.0
            .run_here(|control| {
                let pool = tessera_core::job::pool(threads)?;
                cells::write_cells(path, &points, &vbox, &pool, control)
            })
            .map(|w| ffi::CellsWritten { cells: w.cells, volume: w.volume })
    })
}

impl Assembly {
    fn domain(&self) -> [f64; 3] {
        self.design.assembly.domain.size.to_array()
    }

    fn grid(&self) -> [usize; 2] {
        self.design.assembly.grid
    }

    fn set_grid(&mut self, nx: usize, ny: usize) -> Result<(), Error> {
        guarded(|| self.design.assembly.set_grid(nx, ny))
    }

    fn tiling(&self) -> bool {
        self.design.tiling
    }

    fn tile_count(&self) -> usize {
        self.design.assembly.tiles.len()
    }

    fn triangle_count(&self) -> u64 {
        infallible(0, || self.design.assembly.triangle_count())
    }

    fn volume(&self) -> f64 {
        infallible(f64::NAN, || self.design.assembly.volume())
    }

    /// Tile `index`, or an error naming it and the number of tiles.
    fn tile(&self, index: usize) -> Result<&Tile, Error> {
        self.design.assembly.tiles.get(index).ok_or_else(|| {
            Error::Input(format!(
                "tile {index} does not exist (the domain has {} tiles)",
                self.design.assembly.tiles.len()
            ))
        })
    }

    fn tile_vertices(&self, tile: usize) -> Result<Vec<f64>, Error> {
        guarded(|| Ok(self.tile(tile)?.vertices.iter().flat_map(|v| v.to_array()).collect()))
    }

    fn tile_triangles(&self, tile: usize) -> Result<Vec<u32>, Error> {
        guarded(|| Ok(self.tile(tile)?.triangles.iter().flatten().copied().collect()))
    }

    fn tile_neighbors(&self, tile: usize) -> Result<Vec<i64>, Error> {
        guarded(|| {
            Ok(self
                .tile(tile)?
                .neighbors
                .iter()
                .flat_map(|n| match *n {
                    Neighbor::Tile { id, offset: [dx, dy, dz] } => {
                        [id as i64, i64::from(dx), i64::from(dy), i64::from(dz)]
                    }
                    Neighbor::Bottom => [-1, 0, 0, 0],
                    Neighbor::Top => [-2, 0, 0, 0],
                })
                .collect())
        })
    }

    fn tile_feature_edges(&self, tile: usize) -> Result<Vec<u32>, Error> {
        guarded(|| {
            let crease = self.design.assembly.outline_crease();
            Ok(self.tile(tile)?.feature_edges(crease).into_iter().flatten().collect())
        })
    }

    fn tile_volume(&self, tile: usize) -> Result<f64, Error> {
        guarded(|| Ok(self.tile(tile)?.volume()))
    }

    fn tile_check(&self, tile: usize) -> Result<ffi::MeshCheck, Error> {
        guarded(|| {
            let c = self.tile(tile)?.check();
            Ok(ffi::MeshCheck {
                closed: c.closed,
                manifold: c.manifold,
                outward: c.outward,
                volume: c.volume,
                area: c.area,
                components: c.components,
            })
        })
    }

    fn tile_centroid(&self, tile: usize) -> Result<[f64; 3], Error> {
        guarded(|| Ok(self.tile(tile)?.centroid().to_array()))
    }

    fn shape_classes(&self) -> Result<Vec<ffi::ShapeClass>, Error> {
        guarded(|| {
            Ok(self
                .design
                .assembly
                .shape_classes()
                .classes
                .iter()
                .map(|c| ffi::ShapeClass {
                    prototype: c.prototype,
                    members: c
                        .members
                        .iter()
                        .map(|(tile, map)| {
                            let (r, t) = (map.rotation, map.translation);
                            let mut matrix = [0.0; 16];
                            for row in 0..3 {
                                for col in 0..3 {
                                    matrix[4 * row + col] = r.col(col)[row];
                                }
                                matrix[4 * row + 3] = t[row];
                            }
                            matrix[15] = 1.0;
                            ffi::ShapeMember { tile: *tile, matrix, mirror: map.is_mirror() }
                        })
                        .collect(),
                })
                .collect())
        })
    }

    fn events(&self) -> Vec<ffi::TopologyEvent> {
        infallible(Vec::new(), || {
            self.design
                .assembly
                .events
                .iter()
                .map(|e| ffi::TopologyEvent { z: e.z, valence: e.valence, sites: e.sites.clone() })
                .collect()
        })
    }

    fn instances(&self) -> Vec<ffi::Instance> {
        infallible(Vec::new(), || {
            self.design
                .assembly
                .instances()
                .iter()
                .map(|i| ffi::Instance {
                    tile: i.tile,
                    gx: i.cell[0],
                    gy: i.cell[1],
                    tx: i.translation.x,
                    ty: i.translation.y,
                    tz: i.translation.z,
                    name: self.design.assembly.instance_name(i),
                })
                .collect()
        })
    }

    fn report_json(&self) -> Result<String, Error> {
        guarded(|| Ok(self.design.report(0.0).to_json()))
    }

    fn shell(&self, spec: &str) -> Result<Box<Shell>, Error> {
        guarded(|| {
            let shell: tessera_core::shell::Shell = spec.parse()?;
            let core = map_assembly(&self.design.assembly, &shell, Control::default())?;
            Ok(Box::new(Shell { core, origin: self.design.origin.clone() }))
        })
    }

    fn export_to(&self, path: &str, gap: f64) -> Result<(), Error> {
        guarded(|| {
            let options = ExportOptions {
                clearance: gap,
                origin: self.design.origin.clone(),
                ..ExportOptions::default()
            };
            export::export(Path::new(path), &self.design.assembly, &options)
        })
    }

    fn export_units(&self, path: &str, gap: f64, units: &str) -> Result<(), Error> {
        guarded(|| {
            let options = ExportOptions {
                clearance: gap,
                origin: self.design.origin.clone(),
                units: Some(Units::from_name(units)?),
                ..ExportOptions::default()
            };
            export::export(Path::new(path), &self.design.assembly, &options)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_an_error() {
        let result: Result<(), Error> = guarded(|| panic!("boom"));
        let message = result.expect_err("the panic is caught").to_string();
        assert!(message.contains(PANIC_PREFIX) && message.contains("boom"), "{message}");
    }

    #[test]
    fn errors_name_the_item() {
        let message = generate("no-such-preset", &[], 1, 1).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(message.contains("no-such-preset"), "{message}");
        let curve = ffi::Curve { points: vec![0.0, 0.0, 0.0, 0.5] };
        let options = ffi::CurveOptions { tolerance: 0.0, layers: 4, hermite: false };
        let message = from_curves(&[curve], 1.0, 1.0, 1.0, &options, 1, 1)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(message.starts_with("curve 0"), "{message}");
    }
}
