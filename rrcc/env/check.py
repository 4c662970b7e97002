"""What can be known about a task before training it: ``rrcc check TASK``.

Each check returns ``Finding``s (``ok``, ``warn`` or ``error``), one line for each
kind of finding (the geoms, bodies or joints listed in it):

- ``start``: the initial state is contact-free (else: the contact pair and its
  depth) and its reaching point outside the goal box. Cheap: ``refuse_bad_start``
  runs it whenever a task is loaded for use (``rrcc.load``, ``rrcc train``).
- ``contacts``: which robot geoms can touch which obstacles at all, by MuJoCo's own
  filter (same body, explicit pairs, exclusions, parent-child, contype/conaffinity):
  a robot body no geom of which can touch anything passes through every obstacle,
  an obstacle that nothing can touch is not one; a visual-only geom beside a
  colliding one on its body is a visual copy, only counted.
- ``servos``: whether the action joints' position servos are stable at the
  model's timestep (``rrcc.env.servos``).
- ``dynamics`` (dynamic mode): equality constraints that hold what the action
  joints move, joints that move while the robot rests at its start; what the
  task file's ``[motion]`` switched off, held or compensated (``rrcc.env.constraints``).
- ``reach``: whether a contact-free pose puts the reaching point in the goal
  (``rrcc.env.reach``): an error only when geometry proves there is none.
- ``decisions``: random decisions from the start, what they ended in, and why
  those that hit the step cap did.

Geoms are named as ``rrcc.env.names`` names them: by name, or ``body/geom#k``.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from typing import Literal

import mujoco
import numpy as np

from rrcc.env import constraints, reach, servos
from rrcc.env.names import body_label, equality_label, geom_label, listing
from rrcc.env.physics import Physics
from rrcc.env.task import Reach as ReachTask
from rrcc.env.taskfile import HOLD_PREFIX, TaskFileError, TaskSpec

Level = Literal["ok", "warn", "error"]
_SCALAR = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
TIMEOUT_SHARE = 0.1
"""The share of random decisions hitting the step cap from which check warns."""


@dataclasses.dataclass(frozen=True)
class Finding:
    level: Level
    topic: str
    message: str

    def line(self) -> str:
        return f"{self.level.upper():5s} {self.topic:9s} {self.message}"


# --- names --------------------------------------------------------------------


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
    """Robot geoms that can touch nothing, obstacles nothing can touch: one line per kind. A geom
    that cannot touch next to one of its body that can is a visual copy, counted, not a warning."""
    model, touch = spec.model, touch_matrix(spec)
    found, copies = [], 0
    for kind, geoms in (("robot geom", spec.robot_geoms), ("obstacle", spec.obstacle_geoms)):
        inert = [int(g) for g in geoms if not touch[g].any()]
        live_bodies = {int(model.geom_bodyid[g]) for g in geoms if touch[g].any()}
        alone = [g for g in inert if int(model.geom_bodyid[g]) not in live_bodies]
        copies += len(inert) - len(alone)
        if alone:
            found.append(Finding("warn", "contacts", _inert(model, kind, alone)))
    obstacles = list(spec.obstacle_geoms)
    pairs = int(touch[np.ix_(spec.robot_geoms, obstacles)].sum()) if obstacles else 0
    if not found:
        visual = (
            f" ({copies} visual-only geom{'s' * (copies > 1)} beside colliding ones on their bodies)" if copies else ""
        )
        found.append(
            Finding(
                "ok",
                "contacts",
                f"{len(spec.robot_geoms)} robot geoms, {len(obstacles)} obstacle{'s' * (len(obstacles) != 1)}, "
                f"{pairs} robot-obstacle pairs can touch; every robot body "
                f"can touch something and every obstacle can be touched{visual}",
            )
        )
    return found


def _inert(model: mujoco.MjModel, kind: str, geoms: list[int]) -> str:
    """One line for geoms of ``kind`` that can touch nothing, with no geom of their body that can."""
    labels = [geom_label(model, g) for g in geoms]
    filters = sorted({(int(model.geom_contype[g]), int(model.geom_conaffinity[g])) for g in geoms})
    how = "contype/conaffinity " + ", ".join(f"{t}/{a}" for t, a in filters)
    if kind == "robot geom":
        bodies = list(dict.fromkeys(body_label(model, int(model.geom_bodyid[g])) for g in geoms))
        if len(bodies) == 1:
            return (
                f"robot body {bodies[0]} has no geom that can touch anything ({listing(labels)}: {how}): "
                "it passes through every obstacle"
            )
        return (
            f"{len(bodies)} robot bodies have no geom that can touch anything ({len(geoms)} geoms, {how}): "
            f"they pass through every obstacle: {listing(bodies)}"
        )
    many = len(geoms) > 1
    return (
        f"{len(geoms)} obstacle{'s' * many} can be touched by no robot geom ({how}, exclusions, "
        f"parent-child): {listing(labels)}"
    )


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


# --- reach ----------------------------------------------------------------------


def reach_findings(
    spec: TaskSpec,
    samples: int,
    rng: np.random.Generator,
    physics: Physics | None = None,
    *,
    starts: int | None = None,
) -> list[Finding]:
    """Whether a contact-free pose puts the reaching point in the goal (``rrcc.env.reach``): an error
    only when geometry proves it cannot, a warning when the search found none, else ok. The
    search tries up to ``starts`` starts (default: a quarter of ``samples``, at least one round)."""
    physics = physics or Physics.for_task(spec)
    point = _point(spec)
    why = reach.proof(spec, reach.bound(spec, physics), point)
    if why is not None:
        return [Finding("error", "reach", f"the goal box {_box(spec)} cannot be reached: {why}")]
    starts = max(reach.FIRST_ROUND, samples // 4) if starts is None else starts
    found = reach.search(spec, physics, rng, samples=samples, starts=starts)
    head = f"{found.in_goal} of {samples} random poses in the action box put {point} in the goal box"
    if found.found_by == "random":
        return [Finding("ok", "reach", f"{head}, {found.free} of those contact-free")]
    if found.in_goal:
        touched = ", ".join(f"{pair} ({n})" for pair, n in found.touched.most_common(3))
        head += f", none of them contact-free (touching {touched})"
    else:
        head += f" (the nearest came to {found.nearest:.3g} m)"
    how = f"a goal-directed search (damped least squares on the Jacobian of {point}, pushing contacts apart)"
    if found.pose is not None:
        pose = ", ".join(f"{n} {v:.3g}" for n, v in zip(spec.action.names, found.pose[spec.action_qpos]))
        return [
            Finding("ok", "reach", f"{head}; {how} found a contact-free pose in it from start {found.starts}: {pose}")
        ]
    return [
        Finding(
            "warn",
            "reach",
            f"{head}; {how} found none from {found.starts} starts either. Not proof that none exists "
            "(a narrow passage can hide one)",
        )
    ]


def dynamics_findings(spec: TaskSpec) -> list[Finding]:
    """In dynamic mode: equality constraints that hold a body the action joints move, and joints
    that move at rest, held by nothing; what the task file switches off or holds. Kinematic
    motions set qpos directly: neither matters to them, and nothing is said."""
    if spec.motion.mode != "dynamic":
        return []
    model = spec.model
    action = _action_joints(model, spec)
    moved = constraints.moved_by(model, action)
    found = []
    for eq in range(model.neq):
        what = _holds_robot(model, eq, moved, action)
        label = equality_label(model, eq)
        if what and model.eq_active0[eq] and not label.startswith(HOLD_PREFIX):
            found.append(
                Finding(
                    "warn",
                    "dynamics",
                    f"{label} ({what}) holds what the action joints move: in dynamic mode the servos pull "
                    f"against it and motions stall at the step cap; to switch it off: [motion] "
                    f'disable_equality = ["{label}"]',
                )
            )
    found += _drift_findings(spec)
    edits = []
    if spec.disabled_equality:
        edits.append(f"switched off by [motion] disable_equality: {', '.join(spec.disabled_equality)}")
    if spec.held_joints:
        edits.append(f"held by [motion] hold: {', '.join(spec.held_joints)}")
    if spec.gravcomp:
        edits.append("gravity compensated on the bodies the action joints move ([motion] gravcomp)")
    if not found:
        calm = "no equality constraint holds what the action joints move, nothing moves at rest"
        found.append(Finding("ok", "dynamics", "; ".join([calm, *edits])))
    elif edits:
        found.append(Finding("ok", "dynamics", "; ".join(edits)))
    return found


def _action_joints(model: mujoco.MjModel, spec: TaskSpec) -> list[int]:
    return sorted({int(model.dof_jntid[d]) for d in spec.action_dof})


def _holds_robot(model: mujoco.MjModel, eq: int, moved: np.ndarray, action: list[int]) -> str:
    """What equality constraint ``eq`` does, in words, when it resists the action joints (``moved``:
    which of them move each body); else "". A weld or connect resists them when its two bodies are
    not moved by the same action joints; a joint coupling or a fixed tendon when it includes one;
    a spatial tendon when it passes a moving body. What couples the hand's own joints moves with
    the arm and resists nothing."""
    kind = int(model.eq_type[eq])
    one, two = int(model.eq_obj1id[eq]), int(model.eq_obj2id[eq])
    if kind in (int(mujoco.mjtEq.mjEQ_CONNECT), int(mujoco.mjtEq.mjEQ_WELD)):
        if int(model.eq_objtype[eq]) == int(mujoco.mjtObj.mjOBJ_SITE):
            one, two = int(model.site_bodyid[one]), int(model.site_bodyid[two])
        if (moved[one] == moved[two]).all():
            return ""
        verb = "weld" if kind == int(mujoco.mjtEq.mjEQ_WELD) else "connect"
        return f"{verb} of {_body(model, one)} to {_body(model, two)}"
    if kind == int(mujoco.mjtEq.mjEQ_JOINT):
        joints = [j for j in (one, two) if j >= 0]
        if not set(joints) & set(action):
            return ""
        names = " to ".join(repr(model.joint(j).name) for j in joints)
        return f"joint coupling of {names}" if len(joints) == 2 else f"joint {names} held at a value"
    tendons = [t for t in (one, two) if t >= 0]
    if kind == int(mujoco.mjtEq.mjEQ_TENDON) and not any(_tendon_resists(model, t, moved, action) for t in tendons):
        return ""
    return f"a {mujoco.mjtEq(kind).name[5:].lower()} constraint"


def _tendon_resists(model: mujoco.MjModel, tendon: int, moved: np.ndarray, action: list[int]) -> bool:
    """Whether tendon ``tendon``'s length changes with an action joint: a fixed tendon's joints
    include one, or a spatial tendon passes a body one moves."""
    wraps = range(model.tendon_adr[tendon], model.tendon_adr[tendon] + model.tendon_num[tendon])
    for w in wraps:
        kind, obj = int(model.wrap_type[w]), int(model.wrap_objid[w])
        if kind == int(mujoco.mjtWrap.mjWRAP_JOINT) and obj in action:
            return True
        if kind == int(mujoco.mjtWrap.mjWRAP_SITE) and moved[model.site_bodyid[obj]].any():
            return True
        wrapped = kind in (int(mujoco.mjtWrap.mjWRAP_SPHERE), int(mujoco.mjtWrap.mjWRAP_CYLINDER))
        if wrapped and moved[model.geom_bodyid[obj]].any():
            return True
    return False


def _body(model: mujoco.MjModel, body: int) -> str:
    """``body 'NAME'``, ``mocap body 'NAME'`` or ``the world``."""
    if body == 0:
        return "the world"
    return f"{'mocap body' if model.body_mocapid[body] >= 0 else 'body'} {body_label(model, body)!r}"


def _drift_findings(spec: TaskSpec) -> list[Finding]:
    """The joints that move more than the motion's tolerance while the robot rests at its start
    with the servos holding it, over one decision's step cap (at most 2,000 steps)."""
    physics = Physics.for_task(spec)
    ReachTask(spec, random=0).initialize_episode(physics)
    model, data = physics.model.ptr, physics.data.ptr
    start = data.qpos.copy()
    point = physics.point_position()
    steps = min(spec.motion.max_steps, 2000)
    for _ in range(steps):
        mujoco.mj_step(model, data)
    seconds = steps * model.opt.timestep
    if physics.divergence(data.qpos[None]) is not None or not np.isfinite(data.qpos).all():
        return [Finding("warn", "dynamics", f"at rest at the start the simulation diverges within {seconds:g} s")]
    action = _action_joints(model, spec)
    servoed = {*action, *(int(model.actuator_trnid[a, 0]) for a in spec.other_servos)}
    moving = constraints.moved_by(model, action).any(axis=1)
    robots = set(model.body_rootid[moving].tolist())  # the trees the robot is part of
    sagging, moved = [], []
    for j in range(model.njnt):
        kind, adr = int(model.jnt_type[j]), int(model.jnt_qposadr[j])
        if kind not in _SCALAR or int(model.body_rootid[model.jnt_bodyid[j]]) not in robots:
            continue
        shift = abs(float(data.qpos[adr] - start[adr]))
        if shift > spec.motion.tolerance:
            unit = "rad" if kind == int(mujoco.mjtJoint.mjJNT_HINGE) else "m"
            (sagging if j in servoed else moved).append(f"{model.joint(j).name} {shift:.2g} {unit}")
    drift = float(np.linalg.norm(physics.point_position() - point))
    rest = f"at rest at the start for {seconds:g} s ({_point(spec)} drifts {drift:.3g} m)"
    found = []
    if moved:
        found.append(
            Finding(
                "warn",
                "dynamics",
                f"{rest}, {len(moved)} joint{'s' * (len(moved) > 1)} that no actuator holds "
                f"move{'s' * (len(moved) == 1)} more than [motion] "
                f"tolerance {spec.motion.tolerance:g}: {listing(moved)}: gravity, springs or a constraint move "
                "them, so motions are not the ones planned; keep them still with [motion] hold = [JOINT, ...] "
                "or gravcomp = true",
            )
        )
    if sagging:
        found.append(
            Finding(
                "warn",
                "dynamics",
                f"{rest}, the servos let {listing(sagging)} sag beyond [motion] tolerance "
                f"{spec.motion.tolerance:g}: motions that never come within it end at the step cap; "
                "[motion] gravcomp = true cancels the weight they hold",
            )
        )
    return found


