"""The fixed scene is sorted from the TaskSpec, not from geom names; geometry and drawing
stay below training and rerun."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rrcc.env import taskfile
from rrcc.env.names import geom_label
from rrcc.view import geometry, recording

# A puck on two slides in a fenced square. The names mislead on purpose: "wall_decoy" is an
# obstacle in the middle, "goal" is a fixed post, and the goal's marker is "target_zone".
MODEL = """
<mujoco model="puck">
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.01" contype="0" conaffinity="0"/>
    <geom name="fence_south" type="box" pos="0.5 -0.025 0" size="0.55 0.025 0.05"/>
    <geom name="fence_north" type="box" pos="0.5 1.025 0" size="0.55 0.025 0.05"/>
    <geom name="fence_west" type="box" pos="-0.025 0.5 0" size="0.025 0.55 0.05"/>
    <geom name="fence_east" type="box" pos="1.025 0.5 0" size="0.025 0.55 0.05"/>
    <geom name="shelf" type="box" pos="0.5 0.5 0" size="0.2 0.05 0.05"/>
    <geom name="wall_decoy" type="cylinder" pos="0.25 0.75 0" size="0.05 0.05"/>
    <geom name="goal" type="cylinder" pos="0.1 0.1 0" size="0.03 0.05" contype="0" conaffinity="0"/>
    <geom name="target_zone" type="box" pos="0.8 0.85 0" size="0.1 0.05 0.05" contype="0" conaffinity="0"/>
    <body name="puck" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0" range="0 1"/>
      <joint name="y" type="slide" axis="0 1 0" range="0 1"/>
      <geom name="disc" type="sphere" size="0.03"/>
      <site name="centre"/>
    </body>
  </worldbody>
  <actuator>
    <position joint="x" kp="10"/>
    <position joint="y" kp="10"/>
  </actuator>
</mujoco>
"""

TASK = """
[task]
model = "puck.xml"

[state]
joints = ["x", "y"]
grid = 4

[action]
joints = ["x", "y"]
cells = 4

[goal]
site = "centre"
low = [0.7, 0.8]
high = [0.9, 0.9]

[initial]
qpos = { x = 0.2, y = 0.3 }

[obstacles]
geoms = ["fence_*", "shelf", "wall_decoy"]

[motion]
mode = "kinematic"
speed = 1.0
"""

FENCES = {"fence_south", "fence_north", "fence_west", "fence_east"}


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> taskfile.TaskSpec:
    folder = tmp_path_factory.mktemp("puck")
    (folder / "puck.xml").write_text(MODEL)
    (folder / "task.toml").write_text(TASK)
    return taskfile.load(folder / "task.toml")


def _names(spec, geoms) -> set[str]:
    return {geom_label(spec.model, g) for g in np.ravel(geoms).tolist()}


def test_the_scene_is_sorted_from_the_task_spec_not_from_names(spec):
    scene = geometry.fixed_scene(spec)
    assert _names(spec, scene.parts["walls"]) == FENCES
    assert _names(spec, scene.parts["obstacles"]) == {"shelf", "wall_decoy"}
    assert _names(spec, scene.parts["fixed"]) == {"floor", "goal"}
    assert _names(spec, scene.goal_markers) == {"target_zone"}
    outlines = geometry.scene_outlines(spec)
    assert set(outlines["walls"]) == FENCES
    assert set(outlines["obstacles"]) == {"shelf", "wall_decoy"}
    assert set(outlines["fixed"]) == {"goal"}  # a plane has no outline; the robot is not scene
    corners = {tuple(np.round(p, 9)) for p in outlines["obstacles"]["shelf"]}
    assert corners == {(0.3, 0.45), (0.7, 0.45), (0.7, 0.55), (0.3, 0.55)}


def test_the_recorded_scene_has_the_same_parts(spec, tmp_path):
    recording.Recorder(spec, tmp_path / "puck.rrd").close()
    scene = {e for e in recording.read_recording(tmp_path / "puck.rrd").static if e.startswith("/scene/")}
    assert scene == (
        {f"/scene/walls/{n}" for n in FENCES}
        | {"/scene/obstacles/shelf", "/scene/obstacles/wall_decoy", "/scene/fixed/goal", "/scene/goal"}
    )


def test_a_lone_obstacle_is_no_wall():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert not geometry.is_wall(square, [square])
    fence = np.array([[0.0, 0.0], [0.05, 0.0], [0.05, 1.0], [0.0, 1.0]])
    assert geometry.is_wall(fence, [fence, square])
    assert not geometry.is_wall(square * 0.3 + 0.35, [fence, square, square * 0.3 + 0.35])


def test_geometry_and_drawing_import_neither_rerun_nor_training():
    code = (
        "import sys, rrcc.view.geometry, rrcc.view.pathplot; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'rerun' "
        "or m in ('rrcc.runs.train', 'rrcc.cli', 'rrcc.view.recording')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_rerun_is_imported_only_by_the_recording_package():
    package = Path(geometry.__file__).parent
    for source in package.rglob("*.py"):
        if source.parent.name == "recording":
            continue
        text = source.read_text()
        assert "import rerun" not in text and "from rerun" not in text, source
