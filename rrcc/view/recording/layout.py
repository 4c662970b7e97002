"""The viewer's layouts (blueprints): a seed's recording, and the learning curves of a run's seeds together."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun.blueprint as rrb

from rrcc.env.taskfile import TaskSpec
from rrcc.view.geometry import Kinematics, scene_outlines

TRACKS = ("train", "greedy")
"""The robots of one seed: training episodes and greedy evaluations (entity ``seed_<n>/<track>``)."""

SERIES = {
    "q": ("Q of the chosen action", {"train": (0.8, 0.1, 0.45), "greedy": (0.1, 0.55, 0.85)}),
    "td": ("TD error", {"train": (0.45, 0.2, 0.75), "greedy": (0.15, 0.65, 0.55)}),
}
"""The per-decision scalars drawn as lines: their names and, per track, their colours (0..1)."""


def is_3d(spec: TaskSpec) -> bool:
    """Whether a task is reviewed in 3-D: its goal box has a height (a planar task's goal is 2-D)."""
    return spec.goal_low.size == 3


def blueprint(spec: TaskSpec, seeds: Sequence[int]) -> rrb.Blueprint:
    """A recording's layout, naming only the seeds it holds: the scene seen from above (one
    tab per seed; beside a perspective view for a 3-D task), the Q and TD error of each
    decision, the joint positions and the decision log, on the ``sim_time`` timeline, which
    follows the data to its end. The learning curves are the curves recording's
    (:func:`curves_blueprint`): on ``sim_time`` they would have no place."""
    if seeds:
        scenes = [_scene(spec, f"seed {s}", ["+ /scene/**", f"+ /seed_{s}/**"]) for s in seeds]
    else:
        scenes = [_scene(spec, spec.name, ["+ /scene/**"])]
    first = f"seed_{seeds[0]}" if seeds else "seed_0"
    plots = rrb.Vertical(
        rrb.TimeSeriesView(
            name="Q and TD error of each decision",
            origin="/",
            contents=[f"+ /seed_{s}/{t}/scalars/{k}" for s in seeds for t in TRACKS for k in SERIES] or ["- /**"],
        ),
        rrb.TimeSeriesView(
            name=f"joint positions ({first.replace('_', ' ')}), every logged step",
            origin=f"/{first}",
            contents=[f"+ /{first}/{t}/qpos" for t in TRACKS],
            plot_legend=rrb.PlotLegend(visible=False),  # one entry per joint and track would hide the lines
        ),
        rrb.TextLogView(name="decisions", origin="/", contents=[f"+ /seed_{s}/**" for s in seeds] or ["- /**"]),
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Tabs(*scenes) if len(scenes) > 1 else scenes[0], plots, column_shares=[3, 2]),
        rrb.TimePanel(timeline="sim_time", play_state="following", state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False,
    )


def _scene(spec: TaskSpec, name: str, contents: list[str]) -> rrb.Container | rrb.Spatial3DView:
    """One seed's scene: the top view, and for a 3-D task a perspective view below it. Both frame
    the obstacles and the goal box; a 3-D task's also the robot's reach around its base."""
    parts = [o for part in scene_outlines(spec).values() for o in part.values()]
    parts += [spec.goal_low[None, :2], spec.goal_high[None, :2]]
    reach = 0.0
    if is_3d(spec):  # an arm in a room: its obstacles and goal may be a small part of where it goes
        at_rest = Kinematics.of_robot(spec)(spec.initial_qpos).xpos[0]
        reach = float(np.max(np.linalg.norm(at_rest - at_rest[0], axis=1)))  # about its length, stretched out
        parts.append(at_rest[:1, :2] + reach * np.array([[-1.0, -1.0], [1.0, 1.0]]))
    points = np.vstack(parts)
    low, high = points.min(axis=0), points.max(axis=0)
    span = float(np.max(high - low))
    centre = np.r_[(low + high) / 2, 0.0]
    # straight down from high enough that the whole arena fits a roughly square view
    top = rrb.EyeControls3D(position=centre + [0.0, 0.0, 1.2 * span], look_target=centre, eye_up=[0.0, 1.0, 0.0])
    view = rrb.Spatial3DView(name=name, origin="/", contents=contents, eye_controls=top, line_grid=False)
    if not is_3d(spec):
        return view
    target = np.r_[(low + high) / 2, (spec.goal_low[2] + spec.goal_high[2]) / 2]
    oblique = rrb.EyeControls3D(
        position=target + span * np.array([0.6, -0.75, 0.55]), look_target=target, eye_up=[0.0, 0.0, 1.0]
    )
    perspective = rrb.Spatial3DView(
        name=f"{name}, perspective", origin="/", contents=contents, eye_controls=oblique, line_grid=False
    )
    return rrb.Vertical(view, perspective, name=name)  # stacked: each view as wide as the scene's column


def curves_blueprint(runs: Sequence[str]) -> rrb.Blueprint:
    """The curves recording's layout: per run, the reward over the last 100 decisions of each
    seed, their mean and mean ± sd, on the ``decision`` timeline."""
    views = [
        rrb.TimeSeriesView(name=f"{run}: reward over the last 100 decisions", origin=f"/runs/{i}")
        for i, run in enumerate(runs)
    ]
    return rrb.Blueprint(
        rrb.Vertical(*views) if len(views) > 1 else views[0],
        rrb.TimePanel(timeline="decision", play_state="following"),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False,
    )