def decision_findings(env, decisions: int, rng: np.random.Generator) -> list[Finding]:
    """``decisions`` uniformly random action cells from the start of ``env`` (a DecisionEnvironment)."""
    spec = env.task_spec
    outcomes: Counter[str] = Counter()
    hits: Counter[str] = Counter()
    steps = []
    timeouts = _Timeouts()
    env.reset()
    for _ in range(decisions):
        env.step(spec.action.centre_of(rng.integers(0, spec.action.cells)))
        decision = env.last_decision
        if decision is None:  # the step after a LAST step resets
            env.step(spec.action.centre_of(rng.integers(0, spec.action.cells)))
            decision = env.last_decision
        outcomes[decision.outcome] += 1
        steps.append(decision.steps)
        if decision.outcome == "timeout":
            timeouts.add(spec, decision, env.physics)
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
    if timeouts.count and timeouts.count >= TIMEOUT_SHARE * decisions:
        found.append(timeouts.finding(spec, decisions))
    return found


def _uncounted_contacts(spec: TaskSpec, physics: Physics) -> set[str]:
    """The robot's contacts that do not end a motion (with geoms that are not obstacles), now."""
    data, robot = physics.data.ptr, set(spec.robot_geoms.tolist())
    pairs = {(int(c.geom[0]), int(c.geom[1])) for c in data.contact[: data.ncon]}
    return set(
        contact_labels(
            spec.model,
            np.array([p for p in pairs if (p[0] in robot or p[1] in robot) and not spec.collision_pairs[p]]),
            spec.robot_geoms,
        )
    )


