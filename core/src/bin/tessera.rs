//! `tessera`: presets or site files in, tile meshes and a validation report out.
//!
//! ```text
//! tessera presets [--params]
//! tessera generate PRESET [--set key=value]... [--grid NXxNY] -o OUT [--report R.json]
//!                  [--clearance GAP] [--units mm|cm|m|in|ft] [--threads N]
//! tessera generate --sites SITES.json [--grid NXxNY] -o OUT [--report R.json] ...
//! tessera generate PRESET -o OUT.usda|OUT.usdc [--usd-layout instancer|instanceable|flat]
//! tessera generate PRESET --shell KIND:key=value,... -o OUT   (cylinder, sphere, saddle, torus)
//! tessera demo [-o DIR]
//! tessera interlock PRESET|--sites SITES.json|--mesh BLOCKS.obj [--set key=value]... [--grid NXxNY]
//!                   [--fixed ring|boundary|rim|NAME,NAME...] [--shell KIND:key=value,...]
//!                   [--report R.json] [--threads N]
//! tessera equilibrium PRESET|--sites SITES.json|--mesh BLOCKS.obj [--set key=value]... [--grid NXxNY]
//!                   [--fixed ring|boundary|NAME,NAME...] [--friction MU] [--density RHO]
//!                   [--gravity GX,GY,GZ] [--load TILE:FX,FY,FZ[@X,Y,Z]]... [--pressure TILE:P]...
//!                   [--lateral AX[,AY]] [--report R.json] [--threads N]
//! tessera voronoi --points PTS.txt --domain W,H,T [--periodic xy|xyz] -o CELLS.json [--threads N]
//! ```
//!
//! Every command that runs a job takes `--progress auto|always|never`: a bar on stderr when it
//! is a terminal (auto), also a line at every tenth into a pipe (always), or none.
//!
//! Errors print `error: <message>` to stderr and exit with 1 (usage errors: 2); a failed
//! command leaves none of its output files behind. `interlock` and `equilibrium` exit with 0
//! when the verdict is yes (interlocked, stands) and 3 when it is no.
//!
//! SIGINT, SIGTERM and SIGHUP stop the job and any write in progress: the temporary files are
//! removed, the destinations stay as they were, and the exit code is 128 + the signal (130
//! for Ctrl-C); a second signal ends the process at once. What a killed process leaves (its
//! hidden temporaries beside the destination) is removed by the next run that writes there.
//! Past the file-size limit (`ulimit -f`) or on a full disk a write fails with a named error.

use std::io::{self, Write};
use std::num::NonZeroUsize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

use clap::{Args, Parser, Subcommand};

#[path = "cli/progress.rs"]
mod progress;
use tessera_core::analysis::blocks::Blocks;
use tessera_core::analysis::equilibrium::{self, Load, Pressure};
use tessera_core::analysis::interlock::{self, Fixed};
use tessera_core::export::usd::{self, Layout, Units};
use tessera_core::export::{self, ExportOptions};
use tessera_core::job::{with_threads, Control};
use tessera_core::preset::{self, Params};
use tessera_core::shell::{map_assembly, Shell, ShellAssembly};
use tessera_core::{Assembly, Error, Result, Source};

/// The preset and grid of `tessera demo`.
const DEMO_PRESET: &str = "hex-quad-hex";
const DEMO_GRID: Grid = Grid { nx: 3, ny: 3 };
/// The formats `tessera demo` writes, by extension.
const DEMO_FORMATS: [&str; 4] = ["obj", "stl", "ply", "3mf"];

#[derive(Parser)]
#[command(name = "tessera", version, about = "Space-filling, interlocking tiles (Delaunay Lofts) as meshes")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Progress on stderr: `auto` draws a bar when stderr is a terminal, `always` also prints
    /// a line at every tenth into a pipe or a log, `never` shows none.
    #[arg(long, global = true, value_enum, value_name = "WHEN", default_value_t = progress::When::Auto)]
    progress: progress::When,
}

#[derive(Subcommand)]
enum Command {
    /// List the presets, one line each: `name<TAB>description`.
    Presets {
        /// Also list each preset's parameters with defaults, ranges and meaning.
        #[arg(long)]
        params: bool,
    },
    /// Build an assembly from a preset or a sites file and export it.
    Generate(GenerateArgs),
    /// Analyse whether the assembly interlocks with a frame of fixed tiles; print the verdict.
    Interlock(InterlockArgs),
    /// Rigid-block equilibrium with friction: does the assembly stand under its weight and
    /// loads, and by what factor can the loads grow? Prints the verdict.
    Equilibrium(EquilibriumArgs),
    /// The periodic 3D Voronoi diagram of raw points: per cell its volume, neighbours and faces.
    Voronoi(VoronoiArgs),
    /// Write the demo assembly (hex-quad-hex, 3x3 grid) as OBJ, STL, PLY and 3MF with its report.
    Demo {
        /// Directory to write into (created if missing).
        #[arg(short, long, value_name = "DIR", default_value = "out/demo")]
        output: PathBuf,
    },
}

