"""The deep-RL peers measured inside the project: rrcc, SAC and PPO side by side on
the same decision environments, the same machine, the same run.

    pip install -e ".[peers]"     # stable-baselines3 and torch (the CPU build)
    nice -n 19 python benchmarks/peers.py --tasks arm8 --algos rrcc sac ppo \\
        --decisions 20000 --seeds 0 --json /tmp/peers_arm8.json

Each algorithm trains one seed at a time in this process on one decision
environment (``rrcc.load``; SAC and PPO through ``rrcc.env.gym``), for ``--decisions``
decisions. Every ``--eval-every`` decisions (and at the end) training pauses and
the policy is evaluated greedily as ``rrcc.runs.loop.evaluate`` does it: rollouts from
the task's initial state (drawn from the seed, so the same state every rollout),
capped at ``--eval-cap`` decisions, stopped when a state repeats (a deterministic
policy would loop), the median path length over the rollouts (none unless at
least half reach the goal). rrcc's greedy policy is random (each Gibbs search
starts from the best of M random actions): it gets ``--rrcc-rollouts`` rollouts,
drawn from a copy of its action stream, so evaluating does not change its
training. SAC's and PPO's deterministic policies from one fixed initial state
give one path, so one rollout is the same figure.

SAC and PPO use stable-baselines3's defaults (MlpPolicy; PPO collects 2048-step
rollouts, SAC starts learning after 100 random steps) with the task file's
``gamma`` (0.9 for the bundled tasks), torch on ``--threads`` threads. rrcc uses
the task file's ``[agent]`` settings (rrcc's defaults where it has none) for the
budget, as ``rrcc train --decisions`` does (an unset anneal spans ``--decisions``).

Tasks are bundled names or task file paths. A longer arm: ``rrcc make-arm
--links 16 > /tmp/arm16.xml`` and a copy of ``tasks/arm8.toml`` beside it whose
``model`` is ``"arm16.xml"``.

The table: per task, algorithm and seed, the decisions of training after which
the greedy path was first at most 4 decisions long, the final greedy path, the
training loop's decisions/s (evaluation excluded), and the wall time (included).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import rrcc
from rrcc import config
from rrcc.agent.actor import Agent
from rrcc.env import check, taskfile
from rrcc.env.environment import DecisionEnvironment
from rrcc.runs import loop, train

ALGOS = ("rrcc", "sac", "ppo")


@dataclasses.dataclass(frozen=True)
class Settings:
    """What one run measures; each field is also a flag."""

    tasks: tuple[str, ...] = ("arm8",)
    """Bundled task names or task file paths."""
    algos: tuple[str, ...] = ALGOS
    decisions: int = 20_000
    """Decisions of training per algorithm and seed (the budget)."""
    seeds: tuple[int, ...] = (0,)
    eval_every: int = 1000
    """Decisions between greedy evaluations (one more at the end)."""
    eval_cap: int = 50
    """Decisions after which an evaluation rollout counts as not reaching the goal."""
    rrcc_rollouts: int = 20
    """Greedy rollouts per evaluation of rrcc (as ``rrcc train`` evaluates)."""
    rrcc_set: tuple[str, ...] = ()
    """rrcc agent settings over the task file's, as KEY=VALUE (``trace_decay=0.8``), as ``rrcc train`` flags do."""
    threshold: int = 4
    """The path length that counts as solved for the table's first column."""
    threads: int = 1
    """torch threads for SAC and PPO (rrcc runs on one core)."""
    motion: str | None = None
    """``kinematic`` or ``dynamic``: the motion mode for every algorithm (none: the task file's)."""
    json: str | None = None
    """Write every run's record here (rewritten after each run)."""


# --- evaluation ---------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Choice:
    action: np.ndarray
    q: float = math.nan


