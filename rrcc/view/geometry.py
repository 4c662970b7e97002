"""The model's own geometry, posed: what the path pictures and the recordings draw.

Nothing here is task knowledge: every shape comes from the MuJoCo model (geom
types, sizes, meshes) posed by ``mj_kinematics``, and the fixed scene is sorted
into its parts from the TaskSpec, never from geom names:

- ``obstacles``: the task's obstacle geoms (``spec.obstacle_geoms``); those of
  them that bound the arena are the ``walls`` (see :func:`is_wall`);
- the goal markers: other fixed geoms lying inside the goal box
  (``spec.goal_low``, ``spec.goal_high``), left out of the scene, since the goal
  box itself is drawn;
- ``fixed``: every other geom that is neither a robot geom (``spec.robot_geoms``)
  nor the reaching point (``spec.point_kind``, ``spec.point_id``), e.g. an arm's base.

A robot geom is drawn as the segment along its long axis (capsules and
cylinders: their axis; boxes, ellipsoids and meshes: the longest side of their
bounding box), which is how the paper draws links and the rod.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from rrcc.env.names import geom_label
from rrcc.env.taskfile import TaskSpec
from rrcc.spaces import as_slice

_GEOM = mujoco.mjtGeom
_AXIAL = (int(_GEOM.mjGEOM_CAPSULE), int(_GEOM.mjGEOM_CYLINDER))
PARTS = ("walls", "obstacles", "fixed")
VIEWS = {"top": (0, 1), "front": (0, 2), "side": (1, 2)}
"""View name -> the world axes it shows (x, y, z = 0, 1, 2): top looks down z, front along +y
(from -y), side along -x (from +x)."""
REACH_POSES = 200
"""Random poses that sample where the robot can be (:func:`reach`)."""


@dataclasses.dataclass(frozen=True)
class Poses:
    """Geom poses and the reaching point for n qpos rows and g geoms, world frame, metres."""

    xpos: np.ndarray
    """Geom positions (n, g, 3)."""
    xmat: np.ndarray
    """Geom rotation matrices (n, g, 3, 3)."""
    body_quat: np.ndarray
    """The orientation of each geom's body (n, g, 4), MuJoCo's order w, x, y, z."""
    point: np.ndarray
    """The reaching point (n, 3); zeros when there is none."""


class Kinematics:
    """Geom poses and the reaching point for qpos rows, by ``mj_kinematics`` on a private MjData."""

    def __init__(self, model: mujoco.MjModel, geoms: np.ndarray, *, point_kind: str = "site", point_id: int = -1):
        self.model = model
        self.data = mujoco.MjData(model)
        self.geoms = np.asarray(geoms, dtype=np.int64)
        self.geom_quat = model.geom_quat[self.geoms].copy()
        """Each geom's orientation in its body (g, 4), w, x, y, z."""
        self._geom_index = as_slice(self.geoms)
        self._body_index = as_slice(model.geom_bodyid[self.geoms])
        self._point = {"site": "site_xpos", "geom": "geom_xpos", "body": "xpos"}[point_kind]
        self._point_id = point_id

    @classmethod
    def of_robot(cls, spec: TaskSpec) -> Kinematics:
        return cls(spec.model, spec.robot_geoms, point_kind=spec.point_kind, point_id=spec.point_id)

    def __call__(self, qpos: np.ndarray) -> Poses:
        """The poses at each of the qpos rows (n, nq)."""
        qpos = np.atleast_2d(np.asarray(qpos, dtype=np.float64))
        n, g = len(qpos), len(self.geoms)
        xpos, xmat, body_quat, point = np.empty((n, g, 3)), np.empty((n, g, 9)), np.empty((n, g, 4)), np.zeros((n, 3))
        model, data, geoms, bodies = self.model, self.data, self._geom_index, self._body_index
        source = getattr(data, self._point) if self._point_id >= 0 else None
        for i in range(n):
            data.qpos[:] = qpos[i]
            mujoco.mj_kinematics(model, data)
            xpos[i] = data.geom_xpos[geoms]
            xmat[i] = data.geom_xmat[geoms]
            body_quat[i] = data.xquat[bodies]
            if source is not None:
                point[i] = source[self._point_id]
        return Poses(xpos, xmat.reshape(n, g, 3, 3), body_quat, point)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a * b of quaternions (..., 4) in w, x, y, z order."""
    a, b = np.broadcast_arrays(a, b)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def geom_axes(model: mujoco.MjModel, geoms: np.ndarray) -> np.ndarray:
    """Half the long axis of each geom in its own frame (g, 3), metres: a geom is drawn as the
    segment ``xpos ± xmat @ axis``. Capsules and cylinders: their half-length along z; other
    types: the longest half-side of the geom's bounding box (zero for a sphere)."""
    axes = np.zeros((len(geoms), 3))
    for i, g in enumerate(np.asarray(geoms, dtype=np.int64)):
        if int(model.geom_type[g]) in _AXIAL:
            axes[i, 2] = model.geom_size[g, 1]
        else:
            half = model.geom_aabb[g, 3:]
            k = int(np.argmax(half))
            axes[i, k] = half[k]
    return axes