#[derive(Args)]
struct GenerateArgs {
    /// Preset name (see `tessera presets`).
    #[arg(required_unless_present_any = ["sites", "recipe"], conflicts_with_all = ["sites", "recipe"])]
    preset: Option<String>,
    /// JSON file of control curves or a layer stack, instead of a preset.
    #[arg(long, value_name = "SITES.json", conflicts_with = "recipe")]
    sites: Option<PathBuf>,
    /// A recipe `{"preset", "params"}` or a report (`--report`) to regenerate, instead of a preset.
    #[arg(long, value_name = "RECIPE.json")]
    recipe: Option<PathBuf>,
    /// Set a preset parameter (repeatable; with --recipe, overrides its value).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_setting, conflicts_with = "sites")]
    set: Vec<(String, String)>,
    /// Repeat the domain NX times in x and NY times in y.
    #[arg(long, value_name = "NXxNY", value_parser = parse_grid, default_value = "1x1")]
    grid: Grid,
    /// Output mesh; the format follows the extension: .obj, .stl, .ply, .3mf, or USD (.usda,
    /// .usdc: one prototype per unique shape, instanced).
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    #[command(flatten)]
    shell: ShellArgs,
    /// Also write the validation report as JSON.
    #[arg(long, value_name = "R.json")]
    report: Option<PathBuf>,
    /// Shrink every exported tile by this gap between neighbours (printing clearance).
    #[arg(long, value_name = "GAP", default_value_t = 0.0, allow_negative_numbers = true)]
    clearance: f64,
    /// Worker threads for the job (default: one per core); the output does not depend on it.
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    threads: Option<NonZeroUsize>,
    /// USD only: place tiles by a PointInstancer, by instanceable references, or flat meshes.
    /// [default: instancer]
    #[arg(long, value_name = "LAYOUT", value_parser = parse_layout)]
    usd_layout: Option<Layout>,
    /// The length of one model unit (mm cm m in ft) [default: mm]: the USD stage's
    /// metersPerUnit and the 3MF model's unit; OBJ, STL and PLY are written in millimetres.
    #[arg(long, value_name = "UNITS", value_parser = parse_units)]
    units: Option<Units>,
}

fn parse_layout(text: &str) -> std::result::Result<Layout, String> {
    Layout::from_name(text).map_err(|e| e.to_string())
}

fn parse_units(text: &str) -> std::result::Result<Units, String> {
    Units::from_name(text).map_err(|e| e.to_string())
}

/// The blocks an analysis works on: a preset, a sites file, or a user's meshes.
#[derive(Args)]
struct BlocksArgs {
    /// Preset name (see `tessera presets`).
    #[arg(required_unless_present_any = ["sites", "mesh"], conflicts_with_all = ["sites", "mesh"])]
    preset: Option<String>,
    /// JSON file of control curves or a layer stack, instead of a preset.
    #[arg(long, value_name = "SITES.json", conflicts_with = "mesh")]
    sites: Option<PathBuf>,
    /// An OBJ file of blocks (one object or group per block), instead of generated tiles:
    /// contacts are found where faces of two blocks lie in one plane, face each other and
    /// overlap. Give the fixed blocks by name with --fixed.
    #[arg(long, value_name = "BLOCKS.obj")]
    mesh: Option<PathBuf>,
    /// Set a preset parameter (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_setting, conflicts_with_all = ["sites", "mesh"])]
    set: Vec<(String, String)>,
    /// Repeat the domain NX times in x and NY times in y [default: 3x3; 1x1 for a preset that
    /// is not a tiling (abeille-flat: one vault)].
    #[arg(long, value_name = "NXxNY", value_parser = parse_grid)]
    grid: Option<Grid>,
    /// The fixed blocks: `ring` (outer ring of grid cells; none along a shell's closed seam),
    /// `boundary` (tiles on the outline: for blocks that do not tile, those reaching the
    /// assembly's outer bounds, e.g. the frame of the abeille-flat vault), `rim` (the tiles
    /// whose outline reaches the lowest level: a dome's or vault's springing), or a
    /// comma-separated list of block names (`tile_<i>_<gx>_<gy>`, or a mesh's object names)
    /// [default: ring; boundary for a preset that is not a tiling; rim on a shell].
    #[arg(long, value_name = "ring|boundary|rim|LIST", value_parser = parse_fixed)]
    fixed: Option<Fixed>,
    #[command(flatten)]
    shell: ShellArgs,
}

