"""Headless training: every seed of a run, in worker processes, then the summary.

Every seed's run is a function of its seed alone: the same seed gives the same
curve bit for bit, whether the run was interrupted and resumed or not, and
whichever process trained it. The run's folder, options and checkpoints are
``rrcc.runs``'; the decisions themselves are ``rrcc.runs.loop``'s.

The seeds run in ``rrcc.runs.pool``'s ``Pool`` (as a sweep's units do), which
stops them on Ctrl-C and SIGTERM and names a worker that dies. Faults
(docs/reliability.md) besides those: a non-finite Q stops the seed before it is
checkpointed; a full disk is a named ``DiskFull``. The run folder is locked while
it is written (``rrcc.storage.lock``).
"""

from __future__ import annotations

import contextlib
import errno
import gc
import math
import shutil
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from rrcc import storage
from rrcc.agent.actor import Agent
from rrcc.env import check
from rrcc.env.environment import DecisionEnvironment
from rrcc.env.taskfile import TaskSpec
from rrcc.runs.checkpoint import Checkpoints
from rrcc.runs.folder import (
    agent_config,
    check_folder,
    check_resume,
    load_spec,
    recording_id,
    resumed_schedule,
    run_spec,
    write_json,
    write_settings,
)
from rrcc.runs.loop import EnvironmentLoop, Evaluation, Logger, LoopState
from rrcc.runs.names import CURVE_PNG, SUMMARY, seed_dir
from rrcc.runs.options import RunOptions
from rrcc.runs.pool import Pool, Stop, interrupted
from rrcc.runs.records import write_result
from rrcc.storage import RunError
from rrcc.view import plots
from rrcc.view.recording import Recorder

Progress = Callable[[dict], None]
REACH_SAMPLES, REACH_STARTS = 200, 16
"""The budget of the reach test a fresh run makes (``rrcc check``'s is 2000 random poses and
500 starts): 0.02-0.04 s on arm8 and the manipulator (random poses find one), 5-6 s on arm32,
whose goal only the search finds (measured on 2 loaded cores)."""
_RECORDING_KEPT = "the recording stops there, and holds what was written before"
_FULL_BELOW = 1 << 20  # bytes free under which a failed write is taken for a full disk


# --- one seed -------------------------------------------------------------------


