//! The `tessera` command line, run as a user runs it: the preset listing format, every preset
//! exported with a valid report, grids whose faces match across domain borders, every mesh
//! format, site files, bad input (exit 1, a message naming the problem, no file left), and
//! output that does not depend on the thread count.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Relative tolerance of the volume checks (ARCHITECTURE.md, "Invariants": lofts fill `W*H*T` to 1e-9).
const VOLUME_TOLERANCE: f64 = 1e-9;

/// Welding distance for OBJ vertices, relative to the domain diagonal: vertices shared by
/// neighbouring tiles differ only by the rounding of their unwrapped coordinates.
const WELD_TOLERANCE: f64 = 1e-9;

/// How long one `tessera` run may take before the test kills it and fails: a guard against
/// hangs, far above any expected run time (`TESSERA_CLI_TIMEOUT` seconds overrides it).
const RUN_LIMIT: Duration = Duration::from_secs(300);

fn tessera(args: &[&str]) -> Output {
    let limit = std::env::var("TESSERA_CLI_TIMEOUT")
        .ok()
        .and_then(|s| s.parse().ok())
        .map_or(RUN_LIMIT, Duration::from_secs);
    let mut child = Command::new(env!("CARGO_BIN_EXE_tessera"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the tessera binary starts");
    let drain = |pipe: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            if let Some(mut pipe) = pipe {
                pipe.read_to_end(&mut bytes).expect("read a pipe of the child");
            }
            bytes
        })
    };
    let stdout = drain(child.stdout.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let stderr = drain(child.stderr.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for tessera") {
            break status;
        }
        if start.elapsed() > limit {
            child.kill().expect("kill a hung tessera");
            child.wait().expect("reap it");
            panic!("tessera {args:?} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stdout = stdout.join().expect("stdout reader");
    let stderr = stderr.join().expect("stderr reader");
    Output { status, stdout, stderr }
}

fn stdout(output: &Output) -> String {
    String::from_utf8(output.stdout.clone()).expect("UTF-8 stdout")
}

fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).expect("UTF-8 stderr")
}

/// Run and require success.
fn run_ok(args: &[&str]) -> Output {
    let output = tessera(args);
    assert!(output.status.success(), "tessera {args:?} failed: {}", stderr(&output));
    output
}

fn path_str(path: &Path) -> &str {
    path.to_str().expect("temp paths are UTF-8")
}

/// `(name, description)` of every preset, from `tessera presets`.
fn presets() -> Vec<(String, String)> {
    let output = run_ok(&["presets"]);
    stdout(&output)
        .lines()
        .map(|line| {
            let (name, description) = line.split_once('\t').expect("name<TAB>description");
            (name.to_string(), description.to_string())
        })
        .collect()
}

/// Parameter keys of each preset, from `tessera presets --params`.
fn preset_params() -> HashMap<String, Vec<String>> {
    let output = run_ok(&["presets", "--params"]);
    let mut params: HashMap<String, Vec<String>> = HashMap::new();
    let mut current = String::new();
    for line in stdout(&output).lines() {
        if let Some((name, _)) = line.split_once('\t') {
            current = name.to_string();
            params.entry(current.clone()).or_default();
        } else {
            let key = line.split_whitespace().next().expect("an indented parameter line");
            params.get_mut(&current).expect("parameters follow their preset").push(key.to_string());
        }
    }
    params
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("report written")).expect("report is JSON")
}

fn number(value: &Value) -> f64 {
    value.as_f64().unwrap_or_else(|| panic!("{value} is not a number"))
}

fn domain_size(report: &Value) -> [f64; 3] {
    let size = report["domain"]["size"].as_array().expect("domain.size");
    assert_eq!(size.len(), 3);
    [number(&size[0]), number(&size[1]), number(&size[2])]
}

/// One `o` object of an OBJ file, with indices local to it.
struct Object {
    name: String,
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[usize; 3]>,
}

/// A strict reader for what `tessera` writes: `#` comments, `o`, `v x y z`, `f a b c` with
/// global 1-based indices into the current object's vertices.
fn parse_obj(path: &Path) -> Vec<Object> {
    let text = std::fs::read_to_string(path).expect("OBJ written");
    let mut objects: Vec<Object> = Vec::new();
    let (mut seen, mut base) = (0usize, 0usize);
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            None | Some("#") => {}
            Some("o") => {
                base = seen;
                let name = words.next().expect("object name").to_string();
                objects.push(Object { name, vertices: Vec::new(), triangles: Vec::new() });
            }
            Some(kind) => {
                let object = objects.last_mut().expect("data after an `o` line");
                let fields: Vec<&str> = words.collect();
                assert_eq!(fields.len(), 3, "{line}");
                match kind {
                    "v" => {
                        object.vertices.push([0, 1, 2].map(|k| fields[k].parse().expect("coordinate")));
                        seen += 1;
                    }
                    "f" => object.triangles.push([0, 1, 2].map(|k| {
                        let global: usize = fields[k].parse().expect("index");
                        assert!(global > base && global <= seen, "index out of its object: {line}");
                        global - 1 - base
                    })),
                    _ => panic!("unexpected OBJ line {line}"),
                }
            }
        }
    }
    objects
}

fn signed_volume(vertices: &[[f64; 3]], triangles: &[[usize; 3]]) -> f64 {
    let origin = vertices.first().copied().unwrap_or_default();
    let sub = |p: [f64; 3]| [p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]];
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| sub(vertices[i]));
            a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0])
        })
        .sum::<f64>()
        / 6.0
}

