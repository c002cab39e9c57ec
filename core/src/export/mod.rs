//! Exporters: named tile meshes to OBJ, binary STL, PLY and 3MF (one object per tile, for
//! printing), and assemblies to USD ([`usd`]: prototypes and instances), always written
//! atomically so that a failed export never leaves a partial file.

pub mod cells;
pub mod npz;
mod obj;
mod ply;
mod stl;
mod threemf;
pub mod usd;

use std::borrow::Cow;
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};

use crate::error::{Error, Result};
use crate::job::Control;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::shell::ShellAssembly;
use crate::tiles::{clearance, Assembly, Tile};
use usd::{Layout, Origin, UsdOptions};

/// The length one model unit stands for: the USD stage's `metersPerUnit`, the 3MF model's
/// `unit`; OBJ, STL and PLY carry no unit and are written in millimetres, the unit slicers
/// and CAD tools read them in, so a file of any format has the same size in the world.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Units {
    /// 1 unit = 1 mm (`metersPerUnit = 0.001`), the unit of 3D printing and CAD.
    #[default]
    Millimetres,
    /// 1 unit = 1 cm (`metersPerUnit = 0.01`), the USD default.
    Centimetres,
    /// 1 unit = 1 m (`metersPerUnit = 1`).
    Metres,
    /// 1 unit = 1 inch (`metersPerUnit = 0.0254`).
    Inches,
    /// 1 unit = 1 foot (`metersPerUnit = 0.3048`).
    Feet,
}

impl Units {
    /// Every unit, in the order of [`Units::NAMES`].
    pub const ALL: [Units; 5] =
        [Units::Millimetres, Units::Centimetres, Units::Metres, Units::Inches, Units::Feet];

    /// The short names accepted by [`Units::from_name`] (`mm`, `cm`, `m`, `in`, `ft`).
    pub const NAMES: [&'static str; 5] = ["mm", "cm", "m", "in", "ft"];

    /// The stage's `metersPerUnit` for this unit.
    pub fn meters_per_unit(self) -> f64 {
        match self {
            Units::Millimetres => 0.001,
            Units::Centimetres => 0.01,
            Units::Metres => 1.0,
            Units::Inches => 0.0254,
            Units::Feet => 0.3048,
        }
    }

    /// Millimetres in one unit: the factor OBJ, STL and PLY coordinates are multiplied by.
    pub fn millimetres_per_unit(self) -> f64 {
        match self {
            Units::Millimetres => 1.0,
            Units::Centimetres => 10.0,
            Units::Metres => 1000.0,
            Units::Inches => 25.4,
            Units::Feet => 304.8,
        }
    }

    /// The 3MF model's `unit` attribute for this unit (3MF Core 1.x: `millimeter`,
    /// `centimeter`, `meter`, `inch`, `foot`).
    pub fn three_mf_name(self) -> &'static str {
        match self {
            Units::Millimetres => "millimeter",
            Units::Centimetres => "centimeter",
            Units::Metres => "meter",
            Units::Inches => "inch",
            Units::Feet => "foot",
        }
    }

    /// The short name (`mm`, `cm`, `m`, `in`, `ft`).
    pub fn name(self) -> &'static str {
        Units::NAMES[self as usize]
    }

    /// The unit of a short name, or [`Error::Input`] listing the known ones.
    pub fn from_name(name: &str) -> Result<Units> {
        Units::NAMES.iter().position(|n| n.eq_ignore_ascii_case(name)).map(|i| Units::ALL[i]).ok_or_else(
            || Error::Input(format!("unknown units '{name}' (expected one of {})", Units::NAMES.join(" "))),
        )
    }
}

/// A mesh file format, chosen by the extension of the output path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Wavefront OBJ (text): one `o` object per mesh.
    Obj,
    /// Binary STL: every mesh in one triangle soup.
    Stl,
    /// Binary little-endian PLY, with the mesh index of every face.
    Ply,
    /// 3D Manufacturing Format: one object and one build item per mesh.
    ThreeMf,
    /// USD text layer (see [`usd`]).
    Usda,
    /// USD binary crate layer (see [`usd`]).
    Usdc,
}

impl Format {
    /// The format of `path`'s extension (`.obj`, `.stl`, `.ply`, `.3mf`, `.usda`, `.usdc`, any
    /// case).
    pub fn from_path(path: &Path) -> Result<Format> {
        let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("obj") => Ok(Format::Obj),
            Some("stl") => Ok(Format::Stl),
            Some("ply") => Ok(Format::Ply),
            Some("3mf") => Ok(Format::ThreeMf),
            Some("usda") => Ok(Format::Usda),
            Some("usdc") => Ok(Format::Usdc),
            _ => Err(Error::Format(path.to_path_buf())),
        }
    }
}

