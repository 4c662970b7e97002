"""Physics speed of decisions, and what the decision loop costs on top of MuJoCo.

1. For arm8 and rod_maze in each motion mode: decisions with uniformly random
   targets, each from the initial state. Per run: mean physics steps per
   decision, decisions/s and physics steps/s of ``env.step`` (the time of the
   resets taken off); then the same decisions replayed as bare MuJoCo calls on the
   task's own model (``mj_kinematics`` + ``mj_collision`` per step in kinematic
   mode, ``mj_step1`` + ``mj_step2`` per step in dynamic mode, and the calls that
   put the robot back after a collision): the raw rate on the same model and
   states, and the share of the loop's time spent outside MuJoCo (its overhead; 50%
   means the loop costs as much as the physics it runs). The bare calls are made
   twice: through MuJoCo's Python bindings (``raw``, as a Python loop would make
   them) and from compiled code straight into libmujoco (``own``: MuJoCo's own
   time, nothing else), each with its share. A share below 0 means the loop did
   less than the bare calls: a kinematic motion that scans its states on the task's
   scan model (``rrcc.env.scan``, the ``scan`` column) computes only what the task
   counts.
2. How often a uniformly random decision collides on its very first step (so the
   robot does not move at all), with ``collision = "stop"`` and with "backoff"
   0.1: chains of decisions as an agent makes them, a new episode only after the
   goal or ``max_decisions``.

``--real`` adds kinematic rows for the real arms of ``benchmarks/tasks/`` whose
package is installed (the Franka kitchen of gymnasium-robotics, dm_control's
manipulator; each task file says how its package is installed), with and without
their scan model (``unscanned``), with each one's steps/s against arm8's, measured
in the same repeat.
``--arms 16,32`` adds rows for planar arms of that many links (``rrcc make-arm``)
under arm8's task file. The runs are interleaved (each repeat runs every row once,
seeds 0, 1, ...) and each figure is the median over ``--repeats``; ``--clock cpu``
times by the process's CPU time instead of the wall clock (for a busy machine).

    python benchmarks/bench_physics.py [--decisions 2000] [--repeats 5] [--arms 16,32] [--real]
                                       [--clock wall|cpu] [--json out.json]
"""

from __future__ import annotations

import argparse
import contextlib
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
HERE = Path(__file__).resolve().parent
REAL = {"kitchen": HERE / "tasks" / "kitchen.toml", "manipulator": HERE / "tasks" / "manipulator.toml"}
"""The real arms' task files: a Franka in gymnasium-robotics' kitchen, dm_control's manipulator."""
CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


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


def environment(name: str, seed: int, *, scan: bool = True, **motion) -> DecisionEnvironment:
    spec = taskfile.load(name)
    return DecisionEnvironment(spec.with_motion(**motion), seed=seed, scan=scan)


def real_arms() -> tuple[dict[str, Path], dict[str, str]]:
    """The real arms whose task files load here, and why the others do not."""
    found, missing = {}, {}
    for name, path in REAL.items():
        try:
            taskfile.load(path)
        except taskfile.TaskFileError as err:
            missing[name] = str(err).splitlines()[0]
        else:
            found[name] = path
    return found, missing


def _seconds(clock, work) -> float:
    start = clock()
    work()
    return clock() - start


