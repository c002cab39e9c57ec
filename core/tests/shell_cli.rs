//! `--shell` on the CLI: `generate` writes the mapped tiles (read back here from the OBJ and
//! checked closed, with the volume of the report), the report carries the shell's checks,
//! `interlock` holds a dome by its rim, and a bad spec is a named error with exit code 1 and
//! nothing written; a surface from an OBJ with a UV map (`--shell-surface`) the same.
use std::collections::HashMap;
use std::process::Command;

fn tessera() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tessera"))
}

/// Per OBJ object: its vertices (global, 1-based in the file) and faces.
fn read_obj(text: &str) -> Vec<(String, Vec<[usize; 3]>)> {
    let mut objects: Vec<(String, Vec<[usize; 3]>)> = Vec::new();
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("o") => objects.push((words.next().unwrap_or("").to_string(), Vec::new())),
            Some("f") => {
                let ids: Vec<usize> =
                    words.map(|w| w.split('/').next().unwrap_or("").parse().expect("face index")).collect();
                let last = objects.last_mut().expect("a face before any object");
                last.1.push([ids[0], ids[1], ids[2]]);
            }
            _ => {}
        }
    }
    objects
}

fn vertices(text: &str) -> Vec<[f64; 3]> {
    text.lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|w| w.parse().expect("coordinate")).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

#[test]
fn generate_writes_a_closed_dome_and_its_report() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (obj, report) = (dir.path().join("dome.obj"), dir.path().join("dome.json"));
    let out = tessera()
        .args(["generate", "pa2d", "--grid", "9x2", "--shell", "sphere:radius=3.8,angle=80", "-o"])
        .arg(&obj)
        .arg("--report")
        .arg(&report)
        .output()
        .expect("run tessera");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("shell sphere:radius=3.8,angle=80: valid: 72 tiles"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
    let shell = &json["shell"];
    assert_eq!(shell["valid"], true);
    assert_eq!(shell["closed"], serde_json::json!([true, false]));
    let text = std::fs::read_to_string(&obj).expect("obj");
    let (objects, total) = closed_objects(&text);
    assert_eq!(objects, 72);
    let volume = shell["volume"].as_f64().expect("volume");
    assert!((total - volume).abs() < 1e-4 * volume, "file {total} vs report {volume}");
}

/// The objects of an OBJ text, each checked closed (each directed edge once, its reverse
/// once), and their volumes together, from the file.
fn closed_objects(text: &str) -> (usize, f64) {
    let points = vertices(text);
    let objects = read_obj(text);
    let mut total = 0.0;
    for (name, faces) in &objects {
        let mut edges: HashMap<(usize, usize), i32> = HashMap::new();
        for f in faces {
            for k in 0..3 {
                *edges.entry((f[k], f[(k + 1) % 3])).or_default() += 1;
            }
            let [a, b, c] = f.map(|i| points[i - 1]);
            total += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0;
        }
        // Positions are written rounded: match edges by index (vertices are shared per object).
        assert!(edges.iter().all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1)), "{name} is open");
    }
    (objects.len(), total)
}

/// A faceted vault (120 degrees of a cylinder of radius 4 about y, 6 long) as an OBJ of
/// quads with a UV map.
fn vault_obj() -> String {
    let (n, m, radius, sweep, length) = (24, 6, 4.0_f64, 120f64.to_radians(), 6.0);
    let mut text = String::from("# a faceted vault\n");
    for j in 0..=m {
        for i in 0..=n {
            let th = (i as f64 / n as f64 - 0.5) * sweep;
            text +=
                &format!("v {} {} {}\n", radius * th.sin(), length * j as f64 / m as f64, radius * th.cos());
        }
    }
    for j in 0..=m {
        for i in 0..=n {
            text += &format!("vt {} {}\n", i as f64 / n as f64, j as f64 / m as f64);
        }
    }
    for j in 0..m {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            let [b, c, d] = [a + 1, a + n + 2, a + n + 1];
            text += &format!("f {a}/{a} {b}/{b} {c}/{c} {d}/{d}\n");
        }
    }
    text
}