/// How [`export`] writes an assembly: the one set of export options of every front end.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExportOptions {
    /// Shrink every tile by this gap between neighbours first (0: none; printing clearance).
    pub clearance: f64,
    /// USD only: how tiles are placed (default: a PointInstancer).
    pub usd_layout: Option<Layout>,
    /// The length of one model unit (default: millimetres): USD's `metersPerUnit`, 3MF's
    /// `unit`; OBJ, STL and PLY are written in millimetres (coordinates scaled by
    /// [`Units::millimetres_per_unit`]).
    pub units: Option<Units>,
    /// USD only: the recipe recorded in the file.
    pub origin: Origin,
    /// USD only: a clearance the assembly's tiles were already shrunk by, recorded with
    /// `clearance` in the file.
    pub shrunk_by: f64,
}

impl ExportOptions {
    /// Check the options against `path` before any work (front ends call it before a long
    /// job): a known extension, a finite clearance `>= 0`, USD options only for USD paths and
    /// a build that can write USD. Returns the format.
    pub fn check(&self, path: &Path) -> Result<Format> {
        let format = Format::from_path(path)?;
        clearance::check_gap(self.clearance)?;
        if usd::is_usd(format) {
            usd::available()?;
        } else if self.usd_layout.is_some() {
            return Err(Error::Input(format!(
                "the USD layout (usd_layout, --usd-layout) applies to .usda / .usdc outputs, not {}",
                path.display()
            )));
        }
        Ok(format)
    }

    /// The USD exporter's options: defaults filled in, the clearance recorded as the gap the
    /// tiles were already shrunk by plus the one applied now.
    fn usd(&self) -> UsdOptions {
        UsdOptions {
            units: self.units.unwrap_or_default(),
            layout: self.usd_layout.unwrap_or_default(),
            origin: self.origin.clone(),
            clearance: self.shrunk_by + self.clearance,
        }
    }
}

/// Write every placed tile of `assembly` to `path`, format by extension, atomically: meshes
/// (OBJ, STL, PLY, 3MF: one object per placed tile, named as [`Assembly::instance_name`]) or
/// a USD stage (one prototype per unique shape, instanced). Tiles are shrunk by
/// `options.clearance` first. On error nothing is left at `path`.
pub fn export(path: &Path, assembly: &Assembly, options: &ExportOptions) -> Result<()> {
    export_with(path, assembly, options, Control::default())
}

/// [`export`], reporting the fraction of the meshes written to `control` (a USD stage: when
/// it is encoded and when it is written).
pub fn export_with(
    path: &Path,
    assembly: &Assembly,
    options: &ExportOptions,
    control: Control,
) -> Result<()> {
    let format = options.check(path)?;
    let gap = options.clearance;
    let shrunk = if gap > 0.0 { Some(clearance::shrink_assembly(assembly, gap)?) } else { None };
    let assembly = shrunk.as_ref().unwrap_or(assembly);
    if usd::is_usd(format) {
        control.report(0.0);
        usd::write(path, assembly, &options.usd())?;
        control.report(1.0);
        Ok(())
    } else {
        write_meshes_with(path, &assembly.placed_tiles(), options.units.unwrap_or_default(), control)
    }
}

/// Write every mapped tile of a shell to `path`, as [`export`] does for an assembly: meshes
/// one object per tile, or a USD stage with one prototype per unique mapped shape (rows the
/// shell repeats share one). Tiles are shrunk by `options.clearance` first, one shrink per
/// unique shape ([`clearance::shrink_classes`]).
pub fn export_shell(path: &Path, shell: &ShellAssembly, options: &ExportOptions) -> Result<()> {
    export_shell_with(path, shell, options, Control::default())
}

/// [`export_shell`], reporting the fraction of the meshes written to `control`.
pub fn export_shell_with(
    path: &Path,
    shell: &ShellAssembly,
    options: &ExportOptions,
    control: Control,
) -> Result<()> {
    let format = options.check(path)?;
    let gap = options.clearance;
    let shrunk;
    let shell = if gap > 0.0 {
        let names = &shell.names;
        let (tiles, shapes) = clearance::shrink_classes(
            &shell.tiles,
            shell.shape_classes(),
            gap,
            shell.congruence_tolerance(),
            |k| names.get(k).cloned().unwrap_or_else(|| format!("tile {k}")),
        )?;
        shrunk = shell.with_tiles(tiles, shapes);
        &shrunk
    } else {
        shell
    };
    if usd::is_usd(format) {
        let bytes = usd::shell_to_bytes(format, shell, &options.usd())?;
        write_atomic(path, |out| out.write_all(&bytes))
    } else {
        write_meshes_with(path, &shell.placed_tiles(), options.units.unwrap_or_default(), control)
    }
}

