"""Long jobs: the GIL is released, progress is reported on the calling thread, and a
CancelToken, an exception in the progress callback or Ctrl-C stops the job; results do not
depend on the thread count."""

import _thread
import signal
import threading
import time

import pytest
from conftest import LARGE, same_arrays

import tessera


def large(**kwargs: object) -> tessera.Assembly:
    params = dict(LARGE)
    name = params.pop("preset")
    return tessera.generate(name, **params, **kwargs)  # type: ignore[arg-type]


def test_gil_is_released_while_the_kernel_runs() -> None:
    counter = {"n": 0, "run": True}

    def count() -> None:
        while counter["run"]:
            counter["n"] += 1

    worker = threading.Thread(target=count)
    worker.start()
    try:
        time.sleep(0.05)
        before = counter["n"]
        started = time.perf_counter()
        a = large()
        elapsed = time.perf_counter() - started
        during = counter["n"] - before
    finally:
        counter["run"] = False
        worker.join()
    assert len(a) == 64 * 64
    # A Python thread holding the GIL for the whole job would leave the counter where it was;
    # with the GIL released it runs nearly all the time (millions of increments per second).
    assert during > 100_000 * elapsed, (during, elapsed)


def test_progress_is_monotone_on_the_calling_thread_and_ends_at_one() -> None:
    seen: list[float] = []
    threads: set[int] = set()

    def progress(f: float) -> None:
        seen.append(f)
        threads.add(threading.get_ident())

    large(progress=progress)
    assert seen and seen[-1] == 1.0
    assert all(0.0 <= f <= 1.0 for f in seen)
    assert seen == sorted(seen) and len(set(seen)) == len(seen)
    assert threads == {threading.get_ident()}


def test_cancel_from_another_thread() -> None:
    token = tessera.CancelToken()
    started = threading.Event()
    canceller = threading.Thread(target=lambda: (started.wait(), token.cancel()))
    canceller.start()
    with pytest.raises(tessera.CancelledError):
        large(cancel=token, progress=lambda f: started.set())
    canceller.join()
    assert token.cancelled
    # The job's own flag is gone with it: a new token runs the same job to the end.
    assert len(large(cancel=tessera.CancelToken())) == 64 * 64


def test_cancel_from_the_progress_callback() -> None:
    token = tessera.CancelToken()
    seen: list[float] = []

    def progress(f: float) -> None:
        seen.append(f)
        token.cancel()

    with pytest.raises(tessera.CancelledError):
        large(cancel=token, progress=progress)
    assert seen and seen[-1] < 1.0


def test_a_cancelled_token_stops_every_later_job() -> None:
    token = tessera.CancelToken()
    token.cancel()
    with pytest.raises(tessera.CancelledError):
        tessera.generate("hex-quad-hex", cancel=token)
    with pytest.raises(tessera.CancelledError):
        tessera.from_sites(SITES, cancel=token)
    assert "cancelled=True" in repr(token)


def test_an_exception_in_the_callback_stops_the_job_and_propagates() -> None:
    class Stop(Exception):
        pass

    def progress(f: float) -> None:
        raise Stop(f)

    with pytest.raises(Stop):
        large(progress=progress)


def test_keyboard_interrupt_stops_the_job() -> None:
    # Python turns SIGINT into KeyboardInterrupt only if its parent left SIGINT at the
    # default; a shell's background job (`cmd &`) inherits it ignored. Ctrl-C is what is
    # tested here, so install Python's own handler for the test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _interrupt_during_a_job()
    finally:
        signal.signal(signal.SIGINT, previous)


def _interrupt_during_a_job() -> None:
    calls: list[float] = []

    def progress(f: float) -> None:
        calls.append(f)
        if len(calls) == 1:
            _thread.interrupt_main()

    with pytest.raises(KeyboardInterrupt):
        large(progress=progress)
    assert calls[-1] < 1.0


def test_jobs_run_concurrently_from_two_threads() -> None:
    results: dict[int, tessera.Assembly] = {}

    def job(k: int) -> None:
        results[k] = tessera.generate("pent-quad-pent", nx=2, ny=2)

    workers = [threading.Thread(target=job, args=(k,)) for k in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert same_arrays(results[0], results[1])


@pytest.mark.parametrize(
    "preset, params",
    [("hex-quad-hex", {"n": 8, "rows": 8}), ("pent-quad-pent", {"nx": 2, "ny": 2}), ("hermite", {})],
)
def test_threads_do_not_change_the_result(preset: str, params: dict[str, float]) -> None:
    one = tessera.generate(preset, threads=1, **params)
    two = tessera.generate(preset, threads=2, **params)
    default = tessera.generate(preset, **params)
    assert same_arrays(one, two) and same_arrays(one, default)
    assert one.report() == two.report()


SITES = """{"domain": {"size": [2.0, 1.7320508075688772, 1.0]},
 "curves": [{"points": [[0.0, 0.0, 0.0], [0.5, 0.0, 1.0]]},
            {"points": [[1.0, 0.0, 0.0], [1.5, 0.0, 1.0]]},
            {"points": [[0.5, 0.8660254037844386, 0.0], [0.0, 0.8660254037844386, 1.0]]},
            {"points": [[1.5, 0.8660254037844386, 0.0], [1.0, 0.8660254037844386, 1.0]]}]}"""