/// Every directed edge used once, and its reverse once: a closed, consistently oriented surface.
fn is_closed(triangles: &[[usize; 3]]) -> bool {
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    !triangles.is_empty() && directed.iter().all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1))
}

fn relative_error(value: f64, expected: f64) -> f64 {
    (value - expected).abs() / expected.abs()
}

/// Generate `preset` (plus `extra` arguments) into `dir/<file>` with a report; returns the
/// mesh path and the report.
fn generate(dir: &Path, preset: &str, file: &str, extra: &[&str]) -> (PathBuf, Value) {
    let out = dir.join(file);
    let report = dir.join(format!("{file}.json"));
    let mut args = vec!["generate", preset, "-o", path_str(&out), "--report", path_str(&report)];
    args.extend_from_slice(extra);
    run_ok(&args);
    (out, read_json(&report))
}

/// Check one domain's OBJ against its report: objects `tile_<i>` in order, each closed with the
/// reported volume, and for a tiling the volumes adding up to `W*H*T`.
fn check_domain(preset: &str, objects: &[Object], report: &Value) {
    let tiles = report["tiles"].as_array().expect("tiles");
    assert_eq!(objects.len(), tiles.len(), "{preset}: one object per tile");
    let [w, h, t] = domain_size(report);
    let mut sum = 0.0;
    for (i, (object, tile)) in objects.iter().zip(tiles).enumerate() {
        assert_eq!(object.name, format!("tile_{i}"), "{preset}");
        assert!(is_closed(&object.triangles), "{preset}: tile {i} is not closed in the OBJ");
        let volume = signed_volume(&object.vertices, &object.triangles);
        assert!(volume > 0.0, "{preset}: tile {i} volume {volume}");
        assert!(relative_error(volume, number(&tile["volume"])) < 1e-9, "{preset}: tile {i}");
        assert_eq!(tile["closed"], true, "{preset}: tile {i}");
        assert_eq!(tile["manifold"], true, "{preset}: tile {i}");
        assert_eq!(tile["outward"], true, "{preset}: tile {i}");
        assert_eq!(tile["index"], i);
        assert_eq!(tile["faces"], object.triangles.len(), "{preset}: tile {i}");
        assert_eq!(tile["vertices"], object.vertices.len(), "{preset}: tile {i}");
        let neighbors: Vec<u64> = tile["neighbors"]
            .as_array()
            .expect("neighbors")
            .iter()
            .map(|n| n.as_u64().expect("id"))
            .collect();
        assert!(neighbors.windows(2).all(|p| p[0] < p[1]), "{preset}: neighbours sorted and unique");
        assert!(neighbors.iter().all(|&n| (n as usize) < tiles.len()), "{preset}: neighbour ids in range");
        assert!(tile["shape"].as_u64().expect("shape") < report["unique_shapes"].as_u64().expect("count"));
        sum += volume;
    }
    let domain_volume = w * h * t;
    assert!(relative_error(number(&report["domain_volume"]), domain_volume) < 1e-15);
    if report["tiling"] == true {
        assert!(relative_error(sum, domain_volume) <= VOLUME_TOLERANCE, "{preset}: OBJ volume {sum}");
        let reported = number(&report["volume_sum"]);
        assert!(relative_error(reported, domain_volume) <= VOLUME_TOLERANCE, "{preset}: {reported}");
        assert!(number(&report["volume_error"]) <= VOLUME_TOLERANCE, "{preset}");
    } else {
        assert!(sum > 0.0 && sum < domain_volume, "{preset}: a lattice hollows the domain out: {sum}");
    }
}

#[test]
fn presets_are_listed_one_per_line_as_name_tab_description() {
    let output = run_ok(&["presets"]);
    let text = stdout(&output);
    let mut names = Vec::new();
    for line in text.lines() {
        assert_eq!(line.matches('\t').count(), 1, "exactly one TAB in {line:?}");
        let (name, description) = line.split_once('\t').expect("a TAB");
        assert!(!name.is_empty() && !name.contains(' '), "name {name:?}");
        assert!(!description.trim().is_empty(), "{name} has a description");
        names.push(name.to_string());
    }
    let mut unique = names.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "names are unique: {names:?}");
    for required in ["hex-quad-hex", "pent-quad-pent"] {
        assert!(names.iter().any(|n| n == required), "{required} listed: {names:?}");
    }

    let params = preset_params();
    assert_eq!(params.len(), names.len(), "--params lists the same presets");
    assert!(names.iter().all(|n| params.contains_key(n)));
}

#[test]
fn every_preset_generates_a_valid_obj_and_report() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (name, _) in presets() {
        let (obj, report) = generate(dir.path(), &name, &format!("{name}.obj"), &[]);
        assert_eq!(report["valid"], true, "{name}: report {report}");
        assert_eq!(report["grid"], serde_json::json!([1, 1]));
        assert_eq!(report["recipe"]["preset"], name.as_str(), "{name}: recipe");
        assert!(report["recipe"]["params"].is_object(), "{name}: recipe params");
        assert!(report["unique_shapes"].as_u64().expect("unique_shapes") >= 1);
        // Lofts are built from layers; Generalized Abeille Tiles (3D Voronoi) have none.
        let loft = !report["recipe"]["params"]["layers"].is_null();
        let layers = report["layers"].as_u64().expect("layers");
        assert!(if loft { layers >= 2 } else { layers == 0 }, "{name}: {layers} layers");
        for event in report["topology_events"].as_array().expect("topology_events") {
            let z = number(&event["z"]);
            assert!(z >= 0.0 && z <= domain_size(&report)[2], "{name}: event at {z}");
            assert!(event["valence"].as_u64().expect("valence") >= 4, "{name}: {event}");
            assert!(event["sites"].is_array());
        }
        check_domain(&name, &parse_obj(&obj), &report);
    }
}