/// `--shell` and `--shell-surface`.
#[derive(Args, Clone, Debug)]
struct ShellArgs {
    /// Map the assembly onto a curved shell, `z` along the outward normal:
    /// `cylinder:radius=R[,angle=DEG|,turn=full][,length=L]`,
    /// `sphere:radius=R,angle=DEG[,top=DEG][,sweep=DEG]` (a dome band from the rim at polar
    /// angle `angle` up to the oculus at `top`), `saddle:a=A,b=B`, `torus:R=R,r=R`,
    /// `surface:file=SURFACE.obj[,thickness=T][,closed=x|y|xy]` (a mesh with a UV map); any
    /// kind takes `tolerance=T` (default 1e-3 of the smallest radius of curvature).
    #[arg(long, value_name = "KIND:key=value,...", value_parser = parse_shell)]
    shell: Option<String>,
    /// Map the assembly onto this mesh's surface (an OBJ with a UV map, `vt`): the grid's
    /// rectangle onto the UV map's bounds, `z` along the mesh's normal. The same as
    /// `--shell surface:file=SURFACE.obj`; a `--shell surface:...` beside it gives the other
    /// keys (thickness, closed, tolerance).
    #[arg(long, value_name = "SURFACE.obj")]
    shell_surface: Option<PathBuf>,
}

impl ShellArgs {
    fn is_some(&self) -> bool {
        self.shell.is_some() || self.shell_surface.is_some()
    }

    /// The shell asked for (a surface read from its file).
    fn resolve(&self) -> Result<Option<Shell>> {
        match (&self.shell, &self.shell_surface) {
            (None, None) => Ok(None),
            (Some(spec), None) => spec.parse().map(Some),
            (spec, Some(path)) => {
                let spec = spec.as_deref().unwrap_or("surface");
                if !spec.trim().to_ascii_lowercase().starts_with("surface") {
                    return Err(Error::Input(format!(
                        "--shell-surface maps onto a mesh: --shell {spec} names another surface (give --shell surface:KEY=VALUE,... for the keys, or leave --shell out)"
                    )));
                }
                let mesh = tessera_core::shell::UvSurface::from_obj(path)?;
                Shell::parse_with(spec, Some(std::sync::Arc::new(mesh))).map(Some)
            }
        }
    }
}

/// Checks `--shell` as it is parsed; a surface is read (and checked) when the command runs,
/// as its mesh may come from `--shell-surface`.
fn parse_shell(text: &str) -> std::result::Result<String, String> {
    let surface = text.split(':').next().is_some_and(|k| k.trim().eq_ignore_ascii_case("surface"));
    if !surface {
        text.parse::<Shell>().map_err(|e| e.to_string())?;
    }
    Ok(text.to_string())
}

/// Whether the preset named `name` (if one is) is a periodic tiling (every preset but
/// abeille-flat); sites files always are.
fn is_tiling(name: &Option<String>) -> bool {
    name.as_ref().and_then(|n| preset::presets().into_iter().find(|s| s.name == *n)).is_none_or(|s| s.tiling)
}

/// A warning on stderr when a preset that is not periodic is repeated: its copies are
/// separate assemblies side by side, not one larger one.
fn warn_if_repeated(name: &Option<String>, grid: Grid) {
    if let Some(name) = name.as_ref().filter(|_| grid.nx * grid.ny > 1 && !is_tiling(name)) {
        eprintln!(
            "warning: {name} is not a periodic tiling: --grid {}x{} places {} separate copies side by side",
            grid.nx,
            grid.ny,
            grid.nx * grid.ny
        );
    }
}

impl BlocksArgs {
    /// `--grid`, or its default: 3x3, one domain for a preset that is not a tiling.
    fn grid(&self) -> Grid {
        let one = if is_tiling(&self.preset) { 3 } else { 1 };
        self.grid.unwrap_or(Grid { nx: one, ny: one })
    }

    /// `--fixed`, or its default: the outer ring of grid cells, the boundary for a preset
    /// that is not a tiling (one vault held by its frame).
    fn fixed(&self) -> Fixed {
        self.fixed.clone().unwrap_or(if self.shell.is_some() {
            Fixed::Rim
        } else if is_tiling(&self.preset) {
            Fixed::Ring
        } else {
            Fixed::Boundary
        })
    }

    /// Where the analysis starts on the progress bar: after the build, or at once for a
    /// user's mesh (nothing to build).
    fn start(&self) -> f64 {
        if self.mesh.is_some() {
            0.0
        } else {
            0.5
        }
    }

    /// The blocks (built in the job's thread pool).
    fn blocks(&self) -> Result<Blocks> {
        if let Some(path) = &self.mesh {
            if self.shell.is_some() {
                return Err(Error::Input(
                    "--shell and --shell-surface map generated tiles; they do not apply to --mesh".into(),
                ));
            }
            return Blocks::from_obj(path, None);
        }
        let source = source(&self.preset, &self.sites, &self.set)?;
        let shell = self.shell.resolve()?;
        let grid = self.grid();
        warn_if_repeated(&self.preset, grid);
        let built = if self.shell.is_some() { 0.3 } else { 0.5 };
        let assembly =
            tessera_core::build(&source, [grid.nx, grid.ny], control("building", 0.0, built))?.assembly;
        match &shell {
            Some(shell) => Blocks::from_shell(&map_assembly(&assembly, shell, control("mapping", 0.3, 0.5))?),
            None => Blocks::from_assembly(&assembly),
        }
    }
}