/// Write named meshes to `path` in the format of its extension, atomically.
///
/// The meshes are validated first (indices in range, finite coordinates, and the limits of
/// the format), so a bad mesh is reported as [`Error::Input`] naming it and no file is made.
/// USD paths get a flat stage, one Mesh per entry; [`usd::write`] instances an assembly.
pub fn write_meshes(path: &Path, meshes: &[(String, Tile)]) -> Result<()> {
    write_meshes_in(path, meshes, Units::Millimetres)
}

/// [`write_meshes`] with the length of one model unit: recorded in a 3MF package (its
/// `unit`) and a USD stage (`metersPerUnit`); OBJ, STL and PLY coordinates are converted to
/// millimetres, so every format gives the part the same size.
pub fn write_meshes_in(path: &Path, meshes: &[(String, Tile)], units: Units) -> Result<()> {
    write_meshes_with(path, meshes, units, Control::default())
}

/// [`write_meshes_in`], reporting the fraction of the meshes written to `control`.
pub fn write_meshes_with(
    path: &Path,
    meshes: &[(String, Tile)],
    units: Units,
    control: Control,
) -> Result<()> {
    let format = Format::from_path(path)?;
    let factor = match format {
        Format::Obj | Format::Stl | Format::Ply => units.millimetres_per_unit(),
        Format::ThreeMf | Format::Usda | Format::Usdc => 1.0,
    };
    // The meshes as given first (indices, finite coordinates): a bad mesh is named as the
    // user made it; then the converted coordinates against the format's range.
    validate(format, meshes)?;
    let scaled: Cow<[(String, Tile)]> = if factor == 1.0 {
        Cow::Borrowed(meshes)
    } else {
        let scaled: Vec<(String, Tile)> =
            meshes.par_iter().map(|(name, tile)| (name.clone(), tile.scaled(factor))).collect();
        validate(format, &scaled).map_err(|e| match e {
            Error::Input(reason) => {
                Error::Input(format!("{reason} after converting {} to millimetres (x{factor})", units.name()))
            }
            other => other,
        })?;
        Cow::Owned(scaled)
    };
    let meshes = &*scaled;
    if usd::is_usd(format) {
        return usd::write_meshes(path, format, meshes, units);
    }
    write_atomic(path, |out| match format {
        Format::Obj => obj::write(out, meshes, units, control),
        Format::Stl => stl::write(out, meshes, units, control),
        Format::Ply => ply::write(out, meshes, units, control),
        Format::ThreeMf => threemf::write(out, meshes, units, control),
        Format::Usda | Format::Usdc => Err(io::Error::other("USD layers are encoded by export::usd")),
    })
}

/// The flag [`watch_interrupt`] hands over: once it is set, every write in progress fails,
/// and so does every later one.
static INTERRUPT: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Make every write in progress fail once `flag` is set (and every later one), so that its
/// temporary file is removed and its destination left as it was. The CLI sets the flag from
/// its SIGINT, SIGTERM and SIGHUP handlers. The first flag given stays.
pub fn watch_interrupt(flag: Arc<AtomicBool>) {
    let _ = INTERRUPT.set(flag);
}

fn interrupted() -> bool {
    INTERRUPT.get().is_some_and(|f| f.load(Ordering::Relaxed))
}

/// A writer that fails once the [`watch_interrupt`] flag is set.
pub(crate) struct Interruptible<W>(W);

impl<W: Write> Write for Interruptible<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if interrupted() {
            // Not `ErrorKind::Interrupted`: `write_all` would retry that forever.
            return Err(io::Error::other("interrupted by a signal"));
        }
        self.0.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}

impl<W: Seek> Seek for Interruptible<W> {
    fn seek(&mut self, position: io::SeekFrom) -> io::Result<u64> {
        self.0.seek(position)
    }
}

/// The I/O error with what it means for the user: a full disk, a file-size limit, a quota.
fn explain(e: io::Error) -> io::Error {
    let hint = match e.kind() {
        io::ErrorKind::StorageFull => "the disk is full",
        io::ErrorKind::FileTooLarge => "the file-size limit (ulimit -f) was reached",
        io::ErrorKind::QuotaExceeded => "the disk quota is exceeded",
        _ => return e,
    };
    io::Error::new(e.kind(), format!("{e}: {hint}; nothing was written"))
}

