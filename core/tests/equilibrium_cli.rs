//! `tessera equilibrium`: the report has the keys of its docs, the exit status is the
//! verdict (0 stands, 3 not, 1 error), `--mesh` takes a user's OBJ blocks (also for
//! `interlock`), and bad input is a named error that leaves no report behind.
use std::path::Path;
use std::process::Command;

fn tessera() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tessera"))
}

/// A fixed floor slab and a 1 x 1 x `h` column standing on it (its foot offset by `shift`
/// from the slab's edge), as OBJ.
fn column_obj(path: &Path, h: f64) {
    let cuboid = |name: &str, lo: [f64; 3], hi: [f64; 3], first: usize| {
        let mut text = format!("o {name}\n");
        for k in 0..8 {
            let x = if k & 1 == 0 { lo[0] } else { hi[0] };
            let y = if k & 2 == 0 { lo[1] } else { hi[1] };
            let z = if k & 4 == 0 { lo[2] } else { hi[2] };
            text.push_str(&format!("v {x} {y} {z}\n"));
        }
        for q in [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]] {
            text.push_str(&format!(
                "f {} {} {} {}\n",
                q[0] + first,
                q[1] + first,
                q[2] + first,
                q[3] + first
            ));
        }
        text
    };
    let text = cuboid("floor", [-2.0, -2.0, -1.0], [2.0, 2.0, 0.0], 1)
        + &cuboid("column", [0.0, 0.0, 0.0], [1.0, 1.0, h], 9);
    std::fs::write(path, text).expect("write obj");
}

#[test]
fn equilibrium_reports_and_exits_with_the_verdict() {
    let dir = tempfile::tempdir().expect("temp dir");
    let report = dir.path().join("eq.json");
    let out = tessera()
        .args(["equilibrium", "hex-quad-hex", "--load", "tile_0_1_1:0,0,-1", "--report"])
        .arg(&report)
        .output()
        .expect("run tessera");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
    for key in
        ["stands", "load_factor", "load_factor_kind", "contacts", "mechanism", "solver", "fixed", "free"]
    {
        assert!(json.get(key).is_some(), "no {key} in the report");
    }
    let contact = &json["contacts"][0];
    for key in ["a", "b", "normal_force", "shear_force", "eccentricity"] {
        assert!(contact.get(key).is_some(), "no {key} in a contact");
    }
    assert!(json["solver"][0]["iterations"].as_u64().is_some());
}

#[test]
fn mesh_blocks_stand_or_tip_by_their_lateral_load() {
    // A column of width 1 and height 4 tips under a horizontal acceleration above
    // b / h = 0.25 g (with enough friction not to slide first).
    let dir = tempfile::tempdir().expect("temp dir");
    let obj = dir.path().join("column.obj");
    column_obj(&obj, 4.0);
    let run = |lateral: &str| {
        tessera()
            .args(["equilibrium", "--mesh"])
            .arg(&obj)
            .args(["--fixed", "floor", "--friction", "0.9", "--lateral", lateral])
            .output()
            .expect("run tessera")
    };
    let calm = run("0.2");
    assert_eq!(calm.status.code(), Some(0), "{}", String::from_utf8_lossy(&calm.stderr));
    let text = String::from_utf8_lossy(&calm.stdout);
    // The load factor on 0.2 g is 0.25 / 0.2 = 1.25.
    let factor: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("load factor: "))
        .and_then(|v| v.parse().ok())
        .expect("a load factor line");
    assert!((factor - 1.25).abs() < 1e-4, "{text}");
    let storm = run("0.3");
    assert_eq!(storm.status.code(), Some(3), "{}", String::from_utf8_lossy(&storm.stderr));
    // The same blocks through interlock: a free-standing column is not interlocked.
    let lock =
        tessera().args(["interlock", "--mesh"]).arg(&obj).args(["--fixed", "floor"]).output().expect("run");
    assert_eq!(lock.status.code(), Some(3), "{}", String::from_utf8_lossy(&lock.stderr));
}

#[test]
fn bad_input_is_named_and_leaves_no_report() {
    let dir = tempfile::tempdir().expect("temp dir");
    let report = dir.path().join("eq.json");
    let obj = dir.path().join("column.obj");
    column_obj(&obj, 2.0);
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["hex-quad-hex".into(), "--friction".into(), "-0.1".into()], "friction -0.1"),
        (vec!["hex-quad-hex".into(), "--density".into(), "-2".into()], "density -2"),
        (
            vec!["hex-quad-hex".into(), "--load".into(), "tile_9_9_9:0,0,-1".into()],
            "no tile named 'tile_9_9_9'",
        ),
        (vec!["hex-quad-hex".into(), "--load".into(), "tile_0_0_0:0,0,-1".into()], "fixed block"),
        (vec!["--mesh".into(), obj.display().to_string()], "needs a generated assembly's grid"),
        (vec!["--mesh".into(), dir.path().join("none.obj").display().to_string()], "cannot read"),
    ];
    for (args, message) in cases {
        let out =
            tessera().arg("equilibrium").args(&args).arg("--report").arg(&report).output().expect("run");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert!(!report.exists(), "{args:?} left a report");
    }
    // An open block in the OBJ: named.
    let text = std::fs::read_to_string(&obj).expect("ok");
    let open: Vec<&str> = text.lines().collect();
    std::fs::write(&obj, open[..open.len() - 1].join("\n")).expect("ok");
    let out =
        tessera().args(["equilibrium", "--mesh"]).arg(&obj).args(["--fixed", "floor"]).output().expect("run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr.contains("block 'column'") && stderr.contains("not closed"), "{stderr}");
}

#[test]
fn a_compressive_strength_makes_the_load_factor_finite() {
    // The 1 x 1 x 2 column (weight 2 x 9.81) pushed down by 10 at its centroid on a floor of
    // strength 100: the contact carries 100 x 1, so λ = (100 - 19.62) / 10.
    let dir = tempfile::tempdir().expect("temp dir");
    let obj = dir.path().join("column.obj");
    let report = dir.path().join("eq.json");
    column_obj(&obj, 2.0);
    let run = |strength: &str, report: &Path| {
        tessera()
            .args(["equilibrium", "--mesh"])
            .arg(&obj)
            .args(["--fixed", "floor", "--load", "column:0,0,-10", "--strength", strength, "--report"])
            .arg(report)
            .output()
            .expect("run tessera")
    };
    let out = run("100", &report);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
    let factor = json["load_factor"].as_f64().expect("a finite load factor");
    assert!((factor - (100.0 - 2.0 * 9.81) / 10.0).abs() < 1e-5, "{factor}");
    let contact = &json["contacts"][0];
    assert!((contact["area"].as_f64().expect("area") - 1.0).abs() < 1e-12);
    // At factor 1 the contact carries 29.62 of its 100: a quarter-share per corner.
    let used = contact["strength_use"].as_f64().expect("strength use");
    assert!((used - 0.2962).abs() < 1e-4, "{used}");
    let bad = run("0", &dir.path().join("bad.json"));
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("compressive strength 0 must be a number > 0"));
    assert!(!dir.path().join("bad.json").exists());
}