def speed_run(name: str, mode: str, decisions: int, seed: int, clock=time.perf_counter, scan=True) -> dict[str, float]:
    """One run of ``decisions`` random decisions from the initial state, and their replay;
    each timed as a whole, less the same number of resets. ``scan=False``: kinematic
    motions without their scan model."""
    env = environment(name, seed, mode=mode, scan=scan)
    box = env.task_spec.action
    targets = np.random.default_rng(seed).uniform(box.low, box.high, (decisions, box.ndim))
    mj = kernels.handles(env.physics.model.ptr, env.physics.data.ptr, env.physics.data.ptr.qpos)
    taken: list[Decision] = []

    def loop():
        for row in targets:
            env.reset()
            env.step(row)
            taken.append(env.last_decision)

    resets = _seconds(clock, lambda: [env.reset() for _ in targets])
    looped = _seconds(clock, loop) - resets
    env.reset()
    servo = [servo_reference(env, decision) for decision in taken]
    raw = _seconds(clock, lambda: [replay(env, d, r) for d, r in zip(taken, servo)]) - resets
    own = _seconds(clock, lambda: [replay_compiled(env, mj, d, r) for d, r in zip(taken, servo)]) - resets
    steps = sum(decision.steps for decision in taken)
    return {
        "steps_per_decision": steps / decisions,
        "decisions_per_s": decisions / looped,
        "loop_steps_per_s": steps / looped,
        "raw_steps_per_s": steps / raw,
        "outside_mj": 1.0 - raw / looped,
        "own_steps_per_s": steps / own,
        "outside_mj_own": 1.0 - own / looped,
        "scans": float(env.scans),
    }


def servo_reference(env: DecisionEnvironment, decision: Decision) -> np.ndarray:
    """The servos' reference at each physics step of a dynamic decision from the initial
    state (the straight line at the joints' speed); None in kinematic mode."""
    spec = env.task_spec
    if spec.motion.mode == "kinematic":
        return None
    start = env.physics.data.qpos[spec.action_qpos].copy()
    delta = decision.targets - start
    n = max(int(math.ceil(float(np.max(np.abs(delta) / spec.joint_step)) - 1e-9)), 1)
    return start + delta * np.minimum(np.arange(1, decision.steps + 1) / n, 1.0)[:, None]


def replay(env: DecisionEnvironment, decision: Decision, reference: np.ndarray | None) -> None:
    """A new episode, then the decision's MuJoCo calls through the bindings: kinematics and
    contacts of each state (kinematic), or the physics steps with the servos' reference."""
    env.reset()
    model, data = env.physics.model.ptr, env.physics.data.ptr
    if reference is None:
        for row in decision.qpos[1 : decision.steps + 1]:
            data.qpos[:] = row
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
    else:
        servos = env.task_spec.servos
        for row in reference:
            mujoco.mj_step1(model, data)
            data.ctrl[servos] = row
            mujoco.mj_step2(model, data)
        mujoco.mj_step1(model, data)
    put_back(model, data, decision)


def replay_compiled(env: DecisionEnvironment, mj: np.ndarray, decision: Decision, reference: np.ndarray | None) -> None:
    """A new episode, then the calls of ``replay`` from compiled code."""
    env.reset()
    data = env.physics.data.ptr
    backed = decision.outcome == "collision"
    if reference is None:
        _kinematic_calls(mj, data.qpos, decision.qpos[1 : decision.steps + 1], decision.qpos[-1], backed)
    else:
        servos = np.asarray(env.task_spec.servos, dtype=np.int64)
        _dynamic_calls(mj, data.qpos, data.ctrl, servos, reference, decision.qpos[-1], backed)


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


def speed_table(rows: dict[str, tuple[str, str, bool]], decisions: int, repeats: int, clock) -> dict[str, dict]:
    """Each row's (task, mode, scan) medians over ``repeats`` interleaved runs (a repeat runs
    every row once), and for the real arms (rows named in REAL) their steps/s over arm8's
    in the same repeat."""
    runs: dict[str, list[dict[str, float]]] = {key: [] for key in rows}
    for seed in range(repeats):
        for key, (task, mode, scan) in rows.items():
            runs[key].append(speed_run(task, mode, decisions, seed, clock, scan))
    table = {key: median_of(found) for key, found in runs.items()}
    base = runs.get("arm8/kinematic")
    for key in rows:
        if base is not None and key.split("/")[0].split(" ")[0] in REAL:
            ratios = [run["loop_steps_per_s"] / ref["loop_steps_per_s"] for run, ref in zip(runs[key], base)]
            table[key]["vs_arm8"] = statistics.median(ratios)
            table[key]["vs_arm8_runs"] = ratios
    return table