def segments(xpos: np.ndarray, xmat: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Endpoints of each geom's segment: (..., g, 2, 3) from poses (..., g, 3), (..., g, 3, 3)."""
    half = np.einsum("...ij,...j->...i", xmat, axes)
    return np.stack([xpos - half, xpos + half], axis=-2)


def outline(model: mujoco.MjModel, data: mujoco.MjData, geom: int, axes: tuple[int, int] = (0, 1)) -> np.ndarray | None:
    """The geom's outline seen along the world axis that ``axes`` leave out (k, 2), metres: the
    convex hull, counter-clockwise, of its surface points (:func:`surface_points`) posed by
    ``data`` and projected on the world axes ``axes`` (``VIEWS``: top (0, 1), front (0, 2),
    side (1, 2)). None for planes, height fields and SDFs, which have no outline."""
    local = surface_points(model, geom)
    if local is None:
        return None
    world = data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T
    return convex_hull(world[:, list(axes)])


def surface_points(model: mujoco.MjModel, geom: int) -> np.ndarray | None:
    """Points on the geom's surface in its own frame (k, 3) whose hull is its shape (meshes: the
    vertices; boxes: the corners; round shapes: 48 x 9 samples); None for planes, height fields
    and SDFs."""
    kind = int(model.geom_type[geom])
    size = model.geom_size[geom]
    if kind == _GEOM.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        return model.mesh_vert[start : start + count].astype(np.float64)
    if kind == _GEOM.mjGEOM_BOX:
        return np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T * size
    if kind not in (_GEOM.mjGEOM_SPHERE, _GEOM.mjGEOM_ELLIPSOID, _GEOM.mjGEOM_CAPSULE, _GEOM.mjGEOM_CYLINDER):
        return None
    t = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)
    if kind == _GEOM.mjGEOM_SPHERE:
        return _sphere_points(ring) * size[0]
    if kind == _GEOM.mjGEOM_ELLIPSOID:
        return _sphere_points(ring) * size[:3]
    if kind == _GEOM.mjGEOM_CAPSULE:  # the outer half of a ball at each end: the inner halves lie inside
        ball = _sphere_points(ring) * size[0]
        top, bottom = ball[ball[:, 2] >= 0], ball[ball[:, 2] <= 0]
        return np.vstack([top + [0, 0, size[1]], bottom - [0, 0, size[1]]])
    disc = np.hstack([ring * size[0], np.zeros((len(ring), 1))])
    return np.vstack([disc + [0, 0, size[1]], disc - [0, 0, size[1]]])


def _sphere_points(ring: np.ndarray) -> np.ndarray:
    """The unit sphere at 9 latitudes 22.5 degrees apart (poles included), ``ring`` on each."""
    u = np.sin(np.linspace(-np.pi / 2, np.pi / 2, 9))
    r = np.sqrt(np.maximum(1 - u**2, 0))
    return np.vstack([np.hstack([ring * ri, np.full((len(ring), 1), ui)]) for ri, ui in zip(r, u)])