#[derive(Args)]
struct InterlockArgs {
    #[command(flatten)]
    blocks: BlocksArgs,
    /// Skip the single-block test of every free tile.
    #[arg(long)]
    no_single: bool,
    /// Also write the analysis as JSON.
    #[arg(long, value_name = "R.json")]
    report: Option<PathBuf>,
    /// Worker threads for the job (default: one per core); the output does not depend on it.
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    threads: Option<NonZeroUsize>,
}

#[derive(Args)]
struct EquilibriumArgs {
    #[command(flatten)]
    blocks: BlocksArgs,
    /// Friction coefficient of every contact.
    #[arg(long, value_name = "MU", default_value_t = 0.6, allow_hyphen_values = true)]
    friction: f64,
    /// Density of the blocks (weight = density x volume x |gravity|).
    #[arg(long, value_name = "RHO", default_value_t = 1.0, allow_hyphen_values = true)]
    density: f64,
    /// Gravity, as an acceleration vector.
    #[arg(long, value_name = "GX,GY,GZ", value_parser = parse_vector, default_value = "0,0,-9.81", allow_hyphen_values = true)]
    gravity: [f64; 3],
    /// A point force on a free block (at its centroid unless @X,Y,Z is given); repeatable.
    #[arg(long = "load", value_name = "TILE:FX,FY,FZ[@X,Y,Z]", value_parser = parse_load, allow_hyphen_values = true)]
    loads: Vec<Load>,
    /// A pressure on a free block's free upward faces (pushing in); repeatable.
    #[arg(long = "pressure", value_name = "TILE:P", value_parser = parse_pressure, allow_hyphen_values = true)]
    pressures: Vec<Pressure>,
    /// A horizontal acceleration of every free block as a fraction of g along x (and y).
    #[arg(long, value_name = "AX[,AY]", value_parser = parse_lateral, allow_hyphen_values = true)]
    lateral: Option<[f64; 2]>,
    /// Compressive strength of the blocks (force per area): a contact polygon carries at most
    /// strength x area, so the load factor is finite (default: unlimited strength).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    strength: Option<f64>,
    /// Also write the analysis as JSON.
    #[arg(long, value_name = "R.json")]
    report: Option<PathBuf>,
    /// Worker threads for the job (default: one per core); the output does not depend on it.
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    threads: Option<NonZeroUsize>,
}

fn parse_numbers(text: &str, what: &str) -> std::result::Result<Vec<f64>, String> {
    text.split(',')
        .map(|s| s.trim().parse::<f64>().map_err(|_| format!("'{s}' in {what} '{text}' is not a number")))
        .collect()
}

fn parse_vector(text: &str) -> std::result::Result<[f64; 3], String> {
    let v = parse_numbers(text, "the vector")?;
    <[f64; 3]>::try_from(v).map_err(|v| format!("'{text}' has {} numbers, expected X,Y,Z", v.len()))
}

fn parse_load(text: &str) -> std::result::Result<Load, String> {
    let (tile, rest) =
        text.rsplit_once(':').ok_or_else(|| format!("'{text}' is not of the form TILE:FX,FY,FZ[@X,Y,Z]"))?;
    let (force, point) = match rest.split_once('@') {
        Some((f, p)) => (f, Some(p)),
        None => (rest, None),
    };
    let force = parse_vector(force)?;
    let point = point.map(parse_vector).transpose()?;
    Ok(Load { tile: tile.trim().to_string(), force: force.into(), point: point.map(Into::into) })
}

fn parse_pressure(text: &str) -> std::result::Result<Pressure, String> {
    let (tile, value) = text.rsplit_once(':').ok_or_else(|| format!("'{text}' is not of the form TILE:P"))?;
    let pressure =
        value.trim().parse::<f64>().map_err(|_| format!("'{value}' in '{text}' is not a number"))?;
    Ok(Pressure { tile: tile.trim().to_string(), pressure })
}

fn parse_lateral(text: &str) -> std::result::Result<[f64; 2], String> {
    match parse_numbers(text, "the lateral acceleration")?.as_slice() {
        [x] => Ok([*x, 0.0]),
        [x, y] => Ok([*x, *y]),
        v => Err(format!("'{text}' has {} numbers, expected AX or AX,AY", v.len())),
    }
}

fn parse_fixed(text: &str) -> std::result::Result<Fixed, String> {
    match text.trim() {
        "ring" => Ok(Fixed::Ring),
        "boundary" => Ok(Fixed::Boundary),
        "rim" => Ok(Fixed::Rim),
        list => {
            let names: Vec<String> =
                list.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
            if names.is_empty() {
                Err(format!("'{text}' names no tile (give ring, boundary, rim or tile names)"))
            } else {
                Ok(Fixed::List(names))
            }
        }
    }
}

