//! Progress of a long CLI job on stderr: one bar redrawn in place when stderr is a terminal,
//! plain lines at every tenth when asked for (`--progress always` into a pipe or a log), and
//! nothing otherwise, so scripts that read stderr see only errors and warnings.
//!
//! A command runs as phases (building, mapping, analysing, the cells of one batch); each maps
//! the kernel's fraction of its own work onto a part `lo..hi` of the command's bar, so the bar
//! only moves forward. Reports come from worker threads; the state sits behind one mutex.

use std::io::{self, IsTerminal, Write};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// When to show progress (`--progress`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum When {
    /// A bar when stderr is a terminal, nothing otherwise.
    #[default]
    Auto,
    /// A bar on a terminal, else a line at every tenth of the job.
    Always,
    /// Never.
    Never,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Style {
    Bar,
    Lines,
}

struct State {
    style: Style,
    command: &'static str,
    phase: &'static str,
    lo: f64,
    hi: f64,
    /// Largest fraction of the whole command reported so far.
    done: f64,
    /// Lines: the last tenth printed (-1: none yet).
    tenth: i64,
    start: Instant,
    last_draw: Option<Instant>,
    /// Bar: whether a bar is on the line (cleared by [`finish`]).
    drawn: bool,
}

static STATE: Mutex<Option<State>> = Mutex::new(None);

/// A bar appears only after this long, so quick jobs show nothing.
const DELAY: Duration = Duration::from_millis(300);
/// Shortest time between two redraws of the bar.
const REDRAW: Duration = Duration::from_millis(80);
/// Characters of the bar between its brackets.
const WIDTH: usize = 24;

/// Start showing the progress of `command` as `when` says.
pub fn start(command: &'static str, when: When) {
    let terminal = io::stderr().is_terminal();
    let style = match (when, terminal) {
        (When::Never, _) | (When::Auto, false) => return,
        (_, true) => Style::Bar,
        (When::Always, false) => Style::Lines,
    };
    let state = State {
        style,
        command,
        phase: "",
        lo: 0.0,
        hi: 1.0,
        done: 0.0,
        tenth: -1,
        start: Instant::now(),
        last_draw: None,
        drawn: false,
    };
    *lock() = Some(state);
}

/// The next phase of the command: its name and the part `lo..hi` of the bar it fills.
pub fn phase(name: &'static str, lo: f64, hi: f64) {
    if let Some(state) = lock().as_mut() {
        state.phase = name;
        state.lo = lo;
        state.hi = hi.max(lo);
    }
}

/// The kernel's progress callback: `fraction` (0 to 1) of the current phase.
pub fn report(fraction: f64) {
    if !fraction.is_finite() {
        return;
    }
    let mut guard = lock();
    let Some(state) = guard.as_mut() else { return };
    let whole = state.lo + (state.hi - state.lo) * fraction.clamp(0.0, 1.0);
    state.done = state.done.max(whole);
    state.show(false);
}

/// End the progress display: the bar is cleared from its line; lines end with `100%` when
/// the command succeeded.
pub fn finish(success: bool) {
    let Some(mut state) = lock().take() else { return };
    match state.style {
        Style::Bar => {
            if state.drawn {
                let _ = write!(io::stderr().lock(), "\r\x1b[2K");
            }
        }
        Style::Lines => {
            if success {
                state.done = 1.0;
                state.show(true);
            }
        }
    }
}

/// Take the bar off its line (before the command prints its results); the next report draws
/// it again.
pub fn clear() {
    if let Some(state) = lock().as_mut() {
        if state.style == Style::Bar && state.drawn {
            let _ = write!(io::stderr().lock(), "\r\x1b[2K");
            state.drawn = false;
        }
    }
}

fn lock() -> std::sync::MutexGuard<'static, Option<State>> {
    // A panic while drawing leaves nothing worth protecting: take the state as it is.
    STATE.lock().unwrap_or_else(|e| e.into_inner())
}

impl State {
    fn show(&mut self, last: bool) {
        let now = Instant::now();
        let elapsed = now - self.start;
        // 100 % is the command's end ([`finish`]), not the kernel's last report: writing the
        // files or printing the results may still follow.
        let cap = if last { 100.0 } else { 99.0 };
        let percent = (100.0 * self.done).floor().clamp(0.0, cap) as usize;
        let mut err = io::stderr().lock();
        match self.style {
            Style::Bar => {
                if elapsed < DELAY || self.last_draw.is_some_and(|t| now - t < REDRAW) {
                    return;
                }
                let filled = (WIDTH * percent / 100).min(WIDTH);
                let bar = format!("{}{}", "#".repeat(filled), "-".repeat(WIDTH - filled));
                let _ = write!(
                    err,
                    "\r\x1b[2K{}: [{bar}] {percent:>3}% {} {:.1} s",
                    self.command,
                    self.phase,
                    elapsed.as_secs_f64()
                );
                let _ = err.flush();
                self.last_draw = Some(now);
                self.drawn = true;
            }
            Style::Lines => {
                let tenth = (percent / 10) as i64;
                if tenth > self.tenth {
                    self.tenth = tenth;
                    let phase = if last { "done" } else { self.phase };
                    let _ = writeln!(
                        err,
                        "{}: {percent}% {phase} ({:.1} s)",
                        self.command,
                        elapsed.as_secs_f64()
                    );
                }
            }
        }
    }
}