/// The defaults of `hex-quad-hex` and `pent-quad-pent` show their topology shift: 4-valent
/// vertices at the quad layer.
#[test]
fn quad_presets_report_four_valent_topology_events() {
    let dir = tempfile::tempdir().expect("temp dir");
    for name in ["hex-quad-hex", "pent-quad-pent"] {
        let (_, report) = generate(dir.path(), name, &format!("{name}.obj"), &[]);
        let events = report["topology_events"].as_array().expect("topology_events");
        assert!(!events.is_empty(), "{name} has topology events");
        assert!(events.iter().all(|e| e["valence"] == 4), "{name}: {events:?}");
    }
}

/// Welds the vertices of all objects (within `tolerance`, Chebyshev) into shared ids.
struct Welder {
    tolerance: f64,
    cells: HashMap<[i64; 3], Vec<usize>>,
    points: Vec<[f64; 3]>,
}

impl Welder {
    fn id(&mut self, p: [f64; 3]) -> usize {
        let key = p.map(|c| (c / self.tolerance).floor() as i64);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let cell = [key[0] + dx, key[1] + dy, key[2] + dz];
                    for &id in self.cells.get(&cell).into_iter().flatten() {
                        let q = self.points[id];
                        if (0..3).all(|k| (p[k] - q[k]).abs() <= self.tolerance) {
                            return id;
                        }
                    }
                }
            }
        }
        self.points.push(p);
        self.cells.entry(key).or_default().push(self.points.len() - 1);
        self.points.len() - 1
    }
}

/// A triangle up to rotation, orientation kept.
fn oriented_key(t: [usize; 3]) -> [usize; 3] {
    let k = (0..3).min_by_key(|&k| t[k]).expect("three corners");
    [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
}

/// The faces of a `3 x 3` grid match across domain borders: after welding, every triangle of
/// the centre cell's tiles that is not a cap has its reversed twin in another instance, no
/// oriented triangle is claimed twice, and the unmatched triangles (the block's outer
/// surface) are closed and enclose `9 W H T`.
fn check_grid_faces(preset: &str, objects: &[Object], report: &Value) {
    let [w, h, t] = domain_size(report);
    let tolerance = WELD_TOLERANCE * (w * w + h * h + t * t).sqrt();
    let mut welder = Welder { tolerance, cells: HashMap::new(), points: Vec::new() };
    let welded: Vec<Vec<[usize; 3]>> = objects
        .iter()
        .map(|o| o.triangles.iter().map(|tri| tri.map(|i| welder.id(o.vertices[i]))).collect())
        .collect();

    let mut owner: HashMap<[usize; 3], usize> = HashMap::new();
    for (o, triangles) in welded.iter().enumerate() {
        for &tri in triangles {
            assert!(
                tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2],
                "{preset}: degenerate triangle"
            );
            let previous = owner.insert(oriented_key(tri), o);
            assert!(previous.is_none(), "{preset}: one oriented triangle in objects {previous:?} and {o}");
        }
    }
    let twin = |tri: [usize; 3], o: usize| {
        owner.get(&oriented_key([tri[0], tri[2], tri[1]])).is_some_and(|&other| other != o)
    };
    let on_cap = |tri: [usize; 3]| {
        let z = tri.map(|i| welder.points[i][2]);
        z.iter().all(|z| z.abs() <= tolerance) || z.iter().all(|z| (z - t).abs() <= tolerance)
    };

    let mut interior_faces = 0;
    for (o, object) in objects.iter().enumerate() {
        if !object.name.ends_with("_1_1") {
            continue;
        }
        for &tri in &welded[o] {
            if !on_cap(tri) {
                assert!(twin(tri, o), "{preset}: a face of {} has no mirror in a neighbour", object.name);
                interior_faces += 1;
            }
        }
    }
    assert!(interior_faces > 0, "{preset}: the centre cell has interface faces");

    let outer: Vec<[usize; 3]> = welded
        .iter()
        .enumerate()
        .flat_map(|(o, ts)| ts.iter().copied().filter(move |&tri| !twin(tri, o)))
        .collect();
    assert!(is_closed(&outer), "{preset}: the outer surface of the block is closed");
    let volume = signed_volume(&welder.points, &outer);
    assert!(relative_error(volume, 9.0 * w * h * t) <= VOLUME_TOLERANCE, "{preset}: block volume {volume}");
}

#[test]
fn a_3x3_grid_names_every_instance_and_its_faces_match_across_borders() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (name, _) in presets() {
        let (single, _) = generate(dir.path(), &name, &format!("{name}.obj"), &[]);
        let tiles = parse_obj(&single).len();
        let (obj, report) = generate(dir.path(), &name, &format!("{name}-3x3.obj"), &["--grid", "3x3"]);
        assert_eq!(report["grid"], serde_json::json!([3, 3]));
        assert_eq!(report["valid"], true, "{name}");
        let objects = parse_obj(&obj);
        assert_eq!(objects.len(), 9 * tiles, "{name}: 9x the objects");
        let mut expected = Vec::new();
        for gy in 0..3 {
            for gx in 0..3 {
                expected.extend((0..tiles).map(|i| format!("tile_{i}_{gx}_{gy}")));
            }
        }
        let names: Vec<&str> = objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, expected, "{name}: instance names");
        if report["tiling"] == true {
            check_grid_faces(&name, &objects, &report);
        }
    }
}