#[derive(Args)]
struct VoronoiArgs {
    /// Points, one `x y z` per line (`#` comments and blank lines skipped).
    #[arg(long, value_name = "PTS.txt")]
    points: PathBuf,
    /// The box `W,H,T`: x in [0, W), y in [0, H) periodic, z in [0, T].
    #[arg(long, value_name = "W,H,T", value_parser = parse_box, allow_hyphen_values = true)]
    domain: [f64; 3],
    /// `xy`: walls at z = 0 and z = T; `xyz`: periodic in z too.
    #[arg(long, value_name = "xy|xyz", default_value = "xy", value_parser = ["xy", "xyz"])]
    periodic: String,
    /// Output: `.json` (per cell `id`, `volume`, `neighbors` and `faces`) or `.npz` (the same
    /// as NumPy arrays with offsets, for large diagrams).
    #[arg(short, long, value_name = "CELLS.json|CELLS.npz")]
    output: PathBuf,
    /// Worker threads (default: one per core); the output does not depend on it.
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    threads: Option<NonZeroUsize>,
}

/// `--threads N`: a whole number from 1 to the kernel's limit (leave it out for one per core).
fn parse_threads(text: &str) -> std::result::Result<NonZeroUsize, String> {
    let limit = tessera_core::job::MAX_THREADS;
    let bad = || {
        format!("'{text}' worker threads: give a whole number from 1 to {limit}, or leave --threads out for one per core")
    };
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=limit).contains(&n) => NonZeroUsize::new(n).ok_or_else(bad),
        _ => Err(bad()),
    }
}

fn parse_box(text: &str) -> std::result::Result<[f64; 3], String> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>().map_err(|e| format!("'{s}' in '{text}': {e}")))
        .collect::<std::result::Result<_, _>>()?;
    <[f64; 3]>::try_from(v).map_err(|v| format!("'{text}' has {} numbers, expected W,H,T", v.len()))
}

/// Repetitions of the domain, as given on the command line (checked by `Assembly::set_grid`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Grid {
    nx: usize,
    ny: usize,
}

fn parse_grid(text: &str) -> std::result::Result<Grid, String> {
    let (nx, ny) = text.split_once(['x', 'X']).ok_or_else(|| format!("'{text}' is not of the form NXxNY"))?;
    let count = |s: &str| s.trim().parse::<usize>().map_err(|e| format!("'{s}' in '{text}': {e}"));
    Ok(Grid { nx: count(nx)?, ny: count(ny)? })
}

fn parse_setting(text: &str) -> std::result::Result<(String, String), String> {
    let (key, value) =
        text.split_once('=').ok_or_else(|| format!("'{text}' is not of the form key=value"))?;
    Ok((key.trim().to_string(), value.trim().to_string()))
}

/// The exit code of a verdict that is no (not interlocked, does not stand).
const VERDICT_NO: u8 = 3;

/// Set by SIGINT, SIGTERM or SIGHUP: the job stops at its next checkpoint, writes fail.
static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
/// The signal that set [`STOP`].
static SIGNAL: OnceLock<Arc<AtomicUsize>> = OnceLock::new();

/// Route SIGINT, SIGTERM and SIGHUP to [`STOP`] (a second one exits at once), and make a write
/// past the file-size limit fail with `EFBIG` instead of killing the process (SIGXFSZ).
fn install_signal_handlers() {
    let stop = STOP.get_or_init(|| Arc::new(AtomicBool::new(false))).clone();
    let signal = SIGNAL.get_or_init(|| Arc::new(AtomicUsize::new(0))).clone();
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGXFSZ};
        use signal_hook::flag;
        for sig in [SIGINT, SIGTERM, SIGHUP] {
            // Registered first, so it sees the flag as the previous signal left it.
            let _ = flag::register_conditional_shutdown(sig, 128 + sig, stop.clone());
            let _ = flag::register_usize(sig, signal.clone(), sig as usize);
            let _ = flag::register(sig, stop.clone());
        }
        let _ = flag::register(SIGXFSZ, Arc::new(AtomicBool::new(false)));
    }
    export::watch_interrupt(stop);
}

