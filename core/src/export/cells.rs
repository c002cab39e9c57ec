//! The 3D Voronoi cells of raw points written to a file: what `tessera voronoi` writes, in
//! the kernel so that every front end gets the same layout.
//!
//! Two formats, chosen by the destination's extension ([`CellsFormat::of`]):
//!
//! - **JSON** `{"domain", "periodic", "cells": [{"id", "volume", "neighbors", "faces":
//!   [{"neighbor", "image", "vertices"}]}]}`: a face's `neighbor` is a cell id, `"bottom"` or
//!   `"top"`; numbers are shortest round-trip decimals (they read back bit for bit).
//! - **NPZ** (NumPy arrays, [`super::npz`]): `volume` (n), `vertices` (V x 3),
//!   `vertex_offsets` (n + 1), `face_offsets` (n + 1), `face_vertex_offsets` (F + 1),
//!   `face_vertices` (rows of `vertices`, counter-clockwise from outside), `face_neighbor`
//!   (F: a cell id, `-1` the bottom wall, `-2` the top wall), `face_image` (F x 3), `domain`
//!   (3) and `periodic` (3 booleans).
//!
//! Cells are computed in batches of [`BATCH`] while the previous batch is written (peak memory
//! flat whatever the number of points), always atomically: the destination is complete or
//! untouched.

use std::io;
use std::path::Path;

use glam::DVec3;

use super::npz::{Dtype, NpzWriter};
use crate::error::{Error, Result};
use crate::gat::voronoi::{self, Cell, Diagram, FaceNeighbor, VoronoiBox};
use crate::job::Control;

/// Cells per batch (~6 kB of JSON per cell, three batches alive).
pub const BATCH: usize = 1 << 12;

/// The file formats of [`write_cells`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellsFormat {
    /// `.json`.
    Json,
    /// `.npz`.
    Npz,
}

impl CellsFormat {
    /// The format of `path` by its extension (any case). Errors: [`Error::Input`] naming the
    /// extensions there are.
    pub fn of(path: &Path) -> Result<CellsFormat> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("json") => Ok(CellsFormat::Json),
            Some("npz") => Ok(CellsFormat::Npz),
            _ => Err(Error::Input(format!(
                "{}: give an output ending in .json (text) or .npz (NumPy arrays)",
                path.display()
            ))),
        }
    }
}

/// What [`write_cells`] wrote.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellsWritten {
    /// Cells (one per point).
    pub cells: usize,
    /// Sum of the cell volumes (the box's volume, up to rounding).
    pub volume: f64,
}

/// The Voronoi cells of `points` in `domain` (points outside it are wrapped into its
/// periods) written to `dest` in the format of its extension, computed on `pool`; the file
/// does not depend on the pool's size. Progress and cancellation through `control`.
///
/// Errors: [`Error::Input`] for an unknown extension (before any work) or two points that
/// coincide, the errors of [`voronoi::wrap_points`], [`Error::Write`], [`Error::Cancelled`].
pub fn write_cells(
    dest: &Path,
    points: &[DVec3],
    domain: &VoronoiBox,
    pool: &rayon::ThreadPool,
    control: Control,
) -> Result<CellsWritten> {
    let format = CellsFormat::of(dest)?;
    let (wrapped, _) = voronoi::wrap_points(points, domain)?;
    let diagram = Diagram::new(&wrapped, domain);
    let n = wrapped.len();
    let mut failure: Option<Error> = None;
    let mut volume = 0.0;
    match format {
        CellsFormat::Npz => {
            let mut npz = NpzWriter::new(dest, &NPZ_ARRAYS)?;
            let mut bases = Bases::default();
            let started = start_npz(&mut npz, domain);
            let streamed = started.and_then(|()| {
                pipeline(
                    &diagram,
                    n,
                    pool,
                    control,
                    |_, c| c.clone(),
                    |batch| {
                        for c in &batch {
                            volume += c.volume();
                            push_npz(&mut npz, &mut bases, c)?;
                        }
                        Ok(())
                    },
                    &mut failure,
                )
            });
            if let Some(e) = failure {
                return Err(e);
            }
            streamed.map_err(|source| Error::Write { path: dest.to_path_buf(), source })?;
            npz.finish(control)?;
        }
        CellsFormat::Json => {
            let size = domain.size;
            let periodic = if domain.periodic_z { "xyz" } else { "xy" };
            let written = super::write_atomic(dest, |out| {
                write!(
                    out,
                    "{{\"domain\":[{:?},{:?},{:?}],\"periodic\":\"{periodic}\",\"cells\":[",
                    size.x, size.y, size.z
                )?;
                let mut first = true;
                pipeline(
                    &diagram,
                    n,
                    pool,
                    control,
                    |i, c| (c.volume(), cell_json(i, c)),
                    |batch| {
                        for (v, json) in &batch {
                            volume += v;
                            if !first {
                                out.write_all(b",\n")?;
                            }
                            first = false;
                            out.write_all(json.as_bytes())?;
                        }
                        Ok(())
                    },
                    &mut failure,
                )?;
                out.write_all(b"]}\n")
            });
            if let Some(e) = failure {
                return Err(e);
            }
            written?;
        }
    }
    Ok(CellsWritten { cells: n, volume })
}

