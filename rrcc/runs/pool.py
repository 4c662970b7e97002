"""Where the units of ``rrcc train`` and of a sweep on this machine run, and how they stop.

A unit is one seed of a run: the run's options and the seed (a sweep's unit is a
run of one seed). ``Pool.run`` trains units with the function it is given
(``rrcc.runs.train.train_seed``), in this process with one worker, else each in a
worker process of its own. ``Stop`` turns Ctrl-C and SIGTERM into a checkpoint and
a clean return; ``interrupted`` is the record of a unit so stopped.

Faults (docs/reliability.md): Ctrl-C (SIGINT) and SIGTERM, once or again, ask every
running unit to checkpoint after the decision in progress and stop (the pool sends
SIGTERM on to its workers, which a terminal does not), and units not started are
not started; a worker dies with its parent (``PR_SET_PDEATHSIG``: it is sent SIGTERM,
so it checkpoints first); a worker that dies or fails is named, and the other units
go on to their ends.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import traceback
from collections.abc import Callable, Iterator
from multiprocessing.connection import wait

from rrcc.runs.names import CHECKPOINT, seed_dir
from rrcc.runs.options import RunOptions
from rrcc.storage import RunError

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_PR_SET_PDEATHSIG = 1  # linux/prctl.h

Unit = tuple[RunOptions, int]
"""One seed of a run: the run's options and the seed."""
Report = Callable[[dict], None]
Work = Callable[..., dict]
"""``train_seed(options, seed, *, resume, progress, stop)``: a unit's result record, or its
``interrupted`` record."""


class Stop:
    """Turns Ctrl-C (SIGINT) and SIGTERM, the first and any after it, into a request to
    checkpoint and stop between decisions."""

    def __init__(self):
        self.requested = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> Stop:
        def request(signum, frame):
            self.requested = True

        try:
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, request)
        except ValueError:  # not the main thread: signals stay as they were
            self._previous = {}
        return self

    def __exit__(self, *exc) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)


def interrupted(seed: int, decisions: int | None) -> dict:
    """The record of a unit stopped before its budget: at the checkpoint of ``decisions``,
    or (None) before it started, at whatever checkpoint it had."""
    return {"seed": seed, "interrupted": True, "decisions": decisions}


def unit_report(options: RunOptions, event: str, **fields) -> dict:
    """A report about a unit: ``{"unit": its run folder, "event": "start" | "progress" |
    "end", ...}`` (start: ``seed`` and the ``pid`` training it; progress: the unit's
    progress record and the ``pid``; end: ``seed`` and whether it was ``interrupted``)."""
    return {**fields, "unit": str(options.folder), "event": event}


def check_workers(workers: int | None) -> None:
    """``--workers``: None (one per core) or an integer >= 1."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"option --workers: expected an integer >= 1, found {workers!r}")


class Pool:
    """Units trained to their budgets: with one worker in this process, one after the
    other; else each in a worker process of its own, at most ``workers`` at once (default:
    one per core), reporting through a pipe of its own (no lock shared with a process that
    may be killed holding it).

    Ctrl-C and SIGTERM stop the pool: running units checkpoint after the decision in
    progress, units not started are not started; both end as ``interrupted`` records. A
    unit whose worker dies or fails is named, and the others go on to their ends; then a
    RunError names each, and for a dead worker how to continue (``again``)."""

    def __init__(self, workers: int | None = None, *, again: str = "continue with --resume"):
        check_workers(workers)
        self.workers, self.again = workers or os.cpu_count() or 1, again

    def run(self, units: list[Unit], work: Work, *, resume: bool, report: Report | None = None) -> list[dict]:
        """Every unit's record from ``work`` (or its ``interrupted`` record), in order; each
        unit's start, progress and end passed to ``report`` (``unit_report``) in this process."""
        report = report or (lambda message: None)
        with Stop() as stop:
            if min(self.workers, len(units)) <= 1:
                return _serial(units, work, resume, report, stop)
            return _Processes(self, units, work, resume, report, stop).run()


def _serial(units: list[Unit], work: Work, resume: bool, report: Report, stop: Stop) -> list[dict]:
    results = []
    for options, seed in units:
        if stop.requested:
            result = interrupted(seed, None)
        else:
            report(unit_report(options, "start", seed=seed, pid=os.getpid()))

            def progress(record: dict, options: RunOptions = options) -> None:
                report(unit_report(options, "progress", **record, pid=os.getpid()))

            result = work(options, seed, resume=resume, progress=progress, stop=stop)
        report(unit_report(options, "end", seed=seed, interrupted=bool(result.get("interrupted"))))
        results.append(result)
    return results


class Refused(ValueError):
    """Units that refused their input (a file of their folder, a setting): bad input, as a
    ValueError is in one process (exit 2), named after the others have ended."""


