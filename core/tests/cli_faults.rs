//! The `tessera` command line under faults, as a user's system delivers them: Ctrl-C
//! (SIGINT), SIGTERM and SIGKILL while the output is being written, a file-size limit
//! (`ulimit -f`), and the hidden temporaries a killed run leaves behind. The destination must
//! never be replaced by a partial file, and no temporary may outlive the next run.
#![cfg(unix)]

use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

fn tessera() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tessera"))
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("readable directory")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn hidden(dir: &Path) -> Vec<String> {
    names(dir).into_iter().filter(|n| n.starts_with('.')).collect()
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill").args([&format!("-{name}"), &child.id().to_string()]).status();
    assert!(status.is_ok_and(|s| s.success()) || name == "KILL", "kill -{name}");
}

/// Start `generate hex-quad-hex --grid NxN -o big.obj` in `dir` and send `sig` as soon as its
/// temporary file appears; `None` when the run finished first (too fast to catch).
fn interrupt_while_writing(dir: &Path, n: usize, sig: &str) -> Option<(ExitStatus, String)> {
    let grid = format!("{n}x{n}");
    let mut child = tessera()
        .args(["generate", "hex-quad-hex", "--grid", &grid, "-o", "big.obj"])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("tessera starts");
    let start = Instant::now();
    loop {
        if !hidden(dir).is_empty() {
            signal(&child, sig);
            break;
        }
        if child.try_wait().expect("poll").is_some() || start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let output = child.wait_with_output().expect("tessera ends");
    Some((output.status, String::from_utf8_lossy(&output.stderr).into_owned()))
}

/// [`interrupt_while_writing`] on grids growing until the write is caught.
fn caught(dir: &Path, sig: &str) -> (ExitStatus, String) {
    for n in [12, 18, 26] {
        std::fs::write(dir.join("big.obj"), "old").expect("old destination");
        if let Some(outcome) = interrupt_while_writing(dir, n, sig) {
            if !outcome.0.success() {
                return outcome;
            }
        }
    }
    panic!("every run finished before SIG{sig} could be sent");
}

#[test]
fn sigint_and_sigterm_stop_the_write_and_leave_the_old_file() {
    use std::os::unix::process::ExitStatusExt;
    for (sig, number) in [("INT", 2), ("TERM", 15)] {
        let dir = tempfile::tempdir().expect("temp dir");
        let (status, stderr) = caught(dir.path(), sig);
        assert_eq!(status.code(), Some(128 + number), "SIG{sig}: {status:?} {stderr}");
        assert_eq!(status.signal(), None, "handled, not killed by the signal");
        assert!(stderr.contains(&format!("interrupted by SIG{sig}")), "{stderr}");
        assert_eq!(names(dir.path()), ["big.obj"], "SIG{sig}: no temporary left");
        assert_eq!(std::fs::read_to_string(dir.path().join("big.obj")).expect("old file"), "old");
    }
}

#[test]
fn a_run_killed_with_sigkill_leaves_a_temporary_the_next_run_removes() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (status, _) = caught(dir.path(), "KILL");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(9));
    assert_eq!(std::fs::read_to_string(dir.path().join("big.obj")).expect("old file"), "old");
    assert!(!hidden(dir.path()).is_empty(), "SIGKILL cannot be handled: its temporary is left");
    let ok = tessera()
        .args(["generate", "hex-quad-hex", "-o", "big.obj"])
        .current_dir(dir.path())
        .output()
        .expect("tessera runs");
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    assert_eq!(names(dir.path()), ["big.obj"], "the next run removed the leftovers");
    assert!(std::fs::read_to_string(dir.path().join("big.obj")).expect("new file").starts_with('#'));
}

#[test]
fn only_temporaries_of_dead_processes_and_of_this_destination_are_removed() {
    let dir = tempfile::tempdir().expect("temp dir");
    // A process that has ended (its pid is free) and one that is alive while the run happens.
    let mut ended = Command::new("true").spawn().expect("true");
    let dead = ended.id();
    ended.wait().expect("reaped");
    let mut alive = Command::new("sleep").arg("60").spawn().expect("sleep");
    let live = alive.id();
    let stale = [
        format!(".x.obj.{dead}-0.tmp"),
        format!(".x.obj.tessera-{dead}.obj"),
        format!("..x.obj.tessera-{dead}.obj.{dead}-3.tmp"),
    ];
    let kept = [
        format!(".x.obj.{live}-0.tmp"),
        format!(".x.obj.tessera-{live}.obj"),
        ".x.obj.notes".to_string(),
        format!(".y.obj.{dead}-0.tmp"),
        format!(".x.obj.{dead}x-0.tmp"),
        "x.obj.keep".to_string(),
    ];
    for name in stale.iter().chain(&kept) {
        std::fs::write(dir.path().join(name), "leftover").expect("write");
    }
    let ok = tessera()
        .args(["generate", "hex-quad-hex", "-o", "x.obj"])
        .current_dir(dir.path())
        .output()
        .expect("tessera runs");
    let _ = alive.kill();
    let _ = alive.wait();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let mut expected: Vec<String> = kept.to_vec();
    expected.push("x.obj".into());
    expected.sort();
    assert_eq!(names(dir.path()), expected);
}

#[test]
fn a_file_size_limit_is_a_named_error_and_leaves_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    // 256 blocks of 512 bytes: the OBJ of a 4x4 grid is larger.
    let script = format!(
        "ulimit -f 256; exec '{}' generate hex-quad-hex --grid 4x4 -o x.obj",
        env!("CARGO_BIN_EXE_tessera")
    );
    let out = Command::new("sh").args(["-c", &script]).current_dir(dir.path()).output().expect("sh runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot write x.obj") && stderr.contains("file-size limit"), "{stderr}");
    assert!(names(dir.path()).is_empty(), "{:?}", names(dir.path()));
}

#[test]
fn an_over_budget_loft_stops_early_and_names_its_estimate() {
    // 4096 sites at tolerance 1e-6: the refinement would make far more layers than the
    // triangle budget allows; the estimate made before the refinement refuses it, names
    // the estimate, and nothing is written.
    let dir = tempfile::tempdir().expect("temp dir");
    let out = tessera()
        .args([
            "generate",
            "hex-quad-hex",
            "--set",
            "tolerance=1e-6",
            "--set",
            "n=64",
            "--set",
            "rows=64",
            "-o",
            "x.obj",
        ])
        .current_dir(dir.path())
        .output()
        .expect("tessera runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("triangles before decimation (estimated; 98304 per layer)"), "{stderr}");
    assert!(stderr.contains("exceeds the budget of 50000000"), "{stderr}");
    assert!(names(dir.path()).is_empty());
}
