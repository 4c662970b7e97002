"""What can be known about a task before training it: ``rrcc check TASK``.

Each check returns ``Finding``s (``ok``, ``warn`` or ``error``), one line each:

- ``start``: the initial state is contact-free (else: the contact pair and its
  depth) and its reaching point outside the goal box. Cheap: ``refuse_bad_start``
  runs it whenever a task is loaded for use (``rrcc.load``, ``rrcc train``).
- ``contacts``: which robot geoms can touch which obstacles at all, by MuJoCo's own
  filter (same body, explicit pairs, exclusions, parent-child, contype/conaffinity):
  a robot geom that can touch nothing passes through every obstacle, an obstacle
  that nothing can touch is not one.
- ``servos``: whether the action joints' position servos are stable at the
  model's timestep (``rrcc.env.servos``).
- ``reach``: random poses in the action box: how many put the reaching point in
  the goal, how many of those are contact-free.
- ``decisions``: random decisions from the start, and what they ended in.

Geoms are named by name, or ``body/geom#k`` (the body's k-th geom) when unnamed.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from typing import Literal

import mujoco
import numpy as np

from rrcc.env import servos
from rrcc.env.physics import Physics
from rrcc.env.taskfile import TaskFileError, TaskSpec

Level = Literal["ok", "warn", "error"]


@dataclasses.dataclass(frozen=True)
class Finding:
    level: Level
    topic: str
    message: str

    def line(self) -> str:
        return f"{self.level.upper():5s} {self.topic:9s} {self.message}"


# --- names --------------------------------------------------------------------


def geom_label(model: mujoco.MjModel, geom: int) -> str:
    """A geom's name, or ``body/geom#k`` (k counted from 0 within its body) for an unnamed one."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(geom))
    if name:
        return name
    body = int(model.geom_bodyid[geom])
    body_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body#{body}"
    return f"{body_name}/geom#{int(geom) - int(model.body_geomadr[body])}"


def contact_labels(model: mujoco.MjModel, pairs: np.ndarray, robot=()) -> list[str]:
    """``a - b`` for each geom id pair, by ``geom_label``; a geom of ``robot`` first."""
    robot = {int(g) for g in robot}
    labels = []
    for a, b in np.asarray(pairs).reshape(-1, 2).tolist():
        a, b = (b, a) if b in robot and a not in robot else (a, b)
        labels.append(f"{geom_label(model, a)} - {geom_label(model, b)}")
    return labels


def _point(spec: TaskSpec) -> str:
    return f"{spec.point_kind} {spec.point_name!r}"


def _box(spec: TaskSpec) -> str:
    return f"[{_xyz(spec.goal_low)}]..[{_xyz(spec.goal_high)}]"


def _xyz(p) -> str:
    return ", ".join(f"{v:.3f}" for v in p)


# --- the start: cheap, run at every load ----------------------------------------


def start_findings(spec: TaskSpec, physics: Physics | None = None) -> list[Finding]:
    """Errors for an initial state in collision (each pair with its depth) or in the goal; else one ok."""
    physics = physics or Physics.for_task(spec)
    model, data = physics.model.ptr, physics.data.ptr
    physics.contact_free(spec.initial_qpos)
    found = []
    hits = physics.collisions()
    # With jitter, episodes start at contact-free draws around the initial state (the run
    # refuses a jitter that finds none), so a centre in collision is only worth a warning.
    level = "warning" if spec.jitter > 0 else "error"
    for a, b in {(int(a), int(b)) for a, b in hits}:
        depth = max(-float(c.dist) for c in data.contact[: data.ncon] if {int(c.geom[0]), int(c.geom[1])} == {a, b})
        found.append(
            Finding(
                level,
                "start",
                f"[initial]: the initial state is in collision: "
                f"{geom_label(model, a)} touches {geom_label(model, b)}, "
                f"{100 * depth:.2g} cm deep",
            )
        )
    point = physics.point_position()
    if physics.in_goal():
        found.append(
            Finding(
                "error",
                "start",
                f"[initial]: the reaching point {_point(spec)} starts at "
                f"({_xyz(point)}), inside the goal box {_box(spec)}",
            )
        )
    if not [f for f in found if f.level == "error"] and not hits.size:
        found.append(
            Finding(
                "ok",
                "start",
                f"contact-free; {_point(spec)} at ({_xyz(point)}), "
                f"{_distance_to_goal(spec, point):.3g} m from the goal box",
            )
        )
    return found


def refuse_bad_start(spec: TaskSpec) -> None:
    """Raise ``TaskFileError`` (naming the file) if the initial state is in collision or in the goal."""
    errors = [f for f in start_findings(spec) if f.level == "error"]
    if errors:
        raise TaskFileError(f"{spec.path}: " + "; ".join(f.message for f in errors))