#[test]
fn the_face_check_catches_a_gap() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (obj, report) = generate(dir.path(), "hex-quad-hex", "g.obj", &["--grid", "3x3"]);
    let mut objects = parse_obj(&obj);
    let centre = objects.iter().position(|o| o.name == "tile_0_1_1").expect("centre tile");
    let [w, h, t] = domain_size(&report);
    // Move one tile of the centre cell by a hair more than the welding distance.
    let shift = 10.0 * WELD_TOLERANCE * (w * w + h * h + t * t).sqrt();
    objects[centre].vertices.iter_mut().for_each(|v| v[0] += shift);
    let caught = std::panic::catch_unwind(|| check_grid_faces("moved", &objects, &report));
    assert!(caught.is_err(), "a moved tile must fail the face check");
}

#[test]
fn every_mesh_format_is_written() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (_, report) = generate(dir.path(), "pent-quad-pent", "p.obj", &[]);
    let triangles: u64 =
        report["tiles"].as_array().expect("tiles").iter().map(|t| t["faces"].as_u64().expect("faces")).sum();
    for extension in ["stl", "ply", "3mf", "STL"] {
        let (path, _) = generate(dir.path(), "pent-quad-pent", &format!("p.{extension}"), &[]);
        let bytes = std::fs::read(&path).expect("mesh written");
        assert!(!bytes.is_empty(), "{extension}");
        match extension.to_ascii_lowercase().as_str() {
            "stl" => {
                let count = u32::from_le_bytes(bytes[80..84].try_into().expect("4 bytes"));
                assert_eq!(u64::from(count), triangles, "STL triangle count");
                assert_eq!(bytes.len() as u64, 84 + 50 * triangles, "binary STL size");
            }
            "ply" => assert!(bytes.starts_with(b"ply\n"), "PLY header"),
            _ => assert!(bytes.starts_with(b"PK"), "3MF is a zip package"),
        }
    }
}

/// The three kinds of sites file: point curves, analytic curves, and a layer stack.
fn site_files() -> Vec<(&'static str, Value)> {
    vec![
        (
            "points",
            serde_json::json!({
                "domain": {"size": [2.0, 2.0, 1.0]},
                "curves": [
                    {"points": [[0.5, 0.5, 0.0], [0.7, 0.5, 1.0]], "interpolation": "linear"},
                    {"points": [[1.5, 0.5, 0.0], [1.3, 0.6, 0.5], [1.5, 0.5, 1.0]], "interpolation": "hermite"},
                    {"points": [[0.5, 1.5, 0.0], [0.5, 1.5, 1.0]]},
                    {"points": [[1.5, 1.5, 0.0], [1.6, 1.2, 1.0]], "interpolation": "linear"}
                ],
                "tolerance": 1e-3
            }),
        ),
        (
            "analytic",
            serde_json::json!({
                "domain": {"size": [2.0, 2.0, 1.0]},
                "curves": [
                    {"cosine": {"centre": [0.5, 0.5], "amplitude": [0.1, 0.05], "cycles": 1}},
                    {"circular": {"centre": [1.5, 0.5], "radius": 0.1, "turns": 0.5}},
                    {"points": [[0.5, 1.5, 0.0], [0.6, 1.4, 0.5], [0.5, 1.5, 1.0]],
                     "interpolation": "hermite", "tangents": [[0, 0], [0.1, 0], [0, 0]]},
                    {"points": [[1.5, 1.5, 0.0], [1.6, 1.2, 1.0]]}
                ],
                "min_layers": 8
            }),
        ),
        (
            "layers",
            serde_json::json!({
                "domain": {"size": [1.0, 1.0, 1.0]},
                "layers": [
                    {"z": 0.0, "group": "p4", "motif": [[0.1, 0.2]]},
                    {"z": 0.5, "points": [[0.27, 0.22], [0.74, 0.3], [0.71, 0.76], [0.2, 0.69]]},
                    {"z": 1.0, "group": "p4", "motif": [[0.2, 0.1]]}
                ],
                "matching": "nearest",
                "interpolation": "hermite"
            }),
        ),
    ]
}

#[test]
fn site_files_generate_valid_tilings() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (kind, json) in site_files() {
        let sites = dir.path().join(format!("{kind}.json"));
        std::fs::write(&sites, json.to_string()).expect("sites file");
        let size: Vec<f64> = json["domain"]["size"].as_array().expect("size").iter().map(number).collect();
        for grid in ["1x1", "3x3"] {
            let out = dir.path().join(format!("{kind}-{grid}.obj"));
            let report_path = dir.path().join(format!("{kind}-{grid}.json"));
            run_ok(&[
                "generate",
                "--sites",
                path_str(&sites),
                "--grid",
                grid,
                "-o",
                path_str(&out),
                "--report",
                path_str(&report_path),
            ]);
            let report = read_json(&report_path);
            assert_eq!(report["valid"], true, "{kind}: {report}");
            assert_eq!(report["tiling"], true);
            assert!(report["recipe"].is_null());
            assert_eq!(domain_size(&report).as_slice(), size.as_slice());
            let objects = parse_obj(&out);
            if grid == "1x1" {
                check_domain(kind, &objects, &report);
            } else {
                check_grid_faces(kind, &objects, &report);
            }
        }
    }
}