def print_speed(table: dict[str, dict], decisions: int, repeats: int) -> None:
    print(f"decisions from the initial state, uniformly random targets: medians of {repeats} runs of {decisions}")
    print(
        f"{'task':21s} {'mode':10s} {'steps/dec':>9s} {'dec/s':>8s} {'loop st/s':>10s} {'raw st/s':>10s} "
        f"{'outside':>8s} {'own st/s':>10s} {'outside':>8s} {'scan':>5s} {'vs arm8':>8s}"
    )
    for key, row in table.items():
        name, mode = key.split("/")
        ratio = f"{row['vs_arm8']:8.2f}" if "vs_arm8" in row else f"{'':8s}"
        print(
            f"{name:21s} {mode:10s} {row['steps_per_decision']:9.1f} {row['decisions_per_s']:8.0f} "
            f"{row['loop_steps_per_s']:10.0f} {row['raw_steps_per_s']:10.0f} {row['outside_mj']:8.0%} "
            f"{row['own_steps_per_s']:10.0f} {row['outside_mj_own']:8.0%} {'yes' if row['scans'] else 'no':>5s} {ratio}"
        )


def first_step_table(decisions: int, repeats: int) -> dict[str, dict[str, float]]:
    print(f"\nchained random decisions that collide on their first step (do not move): medians of {repeats} runs")
    print(f"{'task':9s} {'mode':10s} " + " ".join(f"{rule + (f' {b:g}' if b else ''):>12s}" for rule, b in RULES))
    stuck = {}
    for name in TASKS:
        for mode in MODES:
            shares = {
                f"{rule} {backoff:g}" if backoff else rule: statistics.median(
                    first_step_run(name, mode, rule, backoff, decisions, seed) for seed in range(repeats)
                )
                for rule, backoff in RULES
            }
            stuck[f"{name}/{mode}"] = shares
            print(f"{name:9s} {mode:10s} " + " ".join(f"{share:12.1%}" for share in shares.values()))
    return stuck


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--decisions", type=int, default=2000, help="decisions per run (default 2000)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per figure, seeds 0.. (default 5)")
    parser.add_argument(
        "--tasks", default=",".join(TASKS), help="bundled tasks of the speed table (default arm8,rod_maze)"
    )
    parser.add_argument("--arms", default="", help="also these arm sizes, e.g. 16,32 (links)")
    parser.add_argument("--real", action="store_true", help="also the real arms of benchmarks/tasks (kinematic)")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="wall", help="wall clock or CPU time")
    parser.add_argument("--speed-only", action="store_true", help="no first-step collision table")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args(argv)
    for mode in MODES:  # numba's compile and cache load, outside the figures
        speed_run(TASKS[0], mode, 20, 0)
    print(f"{machine()}; mujoco {mujoco.__version__}; clock: {args.clock}")
    real, missing = real_arms() if args.real else ({}, {})
    for name, why in missing.items():
        print(f"{name}: not measured: {why}")
    with tempfile.TemporaryDirectory() as tmp:
        arms = make_arms([int(n) for n in args.arms.split(",") if n], Path(tmp))
        tasks = {**{t: t for t in args.tasks.split(",")}, **arms}
        rows = {f"{n}/{m}": (str(t), m, True) for n, t in tasks.items() for m in MODES}
        for name, path in real.items():  # with their scan model, and without it
            rows |= {f"{name}/kinematic": (str(path), "kinematic", True)}
            rows |= {f"{name} unscanned/kinematic": (str(path), "kinematic", False)}
        speed = speed_table(rows, args.decisions, args.repeats, CLOCKS[args.clock])
    print_speed(speed, args.decisions, args.repeats)
    stuck = {} if args.speed_only else first_step_table(args.decisions, args.repeats)
    result = {
        "machine": machine(),
        "clock": args.clock,
        "decisions": args.decisions,
        "repeats": args.repeats,
        "mujoco": mujoco.__version__,
        "rrcc": rrcc.__version__,
        "speed": speed,
        "not_measured": missing,
        "first_step_collisions": stuck,
    }
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return result


if __name__ == "__main__":
    main()