def _distance_to_goal(spec: TaskSpec, point: np.ndarray) -> float:
    n = spec.goal_low.size
    gap = np.maximum(spec.goal_low - point[:n], 0.0) + np.maximum(point[:n] - spec.goal_high, 0.0)
    return float(np.linalg.norm(gap))


# --- what can touch what ------------------------------------------------------


def can_touch(model: mujoco.MjModel, g1: int, g2: int) -> bool:
    """Whether MuJoCo can ever generate a contact between geoms g1 and g2 (mj_collision's
    filter: same weld body, explicit ``<pair>``, ``<exclude>``, parent-child, contype/conaffinity)."""
    if model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT):
        return False
    pair = {int(g1), int(g2)}
    for a, b in zip(model.pair_geom1, model.pair_geom2):
        if {int(a), int(b)} == pair:
            return True
    b1, b2 = int(model.geom_bodyid[g1]), int(model.geom_bodyid[g2])
    w1, w2 = int(model.body_weldid[b1]), int(model.body_weldid[b2])
    if w1 == w2:
        return False
    signature = (min(b1, b2) << 16) + max(b1, b2)
    if signature in set(model.exclude_signature.tolist()):
        return False
    parent_filter = not model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
    if (
        parent_filter
        and w1
        and w2
        and (w1 == model.body_weldid[model.body_parentid[w2]] or w2 == model.body_weldid[model.body_parentid[w1]])
    ):
        return False
    t1, a1, t2, a2 = (
        int(v)
        for v in (
            model.geom_contype[g1],
            model.geom_conaffinity[g1],
            model.geom_contype[g2],
            model.geom_conaffinity[g2],
        )
    )
    return bool(t1 & a2 or t2 & a1)


def touch_matrix(spec: TaskSpec) -> np.ndarray:
    """ngeom x ngeom bool: pairs that can touch and whose contact ends a motion."""
    model, n = spec.model, spec.model.ngeom
    touch = np.zeros((n, n), dtype=bool)
    for a in spec.robot_geoms:
        for b in np.flatnonzero(spec.collision_pairs[a]):
            touch[a, b] = can_touch(model, int(a), int(b))
    return touch | touch.T


def contact_findings(spec: TaskSpec) -> list[Finding]:
    model, touch = spec.model, touch_matrix(spec)
    found = []
    obstacles = list(spec.obstacle_geoms)
    for g in spec.robot_geoms:
        if not touch[g].any():
            found.append(
                Finding(
                    "warn",
                    "contacts",
                    f"robot geom {geom_label(model, g)} can touch nothing "
                    f"(contype {model.geom_contype[g]}, conaffinity "
                    f"{model.geom_conaffinity[g]}): it passes through "
                    "every obstacle",
                )
            )
    for g in obstacles:
        if not touch[g].any():
            found.append(
                Finding(
                    "warn",
                    "contacts",
                    f"obstacle {geom_label(model, g)} can be touched by no "
                    f"robot geom (contype {model.geom_contype[g]}, conaffinity "
                    f"{model.geom_conaffinity[g]}, exclusions, parent-child)",
                )
            )
    pairs = int(touch[np.ix_(spec.robot_geoms, obstacles)].sum()) if obstacles else 0
    if not found:
        found.append(
            Finding(
                "ok",
                "contacts",
                f"{len(spec.robot_geoms)} robot geoms, {len(obstacles)} obstacles, "
                f"{pairs} robot-obstacle pairs can touch; every robot geom "
                "can touch something and every obstacle can be touched",
            )
        )
    return found


# --- servos -------------------------------------------------------------------


def servo_findings(spec: TaskSpec) -> list[Finding]:
    """The action joints' servos at the initial pose: their gains and whether one step is stable."""
    model = spec.model
    kp, kv = servos.gains_of(model, spec.servos)
    gains = servos.assess(model, spec.initial_qpos, spec.action_dof, kp, kv)
    h = model.opt.timestep
    worst = int(np.argmax(gains.omega))
    added = f", {len(spec.added_servos)} added by rrcc" if spec.added_servos else ""
    what = (
        f"kp {_range(kp)}, kv {_range(kv)}{added}; fastest {spec.action.names[worst]!r} at "
        f"{gains.omega[worst]:.3g} rad/s (omega*timestep {gains.omega[worst] * h:.2g})"
    )
    if gains.stable:
        return [
            Finding(
                "ok", "servos", f"stable at timestep {h:g} s (one step shrinks errors to {gains.radius:.3g}): {what}"
            )
        ]
    level: Level = "error" if spec.motion.mode == "dynamic" else "warn"
    unused = "" if level == "error" else " (unused in kinematic motion)"
    return [
        Finding(
            level,
            "servos",
            f"unstable servo at timestep {h:g} s{unused}: one step grows errors by "
            f"{gains.radius:.3g}: {what}; lower kp/kv or the timestep",
        )
    ]