#[test]
fn clearance_shrinks_the_exported_tiles_only() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (obj, report) = generate(dir.path(), "hex-quad-hex", "c.obj", &["--clearance", "0.01"]);
    assert_eq!(report["valid"], true);
    assert!((number(&report["clearance"]) - 0.01).abs() < 1e-15);
    let [w, h, t] = domain_size(&report);
    let objects = parse_obj(&obj);
    let mut sum = 0.0;
    for object in &objects {
        assert!(is_closed(&object.triangles), "{} stays closed", object.name);
        sum += signed_volume(&object.vertices, &object.triangles);
    }
    assert!(sum > 0.0 && sum < w * h * t * (1.0 - 1e-4), "shrunk volume {sum}");
    assert!(relative_error(number(&report["volume_sum"]), w * h * t) <= VOLUME_TOLERANCE);
}

/// `generate` followed by `extra`.
fn generate_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["generate"];
    args.extend_from_slice(extra);
    args
}

/// Runs `args` expecting exit code 1, an `error:` line naming every item of `mentions`, and
/// an output directory that is still empty.
fn fails(dir: &Path, args: &[&str], mentions: &[&str]) {
    let output = tessera(args);
    let message = stderr(&output);
    assert_eq!(output.status.code(), Some(1), "tessera {args:?}: {message}");
    assert!(message.starts_with("error: "), "{message}");
    for item in mentions {
        assert!(
            message.to_lowercase().contains(&item.to_lowercase()),
            "{args:?}: {message:?} names {item:?}"
        );
    }
    let left: Vec<PathBuf> =
        std::fs::read_dir(dir).expect("dir readable").map(|e| e.expect("entry").path()).collect();
    assert!(left.is_empty(), "{args:?} left {left:?}");
}

#[test]
fn bad_input_exits_1_naming_the_problem_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("x.obj");
    let out = path_str(&out);
    let report = dir.path().join("r.json");
    let report = path_str(&report);
    let key = preset_params()["hex-quad-hex"].first().cloned().expect("hex-quad-hex has parameters");
    let nan = format!("{key}=NaN");
    let inf = format!("{key}=inf");
    let word = format!("{key}=wide");
    let unknown = dir.path().join("x.xyz");
    let unknown = path_str(&unknown);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (generate_args(&["no-such-preset", "-o", out]), vec!["no-such-preset"]),
        (generate_args(&["hex-quad-hex", "--set", "bogus=1", "-o", out]), vec!["bogus"]),
        (generate_args(&["hex-quad-hex", "--set", &nan, "-o", out]), vec![key.as_str(), "nan"]),
        (generate_args(&["hex-quad-hex", "--set", &inf, "-o", out]), vec![key.as_str(), "inf"]),
        (generate_args(&["hex-quad-hex", "--set", &word, "-o", out]), vec![key.as_str(), "wide"]),
        (generate_args(&["hex-quad-hex", "--grid", "0x3", "-o", out]), vec!["0x3"]),
        (generate_args(&["hex-quad-hex", "--grid", "5000x5000", "-o", out]), vec!["5000x5000", "budget"]),
        (generate_args(&["hex-quad-hex", "-o", "/nonexistent/dir/x.obj"]), vec!["/nonexistent/dir/x.obj"]),
        (
            generate_args(&["hex-quad-hex", "-o", out, "--report", "/nonexistent/dir/r.json"]),
            vec!["/nonexistent/dir/r.json"],
        ),
        (generate_args(&["hex-quad-hex", "-o", unknown]), vec!["x.xyz", ".obj"]),
        (generate_args(&["hex-quad-hex", "-o", out, "--clearance", "-0.5"]), vec!["clearance"]),
        (
            generate_args(&["hex-quad-hex", "-o", out, "--report", report, "--clearance", "100"]),
            vec!["too large"],
        ),
        (generate_args(&["--sites", "/nonexistent/sites.json", "-o", out]), vec!["/nonexistent/sites.json"]),
    ];
    for (args, mentions) in &cases {
        fails(dir.path(), args, mentions);
    }

    let broken = dir.path().join("broken.json");
    let bad_sites: [(&str, &[&str]); 5] = [
        ("{ not json", &["broken.json", "line 1"]),
        (r#"{"domain": {"size": [1, 1, 1]}, "curves": []}"#, &["empty"]),
        (
            r#"{"domain": {"size": [1, 1, 1]}, "curves": [
                {"points": [[0.2, 0.2, 0.0], [0.2, 0.2, 1.0]]},
                {"points": [[0.6, 0.6, 0.0], [0.6, 0.6, 0.5]]}]}"#,
            &["curve 1"],
        ),
        (r#"{"domain": {"size": [1, 1, 1]}, "curves": [], "colour": 3}"#, &["colour"]),
        (
            r#"{"domain": {"size": [1, 1, 1]}, "layers": [
                {"z": 0, "group": "p7", "motif": [[0.1, 0.2]]}, {"z": 1, "points": [[0.5, 0.5]]}]}"#,
            &["p7"],
        ),
    ];
    for (text, mentions) in bad_sites {
        std::fs::write(&broken, text).expect("sites file");
        let args = ["generate", "--sites", path_str(&broken), "-o", out];
        let output = tessera(&args);
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(1), "{text}: {message}");
        assert!(message.starts_with("error: "), "{message}");
        for item in mentions {
            assert!(message.contains(item), "{message:?} names {item:?}");
        }
        assert!(!dir.path().join("x.obj").exists(), "{text}");
    }
}