/// The job control of every command: cancelled by the signals above, its progress shown as
/// `phase`, filling the part `lo..hi` of the command's progress bar.
fn control(phase: &'static str, lo: f64, hi: f64) -> Control<'static> {
    progress::phase(phase, lo, hi);
    Control { cancel: STOP.get().map(|s| &**s), progress: Some(&progress::report) }
}

/// The signal that stopped the job, if one did: its name and number.
fn stopped_by() -> Option<(&'static str, usize)> {
    let sig = SIGNAL.get()?.load(Ordering::SeqCst);
    let name = match sig {
        0 => return None,
        1 => "SIGHUP",
        2 => "SIGINT",
        15 => "SIGTERM",
        _ => "a signal",
    };
    Some((name, sig))
}

fn main() -> ExitCode {
    install_signal_handlers();
    let cli = Cli::parse();
    let name = match &cli.command {
        Command::Presets { .. } => None,
        Command::Generate(_) => Some("generate"),
        Command::Voronoi(_) => Some("voronoi"),
        Command::Demo { .. } => Some("demo"),
        Command::Interlock(_) => Some("interlock"),
        Command::Equilibrium(_) => Some("equilibrium"),
    };
    if let Some(name) = name {
        progress::start(name, cli.progress);
    }
    let verdict = |yes: bool| if yes { ExitCode::SUCCESS } else { ExitCode::from(VERDICT_NO) };
    let outcome = match cli.command {
        Command::Presets { params } => list_presets(params).map(|()| ExitCode::SUCCESS),
        Command::Generate(args) => generate(&args).map(|()| ExitCode::SUCCESS),
        Command::Voronoi(args) => voronoi(&args).map(|()| ExitCode::SUCCESS),
        Command::Demo { output } => demo(&output).map(|()| ExitCode::SUCCESS),
        Command::Interlock(args) => interlock_command(&args).map(verdict),
        Command::Equilibrium(args) => equilibrium_command(&args).map(verdict),
    };
    progress::finish(outcome.is_ok());
    match (outcome, stopped_by()) {
        (Ok(code), _) => code,
        (Err(_), Some((name, sig))) => {
            eprintln!("interrupted by {name}: nothing was written (existing files are as they were)");
            ExitCode::from(u8::try_from(128 + sig).unwrap_or(1))
        }
        (Err(error), None) => {
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
    }
}

/// `tessera presets`: one `name<TAB>description` line per preset, parameters indented below
/// with `--params`.
fn list_presets(params: bool) -> Result<()> {
    let mut text = String::new();
    for spec in preset::presets() {
        text.push_str(&format!("{}\t{}\n", spec.name, one_line(spec.description)));
        if params {
            for p in &spec.params {
                let kind = match (p.integer, p.step) {
                    (true, 2.0) => "even integer",
                    (true, _) => "integer",
                    (false, _) => "real",
                };
                text.push_str(&format!(
                    "    {} = {}  ({kind} in [{}, {}])  {}\n",
                    p.key,
                    p.default,
                    p.min,
                    p.max,
                    one_line(p.doc)
                ));
            }
        }
    }
    print(&text)
}

/// Text with tabs and line breaks turned into spaces, so each entry stays one line.
fn one_line(text: &str) -> String {
    text.chars().map(|c| if c.is_control() { ' ' } else { c }).collect()
}

/// Write to stdout; a closed pipe (`tessera presets | head`) is not an error.
fn print(text: &str) -> Result<()> {
    progress::clear();
    match io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != io::ErrorKind::BrokenPipe => {
            Err(Error::Write { path: PathBuf::from("<stdout>"), source: e })
        }
        _ => Ok(()),
    }
}

/// `tessera generate`.
fn generate(args: &GenerateArgs) -> Result<()> {
    // Cheap checks first, so a long job does not end in a rejected path or option.
    let mut options = ExportOptions {
        clearance: args.clearance,
        usd_layout: args.usd_layout,
        units: args.units,
        ..ExportOptions::default()
    };
    options.check(&args.output)?;
    check_destination(&args.output)?;
    if let Some(report) = &args.report {
        check_destination(report)?;
        if same_file(report, &args.output) {
            return Err(Error::Input(format!("the report and the mesh are both {}", report.display())));
        }
    }
    let source = match &args.recipe {
        Some(path) => recipe_source(path, &args.set)?,
        None => source(&args.preset, &args.sites, &args.set)?,
    };
    let shell = args.shell.resolve()?;
    warn_if_repeated(&args.preset, args.grid);

    with_threads(args.threads, || {
        let built = if args.shell.is_some() { 0.6 } else { 0.9 };
        let design =
            tessera_core::build(&source, [args.grid.nx, args.grid.ny], control("building", 0.0, built))?;
        let mut report = design.report(args.clearance);
        options.origin = design.origin.clone();
        let mut staged = Vec::new();
        match &shell {
            Some(shell) => {
                let mapped = map_assembly(&design.assembly, shell, control("mapping", 0.6, 0.9))?;
                report.shell = Some(mapped.report());
                staged.push(Staged::export_shell(
                    &args.output,
                    &mapped,
                    &options,
                    control("writing", 0.9, 1.0),
                )?);
            }
            None => staged.push(Staged::export(
                &args.output,
                &design.assembly,
                &options,
                control("writing", 0.9, 1.0),
            )?),
        }
        if let Some(path) = &args.report {
            staged.push(Staged::bytes(path, report.to_json().as_bytes())?);
        }
        commit(staged)?;
        let objects = design.assembly.instances().len();
        let mut text = format!("wrote {} ({objects} objects)\n", args.output.display());
        if let Some(path) = &args.report {
            text.push_str(&format!("wrote {}\n", path.display()));
        }
        text.push_str(&report.summary());
        text.push('\n');
        print(&text)
    })
}

/// `tessera interlock`: whether it is interlocked.
fn interlock_command(args: &InterlockArgs) -> Result<bool> {
    if let Some(report) = &args.report {
        check_destination(report)?;
    }
    with_threads(args.threads, || {
        let blocks = args.blocks.blocks()?;
        let options = interlock::Options { fixed: args.blocks.fixed(), single: !args.no_single };
        let analysis =
            interlock::analyse_blocks(&blocks, &options, control("interlocking", args.blocks.start(), 1.0))?;
        let mut text = String::new();
        if let Some(path) = &args.report {
            commit(vec![Staged::bytes(path, analysis.to_json().as_bytes())?])?;
            text.push_str(&format!("wrote {}\n", path.display()));
        }
        text.push_str(&analysis.summary());
        text.push('\n');
        print(&text)?;
        Ok(analysis.interlocked)
    })
}

/// `tessera equilibrium`: whether it stands.
fn equilibrium_command(args: &EquilibriumArgs) -> Result<bool> {
    if let Some(report) = &args.report {
        check_destination(report)?;
    }
    let options = equilibrium::Options {
        fixed: args.blocks.fixed(),
        friction: args.friction,
        density: args.density,
        gravity: args.gravity.into(),
        loads: args.loads.clone(),
        pressures: args.pressures.clone(),
        lateral: args.lateral.unwrap_or([0.0, 0.0]),
        strength: args.strength,
    };
    with_threads(args.threads, || {
        let blocks = args.blocks.blocks()?;
        let analysis =
            equilibrium::analyse_blocks(&blocks, &options, control("equilibrium", args.blocks.start(), 1.0))?;
        let mut text = String::new();
        if let Some(path) = &args.report {
            commit(vec![Staged::bytes(path, analysis.to_json().as_bytes())?])?;
            text.push_str(&format!("wrote {}\n", path.display()));
        }
        text.push_str(&analysis.summary());
        text.push('\n');
        print(&text)?;
        Ok(analysis.stands)
    })
}

/// `tessera voronoi`: the engine on raw points, streamed to JSON or NPZ by the kernel
/// (`export::cells`, where the layouts are documented).
fn voronoi(args: &VoronoiArgs) -> Result<()> {
    use tessera_core::export::cells::{self, CellsFormat};
    use tessera_core::gat::voronoi::{self, VoronoiBox};

    check_destination(&args.output)?;
    CellsFormat::of(&args.output)?;
    let [w, h, t] = args.domain;
    let vbox = VoronoiBox::new(glam::DVec3::new(w, h, t), args.periodic == "xyz")?;
    let text = std::fs::read_to_string(&args.points)
        .map_err(|e| Error::Input(format!("cannot read {}: {e}", args.points.display())))?;
    let points = voronoi::parse_points(&text).map_err(|e| e.in_file(&args.points))?;
    let pool = tessera_core::job::pool(args.threads)?;
    let written = cells::write_cells(&args.output, &points, &vbox, &pool, control("cells", 0.0, 1.0))?;
    print(&format!(
        "wrote {} ({} cells, volume {} of {})\n",
        args.output.display(),
        written.cells,
        written.volume,
        w * h * t
    ))
}

/// `tessera demo`: the demo assembly in every mesh format plus its report, in `dir`.
fn demo(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Write { path: dir.to_path_buf(), source })?;
    let design = tessera_core::build(
        &Source::preset(DEMO_PRESET),
        [DEMO_GRID.nx, DEMO_GRID.ny],
        control("building", 0.0, 0.9),
    )?;
    let report = design.report(0.0);
    let options = ExportOptions { origin: design.origin.clone(), ..ExportOptions::default() };
    let mut extensions = DEMO_FORMATS.to_vec();
    // USD (prototypes + PointInstancer) when this build has the `usd` feature, as
    // scripts/demo.sh builds it.
    if usd::available().is_ok() {
        extensions.extend(["usda", "usdc"]);
    }
    let mut staged = Vec::new();
    let files = extensions.len() as f64;
    for (k, extension) in extensions.into_iter().enumerate() {
        let path = dir.join(format!("{DEMO_PRESET}.{extension}"));
        let part = |k: usize| 0.9 + 0.1 * k as f64 / files;
        let control = control("writing", part(k), part(k + 1));
        staged.push(Staged::export(&path, &design.assembly, &options, control)?);
    }
    staged.push(Staged::bytes(&dir.join("report.json"), report.to_json().as_bytes())?);
    let written: Vec<PathBuf> = staged.iter().map(|s| s.dest.clone()).collect();
    commit(staged)?;

    let mut text = format!(
        "demo: preset {DEMO_PRESET}, grid {}x{}, {} objects per file\n",
        DEMO_GRID.nx,
        DEMO_GRID.ny,
        design.assembly.instances().len()
    );
    for path in &written {
        let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        text.push_str(&format!("wrote {} ({bytes} bytes)\n", path.display()));
    }
    text.push_str(&report.summary());
    text.push('\n');
    print(&text)?;
    if report.valid {
        Ok(())
    } else {
        Err(Error::Geometry(format!(
            "the demo assembly failed validation; see {}",
            dir.join("report.json").display()
        )))
    }
}

