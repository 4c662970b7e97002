"""``rrcc render TASK``: the scene as the task sees it, drawn from the MuJoCo model itself.

Two kinds of picture, side by side where both can be had:

- a 3-D picture with the model's own meshes, by MuJoCo's offscreen renderer where a
  headless OpenGL (EGL or OSMesa) works (``rrcc.view.offscreen``);
- orthographic outlines of the geoms (``rrcc.view.geometry.outline``) in one plane, by
  matplotlib's Agg backend: the robot at its initial pose (orange), the obstacles (grey),
  the goal box (green, over everything) and the reaching point (red star).

The view frames the robot's reach, the goal and the obstacles near them
(``geometry.view_box``): a floor plane or a counter far away does not size it. The plane
drawn is the one the robot moves in (``geometry.motion_view``) unless asked for
(``view="top" | "front" | "side" | "all"``). Only the obstacles the task file names are
labelled (``labels="named"``), every obstacle in view with ``labels="all"``. A path
(the qpos rows of each macro-motion) adds the robot where each decision ends (blue,
numbered) and the reaching point's trail along every motion.
"""

from __future__ import annotations

import dataclasses
import fnmatch
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco
import numpy as np
from matplotlib.collections import LineCollection, PolyCollection

from rrcc.env.names import geom_label
from rrcc.env.taskfile import TaskSpec
from rrcc.view import geometry, offscreen
from rrcc.view.geometry import VIEWS

_AXIS = "xyz"
_ROBOT, _OBSTACLE, _OTHER, _GOAL, _POINT = "#e07b39", "#7f8c9d", "#d9d9d9", "#1a9e3f", "#d62728"
_PATH = "#3b6fb6"  # the robot at the poses of a path
STYLES = ("auto", "3d", "outlines")
"""``auto``: the 3-D picture beside the outlines where MuJoCo can render offscreen, else the
outlines alone; ``3d``: the same, but an error where it cannot; ``outlines``: no 3-D."""


@dataclasses.dataclass(frozen=True)
class Rendered:
    """What :func:`render` drew."""

    views: list[str]
    """The outline views drawn (keys of ``VIEWS``)."""
    three_d: bool
    """Whether the 3-D picture is in it."""
    note: str
    """How the 3-D picture was made, or why there is none ("" when not asked for)."""
    labels: list[str]
    """The obstacle labels drawn (in the first view)."""
    low: np.ndarray
    """The world box the views show: its lower corner (3,), metres."""
    high: np.ndarray
    """Its upper corner (3,)."""