def train_seed(
    options: RunOptions, seed: int, *, resume: bool = False, progress: Progress | None = None, stop: Stop | None = None
) -> dict:
    """Train one seed to ``options.decisions``; its result record (also written to disk),
    or its ``interrupted`` record. ``stop`` is the pool's; without one, the seed handles
    Ctrl-C and SIGTERM itself."""
    folder = seed_dir(options.folder, seed)
    folder.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():  # what loading the task has to say, the run said once (``_check``)
        warnings.simplefilter("ignore")
        spec = run_spec(options)
    env = DecisionEnvironment(spec, seed=seed)
    checkpoints = Checkpoints(folder, seed=seed, spec=spec, options=options)
    if resume and checkpoints.exists():
        agent, state, timestep = checkpoints.load(env)
        finished = checkpoints.result(state)  # result.json, checked against the checkpoint
        if finished is not None and finished["decisions"] >= options.decisions:
            return finished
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
            result = interrupted(seed, loop.state.done)
        else:
            result = _finish(options, spec, seed, agent, loop.state, folder, recorder, progress)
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
    options: RunOptions,
    spec: TaskSpec,
    seed: int,
    agent: Agent,
    state: LoopState,
    folder: Path,
    logger: Logger | None,
    progress: Progress | None,
) -> dict:
    """Evaluate the trained agent (its first greedy rollout to ``logger``, ``progress`` after
    each rollout), write the seed's curve and result (episodes.csv is complete: the last
    checkpoint appended the rest); the result record."""
    evaluation = Evaluation(agent, spec, seed=seed)
    n_greedy = max(options.eval_episodes, 1)
    rollouts = n_greedy + options.eval_episodes

    def rollout(i: int) -> dict:
        greedy = i < n_greedy
        path = evaluation.rollout(
            temperature=0.0 if greedy else options.eval_temperature,
            cap=options.eval_cap,
            logger=logger if i == 0 else None,
        )
        if progress is not None:
            progress({**_progress(seed, state, options), "evaluated": i + 1, "rollouts": rollouts})
        return path

    paths = [rollout(i) for i in range(rollouts)]
    greedy, sampled = paths[:n_greedy], paths[n_greedy:]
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
    write_result(folder, result, options.window)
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
    options: RunOptions,
    *,
    workers: int | None = None,
    resume: bool = False,
    progress: Progress | None = None,
    warn: Callable[[str], None] | None = None,
) -> dict:
    """Train every seed (in ``workers`` processes), then write the summary and plot; or,
    stopped, ``{"interrupted": seeds, "out": folder}``. The run folder is locked meanwhile;
    RunError if another live process writes it. A fresh run first hands ``warn`` a line
    for each doubt of ``reach_doubts`` (it trains anyway); a resumed one, a note of what a
    larger budget does to the anneal (``resumed_schedule``)."""
    pool = Pool(workers)  # --workers refused before anything is written
    spec = _check(options, resume)
    if warn is not None:
        if resume:
            schedule = resumed_schedule(spec, options)
            lines = [] if schedule is None else [f"note: {schedule}"]
        else:
            lines = reach_doubts(spec)
        for line in lines:
            warn(line)

    def report(message: dict) -> None:
        if progress is not None and message["event"] == "progress":
            progress(message)

    out = options.folder
    with storage.writing(out):
        out.mkdir(parents=True, exist_ok=True)
    with storage.lock(out):
        write_settings(options, spec)
        results = pool.run([(options, seed) for seed in options.seeds], train_seed, resume=resume, report=report)
        stopped = [r["seed"] for r in results if r.get("interrupted")]
        if stopped:
            return {"interrupted": stopped, "out": str(out)}
        summary = summarise(options, spec, results)
        write_json(out / SUMMARY, summary)
        plots.learning_curves(
            [(f"{summary['coding']} coding", summary)],
            out / CURVE_PNG,
            title=f"{spec.description or summary['task']}: {len(results)} seeds",
        )
    return summary


def _check(options: RunOptions, resume: bool) -> TaskSpec:
    """The run's task, and every check that can fail before anything is written: the
    folder, the resumed run's options, the agent settings, a first episode's start."""
    check_folder(options, resume)
    spec = run_spec(options) if resume else load_spec(options)
    if resume:
        check_resume(options, spec)
    Agent.from_spaces(spec.state, spec.action, agent_config(spec, options), options.seeds[0])
    DecisionEnvironment(spec, seed=options.seeds[0]).reset()  # a jittered start finds a contact-free draw
    return spec


def reach_doubts(spec: TaskSpec) -> list[str]:
    """``rrcc check``'s reach test on a small budget (``REACH_SAMPLES``): a line naming the
    task file for each finding that is not ok, ERROR where geometry proves the goal out of
    reach, WARNING where the search found no contact-free pose in it."""
    found = check.reach_findings(spec, REACH_SAMPLES, np.random.default_rng(0), starts=REACH_STARTS)
    return [
        f"{f.level.upper().replace('WARN', 'WARNING')}: {spec.path}: {f.message}. Training anyway; "
        f"rrcc check {spec.path} tries harder"
        for f in found
        if f.level != "ok"
    ]


def summarise(options: RunOptions, spec: TaskSpec, results: list[dict]) -> dict:
    """The run's summary: per-seed records and the mean and standard deviation across seeds."""
    curves = np.array([r["curve"] for r in results], dtype=np.float64)
    lengths = [r["greedy_path_length"] for r in results if r["greedy_path_length"] is not None]
    settings = agent_config(spec, options)
    return {
        "task": spec.name,
        "description": spec.description,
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
