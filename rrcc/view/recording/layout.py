"""The viewer's default layout (its blueprint) for the entities a Recorder writes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun.blueprint as rrb

from rrcc.env.taskfile import TaskSpec
from rrcc.view.geometry import scene_outlines

TRACKS = ("train", "greedy")
"""The robots of one seed: training episodes and greedy evaluations (entity ``seed_<n>/<track>``)."""


def blueprint(spec: TaskSpec, seeds: Sequence[int]) -> rrb.Blueprint:
    """The default layout: the scene seen from above (one tab per seed) beside the learning
    curves, the per-decision scalars, the joint positions and the decision log, on the
    ``decision`` timeline (play ``sim_time`` to watch the motion)."""
    points = np.vstack(
        [o for part in scene_outlines(spec).values() for o in part.values()]
        + [spec.goal_low[None, :2], spec.goal_high[None, :2]]
    )
    low, high = points.min(axis=0), points.max(axis=0)
    centre = np.r_[(low + high) / 2, 0.0]
    # straight down from high enough that the whole arena fits a roughly square view
    eye = rrb.EyeControls3D(
        position=centre + [0.0, 0.0, 1.2 * float(np.max(high - low))], look_target=centre, eye_up=[0.0, 1.0, 0.0]
    )

    def spatial(name: str, contents: list[str]) -> rrb.Spatial3DView:
        return rrb.Spatial3DView(name=name, origin="/", contents=contents, eye_controls=eye, line_grid=False)

    if seeds:
        scenes = [spatial(f"seed {s}", ["+ /scene/**", f"+ /seed_{s}/**"]) for s in seeds]
    else:
        scenes = [spatial(spec.name, ["+ /scene/**"])]
    first = f"seed_{seeds[0]}" if seeds else "seed_0"
    plots = rrb.Vertical(
        rrb.TimeSeriesView(
            name="reward over the last 100 decisions",
            origin="/curves",
            contents=[f"+ /curves/seed_{s}/reward_100" for s in seeds] or ["+ /curves/**"],
        ),
        rrb.TimeSeriesView(
            name="Q and TD error of each decision",
            origin="/",
            contents=[f"+ /seed_{s}/{t}/scalars/{k}" for s in seeds for t in TRACKS for k in ("q", "td")] or ["- /**"],
        ),
        rrb.TimeSeriesView(
            name=f"joint positions ({first.replace('_', ' ')})",
            origin=f"/{first}",
            contents=[f"+ /{first}/{t}/qpos" for t in TRACKS],
        ),
        rrb.TextLogView(name="decisions", origin="/", contents=[f"+ /seed_{s}/**" for s in seeds] or ["- /**"]),
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Tabs(*scenes) if len(scenes) > 1 else scenes[0], plots, column_shares=[3, 2]),
        rrb.TimePanel(timeline="decision"),
        collapse_panels=False,
    )