/// `--recipe FILE`: the preset and parameters of a recipe or a report, `--set` overriding.
fn recipe_source(path: &Path, set: &[(String, String)]) -> Result<Source> {
    let json = std::fs::read_to_string(path)
        .map_err(|e| Error::Input(format!("cannot read {}: {e}", path.display())))?;
    let recipe = preset::Recipe::from_json(&json).map_err(|e| e.in_file(path))?;
    let mut params = recipe.params;
    params.extend(parse_params(&recipe.preset, set)?);
    Ok(Source::Preset { name: recipe.preset, params })
}

/// What `generate`, `interlock` and `equilibrium` build: a preset with `--set` parameters or a sites file.
fn source(preset: &Option<String>, sites: &Option<PathBuf>, set: &[(String, String)]) -> Result<Source> {
    match (preset, sites) {
        (_, Some(path)) => Ok(Source::SitesFile(path.clone())),
        (Some(name), None) => Ok(Source::Preset { name: name.clone(), params: parse_params(name, set)? }),
        (None, None) => Err(Error::Input("give a preset name or --sites".into())),
    }
}

/// The `--set` pairs as parameters (the kernel checks them: finite, each key once; the
/// preset checks keys and ranges).
fn parse_params(preset: &str, settings: &[(String, String)]) -> Result<Params> {
    let mut pairs = Vec::with_capacity(settings.len());
    for (key, text) in settings {
        let value: f64 = text.parse().map_err(|_| Error::Parameter {
            preset: preset.into(),
            key: key.clone(),
            reason: format!("value '{text}' is not a number"),
        })?;
        pairs.push((key.clone(), value));
    }
    preset::params_from(preset, pairs)
}