def render(
    spec: TaskSpec,
    out,
    *,
    paths: Sequence[np.ndarray] = (),
    view: str = "auto",
    labels: str = "named",
    style: str = "auto",
    title: str = "",
    dpi: int = 110,
) -> Rendered:
    """Draw ``spec``'s scene at its initial pose into the PNG ``out``; what was drawn.

    ``paths``: the qpos rows (n_i, nq) of each macro-motion of a path, in order (e.g. each
    Decision's ``qpos``); the robot is drawn where each ends, the reaching point along all."""
    if view not in (*VIEWS, "auto", "all") or labels not in ("named", "all") or style not in STYLES:
        raise ValueError(
            f"render: expected view in top/front/side/auto/all, labels named/all and style in {STYLES}, "
            f"found {view!r}, {labels!r}, {style!r}"
        )
    model = spec.model
    data = mujoco.MjData(model)
    data.qpos[:] = spec.initial_qpos
    mujoco.mj_kinematics(model, data)
    found = geometry.reach(spec)
    low, high = geometry.view_box(spec, found, data)
    chosen = geometry.motion_view(found) if view == "auto" else view
    views = list(VIEWS) if chosen == "all" else [chosen]
    motion = _motion(spec, paths)
    image, note = None, ""
    if style != "outlines":
        ends = np.array([p[-1] for p in paths]) if len(paths) else None
        image, note = offscreen.picture(spec, (low, high), views[0], ends=ends, trail=motion.trail)
        if image is None and style == "3d":
            raise RuntimeError(f"render: {note}")
    panels = len(views) + (image is not None)
    fig, axes = plt.subplots(1, panels, figsize=(5.4 * panels, 5.4), squeeze=False, layout="constrained")
    if image is not None:
        axes[0][0].imshow(image)
        axes[0][0].set_axis_off()
        axes[0][0].set_title(f"3-D by MuJoCo's renderer, toward the {views[0]} view", fontsize=9)
    named = _labelled(spec, labels)
    drawn = []
    for ax, name in zip(axes[0][panels - len(views) :], views):
        drawn.append(_draw_view(ax, spec, data, VIEWS[name], (low, high), named, motion))
        ax.set_title(f"{name} ({_AXIS[VIEWS[name][0]]}-{_AXIS[VIEWS[name][1]]})", fontsize=9)
    fig.suptitle(title or _title(spec), fontsize=10)
    fig.savefig(out, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return Rendered(views=views, three_d=image is not None, note=note, labels=drawn[0], low=low, high=high)


def _title(spec: TaskSpec) -> str:
    description = spec.settings.get("task", {}).get("description") or spec.name
    return (
        f"{description}\ninitial pose (orange), obstacles (grey), goal box (green), "
        f"{spec.point_kind} {spec.point_name!r} (red)"
    )


@dataclasses.dataclass(frozen=True)
class _Motion:
    """A path's poses: where each decision ends, a few poses along each motion, and the trail."""

    ends: np.ndarray
    """qpos rows (k, nq) where the decisions end."""
    between: np.ndarray
    """qpos rows (m, nq) along the motions, drawn faint."""
    trail: np.ndarray | None
    """The reaching point along every motion (n, 3), a NaN row between motions; None without a path."""


_BETWEEN = 3  # faint poses drawn along each macro-motion


def _motion(spec: TaskSpec, paths: Sequence[np.ndarray]) -> _Motion:
    nq = spec.model.nq
    if not len(paths):
        return _Motion(np.zeros((0, nq)), np.zeros((0, nq)), None)
    rows = [np.atleast_2d(np.asarray(p, dtype=np.float64)) for p in paths]
    for p in rows:
        if p.shape[1] != nq or not len(p):
            raise ValueError(f"{spec.name}: expected qpos rows of {nq} numbers per motion, found shape {p.shape}")
    kin = geometry.Kinematics.of_robot(spec)
    trail = np.vstack([np.vstack([kin(p).point, np.full((1, 3), np.nan)]) for p in rows])[:-1]
    between = [p[np.linspace(0, len(p) - 1, _BETWEEN + 2).round().astype(int)[1:-1]] for p in rows if len(p) > 2]
    return _Motion(np.array([p[-1] for p in rows]), np.vstack(between) if between else np.zeros((0, nq)), trail)


def _labelled(spec: TaskSpec, labels: str) -> set[int]:
    """The obstacle geoms to label: those the task file names (``[obstacles] geoms`` patterns on
    geom names and ``bodies`` patterns on body names, matched as the task file matches them), or
    every obstacle."""
    obstacles = spec.obstacle_geoms.tolist()
    if labels == "all":
        return set(obstacles)
    table = spec.settings.get("obstacles", {})
    model = spec.model
    named = set()
    for key, kind, of in (("geoms", mujoco.mjtObj.mjOBJ_GEOM, None), ("bodies", mujoco.mjtObj.mjOBJ_BODY, "body")):
        patterns = table.get(key, [])
        patterns = [patterns] if isinstance(patterns, str) else patterns
        for g in obstacles:
            name = mujoco.mj_id2name(model, kind, int(model.geom_bodyid[g]) if of else g) or ""
            if name and any(fnmatch.fnmatchcase(name, p) for p in patterns):
                named.add(g)
    return named


def _draw_view(ax, spec: TaskSpec, data, axes: tuple[int, int], box, named: set[int], motion: _Motion) -> list[str]:
    """One outline view; the labels drawn."""
    low, high = (np.asarray(b)[list(axes)] for b in box)
    labels = _draw_fixed(ax, spec, data, axes, (low, high), named)
    kin = geometry.Kinematics.of_robot(spec)
    for rows, face, edge, width, z in (
        (motion.between, _PATH + "10", _PATH + "60", 0.4, 2),
        (motion.ends, _PATH + "30", _PATH, 0.6, 3),
    ):
        for qpos in rows:
            ax.add_collection(
                PolyCollection(
                    _robot_outlines(kin, qpos, axes), facecolors=face, edgecolors=edge, linewidths=width, zorder=z
                )
            )
    initial = _robot_outlines(kin, spec.initial_qpos, axes)
    ax.add_collection(
        PolyCollection(initial, facecolors=_ROBOT, edgecolors="black", linewidths=0.4, alpha=0.9, zorder=4)
    )
    if motion.trail is not None:
        trail = motion.trail[:, list(axes)]
        ax.plot(trail[:, 0], trail[:, 1], color=_PATH, lw=1.0, alpha=0.8, zorder=5)
        for k, qpos in enumerate(motion.ends, start=1):
            ax.annotate(
                str(k),
                kin(qpos).point[0, list(axes)],
                ha="center",
                va="center",
                fontsize=7,
                color="white",
                zorder=8,
                bbox={"boxstyle": "circle,pad=0.2", "fc": _PATH, "lw": 0},
            )
    _draw_goal(ax, spec, axes, (low, high))
    point = kin(spec.initial_qpos).point[0]
    ax.plot(point[axes[0]], point[axes[1]], marker="*", markersize=13, color=_POINT, markeredgecolor="black", zorder=7)
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_xlabel(f"{_AXIS[axes[0]]} (m)")
    ax.set_ylabel(f"{_AXIS[axes[1]]} (m)")
    ax.set_aspect("equal")
    return labels


def _robot_outlines(kin: geometry.Kinematics, qpos: np.ndarray, axes: tuple[int, int]) -> list[np.ndarray]:
    model, data = kin.model, kin.data
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    shapes = (geometry.outline(model, data, g, axes) for g in kin.geoms.tolist() if model.geom_rgba[g, 3] > 0)
    return [s for s in shapes if s is not None and len(s) >= 3]


def _draw_fixed(ax, spec: TaskSpec, data, axes: tuple[int, int], box, named: set[int]) -> list[str]:
    """Every fixed geom with an outline inside the view's box, far ones first; horizontal planes
    (floors) as a line in views that show z; labels on the ``named`` obstacles (returned)."""
    model = spec.model
    robot, obstacles = set(spec.robot_geoms.tolist()), set(spec.obstacle_geoms.tolist())
    if spec.point_kind == "geom":
        robot.add(int(spec.point_id))
    low, high = box
    depth = ({0, 1, 2} - set(axes)).pop()
    toward_viewer = -1.0 if depth == 1 else 1.0  # the front view looks along +y, top along -z, side along -x
    shapes, colours, placed = [], [], []
    for g in sorted(range(model.ngeom), key=lambda g: toward_viewer * data.geom_xpos[g, depth]):
        if g in robot or (model.geom_rgba[g, 3] == 0 and g not in obstacles):
            continue
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            _draw_floor(ax, data, g, axes, box)
            continue
        shape = geometry.outline(model, data, g, axes)
        if shape is None or len(shape) < 3 or np.any(shape.max(axis=0) < low) or np.any(shape.min(axis=0) > high):
            continue
        shapes.append(shape)
        colours.append(_OBSTACLE if g in obstacles else _OTHER)
        if g in named:
            placed.append((g, np.clip(shape.mean(axis=0), low, high)))
    ax.add_collection(
        PolyCollection(shapes, facecolors=colours, edgecolors="black", linewidths=0.3, alpha=0.6, zorder=1)
    )
    labels = [geom_label(model, g) for g, _ in placed]
    for label, (_, centre) in zip(labels, placed):
        ax.annotate(
            label,
            centre,
            ha="center",
            va="center",
            fontsize=7,
            zorder=6,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.7, "lw": 0},
        )
    return labels