// The NPZ arrays, in the order given to the writer.
const VOLUME: usize = 0;
const VERTEX_OFFSETS: usize = 1;
const VERTICES: usize = 2;
const FACE_OFFSETS: usize = 3;
const FACE_VERTEX_OFFSETS: usize = 4;
const FACE_VERTICES: usize = 5;
const NEIGHBOR: usize = 6;
const IMAGE: usize = 7;
const DOMAIN: usize = 8;
const PERIODIC: usize = 9;

const NPZ_ARRAYS: [(&str, Dtype, &[usize]); 10] = [
    ("volume", Dtype::F64, &[]),
    ("vertex_offsets", Dtype::I64, &[]),
    ("vertices", Dtype::F64, &[3]),
    ("face_offsets", Dtype::I64, &[]),
    ("face_vertex_offsets", Dtype::I64, &[]),
    ("face_vertices", Dtype::I64, &[]),
    ("face_neighbor", Dtype::I64, &[]),
    ("face_image", Dtype::I32, &[3]),
    ("domain", Dtype::F64, &[]),
    ("periodic", Dtype::Bool, &[]),
];

/// Rows written so far to the arrays that offsets point into.
#[derive(Default)]
struct Bases {
    vertices: i64,
    faces: i64,
    face_vertices: i64,
}

/// The offsets' leading zeros, the domain and the periodicity.
fn start_npz(npz: &mut NpzWriter, domain: &VoronoiBox) -> io::Result<()> {
    npz.i64s(VERTEX_OFFSETS, &[0])?;
    npz.i64s(FACE_OFFSETS, &[0])?;
    npz.i64s(FACE_VERTEX_OFFSETS, &[0])?;
    npz.f64s(DOMAIN, &domain.size.to_array())?;
    npz.bools(PERIODIC, &[true, true, domain.periodic_z])
}

/// One cell appended to the arrays.
fn push_npz(npz: &mut NpzWriter, bases: &mut Bases, c: &Cell) -> io::Result<()> {
    npz.f64s(VOLUME, &[c.volume()])?;
    let xyz: Vec<f64> = c.vertices.iter().flat_map(|p| p.to_array()).collect();
    npz.f64s(VERTICES, &xyz)?;
    let faces = c.face_count();
    let (mut global, mut ends, mut neighbors, mut images) =
        (Vec::new(), Vec::with_capacity(faces), Vec::with_capacity(faces), Vec::with_capacity(3 * faces));
    for k in 0..faces {
        let f = c.face(k);
        global.extend(f.iter().map(|&v| bases.vertices + v as i64));
        bases.face_vertices += f.len() as i64;
        ends.push(bases.face_vertices);
        let (neighbor, image) = match c.neighbors[k] {
            FaceNeighbor::Sample { index, image } => (index as i64, image),
            FaceNeighbor::Bottom => (-1, [0; 3]),
            FaceNeighbor::Top => (-2, [0; 3]),
        };
        neighbors.push(neighbor);
        images.extend(image);
    }
    npz.i64s(FACE_VERTICES, &global)?;
    npz.i64s(FACE_VERTEX_OFFSETS, &ends)?;
    npz.i64s(NEIGHBOR, &neighbors)?;
    npz.i32s(IMAGE, &images)?;
    bases.vertices += c.vertices.len() as i64;
    bases.faces += faces as i64;
    npz.i64s(VERTEX_OFFSETS, &[bases.vertices])?;
    npz.i64s(FACE_OFFSETS, &[bases.faces])
}

