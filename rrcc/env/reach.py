"""Whether a pose in the action box puts the reaching point in the goal box without a
contact that ends a motion: the ``reach`` line of ``rrcc check``.

A search that finds no such pose proves nothing, so ``reach`` says "cannot" only
when geometry proves it, and tries hard before it says "found none":

- ``proof``: the reaching point stays inside a sphere about the first action joint
  on its chain (the distances between the action joints' anchors are fixed by the
  links between them; a slide adds its travel), and, when every action hinge on
  the chain turns about one axis and every slide moves across it, in one plane.
  A goal box outside either is unreachable.
- random poses, uniform in the action box (other joints as at the start): how
  many put the point in the goal, how many of those are contact-free.
- a goal-directed search: damped least squares on the point's Jacobian
  (``mujoco.mj_jac``) toward a random point of the goal box, from many random
  starts (and from the random poses that reached the goal touching something),
  each contact that counts pushed apart along its normal by its own Jacobian
  row; a pose is accepted by the task's own tests (``Physics.in_goal`` and
  ``Physics.collisions``). Rounds of starts double until one succeeds or the
  budget is spent.
"""

from __future__ import annotations

import dataclasses
from collections import Counter

import mujoco
import numpy as np

from rrcc.env.names import geom_label
from rrcc.env.physics import Physics
from rrcc.env.taskfile import TaskSpec

_HINGE, _SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
FIRST_ROUND = 16
"""Starts of the search's first round; each next round doubles."""
ITERATIONS = 80
"""Damped least-squares steps from one start before the next start."""
DAMPING = 0.05
"""lambda of damped least squares (m): steps shrink near singular poses."""
CLEARANCE = 0.002
"""How far (m) beyond touching a contact is pushed apart in one step."""
STEP = 0.25
"""The largest step of one joint in one iteration, as a share of its action range."""


@dataclasses.dataclass(frozen=True)
class Bound:
    """Where the reaching point can be at all: within ``radius`` of ``centre`` and, when
    ``axis`` is not None, at ``axis · p == height``."""

    joint: str  # the first action joint on the point's chain ("" when none moves the point)
    centre: np.ndarray
    radius: float
    axis: np.ndarray | None
    height: float


@dataclasses.dataclass(frozen=True)
class Search:
    """What the reach check tried and found."""

    samples: int
    in_goal: int  # random poses with the point in the goal box
    free: int  # of those, contact-free
    touched: Counter  # contact pairs (labels) of the random poses in the goal
    nearest: float  # the random poses' nearest approach to the goal box (m; 0 when one reached it)
    starts: int  # starts of the goal-directed search (0: not needed)
    pose: np.ndarray | None  # full qpos of a contact-free pose in the goal, if one was found
    found_by: str  # "random" or "search" ("" when none)


def bound(spec: TaskSpec, physics: Physics) -> Bound:
    """The sphere (and plane, when there is one) that holds the reaching point for every pose
    of the action joints, from the initial pose's geometry."""
    model, data = physics.model.ptr, physics.data.ptr
    physics.contact_free(spec.initial_qpos)
    point = physics.point_position()
    action = {int(model.dof_jntid[d]): i for i, d in enumerate(spec.action_dof)}
    chain = _chain_joints(spec, model, set(action))
    if not chain:
        return Bound("", point, 0.0, None, 0.0)
    radius, previous = 0.0, point
    for j in reversed(chain):  # tip to root: each joint keeps its distance to what it carries
        anchor = data.xanchor[j].copy()
        radius += float(np.linalg.norm(previous - anchor))
        if int(model.jnt_type[j]) == _SLIDE:
            i, q = action[j], data.qpos[model.jnt_qposadr[j]]
            radius += max(abs(spec.action.low[i] - q), abs(spec.action.high[i] - q))
        previous = anchor
    axis = _common_axis(model, data, chain)
    height = float(axis @ point) if axis is not None else 0.0
    return Bound(model.joint(chain[0]).name, data.xanchor[chain[0]].copy(), radius, axis, height)