#[test]
fn usage_errors_exit_2() {
    for args in [
        &["generate", "-o", "x.obj"][..],
        &["generate", "hex-quad-hex"],
        &["generate", "hex-quad-hex", "--sites", "s.json", "-o", "x.obj"],
        &["generate", "hex-quad-hex", "--grid", "3by3", "-o", "x.obj"],
        &["generate", "hex-quad-hex", "--set", "novalue", "-o", "x.obj"],
        &["generate", "hex-quad-hex", "--threads", "0", "-o", "x.obj"],
        &["frobnicate"],
    ] {
        let output = tessera(args);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {}", stderr(&output));
    }
}

#[test]
fn failed_runs_keep_an_existing_output_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("keep.obj");
    std::fs::write(&out, "precious").expect("seed file");
    let output = tessera(&["generate", "hex-quad-hex", "--grid", "0x1", "-o", path_str(&out)]);
    assert_eq!(output.status.code(), Some(1));
    let output =
        tessera(&["generate", "hex-quad-hex", "-o", path_str(&out), "--report", "/nonexistent/r.json"]);
    assert_eq!(output.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&out).expect("still there"), "precious");
    let names: Vec<_> =
        std::fs::read_dir(dir.path()).expect("dir").map(|e| e.expect("entry").file_name()).collect();
    assert_eq!(names, ["keep.obj"], "no temporary files left");
}

#[test]
fn output_does_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (name, _) in presets() {
        let mut files = Vec::new();
        for threads in ["1", "2"] {
            let (obj, report) = generate(
                dir.path(),
                &name,
                &format!("{name}-{threads}.obj"),
                &["--threads", threads, "--grid", "2x1"],
            );
            files.push((std::fs::read(obj).expect("OBJ"), report));
        }
        assert!(files[0].0 == files[1].0, "{name}: OBJ differs between 1 and 2 threads");
        assert_eq!(files[0].1, files[1].1, "{name}: report differs between 1 and 2 threads");
    }
}

#[test]
fn demo_writes_every_format_and_a_valid_report() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("demo");
    let output = run_ok(&["demo", "-o", path_str(&out)]);
    let text = stdout(&output);
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .expect("demo dir")
        .map(|e| e.expect("entry").file_name().into_string().expect("UTF-8"))
        .collect();
    files.sort();
    let mut expected =
        vec!["hex-quad-hex.3mf", "hex-quad-hex.obj", "hex-quad-hex.ply", "hex-quad-hex.stl", "report.json"];
    // A build with the `usd` feature (as scripts/demo.sh makes it) adds the USD stages.
    if cfg!(feature = "usd") {
        expected.extend(["hex-quad-hex.usda", "hex-quad-hex.usdc"]);
        expected.sort();
    }
    assert_eq!(files, expected);
    for file in &files {
        assert!(std::fs::metadata(out.join(file)).expect("file").len() > 0, "{file} is empty");
        assert!(text.contains(file.as_str()), "stdout names {file}: {text}");
    }
    let report = read_json(&out.join("report.json"));
    assert_eq!(report["valid"], true);
    assert_eq!(report["grid"], serde_json::json!([3, 3]));
    assert_eq!(report["recipe"]["preset"], "hex-quad-hex");
    assert!(text.contains("valid"), "{text}");
    check_grid_faces("demo", &parse_obj(&out.join("hex-quad-hex.obj")), &report);
}

/// The README documents what the CLI offers: every preset and the two scripts; the README
/// with the pages of docs/ (docs/cli.md) every report field.
#[test]
fn readme_lists_every_preset_and_report_field() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md at the repository root");
    for (name, _) in presets() {
        assert!(readme.contains(&format!("`{name}`")), "README lists preset {name}");
    }
    // The report fields are documented in the README or a page of docs/ (docs/cli.md).
    let mut pages: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ at the repository root")
        .map(|entry| entry.expect("docs/ entry").path())
        .filter(|path| path.extension().is_some_and(|ext| ext == "md"))
        .collect();
    pages.sort();
    let mut docs = readme.clone();
    for page in &pages {
        docs.push_str(&std::fs::read_to_string(page).expect("readable docs page"));
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let (_, report) = generate(dir.path(), "pent-quad-pent", "r.obj", &[]);
    let fields = report.as_object().expect("report object").keys().cloned();
    let tile_fields = report["tiles"][0].as_object().expect("tile object").keys().cloned();
    for field in fields.chain(tile_fields) {
        assert!(docs.contains(&format!("`{field}`")), "README or docs/*.md documents report field {field}");
    }
    for command in ["scripts/demo.sh", "scripts/test.sh"] {
        assert!(readme.contains(command), "README shows {command}");
        assert!(root.join(command).is_file(), "{command} exists");
    }
}

