"""Physics speed of decisions, and what the decision loop costs on top of MuJoCo.

1. For arm8 and rod_maze in each motion mode: decisions with uniformly random
   targets, each from the initial state (the reset is not timed). Per run: mean
   physics steps per decision, decisions/s and physics steps/s inside
   ``env.step``; then the same decisions replayed as bare MuJoCo calls
   (``mj_kinematics`` + ``mj_collision`` per step in kinematic mode, ``mj_step1``
   + ``mj_step2`` per step in dynamic mode, and the calls that put the robot back
   after a collision): the raw rate on the same model and states, and the share of
   the loop's time spent outside MuJoCo (its overhead; 50% means the loop costs as
   much as the physics it runs). The bare calls are made twice: through MuJoCo's
   Python bindings (``raw``, as a Python loop would make them) and from compiled
   code straight into libmujoco (``own``: MuJoCo's own time, nothing else), each
   with its share.
2. How often a uniformly random decision collides on its very first step (so the
   robot does not move at all), with ``collision = "stop"`` and with "backoff"
   0.1: chains of decisions as an agent makes them, a new episode only after the
   goal or ``max_decisions``.

Each figure is the median over ``--repeats`` runs (seeds 0, 1, ...). ``--arms 16,32``
adds the speed table's rows for planar arms of that many links (``rrcc make-arm``)
under arm8's task file; the machine is named in the output.

    python benchmarks/bench_physics.py [--decisions 2000] [--repeats 5] [--arms 16,32] [--json out.json]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import numba
import numpy as np

import rrcc
from rrcc import resources
from rrcc.env import kernels, mjcf, taskfile
from rrcc.env.environment import Decision, DecisionEnvironment

TASKS = ("arm8", "rod_maze")
MODES = ("kinematic", "dynamic")
RULES = (("stop", 0.0), ("backoff", 0.1))


def make_arms(links: list[int], folder: Path) -> dict[str, Path]:
    """Task files for planar arms of the given numbers of links: arm8's task file with
    the arm's model swapped; named ``armN-noself`` with ``self_collision = false`` when
    the arm's straight initial pose already touches itself (make-arm's capsules
    overlap their neighbours' neighbours once a link is shorter than their diameter)."""
    text = (resources.bundled_dir("tasks") / "arm8.toml").read_text()
    tasks = {}
    for n in links:
        (folder / f"arm{n}.xml").write_text(mjcf.make_arm(n))
        path = folder / f"arm{n}.toml"
        path.write_text(text.replace('model = "arm8.xml"', f'model = "arm{n}.xml"'))
        env = rrcc.load(path)
        env.reset()
        if env.physics.contact_free(env.physics.data.qpos.copy()):
            tasks[f"arm{n}"] = path
        else:
            path.write_text(path.read_text().replace("self_collision = true", "self_collision = false"))
            tasks[f"arm{n}-noself"] = path
    return tasks


def machine() -> str:
    """The CPU's model name and the cores this process may use."""
    name = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                name = line.split(":", 1)[1].strip()
                break
    return f"{name}, {len(os.sched_getaffinity(0))} of {os.cpu_count()} cores"


def environment(name: str, seed: int, **motion) -> DecisionEnvironment:
    spec = taskfile.load(name)
    return DecisionEnvironment(dataclasses.replace(spec, motion=dataclasses.replace(spec.motion, **motion)), seed=seed)


def speed_run(name: str, mode: str, decisions: int, seed: int) -> dict[str, float]:
    """One run of ``decisions`` random decisions from the initial state, and their replay."""
    env = environment(name, seed, mode=mode)
    box = env.task_spec.action
    rng = np.random.default_rng(seed)
    clock = time.perf_counter
    loop = raw = own = 0.0
    steps = 0
    mj = kernels.handles(env.physics.model.ptr, env.physics.data.ptr, env.physics.data.ptr.qpos)
    for _ in range(decisions):
        env.reset()
        targets = rng.uniform(box.low, box.high)
        t0 = clock()
        env.step(targets)
        loop += clock() - t0
        decision = env.last_decision
        steps += decision.steps
        env.reset()
        raw += (replay_kinematic if mode == "kinematic" else replay_dynamic)(env, decision)
        env.reset()
        own += replay_compiled(env, mj, decision)
    return {
        "steps_per_decision": steps / decisions,
        "decisions_per_s": decisions / loop,
        "loop_steps_per_s": steps / loop,
        "raw_steps_per_s": steps / raw,
        "outside_mj": 1.0 - raw / loop,
        "own_steps_per_s": steps / own,
        "outside_mj_own": 1.0 - own / loop,
    }


