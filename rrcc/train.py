"""Headless training: seeds in parallel processes, checkpoints, resume, a summary.

A run is a folder::

    settings.json        what was asked for, resolved (task, agent settings, run options)
    task.toml            the task file as it was read
    seed_<n>/curve.csv   reward summed over each window of ``window`` decisions (the paper's y axis)
    seed_<n>/episodes.csv  each episode's end, length and how it ended
    seed_<n>/checkpoint.npz, seed_<n>/loop.npz   the latest checkpoint (agent, environment, loop)
    seed_<n>/result.json  the seed's figures once it has finished
    summary.json, curve.png

Every seed's run is a function of its seed alone: the same seed gives the same
curve bit for bit, whether the run was interrupted and resumed or not.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import queue as queue_lib
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import dm_env
import numpy as np

from rrcc import resources, taskfile
from rrcc.decisions import DecisionEnvironment

SETTINGS = "settings.json"
SUMMARY = "summary.json"


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """What one ``rrcc train`` run does; stored in ``settings.json``."""

    task: str
    """A bundled task name or a task file path."""
    out: str
    """The run's output folder."""
    decisions: int = 20_000
    """Decisions of training per seed."""
    seeds: tuple[int, ...] = (0,)
    agent: dict[str, Any] = dataclasses.field(default_factory=dict)
    """Agent settings that override the task file's ``[agent]`` table."""
    motion: str | None = None
    """Override of the task file's motion mode (kinematic or dynamic)."""
    window: int = 100
    """Decisions per point of the learning curve."""
    checkpoint_every: int = 5_000
    """Decisions between checkpoints (one is also written on Ctrl-C and at the end)."""
    eval_cap: int = 50
    """Decisions after which an evaluation episode counts as not reaching the goal."""
    eval_episodes: int = 20
    """Evaluation episodes per policy (greedy and low-temperature) at the end."""
    eval_temperature: float = 0.1
    """Temperature of the sampled evaluation policy."""
    rerun: str | None = None
    """Record to rerun: each seed to ``seed_<n>/<this file name>`` in the run folder."""
    rerun_every: int = 50
    """Log every n-th training episode to the recording (greedy evaluations always)."""
    rerun_spawn: bool = False
    """Also stream the recordings to a rerun viewer (spawned if none runs)."""

    def __post_init__(self) -> None:
        for name, low in (("decisions", 1), ("window", 1), ("checkpoint_every", 1), ("eval_cap", 1),
                          ("eval_episodes", 0), ("rerun_every", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"option --{name.replace('_', '-')}: expected an integer >= {low}, found {value!r}")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"option --seeds: expected distinct seeds, found {list(self.seeds)}")
        if self.motion not in (None, *taskfile.MOTION_MODES):
            raise ValueError(f"option --motion: expected one of {list(taskfile.MOTION_MODES)}, found {self.motion!r}")
        if not self.eval_temperature >= 0:
            raise ValueError(f"option --eval-temperature: expected a number >= 0, found {self.eval_temperature!r}")

    def to_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["seeds"] = list(self.seeds)
        return out


def task_argument(name_or_path: str) -> str:
    """A task as a run records it: a bundled name as it is, a task file as its absolute
    path (so that ``eval`` and ``--resume`` find it from any folder)."""
    return str(resources.task_path(name_or_path)) if Path(name_or_path).suffix == ".toml" \
        or Path(name_or_path).exists() else name_or_path


def saved_options(out: str | Path, *, task: str | None = None) -> RunOptions:
    """The options a run in ``out`` was started with (for ``--resume``: ``task`` must match)."""
    path = Path(out) / SETTINGS
    if not path.exists():
        raise FileNotFoundError(f"--resume: {path} does not exist: nothing to resume")
    saved = json.loads(path.read_text())["options"]
    if task is not None and saved["task"] != task:
        raise ValueError(f"--resume: the run in {out} trained task {saved['task']!r}, found {task!r}")
    return RunOptions(**{**saved, "seeds": tuple(saved["seeds"])})


def load_spec(options: RunOptions) -> taskfile.TaskSpec:
    """The task of a run, with the run's motion override applied."""
    spec = taskfile.load(options.task)
    if options.motion is not None:
        spec = dataclasses.replace(spec, motion=dataclasses.replace(spec.motion, mode=options.motion))
    return spec


def agent_overrides(spec: taskfile.TaskSpec, options: RunOptions) -> dict[str, Any]:
    """The run's agent overrides, with an annealing schedule of ``anneal_decisions = 0``
    stretched over the whole run."""
    overrides = dict(options.agent)
    config = spec.agent.replace(**overrides)
    if config.temperature_end is not None and config.anneal_decisions == 0:
        overrides["anneal_decisions"] = options.decisions
    return overrides


