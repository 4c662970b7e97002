"""Agent speed, measured from a Python loop as a training loop would call it.

1. arm8 settings (T_s = T_a = 200, p = 0.3, 8-D state grid 10, D = 10, K = 40,
   M = 200): median microseconds per decision of the state features, the
   selection, the update (Q(s, a), TD, eq. 11) and a whole decision
   (``observe`` + ``select_action``, "select+update"), over random states and rewards.
2. The yardstick: select+update against ``reference_decision``, a minimal fused
   kernel written for this benchmark (one call per decision, in-kernel
   counter-based random numbers, no exp per cell, work arrays allocated once), the
   two timed alternately on the same states and rewards, and their ratio.
3. Flat versus Gibbs selection per decision for N = 1..8 at D = 10; flat only
   while D^N is within ``flat_limit``.
4. ``--by-n 2,4,8,16,32``: instead of the above, the agent's whole cost per decision
   (select+update, as in 1) as the robot grows: N state and N action joints at D = 10,
   arm8's other settings, Gibbs and (while D^N is within ``flat_limit``) flat.
5. ``--against PATH``: instead of the above, select+update (as in 1; arm8, or N joints
   with ``--joints N`` as in 4, and ``--selection``) of this checkout's agent against the
   agent of the checkout at PATH, run in one worker process (PYTHONPATH=PATH): the two take
   turns, ``--batch`` decisions each, on the same states and rewards, so that a change in
   the machine's load falls on both alike.

Each figure is the median over ``--repeats`` runs (seeds 0, 1, ...) of the
per-run median; a ratio is the median of the per-run ratios. The machine is named
in the output and the JSON.

    python benchmarks/bench_agent.py [--decisions 3000] [--repeats 5] [--json out.json]
                                     [--reference-only]
    python benchmarks/bench_agent.py --by-n 2,4,6,8,12,16,24,32 [--repeats 3] [--json out.json]
    python benchmarks/bench_agent.py --against ../other-checkout [--joints 8] [--selection gibbs]
                                     [--decisions 3000] [--repeats 5] [--batch 100]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import dm_env
import numba
import numpy as np
from bench_physics import machine  # this folder is the script's first path entry
from numba.cpython.unsafe.numbers import trailing_zeros

from rrcc.agent.actor import Agent
from rrcc.config import AgentConfig
from rrcc.spaces import GridBox

ARM8 = dict(state_features=200, action_features=200, sensitivity=0.3, sweeps=40, width_samples=200, trace_decay=0.0)
LIMIT = 0.75 * math.pi


def joint_box(n: int, cells: int = 10) -> GridBox:
    return GridBox(
        names=tuple(f"joint_{i}" for i in range(n)),
        low=np.full(n, -LIMIT),
        high=np.full(n, LIMIT),
        cells=np.full(n, cells),
    )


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
    agent.weights[:] = rng.normal(size=agent.weights.shape)  # a non-flat Q
    t0 = time.perf_counter()
    agent.act(rng.uniform(-LIMIT, LIMIT, n))
    count = int(min(300, max(3, budget / max(time.perf_counter() - t0, 1e-9))))
    seconds = []
    for x in rng.uniform(-LIMIT, LIMIT, (count, n)):
        t0 = time.perf_counter()
        agent.act(x)
        seconds.append(time.perf_counter() - t0)
    return us(seconds)


def cost_run(n: int, method: str, seed: int, budget: float) -> float:
    """Median µs of select+update (``decision_run``) with N state and action joints,
    over as many random states as fit in about ``budget`` seconds (at least 3). ``method`` "defaults":
    Gibbs with rrcc's defaults for N (p = 2.4 / N; above 8 joints more features, sweeps and traces)."""
    if method == "defaults":
        agent = Agent.from_spaces(joint_box(n), joint_box(n), AgentConfig(), seed)
    else:
        agent = arm_agent(n, seed, selection=method)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    agent.act(rng.uniform(-LIMIT, LIMIT, n))
    count = int(min(2000, max(3, budget / max(time.perf_counter() - t0, 1e-9))))
    states = rng.uniform(-LIMIT, LIMIT, (count + 1, n))
    return decision_run(agent, states, (rng.random(count) < 0.05).astype(float))