/// Bytes buffered between writes to the file (large files in few system calls).
const WRITE_BUFFER: usize = 1 << 20;

/// Write through a temporary file in the same directory, fsync, rename over `path`; on any
/// error remove the temporary and return [`Error::Write`]: never a partial file.
///
/// A file already at `path` stays untouched unless the whole write succeeds. Temporary files
/// of `path` that a killed process left behind are removed first
/// ([`remove_stale_temporaries`]).
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<()> {
    write_atomic_seekable(path, |out| write(out))
}

/// [`write_atomic`] for formats that seek back (a ZIP's sizes and central directory).
pub(crate) fn write_atomic_seekable(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<Interruptible<File>>) -> io::Result<()>,
) -> Result<()> {
    let fail = |source: io::Error| Error::Write { path: path.to_path_buf(), source: explain(source) };
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    remove_stale_temporaries(path);
    let (temp, file) = create_temp(dir, path).map_err(fail)?;
    let temp = TempFile(Some(temp));
    let mut out = BufWriter::with_capacity(WRITE_BUFFER, Interruptible(file));
    write(&mut out).map_err(fail)?;
    let Interruptible(file) = out.into_inner().map_err(|e| fail(e.into_error()))?;
    file.sync_all().map_err(fail)?;
    drop(file);
    temp.persist(path).map_err(fail)?;
    sync_dir(dir);
    Ok(())
}

/// A scratch file next to a destination, for outputs assembled from parts (named like
/// [`write_atomic`]'s temporaries, so the leftovers of a killed run are removed by the next
/// write to the destination), removed when dropped.
pub(crate) struct Scratch {
    temp: TempFile,
    out: BufWriter<Interruptible<File>>,
}

impl Scratch {
    /// A new scratch file of `dest`. Errors: [`Error::Write`] naming `dest`.
    pub(crate) fn new(dest: &Path) -> Result<Scratch> {
        let dir = match dest.parent() {
            Some(dir) if !dir.as_os_str().is_empty() => dir,
            _ => Path::new("."),
        };
        let (temp, file) = create_temp(dir, dest)
            .map_err(|source| Error::Write { path: dest.to_path_buf(), source: explain(source) })?;
        Ok(Scratch {
            temp: TempFile(Some(temp)),
            out: BufWriter::with_capacity(WRITE_BUFFER, Interruptible(file)),
        })
    }

    /// The writer of the scratch file.
    pub(crate) fn writer(&mut self) -> &mut impl Write {
        &mut self.out
    }

    /// Flush, then a reader from the start of what was written.
    pub(crate) fn reader(&mut self) -> io::Result<File> {
        self.out.flush()?;
        let path = self.temp.0.as_ref().ok_or_else(|| io::Error::other("the scratch file is gone"))?;
        File::open(path)
    }
}

/// A temporary file that is removed when dropped, unless it was renamed into place.
struct TempFile(Option<PathBuf>);

impl TempFile {
    /// Rename over `path`; on failure the temporary is still removed by `drop`.
    fn persist(mut self, path: &Path) -> io::Result<()> {
        if let Some(temp) = &self.0 {
            std::fs::rename(temp, path)?;
        }
        self.0 = None;
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if let Some(temp) = self.0.take() {
            // Best effort: the write error that got us here is the one worth reporting.
            let _ = std::fs::remove_file(temp);
        }
    }
}