# --- one seed ---------------------------------------------------------------

@dataclasses.dataclass
class _Loop:
    """The training loop's own state: what a checkpoint must hold besides agent and env."""

    done: int = 0
    episode: int = 0
    episode_length: int = 0
    goals: int = 0
    first_goal: int = -1
    window_sum: float = 0.0
    curve: list = dataclasses.field(default_factory=list)
    episodes: list = dataclasses.field(default_factory=list)  # (end decision, length, outcome)
    seconds: float = 0.0
    agent_seconds: float = 0.0

    def record(self, reward: float, window: int) -> None:
        self.done += 1
        self.episode_length += 1
        self.window_sum += reward
        if reward > 0:
            self.goals += 1
            if self.first_goal < 0:
                self.first_goal = self.done
        if self.done % window == 0:
            self.curve.append(self.window_sum)
            self.window_sum = 0.0

    def end_episode(self, outcome: str) -> None:
        self.episodes.append((self.done, self.episode_length, outcome))
        self.episode += 1
        self.episode_length = 0

    def reward_last(self, window: int) -> float:
        return self.curve[-1] if self.curve else self.window_sum * window / max(self.done, 1)


def _save_checkpoint(seed_dir: Path, agent, env: DecisionEnvironment, loop: _Loop,
                     timestep: dm_env.TimeStep) -> None:
    """Write agent, environment and loop state; each file replaced whole, never half-written."""
    agent_tmp = seed_dir / "checkpoint.tmp.npz"
    agent.save(agent_tmp)
    loop_state = {f"env_{k}": v for k, v in env.snapshot().items()}
    loop_state.update({f"obs_{k}": np.asarray(v) for k, v in timestep.observation.items()})
    loop_state["timestep"] = np.array([int(timestep.step_type), timestep.reward or 0.0,
                                       1.0 if timestep.discount is None else timestep.discount])
    loop_fields = dataclasses.asdict(loop)
    loop_state["loop"] = np.array(json.dumps(loop_fields))
    loop_tmp = seed_dir / "loop.tmp.npz"
    with open(loop_tmp, "wb") as fh:
        np.savez(fh, **loop_state)
    os.replace(agent_tmp, seed_dir / "checkpoint.npz")
    os.replace(loop_tmp, seed_dir / "loop.npz")


def _load_checkpoint(seed_dir: Path, env: DecisionEnvironment):
    from rrcc.agent import Agent

    agent = Agent.load(seed_dir / "checkpoint.npz", env)
    with np.load(seed_dir / "loop.npz") as data:
        env.restore({k[4:]: data[k] for k in data.files if k.startswith("env_")})
        observation = {k[4:]: data[k].copy() for k in data.files if k.startswith("obs_")}
        step_type, reward, discount = data["timestep"].tolist()
        loop_fields = json.loads(str(data["loop"]))
    loop = _Loop(**{**loop_fields, "episodes": [tuple(e) for e in loop_fields["episodes"]]})
    timestep = dm_env.TimeStep(dm_env.StepType(int(step_type)), reward if step_type else None,
                               discount if step_type else None, observation)
    return agent, loop, timestep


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


def train_seed(options: RunOptions, seed: int, *, resume: bool = False,
               progress: Callable[[dict], None] | None = None) -> dict:
    """Train one seed to ``options.decisions``; its result record (also written to disk)."""
    out = Path(options.out)
    seed_dir = out / f"seed_{seed}"
    seed_dir.mkdir(parents=True, exist_ok=True)
    if resume and (seed_dir / "result.json").exists():
        result = json.loads((seed_dir / "result.json").read_text())
        if result["decisions"] >= options.decisions:
            return result
    spec = load_spec(options)
    env = DecisionEnvironment(spec, seed=seed)
    if resume and (seed_dir / "loop.npz").exists():
        agent, loop, timestep = _load_checkpoint(seed_dir, env)
    else:
        from rrcc.agent import Agent

        agent = Agent(env, seed=seed, **agent_overrides(spec, options))
        loop = _Loop()
        timestep = env.reset()
        agent.observe_first(timestep)
    recorder = _recorder(options, spec, seed_dir, seed)
    try:
        return _train_loop(options, spec, seed, seed_dir, env, agent, loop, timestep, recorder, progress)
    finally:
        if recorder is not None:
            recorder.close()