/// Fail early when `path`'s directory does not exist.
fn check_destination(path: &Path) -> Result<()> {
    let dir = directory_of(path);
    if dir.is_dir() {
        Ok(())
    } else {
        let reason = format!("directory {} does not exist", dir.display());
        Err(Error::Write {
            path: path.to_path_buf(),
            source: io::Error::new(io::ErrorKind::NotFound, reason),
        })
    }
}

fn directory_of(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (std::path::absolute(a), std::path::absolute(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// An output already written in full under a temporary name beside its destination; moved
/// into place by [`commit`], removed when dropped uncommitted. Staging every output of a
/// command first means a failure leaves none of them behind.
struct Staged {
    temp: PathBuf,
    dest: PathBuf,
    committed: bool,
}

impl Staged {
    /// The temporary path for `dest`: hidden, in the same directory (so the final rename is
    /// atomic), with the same extension (which picks the mesh format).
    fn new(dest: &Path) -> Staged {
        // What a killed run left beside `dest` ([`export::remove_stale_temporaries`]).
        export::remove_stale_temporaries(dest);
        let name = dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let extension = dest.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
        let temp = dest.with_file_name(format!(".{name}.tessera-{}.{extension}", std::process::id()));
        Staged { temp, dest: dest.to_path_buf(), committed: false }
    }

    fn export(dest: &Path, assembly: &Assembly, options: &ExportOptions, control: Control) -> Result<Staged> {
        let staged = Staged::new(dest);
        export::export_with(&staged.temp, assembly, options, control).map_err(|e| staged.rename_error(e))?;
        Ok(staged)
    }

    fn export_shell(
        dest: &Path,
        shell: &ShellAssembly,
        options: &ExportOptions,
        control: Control,
    ) -> Result<Staged> {
        let staged = Staged::new(dest);
        export::export_shell_with(&staged.temp, shell, options, control)
            .map_err(|e| staged.rename_error(e))?;
        Ok(staged)
    }

    fn bytes(dest: &Path, bytes: &[u8]) -> Result<Staged> {
        let staged = Staged::new(dest);
        export::write_atomic(&staged.temp, |out| out.write_all(bytes)).map_err(|e| staged.rename_error(e))?;
        Ok(staged)
    }

    /// Errors name the destination, not the temporary file.
    fn rename_error(&self, error: Error) -> Error {
        match error {
            Error::Write { path, source } if path == self.temp => {
                Error::Write { path: self.dest.clone(), source }
            }
            other => other,
        }
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: the temporary is hidden, and nothing else refers to it.
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Move every staged output into place.
fn commit(staged: Vec<Staged>) -> Result<()> {
    for mut output in staged {
        std::fs::rename(&output.temp, &output.dest)
            .map_err(|source| Error::Write { path: output.dest.clone(), source })?;
        output.committed = true;
    }
    Ok(())
}