def _draw_floor(ax, data, g: int, axes: tuple[int, int], box) -> None:
    """A horizontal plane as a line at its height, in a view that shows z and where it is in view."""
    normal = data.geom_xmat[g].reshape(3, 3)[:, 2]
    if axes[1] != 2 or abs(normal[2]) < 0.999:
        return
    z = data.geom_xpos[g, 2]
    low, high = box
    if low[1] <= z <= high[1]:
        ax.add_collection(LineCollection([[(low[0], z), (high[0], z)]], colors="0.45", linewidths=1.2, zorder=1))


def _draw_goal(ax, spec: TaskSpec, axes: tuple[int, int], box) -> None:
    """The goal box over everything; a 2-D box leaves z free (a band across a view that shows z)."""
    low, high = box
    goal_low = [*spec.goal_low.tolist(), None][:3]
    goal_high = [*spec.goal_high.tolist(), None][:3]
    (x0, x1), (y0, y1) = ((goal_low[a], goal_high[a]) for a in axes)
    if y0 is None:
        y0, y1 = low[1], high[1]
    rectangle = plt.Rectangle(
        (x0, y0), x1 - x0, y1 - y0, facecolor=_GOAL + "55", edgecolor=_GOAL, linewidth=2.0, zorder=6
    )
    ax.add_patch(rectangle)
