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