def _range(values: np.ndarray) -> str:
    lo, hi = float(np.min(values)), float(np.max(values))
    return f"{lo:.3g}" if np.isclose(lo, hi) else f"{lo:.3g}..{hi:.3g}"


# --- sampling -----------------------------------------------------------------


def reach_findings(
    spec: TaskSpec, samples: int, rng: np.random.Generator, physics: Physics | None = None
) -> list[Finding]:
    """Random poses uniform in the action box (other joints as at the start)."""
    physics = physics or Physics.for_task(spec)
    in_goal = free = 0
    nearest, nearest_point = np.inf, None
    qpos = spec.initial_qpos.copy()
    for _ in range(samples):
        qpos[spec.action_qpos] = rng.uniform(spec.action.low, spec.action.high)
        contact_free = physics.contact_free(qpos)
        if physics.in_goal():
            in_goal += 1
            free += contact_free
        else:
            point = physics.point_position()
            gap = _distance_to_goal(spec, point)
            if gap < nearest:
                nearest, nearest_point = gap, point
    head = f"{in_goal} of {samples} random poses in the action box put {_point(spec)} in the goal box"
    if in_goal == 0:
        return [
            Finding(
                "error",
                "reach",
                f"{head}: the goal looks unreachable; the nearest came to "
                f"{nearest:.3g} m, at ({_xyz(nearest_point)}), goal {_box(spec)}",
            )
        ]
    if free == 0:
        return [
            Finding(
                "error", "reach", f"{head}, none of them contact-free: every pose that reaches it touches an obstacle"
            )
        ]
    return [Finding("ok", "reach", f"{head}, {free} of those contact-free")]


def decision_findings(env, decisions: int, rng: np.random.Generator) -> list[Finding]:
    """``decisions`` uniformly random action cells from the start of ``env`` (a DecisionEnvironment)."""
    spec = env.task_spec
    outcomes: Counter[str] = Counter()
    hits: Counter[str] = Counter()
    steps = []
    env.reset()
    for _ in range(decisions):
        env.step(spec.action.centre_of(rng.integers(0, spec.action.cells)))
        decision = env.last_decision
        if decision is None:  # the step after a LAST step resets
            env.step(spec.action.centre_of(rng.integers(0, spec.action.cells)))
            decision = env.last_decision
        outcomes[decision.outcome] += 1
        steps.append(decision.steps)
        hits.update(contact_labels(spec.model, decision.contacts[:1], spec.robot_geoms))
    counts = ", ".join(f"{k} {outcomes[k]}" for k in ("goal", "collision", "arrived", "timeout") if outcomes[k])
    most = f"; hit most: {', '.join(f'{k} ({v})' for k, v in hits.most_common(2))}" if hits else ""
    head = f"{decisions} random decisions ({spec.motion.mode}, median {int(np.median(steps))} steps): {counts}{most}"
    found = [
        Finding(
            "ok" if outcomes["goal"] else "warn",
            "decisions",
            head
            if outcomes["goal"]
            else f"{head}. NONE REACHED THE GOAL: learning starts from no "
            "reward at all; make the goal larger or easier to reach",
        )
    ]
    if outcomes["timeout"] > decisions // 2:
        found.append(
            Finding(
                "warn",
                "decisions",
                f"{outcomes['timeout']} of {decisions} decisions hit the step "
                f"cap ([motion] max_steps {spec.motion.max_steps})",
            )
        )
    return found


def run(spec: TaskSpec, env, *, samples: int = 2000, decisions: int = 200, seed: int = 0) -> list[Finding]:
    """Every check of a task; ``env`` is a DecisionEnvironment of ``spec``."""
    rng = np.random.default_rng(seed)
    physics = Physics.for_task(spec)
    found = start_findings(spec, physics) + contact_findings(spec) + servo_findings(spec)
    found += reach_findings(spec, samples, rng, physics)
    if not any(f.level == "error" for f in found):
        found += decision_findings(env, decisions, rng)
    return found


def report(spec: TaskSpec, found: list[Finding]) -> str:
    """The findings as lines a person reads, and a last line with the verdict."""
    errors = sum(f.level == "error" for f in found)
    warns = sum(f.level == "warn" for f in found)
    verdict = "cannot work" if errors else ("usable, read the warnings" if warns else "ready to train")
    head = (
        f"{spec.path}: {spec.state.ndim}-D state, {spec.action.ndim}-D action "
        f"({', '.join(spec.action.names)}), {spec.motion.mode} motion"
    )
    tally = f"{errors} error{'s' * (errors != 1)}, {warns} warning{'s' * (warns != 1)}"
    return "\n".join([head, *(f.line() for f in found), f"{tally}: {verdict}"])
