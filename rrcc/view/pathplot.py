"""A path drawn in the paper's style (Kimura 2007, Figs. 4, 6-8), from the model's own geometry.

The picture is one orthographic view, by default the plane the reaching point moves in
(``geometry.motion_view``: the top view of a planar task, the front view of an arm that
moves in x-z): the walls and obstacles as filled polygons, the goal box, the robot drawn
dark at each decision point and light in between, and the path of the reaching point.
It frames the robot's reach, the goal and the obstacles near them (``geometry.view_box``).
Every shape comes from the posed model (``rrcc.view.geometry``), so any MJCF task draws
without extra code. This module only draws: where the qpos rows come from (a recording, a
greedy rollout) is the caller's business (``rrcc.cli``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rrcc.env.taskfile import TaskSpec
from rrcc.view import geometry
from rrcc.view.geometry import VIEWS, Kinematics, geom_axes, scene_outlines, segments


@dataclasses.dataclass(frozen=True)
class PathDrawing:
    """What :func:`plot_path` drew, in metres (the two world axes of ``view``)."""

    out: Path
    view: str
    """The view drawn (a key of ``VIEWS``)."""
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


def plot_path(
    spec: TaskSpec,
    qpos: np.ndarray,
    out_png: str | Path,
    *,
    decision_rows: Sequence[int] | None = None,
    motion_every: int = 1,
    title: str | None = None,
    number_decisions: bool = True,
    view: str = "auto",
    dpi: int = 150,
) -> PathDrawing:
    """Draw the path of qpos rows (n, nq) over the task's arena to ``out_png``.

    ``decision_rows`` are the rows where a decision was taken (drawn dark, numbered); by
    default every row is one (qpos holds only decision points). Rows in between are drawn
    light, every ``motion_every``-th of them. ``view``: top, front, side, or auto (the plane
    the reaching point moves in). Returns what was drawn (:class:`PathDrawing`).
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    model = spec.model
    qpos, marks = _checked_rows(spec, qpos, decision_rows, motion_every)
    if view not in (*VIEWS, "auto"):
        raise ValueError(f"plot_path: expected view top, front, side or auto, found {view!r}")
    found = geometry.reach(spec)
    view = geometry.motion_view(found) if view == "auto" else view
    axes = list(VIEWS[view])
    kin = Kinematics.of_robot(spec)
    poses = kin(qpos)
    point = poses.point[:, axes]
    segs = segments(poses.xpos, poses.xmat, geom_axes(model, kin.geoms))[..., axes]
    between = np.setdiff1d(np.arange(0, len(qpos), motion_every), marks)
    low, high = _box(spec, found, axes, np.vstack([segs.reshape(-1, 2), point]))

    scene = _in_view(scene_outlines(spec, tuple(axes)), low, high)
    fig, ax = plt.subplots(figsize=(5.2, 5.2))
    _draw_arena(ax, spec, scene, axes, (low, high))
    _draw_robot(ax, segs, point, marks, between, number_decisions)
    _frame(ax, low, high, axes)
    ax.set_title(title if title is not None else f"{spec.name}: {len(marks) - 1} decisions", fontsize=10)
    out = _save(plt, fig, out_png, dpi)
    return PathDrawing(
        out=out,
        view=view,
        qpos=qpos,
        decision_rows=marks,
        decision_segments=segs[marks],
        motion_segments=segs[between],
        point_path=point,
        obstacles={**scene["walls"], **scene["obstacles"]},
    )


def _draw_robot(ax, segs, point, marks, between, number_decisions: bool) -> None:
    """The robot dark at the decision rows, light at the rows between, and the reaching point's path."""
    from matplotlib.collections import LineCollection

    if len(between):
        ax.add_collection(LineCollection(segs[between].reshape(-1, 2, 2), colors="0.72", linewidths=0.6, zorder=2))
    ax.add_collection(
        LineCollection(segs[marks].reshape(-1, 2, 2), colors="black", linewidths=1.6, capstyle="round", zorder=3)
    )
    ax.plot(point[:, 0], point[:, 1], color="tab:red", lw=0.9, zorder=3)
    ax.plot(point[marks, 0], point[marks, 1], "o", color="tab:red", ms=3, zorder=5)
    if number_decisions:
        for i, row in enumerate(marks):
            ax.annotate(str(i), point[row], xytext=(3, 3), textcoords="offset points", fontsize=7, color="tab:red")