class _PolicyActor:
    """An SB3 policy behind the ``act`` that ``rrcc.runs.loop.evaluate`` calls: its
    deterministic action in the gymnasium scaling, returned as joint targets."""

    def __init__(self, model, gym_env):
        self._model, self._env = model, gym_env

    def act(self, position: np.ndarray, *, temperature: float | None = None) -> _Choice:
        action, _ = self._model.predict(self._env.observation_of(position), deterministic=True)
        return _Choice(self._env.targets_of(action))


def greedy_path(actor, spec: taskfile.TaskSpec, *, seed: int, rollouts: int, cap: int) -> float | None:
    """The median greedy path length (decisions) over ``rollouts`` rollouts of
    ``rrcc.runs.loop.evaluate``; None unless at least half reach the goal."""
    cap = min(cap, spec.max_decisions) if spec.max_decisions else cap
    paths = [loop.evaluate(actor, spec, temperature=0.0, cap=cap, seed=seed) for _ in range(rollouts)]
    return train.median_length(paths)  # rrcc train's rule for its greedy_path_length


class _Clock:
    """Training time with the evaluations taken out, and the evaluation curve."""

    def __init__(self, settings: Settings, evaluate: Callable[[], float | None], label: str):
        self._settings, self._evaluate, self._label = settings, evaluate, label
        self.curve: list[tuple[int, float | None]] = []
        self.eval_seconds = 0.0
        self.start = time.perf_counter()

    def after(self, done: int) -> None:
        """Evaluate if ``done`` decisions is an evaluation point."""
        s = self._settings
        if done % s.eval_every and done != s.decisions:
            return
        t0 = time.perf_counter()
        path = self._evaluate()
        self.eval_seconds += time.perf_counter() - t0
        self.curve.append((done, path))
        rate = done / max(self.train_seconds, 1e-9)
        print(
            f"  {self._label}: {done}/{s.decisions} decisions, greedy path {path}, {rate:.0f} decisions/s",
            file=sys.stderr,
            flush=True,
        )

    @property
    def train_seconds(self) -> float:
        return time.perf_counter() - self.start - self.eval_seconds


# --- the three trainers --------------------------------------------------------


def task_spec(task: str, settings: Settings) -> taskfile.TaskSpec:
    """The task, in ``--motion`` if given, its start checked as ``rrcc.load`` checks it."""
    spec = taskfile.load(task)
    spec = spec if settings.motion is None else spec.with_motion(mode=settings.motion)
    check.refuse_bad_start(spec)
    return spec


def train_rrcc(task: str, seed: int, settings: Settings, label: str) -> dict[str, Any]:
    """rrcc's agent through its Python API; the run's record."""
    spec = task_spec(task, settings)
    env = DecisionEnvironment(spec, seed=seed)
    # The task file's settings with --rrcc-set over them, for the task's joints and this budget: as `rrcc train
    # --decisions` resolves them.
    config = spec.agent.replace(**_overrides(settings)).for_components(spec.state.ndim, spec.action.ndim)
    agent = Agent.from_spaces(spec.state, spec.action, config.for_budget(settings.decisions), seed)

    def evaluate() -> float | None:
        state = agent.rng.bit_generator.state  # evaluation draws from a copy of the stream
        path = greedy_path(agent, spec, seed=seed, rollouts=settings.rrcc_rollouts, cap=settings.eval_cap)
        agent.rng.bit_generator.state = state
        return path

    _warm_up(spec, seed)
    clock = _Clock(settings, evaluate, label)
    goals = episodes = 0
    timestep = env.reset()
    agent.observe_first(timestep)
    for done in range(1, settings.decisions + 1):
        action = agent.select_action(timestep)
        timestep = env.step(action)
        agent.observe(action, timestep)
        goals += timestep.reward > 0
        if timestep.last():
            episodes += 1
            timestep = env.reset()
            agent.observe_first(timestep)
        clock.after(done)
    return _record(
        clock,
        settings,
        goals=int(goals),
        episodes=episodes,
        rollouts=settings.rrcc_rollouts,
        agent=dict(agent.config.to_dict()),
        components=[spec.state.ndim, spec.action.ndim],
    )