def _train_loop(options: RunOptions, spec, seed: int, seed_dir: Path, env: DecisionEnvironment, agent,
                loop: _Loop, timestep: dm_env.TimeStep, recorder, progress) -> dict:
    """Decisions until the budget or Ctrl-C, checkpointing; then the seed's result (or a
    record that says it was interrupted)."""
    last_report = 0.0
    with _Stop() as stop:
        while loop.done < options.decisions and not stop.requested:
            t0 = time.perf_counter()
            action = agent.select_action(timestep)
            t1 = time.perf_counter()
            timestep = env.step(action)
            t2 = time.perf_counter()
            agent.observe(action, timestep)
            t3 = time.perf_counter()
            loop.agent_seconds += (t1 - t0) + (t3 - t2)
            if recorder is not None and recorder.wants_episode(loop.episode):
                recorder.log_decision(seed=seed, episode=loop.episode, decision=loop.done,
                                      step_in_episode=loop.episode_length, record=env.last_decision,
                                      q=agent.last_q, td=agent.last_td)
            loop.record(float(timestep.reward), options.window)
            if recorder is not None and loop.done % options.window == 0:
                recorder.log_curve(seed=seed, decision=loop.done, reward_100=loop.curve[-1],
                                   episode_length=loop.episodes[-1][1] if loop.episodes else None)
            if timestep.last():
                loop.end_episode("goal" if timestep.discount == 0 else "truncated")
                timestep = env.reset()
                agent.observe_first(timestep)
            loop.seconds += time.perf_counter() - t0
            checkpoint = loop.done % options.checkpoint_every == 0
            if checkpoint:
                _save_checkpoint(seed_dir, agent, env, loop, timestep)
            if progress is not None and (checkpoint or t3 - last_report > 1.0 or loop.done == options.decisions):
                last_report = t3
                progress(_progress(seed, loop, options))
        _save_checkpoint(seed_dir, agent, env, loop, timestep)
    if loop.done < options.decisions:
        return {"seed": seed, "interrupted": True, "decisions": loop.done}
    return _finish(options, spec, seed, agent, loop, seed_dir, recorder)


def _progress(seed: int, loop: _Loop, options: RunOptions) -> dict:
    return {"seed": seed, "done": loop.done, "total": options.decisions, "goals": loop.goals,
            "reward_100": loop.reward_last(options.window),
            "decisions_per_second": loop.done / loop.seconds if loop.seconds else 0.0}


def _recorder(options: RunOptions, spec, seed_dir: Path, seed: int):
    if not (options.rerun or options.rerun_spawn):
        return None
    from rrcc.recording import Recorder

    path = seed_dir / Path(options.rerun).name if options.rerun else None
    return Recorder(spec, path, spawn=options.rerun_spawn,
                    episodes_every=options.rerun_every, recording_name=f"{spec.name} seed {seed}")


def _finish(options: RunOptions, spec, seed: int, agent, loop: _Loop, seed_dir: Path, recorder) -> dict:
    """Evaluate the trained agent, write the seed's CSVs and result; the result record."""
    greedy = [evaluate(agent, spec, temperature=0.0, cap=options.eval_cap, seed=seed,
                       recorder=recorder if i == 0 else None)
              for i in range(max(options.eval_episodes, 1))]
    sampled = [evaluate(agent, spec, temperature=options.eval_temperature, cap=options.eval_cap, seed=seed)
               for _ in range(options.eval_episodes)]
    result = {
        "seed": seed,
        "decisions": loop.done,
        "curve": loop.curve,
        "first_goal": loop.first_goal if loop.first_goal >= 0 else None,
        "goals": loop.goals,
        "episodes": loop.episode,
        "greedy_path_length": _median_length(greedy),
        "greedy_reach_rate": float(np.mean([p["reached"] for p in greedy])),
        "sample_reach_rate": float(np.mean([p["reached"] for p in sampled])) if sampled else None,
        "sample_median_length": _median_length(sampled) if sampled else None,
        "decisions_per_second": loop.done / loop.seconds if loop.seconds else None,
        "agent_share": loop.agent_seconds / loop.seconds if loop.seconds else None,
        "wall_seconds": loop.seconds,
        "greedy_path": greedy[0]["path"],
    }
    _write_csv(seed_dir / "curve.csv", ["decisions", "reward"],
               [((i + 1) * options.window, r) for i, r in enumerate(loop.curve)])
    _write_csv(seed_dir / "episodes.csv", ["end_decision", "length", "outcome"], loop.episodes)
    _write_json(seed_dir / "result.json", result)
    return result


def _median_length(paths: list[dict]) -> float | None:
    """Median path length of evaluation episodes, None unless at least half reached the goal.

    The greedy policy is random too (its argmax search starts from the best of M random
    actions), so one rollout says little; over several, this is its typical path."""
    lengths = sorted(p["length"] for p in paths if p["reached"])
    if 2 * len(lengths) < len(paths):
        return None
    return float(np.median(lengths))


