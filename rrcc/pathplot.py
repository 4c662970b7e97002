"""A path drawn in the paper's style (Kimura 2007, Figs. 4, 6-8), from the model's own geometry.

The picture is a top view of a planar task: the walls and obstacles as filled
polygons, the goal box, the robot drawn dark at each decision point and light
in between, and the path of the reaching point. Nothing is drawn from task
knowledge: every shape comes from the MuJoCo model (geom types, sizes, meshes)
posed by ``mj_kinematics`` on each qpos row, so any planar MJCF task draws
without extra code. The same pose geometry (:class:`Kinematics`, :func:`geom_axes`)
feeds the rerun recording (``rrcc.recording``).

A robot geom is drawn as the segment along its long axis (capsules and
cylinders: their axis; boxes, ellipsoids and meshes: the longest side of their
bounding box), which is how the paper draws links and the rod.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from rrcc.taskfile import TaskSpec

_GEOM = mujoco.mjtGeom
_AXIAL = (int(_GEOM.mjGEOM_CAPSULE), int(_GEOM.mjGEOM_CYLINDER))


@dataclasses.dataclass(frozen=True)
class Poses:
    """Geom poses and the reaching point for n qpos rows and g geoms, world frame, metres."""

    xpos: np.ndarray
    """Geom positions (n, g, 3)."""
    xmat: np.ndarray
    """Geom rotation matrices (n, g, 3, 3)."""
    body_quat: np.ndarray
    """The orientation of each geom's body (n, g, 4), MuJoCo's order w, x, y, z."""
    local_quat: np.ndarray
    """Each geom's orientation in its body (g, 4)."""
    point: np.ndarray
    """The reaching point (n, 3); zeros when there is none."""

    @property
    def quat(self) -> np.ndarray:
        """Geom orientations as unit quaternions (n, g, 4), w, x, y, z."""
        return quat_mul(self.body_quat, self.local_quat)


class Kinematics:
    """Geom poses and the reaching point for qpos rows, by ``mj_kinematics`` on a private MjData."""

    def __init__(self, model: mujoco.MjModel, geoms: np.ndarray, *, point_kind: str = "site", point_id: int = -1):
        self.model = model
        self.data = mujoco.MjData(model)
        self.geoms = np.asarray(geoms, dtype=np.int64)
        self.geom_quat = model.geom_quat[self.geoms].copy()
        """Each geom's orientation in its body (g, 4), w, x, y, z."""
        self._geom_index = _as_slice(self.geoms)
        self._body_index = _as_slice(model.geom_bodyid[self.geoms])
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
        return Poses(xpos, xmat.reshape(n, g, 3, 3), body_quat, self.geom_quat, point)


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive indices (a view, cheaper than fancy indexing per row), else the array."""
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a * b of quaternions (..., 4) in w, x, y, z order."""
    a, b = np.broadcast_arrays(a, b)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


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


