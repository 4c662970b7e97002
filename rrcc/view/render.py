"""``rrcc render TASK``: the scene as the task sees it, drawn from the MuJoCo model itself.

The robot at its initial pose, the obstacles labelled by name, the goal box drawn
over everything and the reaching point marked, as orthographic outlines of every
geom: a top view for a planar task (a 2-D goal box), top, front and side views for
a 3-D one. matplotlib's Agg backend: no display is needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco
import numpy as np

from rrcc.env.names import geom_label
from rrcc.env.physics import Physics
from rrcc.env.taskfile import TaskSpec

VIEWS = {"top": (0, 1), "front": (0, 2), "side": (1, 2)}
"""View name -> the world axes it shows (x, y, z = 0, 1, 2): top looks down z, front along y, side along x."""
_AXIS = "xyz"
_INFINITE_PLANE = 1.5  # m: how far an infinite plane is drawn
_ROBOT, _OBSTACLE, _OTHER, _GOAL, _POINT = "#e07b39", "#7f8c9d", "#d9d9d9", "#1a9e3f", "#d62728"
_PATH = "#3b6fb6"  # the robot at the poses of a path


def render(spec: TaskSpec, out, *, poses: Sequence[np.ndarray] = (), title: str = "", dpi: int = 110) -> list[str]:
    """Draw ``spec``'s scene at its initial pose into the PNG ``out``; the views drawn.

    ``poses`` (full qpos vectors, e.g. where each decision of a greedy path ended) are
    drawn as the robot's outline at each, numbered 1, 2, ... at the reaching point."""
    physics = Physics.for_task(spec)
    model, data = physics.model.ptr, physics.data.ptr
    views = ["top"] if spec.goal_low.size == 2 else ["top", "front", "side"]
    fig, axes = plt.subplots(1, len(views), figsize=(5.2 * len(views), 5.2), squeeze=False)
    for ax, view in zip(axes[0], views):
        for k, pose in enumerate(poses, start=1):
            data.qpos[:] = pose
            mujoco.mj_kinematics(model, data)
            _draw_pose(ax, spec, model, data, VIEWS[view], physics.point_position(), k)
        data.qpos[:] = spec.initial_qpos
        mujoco.mj_kinematics(model, data)
        _draw_view(ax, spec, model, data, VIEWS[view], physics.point_position())
        ax.set_title(f"{view} ({_AXIS[VIEWS[view][0]]}-{_AXIS[VIEWS[view][1]]})")
    fig.suptitle(
        title
        or f"{spec.name}: initial pose, obstacles (grey, named), goal box (green), "
        f"{spec.point_kind} {spec.point_name!r} (red)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return views


def _draw_view(ax, spec: TaskSpec, model, data, axes: tuple[int, int], point: np.ndarray) -> None:
    robot, obstacles = set(spec.robot_geoms.tolist()), set(spec.obstacle_geoms.tolist())
    depth_axis = ({0, 1, 2} - set(axes)).pop()
    # far geoms first, so that nearer ones cover them
    order = sorted(range(model.ngeom), key=lambda g: data.geom_xpos[g, depth_axis] * (1 if depth_axis == 2 else -1))
    for g in order:
        if model.geom_rgba[g, 3] == 0 and g not in obstacles:
            continue
        hull = _hull(_surface_points(model, data, g)[:, axes])
        plane = model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE  # a floor: light, or it hides the top view
        colour = _ROBOT if g in robot else _OTHER if plane else _OBSTACLE if g in obstacles else _OTHER
        ax.fill(
            hull[:, 0],
            hull[:, 1],
            facecolor=colour,
            edgecolor="black",
            linewidth=0.4,
            alpha=0.9 if g in robot else 0.6,
            zorder=2 if g in robot else 1,
        )
        if g in obstacles and not plane:
            centre = hull.mean(axis=0)
            ax.annotate(
                geom_label(model, g),
                centre,
                ha="center",
                va="center",
                fontsize=7,
                zorder=5,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.7, "lw": 0},
            )
    _draw_goal(ax, spec, axes)
    ax.plot(point[axes[0]], point[axes[1]], marker="*", markersize=13, color=_POINT, markeredgecolor="black", zorder=7)
    ax.set_xlabel(f"{_AXIS[axes[0]]} (m)")
    ax.set_ylabel(f"{_AXIS[axes[1]]} (m)")
    ax.set_aspect("equal")
    ax.autoscale_view()


