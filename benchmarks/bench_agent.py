"""Agent speed, measured from a Python loop as a training loop would call it.

1. arm8 settings (T_s = T_a = 200, p = 0.3, 8-D state grid 10, D = 10, K = 40,
   M = 200): median microseconds per decision of the state features, the
   selection, the update (Q(s, a), TD, eq. 11) and a whole decision
   (``observe`` + ``select_action``, "select+update"), over random states and rewards.
2. Flat versus Gibbs selection per decision for N = 1..8 at D = 10; flat only
   while D^N is within ``flat_limit``.

Each figure is the median over ``--repeats`` runs (seeds 0, 1, ...) of the
per-run median.

    python benchmarks/bench_agent.py [--decisions 3000] [--repeats 5] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

import dm_env
import numpy as np

from rrcc.agent import Agent
from rrcc.config import AgentConfig
from rrcc.spaces import GridBox

ARM8 = dict(state_features=200, action_features=200, sensitivity=0.3, sweeps=40, width_samples=200)
LIMIT = 0.75 * math.pi


def joint_box(n: int, cells: int = 10) -> GridBox:
    return GridBox(names=tuple(f"joint_{i}" for i in range(n)), low=np.full(n, -LIMIT),
                   high=np.full(n, LIMIT), cells=np.full(n, cells))


def arm_agent(n: int, seed: int, **settings) -> Agent:
    return Agent.from_spaces(joint_box(n), joint_box(n), AgentConfig(**{**ARM8, **settings}), seed)


def us(seconds: list[float]) -> float:
    return 1e6 * statistics.median(seconds)


def stage_run(decisions: int, seed: int) -> dict[str, float]:
    """Median µs per decision of each stage, from one agent on random states and rewards."""
    agent = arm_agent(8, seed)
    rng = np.random.default_rng(seed)
    states = rng.uniform(-LIMIT, LIMIT, (decisions + 1, 8))
    rewards = (rng.random(decisions) < 0.05).astype(float)
    clock = time.perf_counter
    stages = {"features": [], "selection": [], "update": []}
    previous = agent.features(states[0]), agent.select(agent.features(states[0]))
    for x, r in zip(states[1:], rewards):
        t0 = clock()
        f = agent.features(x)
        t1 = clock()
        chosen = agent.select(f)
        t2 = clock()
        agent.learn(previous[0], previous[1].cell, r, agent.config.gamma, chosen.best_q)
        t3 = clock()
        for name, seconds in zip(stages, (t1 - t0, t2 - t1, t3 - t2)):
            stages[name].append(seconds)
        previous = f, chosen
    result = {name: us(seconds) for name, seconds in stages.items()}
    result["select+update"] = decision_run(agent, states, rewards)
    return result


def decision_run(agent: Agent, states: np.ndarray, rewards: np.ndarray) -> float:
    """Median µs of ``observe`` + ``select_action``, the agent's share of a training step."""
    timestep = dm_env.restart({"position": states[0]})
    agent.observe_first(timestep)
    action = agent.select_action(timestep)
    seconds = []
    for x, r in zip(states[1:], rewards):
        timestep = dm_env.transition(r, {"position": x})
        t0 = time.perf_counter()
        agent.observe(action, timestep)
        action = agent.select_action(timestep)
        seconds.append(time.perf_counter() - t0)
    return us(seconds)


def selection_time(n: int, method: str, seed: int, budget: float) -> float:
    """Median µs of one ``act`` (features + selection) in N dimensions, over as many
    random states as fit in about ``budget`` seconds (at least 3)."""
    agent = arm_agent(n, seed, selection=method)
    rng = np.random.default_rng(seed)
    agent.weights[:] = rng.normal(size=agent.weights.shape)   # a non-flat Q
    t0 = time.perf_counter()
    agent.act(rng.uniform(-LIMIT, LIMIT, n))
    count = int(min(300, max(3, budget / max(time.perf_counter() - t0, 1e-9))))
    seconds = []
    for x in rng.uniform(-LIMIT, LIMIT, (count, n)):
        t0 = time.perf_counter()
        agent.act(x)
        seconds.append(time.perf_counter() - t0)
    return us(seconds)


def by_dimension(repeats: int, budget: float) -> list[dict]:
    flat_limit = AgentConfig().flat_limit
    rows = []
    for n in range(1, 9):
        cells = 10**n
        row = {"n": n, "cells": cells,
               "gibbs_us": statistics.median(selection_time(n, "gibbs", s, budget) for s in range(repeats))}
        feasible = cells <= flat_limit
        row["flat_us"] = (statistics.median(selection_time(n, "flat", s, budget) for s in range(repeats))
                          if feasible else None)
        rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--decisions", type=int, default=3000, help="decisions per run (arm8 stages)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per figure; the median is quoted")
    parser.add_argument("--budget", type=float, default=1.0, help="seconds per flat/Gibbs measurement")
    parser.add_argument("--json", metavar="PATH", help="also write the figures to this JSON file")
    args = parser.parse_args()

    arm_agent(8, 0).act(np.zeros(8))   # compile (or load the numba cache) outside the timing
    runs = [stage_run(args.decisions, seed) for seed in range(args.repeats)]
    stages = {name: {"median_us": statistics.median(r[name] for r in runs),
                     "runs_us": [r[name] for r in runs]} for name in runs[0]}
    print(f"arm8 settings {ARM8}, {args.decisions} decisions x {args.repeats} runs")
    print(f"{'stage':<14}{'median us':>10}   runs")
    for name, row in stages.items():
        print(f"{name:<14}{row['median_us']:>10.1f}   " + " ".join(f"{x:.1f}" for x in row["runs_us"]))

    rows = by_dimension(args.repeats, args.budget)
    print(f"\nselection per decision at D = 10 (us, median of {args.repeats} runs; "
          f"flat infeasible above flat_limit = {AgentConfig().flat_limit:,} cells)")
    print(f"{'N':>2} {'D^N':>12} {'flat':>14} {'gibbs':>10}")
    for row in rows:
        flat = f"{row['flat_us']:.1f}" if row["flat_us"] is not None else "infeasible"
        print(f"{row['n']:>2} {row['cells']:>12,} {flat:>14} {row['gibbs_us']:>10.1f}")

    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"settings": ARM8, "decisions": args.decisions, "repeats": args.repeats,
                       "stages": stages, "selection_by_n": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