def cost_by_n(ns: list[int], repeats: int, budget: float) -> dict:
    """Table 4, printed; returns its figures. Each repeat measures every N in turn, so
    that a change in the machine's load falls on all of them alike."""
    flat_limit = AgentConfig().flat_limit
    cost_run(2, "gibbs", 0, 0.01)  # compile (or load the numba cache) outside the timing
    methods = ("gibbs", "flat", "defaults")
    runs = {(n, method): [] for n in ns for method in methods if method != "flat" or 10**n <= flat_limit}
    for seed in range(repeats):
        for n, method in runs:
            runs[n, method].append(cost_run(n, method, seed, budget))
    rows = []
    for n in ns:
        flat = runs.get((n, "flat"))
        rows.append(
            {
                "n": n,
                "cells": 10**n,
                "gibbs_us": statistics.median(runs[n, "gibbs"]),
                "flat_us": statistics.median(flat) if flat else None,
                "defaults_us": statistics.median(runs[n, "defaults"]),
                "gibbs_runs_us": runs[n, "gibbs"],
                "flat_runs_us": flat,
                "defaults_runs_us": runs[n, "defaults"],
            }
        )
    print(
        f"agent cost per decision (select+update, us; median of {repeats} runs) with N state and N action "
        f"joints at D = 10, arm8's other settings {ARM8}; flat only within flat_limit = {flat_limit:,} cells; "
        "defaults: Gibbs with rrcc's defaults for N (T, K and traces growing above 8 joints)"
    )
    print(f"machine: {machine()}")
    print(f"{'N':>3} {'D^N':>10} {'gibbs':>10} {'flat':>12} {'defaults':>10}")
    for row in rows:
        flat = f"{row['flat_us']:.1f}" if row["flat_us"] is not None else "infeasible"
        print(f"{row['n']:>3} {row['cells']:>10.0e} {row['gibbs_us']:>10.1f} {flat:>12} {row['defaults_us']:>10.1f}")
    return {"machine": machine(), "settings": ARM8, "repeats": repeats, "budget_s": budget, "cost_by_n": rows}


def by_dimension(repeats: int, budget: float) -> list[dict]:
    flat_limit = AgentConfig().flat_limit
    rows = []
    for n in range(1, 9):
        cells = 10**n
        row = {
            "n": n,
            "cells": cells,
            "gibbs_us": statistics.median(selection_time(n, "gibbs", s, budget) for s in range(repeats)),
        }
        feasible = cells <= flat_limit
        row["flat_us"] = (
            statistics.median(selection_time(n, "flat", s, budget) for s in range(repeats)) if feasible else None
        )
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------
# The yardstick: one minimal fused kernel per decision, written for this benchmark
# (not used by rrcc). It does an arm8 decision's work with every shortcut known to
# pay: features by 64-bit masks, M random actions and K Gibbs sweeps with
# in-kernel counter-based random numbers, Boltzmann weights as products of per-feature
# factors (no exp per cell), Q(s, a) and eq. 11 on the compact weights, work arrays
# allocated once. Random coding with complements only.

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