def footprint(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray | None:
    """The geom's outline seen from above (k, 2): the convex hull of its surface points projected
    on the xy-plane, at the pose in ``data``; None for planes, height fields and SDFs."""
    kind = int(model.geom_type[geom])
    size = model.geom_size[geom]
    if kind == _GEOM.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = model.mesh_vert[start:start + count].astype(np.float64)
    elif kind == _GEOM.mjGEOM_BOX:
        local = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T * size
    elif kind in (_GEOM.mjGEOM_SPHERE, _GEOM.mjGEOM_ELLIPSOID, _GEOM.mjGEOM_CAPSULE, _GEOM.mjGEOM_CYLINDER):
        t = np.linspace(0, 2 * np.pi, 48, endpoint=False)
        u = np.linspace(-1, 1, 9)
        ring = np.stack([np.cos(t), np.sin(t)], axis=1)
        if kind == _GEOM.mjGEOM_SPHERE:
            local = _sphere_points(ring, u) * size[0]
        elif kind == _GEOM.mjGEOM_ELLIPSOID:
            local = _sphere_points(ring, u) * size[:3]
        elif kind == _GEOM.mjGEOM_CAPSULE:
            ball = _sphere_points(ring, u) * size[0]
            local = np.vstack([ball + [0, 0, size[1]], ball - [0, 0, size[1]]])
        else:
            disc = np.hstack([ring * size[0], np.zeros((len(ring), 1))])
            local = np.vstack([disc + [0, 0, size[1]], disc - [0, 0, size[1]]])
    else:
        return None
    world = data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T
    return _convex_hull(world[:, :2])


def _sphere_points(ring: np.ndarray, u: np.ndarray) -> np.ndarray:
    r = np.sqrt(1 - u ** 2)
    return np.vstack([np.hstack([ring * ri, np.full((len(ring), 1), ui)]) for ri, ui in zip(r, u)])


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain: the hull's vertices counter-clockwise (k, 2)."""
    pts = np.unique(np.round(points, 12), axis=0)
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


# --- the picture ------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class PathDrawing:
    """What :func:`plot_path` drew, in metres (world x, y)."""

    out: Path
    qpos: np.ndarray
    """The qpos rows drawn (n, nq)."""
    decision_rows: np.ndarray
    """Indices into ``qpos`` of the decision points (drawn dark)."""
    decision_segments: np.ndarray
    """The robot at each decision point: (decisions, robot geoms, 2 ends, 2)."""
    motion_segments: np.ndarray
    """The robot at the rows drawn light: (rows, robot geoms, 2 ends, 2)."""
    point_path: np.ndarray
    """The reaching point at every row (n, 2)."""
    obstacles: dict[str, np.ndarray]
    """Each wall and obstacle geom's outline (k, 2), by geom name."""


def trajectory_of(decisions: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """The qpos rows of consecutive Decisions as one trajectory and the indices of its decision
    points (each decision's start, then the final rest pose)."""
    rows, marks = [], []
    for i, d in enumerate(decisions):
        qpos = np.asarray(d.qpos)
        if i and np.array_equal(qpos[0], rows[-1][-1]):
            qpos = qpos[1:]
        start = sum(len(r) for r in rows)
        marks.append(start - (1 if i and len(qpos) < len(d.qpos) else 0))
        rows.append(qpos)
    if not rows:
        raise ValueError("trajectory_of: expected at least one Decision, found none")
    qpos = np.vstack(rows)
    return qpos, np.array([*marks, len(qpos) - 1])


def plot_path(spec: TaskSpec, qpos: np.ndarray, out_png: str | Path, *,
              decision_rows: Sequence[int] | None = None, motion_every: int = 1,
              title: str | None = None, number_decisions: bool = True, dpi: int = 150) -> PathDrawing:
    """Draw the path of qpos rows (n, nq) over the task's arena to ``out_png``.

    ``decision_rows`` are the rows where a decision was taken (drawn dark, numbered); by
    default every row is one (qpos holds only decision points). Rows in between are drawn
    light, every ``motion_every``-th of them. Returns what was drawn (:class:`PathDrawing`).
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Polygon, Rectangle

    model = spec.model
    qpos = np.atleast_2d(np.asarray(qpos, dtype=np.float64))
    if qpos.shape[1] != model.nq:
        raise ValueError(f"{spec.name}: expected qpos rows of {model.nq} numbers, found shape {qpos.shape}")
    marks = np.arange(len(qpos)) if decision_rows is None else np.asarray(decision_rows, dtype=np.int64)
    if marks.size and (marks.min() < 0 or marks.max() >= len(qpos)):
        raise ValueError(f"{spec.name}: decision rows must index the {len(qpos)} qpos rows, found {marks.tolist()}")
    if motion_every < 1:
        raise ValueError(f"plot_path: expected motion_every >= 1, found {motion_every!r}")
    kin = Kinematics.of_robot(spec)
    poses = kin(qpos)
    point = poses.point
    segs = segments(poses.xpos, poses.xmat, geom_axes(model, kin.geoms))[..., :2]
    between = np.setdiff1d(np.arange(0, len(qpos), motion_every), marks)

    scene = scene_outlines(spec)
    fig, ax = plt.subplots(figsize=(5.2, 5.2))
    for name, outline in scene["walls"].items():
        ax.add_patch(Polygon(outline, closed=True, facecolor="0.55", edgecolor="0.3", lw=0.6, zorder=1))
    for name, outline in scene["obstacles"].items():
        ax.add_patch(Polygon(outline, closed=True, facecolor="0.78", edgecolor="0.2", lw=0.8,
                             hatch="///", zorder=1))
    for outline in scene["fixed"].values():
        ax.add_patch(Polygon(outline, closed=True, facecolor="0.2", edgecolor="none", zorder=4))
    lo, hi = spec.goal_low[:2], spec.goal_high[:2]
    ax.add_patch(Rectangle(tuple(lo), *(hi - lo), facecolor=(0.3, 0.75, 0.35, 0.35), edgecolor="green",
                           lw=1.0, ls="--", zorder=1))
    ax.text(*(lo + hi) / 2, "G", ha="center", va="center", color="green", fontsize=9, zorder=1)
    if len(between):
        ax.add_collection(LineCollection(segs[between].reshape(-1, 2, 2), colors="0.72", linewidths=0.6,
                                         zorder=2))
    ax.add_collection(LineCollection(segs[marks].reshape(-1, 2, 2), colors="black", linewidths=1.6,
                                     capstyle="round", zorder=3))
    ax.plot(point[:, 0], point[:, 1], color="tab:red", lw=0.9, zorder=3)
    ax.plot(point[marks, 0], point[marks, 1], "o", color="tab:red", ms=3, zorder=5)
    if number_decisions:
        for i, row in enumerate(marks):
            ax.annotate(str(i), point[row, :2], xytext=(3, 3), textcoords="offset points", fontsize=7,
                        color="tab:red", zorder=5)
    every = np.vstack([*(o for part in scene.values() for o in part.values()), segs.reshape(-1, 2), point[:, :2]])
    low, high = every.min(axis=0), every.max(axis=0)
    pad = 0.02 * float(np.max(high - low))
    ax.set_xlim(low[0] - pad, high[0] + pad)
    ax.set_ylim(low[1] - pad, high[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title if title is not None else f"{spec.name}: {len(marks) - 1} decisions", fontsize=10)
    fig.tight_layout()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return PathDrawing(out=out, qpos=qpos, decision_rows=marks, decision_segments=segs[marks],
                       motion_segments=segs[between], point_path=point[:, :2],
                       obstacles={**scene["walls"], **scene["obstacles"]})


def scene_outlines(spec: TaskSpec) -> dict[str, dict[str, np.ndarray]]:
    """Outlines (k, 2) of the fixed geoms seen from above, at the initial pose, by geom name:
    ``{"walls": ..., "obstacles": ..., "fixed": ...}`` (the robot and the goal geom left out)."""
    model = spec.model
    data = mujoco.MjData(model)
    data.qpos[:] = spec.initial_qpos
    mujoco.mj_kinematics(model, data)
    robot, obstacles = set(spec.robot_geoms.tolist()), set(spec.obstacle_geoms.tolist())
    out: dict[str, dict[str, np.ndarray]] = {"walls": {}, "obstacles": {}, "fixed": {}}
    for g in range(model.ngeom):
        name = geom_name(model, g)
        if g in robot or name == "goal":
            continue
        outline = footprint(model, data, g)
        if outline is None or len(outline) < 3:
            continue
        part = ("walls" if name.startswith("wall") else "obstacles") if g in obstacles else "fixed"
        out[part][name] = outline
    return out


def geom_name(model: mujoco.MjModel, geom: int) -> str:
    """The geom's name, or ``geom_<id>`` for an unnamed one."""
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or f"geom_{geom}"


# --- paths from elsewhere -------------------------------------------------

def path_from_recording(rrd_path: str | Path, *, seed: int | None = None, track: str = "greedy",
                        episode: int = -1):
    """The path of one episode in a recording written by ``rrcc.recording.Recorder``: a
    :class:`rrcc.recording.RecordedPath` (qpos rows, decision rows, task). By default the
    last greedy episode of the first seed, or the last training episode when there is no
    greedy one; ``episode`` counts the track's logged episodes (-1: the last)."""
    from rrcc import recording

    return recording.read_recording(rrd_path).episode_path(seed=seed, track=track, episode=episode)


def plot_recording(rrd_path: str | Path, out_png: str | Path, *, seed: int | None = None,
                   track: str = "greedy", episode: int = -1, spec: TaskSpec | None = None,
                   **kwargs) -> PathDrawing:
    """Draw one recorded episode (see :func:`path_from_recording`); the task is loaded from the
    task file named in the recording unless ``spec`` is given."""
    from rrcc import taskfile

    path = path_from_recording(rrd_path, seed=seed, track=track, episode=episode)
    if spec is None:
        spec = taskfile.load(path.task_file if Path(path.task_file).is_file() else path.task)
    title = kwargs.pop("title", f"{spec.name} seed {path.seed}, {path.track} episode: "
                                f"{len(path.decision_rows) - 1} decisions ({path.outcome})")
    return plot_path(spec, path.qpos, out_png, decision_rows=path.decision_rows, title=title, **kwargs)


class _Collector:
    """Stands in for a Recorder: keeps every Decision it is handed."""

    def __init__(self):
        self.decisions: list = []

    def wants_episode(self, episode: int, *, greedy: bool = False) -> bool:
        return True

    def log_decision(self, *, record, **_) -> None:
        self.decisions.append(record)


def plot_greedy(spec: TaskSpec, agent, out_png: str | Path, *, cap: int = 50, seed: int = 0,
                **kwargs) -> PathDrawing:
    """Roll out the agent's greedy policy from the initial state (``rrcc.train.evaluate``) and
    draw its path."""
    from rrcc import train

    collector = _Collector()
    result = train.evaluate(agent, spec, temperature=0.0, cap=cap, seed=seed, recorder=collector)
    qpos, marks = trajectory_of(collector.decisions)
    outcome = f"goal in {result['length']}" if result["reached"] else f"no goal after {len(collector.decisions)}"
    kwargs.setdefault("title", f"{spec.name}: greedy path, {outcome} decisions")
    return plot_path(spec, qpos, out_png, decision_rows=marks, **kwargs)