/// Create `.<name>.<pid>-<n>.tmp` next to `path`, never reusing an existing file.
fn create_temp(dir: &Path, path: &Path) -> io::Result<(PathBuf, File)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path does not name a file"))?;
    let name = name.to_string_lossy();
    let mut last = None;
    for _ in 0..64 {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp = dir.join(format!(".{name}.{}-{n}.tmp", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Ok(file) => return Ok((temp, file)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| io::Error::other("no free temporary file name")))
}

/// The process that made a temporary file of `dest`, from its name: `.<name>.<pid>-<n>.tmp`
/// ([`write_atomic`]), `.<name>.tessera-<pid>.<ext>` (the CLI's staged outputs) or a
/// temporary of that (`..<name>.tessera-<pid>.<ext>.<pid>-<n>.tmp`).
fn temporary_owner(file: &str, name: &str) -> Option<u32> {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let rest = file.strip_prefix('.')?;
    let rest = rest.strip_prefix('.').filter(|r| r.starts_with(name)).unwrap_or(rest);
    let rest = rest.strip_prefix(name)?.strip_prefix('.')?;
    if let Some(staged) = rest.strip_prefix("tessera-") {
        let (pid, tail) = staged.split_once('.')?;
        return digits(pid).then(|| pid.parse().ok())?.filter(|_| !tail.is_empty());
    }
    let (pid, n) = rest.strip_suffix(".tmp")?.split_once('-')?;
    (digits(pid) && digits(n)).then(|| pid.parse().ok())?
}

/// Whether process `pid` is running (Linux: `/proc/<pid>`, a zombie counting as ended);
/// `true` where that cannot be told, so nothing of a live process is ever removed.
fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return true;
    }
    match std::fs::read_to_string(proc.join(pid.to_string()).join("stat")) {
        // `pid (name) state ...`: the state follows the last ')'.
        Ok(stat) => !stat
            .rsplit_once(')')
            .is_some_and(|(_, rest)| matches!(rest.trim_start().chars().next(), Some('Z' | 'X'))),
        Err(e) => e.kind() != io::ErrorKind::NotFound,
    }
}