@numba.njit(cache=True)
def _uniform(key: np.uint64, i: np.uint64) -> float:
    """The i-th uniform in [0, 1) of stream ``key``: splitmix64 of a counter."""
    z = key + i * _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z ^= z >> np.uint64(31)
    return np.float64(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@numba.njit(cache=True)
def _and_words(masks, cell, words):
    n_words = masks.shape[2]
    for w in range(n_words):
        words[w] = masks[0, cell[0], w]
    for n in range(1, cell.size):
        for w in range(n_words):
            words[w] &= masks[n, cell[n], w]


@numba.njit(cache=True)
def _sum_bits(v, words):
    total = 0.0
    for w in range(words.size):
        word = words[w]
        while word:
            total += v[64 * w + np.int64(trailing_zeros(word))]
            word &= word - np.uint64(1)
    return total


@numba.njit(cache=True)
def reference_decision(
    x,
    low,
    high,
    w,
    s_masks,
    s_cells,
    a_masks,
    a_sensitive,
    a_lo,
    a_hi,
    a_cells,
    prev_f,
    prev_cell,
    reward,
    discount,
    alpha,
    temperature,
    n_random,
    sweeps,
    key,
    counter,
    fw,
    iw,
    uw,
):
    """One decision: select in state ``x`` (its features replace ``prev_f``, its action
    ``prev_cell``) and update Q at the previous (features, cell). ``fw``, ``iw``, ``uw``
    are float64, int64 and uint64 work arrays. Returns the next counter."""
    counter = np.uint64(counter)  # an int64 would turn uint64 arithmetic into float64
    ndim, n_words = a_cells.size, a_masks.shape[2]
    t_s, t_a = w.shape[0] - 2, w.shape[1] - 2
    size = a_cells.max() + 1
    v, values = fw[: t_a + 1], fw[t_a + 1 : t_a + 1 + n_random]
    base = t_a + 1 + n_random
    up, down = fw[base : base + t_a], fw[base + t_a : base + 2 * t_a]
    base += 2 * t_a
    out, diff, ratio = fw[base : base + size], fw[base + size : base + 2 * size], fw[base + 2 * size : base + 3 * size]
    f_new, cell, best_cell, g = iw[:t_s], iw[t_s : t_s + ndim], iw[t_s + ndim : t_s + 2 * ndim], iw[t_s + 2 * ndim :]
    words, before = uw[:n_words], uw[n_words : 2 * n_words]
    after = uw[3 * n_words :].reshape(ndim + 1, n_words)
    # Features of x.
    s_cell = cell
    for n in range(x.size):
        c = np.int64(np.floor((x[n] - low[n]) / (high[n] - low[n]) * s_cells[n]))
        s_cell[n] = min(max(c, 0), s_cells[n] - 1)
    s_words = uw[: s_masks.shape[2]]
    _and_words(s_masks, s_cell, s_words)
    n_f = 0
    for wd in range(s_words.size):
        word = s_words[wd]
        while word:
            f_new[n_f] = 64 * wd + np.int64(trailing_zeros(word))
            n_f += 1
            word &= word - np.uint64(1)
    # Action weights v.
    for k in range(t_a + 1):
        v[k] = w[t_s, k] - n_f * w[t_s + 1, k]
    ones = w[t_s, t_a + 1] - n_f * w[t_s + 1, t_a + 1]
    for j in range(n_f):
        row = w[f_new[j]]
        for k in range(t_a + 1):
            v[k] += row[k]
        ones += row[t_a + 1]
    for k in range(t_a):
        v[k] -= ones
    # M random actions.
    best, total, total2 = -np.inf, 0.0, 0.0
    for m in range(n_random):
        for n in range(ndim):
            cell[n] = min(np.int64(_uniform(key, counter) * a_cells[n]), a_cells[n] - 1)
            counter += np.uint64(1)
        _and_words(a_masks, cell, words)
        q = v[t_a] + _sum_bits(v, words)
        values[m] = q
        total += q
        if q > best:
            best = q
            best_cell[:] = cell
    mean = total / n_random
    for m in range(n_random):
        total2 += (values[m] - mean) ** 2
    std = np.sqrt(total2 / n_random)
    scale = 0.0 if std <= 1e-12 * abs(mean) else 1.0 / (temperature * std)
    for k in range(t_a):
        up[k] = np.exp(scale * v[k])
        down[k] = 1.0 / up[k]
    # K Gibbs sweeps from the best random action.
    cell[:] = best_cell
    current = best
    for _sweep in range(sweeps):
        after[ndim] = ~np.uint64(0)
        for n in range(ndim - 1, 0, -1):
            for wd in range(n_words):
                after[n, wd] = after[n + 1, wd] & a_masks[n, cell[n], wd]
        before[:] = ~np.uint64(0)
        for n in range(ndim):
            d_n = a_cells[n]
            for d in range(d_n + 1):
                diff[d] = 0.0
                ratio[d] = 1.0
            for wd in range(n_words):
                word = before[wd] & after[n + 1, wd] & a_sensitive[n, wd]
                while word:
                    k = 64 * wd + np.int64(trailing_zeros(word))
                    word &= word - np.uint64(1)
                    diff[a_lo[n, k]] += v[k]
                    diff[a_hi[n, k] + 1] -= v[k]
                    ratio[a_lo[n, k]] *= up[k]
                    ratio[a_hi[n, k] + 1] *= down[k]
            acc, p, top, top_value = 0.0, 1.0, 0, -np.inf
            for d in range(d_n):
                acc += diff[d]
                out[d] = acc
                p *= ratio[d]
                ratio[d] = p
                top = d if acc > top_value else top
                top_value = max(acc, top_value)
            rest = current - out[cell[n]]
            if top_value + rest > best:
                best = top_value + rest
                best_cell[:] = cell
                best_cell[n] = top
            cdf = 0.0
            for d in range(d_n):
                cdf += ratio[d]
                ratio[d] = cdf
            target = _uniform(key, counter) * cdf
            counter += np.uint64(1)
            new = 0
            for d in range(d_n):
                new += ratio[d] <= target
            new = min(new, d_n - 1)
            current = out[new] + rest
            cell[n] = new
            for wd in range(n_words):
                before[wd] &= a_masks[n, new, wd]
    # Q(s, a) at the previous decision and eq. 11 with alpha·td (normalised).
    _and_words(a_masks, prev_cell, words)
    n_g = 0
    for wd in range(n_words):
        word = words[wd]
        while word:
            g[n_g] = 64 * wd + np.int64(trailing_zeros(word))
            n_g += 1
            word &= word - np.uint64(1)
    n_p = prev_f[prev_f.size - 1]
    q_tm1 = 0.0
    for a in range(n_p + 1):
        j = prev_f[a] if a < n_p else t_s
        row = w[j]
        r = row[t_a] - n_g * row[t_a + 1]
        for b in range(n_g):
            r += row[g[b]]
        q_tm1 += r
    row = w[t_s + 1]
    r = row[t_a] - n_g * row[t_a + 1]
    for b in range(n_g):
        r += row[g[b]]
    q_tm1 = (q_tm1 - n_p * r) / (t_s * t_a)
    eta = alpha * (reward + discount * best / (t_s * t_a) - q_tm1)
    for a in range(n_p + 2):
        j = prev_f[a] if a < n_p else t_s + a - n_p
        x_j = 2.0 * eta if a < n_p else (eta * (t_s - n_p) if a == n_p else eta)
        row = w[j]
        for b in range(n_g):
            row[g[b]] += 2.0 * x_j
        row[t_a] += x_j * (t_a - n_g)
        row[t_a + 1] += x_j
    prev_f[:n_f] = f_new[:n_f]
    prev_f[prev_f.size - 1] = n_f
    prev_cell[:] = cell
    return counter


class Reference:
    """``reference_decision`` on the codings and a copy of the weights of an agent."""

    def __init__(self, agent: Agent, seed: int) -> None:
        sc, ac, cfg = agent.state_coding, agent.action_coding, agent.config
        self.agent, self.w = agent, agent.weights.copy()
        # Writeable copies of the state box's bounds: numba dispatches read-only arrays slowly.
        self.low, self.high = agent.state_space.low.copy(), agent.state_space.high.copy()
        n_words, ndim, size = ac.masks.shape[2], ac.cells.size, int(ac.cells.max()) + 1
        t_s, t_a = sc.n_features, ac.n_features
        self.fw = np.zeros(3 * t_a + 1 + cfg.width_samples + 3 * size)
        self.iw = np.zeros(t_s + 2 * ndim + t_a, dtype=np.int64)
        self.uw = np.zeros(max(3 * n_words, sc.masks.shape[2]) + (ndim + 1) * n_words, dtype=np.uint64)
        self.prev_f = np.zeros(t_s + 1, dtype=np.int64)  # the features, then their count
        self.prev_cell = np.zeros(ndim, dtype=np.int64)
        self.key = np.uint64(np.random.default_rng(seed).integers(0, 2**63))
        self.counter = np.uint64(0)

    def decide(self, x: np.ndarray, reward: float) -> None:
        sc, ac, cfg = self.agent.state_coding, self.agent.action_coding, self.agent.config
        self.counter = np.uint64(
            reference_decision(
                x,
                self.low,
                self.high,
                self.w,
                sc.masks,
                sc.cells,
                ac.masks,
                ac.sensitive_masks,
                ac.lo_by_dim,
                ac.hi_by_dim,
                ac.cells,
                self.prev_f,
                self.prev_cell,
                reward,
                cfg.gamma,
                cfg.alpha,
                cfg.temperature,
                cfg.width_samples,
                cfg.sweeps,
                self.key,
                self.counter,
                self.fw,
                self.iw,
                self.uw,
            )
        )


def reference_run(decisions: int, seed: int) -> dict[str, float]:
    """Median µs per decision of the agent's ``observe`` + ``select_action`` and of the
    reference kernel, timed alternately on the same random states and rewards."""
    agent = arm_agent(8, seed)
    reference = Reference(agent, seed)
    rng = np.random.default_rng(seed)
    states = rng.uniform(-LIMIT, LIMIT, (decisions + 1, 8))
    rewards = (rng.random(decisions) < 0.05).astype(float)
    timestep = dm_env.restart({"position": states[0]})
    agent.observe_first(timestep)
    action = agent.select_action(timestep)
    reference.decide(states[0], 0.0)
    clock = time.perf_counter
    agent_s, reference_s = [], []
    for i, (x, r) in enumerate(zip(states[1:], rewards)):
        timestep = dm_env.transition(r, {"position": x})
        for turn in (0, 1) if i % 2 else (1, 0):  # alternate which goes first
            t0 = clock()
            if turn == 0:
                agent.observe(action, timestep)
                action = agent.select_action(timestep)
                agent_s.append(clock() - t0)
            else:
                reference.decide(x, r)
                reference_s.append(clock() - t0)
    a, b = us(agent_s), us(reference_s)
    return {"agent_us": a, "reference_us": b, "ratio": a / b}


class Stepper:
    """select+update of an agent with N joints on a fixed stream of random states and
    rewards, a few decisions at a time (``--against``)."""

    def __init__(self, seed: int, decisions: int, n: int, method: str) -> None:
        self.agent = arm_agent(n, seed, selection=method)
        rng = np.random.default_rng(seed)
        self.states = rng.uniform(-LIMIT, LIMIT, (decisions + 1, n))
        self.rewards = (rng.random(decisions) < 0.05).astype(float)
        timestep = dm_env.restart({"position": self.states[0]})
        self.agent.observe_first(timestep)
        self.action = self.agent.select_action(timestep)
        self.done = 0

    def step(self, count: int) -> list[float]:
        """Seconds of each of the next ``count`` decisions (``observe`` + ``select_action``)."""
        seconds, agent = [], self.agent
        for x, r in zip(self.states[self.done + 1 : self.done + 1 + count], self.rewards[self.done :]):
            timestep = dm_env.transition(r, {"position": x})
            t0 = time.perf_counter()
            agent.observe(self.action, timestep)
            self.action = agent.select_action(timestep)
            seconds.append(time.perf_counter() - t0)
        self.done += len(seconds)
        return seconds


def serve() -> None:
    """The worker of ``--against``: "start SEED DECISIONS N METHOD" makes a Stepper, "step K"
    answers its K seconds as a JSON list, one line each."""
    stepper = None
    for line in sys.stdin:
        command, *values = line.split()
        if command == "start":
            stepper = Stepper(int(values[0]), int(values[1]), int(values[2]), values[3])
            print("[]", flush=True)
        else:
            print(json.dumps(stepper.step(int(values[0]))), flush=True)


def against(other: Path, args) -> dict:
    """Table 5, printed; returns its figures. Both processes run on one core (where the
    system can pin them): two cores of a shared machine can run at different speeds."""
    cores = os.sched_getaffinity(0) if hasattr(os, "sched_setaffinity") else None
    if cores:
        os.sched_setaffinity(0, {min(cores)})  # the worker inherits it
    env = {**os.environ, "PYTHONPATH": str(other.resolve())}
    worker = subprocess.Popen(
        [sys.executable, __file__, "--serve"], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )

    def ask(line: str) -> list[float]:
        worker.stdin.write(line + "\n")
        worker.stdin.flush()
        return json.loads(worker.stdout.readline())

    runs, decisions, batch = [], args.decisions, args.batch
    try:
        for seed in range(args.repeats):
            here, there = Stepper(seed, decisions, args.joints, args.selection), []
            ask(f"start {seed} {decisions} {args.joints} {args.selection}")
            here.step(5), ask("step 5")  # compile (or load the numba cache) outside the timing
            mine = []
            for i in range(0, decisions - 5, batch):
                for side in ("here", "there") if i // batch % 2 else ("there", "here"):  # alternate who goes first
                    if side == "here":
                        mine.extend(here.step(batch))
                    else:
                        there.extend(ask(f"step {batch}"))
            runs.append({"this_us": us(mine), "other_us": us(there), "ratio": us(mine) / us(there)})
    finally:
        worker.stdin.close()
        worker.wait()
        if cores:
            os.sched_setaffinity(0, cores)
    report = {name: statistics.median(r[name] for r in runs) for name in runs[0]}
    print(
        f"select+update ({args.joints} joints, {args.selection}, {decisions} decisions x {args.repeats} runs, "
        f"turns of {batch}): this checkout vs {other}"
    )
    for name in runs[0]:
        print(f"{name:<10}{report[name]:>10.3f}   " + " ".join(f"{r[name]:.3f}" for r in runs))
    settings = {**ARM8, "joints": args.joints, "selection": args.selection}
    return {"machine": machine(), "settings": settings, "against": str(other), "batch": batch, "runs": runs, **report}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--decisions", type=int, default=3000, help="decisions per run (arm8 stages)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per figure; the median is quoted")
    parser.add_argument("--budget", type=float, default=1.0, help="seconds per flat/Gibbs measurement")
    parser.add_argument("--json", metavar="PATH", help="also write the figures to this JSON file")
    parser.add_argument(
        "--reference-only", action="store_true", help="only the comparison with the reference kernel (table 2)"
    )
    parser.add_argument("--by-n", metavar="N,N,...", help="only the cost per decision for these N (table 4)")
    parser.add_argument("--against", metavar="PATH", type=Path, help="only this agent against PATH's, in turns (5)")
    parser.add_argument("--batch", type=int, default=100, help="decisions per turn with --against")
    parser.add_argument("--joints", type=int, default=8, help="N state and N action joints with --against")
    parser.add_argument("--selection", choices=("gibbs", "flat"), default="gibbs", help="selection with --against")
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve:
        return serve()
    if args.against:
        report = against(args.against, args)
        if args.json:
            Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
        return None
    if args.by_n:
        report = cost_by_n([int(n) for n in args.by_n.split(",")], args.repeats, args.budget)
        if args.json:
            Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
        return

    reference_run(3, 0)  # compile (or load the numba cache) outside the timing
    report = {"machine": machine(), "settings": ARM8, "decisions": args.decisions, "repeats": args.repeats}
    pairs = [reference_run(args.decisions, seed) for seed in range(args.repeats)]
    report["reference"] = {
        name: {"median": statistics.median(p[name] for p in pairs), "runs": [p[name] for p in pairs]}
        for name in pairs[0]
    }
    if not args.reference_only:
        report.update(stage_table(args))
    print(
        f"\nselect+update against the reference fused kernel ({args.decisions} decisions "
        f"x {args.repeats} runs, timed alternately)"
    )
    for name, row in report["reference"].items():
        print(f"{name:<14}{row['median']:>10.2f}   " + " ".join(f"{x:.2f}" for x in row["runs"]))
    ratio = report["reference"]["ratio"]["median"]
    print(f"ratio agent / reference: {ratio:.2f} (target at most 1.25)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(report, fh, indent=2)


def stage_table(args) -> dict:
    """Tables 1 and 3, printed; returns their figures."""
    runs = [stage_run(args.decisions, seed) for seed in range(args.repeats)]
    stages = {
        name: {"median_us": statistics.median(r[name] for r in runs), "runs_us": [r[name] for r in runs]}
        for name in runs[0]
    }
    print(f"arm8 settings {ARM8}, {args.decisions} decisions x {args.repeats} runs")
    print(f"{'stage':<14}{'median us':>10}   runs")
    for name, row in stages.items():
        print(f"{name:<14}{row['median_us']:>10.1f}   " + " ".join(f"{x:.1f}" for x in row["runs_us"]))

    rows = by_dimension(args.repeats, args.budget)
    print(
        f"\nselection per decision at D = 10 (us, median of {args.repeats} runs; "
        f"flat infeasible above flat_limit = {AgentConfig().flat_limit:,} cells)"
    )
    print(f"{'N':>2} {'D^N':>12} {'flat':>14} {'gibbs':>10}")
    for row in rows:
        flat = f"{row['flat_us']:.1f}" if row["flat_us"] is not None else "infeasible"
        print(f"{row['n']:>2} {row['cells']:>12,} {flat:>14} {row['gibbs_us']:>10.1f}")
    return {"stages": stages, "selection_by_n": rows}


if __name__ == "__main__":
    main()