def evaluate(agent, spec: taskfile.TaskSpec, *, temperature: float, cap: int, seed: int = 0,
             recorder=None) -> dict:
    """One episode of the agent's policy at ``temperature`` from the initial state, without
    learning: ``{"reached", "length", "path"}``, the path listing each decision's targets,
    outcome and tip position. A greedy (T = 0) rollout that revisits a state stops there:
    it would loop."""
    env = DecisionEnvironment(spec, seed=seed)
    timestep = env.reset()
    path, seen = [], {env.physics.data.qpos.tobytes()}
    for i in range(cap):
        choice = agent.act(timestep.observation["position"], temperature=temperature)
        timestep = env.step(choice.action)
        decision = env.last_decision
        path.append({"targets": choice.action.tolist(), "outcome": decision.outcome,
                     "tip": timestep.observation["tip"].tolist(), "q": float(choice.q)})
        if recorder is not None and recorder.wants_episode(0, greedy=True):
            recorder.log_decision(seed=seed, episode=-1, decision=i, step_in_episode=i, record=decision,
                                  q=float(choice.q), td=None, greedy=True)
        if decision.outcome == "goal":
            return {"reached": True, "length": i + 1, "path": path}
        key = env.physics.data.qpos.tobytes()
        if temperature == 0.0 and key in seen:
            break
        seen.add(key)
    return {"reached": False, "length": None, "path": path}


# --- many seeds -------------------------------------------------------------

def run(options: RunOptions, *, workers: int | None = None, resume: bool = False,
        progress: Callable[[dict], None] | None = None) -> dict:
    """Train every seed (in ``workers`` processes), then write the summary and plot."""
    out = Path(options.out)
    spec = _prepare(out, options, resume)
    workers = max(1, min(workers or os.cpu_count() or 1, len(options.seeds)))
    if workers == 1:
        results = [train_seed(options, s, resume=resume, progress=progress) for s in options.seeds]
    else:
        results = _run_parallel(options, workers, resume, progress)
    interrupted = [r["seed"] for r in results if r.get("interrupted")]
    if interrupted:
        return {"interrupted": interrupted, "out": str(out)}
    summary = summarise(options, spec, results)
    _write_json(out / SUMMARY, summary)
    from rrcc import plots

    plots.learning_curves([(f"{summary['coding']} coding", summary)], out / "curve.png",
                          title=f"{summary['task']}: {len(results)} seeds")
    return summary


def _run_parallel(options: RunOptions, workers: int, resume: bool, progress) -> list[dict]:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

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


def _prepare(out: Path, options: RunOptions, resume: bool) -> taskfile.TaskSpec:
    """Create the run folder, or check that a resumed run is the same run; the run's task."""
    spec = load_spec(options)
    if resume:
        saved = saved_options(out).to_dict()
        for key, value in options.to_dict().items():
            if key not in ("decisions", "out") and saved[key] != value:
                raise ValueError(f"--resume: option --{key.replace('_', '-')} was {saved[key]!r} "
                                 f"in {out / SETTINGS}, found {value!r}")
        if (out / "task.toml").read_bytes() != spec.path.read_bytes():
            raise ValueError(f"--resume: {spec.path} has changed since the run in {out} started "
                             f"(its copy: {out / 'task.toml'})")
    elif out.exists() and any(out.iterdir()):
        raise ValueError(f"output folder {out} is not empty: pass --resume to continue that run, "
                         "or choose another --out")
    from rrcc.agent import Agent

    overrides = agent_overrides(spec, options)
    Agent(DecisionEnvironment(spec), seed=options.seeds[0], **overrides)  # bad settings fail here
    out.mkdir(parents=True, exist_ok=True)
    settings = {"options": options.to_dict(), "task": spec.name, "task_path": str(spec.path),
                "motion": spec.motion.mode, "agent": spec.agent.replace(**overrides).to_dict()}
    _write_json(out / SETTINGS, settings)
    (out / "task.toml").write_bytes(spec.path.read_bytes())
    return spec


def summarise(options: RunOptions, spec: taskfile.TaskSpec, results: list[dict]) -> dict:
    """The run's summary: per-seed records and the mean and standard deviation across seeds."""
    curves = np.array([r["curve"] for r in results], dtype=np.float64)
    lengths = [r["greedy_path_length"] for r in results if r["greedy_path_length"] is not None]
    agent_config = spec.agent.replace(**agent_overrides(spec, options))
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


def _write_csv(path: Path, header: list[str], rows) -> None:
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)
    os.replace(tmp, path)


def _write_json(path: Path, value: Any) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(value, indent=1) + "\n")
    os.replace(tmp, path)