class _Processes:
    """One ``Pool.run`` in worker processes: which units run, their results and failures."""

    def __init__(self, pool: Pool, units: list[Unit], work: Work, resume: bool, report: Report, stop: Stop):
        self.pool, self.units, self.work, self.resume, self.report, self.stop = pool, units, work, resume, report, stop
        self.context = multiprocessing.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        one_run = len({str(options.folder) for options, _ in units}) == 1
        self.names = [f"seed {seed}" if one_run else str(options.folder) for options, seed in units]
        self.results: dict[int, dict] = {}
        self.failures: dict[int, str] = {}
        self.refused: set[int] = set()  # units whose failure was their input's (a ValueError)
        self.running: dict[int, tuple] = {}  # unit -> (process, connection)
        self._forwarded = False

    def run(self) -> list[dict]:
        pending = list(range(len(self.units)))
        try:
            while pending or self.running:
                while pending and len(self.running) < self.pool.workers and not self.stop.requested:
                    self._start(pending.pop(0))
                if self.stop.requested:
                    self._forward_stop()
                    for unit in pending:
                        self._end(unit, interrupted(self.units[unit][1], None))
                    pending = []
                self._collect(timeout=0.2)
        finally:
            for process, _ in self.running.values():  # an error in this process: leave no worker behind
                process.terminate()
                process.join()
        if self.failures:
            error = Refused if self.failures.keys() <= self.refused else RunError
            raise error("; ".join(self.failures[u] for u in sorted(self.failures)) + self._others())
        return [self.results[u] for u in range(len(self.units))]

    def _start(self, unit: int) -> None:
        options, seed = self.units[unit]
        reader, writer = self.context.Pipe(duplex=False)
        process = self.context.Process(
            target=_worker,
            args=(self.work, options, seed, self.resume, writer, os.getpid()),
            name=f"rrcc seed {seed}",
            daemon=True,
        )
        with _stop_signals_blocked():  # the worker lets them in once its own Stop is armed
            process.start()
        writer.close()  # the worker holds the only writing end: its death is an EOF here
        self.running[unit] = (process, reader)
        self.report(unit_report(options, "start", seed=seed, pid=process.pid))

    def _forward_stop(self) -> None:
        """A stop asked of this process (SIGTERM is not sent to the workers by a terminal)."""
        if not self._forwarded:
            self._forwarded = True
            for process, _ in self.running.values():
                if process.is_alive():
                    os.kill(process.pid, signal.SIGTERM)

    def _collect(self, timeout: float) -> None:
        readers = {conn: unit for unit, (_, conn) in self.running.items()}
        for conn in wait(list(readers), timeout=timeout):
            unit = readers[conn]
            try:
                kind, payload = conn.recv()
            except (EOFError, OSError):
                self._ended(unit)
                continue
            if kind == "progress":
                self.report(unit_report(self.units[unit][0], "progress", **payload, pid=self.running[unit][0].pid))
            elif kind == "result":
                self.results[unit] = payload
            elif kind in ("failed", "refused"):
                self.failures[unit] = f"{self.names[unit]}: {payload}"
                if kind == "refused":
                    self.refused.add(unit)
            else:  # a bug: its traceback, in the error that names the unit
                self.failures[unit] = f"{self.names[unit]} failed:\n{payload}"

    def _ended(self, unit: int) -> None:
        process, conn = self.running.pop(unit)
        conn.close()
        process.join()
        if unit not in self.results and unit not in self.failures:
            code = process.exitcode
            how = f"was killed by {signal.Signals(-code).name}" if code < 0 else f"exited with status {code}"
            self.failures[unit] = (
                f"{self.names[unit]}: its worker process (pid {process.pid}) {how} before it finished; "
                f"its last checkpoint ({_checkpointed(*self.units[unit])}) is kept: {self.pool.again}"
            )
        self._end(unit, self.results.get(unit))

    def _end(self, unit: int, result: dict | None) -> None:
        """The unit's record (None: it failed) and its end, reported."""
        options, seed = self.units[unit]
        if result is not None:
            self.results[unit] = result
        stopped = result is None or bool(result.get("interrupted"))
        self.report(unit_report(options, "end", seed=seed, interrupted=stopped))

    def _others(self) -> str:
        finished = [self.names[u] for u, r in sorted(self.results.items()) if not r.get("interrupted")]
        return f" ({', '.join(finished)} finished)" if finished else ""


def _checkpointed(options: RunOptions, seed: int) -> str:
    path = seed_dir(options.folder, seed) / CHECKPOINT
    return f"{path}" if path.exists() else "none: that seed starts again from nothing"


@contextlib.contextmanager
def _stop_signals_blocked() -> Iterator[None]:
    """SIGINT and SIGTERM held back meanwhile. A process forked here inherits the mask,
    and with it the handler of this process's Stop: a signal let in before the worker
    armed its own Stop would be lost to that one."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _worker(work: Work, options: RunOptions, seed: int, resume: bool, conn, parent: int) -> None:
    """One unit in a worker process started with SIGINT and SIGTERM held back: it dies with
    ``parent`` (SIGTERM: it checkpoints first) and arms its Stop before it lets them in."""
    _die_with_parent(parent)

    def report(message) -> None:
        if os.getppid() == parent:  # nobody reads a dead parent's pipe: it would fill and block
            conn.send(message)

    def progress(record: dict) -> None:
        report(("progress", record))

    with Stop() as stop:
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
        try:
            report(("result", work(options, seed, resume=resume, progress=progress, stop=stop)))
        except (RunError, ValueError) as err:
            report(("failed" if isinstance(err, RunError) else "refused", str(err)))
        except BaseException:  # a bug: its traceback, for the error that names the unit
            report(("bug", traceback.format_exc()))
        finally:
            conn.close()


def _die_with_parent(parent: int) -> None:
    """Ask the kernel for SIGTERM when the parent dies (Linux); exit now if it already has."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
    if os.getppid() != parent:
        os._exit(1)
