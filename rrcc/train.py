"""Headless training: every seed of a run, in worker processes, then the summary.

Every seed's run is a function of its seed alone: the same seed gives the same
curve bit for bit, whether the run was interrupted and resumed or not, and
whichever process trained it. The run's folder, options and checkpoints are
``rrcc.runs``'; the decisions themselves are ``rrcc.loop``'s.
"""

from __future__ import annotations

import multiprocessing
import os
import queue as queue_lib
import signal
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from rrcc import plots, runs
from rrcc.agent import Agent
from rrcc.decisions import DecisionEnvironment
from rrcc.loop import EnvironmentLoop, LoopState, Logger, evaluate
from rrcc.recording import Recorder
from rrcc.runs import RunOptions
from rrcc.taskfile import TaskSpec

Progress = Callable[[dict], None]


class _Stop:
    """Turns Ctrl-C (SIGINT) into a request to checkpoint and stop between decisions."""

    def __init__(self):
        self.requested = False
        self._previous = None

    def __enter__(self):
        def request(signum, frame):
            self.requested = True
        try:
            self._previous = signal.signal(signal.SIGINT, request)
        except ValueError:  # not the main thread: Ctrl-C stays as it was
            self._previous = None
        return self

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


# --- one seed -------------------------------------------------------------------

def train_seed(options: RunOptions, seed: int, *, resume: bool = False, progress: Progress | None = None) -> dict:
    """Train one seed to ``options.decisions``; its result record (also written to disk),
    or a record saying it was interrupted."""
    folder = runs.seed_dir(options, seed)
    folder.mkdir(parents=True, exist_ok=True)
    if resume and (folder / "result.json").exists():
        result = runs.read_json(folder / "result.json")
        if result["decisions"] >= options.decisions:
            return result
    spec = runs.load_spec(options)
    env = DecisionEnvironment(spec, seed=seed)
    if resume and runs.has_checkpoint(folder):
        agent, state, timestep = runs.load_checkpoint(folder, env)
    else:
        agent = Agent.from_spaces(spec.state, spec.action, runs.agent_config(spec, options), seed)
        state, timestep = None, None
    recorder = _recorder(options, spec, folder, seed)
    try:
        loop = EnvironmentLoop(env, agent, window=options.window, logger=recorder, seed=seed,
                               state=state, timestep=timestep)
        _run_with_checkpoints(loop, options, folder, seed, progress)
        if loop.state.done < options.decisions:
            return {"seed": seed, "interrupted": True, "decisions": loop.state.done}
        return _finish(options, spec, seed, agent, loop.state, folder, recorder)
    finally:
        if recorder is not None:
            recorder.close()


def _run_with_checkpoints(loop: EnvironmentLoop, options: RunOptions, folder: Path, seed: int,
                          progress: Progress | None) -> None:
    """The loop to the budget or Ctrl-C, a checkpoint every ``checkpoint_every`` decisions
    and at the end, progress at each checkpoint and about once a second."""
    last_report = time.perf_counter()

    def tick(state: LoopState) -> None:
        nonlocal last_report
        checkpoint = state.done % options.checkpoint_every == 0
        if checkpoint:
            runs.save_checkpoint(folder, loop.actor, loop.env, state, loop.timestep)
        now = time.perf_counter()
        if progress is not None and (checkpoint or now - last_report > 1.0 or state.done == options.decisions):
            last_report = now
            progress(_progress(seed, state, options))

    with _Stop() as stop:
        loop.run(options.decisions, should_stop=lambda: stop.requested, every=1, on_every=tick)
        runs.save_checkpoint(folder, loop.actor, loop.env, loop.state, loop.timestep)


def _progress(seed: int, state: LoopState, options: RunOptions) -> dict:
    return {"seed": seed, "done": state.done, "total": options.decisions, "goals": state.goals,
            "reward_100": state.reward_last(options.window),
            "decisions_per_second": state.done / state.seconds if state.seconds else 0.0}


