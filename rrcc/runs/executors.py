"""Where a sweep's units run: worker processes on this machine, or Ray tasks on a cluster.

Both run the same unit function, ``run_unit``: ``rrcc.runs.train.train_seed(options, seed,
resume=True)`` on the unit's own run folder, so a unit that was interrupted (Ctrl-C,
SIGTERM, a killed worker) continues from its last checkpoint when it runs again, and
the same seed gives the same bytes whichever executor ran it. An executor's ``run(units,
report)`` runs the units, passes every report (``{"unit": folder, "event": "start" |
"progress" | "end", ...}``) to ``report`` in the calling thread, and stops cleanly on
SIGINT or SIGTERM: running units checkpoint after the decision in progress and return,
units not started are not started.

Ray (an optional extra, ``pip install "rrcc[ray]"``) is imported here only, when asked
for. Its units are Ray core tasks with ``max_retries``: a task whose worker process dies
is run again by Ray, and ``run_unit`` resumes it from the unit's checkpoint. A cluster's
nodes must see the sweep's folder (and any task file) at the same path.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import queue as queue_lib
import signal
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

from rrcc.runs import train
from rrcc.runs.options import RunOptions

Report = Callable[[dict], None]


def run_unit(options: RunOptions, report: Report | None = None) -> dict:
    """Train one unit (a run of one seed) to its budget, resuming from its checkpoint; its
    result record, or ``{"interrupted": True, ...}``. Reports carry the unit's folder and
    this process's id."""
    (seed,) = options.seeds
    unit = str(options.folder)
    tagged = None
    if report is not None:
        report({"unit": unit, "event": "start", "seed": seed, "pid": os.getpid()})

        def tagged(message: dict) -> None:
            report({**message, "unit": unit, "event": "progress", "pid": os.getpid()})

    return train.train_seed(options, seed, resume=True, progress=tagged)


class StopSignals:
    """SIGINT and SIGTERM, while inside, set ``requested`` instead of ending the process."""

    def __init__(self):
        self.requested = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopSignals:
        def request(signum, frame):
            self.requested = True

        for signum in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(ValueError):  # not the main thread: signals stay as they were
                self._previous[signum] = signal.signal(signum, request)
        return self

    def __exit__(self, *exc) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)


# --- this machine's cores -------------------------------------------------------


class LocalPool:
    """Units in ``workers`` processes of this machine (default: one per core)."""

    def __init__(self, workers: int | None = None):
        if workers is not None and workers < 1:
            raise ValueError(f"option --workers: expected an integer >= 1, found {workers}")
        self.workers = workers or os.cpu_count() or 1

    def run(self, units: list[RunOptions], report: Report) -> None:
        context = multiprocessing.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        workers = max(1, min(self.workers, len(units)))
        failed: list[BaseException] = []
        with (
            context.Manager() as manager,
            StopSignals() as signals,
            ProcessPoolExecutor(workers, mp_context=context, initializer=_worker_signals) as pool,
        ):
            reports, stop = manager.Queue(), manager.Event()
            futures = {pool.submit(_local_unit, u, reports, stop): str(u.folder) for u in units}
            pids: dict[str, int] = {}
            last_signal = 0.0
            while futures:
                _drain(reports, report, pids, timeout=0.1)
                if (signals.requested or failed) and not stop.is_set():
                    stop.set()
                    for future in futures:
                        future.cancel()
                if stop.is_set() and time.monotonic() - last_signal > 0.5:
                    # Again and again: a unit may be between starting and arming its handler.
                    last_signal = time.monotonic()
                    for unit in futures.values():
                        if unit in pids:
                            _interrupt(pids[unit])
                for future in [f for f in futures if f.done()]:
                    _drain(reports, report, pids, timeout=0.0)
                    unit = futures.pop(future)
                    if not future.cancelled() and future.exception() is not None:
                        failed.append(future.exception())
                    interrupted = (
                        future.cancelled() or future.exception() is not None or bool(future.result().get("interrupted"))
                    )
                    report({"unit": unit, "event": "end", "interrupted": interrupted})
        if failed:
            raise failed[0]