def replay_kinematic(env: DecisionEnvironment, decision: Decision) -> float:
    """Seconds that MuJoCo alone takes for the kinematic decision's states."""
    model, data = env.physics.model.ptr, env.physics.data.ptr
    rows = decision.qpos[1 : decision.steps + 1]
    t0 = time.perf_counter()
    for row in rows:
        data.qpos[:] = row
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
    put_back(model, data, decision)
    return time.perf_counter() - t0


def replay_dynamic(env: DecisionEnvironment, decision: Decision) -> float:
    """Seconds that MuJoCo alone takes for the dynamic decision's physics steps, with
    the same servo reference (the straight line at the joints' speed)."""
    spec = env.task_spec
    model, data = env.physics.model.ptr, env.physics.data.ptr
    start = data.qpos[spec.action_qpos].copy()
    delta = decision.targets - start
    n = max(int(math.ceil(float(np.max(np.abs(delta) / spec.joint_step)) - 1e-9)), 1)
    reference = start + delta * np.minimum(np.arange(1, decision.steps + 1) / n, 1.0)[:, None]
    servos = spec.servos
    t0 = time.perf_counter()
    for row in reference:
        mujoco.mj_step1(model, data)
        data.ctrl[servos] = row
        mujoco.mj_step2(model, data)
    mujoco.mj_step1(model, data)
    put_back(model, data, decision)
    return time.perf_counter() - t0


def replay_compiled(env: DecisionEnvironment, mj: np.ndarray, decision: Decision) -> float:
    """Seconds that MuJoCo's own functions take for the decision, called from compiled
    code (the same calls as ``replay_kinematic`` / ``replay_dynamic``)."""
    spec = env.task_spec
    data = env.physics.data.ptr
    backed = decision.outcome == "collision"
    if spec.motion.mode == "kinematic":
        rows = decision.qpos[1 : decision.steps + 1]
        t0 = time.perf_counter()
        _kinematic_calls(mj, data.qpos, rows, decision.qpos[-1], backed)
        return time.perf_counter() - t0
    start = data.qpos[spec.action_qpos].copy()
    delta = decision.targets - start
    n = max(int(math.ceil(float(np.max(np.abs(delta) / spec.joint_step)) - 1e-9)), 1)
    reference = start + delta * np.minimum(np.arange(1, decision.steps + 1) / n, 1.0)[:, None]
    t0 = time.perf_counter()
    _dynamic_calls(
        mj, data.qpos, data.ctrl, np.asarray(spec.servos, dtype=np.int64), reference, decision.qpos[-1], backed
    )
    return time.perf_counter() - t0


@numba.njit(cache=True)
def _kinematic_calls(mj, qpos, rows, rest, backed):
    for k in range(rows.shape[0]):
        qpos[:] = rows[k]
        kernels.call(mj, kernels.KINEMATICS)
        kernels.call(mj, kernels.COLLISION)
    _put_back_calls(mj, qpos, rest, backed)


@numba.njit(cache=True)
def _dynamic_calls(mj, qpos, ctrl, servos, reference, rest, backed):
    for k in range(reference.shape[0]):
        kernels.call(mj, kernels.STEP1)
        for i in range(servos.size):
            ctrl[servos[i]] = reference[k, i]
        kernels.call(mj, kernels.STEP2)
    kernels.call(mj, kernels.STEP1)
    _put_back_calls(mj, qpos, rest, backed)