/// Cell `i` as a JSON object, numbers as shortest round-trip text (zmij, itoa: what
/// serde_json writes) straight into the string.
fn cell_json(i: usize, c: &Cell) -> String {
    let mut s = String::with_capacity(16384);
    let mut floats = zmij::Buffer::new();
    let mut ints = itoa::Buffer::new();
    let mut neighbors: Vec<u32> = c
        .neighbors
        .iter()
        .filter_map(|n| if let FaceNeighbor::Sample { index, .. } = n { Some(*index) } else { None })
        .collect();
    neighbors.sort_unstable();
    neighbors.dedup();
    s.push_str("{\"id\":");
    s.push_str(ints.format(i));
    s.push_str(",\"volume\":");
    s.push_str(floats.format(c.volume()));
    s.push_str(",\"neighbors\":[");
    for (k, n) in neighbors.iter().enumerate() {
        if k > 0 {
            s.push(',');
        }
        s.push_str(ints.format(*n));
    }
    s.push_str("],\"faces\":[");
    for k in 0..c.face_count() {
        if k > 0 {
            s.push(',');
        }
        let image = match c.neighbors[k] {
            FaceNeighbor::Sample { index, image } => {
                s.push_str("{\"neighbor\":");
                s.push_str(ints.format(index));
                image
            }
            FaceNeighbor::Bottom => {
                s.push_str("{\"neighbor\":\"bottom\"");
                [0; 3]
            }
            FaceNeighbor::Top => {
                s.push_str("{\"neighbor\":\"top\"");
                [0; 3]
            }
        };
        s.push_str(",\"image\":[");
        for (a, v) in image.iter().enumerate() {
            if a > 0 {
                s.push(',');
            }
            s.push_str(ints.format(*v));
        }
        s.push_str("],\"vertices\":[");
        for (m, &v) in c.face(k).iter().enumerate() {
            let p = c.vertices[v as usize];
            s.push_str(if m > 0 { ",[" } else { "[" });
            s.push_str(floats.format(p.x));
            s.push(',');
            s.push_str(floats.format(p.y));
            s.push(',');
            s.push_str(floats.format(p.z));
            s.push(']');
        }
        s.push_str("]}");
    }
    s.push_str("]}");
    s
}