def _overrides(settings: Settings) -> dict[str, Any]:
    """``--rrcc-set`` as agent settings (ValueError naming a bad key or value)."""
    out = {}
    for item in settings.rrcc_set:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--rrcc-set: expected KEY=VALUE, found {item!r}")
        out[key] = config.coerce(key, value, source="--rrcc-set")
    return out


def _warm_up(spec: taskfile.TaskSpec, seed: int, decisions: int = 50) -> None:
    """A few decisions of a throwaway agent on its own environment, so that numba's
    first compile (once per installation) is not timed as training."""
    env = DecisionEnvironment(spec, seed=seed)
    agent = rrcc.Agent(env, seed=seed)
    timestep = env.reset()
    agent.observe_first(timestep)
    for _ in range(decisions):
        action = agent.select_action(timestep)
        timestep = env.step(action)
        agent.observe(action, timestep)
        if timestep.last():
            timestep = env.reset()
            agent.observe_first(timestep)
    greedy_path(agent, env.task_spec, seed=seed, rollouts=1, cap=5)


def train_sb3(algo: str, task: str, seed: int, settings: Settings, label: str) -> dict[str, Any]:
    """SAC or PPO (stable-baselines3 defaults, the task's gamma) on ``rrcc.env.gym``; the run's record."""
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import BaseCallback

    import rrcc.env.gym

    torch.set_num_threads(settings.threads)
    gym_env = rrcc.env.gym.make(task_spec(task, settings), seed=seed)
    spec = gym_env.decision_env.task_spec
    model = {"sac": SAC, "ppo": PPO}[algo](
        "MlpPolicy", gym_env, gamma=spec.agent.gamma, seed=seed, device="cpu", verbose=0
    )
    actor = _PolicyActor(model, gym_env)
    # A deterministic policy from the one initial state of the seed: one rollout is the path.
    clock = _Clock(settings, lambda: greedy_path(actor, spec, seed=seed, rollouts=1, cap=settings.eval_cap), label)
    counts = {"goals": 0, "episodes": 0}

    class Evaluations(BaseCallback):
        def _on_step(self) -> bool:
            counts["goals"] += int(np.sum(self.locals["rewards"] > 0))
            counts["episodes"] += int(np.sum(self.locals["dones"]))
            clock.after(self.num_timesteps)
            return self.num_timesteps < settings.decisions  # PPO would finish its 2048-step rollout

    model.learn(total_timesteps=settings.decisions, callback=Evaluations())
    hyper = {
        "gamma": model.gamma,
        "learning_rate": model.learning_rate,
        "batch_size": model.batch_size,
        "policy_net": str(model.policy.net_arch),
    }
    return _record(clock, settings, rollouts=1, hyperparameters=hyper, **counts)


def _record(clock: _Clock, settings: Settings, **extra) -> dict[str, Any]:
    first = next((d for d, path in clock.curve if path is not None and path <= settings.threshold), None)
    done = clock.curve[-1][0]
    return {
        "decisions": done,
        "first_path_within_threshold": first,
        "final_path": clock.curve[-1][1],
        "curve": [list(point) for point in clock.curve],
        "train_seconds": clock.train_seconds,
        "decisions_per_second": done / clock.train_seconds,
        "eval_seconds": clock.eval_seconds,
        "wall_seconds": time.perf_counter() - clock.start,
        **extra,
    }


# --- the run -------------------------------------------------------------------


