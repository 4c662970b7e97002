"""Headless training: every seed of a run, in worker processes, then the summary.

Every seed's run is a function of its seed alone: the same seed gives the same
curve bit for bit, whether the run was interrupted and resumed or not, and
whichever process trained it. The run's folder, options and checkpoints are
``rrcc.runs``'; the decisions themselves are ``rrcc.runs.loop``'s.

Faults (docs/reliability.md): Ctrl-C (SIGINT) and SIGTERM both ask every seed to
checkpoint after the decision in progress and stop; a worker dies with its parent
(it is sent SIGTERM, so it checkpoints first); a worker that dies is named, and
the other seeds go on to the end; a non-finite Q stops the seed before it is
checkpointed; a full disk is a named ``DiskFull``. The run folder is locked while
it is written (``rrcc.storage.lock``).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import gc
import math
import multiprocessing
import os
import shutil
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterator
from multiprocessing.connection import wait
from pathlib import Path

import numpy as np

from rrcc import storage
from rrcc.agent.actor import Agent
from rrcc.env.environment import DecisionEnvironment
from rrcc.env.taskfile import TaskFileError, TaskSpec
from rrcc.runs.checkpoint import Checkpoints
from rrcc.runs.folder import (
    agent_config,
    check_folder,
    check_resume,
    load_spec,
    read_json,
    recording_id,
    write_csv,
    write_json,
    write_settings,
)
from rrcc.runs.loop import EnvironmentLoop, Logger, LoopState, evaluate
from rrcc.runs.names import CHECKPOINT, SUMMARY, seed_dir
from rrcc.runs.options import RunOptions
from rrcc.storage import RunError
from rrcc.view import plots
from rrcc.view.recording import Recorder

Progress = Callable[[dict], None]
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_PR_SET_PDEATHSIG = 1  # linux/prctl.h
_RECORDING_KEPT = "the recording stops there, and holds what was written before"
_FULL_BELOW = 1 << 20  # bytes free under which a failed write is taken for a full disk


class Stop:
    """Turns Ctrl-C (SIGINT) and SIGTERM into a request to checkpoint and stop between
    decisions; ``on_request`` (if given) is called from the handler too."""

    def __init__(self, on_request: Callable[[int], None] | None = None):
        self.requested = False
        self.signal: int | None = None
        self._on_request = on_request
        self._previous: dict[int, object] = {}

    def __enter__(self) -> Stop:
        def request(signum, frame):
            self.requested, self.signal = True, signum
            if self._on_request is not None:
                self._on_request(signum)

        try:
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, request)
        except ValueError:  # not the main thread: signals stay as they were
            self._previous = {}
        return self

    def __exit__(self, *exc) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)


# --- one seed -------------------------------------------------------------------


def train_seed(
    options: RunOptions, seed: int, *, resume: bool = False, progress: Progress | None = None, stop: Stop | None = None
) -> dict:
    """Train one seed to ``options.decisions``; its result record (also written to disk),
    or a record saying it was interrupted. ``stop`` is the run's; without one, the seed
    handles Ctrl-C and SIGTERM itself."""
    folder = seed_dir(options.folder, seed)
    folder.mkdir(parents=True, exist_ok=True)
    if resume and (folder / "result.json").exists():
        result = read_json(folder / "result.json")
        if result["decisions"] >= options.decisions:
            return result
    spec = load_spec(options)
    env = DecisionEnvironment(spec, seed=seed)
    checkpoints = Checkpoints(folder, seed=seed, spec=spec, agent=agent_config(spec, options))
    if resume and checkpoints.exists():
        agent, state, timestep = checkpoints.load(env)
    else:
        agent = Agent.from_spaces(spec.state, spec.action, agent_config(spec, options), seed)
        state, timestep = None, None
        checkpoints.start()
    recorder = _recorder(options, spec, seed, resumed=state is not None)
    try:
        loop = EnvironmentLoop(
            env, agent, window=options.window, logger=recorder, seed=seed, state=state, timestep=timestep
        )
        if stop is None:
            with Stop() as own:
                _run_with_checkpoints(loop, options, checkpoints, seed, progress, own)
        else:
            _run_with_checkpoints(loop, options, checkpoints, seed, progress, stop)
        if loop.state.done < options.decisions:
            result = {"seed": seed, "interrupted": True, "decisions": loop.state.done}
        else:
            result = _finish(options, spec, seed, agent, loop.state, folder, recorder)
    except BaseException:
        if recorder is not None:  # the error that stopped the seed is the one to report
            with contextlib.suppress(Exception):
                recorder.close()
        raise
    if recorder is not None:
        _close(recorder)
    return result


def _run_with_checkpoints(
    loop: EnvironmentLoop,
    options: RunOptions,
    checkpoints: Checkpoints,
    seed: int,
    progress: Progress | None,
    stop: Stop,
) -> None:
    """The loop to the budget or a stop request, a checkpoint every ``checkpoint_every``
    decisions and at the end, progress at each checkpoint and about once a second. A
    non-finite Q is a RunError naming the decision, before anything is saved."""
    last_report = time.perf_counter()
    agent = loop.actor

    def tick(state: LoopState) -> None:
        nonlocal last_report
        if not (math.isfinite(agent.last_q) and math.isfinite(agent.last_td)):
            raise RunError(
                f"seed {seed}: Q is not finite at decision {state.done} (Q(s, a) = {agent.last_q}, TD "
                f"error {agent.last_td}): learning diverged (alpha {agent.config.alpha}); nothing "
                f"saved since the checkpoint {checkpoints.path}"
            )
        checkpoint = state.done % options.checkpoint_every == 0
        if checkpoint:
            if isinstance(loop.logger, Recorder):
                loop.logger.flush()  # a kill after this checkpoint loses none of the recording
            checkpoints.save(agent, loop.env, state, loop.timestep)
        if progress is None:
            return
        now = time.perf_counter()
        if checkpoint or now - last_report > 1.0 or state.done == options.decisions:
            last_report = now
            progress(_progress(seed, state, options))

    with _gc_frozen():
        loop.run(options.decisions, should_stop=lambda: stop.requested, every=1, on_every=tick)
    checkpoints.save(agent, loop.env, loop.state, loop.timestep)


@contextlib.contextmanager
def _gc_frozen() -> Iterator[None]:
    """The objects alive now kept out of the garbage collector's passes meanwhile
    (``gc.freeze``): a decision allocates a few short-lived containers, and each pass
    over the older generations would otherwise walk every object of numba, MuJoCo and
    dm_control (about 2% of an arm8 loop's time, benchmarks/bench_training.py)."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def _progress(seed: int, state: LoopState, options: RunOptions) -> dict:
    return {
        "seed": seed,
        "done": state.done,
        "total": options.decisions,
        "goals": state.goals,
        "reward_100": state.reward_last(options.window),
        "decisions_per_second": state.done / state.seconds if state.seconds else 0.0,
    }


def _recorder(options: RunOptions, spec: TaskSpec, seed: int, *, resumed: bool) -> Recorder | None:
    """The seed's recorder: a resumed seed records to a new segment (NAME.k.rrd) and keeps
    what the earlier ones hold; a seed started afresh drops any old segments."""
    if not (options.rerun or options.rerun_spawn or options.rerun_viewer):
        return None
    path = None
    if options.rerun:
        segments = recording_segments(options, seed)
        if resumed:
            path = options.recording(seed, len(segments))
        else:
            for old in segments:
                old.unlink()
            path = options.recording(seed, 0)
    try:
        return Recorder(
            spec,
            path,
            spawn=options.rerun_spawn,
            viewer=options.rerun_viewer,
            episodes_every=options.rerun_every,
            step_stride=options.rerun_stride,
            recording_name=f"{spec.name} seed {seed}",
            recording_id=recording_id(options, seed),
            root=options.folder,
        )
    except OSError as err:
        if storage.is_full(err):
            raise storage.DiskFull(path, err, _RECORDING_KEPT) from None
        raise


def recording_segments(options: RunOptions, seed: int) -> list[Path]:
    """The recording files a seed has so far, in order (NAME.rrd, NAME.1.rrd, ...)."""
    found = []
    while (path := options.recording(seed, len(found))) is not None and path.exists():
        found.append(path)
    return found


def _close(recorder: Recorder) -> None:
    """Close the recorder; a failure of rerun's file writer is a RunError naming the file
    (a DiskFull when the disk is full)."""
    try:
        recorder.close()
    except RuntimeError as err:  # rerun-sdk 0.41 reports a file sink that stopped writing so
        if recorder.path is None:
            raise
        if shutil.disk_usage(recorder.path.parent).free < _FULL_BELOW:
            raise storage.DiskFull(recorder.path, OSError(errno.ENOSPC, str(err)), _RECORDING_KEPT) from None
        raise RunError(f"recording {recorder.path}: rerun's file writer failed ({err})") from None


def _finish(
    options: RunOptions, spec: TaskSpec, seed: int, agent: Agent, state: LoopState, folder: Path, logger: Logger | None
) -> dict:
    """Evaluate the trained agent, write the seed's curve and result (episodes.csv is
    complete: the last checkpoint appended the rest); the result record."""
    greedy = [
        evaluate(agent, spec, temperature=0.0, cap=options.eval_cap, seed=seed, logger=logger if i == 0 else None)
        for i in range(max(options.eval_episodes, 1))
    ]
    sampled = [
        evaluate(agent, spec, temperature=options.eval_temperature, cap=options.eval_cap, seed=seed)
        for _ in range(options.eval_episodes)
    ]
    result = {
        "seed": seed,
        "decisions": state.done,
        "curve": state.curve,
        "first_goal": state.first_goal if state.first_goal >= 0 else None,
        "goals": state.goals,
        "episodes": state.episode,
        "greedy_path_length": median_length(greedy),
        "greedy_reach_rate": float(np.mean([p["reached"] for p in greedy])),
        "sample_reach_rate": float(np.mean([p["reached"] for p in sampled])) if sampled else None,
        "sample_median_length": median_length(sampled) if sampled else None,
        "decisions_per_second": state.done / state.seconds if state.seconds else None,
        "agent_share": state.agent_seconds / state.seconds if state.seconds else None,
        "wall_seconds": state.seconds,
        "greedy_path": greedy[0]["path"],
    }
    write_csv(
        folder / "curve.csv",
        ["decisions", "reward"],
        [((i + 1) * options.window, r) for i, r in enumerate(state.curve)],
    )
    write_json(folder / "result.json", result)
    return result


def median_length(paths: list[dict]) -> float | None:
    """Median path length of evaluation episodes, None unless at least half reached the goal.

    The greedy policy is random too (its argmax search starts from the best of M random
    actions), so one rollout says little; over several, this is its typical path."""
    lengths = sorted(p["length"] for p in paths if p["reached"])
    if 2 * len(lengths) < len(paths):
        return None
    return float(np.median(lengths))


# --- every seed -----------------------------------------------------------------


def run(
    options: RunOptions, *, workers: int | None = None, resume: bool = False, progress: Progress | None = None
) -> dict:
    """Train every seed (in ``workers`` processes), then write the summary and plot.
    The run folder is locked meanwhile; RunError if another live process writes it."""
    spec = _check(options, resume)
    out = options.folder
    with storage.writing(out):
        out.mkdir(parents=True, exist_ok=True)
    with storage.lock(out):
        write_settings(options, spec)
        workers = max(1, min(workers or os.cpu_count() or 1, len(options.seeds)))
        with Stop() as stop:
            if workers == 1:
                results = _run_serial(options, resume, progress, stop)
            else:
                results = _Pool(options, workers, resume, progress, stop).run()
        interrupted = [r["seed"] for r in results if r.get("interrupted")]
        if interrupted:
            return {"interrupted": interrupted, "out": str(out)}
        summary = summarise(options, spec, results)
        write_json(out / SUMMARY, summary)
        plots.learning_curves(
            [(f"{summary['coding']} coding", summary)],
            out / "curve.png",
            title=f"{summary['task']}: {len(results)} seeds",
        )
    return summary


def _run_serial(options: RunOptions, resume: bool, progress: Progress | None, stop: Stop) -> list[dict]:
    results = []
    for seed in options.seeds:
        if stop.requested:  # a seed not started is interrupted at its last checkpoint
            results.append({"seed": seed, "interrupted": True, "decisions": None})
            continue
        results.append(train_seed(options, seed, resume=resume, progress=progress, stop=stop))
    return results


class _Pool:
    """Seeds in worker processes, at most ``workers`` at once, each reporting through a
    pipe of its own (no lock shared with a process that may be killed holding it)."""

    def __init__(self, options: RunOptions, workers: int, resume: bool, progress: Progress | None, stop: Stop):
        self.options, self.workers, self.resume, self.progress, self.stop = options, workers, resume, progress, stop
        self.context = multiprocessing.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        self.results: dict[int, dict] = {}
        self.failures: dict[int, str] = {}
        self.running: dict[int, tuple] = {}  # seed -> (process, connection)
        self._forwarded = False

    def run(self) -> list[dict]:
        pending = list(self.options.seeds)
        try:
            while pending or self.running:
                while pending and len(self.running) < self.workers and not self.stop.requested:
                    self._start(pending.pop(0))
                if self.stop.requested:
                    self._forward_stop()
                    for seed in pending:
                        self.results[seed] = {"seed": seed, "interrupted": True, "decisions": None}
                    pending = []
                self._collect(timeout=0.2)
        finally:
            for process, _ in self.running.values():  # an error in this process: leave no worker behind
                process.terminate()
                process.join()
        if self.failures:
            raise RunError("; ".join(self.failures[s] for s in sorted(self.failures)) + self._others())
        return [self.results[s] for s in self.options.seeds]

    def _start(self, seed: int) -> None:
        reader, writer = self.context.Pipe(duplex=False)
        process = self.context.Process(
            target=_worker,
            args=(self.options, seed, self.resume, writer, os.getpid()),
            name=f"rrcc seed {seed}",
            daemon=True,
        )
        process.start()
        writer.close()  # the worker holds the only writing end: its death is an EOF here
        self.running[seed] = (process, reader)

    def _forward_stop(self) -> None:
        """A stop asked of this process (SIGTERM is not sent to the workers by a terminal)."""
        if not self._forwarded:
            self._forwarded = True
            for process, _ in self.running.values():
                if process.is_alive():
                    os.kill(process.pid, signal.SIGTERM)

    def _collect(self, timeout: float) -> None:
        readers = {conn: seed for seed, (_, conn) in self.running.items()}
        for conn in wait(list(readers), timeout=timeout):
            seed = readers[conn]
            try:
                kind, payload = conn.recv()
            except (EOFError, OSError):
                self._ended(seed)
                continue
            if kind == "progress":
                if self.progress is not None:
                    self.progress(payload)
            elif kind == "result":
                self.results[seed] = payload
            else:
                self.failures[seed] = payload

    def _ended(self, seed: int) -> None:
        process, conn = self.running.pop(seed)
        conn.close()
        process.join()
        if seed in self.results or seed in self.failures:
            return
        code = process.exitcode
        how = f"was killed by {signal.Signals(-code).name}" if code < 0 else f"exited with status {code}"
        done = _checkpointed(self.options, seed)
        self.failures[seed] = (
            f"seed {seed}: its worker process (pid {process.pid}) {how} before it finished; "
            f"its last checkpoint ({done}) is kept: continue with --resume"
        )

    def _others(self) -> str:
        finished = [s for s, r in sorted(self.results.items()) if not r.get("interrupted")]
        return f" (seeds {', '.join(map(str, finished))} finished)" if finished else ""


def _checkpointed(options: RunOptions, seed: int) -> str:
    path = seed_dir(options.folder, seed) / CHECKPOINT
    return f"{path}" if path.exists() else "none: that seed starts again from nothing"


def _worker(options: RunOptions, seed: int, resume: bool, conn, parent: int) -> None:
    """One seed in a worker process; dies with ``parent`` (SIGTERM: it checkpoints first)."""
    _die_with_parent(parent)

    def report(message) -> None:
        if os.getppid() == parent:  # nobody reads a dead parent's pipe: it would fill and block
            conn.send(message)

    try:
        report(("result", train_seed(options, seed, resume=resume, progress=lambda r: report(("progress", r)))))
    except (RunError, ValueError) as err:
        report(("failed", f"seed {seed}: {err}"))
    except BaseException:  # a bug: its traceback, in the error that names the seed
        report(("failed", f"seed {seed} failed:\n{traceback.format_exc()}"))
    finally:
        conn.close()


def _die_with_parent(parent: int) -> None:
    """Ask the kernel for SIGTERM when the parent dies (Linux); exit now if it already has."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
    if os.getppid() != parent:
        os._exit(1)


def _check(options: RunOptions, resume: bool) -> TaskSpec:
    """The run's task, and every check that can fail before anything is written: the
    folder, the resumed run's options, the agent settings, a first episode's start."""
    check_folder(options, resume)
    spec = load_spec(options)
    if resume:
        check_resume(options, spec)
    Agent.from_spaces(spec.state, spec.action, agent_config(spec, options), options.seeds[0])
    try:
        DecisionEnvironment(spec, seed=options.seeds[0]).reset()
    except RuntimeError as err:  # rrcc.env.task: no contact-free start found; a task file's fault
        raise TaskFileError(str(err)) from None
    return spec


def summarise(options: RunOptions, spec: TaskSpec, results: list[dict]) -> dict:
    """The run's summary: per-seed records and the mean and standard deviation across seeds."""
    curves = np.array([r["curve"] for r in results], dtype=np.float64)
    lengths = [r["greedy_path_length"] for r in results if r["greedy_path_length"] is not None]
    settings = agent_config(spec, options)
    return {
        "task": spec.name,
        "coding": settings.coding,
        "selection": settings.selection,
        "rule": settings.rule,
        "decisions": options.decisions,
        "window": options.window,
        "seeds": [{k: v for k, v in r.items() if k != "greedy_path"} for r in results],
        "mean_curve": curves.mean(axis=0).tolist(),
        "std_curve": curves.std(axis=0).tolist(),
        "greedy_reached": len(lengths),
        "greedy_median_length": float(np.median(lengths)) if lengths else None,
        "mean_final_reward": float(curves[:, -1].mean()) if curves.size else None,
        "mean_decisions_per_second": float(np.mean([r["decisions_per_second"] or 0 for r in results])),
        "mean_wall_seconds": float(np.mean([r["wall_seconds"] for r in results])),
    }