_DIRECTIONS = np.stack([np.cos(a := np.linspace(0, 2 * np.pi, 32, endpoint=False)), np.sin(a)], axis=1)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain: the hull's vertices (k, 2) counter-clockwise, of points (n, 2)
    (a segment or a point for degenerate input). Points strictly inside the polygon of the
    extremes in 32 directions cannot be vertices and are dropped first (Akl and Toussaint's
    filter): a mesh of thousands of vertices leaves a few dozen to the chain."""
    pts = np.unique(np.round(points, 12), axis=0)
    if len(pts) > 64:
        pts = pts[~_inside(pts, pts[np.unique(np.argmax(pts @ _DIRECTIONS.T, axis=0))])]
    if len(pts) < 3:
        return pts

    def turn(o, a, b) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def _inside(points: np.ndarray, extremes: np.ndarray) -> np.ndarray:
    """Which points lie strictly inside the convex polygon of ``extremes`` (any order)."""
    if len(extremes) < 3:
        return np.zeros(len(points), dtype=bool)
    centre = extremes.mean(axis=0)
    polygon = extremes[np.argsort(np.arctan2(*(extremes - centre).T[::-1]))]
    edges = np.roll(polygon, -1, axis=0) - polygon
    rel = points[:, None, :] - polygon[None, :, :]
    cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
    return np.all(cross > 1e-12, axis=1)


# --- the fixed scene --------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Scene:
    """The task's fixed geoms sorted into parts, posed at the task's initial qpos."""

    data: mujoco.MjData
    """Posed by ``mj_kinematics`` at ``spec.initial_qpos``."""
    parts: dict[str, np.ndarray]
    """Geom ids of each part of :data:`PARTS`, in model order."""
    goal_markers: np.ndarray
    """Geom ids of the fixed geoms inside the goal box (left out of ``parts``)."""
    outlines: dict[int, np.ndarray]
    """Each geom's outline seen from above (k, 2), for the parts' geoms that have one."""


def fixed_scene(spec: TaskSpec) -> Scene:
    """The task's fixed geoms by part (see the module's docstring), from the TaskSpec alone."""
    model = spec.model
    data = mujoco.MjData(model)
    data.qpos[:] = spec.initial_qpos
    mujoco.mj_kinematics(model, data)
    moving = set(spec.robot_geoms.tolist())
    if spec.point_kind == "geom":
        moving.add(int(spec.point_id))
    obstacles = [g for g in spec.obstacle_geoms.tolist() if g not in moving]
    others = [g for g in range(model.ngeom) if g not in moving and g not in set(obstacles)]
    outlines = {}
    for g in obstacles + others:
        shape = outline(model, data, g)
        if shape is not None and len(shape) >= 3:
            outlines[g] = shape
    arena = [outlines[g] for g in obstacles if g in outlines]
    walls = [g for g in obstacles if g in outlines and is_wall(outlines[g], arena)]
    markers = [g for g in others if _inside_goal(spec, data, g, outlines.get(g))]
    parts = {
        "walls": walls,
        "obstacles": [g for g in obstacles if g not in walls],
        "fixed": [g for g in others if g not in markers],
    }
    for g in markers:
        del outlines[g]
    return Scene(
        data=data,
        parts={k: np.array(v, dtype=np.int64) for k, v in parts.items()},
        goal_markers=np.array(markers, dtype=np.int64),
        outlines=outlines,
    )


def is_wall(outline: np.ndarray, obstacle_outlines: list[np.ndarray]) -> bool:
    """Whether an obstacle's outline (k, 2) bounds the arena, the bounding box of every obstacle
    outline: it touches one side of that box, runs along at least half of it, and is at most a
    quarter of the box deep."""
    every = np.vstack(obstacle_outlines)
    low, high = every.min(axis=0), every.max(axis=0)
    extent = np.maximum(high - low, 1e-12)
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    eps = 1e-9 * float(np.max(extent))
    for a, b in ((0, 1), (1, 0)):
        touches = lo[a] <= low[a] + eps or hi[a] >= high[a] - eps
        if touches and hi[b] - lo[b] >= 0.5 * extent[b] and hi[a] - lo[a] <= 0.25 * extent[a]:
            return True
    return False


def _inside_goal(spec: TaskSpec, data: mujoco.MjData, geom: int, outline: np.ndarray | None) -> bool:
    """Whether a fixed geom lies inside the goal box seen from above (and, for a 3-D box, has
    its centre inside it): a marker of the goal."""
    if outline is None:
        return False
    low, high = np.asarray(spec.goal_low, float), np.asarray(spec.goal_high, float)
    eps = 1e-6 * float(np.max(high - low))
    if not (np.all(outline >= low[:2] - eps) and np.all(outline <= high[:2] + eps)):
        return False
    return low.size == 2 or bool(low[2] - eps <= data.geom_xpos[geom, 2] <= high[2] + eps)


def scene_outlines(spec: TaskSpec, axes: tuple[int, int] = (0, 1)) -> dict[str, dict[str, np.ndarray]]:
    """Outlines (k, 2) of the fixed geoms at the initial pose projected on the world ``axes``
    (default: seen from above), by part and geom name: ``{"walls": ..., "obstacles": ...,
    "fixed": ...}`` (robot and goal markers left out; the parts are sorted from above)."""
    scene = fixed_scene(spec)
    model = spec.model
    found: dict[str, dict[str, np.ndarray]] = {}
    for part, geoms in scene.parts.items():
        found[part] = {}
        for g in (g for g in geoms.tolist() if g in scene.outlines):
            shape = scene.outlines[g] if tuple(axes) == (0, 1) else outline(model, scene.data, g, axes)
            if len(shape) >= 3:
                found[part][geom_label(model, g)] = shape
    return found


# --- where the robot goes: the bounds of a picture and the plane it moves in ----------


@dataclasses.dataclass(frozen=True)
class Reach:
    """Where the robot can be: the initial pose and random poses of its joints."""

    point: np.ndarray
    """The reaching point at each pose (n, 3), world frame, metres; row 0 is the initial pose."""
    low: np.ndarray
    """The lower corner (3,) of the box holding every robot geom's bounding sphere at every pose."""
    high: np.ndarray
    """Its upper corner (3,)."""