def _box(spec: TaskSpec, found: geometry.Reach, axes: list[int], drawn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The picture's box in the view's two axes: ``geometry.view_box`` and every point drawn (n, 2)."""
    low, high = geometry.view_box(spec, found, geometry.fixed_scene(spec).data)
    return np.minimum(low[axes], drawn.min(axis=0)), np.maximum(high[axes], drawn.max(axis=0))


def _in_view(scene: dict[str, dict[str, np.ndarray]], low: np.ndarray, high: np.ndarray):
    """The outlines that reach into the box low..high (2,)."""
    return {
        part: {name: o for name, o in shapes.items() if np.all(o.max(axis=0) >= low) and np.all(o.min(axis=0) <= high)}
        for part, shapes in scene.items()
    }


def _save(plt, fig, out_png: str | Path, dpi: int) -> Path:
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def _checked_rows(spec: TaskSpec, qpos, decision_rows, motion_every: int) -> tuple[np.ndarray, np.ndarray]:
    """qpos as (n, nq) floats and the decision rows as indices, or a ValueError saying what is wrong."""
    nq = spec.model.nq
    qpos = np.atleast_2d(np.asarray(qpos, dtype=np.float64))
    if qpos.shape[1] != nq:
        raise ValueError(f"{spec.name}: expected qpos rows of {nq} numbers, found shape {qpos.shape}")
    marks = np.arange(len(qpos)) if decision_rows is None else np.asarray(decision_rows, dtype=np.int64)
    if marks.size and (marks.min() < 0 or marks.max() >= len(qpos)):
        raise ValueError(f"{spec.name}: decision rows must index the {len(qpos)} qpos rows, found {marks.tolist()}")
    if motion_every < 1:
        raise ValueError(f"plot_path: expected motion_every >= 1, found {motion_every!r}")
    return qpos, marks


def _frame(ax, low: np.ndarray, high: np.ndarray, axes: list[int]) -> None:
    """Equal-aspect axes over the box low..high (2,), with a small margin."""
    pad = 0.02 * float(np.max(high - low))
    ax.set_xlim(low[0] - pad, high[0] + pad)
    ax.set_ylim(low[1] - pad, high[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("xyz"[axes[0]])
    ax.set_ylabel("xyz"[axes[1]])


def _draw_arena(ax, spec: TaskSpec, scene: dict[str, dict[str, np.ndarray]], axes: list[int], box) -> None:
    """The walls dark, the obstacles hatched, other fixed geoms black and the goal box green (a
    2-D goal box, which leaves z free, as a band across a view that shows z)."""
    from matplotlib.patches import Polygon, Rectangle

    for outline in scene["walls"].values():
        ax.add_patch(Polygon(outline, closed=True, facecolor="0.55", edgecolor="0.3", lw=0.6, zorder=1))
    for outline in scene["obstacles"].values():
        ax.add_patch(Polygon(outline, closed=True, facecolor="0.78", edgecolor="0.2", lw=0.8, hatch="///", zorder=1))
    for outline in scene["fixed"].values():
        ax.add_patch(Polygon(outline, closed=True, facecolor="0.2", edgecolor="none", zorder=4))
    low, high = box
    lo = np.array([spec.goal_low[a] if a < spec.goal_low.size else low[i] for i, a in enumerate(axes)])
    hi = np.array([spec.goal_high[a] if a < spec.goal_high.size else high[i] for i, a in enumerate(axes)])
    ax.add_patch(
        Rectangle(
            tuple(lo), *(hi - lo), facecolor=(0.3, 0.75, 0.35, 0.35), edgecolor="green", lw=1.0, ls="--", zorder=1
        )
    )
    ax.text(*(lo + hi) / 2, "G", ha="center", va="center", color="green", fontsize=9, zorder=1)