def _chain_joints(spec: TaskSpec, model: mujoco.MjModel, action: set[int]) -> list[int]:
    """The action joints that move the reaching point, root first."""
    body = {"site": model.site_bodyid, "geom": model.geom_bodyid}.get(spec.point_kind)
    b = int(body[spec.point_id]) if body is not None else spec.point_id
    bodies = []
    while b > 0:
        bodies.append(b)
        b = int(model.body_parentid[b])
    joints = []
    for b in reversed(bodies):
        adr, n = int(model.body_jntadr[b]), int(model.body_jntnum[b])
        joints += [j for j in range(adr, adr + n) if j in action]
    return joints


def _common_axis(model: mujoco.MjModel, data: mujoco.MjData, chain: list[int]) -> np.ndarray | None:
    """The axis every hinge of ``chain`` turns about, when every slide moves across it: the
    point's height along it never changes. None when there is no such axis."""
    hinges = [data.xaxis[j] for j in chain if int(model.jnt_type[j]) == _HINGE]
    if not hinges:
        return None
    axis = hinges[0] / np.linalg.norm(hinges[0])
    if any(np.linalg.norm(np.cross(axis, a)) > 1e-9 * np.linalg.norm(a) for a in hinges[1:]):
        return None
    slides = [data.xaxis[j] for j in chain if int(model.jnt_type[j]) == _SLIDE]
    if any(abs(axis @ s) > 1e-9 * np.linalg.norm(s) for s in slides):
        return None
    return axis


def proof(spec: TaskSpec, reach: Bound, point: str) -> str | None:
    """Why no pose can put the point in the goal box, or None when geometry cannot tell."""
    low, high = _goal_box(spec)
    if not reach.joint:
        return f"no action joint moves {point}: it stays at ({_xyz(reach.centre)}), outside the goal box"
    gap = float(np.linalg.norm(np.maximum(low - reach.centre, 0) + np.maximum(reach.centre - high, 0)))
    slack = 1e-9 * max(1.0, reach.radius)
    if gap > reach.radius + slack:
        return (
            f"the goal box is {gap:.3g} m from joint {reach.joint!r} at ({_xyz(reach.centre)}), beyond the "
            f"{reach.radius:.3g} m {point} can be from it (the links from there, and any slide's travel)"
        )
    if reach.axis is not None:
        corners = np.where(reach.axis > 0, 1, 0)
        top = reach.axis @ np.where(corners, high, low)
        bottom = reach.axis @ np.where(corners, low, high)
        if np.isfinite(top) and np.isfinite(bottom) and not bottom - slack <= reach.height <= top + slack:
            return (
                f"every action joint turns about ({_xyz(reach.axis)}) or moves across it, so {point} stays in "
                f"the plane at {reach.height:.3g} m along it, which misses the goal box"
            )
    return None


def _goal_box(spec: TaskSpec) -> tuple[np.ndarray, np.ndarray]:
    """The goal box in 3-D: a 2-D box leaves z free."""
    low = np.append(spec.goal_low, -np.inf)[:3]
    high = np.append(spec.goal_high, np.inf)[:3]
    return low, high


def _xyz(p) -> str:
    return ", ".join(f"{v:.3f}" for v in p)


# --- looking for a pose --------------------------------------------------------


def search(spec: TaskSpec, physics: Physics, rng: np.random.Generator, *, samples: int, starts: int) -> Search:
    """Random poses first (``samples`` of them), then, if none of them is contact-free in the
    goal, the goal-directed search from up to ``starts`` starts."""
    qpos = spec.initial_qpos.copy()
    in_goal = free = 0
    touched: Counter = Counter()
    reached, nearest, pose = [], np.inf, None
    for _ in range(samples):
        qpos[spec.action_qpos] = rng.uniform(spec.action.low, spec.action.high)
        contact_free = physics.contact_free(qpos)
        if physics.in_goal():
            in_goal += 1
            nearest = 0.0
            if contact_free:
                free += 1
                pose = qpos.copy() if pose is None else pose
            else:
                reached.append(qpos[spec.action_qpos].copy())
                touched.update(_pairs(spec, physics))
        else:
            nearest = min(nearest, _gap(spec, physics.point_position()))
    if pose is not None:
        return Search(samples, in_goal, free, touched, nearest, 0, pose, "random")
    tried, size = 0, FIRST_ROUND
    while tried < starts and pose is None:
        for _ in range(min(size, starts - tried)):
            tried += 1
            start = reached.pop() if reached else rng.uniform(spec.action.low, spec.action.high)
            pose = _descend(spec, physics, start, rng)
            if pose is not None:
                break
        size *= 2
    return Search(samples, in_goal, free, touched, nearest, tried, pose, "search" if pose is not None else "")


