//! Progress of long CLI jobs on stderr, as a user sees it: nothing by default in a pipe, a
//! line at every tenth with `--progress always`, a bar redrawn in place on a real terminal
//! (a pseudo-terminal made by util-linux `script`, essential on Debian), cleared before the
//! results and before an error, and the same results whatever is shown.

use std::process::{Command, Output};

fn tessera(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tessera")).args(args).output().expect("the tessera binary runs")
}

/// A build long enough to show a bar (seconds), small to write.
const SLOW: [&str; 4] = ["generate", "hermite", "--set", "tolerance=1e-4"];

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn a_pipe_shows_no_progress_unless_asked_and_then_one_line_per_tenth() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("a.obj");
    let out = out.to_str().expect("utf-8 path");
    let quiet = tessera(&[&SLOW[..], &["-o", out]].concat());
    assert!(quiet.status.success(), "{}", text(&quiet.stderr));
    assert_eq!(text(&quiet.stderr), "", "auto shows nothing into a pipe");

    let loud = tessera(&[&SLOW[..], &["-o", out, "--progress", "always"]].concat());
    assert!(loud.status.success(), "{}", text(&loud.stderr));
    assert_eq!(loud.stdout, quiet.stdout, "progress changes nothing on stdout");
    let stderr = text(&loud.stderr);
    let mut percents = Vec::new();
    for line in stderr.lines() {
        let rest = line.strip_prefix("generate: ").unwrap_or_else(|| panic!("not a progress line: {line:?}"));
        let (percent, rest) = rest.split_once("% ").unwrap_or_else(|| panic!("no percent: {line:?}"));
        let percent: u32 = percent.parse().unwrap_or_else(|_| panic!("bad percent in {line:?}"));
        assert!(rest.ends_with(" s)"), "{line:?}");
        percents.push(percent);
    }
    assert!(percents.len() >= 4, "{stderr}");
    assert!(
        percents.windows(2).all(|w| w[0] / 10 < w[1] / 10),
        "one line per tenth, forward only: {percents:?}"
    );
    assert!(stderr.lines().last().is_some_and(|l| l.starts_with("generate: 100% done")), "{stderr}");
    assert!(stderr.contains("building") && !stderr.contains('\r'), "{stderr}");

    // Every command ends on its own done line (the kernel's last report is not the end).
    let verdict = tessera(&["equilibrium", "scutoid", "--progress", "always"]);
    let stderr = text(&verdict.stderr);
    assert!(stderr.lines().last().is_some_and(|l| l.starts_with("equilibrium: 100% done")), "{stderr}");
    assert_eq!(stderr.matches("100%").count(), 1, "{stderr}");

    let never = tessera(&[&SLOW[..], &["-o", out, "--progress", "never"]].concat());
    assert_eq!(text(&never.stderr), "");
    let bad = tessera(&[&SLOW[..], &["-o", out, "--progress", "sometimes"]].concat());
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad.stderr).contains("sometimes"), "{}", text(&bad.stderr));
}

/// Run `args` on a pseudo-terminal (stdout and stderr both on it), as typed in a terminal.
fn on_terminal(args: &[&str]) -> (bool, String) {
    let command: Vec<String> = std::iter::once(env!("CARGO_BIN_EXE_tessera").to_string())
        .chain(args.iter().map(|a| format!("'{a}'")))
        .collect();
    let output = Command::new("script")
        .args(["-q", "-e", "-c", &command.join(" "), "/dev/null"])
        .output()
        .expect("util-linux script runs (Debian's essential bsdutils)");
    (output.status.success(), text(&output.stdout))
}

#[test]
fn a_terminal_shows_a_bar_redrawn_in_place_and_cleared_before_the_results() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("a.obj");
    let out = out.to_str().expect("utf-8 path");
    let (ok, screen) = on_terminal(&[&SLOW[..], &["-o", out]].concat());
    assert!(ok, "{screen}");
    let draws: Vec<&str> = screen.split("\r\x1b[2K").skip(1).collect();
    assert!(draws.len() >= 2, "the bar is drawn and cleared: {screen:?}");
    let bars: Vec<&str> = draws.iter().copied().filter(|d| d.starts_with("generate: [")).collect();
    assert!(!bars.is_empty(), "{screen:?}");
    for bar in &bars {
        let inside = &bar["generate: [".len()..bar.find(']').expect("closing bracket")];
        assert_eq!(inside.chars().count(), 24, "{bar:?}");
        assert!(inside.chars().all(|c| c == '#' || c == '-'), "{bar:?}");
    }
    // The results come on a clean line, after the last clear.
    let last = draws.last().expect("a clear");
    assert!(last.starts_with("wrote "), "the bar was not cleared before the results: {last:?}");
    assert!(!last.contains("generate: ["), "{last:?}");

    let (ok, screen) = on_terminal(&[&SLOW[..], &["-o", out, "--progress", "never"]].concat());
    assert!(ok && !screen.contains("generate: [") && screen.starts_with("wrote "), "{screen:?}");
}

#[test]
fn an_error_after_a_bar_is_printed_on_a_clean_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let report = dir.path().join("r.json");
    // An unknown fixed tile is found once the assembly is built, after the bar was drawn.
    let (_, screen) = on_terminal(&[
        "interlock",
        "hermite",
        "--set",
        "tolerance=1e-4",
        "--fixed",
        "nobody",
        "--report",
        report.to_str().expect("utf-8"),
    ]);
    let error = screen.rfind("error: ").unwrap_or_else(|| panic!("an error is printed: {screen:?}"));
    let before = &screen[..error];
    assert!(before.contains("interlock: ["), "a bar was drawn first: {screen:?}");
    assert!(before.ends_with("\r\x1b[2K"), "the bar is cleared before the error: {screen:?}");
    assert!(!report.exists());
}