def run(settings: Settings) -> list[dict[str, Any]]:
    """Every task x algorithm x seed, one at a time; their records (also to ``settings.json``)."""
    records = []
    for task in settings.tasks:
        spec = task_spec(task, settings)
        name = spec.name if spec.motion.mode == "kinematic" else f"{spec.name}, {spec.motion.mode}"
        for algo in settings.algos:
            for seed in settings.seeds:
                label = f"{name} {algo} seed {seed}"
                print(label, file=sys.stderr, flush=True)
                load_before = os.getloadavg()[0]
                if algo == "rrcc":
                    record = train_rrcc(task, seed, settings, label)
                else:
                    record = train_sb3(algo, task, seed, settings, label)
                # The machine is shared: the 1-minute load average says how much it was.
                record["load_average"] = [load_before, os.getloadavg()[0]]
                run = {"task": name, "task_argument": task, "motion": spec.motion.mode, "algo": algo, "seed": seed}
                records.append({**run, **record})
                if settings.json:
                    _write(settings, records)
    return records


def _write(settings: Settings, records: list[dict[str, Any]]) -> None:
    out = {"settings": dataclasses.asdict(settings), "machine": _machine(), "runs": records}
    path = Path(settings.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n")


def _machine() -> dict[str, Any]:
    from importlib import metadata

    versions = {}
    for package in ("rrcc", "mujoco", "numpy", "numba", "gymnasium", "stable-baselines3", "torch"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    return {"python": platform.python_version(), "cpus": os.cpu_count(), "versions": versions}


def table(records: list[dict[str, Any]], settings: Settings) -> str:
    """The records as a Markdown table."""
    head = (
        f"| task | algorithm | seed | decisions to greedy path <= {settings.threshold} | final greedy path "
        "| training decisions/s | wall s |"
    )
    rows = [head, "|---|---|---|---|---|---|---|"]
    for r in records:
        first = "never" if r["first_path_within_threshold"] is None else f"{r['first_path_within_threshold']:,}"
        final = "none" if r["final_path"] is None else f"{r['final_path']:g}"
        rows.append(
            f"| {r['task']} | {r['algo']} | {r['seed']} | {first} | {final} | "
            f"{r['decisions_per_second']:,.0f} | {r['wall_seconds']:,.0f} |"
        )
    return "\n".join(rows)


def _settings(argv=None) -> Settings:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    defaults = Settings()
    parser.add_argument("--tasks", nargs="+", default=list(defaults.tasks))
    parser.add_argument("--algos", nargs="+", choices=ALGOS, default=list(defaults.algos))
    parser.add_argument("--decisions", type=int, default=defaults.decisions)
    parser.add_argument("--seeds", nargs="+", type=int, default=list(defaults.seeds))
    parser.add_argument("--eval-every", type=int, default=defaults.eval_every)
    parser.add_argument("--eval-cap", type=int, default=defaults.eval_cap)
    parser.add_argument("--rrcc-rollouts", type=int, default=defaults.rrcc_rollouts)
    parser.add_argument("--rrcc-set", nargs="+", default=[], metavar="KEY=VALUE", help="rrcc agent settings")
    parser.add_argument("--threshold", type=int, default=defaults.threshold)
    parser.add_argument("--threads", type=int, default=defaults.threads)
    parser.add_argument("--motion", choices=("kinematic", "dynamic"), default=None, help="override the task's mode")
    parser.add_argument("--json", default=None, help="write the records here")
    args = parser.parse_args(argv)
    for name in ("decisions", "eval_every", "eval_cap", "rrcc_rollouts", "threads"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')}: expected an integer >= 1, found {getattr(args, name)}")
    return Settings(
        **{
            **vars(args),
            "tasks": tuple(args.tasks),
            "algos": tuple(args.algos),
            "seeds": tuple(args.seeds),
            "rrcc_set": tuple(args.rrcc_set),
        }
    )


def main(argv=None) -> None:
    settings = _settings(argv)
    records = run(settings)
    print(
        f"{settings.decisions:,} decisions of training per run; greedy evaluation every "
        f"{settings.eval_every:,} (rrcc: median of {settings.rrcc_rollouts} rollouts; SAC, PPO: deterministic, 1)"
    )
    print(table(records, settings))


if __name__ == "__main__":
    main()