/// Remove the temporary files of `dest` (see [`write_atomic`] and the CLI's staged outputs)
/// whose process is gone: what a process killed mid-write (SIGKILL, a crash, a power cut)
/// left. Returns how many were removed; errors are ignored (best effort, and never a file
/// that is not one of ours: the name must match exactly).
pub fn remove_stale_temporaries(dest: &Path) -> usize {
    let Some(name) = dest.file_name().map(|n| n.to_string_lossy().into_owned()) else { return 0 };
    let dir = match dest.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let Ok(entries) = std::fs::read_dir(dir) else { return 0 };
    let mut removed = 0;
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(pid) = file.to_str().and_then(|f| temporary_owner(f, &name)) else { continue };
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        if is_file && !process_alive(pid) && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Make the rename durable (Unix). Best effort: the file is already complete at its path, so
/// a failure here must not be reported as "nothing was written".
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(dir) = File::open(dir) {
        let _ = dir.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// Check every mesh before anything is written: indices in range, finite coordinates, and the
/// limits of `format` (index widths, f32 range for STL, non-empty distinct triangles for 3MF).
fn validate(format: Format, meshes: &[(String, Tile)]) -> Result<()> {
    let bad =
        |index: usize, name: &str, reason: String| Error::Input(format!("mesh {index} '{name}': {reason}"));
    for (index, (name, tile)) in meshes.iter().enumerate() {
        let n = tile.vertices.len();
        if let Some(v) = tile.vertices.iter().position(|v| !v.is_finite()) {
            return Err(bad(index, name, format!("vertex {v} is not finite")));
        }
        for (t, triangle) in tile.triangles.iter().enumerate() {
            if let Some(&i) = triangle.iter().find(|&&i| i as usize >= n) {
                return Err(bad(
                    index,
                    name,
                    format!("triangle {t} uses vertex {i} but the mesh has {n} vertices"),
                ));
            }
        }
        match format {
            Format::Stl => {
                let limit = f64::from(f32::MAX);
                if let Some(v) = tile.vertices.iter().position(|v| v.abs().max_element() > limit) {
                    return Err(bad(index, name, format!("vertex {v} is beyond the f32 range of STL")));
                }
            }
            Format::ThreeMf => {
                if n < 3 || tile.triangles.is_empty() {
                    return Err(bad(
                        index,
                        name,
                        "3MF needs at least 3 vertices and 1 triangle per object".into(),
                    ));
                }
                if let Some(t) = tile.triangles.iter().position(|[a, b, c]| a == b || b == c || a == c) {
                    return Err(bad(index, name, format!("triangle {t} repeats a vertex (3MF forbids it)")));
                }
                if n > i32::MAX as usize {
                    return Err(bad(index, name, format!("{n} vertices exceed the 3MF index range")));
                }
            }
            Format::Usda | Format::Usdc => {
                if n > i32::MAX as usize {
                    return Err(bad(index, name, format!("{n} vertices exceed the USD int32 index range")));
                }
            }
            Format::Obj | Format::Ply => {}
        }
    }
    let too_many = |what: &str, count: usize, limit: u64| Error::Budget {
        what: what.into(),
        requested: count as u64,
        limit,
    };
    match format {
        Format::Stl => {
            let triangles: usize = meshes.iter().map(|(_, t)| t.triangles.len()).sum();
            if triangles as u64 > u64::from(u32::MAX) {
                return Err(too_many("STL triangles", triangles, u32::MAX.into()));
            }
        }
        Format::Ply => {
            let vertices: usize = meshes.iter().map(|(_, t)| t.vertices.len()).sum();
            if vertices as u64 > u64::from(u32::MAX) {
                return Err(too_many("PLY vertices", vertices, u32::MAX.into()));
            }
            if meshes.len() > i32::MAX as usize {
                return Err(too_many("PLY meshes", meshes.len(), i32::MAX as u64));
            }
        }
        Format::ThreeMf => {
            if meshes.len() >= i32::MAX as usize {
                return Err(too_many("3MF objects", meshes.len(), i32::MAX as u64 - 1));
            }
        }
        Format::Obj | Format::Usda | Format::Usdc => {}
    }
    Ok(())
}

/// The name written for mesh `index`: control characters (which would break a line-based
/// header or are not representable in XML 1.0) become `_`, and an empty name becomes `mesh<i>`.
fn clean_name(name: &str, index: usize) -> Cow<'_, str> {
    if name.is_empty() {
        Cow::Owned(format!("mesh{index}"))
    } else if name.chars().any(char::is_control) {
        Cow::Owned(name.chars().map(|c| if c.is_control() { '_' } else { c }).collect())
    } else {
        Cow::Borrowed(name)
    }
}

/// Meshes shared by the exporter and clearance tests.
#[cfg(test)]
pub(crate) mod fixtures {
    use glam::DVec3;

    use crate::job::Control;
    use crate::preset::{self, Params};
    use crate::tiles::{Assembly, Neighbor, Tile};

    /// Preset `name` at its defaults, repeated `grid x grid` times.
    pub fn preset_assembly(name: &str, grid: usize) -> Assembly {
        let (mut assembly, _) =
            preset::generate(name, &Params::new(), Control::default()).expect("preset builds");
        assembly.set_grid(grid, grid).expect("small grid");
        assembly
    }

    /// The axis-aligned box `[min, max]` as 12 outward triangles; neighbour tags say which
    /// side each face is on (`Bottom`/`Top` for -z/+z, tile `k` for the k-th other side).
    pub(crate) fn box_tile(min: DVec3, max: DVec3) -> Tile {
        let vertices = (0..8)
            .map(|i| {
                DVec3::new(
                    if i & 1 == 0 { min.x } else { max.x },
                    if i & 2 == 0 { min.y } else { max.y },
                    if i & 4 == 0 { min.z } else { max.z },
                )
            })
            .collect();
        let quads: [([u32; 4], Neighbor); 6] = [
            ([0, 4, 6, 2], Neighbor::Tile { id: 1, offset: [-1, 0, 0] }),
            ([1, 3, 7, 5], Neighbor::Tile { id: 2, offset: [1, 0, 0] }),
            ([0, 1, 5, 4], Neighbor::Tile { id: 3, offset: [0, -1, 0] }),
            ([2, 6, 7, 3], Neighbor::Tile { id: 4, offset: [0, 1, 0] }),
            ([0, 2, 3, 1], Neighbor::Bottom),
            ([4, 5, 7, 6], Neighbor::Top),
        ];
        let mut tile = Tile { vertices, ..Tile::default() };
        for ([a, b, c, d], neighbor) in quads {
            tile.triangles.extend([[a, b, c], [a, c, d]]);
            tile.neighbors.extend([neighbor, neighbor]);
        }
        tile
    }

    /// The unit cube `[0, 1]^3`.
    pub(crate) fn unit_cube() -> Tile {
        box_tile(DVec3::ZERO, DVec3::ONE)
    }

    /// A unit cube and a 2x1x1 box beside it, with distinct names.
    pub(crate) fn cube_and_box() -> Vec<(String, Tile)> {
        vec![
            ("cube".to_string(), unit_cube()),
            ("box".to_string(), box_tile(DVec3::new(1.0, 0.0, 0.0), DVec3::new(3.0, 1.0, 1.0))),
        ]
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::fixtures::{cube_and_box, unit_cube};
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .expect("test directory is readable")
            .map(|e| e.expect("directory entry").file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn temporaries_are_recognised_by_their_exact_names() {
        let owner = |f: &str| temporary_owner(f, "big.obj");
        assert_eq!(owner(".big.obj.123-0.tmp"), Some(123));
        assert_eq!(owner(".big.obj.tessera-77.obj"), Some(77));
        assert_eq!(owner("..big.obj.tessera-77.obj.77-4.tmp"), Some(77));
        for other in [
            "big.obj",
            ".big.obj",
            ".big.obj.tmp",
            ".big.obj.12a-0.tmp",
            ".big.obj.12-.tmp",
            ".big.obj.tessera-.obj",
            ".big.obj.tessera-12",
            ".bigger.obj.1-0.tmp",
            ".big.obj.notes",
            ".other.obj.1-0.tmp",
        ] {
            assert_eq!(owner(other), None, "{other}");
        }
        assert!(process_alive(std::process::id()));
    }

    #[test]
    fn full_disks_and_size_limits_are_explained() {
        let e = explain(io::Error::from(io::ErrorKind::StorageFull));
        assert!(e.to_string().contains("the disk is full"), "{e}");
        let e = explain(io::Error::from(io::ErrorKind::FileTooLarge));
        assert!(e.to_string().contains("ulimit -f"), "{e}");
        assert_eq!(explain(io::Error::other("x")).to_string(), "x");
    }

    #[test]
    fn fixtures_are_closed_and_outward() {
        for (name, tile) in cube_and_box() {
            let check = tile.check();
            assert!(check.closed && check.manifold && check.outward, "{name}: {check:?}");
        }
        assert!((unit_cube().volume() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn format_follows_extension_in_any_case() {
        let cases = [
            ("a.obj", Format::Obj),
            ("dir/B.OBJ", Format::Obj),
            ("c.Stl", Format::Stl),
            ("d.ply", Format::Ply),
            ("e.PLY", Format::Ply),
            ("f.3mf", Format::ThreeMf),
            ("g.3MF", Format::ThreeMf),
            ("h.tar.stl", Format::Stl),
        ];
        for (path, format) in cases {
            assert_eq!(Format::from_path(Path::new(path)).ok(), Some(format), "{path}");
        }
    }

    #[test]
    fn unknown_extension_is_a_format_error_and_writes_nothing() {
        let dir = tempfile::tempdir().expect("temp dir");
        for name in ["a.txt", "noext", "obj", "a.obj.bak", ".stl"] {
            let path = dir.path().join(name);
            match Format::from_path(&path) {
                Err(Error::Format(p)) => assert_eq!(p, path),
                other => panic!("{name}: expected Error::Format, got {other:?}"),
            }
            assert!(matches!(write_meshes(&path, &cube_and_box()), Err(Error::Format(_))));
        }
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn every_format_writes_a_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().expect("temp dir");
        let names = ["t.obj", "t.stl", "t.ply", "t.3mf"];
        for name in names {
            let path = dir.path().join(name);
            write_meshes(&path, &cube_and_box()).expect("export succeeds");
            assert!(std::fs::metadata(&path).expect("file exists").len() > 0, "{name}");
        }
        assert_eq!(entries(dir.path()), ["t.3mf", "t.obj", "t.ply", "t.stl"]);
    }

    #[test]
    fn units_scale_unitless_formats_to_millimetres_and_name_the_3mf_unit() {
        let dir = tempfile::tempdir().expect("temp dir");
        let meshes = cube_and_box();
        let model: Vec<glam::DVec3> = meshes.iter().flat_map(|(_, t)| t.vertices.clone()).collect();
        for units in Units::ALL {
            let obj = dir.path().join(format!("t-{}.obj", units.name()));
            write_meshes_in(&obj, &meshes, units).expect("obj");
            let text = std::fs::read_to_string(&obj).expect("read obj");
            let written: Vec<glam::DVec3> = text
                .lines()
                .filter_map(|l| l.strip_prefix("v "))
                .map(|l| {
                    let x: Vec<f64> = l.split(' ').map(|w| w.parse().expect("number")).collect();
                    glam::DVec3::new(x[0], x[1], x[2])
                })
                .collect();
            assert_eq!(written.len(), model.len());
            for (w, m) in written.iter().zip(&model) {
                assert!((*w - *m * units.millimetres_per_unit()).length() < 1e-9, "{units:?}: {w} vs {m}");
            }
            assert!(text.contains("# units: mm"), "{text}");
            let package = dir.path().join(format!("t-{}.3mf", units.name()));
            write_meshes_in(&package, &meshes, units).expect("3mf");
            let mut zip = zip::ZipArchive::new(File::open(&package).expect("open")).expect("zip");
            let mut model_part = String::new();
            io::Read::read_to_string(&mut zip.by_name("3D/3dmodel.model").expect("part"), &mut model_part)
                .expect("read part");
            let unit = format!(r#"unit="{}""#, units.three_mf_name());
            assert!(model_part.contains(&unit), "{units:?}");
            // 3MF keeps the model's coordinates: the unit is said, not applied.
            let first = model.first().expect("vertices");
            assert!(
                model_part.contains(&format!(r#"<vertex x="{}" y="{}" z="{}"/>"#, first.x, first.y, first.z))
            );
        }
        assert_eq!(Units::Inches.millimetres_per_unit() * 1e-3, Units::Inches.meters_per_unit());
        for units in Units::ALL {
            assert!(
                (units.millimetres_per_unit() * 1e-3 - units.meters_per_unit()).abs() < 1e-15,
                "{units:?}"
            );
        }
    }

    #[test]
    fn a_unit_conversion_past_the_format_range_says_so() {
        let dir = tempfile::tempdir().expect("temp dir");
        let mut meshes = cube_and_box();
        meshes[0].1.vertices[0].x = 1e306; // finite, but not once multiplied by 304.8
        let path = dir.path().join("far.obj");
        let e = write_meshes_in(&path, &meshes, Units::Feet).expect_err("infinite after conversion");
        let text = e.to_string();
        assert!(
            text.contains("not finite") && text.contains("after converting ft to millimetres (x304.8)"),
            "{text}"
        );
        assert!(write_meshes_in(&path, &meshes, Units::Millimetres).is_ok(), "finite as given");
        assert!(entries(dir.path()) == ["far.obj"]);
    }

    #[test]
    fn write_into_missing_directory_is_a_write_error() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("missing").join("out.obj");
        match write_meshes(&path, &cube_and_box()) {
            Err(Error::Write { path: p, .. }) => assert_eq!(p, path),
            other => panic!("expected Error::Write, got {other:?}"),
        }
        assert!(!path.exists());
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn failing_writer_leaves_no_file_and_no_temporary() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("out.stl");
        let result = write_atomic(&path, |out| {
            out.write_all(&[7u8; 100_000])?;
            Err(io::Error::other("disk on fire"))
        });
        match result {
            Err(Error::Write { path: p, source }) => {
                assert_eq!(p, path);
                assert_eq!(source.to_string(), "disk on fire");
            }
            other => panic!("expected Error::Write, got {other:?}"),
        }
        assert!(!path.exists());
        assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));
    }

    #[test]
    fn failing_writer_keeps_the_existing_file() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("keep.ply");
        std::fs::write(&path, b"precious").expect("seed file");
        let result = write_atomic(&path, |out| {
            out.write_all(b"half a fi")?;
            Err(io::Error::new(io::ErrorKind::WriteZero, "short write"))
        });
        assert!(matches!(result, Err(Error::Write { .. })));
        assert_eq!(std::fs::read(&path).expect("still readable"), b"precious");
        assert_eq!(entries(dir.path()), ["keep.ply"]);
    }

    #[test]
    fn successful_write_replaces_the_existing_file() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("new.obj");
        std::fs::write(&path, b"old").expect("seed file");
        write_atomic(&path, |out| out.write_all(b"new contents")).expect("write succeeds");
        assert_eq!(std::fs::read(&path).expect("readable"), b"new contents");
        assert_eq!(entries(dir.path()), ["new.obj"]);
    }

    #[test]
    fn bad_meshes_are_input_errors_naming_the_mesh_and_write_nothing() {
        let dir = tempfile::tempdir().expect("temp dir");
        let mut out_of_range = unit_cube();
        out_of_range.triangles[3][1] = 8;
        let mut not_finite = unit_cube();
        not_finite.vertices[5].y = f64::NAN;
        let cases = [("t.obj", out_of_range), ("t.ply", not_finite), ("t.3mf", Tile::default())];
        for (file, tile) in cases {
            let path = dir.path().join(file);
            let meshes = vec![("fine".to_string(), unit_cube()), ("broken".to_string(), tile)];
            match write_meshes(&path, &meshes) {
                Err(Error::Input(message)) => {
                    assert!(message.contains("mesh 1 'broken'"), "{file}: {message}");
                }
                other => panic!("{file}: expected Error::Input, got {other:?}"),
            }
        }
        let mut huge = unit_cube();
        huge.vertices[0] = DVec3::new(1e300, 0.0, 0.0);
        let path = dir.path().join("t.stl");
        assert!(matches!(write_meshes(&path, &[("huge".into(), huge)]), Err(Error::Input(_))));
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn names_are_made_safe_for_line_based_headers() {
        assert_eq!(clean_name("tile_3", 3), "tile_3");
        assert_eq!(clean_name("a\nb\rc\td", 0), "a_b_c_d");
        assert_eq!(clean_name("", 4), "mesh4");
    }
}