/// Usage errors a newcomer makes get a message that says what to give.
#[test]
fn zero_threads_and_negative_domains_are_explained() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("x.obj");
    let zero = tessera(&["generate", "hex-quad-hex", "-o", out.to_str().expect("utf-8"), "--threads", "0"]);
    assert_eq!(zero.status.code(), Some(2));
    let text = String::from_utf8_lossy(&zero.stderr);
    assert!(text.contains("from 1 to 1024") && text.contains("--threads"), "{text}");
    assert!(!out.exists());
    let points = dir.path().join("p.txt");
    std::fs::write(&points, "0.5 0.5 0.5\n").expect("points written");
    let cells = dir.path().join("c.json");
    let negative = tessera(&[
        "voronoi",
        "--points",
        points.to_str().expect("utf-8"),
        "--domain",
        "-1,1,1",
        "-o",
        cells.to_str().expect("utf-8"),
    ]);
    assert_eq!(negative.status.code(), Some(1));
    let text = String::from_utf8_lossy(&negative.stderr);
    assert!(text.contains("invalid domain") && text.contains("W = -1"), "{text}");
    assert!(!cells.exists());
}

/// A report (or its recipe) regenerates its assembly byte for byte: `generate --recipe`.
#[test]
fn a_report_regenerates_its_assembly() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = |name: &str| dir.path().join(name).to_str().expect("utf-8").to_string();
    run_ok(&[
        "generate",
        "pent-quad-pent",
        "--set",
        "nx=2",
        "-o",
        &path("a.obj"),
        "--report",
        &path("a.json"),
    ]);
    run_ok(&["generate", "--recipe", &path("a.json"), "-o", &path("b.obj"), "--report", &path("b.json")]);
    let read = |name: &str| std::fs::read(dir.path().join(name)).expect("written");
    assert_eq!(read("a.obj"), read("b.obj"));
    assert_eq!(read("a.json"), read("b.json"));
    // The recipe alone, with a parameter overridden.
    let report: serde_json::Value = serde_json::from_slice(&read("a.json")).expect("json");
    std::fs::write(dir.path().join("r.json"), report["recipe"].to_string()).expect("recipe written");
    run_ok(&[
        "generate",
        "--recipe",
        &path("r.json"),
        "--set",
        "nx=1",
        "-o",
        &path("c.obj"),
        "--report",
        &path("c.json"),
    ]);
    let c: serde_json::Value = serde_json::from_slice(&read("c.json")).expect("json");
    assert_eq!(c["recipe"]["params"]["nx"], 1.0);
    assert_eq!(c["tile_count"].as_u64(), report["tile_count"].as_u64().map(|n| n / 2));
    // A report of a sites file has no recipe: the error says what regenerates it.
    run_ok(&[
        "generate",
        "--sites",
        "../tests/data/weave.json",
        "-o",
        &path("w.obj"),
        "--report",
        &path("w.json"),
    ]);
    let out = tessera(&["generate", "--recipe", &path("w.json"), "-o", &path("x.obj")]);
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("w.json") && text.contains("sites file"), "{text}");
    assert!(!dir.path().join("x.obj").exists());
}

#[test]
fn every_example_runs_through_the_cli() {
    // examples/ (README: Quick start): every file goes through the command that uses it.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    let dir = tempfile::tempdir().expect("temp dir");
    let out = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let mut seen = Vec::new();
    for entry in std::fs::read_dir(&root).expect("examples/ exists") {
        let path = entry.expect("entry").path();
        let name = path.file_name().expect("name").to_string_lossy().into_owned();
        let file = path.to_string_lossy().into_owned();
        match name.as_str() {
            "recipe.json" => {
                run_ok(&["generate", "--recipe", &file, "-o", &out("recipe.obj")]);
            }
            n if n.ends_with(".json") => {
                let report = out(&format!("{n}.report.json"));
                run_ok(&["generate", "--sites", &file, "-o", &out(&format!("{n}.obj")), "--report", &report]);
                assert_eq!(read_json(Path::new(&report))["valid"], Value::Bool(true), "{n}");
            }
            "points.txt" => {
                run_ok(&[
                    "voronoi",
                    "--points",
                    &file,
                    "--domain",
                    "1,1,1",
                    "--periodic",
                    "xyz",
                    "-o",
                    &out("cells.json"),
                ]);
            }
            "blocks.obj" => {
                let stands = tessera(&["equilibrium", "--mesh", &file, "--fixed", "Ground"]);
                assert_eq!(stands.status.code(), Some(0), "the lintel stands: {}", stderr(&stands));
                let locked = tessera(&["interlock", "--mesh", &file, "--fixed", "Ground"]);
                assert!(matches!(locked.status.code(), Some(0 | 3)), "a verdict: {}", stderr(&locked));
            }
            // Study files and their sites template: tests/python/test_explore.py runs every one.
            "README.md" | "script.py" | "studies" => {}
            other => panic!("examples/{other}: no test runs it"),
        }
        seen.push(name);
    }
    seen.sort();
    assert_eq!(
        seen,
        [
            "README.md",
            "blocks.obj",
            "curves.json",
            "layers.json",
            "points.txt",
            "recipe.json",
            "script.py",
            "skeletons.json",
            "studies",
            "weave.json"
        ]
    );
    // The layer stack's 12 tiles are one shape (one p6 orbit).
    let report = read_json(&dir.path().join("layers.json.report.json"));
    assert_eq!(report["unique_shapes"], 1);
}

/// One `.npy` member of an archive: its header dict and its raw little-endian data.
fn npy(zip: &mut zip::ZipArchive<std::fs::File>, name: &str) -> (String, Vec<u8>) {
    let mut bytes = Vec::new();
    zip.by_name(&format!("{name}.npy")).expect("member").read_to_end(&mut bytes).expect("read");
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00", "{name}: npy 1.0 magic");
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    (String::from_utf8(bytes[10..10 + len].to_vec()).expect("ascii"), bytes[10 + len..].to_vec())
}