def _pairs(spec: TaskSpec, physics: Physics) -> set[str]:
    robot = set(spec.robot_geoms.tolist())
    labels = set()
    for a, b in physics.collisions().tolist():
        a, b = (b, a) if b in robot and a not in robot else (a, b)
        labels.add(f"{geom_label(spec.model, a)} - {geom_label(spec.model, b)}")
    return labels


def _gap(spec: TaskSpec, point: np.ndarray) -> float:
    low, high = _goal_box(spec)
    return float(np.linalg.norm(np.maximum(low - point, 0) + np.maximum(point - high, 0)))


def _descend(spec: TaskSpec, physics: Physics, start: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
    """Damped least squares from ``start`` (action joints) toward a random point of the goal box,
    pushing counted contacts apart; the full qpos of the first contact-free pose in the goal."""
    model, data = physics.model.ptr, physics.data.ptr
    n = spec.goal_low.size
    target = spec.goal_low + rng.uniform(0.2, 0.8, n) * (spec.goal_high - spec.goal_low)
    low, high = spec.action.low, spec.action.high
    most = STEP * (high - low)
    qpos = spec.initial_qpos.copy()
    q = np.array(start, dtype=np.float64)
    jac = np.zeros((3, model.nv))
    for _ in range(ITERATIONS):
        qpos[spec.action_qpos] = q
        free = physics.contact_free(qpos)
        if free and physics.in_goal():
            return qpos.copy()
        mujoco.mj_comPos(model, data)
        point = physics.point_position()
        _point_jacobian(spec, model, data, point, jac)
        rows = [jac[:n, spec.action_dof]]
        wanted = [target - point[:n]]
        if not free:
            contact_rows, depths = _contact_rows(spec, model, data)
            rows.append(contact_rows)
            wanted.append(depths)
        a, b = np.vstack(rows), np.concatenate(wanted)
        step = a.T @ np.linalg.solve(a @ a.T + DAMPING**2 * np.eye(len(b)), b)
        scale = np.max(np.abs(step) / most)
        q = np.clip(q + (step / scale if scale > 1 else step), low, high)
    return None


def _point_jacobian(spec: TaskSpec, model, data, point: np.ndarray, jac: np.ndarray) -> None:
    """The positional Jacobian (3 x nv) of the reaching point, into ``jac``."""
    if spec.point_kind == "site":
        mujoco.mj_jacSite(model, data, jac, None, spec.point_id)
    elif spec.point_kind == "body":
        mujoco.mj_jacBody(model, data, jac, None, spec.point_id)
    else:
        mujoco.mj_jac(model, data, jac, None, point, int(model.geom_bodyid[spec.point_id]))


def _contact_rows(spec: TaskSpec, model, data) -> tuple[np.ndarray, np.ndarray]:
    """For each contact that counts: the row of how fast the action joints part its two geoms
    along its normal, and how far they must part (its depth and ``CLEARANCE``)."""
    rows, depths = [], []
    jac1, jac2 = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for c in data.contact[: data.ncon]:
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        if not spec.collision_pairs[g1, g2]:
            continue
        normal = c.frame[:3]  # from geom 1 to geom 2
        mujoco.mj_jac(model, data, jac1, None, c.pos, int(model.geom_bodyid[g1]))
        mujoco.mj_jac(model, data, jac2, None, c.pos, int(model.geom_bodyid[g2]))
        rows.append(normal @ (jac2 - jac1)[:, spec.action_dof])
        depths.append(max(-float(c.dist), 0.0) + CLEARANCE)
    return np.array(rows).reshape(-1, len(spec.action_dof)), np.array(depths)