@dataclasses.dataclass
class _Timeouts:
    """Where the random decisions that hit the step cap were when it came."""

    count: int = 0
    long: int = 0  # their straight line is longer than the cap at the motion's speed
    resting: int = 0  # stalled at rest (under settle_velocity) short of their targets
    gap: float = 0.0  # the farthest a resting one stayed from a target (rad or m)
    pressed: Counter = dataclasses.field(default_factory=Counter)  # contacts that do not count, at the end

    def add(self, spec: TaskSpec, decision, physics: Physics) -> None:
        self.count += 1
        planned = np.abs(decision.targets - decision.qpos[0, spec.action_qpos]) / spec.joint_step
        if np.max(planned) > spec.motion.max_steps:
            self.long += 1
            return
        if np.max(np.abs(physics.data.qvel[spec.action_dof])) < spec.motion.settle_velocity:
            self.resting += 1
            self.gap = max(self.gap, float(np.max(np.abs(decision.final_qpos[spec.action_qpos] - decision.targets))))
        self.pressed.update(_uncounted_contacts(spec, physics))

    def finding(self, spec: TaskSpec, decisions: int) -> Finding:
        """A warning: how many were longer than the cap, how many stalled short of their targets,
        at rest or still moving, and pressed against what."""
        why = []
        if self.long:
            why.append(f"{self.long} of them longer than that at [motion] speed (raise max_steps or speed)")
        stalled = self.count - self.long
        if stalled:
            rest = (
                f"{self.resting} at rest, up to {self.gap:.2g} rad or m from a target: sag under gravity "
                "([motion] gravcomp = true) "
                "or a push against something"
                if self.resting
                else ""
            )
            moving = f"{stalled - self.resting} still moving" if stalled > self.resting else ""
            why.append(
                f"{stalled} stalled short of their targets, never within [motion] tolerance "
                f"{spec.motion.tolerance:g} ({'; '.join(part for part in (rest, moving) if part)})"
            )
        if self.pressed:
            why.append(
                "they ended touching geoms that are not obstacles, which hold a motion up without ending it: "
                + ", ".join(f"{pair} ({n})" for pair, n in self.pressed.most_common(3))
                + " (name those in [obstacles] to make such contacts collisions)"
            )
        return Finding(
            "warn",
            "decisions",
            f"{self.count} of {decisions} decisions ({100 * self.count / decisions:.0f}%) hit the step cap "
            f"([motion] max_steps {spec.motion.max_steps:,}): {'; '.join(why)}",
        )


