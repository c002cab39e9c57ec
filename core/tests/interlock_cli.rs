//! `tessera interlock`: the report JSON has the keys of issue 7, and bad input is a named
//! error with exit code 1 and no report left behind.
use std::process::Command;

fn tessera() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tessera"))
}

#[test]
fn interlock_writes_a_report_with_verdict_frame_and_witness() {
    let dir = tempfile::tempdir().expect("temp dir");
    let report = dir.path().join("lock.json");
    let out = tessera()
        .args(["interlock", "hex-quad-hex", "--set", "n=2", "--set", "rows=2", "--grid", "3x3", "--report"])
        .arg(&report)
        .output()
        .expect("run tessera");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("interlocked:"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report written")).expect("JSON");
    let interlocked = json["interlocked"].as_bool().expect("interlocked is a bool");
    // Exit status: 0 interlocked, 3 not.
    assert_eq!(
        out.status.code(),
        Some(if interlocked { 0 } else { 3 }),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(json["fixed"].as_array().expect("fixed").len(), 32);
    assert_eq!(json["free"].as_array().expect("free").len(), 4);
    if interlocked {
        assert!(json["witness"].is_null());
    } else {
        assert!(!json["witness"]["moving"].as_array().expect("moving tiles").is_empty());
    }
    assert_eq!(json["single"].as_array().expect("single-block tests").len(), 4);
}

#[test]
fn interlock_names_an_unknown_fixed_tile_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let report = dir.path().join("lock.json");
    let out = tessera()
        .args(["interlock", "hex-quad-hex", "--set", "n=2", "--set", "rows=2", "--grid", "3x3"])
        .args(["--fixed", "tile_0_0_0,tile_7_9_9", "--report"])
        .arg(&report)
        .output()
        .expect("run tessera");
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("tile_7_9_9"), "{stderr}");
    assert!(!report.exists());
    let one = tessera().args(["interlock", "hex-quad-hex", "--grid", "1x1"]).output().expect("run tessera");
    assert_eq!(one.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&one.stderr).contains("no free tile"));
}

#[test]
fn interlock_exits_with_3_when_not_interlocked() {
    let out = tessera().args(["interlock", "scutoid", "--no-single"]).output().expect("run tessera");
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("interlocked: false"));
}

#[test]
fn the_abeille_flat_vault_defaults_to_one_vault_held_by_its_frame() {
    // abeille-flat is not periodic: one domain, the outer ring of its n x n blocks fixed
    // (the blocks reaching the vault's outer bounds), without naming them.
    let dir = tempfile::tempdir().expect("temp dir");
    for n in [3usize, 5] {
        let report = dir.path().join(format!("vault{n}.json"));
        let out = tessera()
            .args(["interlock", "abeille-flat", "--set", &format!("n={n}"), "--no-single", "--report"])
            .arg(&report)
            .output()
            .expect("run tessera");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("warning"), "{stderr}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
        let fixed: Vec<&str> =
            json["fixed"].as_array().expect("fixed").iter().filter_map(|v| v.as_str()).collect();
        assert_eq!(fixed.len(), 4 * (n - 1), "n = {n}: the outer ring");
        // Block (i, j) is tile j n + i; the ring is i or j first or last.
        for k in 0..n * n {
            let (i, j) = (k % n, k / n);
            let ring = i == 0 || j == 0 || i == n - 1 || j == n - 1;
            assert_eq!(fixed.contains(&format!("tile_{k}").as_str()), ring, "n = {n}: tile_{k}");
        }
        assert_eq!(json["free"].as_array().expect("free").len(), (n - 2) * (n - 2));
        // The 3 x 3 vault held by its frame locks (the thesis's reference, 4.3).
        if n == 3 {
            assert_eq!(out.status.code(), Some(0), "{stderr}");
        }
    }
    // Repeating it is allowed, with a warning.
    let out = tessera()
        .args(["interlock", "abeille-flat", "--set", "n=3", "--grid", "2x2", "--no-single"])
        .output()
        .expect("run tessera");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("warning: abeille-flat is not a periodic tiling"), "{stderr}");
}