#[test]
fn a_surface_from_an_obj_is_tiled_analysed_and_checked() {
    let dir = tempfile::tempdir().expect("temp dir");
    let surface = dir.path().join("vault.obj");
    std::fs::write(&surface, vault_obj()).expect("write the surface");
    let (obj, report) = (dir.path().join("tiles.obj"), dir.path().join("tiles.json"));
    let out = tessera()
        .args(["generate", "pa2d", "--grid", "4x2", "--shell", "surface:thickness=0.5", "--shell-surface"])
        .arg(&surface)
        .arg("-o")
        .arg(&obj)
        .arg("--report")
        .arg(&report)
        .output()
        .expect("run tessera");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
    let shell = &json["shell"];
    assert_eq!(shell["spec"], format!("surface:file={},thickness=0.5", surface.display()));
    assert_eq!(shell["valid"], true);
    let (objects, total) = closed_objects(&std::fs::read_to_string(&obj).expect("obj"));
    assert_eq!(objects, 32);
    let volume = shell["volume"].as_f64().expect("volume");
    assert!((total - volume).abs() < 1e-4 * volume, "file {total} vs report {volume}");
    // About the vault's area (its 24 facets) times the thickness: the tiles reach a little
    // past the surface's edges.
    let area = 24.0 * 2.0 * 4.0 * (120f64.to_radians() / 48.0).sin() * 6.0;
    assert!((volume / (0.5 * area) - 1.0).abs() < 0.05, "volume {volume} vs {}", 0.5 * area);

    // The same spec from --shell alone; interlock on it (held at its springing lines).
    let spec = format!("surface:file={},tolerance=0.02", surface.display());
    let out = tessera()
        .args(["interlock", "pa2d", "--grid", "4x2", "--no-single", "--shell", &spec])
        .output()
        .expect("run tessera");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(matches!(out.status.code(), Some(0 | 3)), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("interlocked: ") && stdout.contains("fixed tiles: "), "{stdout}");

    // Errors: named, exit code 1, nothing written.
    let flat = dir.path().join("flat.obj");
    std::fs::write(&flat, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("write");
    let missing = dir.path().join("missing.obj");
    let out_obj = dir.path().join("never.obj");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--shell-surface".into(), flat.display().to_string()], "UV (vt)"),
        (vec!["--shell-surface".into(), missing.display().to_string()], "cannot read"),
        (
            vec![
                "--shell".into(),
                "cylinder:radius=3".into(),
                "--shell-surface".into(),
                surface.display().to_string(),
            ],
            "names another surface",
        ),
        (vec!["--shell".into(), "surface:thickness=0.5".into()], "needs file=PATH.obj"),
    ];
    for (args, needle) in cases {
        let out =
            tessera().args(["generate", "pa2d"]).args(&args).arg("-o").arg(&out_obj).output().expect("run");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!out_obj.exists(), "{args:?}: a file was written");
    }
}

#[test]
fn interlock_holds_a_dome_by_its_rim_and_bad_specs_are_named() {
    let out = tessera()
        .args(["interlock", "pa2d", "--grid", "9x2", "--shell", "sphere:radius=3.8,angle=80", "--no-single"])
        .output()
        .expect("run tessera");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("interlocked: true") && stdout.contains("fixed tiles: 9,"), "{stdout}");

    let dir = tempfile::tempdir().expect("temp dir");
    let obj = dir.path().join("t.obj");
    for (spec, needle) in [
        ("torus:R=2,r=0.6", "nx = 6 fits"),
        ("sphere:radius=1,angle=60", "pole"),
        ("cylinder:radius=0.45,angle=90", "fold"),
        ("cone:r=1", "unknown kind"),
    ] {
        let out =
            tessera().args(["generate", "pa2d", "--shell", spec, "-o"]).arg(&obj).output().expect("run");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_ne!(out.status.code(), Some(0), "{spec}");
        assert!(stderr.contains(needle), "{spec}: {stderr}");
        assert!(!obj.exists(), "{spec}: a file was written");
    }
}