def run(spec: TaskSpec, env, *, samples: int = 2000, decisions: int = 200, seed: int = 0) -> list[Finding]:
    """Every check of a task; ``env`` is a DecisionEnvironment of ``spec``."""
    rng = np.random.default_rng(seed)
    physics = Physics.for_task(spec)
    found = start_findings(spec, physics) + contact_findings(spec) + servo_findings(spec) + dynamics_findings(spec)
    found += reach_findings(spec, samples, rng, physics)
    if not any(f.level == "error" for f in found):
        found += decision_findings(env, decisions, rng)
    return found


def report(spec: TaskSpec, found: list[Finding]) -> str:
    """The findings as lines a person reads, and a last line with the verdict."""
    errors = sum(f.level == "error" for f in found)
    warns = sum(f.level == "warn" for f in found)
    verdict = "cannot work" if errors else ("usable, read the warnings" if warns else "ready to train")
    title = f"{spec.description} ({spec.path})" if spec.description else str(spec.path)
    head = (
        f"{title}: {spec.state.ndim}-D state, {spec.action.ndim}-D action "
        f"({', '.join(spec.action.names)}), {spec.motion.mode} motion"
    )
    tally = f"{errors} error{'s' * (errors != 1)}, {warns} warning{'s' * (warns != 1)}"
    return "\n".join([head, *(f.line() for f in found), f"{tally}: {verdict}"])