/// The `n` cells of `diagram` in batches of [`BATCH`], mapped through `make` on `pool` while
/// `consume` takes the previous batch on this thread (at most three batches alive). A failed
/// batch is left in `failure` (and reported as an I/O error to stop the consumer's write); a
/// failed `consume` stops the producer.
fn pipeline<T: Send>(
    diagram: &Diagram<'_>,
    n: usize,
    pool: &rayon::ThreadPool,
    control: Control,
    make: impl Fn(usize, &Cell) -> T + Sync,
    mut consume: impl FnMut(Vec<T>) -> io::Result<()>,
    failure: &mut Option<Error>,
) -> io::Result<()> {
    let part = |start: usize, scaled: &(dyn Fn(f64) + Sync)| {
        let part = Control { cancel: control.cancel, progress: Some(scaled) };
        diagram.map_range(start..start + BATCH, part, &make)
    };
    let fraction = |start: usize| (start as f64 / n as f64, ((start + BATCH) as f64 / n as f64).min(1.0));
    if pool.current_thread_index().is_some() {
        // Called from a worker of `pool` itself: a producer thread would wait for a worker
        // that is waiting for it, so the batches are made and consumed in turn here.
        for start in (0..n).step_by(BATCH) {
            let (lo, hi) = fraction(start);
            match part(start, &|f: f64| control.report(lo + f * (hi - lo))) {
                Ok(b) => consume(b)?,
                Err(e) => {
                    *failure = Some(e);
                    return Err(io::Error::other("the diagram failed"));
                }
            }
        }
        return Ok(());
    }
    std::thread::scope(|scope| {
        let (send, receive) = std::sync::mpsc::sync_channel(1);
        let part = &part;
        scope.spawn(move || {
            for start in (0..n).step_by(BATCH) {
                let (lo, hi) = fraction(start);
                // The batch's own fractions, as fractions of the whole job.
                let scaled = |f: f64| control.report(lo + f * (hi - lo));
                let batch = pool.install(|| part(start, &scaled));
                let failed = batch.is_err();
                // The consumer hung up (a write failed): stop.
                if send.send(batch).is_err() || failed {
                    break;
                }
            }
        });
        for batch in receive {
            match batch {
                Ok(b) => consume(b)?,
                Err(e) => {
                    *failure = Some(e);
                    return Err(io::Error::other("the diagram failed"));
                }
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;
    use std::sync::atomic::AtomicBool;

    fn random_points(n: usize) -> Vec<DVec3> {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n).map(|_| DVec3::new(next(), next(), next())).collect()
    }

    fn member(path: &Path, name: &str) -> Vec<u8> {
        let mut zip = zip::ZipArchive::new(std::fs::File::open(path).expect("npz")).expect("zip");
        let mut bytes = Vec::new();
        // The ZIP reader checks each member's CRC-32 at its end.
        zip.by_name(&format!("{name}.npy")).expect("member").read_to_end(&mut bytes).expect("read");
        let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        bytes[10 + len..].to_vec()
    }

    fn i64s(b: &[u8]) -> Vec<i64> {
        b.chunks(8).map(|c| i64::from_le_bytes(c.try_into().expect("8"))).collect()
    }

    /// More cells than a batch: the offsets run on across batches, the volumes are the JSON
    /// output's, and the bytes do not depend on the thread count.
    #[test]
    fn cells_across_batches_are_the_same_in_both_formats_for_any_thread_count() {
        let dir = tempfile::tempdir().expect("temp dir");
        let points = random_points(BATCH + 904);
        let domain = VoronoiBox::new(DVec3::ONE, false).expect("box");
        let mut archives = Vec::new();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
            let dest = dir.path().join(format!("c{threads}.npz"));
            let written = write_cells(&dest, &points, &domain, &pool, Control::default()).expect("npz");
            assert_eq!(written.cells, points.len());
            assert!((written.volume - 1.0).abs() < 1e-12, "{}", written.volume);
            archives.push(std::fs::read(&dest).expect("written"));
            let json = dir.path().join(format!("c{threads}.json"));
            write_cells(&json, &points, &domain, &pool, Control::default()).expect("json");
        }
        assert!(archives[0] == archives[1], "the archive depends on the thread count");
        assert_eq!(
            std::fs::read(dir.path().join("c1.json")).expect("json"),
            std::fs::read(dir.path().join("c2.json")).expect("json")
        );
        let dest = dir.path().join("c1.npz");
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("c1.json")).expect("json")).expect("parse");
        let cells = json["cells"].as_array().expect("cells");
        let volume: Vec<f64> =
            member(&dest, "volume").chunks(8).map(|c| f64::from_le_bytes(c.try_into().expect("8"))).collect();
        let face_offsets = i64s(&member(&dest, "face_offsets"));
        let vertex_offsets = i64s(&member(&dest, "vertex_offsets"));
        let face_vertices = i64s(&member(&dest, "face_vertices"));
        let face_vertex_offsets = i64s(&member(&dest, "face_vertex_offsets"));
        assert_eq!(volume.len(), cells.len());
        for (i, cell) in cells.iter().enumerate() {
            assert_eq!(cell["volume"].as_f64(), Some(volume[i]), "cell {i}");
            let faces = cell["faces"].as_array().expect("faces");
            assert_eq!(face_offsets[i + 1] - face_offsets[i], faces.len() as i64, "cell {i}");
            // Every face of cell i refers to cell i's vertices only.
            let (f0, f1) = (face_offsets[i] as usize, face_offsets[i + 1] as usize);
            let refs = &face_vertices[face_vertex_offsets[f0] as usize..face_vertex_offsets[f1] as usize];
            assert!(refs.iter().all(|v| (vertex_offsets[i]..vertex_offsets[i + 1]).contains(v)), "cell {i}");
        }
        assert_eq!(*face_vertex_offsets.last().expect("offsets") as usize, face_vertices.len());
    }

    /// A damaged byte of the data is caught by the checksum the archive carries (so reading
    /// an archive back checks the CRC-32 taken while its arrays were streamed).
    #[test]
    fn the_archive_carries_the_checksums_of_its_arrays() {
        let dir = tempfile::tempdir().expect("temp dir");
        let dest = dir.path().join("c.npz");
        let domain = VoronoiBox::new(DVec3::ONE, true).expect("box");
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
        write_cells(&dest, &random_points(50), &domain, &pool, Control::default()).expect("npz");
        let mut bytes = std::fs::read(&dest).expect("written");
        // The first array's first value: just past the local header (30 + 10 + 20 bytes for
        // "volume.npy") and the 128-byte .npy header.
        assert_eq!(&bytes[60..66], b"\x93NUMPY");
        bytes[60 + 128] ^= 1;
        std::fs::write(&dest, &bytes).expect("damaged");
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&dest).expect("npz")).expect("zip");
        let mut data = Vec::new();
        let read = zip.by_name("volume.npy").expect("member").read_to_end(&mut data);
        assert!(read.is_err(), "a damaged archive read back without a checksum error");
    }

    /// Called from a worker of its own pool (as a job run by `job::Job::run` would), with a
    /// single worker: no producer thread waits for a worker that waits for it.
    #[test]
    fn a_write_from_inside_its_own_pool_finishes() {
        let dir = tempfile::tempdir().expect("temp dir");
        let domain = VoronoiBox::new(DVec3::ONE, false).expect("box");
        let points = random_points(BATCH + 10);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
        let inside = dir.path().join("inside.npz");
        let written = pool.install(|| write_cells(&inside, &points, &domain, &pool, Control::default()));
        assert_eq!(written.expect("written").cells, points.len());
        let outside = dir.path().join("outside.npz");
        write_cells(&outside, &points, &domain, &pool, Control::default()).expect("written");
        assert!(std::fs::read(&inside).expect("inside") == std::fs::read(&outside).expect("outside"));
    }

    #[test]
    fn a_cancelled_or_refused_write_leaves_no_file() {
        let dir = tempfile::tempdir().expect("temp dir");
        let domain = VoronoiBox::new(DVec3::ONE, false).expect("box");
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
        let stop = AtomicBool::new(true);
        let control = Control { cancel: Some(&stop), progress: None };
        let points = random_points(3 * BATCH);
        for name in ["c.npz", "c.json"] {
            let result = write_cells(&dir.path().join(name), &points, &domain, &pool, control);
            assert!(matches!(result, Err(Error::Cancelled)), "{name}: {result:?}");
        }
        let result = write_cells(&dir.path().join("c.csv"), &points, &domain, &pool, Control::default());
        assert!(matches!(result, Err(Error::Input(m)) if m.contains(".npz")), "csv");
        let coincident = [DVec3::splat(0.5), DVec3::splat(0.5)];
        let result = write_cells(&dir.path().join("d.npz"), &coincident, &domain, &pool, Control::default());
        assert!(matches!(result, Err(Error::Input(_))), "coincident: {result:?}");
        assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0, "a file was left");
    }
}