def _worker_signals() -> None:
    """A pool worker ignores Ctrl-C between units (``train_seed`` arms its own handler while
    it trains), and turns SIGTERM into that Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda signum, frame: signal.raise_signal(signal.SIGINT))


def _local_unit(options: RunOptions, reports, stop) -> dict:
    if stop.is_set():
        return {"seed": options.seeds[0], "interrupted": True, "decisions": None}
    return run_unit(options, reports.put)


def _drain(reports, report: Report, pids: dict[str, int], *, timeout: float) -> None:
    while True:
        try:
            message = reports.get(timeout=timeout) if timeout else reports.get_nowait()
        except queue_lib.Empty:
            return
        timeout = 0.0
        if message.get("event") == "start":
            pids[message["unit"]] = message["pid"]
        report(message)


def _interrupt(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGINT)


# --- Ray ----------------------------------------------------------------------


class RayCluster:
    """Units as Ray core tasks on the cluster at ``address`` (``"local"``: start one in this
    process with ``cpus`` CPUs, default all). A task whose worker dies is retried up to
    ``retries`` times, each retry resuming from the unit's checkpoint. If Ray is already
    initialised in this process, its cluster is used as it is."""

    def __init__(self, address: str, *, retries: int = 3, cpus: int | None = None):
        if retries < 0:
            raise ValueError(f"option --retries: expected an integer >= 0, found {retries}")
        self.address, self.retries, self.cpus = address, retries, cpus

    def run(self, units: list[RunOptions], report: Report) -> None:
        ray = _import_ray()
        from ray.util.queue import Queue

        started_here = not ray.is_initialized()
        if started_here:
            if self.address == "local":
                ray.init(address="local", num_cpus=self.cpus, include_dashboard=False)
            else:
                ray.init(address=self.address)
        try:
            reports = Queue(actor_options={"num_cpus": 0})
            task = ray.remote(num_cpus=1, max_retries=self.retries, retry_exceptions=False)(_ray_unit)
            refs = {task.remote(u, reports): str(u.folder) for u in units}
            _follow(ray, refs, reports, report)
        finally:
            if started_here:
                ray.shutdown()


def _import_ray():
    try:
        import ray
    except ImportError:
        raise ValueError(
            'option --ray: Ray is not installed; install it with pip install "rrcc[ray]" '
            '(or pip install "ray[default]>=2.9")'
        ) from None
    return ray


def _ray_unit(options: RunOptions, reports) -> dict:
    return run_unit(options, reports.put)


def _follow(ray, refs: dict, reports, report: Report) -> None:
    """Pass on the tasks' reports until every task has ended; on SIGINT/SIGTERM (or a unit
    that failed) cancel the rest: Ray interrupts a running task's main thread, which
    ``train_seed`` turns into a checkpoint and a clean return."""
    pending = list(refs)
    failed: list[BaseException] = []
    with StopSignals() as signals:
        cancelled = False
        while pending:
            ready, pending = ray.wait(pending, num_returns=len(pending), timeout=0.1)
            for message in reports.get_nowait_batch(reports.qsize()):
                report(message)
            for ref in ready:
                report({"unit": refs[ref], "event": "end", "interrupted": _interrupted(ray, ref, failed)})
            if (signals.requested or failed) and not cancelled:
                cancelled = True
                for ref in pending:
                    ray.cancel(ref)
        for message in reports.get_nowait_batch(reports.qsize()):
            report(message)
    if failed:
        raise failed[0]


def _interrupted(ray, ref, failed: list[BaseException]) -> bool:
    try:
        return bool(ray.get(ref).get("interrupted"))
    except ray.exceptions.TaskCancelledError:
        return True
    except ray.exceptions.RayTaskError as err:  # the unit raised: its own exception, for the caller
        failed.append(err.as_instanceof_cause())
    except ray.exceptions.RayError as err:  # retries used up, the cluster gone
        failed.append(err)
    return True