def _draw_pose(ax, spec: TaskSpec, model, data, axes: tuple[int, int], point: np.ndarray, number: int) -> None:
    """The robot's geoms at one pose as outlines, and the pose's number at its reaching point."""
    for g in spec.robot_geoms.tolist():
        if model.geom_rgba[g, 3] == 0:
            continue
        hull = _hull(_surface_points(model, data, g)[:, axes])
        ax.fill(hull[:, 0], hull[:, 1], facecolor=_PATH + "30", edgecolor=_PATH, linewidth=0.6, zorder=3)
    ax.annotate(
        str(number),
        point[list(axes)],
        ha="center",
        va="center",
        fontsize=8,
        color="white",
        zorder=8,
        bbox={"boxstyle": "circle,pad=0.2", "fc": _PATH, "lw": 0},
    )


def _draw_goal(ax, spec: TaskSpec, axes: tuple[int, int]) -> None:
    """The goal box over everything; a 2-D box leaves z free (a band in a view that shows z)."""
    low = [*spec.goal_low.tolist(), -math.inf][:3]
    high = [*spec.goal_high.tolist(), math.inf][:3]
    (x0, x1), (y0, y1) = ((low[a], high[a]) for a in axes)
    if not math.isfinite(y0):
        y0, y1 = ax.get_ylim()
    rectangle = plt.Rectangle(
        (x0, y0), x1 - x0, y1 - y0, facecolor=_GOAL + "55", edgecolor=_GOAL, linewidth=2.0, zorder=6
    )
    ax.add_patch(rectangle)


def _surface_points(model, data, g: int) -> np.ndarray:
    """Points whose convex hull is the geom's shape, in world coordinates (n x 3)."""
    kind, size = int(model.geom_type[g]), model.geom_size[g]
    circle = np.array([[math.cos(t), math.sin(t)] for t in np.linspace(0, 2 * math.pi, 24, endpoint=False)])
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        adr, n = model.mesh_vertadr[model.geom_dataid[g]], model.mesh_vertnum[model.geom_dataid[g]]
        local = model.mesh_vert[adr : adr + n]
    elif kind == mujoco.mjtGeom.mjGEOM_BOX:
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size
    elif kind == mujoco.mjtGeom.mjGEOM_PLANE:
        half = [s if s > 0 else _INFINITE_PLANE for s in size[:2]]
        local = np.array([[sx * half[0], sy * half[1], 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    else:  # sphere, ellipsoid, capsule, cylinder: rings of the shape's radius
        local = _round_points(kind, size, circle)
    return data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T


def _round_points(kind: int, size: np.ndarray, circle: np.ndarray) -> np.ndarray:
    r = size[0]
    zero = np.zeros(len(circle))
    rings = [np.c_[circle * r, zero], np.c_[circle[:, :1] * r, zero, circle[:, 1:] * r], np.c_[zero, circle * r]]
    ball = np.vstack(rings)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return ball
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return ball / r * size
    half = np.array([0.0, 0.0, size[1]])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return np.vstack([ball + half, ball - half])
    disc = np.c_[circle * r, np.zeros(len(circle))]  # cylinder
    return np.vstack([disc + half, disc - half])


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points (Andrew's monotone chain), counter-clockwise; a segment or a
    point for degenerate input."""
    pts = sorted(set(map(tuple, np.round(points, 9).tolist())))
    if len(pts) <= 2:
        return np.array(pts)

    def half(sequence):
        chain: list[tuple[float, float]] = []
        for p in sequence:
            while (
                len(chain) >= 2
                and (
                    (chain[-1][0] - chain[-2][0]) * (p[1] - chain[-2][1])
                    - (chain[-1][1] - chain[-2][1]) * (p[0] - chain[-2][0])
                )
                <= 0
            ):
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])