def reach(spec: TaskSpec, *, poses: int = REACH_POSES, seed: int = 0) -> Reach:
    """The robot at its initial pose and at ``poses`` random ones: the state joints uniform in
    the state box, then the action joints uniform in the action box (the same poses for a seed)."""
    rng = np.random.default_rng(seed)
    qpos = np.tile(np.asarray(spec.initial_qpos, dtype=np.float64), (poses + 1, 1))
    for box, address in ((spec.state, spec.state_qpos), (spec.action, spec.action_qpos)):
        qpos[1:, address] = rng.uniform(box.low, box.high, size=(poses, len(address)))
    kin = Kinematics.of_robot(spec)
    posed = kin(qpos)
    radius = spec.model.geom_rbound[kin.geoms][None, :, None]
    corners = np.concatenate([(posed.xpos - radius).reshape(-1, 3), (posed.xpos + radius).reshape(-1, 3), posed.point])
    return Reach(point=posed.point, low=corners.min(axis=0), high=corners.max(axis=0))


def motion_view(found: Reach) -> str:
    """The view (a key of ``VIEWS``) in the plane of the reaching point's largest motion over the
    sampled poses: the one that looks along the axis where it spreads least (ties: top first)."""
    spread = found.point.std(axis=0)
    normal = min((2, 1, 0), key=lambda axis: spread[axis] - 1e-9 * axis)  # z, then y, then x on ties
    return {2: "top", 1: "front", 0: "side"}[normal]


def view_box(spec: TaskSpec, found: Reach, data: mujoco.MjData, *, near: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """The world box (low (3,), high (3,)) a picture shows: the robot's reach and the goal box,
    grown by the obstacles that come within ``near`` times its size of it, cut there. Planes,
    height fields and SDFs have no extent and never size it (a 10 m floor stays out)."""
    goal_low, goal_high = np.asarray(spec.goal_low, float), np.asarray(spec.goal_high, float)
    if goal_low.size == 2:  # a planar goal box leaves z to the robot
        goal_low, goal_high = np.append(goal_low, found.low[2]), np.append(goal_high, found.high[2])
    low, high = np.minimum(found.low, goal_low), np.maximum(found.high, goal_high)
    pad = near * float(np.max(high - low))
    cut_low, cut_high = low - pad, high + pad
    model = spec.model
    robot = set(spec.robot_geoms.tolist())
    for g in (g for g in spec.obstacle_geoms.tolist() if g not in robot):
        local = surface_points(model, g)
        if local is None:
            continue
        world = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
        lo, hi = world.min(axis=0), world.max(axis=0)
        if np.all(lo <= cut_high) and np.all(hi >= cut_low):
            low, high = np.minimum(low, np.maximum(lo, cut_low)), np.maximum(high, np.minimum(hi, cut_high))
    margin = 0.03 * float(np.max(high - low))
    return low - margin, high + margin
