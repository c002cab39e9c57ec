"""No partial USD file, ever: an unwritable destination fails cleanly, and a write interrupted
mid-file (a file-size limit, a named error whether or not SIGXFSZ is ignored by the caller;
or a SIGKILL at any moment) leaves nothing under the destination name and keeps an older
file."""

from __future__ import annotations

import resource
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import cli_path, run_cli
from pxr import Usd

#: A big export (flat usda, a few MB) so that a small file-size limit cuts it mid-write.
BIG = ["generate", "hex-quad-hex", "--grid", "4x4", "--usd-layout", "flat"]
LIMIT = 64 * 1024


def visible(directory: Path) -> list[str]:
    """Entries that are not hidden temporaries (`.name...`)."""
    return sorted(p.name for p in directory.iterdir() if not p.name.startswith("."))


@pytest.mark.parametrize("fmt", ["usda", "usdc"])
def test_unwritable_directory_is_a_write_error_and_leaves_nothing(fmt: str):
    # /proc takes no new files, not even from root (chmod would not stop root).
    dest = Path(f"/proc/tessera-usd-test.{fmt}")
    result = run_cli("generate", "pent-quad-pent", "-o", str(dest), check=False)
    assert result.returncode == 1, result.stderr
    assert "cannot write" in result.stderr and str(dest) in result.stderr
    assert not dest.exists()


def test_missing_directory_and_file_as_directory_are_write_errors(tmp_path: Path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    for dest in [tmp_path / "missing" / "out.usda", blocker / "out.usdc"]:
        result = run_cli("generate", "pent-quad-pent", "-o", str(dest), check=False)
        assert result.returncode == 1, result.stderr
        assert "cannot write" in result.stderr
        assert not dest.exists()
    assert visible(tmp_path) == ["file"]


def limited(limit: int, ignore_signal: bool):
    def setup() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        if ignore_signal:
            # Writes past the limit then fail with EFBIG instead of killing the process.
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    return setup


@pytest.mark.parametrize("fmt", ["usda", "usdc"])
def test_write_failing_mid_file_keeps_the_old_file_and_removes_the_temporary(tmp_path: Path, fmt: str):
    dest = tmp_path / f"tiles.{fmt}"
    dest.write_bytes(b"precious")
    result = subprocess.run(
        [str(cli_path()), *BIG, "-o", str(dest)],
        capture_output=True, text=True, timeout=600, preexec_fn=limited(LIMIT, True),
    )
    assert result.returncode == 1, result.stderr
    assert "cannot write" in result.stderr
    assert dest.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == [dest.name], "a temporary was left behind"


@pytest.mark.parametrize("fmt", ["usda", "usdc"])
def test_file_size_limit_is_a_named_error_even_with_the_default_sigxfsz(tmp_path: Path, fmt: str):
    # With SIGXFSZ at its default (the signal would kill the process mid-write), the CLI
    # ignores it itself: the write fails with EFBIG, named, and nothing is left.
    dest = tmp_path / f"tiles.{fmt}"
    result = subprocess.run(
        [str(cli_path()), *BIG, "-o", str(dest)],
        capture_output=True, text=True, timeout=600, preexec_fn=limited(LIMIT, False),
    )
    assert result.returncode == 1, (result.returncode, result.stderr)
    assert "file-size limit (ulimit -f) was reached" in result.stderr, result.stderr
    assert not dest.exists()
    assert list(tmp_path.iterdir()) == [], "a temporary was left behind"


def test_sigkill_at_any_moment_leaves_no_file_or_a_complete_one(tmp_path: Path):
    complete = tmp_path / "complete.usdc"
    run_cli(*BIG, "-o", str(complete))
    expected = complete.read_bytes()
    for delay in [0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2]:
        dest = tmp_path / f"killed-{delay}.usdc"
        process = subprocess.Popen([str(cli_path()), *BIG, "-o", str(dest)], stdout=subprocess.DEVNULL)
        time.sleep(delay)
        process.kill()
        process.wait(timeout=60)
        if dest.exists():
            assert dest.read_bytes() == expected, f"partial file after a kill at {delay}s"
            assert Usd.Stage.Open(str(dest)) is not None