@numba.njit(cache=True)
def _put_back_calls(mj, qpos, rest, backed):
    if backed:
        qpos[:] = rest
        kernels.call(mj, kernels.KINEMATICS)
        kernels.call(mj, kernels.COLLISION)
        kernels.call(mj, kernels.FORWARD)


def put_back(model: mujoco.MjModel, data: mujoco.MjData, decision: Decision) -> None:
    """The MuJoCo calls of putting the robot back after a collision."""
    if decision.outcome == "collision":
        data.qpos[:] = decision.qpos[-1]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        mujoco.mj_forward(model, data)


def first_step_run(name: str, mode: str, rule: str, backoff: float, decisions: int, seed: int) -> float:
    """Share of chained random decisions that collide on their first physics step."""
    env = environment(name, seed, mode=mode, collision=rule, backoff=backoff)
    box = env.task_spec.action
    rng = np.random.default_rng(seed)
    env.reset()
    taken = stuck = 0
    while taken < decisions:
        env.step(rng.uniform(box.low, box.high))
        decision = env.last_decision
        if decision is None:  # the step after a LAST step only resets
            continue
        taken += 1
        stuck += decision.outcome == "collision" and decision.steps == 1
    return stuck / decisions


def median_of(runs: list[dict[str, float]]) -> dict[str, float]:
    return {key: statistics.median(run[key] for run in runs) for key in runs[0]}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--decisions", type=int, default=2000, help="decisions per run (default 2000)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per figure, seeds 0.. (default 5)")
    parser.add_argument("--arms", default="", help="also these arm sizes, e.g. 16,32 (links)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args(argv)
    seeds = range(args.repeats)

    speed = {}
    for mode in MODES:  # numba's compile and cache load, outside the figures
        speed_run(TASKS[0], mode, 20, 0)
    print(f"{machine()}; mujoco {mujoco.__version__}")
    print(
        f"decisions from the initial state, uniformly random targets: medians of {args.repeats} runs "
        f"of {args.decisions}"
    )
    print(
        f"{'task':13s} {'mode':10s} {'steps/dec':>9s} {'dec/s':>8s} {'loop st/s':>10s} {'raw st/s':>10s} "
        f"{'outside':>8s} {'own st/s':>10s} {'outside':>8s}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        arms = make_arms([int(n) for n in args.arms.split(",") if n], Path(tmp))
        for name, task in {**{name: name for name in TASKS}, **arms}.items():
            for mode in MODES:
                row = median_of([speed_run(str(task), mode, args.decisions, seed) for seed in seeds])
                speed[f"{name}/{mode}"] = row
                print(
                    f"{name:13s} {mode:10s} {row['steps_per_decision']:9.1f} {row['decisions_per_s']:8.0f} "
                    f"{row['loop_steps_per_s']:10.0f} {row['raw_steps_per_s']:10.0f} {row['outside_mj']:8.0%} "
                    f"{row['own_steps_per_s']:10.0f} {row['outside_mj_own']:8.0%}"
                )

    stuck = {}
    print(
        f"\nchained random decisions that collide on their first step (do not move): medians of "
        f"{args.repeats} runs of {args.decisions}"
    )
    print(f"{'task':9s} {'mode':10s} " + " ".join(f"{rule + (f' {b:g}' if b else ''):>12s}" for rule, b in RULES))
    for name in TASKS:
        for mode in MODES:
            shares = {
                f"{rule} {backoff:g}" if backoff else rule: statistics.median(
                    first_step_run(name, mode, rule, backoff, args.decisions, seed) for seed in seeds
                )
                for rule, backoff in RULES
            }
            stuck[f"{name}/{mode}"] = shares
            print(f"{name:9s} {mode:10s} " + " ".join(f"{share:12.1%}" for share in shares.values()))

    result = {
        "machine": machine(),
        "decisions": args.decisions,
        "repeats": args.repeats,
        "mujoco": mujoco.__version__,
        "rrcc": rrcc.__version__,
        "speed": speed,
        "first_step_collisions": stuck,
    }
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return result


if __name__ == "__main__":
    main()