/// `tessera voronoi -o CELLS.npz` holds the cells of the JSON output: volumes, neighbours,
/// images and face polygons, through the offsets arrays.
#[test]
fn voronoi_npz_holds_the_json_cells() {
    let dir = tempfile::tempdir().expect("temp dir");
    let points = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/points.txt");
    let points = points.to_str().expect("utf-8");
    let out = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    for periodic in ["xy", "xyz"] {
        let common = ["voronoi", "--points", points, "--domain", "1,1,1", "--periodic", periodic, "-o"];
        run_ok(&[&common[..], &[&out("c.json")]].concat());
        run_ok(&[&common[..], &[&out("c.npz")]].concat());
        let json = read_json(&dir.path().join("c.json"));
        let cells = json["cells"].as_array().expect("cells");
        let mut zip = zip::ZipArchive::new(std::fs::File::open(out("c.npz")).expect("npz")).expect("zip");
        let f64s = |b: &[u8]| -> Vec<f64> {
            b.chunks(8).map(|c| f64::from_le_bytes(c.try_into().expect("8"))).collect()
        };
        let i64s = |b: &[u8]| -> Vec<i64> {
            b.chunks(8).map(|c| i64::from_le_bytes(c.try_into().expect("8"))).collect()
        };
        let i32s = |b: &[u8]| -> Vec<i32> {
            b.chunks(4).map(|c| i32::from_le_bytes(c.try_into().expect("4"))).collect()
        };
        let (header, volume) = npy(&mut zip, "volume");
        assert!(header.contains(&format!("'shape': ({},)", cells.len())), "{header}");
        let volume = f64s(&volume);
        let (header, vertices) = npy(&mut zip, "vertices");
        assert!(header.contains("'descr': '<f8'") && header.contains(", 3)"), "{header}");
        let vertices = f64s(&vertices);
        let vertex_offsets = i64s(&npy(&mut zip, "vertex_offsets").1);
        let face_offsets = i64s(&npy(&mut zip, "face_offsets").1);
        let face_vertex_offsets = i64s(&npy(&mut zip, "face_vertex_offsets").1);
        let face_vertices = i64s(&npy(&mut zip, "face_vertices").1);
        let neighbor = i64s(&npy(&mut zip, "face_neighbor").1);
        let image = i32s(&npy(&mut zip, "face_image").1);
        assert_eq!(f64s(&npy(&mut zip, "domain").1), [1.0, 1.0, 1.0]);
        assert_eq!(npy(&mut zip, "periodic").1, [1, 1, (periodic == "xyz") as u8]);
        assert_eq!(vertex_offsets.len(), cells.len() + 1);
        assert_eq!(*vertex_offsets.last().expect("offsets") as usize * 3, vertices.len());
        for (i, cell) in cells.iter().enumerate() {
            assert_eq!(cell["volume"].as_f64(), Some(volume[i]), "cell {i}");
            let faces = cell["faces"].as_array().expect("faces");
            let (f0, f1) = (face_offsets[i] as usize, face_offsets[i + 1] as usize);
            assert_eq!(faces.len(), f1 - f0, "cell {i}: faces");
            let (v0, v1) = (vertex_offsets[i], vertex_offsets[i + 1]);
            for (k, face) in faces.iter().enumerate() {
                let f = f0 + k;
                let expected = match &face["neighbor"] {
                    Value::String(wall) if wall == "bottom" => -1,
                    Value::String(_) => -2,
                    n => n.as_i64().expect("id"),
                };
                assert_eq!(neighbor[f], expected, "cell {i} face {k}");
                let img: Vec<i64> = face["image"]
                    .as_array()
                    .expect("image")
                    .iter()
                    .map(|v| v.as_i64().expect("int"))
                    .collect();
                assert_eq!(image[3 * f..3 * f + 3].iter().map(|&v| v as i64).collect::<Vec<_>>(), img);
                let polygon = face["vertices"].as_array().expect("vertices");
                let ids =
                    &face_vertices[face_vertex_offsets[f] as usize..face_vertex_offsets[f + 1] as usize];
                assert_eq!(ids.len(), polygon.len(), "cell {i} face {k}");
                for (&v, p) in ids.iter().zip(polygon) {
                    assert!((v0..v1).contains(&v), "cell {i}: vertex {v} of another cell");
                    let xyz: Vec<f64> =
                        p.as_array().expect("xyz").iter().map(|c| c.as_f64().expect("f64")).collect();
                    assert_eq!(&vertices[3 * v as usize..3 * v as usize + 3], &xyz[..], "cell {i} face {k}");
                }
            }
        }
    }
    // Another extension is refused before any work, naming both formats.
    let bad = tessera(&["voronoi", "--points", points, "--domain", "1,1,1", "-o", &out("c.txt")]);
    assert_eq!(bad.status.code(), Some(1));
    let text = String::from_utf8_lossy(&bad.stderr);
    assert!(text.contains(".json") && text.contains(".npz"), "{text}");
    assert!(!dir.path().join("c.txt").exists());
    let left: Vec<_> =
        std::fs::read_dir(dir.path()).expect("dir").map(|e| e.expect("entry").file_name()).collect();
    assert_eq!(left.len(), 2, "only c.json and c.npz: {left:?}");
}
