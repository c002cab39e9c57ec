"""Kernel analyses in a background thread (Analyse Interlocking, Analyse Equilibrium), so
that Blender stays responsive on large assemblies (a 16 x 16 hex-quad-hex, 4096 tiles, takes
about 50 s to analyse for interlocking): progress on the window manager's progress
indicator, Esc or the panel's
Cancel stops the kernel through its cancel token.

The main thread prepares the job (the plan of the tiles shown, the settings read from the
scene); the thread only calls the kernel, which releases the GIL. Only a finished job
touches the scene, in the main thread: a failed or cancelled one, or one whose assembly was
rebuilt while it ran, leaves the scene as it was. Loading a file (or disabling the add-on)
cancels and forgets every running job, this module's and Analyse Stress's and Run Study's:
their operators are gone, and an object of the new file with the same name must not look
busy.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import bpy
from bpy.app.handlers import persistent

#: The running job per analysis and assembly (by kind and object name): one at a time each.
jobs: dict[tuple[str, str], Job] = {}


def running(kind: str, root: Any) -> bool:
    """Whether an analysis of `kind` of the assembly `root` is running (kept in memory only,
    so a file saved meanwhile never reopens as busy)."""
    return (kind, root.name) in jobs


class Job:
    """`work(cancel, progress)` in a background thread: `start()`, then `poll()` from the main
    thread until it returns True, `cancel()` at any time; `result` or `error` hold the
    outcome, `fraction` the progress (0 to 1), `plan` the plan it analyses."""

    def __init__(self, kind: str, root_name: str, plan: Any, work: Callable[[Any, Callable[[float], None]], Any]):
        import tessera

        self.kind = kind
        self.root_name = root_name
        self.plan = plan
        self.work = work
        self.token = tessera.CancelToken()
        self.fraction = 0.0
        self.result: Any = None
        self.error: BaseException | None = None
        self.started = time.perf_counter()
        self.thread = threading.Thread(target=self._work, daemon=True)

    def _work(self) -> None:
        try:
            self.result = self.work(self.token, self._progress)
        except BaseException as e:  # noqa: BLE001 - handed to the main thread
            self.error = e

    def _progress(self, fraction: float) -> None:
        self.fraction = min(max(float(fraction), 0.0), 1.0)

    def start(self) -> Job:
        self.thread.start()
        return self

    def poll(self) -> bool:
        return not self.thread.is_alive()

    def cancel(self) -> None:
        self.token.cancel()

    def wait(self) -> None:
        self.thread.join()

    def seconds(self) -> float:
        return time.perf_counter() - self.started


def finish(root: Any, job: Job, state: Any, apply: Callable[[], None]) -> BaseException | None:
    """Put a finished `job` into the scene (main thread) by `apply()`, or its error
    ([`error_of`]) into `state.error` for the panel, the scene as it was; the error, or
    None."""
    error = error_of(root, job)
    if error is not None:
        from . import scene

        state.error = scene.error_text(error)
        return error
    apply()
    return None


def error_of(root: Any, job: Job) -> BaseException | None:
    """What stops a finished `job` from going into the scene of `root`: its error (a bug of
    the add-on is printed with its traceback as well), or a rebuild of the assembly while it
    ran; None when its result applies."""
    import tessera

    from . import assembly

    if job.error is not None:
        if not isinstance(job.error, (tessera.TesseraError, ValueError, OSError)):
            import traceback

            traceback.print_exception(job.error)
        return job.error
    if not assembly.shows(root, job.plan):
        return Rebuilt(f"{root.name} was rebuilt while it was analysed: run the analysis again")
    return None


class Rebuilt(RuntimeError):
    """The assembly was rebuilt while its analysis ran: the result is about tiles that are
    gone."""

    plain = True  # the panel shows the message alone


@persistent
def forget_jobs(*_args: Any) -> None:
    """Cancel and forget every running job of the add-on (a file is about to load: the
    objects they analyse and the modal operators that would finish them are gone)."""
    from . import explore, stress

    for table in (jobs, stress.jobs, explore.jobs):
        for job in list(table.values()):
            job.cancel()
        table.clear()


def register() -> None:
    if forget_jobs not in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.append(forget_jobs)


def unregister() -> None:
    forget_jobs()
    if forget_jobs in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(forget_jobs)