def _recorder(options: RunOptions, spec: TaskSpec, folder: Path, seed: int) -> Recorder | None:
    if not (options.rerun or options.rerun_spawn):
        return None
    path = folder / Path(options.rerun).name if options.rerun else None
    return Recorder(spec, path, spawn=options.rerun_spawn, episodes_every=options.rerun_every,
                    recording_name=f"{spec.name} seed {seed}")


def _finish(options: RunOptions, spec: TaskSpec, seed: int, agent: Agent, state: LoopState, folder: Path,
            logger: Logger | None) -> dict:
    """Evaluate the trained agent, write the seed's CSVs and result; the result record."""
    greedy = [evaluate(agent, spec, temperature=0.0, cap=options.eval_cap, seed=seed,
                       logger=logger if i == 0 else None)
              for i in range(max(options.eval_episodes, 1))]
    sampled = [evaluate(agent, spec, temperature=options.eval_temperature, cap=options.eval_cap, seed=seed)
               for _ in range(options.eval_episodes)]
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
    runs.write_csv(folder / "curve.csv", ["decisions", "reward"],
                   [((i + 1) * options.window, r) for i, r in enumerate(state.curve)])
    runs.write_csv(folder / "episodes.csv", ["end_decision", "length", "outcome"], state.episodes)
    runs.write_json(folder / "result.json", result)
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

def run(options: RunOptions, *, workers: int | None = None, resume: bool = False,
        progress: Progress | None = None) -> dict:
    """Train every seed (in ``workers`` processes), then write the summary and plot."""
    spec = _prepare(options, resume)
    workers = max(1, min(workers or os.cpu_count() or 1, len(options.seeds)))
    if workers == 1:
        results = [train_seed(options, s, resume=resume, progress=progress) for s in options.seeds]
    else:
        results = _run_parallel(options, workers, resume, progress)
    out = options.folder
    interrupted = [r["seed"] for r in results if r.get("interrupted")]
    if interrupted:
        return {"interrupted": interrupted, "out": str(out)}
    summary = summarise(options, spec, results)
    runs.write_json(out / runs.SUMMARY, summary)
    plots.learning_curves([(f"{summary['coding']} coding", summary)], out / "curve.png",
                          title=f"{summary['task']}: {len(results)} seeds")
    return summary


def _run_parallel(options: RunOptions, workers: int, resume: bool, progress: Progress | None) -> list[dict]:
    context = multiprocessing.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    reports = context.Manager().Queue()
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool, _Stop():
        futures = [pool.submit(_worker, options, seed, resume, reports) for seed in options.seeds]
        while not all(f.done() for f in futures):
            try:
                report = reports.get(timeout=0.2)
            except queue_lib.Empty:
                continue
            if progress is not None:
                progress(report)
        return [f.result() for f in futures]


def _worker(options: RunOptions, seed: int, resume: bool, reports) -> dict:
    return train_seed(options, seed, resume=resume, progress=reports.put)


def _prepare(options: RunOptions, resume: bool) -> TaskSpec:
    """Create the run folder, or check that a resumed run is the same run; the run's task.
    Bad agent settings fail here, before anything is written."""
    spec = runs.load_spec(options)
    out = options.folder
    if resume:
        runs.check_resume(options, spec)
    elif out.exists() and any(out.iterdir()):
        raise ValueError(f"output folder {out} is not empty: pass --resume to continue that run, "
                         "or choose another --out")
    Agent.from_spaces(spec.state, spec.action, runs.agent_config(spec, options), options.seeds[0])
    runs.write_settings(options, spec)
    return spec


def summarise(options: RunOptions, spec: TaskSpec, results: list[dict]) -> dict:
    """The run's summary: per-seed records and the mean and standard deviation across seeds."""
    curves = np.array([r["curve"] for r in results], dtype=np.float64)
    lengths = [r["greedy_path_length"] for r in results if r["greedy_path_length"] is not None]
    agent_config = runs.agent_config(spec, options)
    return {
        "task": spec.name,
        "coding": agent_config.coding,
        "selection": agent_config.selection,
        "rule": agent_config.rule,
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
