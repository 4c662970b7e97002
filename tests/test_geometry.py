"""The fixed scene is sorted from the TaskSpec, not from geom names; geometry and drawing
stay below training and rerun."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import arm_xz as arm_xz_model
import mujoco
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


# --- outlines, bounds and the plane of motion, against closed forms ------------------

SHAPES = """
<mujoco><worldbody>
  <geom name="box" type="box" pos="0.3 -0.2 0.5" size="0.1 0.2 0.3" euler="20 -35 60"/>
  <geom name="sphere" type="sphere" pos="-0.4 0.1 0.2" size="0.15"/>
  <geom name="capsule" type="capsule" fromto="0 0 0 0.2 0.3 0.4" size="0.05"/>
  <geom name="cylinder" type="cylinder" pos="0.5 0.5 0.1" size="0.08 0.12" euler="40 10 -25"/>
  <geom name="ellipsoid" type="ellipsoid" pos="-0.2 -0.5 0.3" size="0.1 0.2 0.05" euler="-15 30 45"/>
</worldbody></mujoco>"""


def _posed(xml: str):
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return model, data


def _local(model, data, g: int, world: np.ndarray) -> np.ndarray:
    """World points (n, 3) in the geom's own frame."""
    return (world - data.geom_xpos[g]) @ data.geom_xmat[g].reshape(3, 3)


def _on_surface(kind: str, size: np.ndarray, p: np.ndarray) -> np.ndarray:
    """How far each local point (n, 3) is from the geom's surface, from its closed form."""
    if kind == "box":  # a corner: every coordinate at its half-size
        return np.max(np.abs(np.abs(p) - size[:3]), axis=1)
    if kind == "sphere":
        return np.abs(np.linalg.norm(p, axis=1) - size[0])
    if kind == "ellipsoid":
        return np.abs(np.sqrt(np.sum((p / size[:3]) ** 2, axis=1)) - 1) * np.min(size[:3])
    if kind == "capsule":  # distance to the axis segment z in [-h, h]
        nearest = np.stack([np.zeros(len(p)), np.zeros(len(p)), np.clip(p[:, 2], -size[1], size[1])], axis=1)
        return np.abs(np.linalg.norm(p - nearest, axis=1) - size[0])
    # cylinder: the points drawn are on its two rims
    return np.maximum(np.abs(np.hypot(p[:, 0], p[:, 1]) - size[0]), np.abs(np.abs(p[:, 2]) - size[1]))


def _support(kind: str, size: np.ndarray, rotation: np.ndarray, u: np.ndarray) -> float:
    """max over the shape of u . (p - centre), world direction u, from the shape's closed form."""
    w = rotation.T @ u  # u in the geom's frame
    if kind == "box":
        return float(np.sum(np.abs(w) * size[:3]))
    if kind == "sphere":
        return float(size[0] * np.linalg.norm(w))
    if kind == "ellipsoid":
        return float(np.linalg.norm(w * size[:3]))
    if kind == "capsule":
        return float(abs(w[2]) * size[1] + size[0] * np.linalg.norm(w))
    return float(abs(w[2]) * size[1] + size[0] * np.hypot(w[0], w[1]))


@pytest.mark.parametrize("axes", list(geometry.VIEWS.values()))
def test_outlines_lie_on_the_geoms_surface_and_span_its_projection(axes):
    model, data = _posed(SHAPES)
    for g in range(model.ngeom):
        kind = geom_label(model, g)
        size = model.geom_size[g]
        rotation = data.geom_xmat[g].reshape(3, 3)
        world = data.geom_xpos[g] + geometry.surface_points(model, g) @ rotation.T
        assert np.max(_on_surface(kind, size, _local(model, data, g, world))) < 1e-9, kind
        shape = geometry.outline(model, data, g, axes)
        projected = world[:, list(axes)]
        for vertex in shape:  # every vertex is a surface point seen along the third axis
            assert np.min(np.linalg.norm(projected - vertex, axis=1)) < 1e-9, kind
        centre = data.geom_xpos[g]
        for angle in np.linspace(0, 2 * np.pi, 16, endpoint=False):
            u2 = np.array([np.cos(angle), np.sin(angle)])
            u = np.zeros(3)
            u[list(axes)] = u2
            exact = _support(kind, size, rotation, u)
            drawn = float(np.max((shape - centre[list(axes)]) @ u2))
            # round shapes are sampled every 7.5 degrees of longitude and 22.5 of latitude: the drawn
            # extent falls short by at most (1 - cos(11.25 deg) cos(3.75 deg)) of the largest radius
            radius = {"box": 0.0, "ellipsoid": max(size[:3])}.get(kind, size[0])
            short = (1 - np.cos(np.radians(11.25)) * np.cos(np.radians(3.75))) * radius
            assert exact - short - 1e-9 <= drawn <= exact + 1e-9, (kind, angle)


def test_planes_height_fields_have_no_outline():
    model, data = _posed('<mujoco><worldbody><geom type="plane" size="5 5 0.1"/></worldbody></mujoco>')
    assert geometry.outline(model, data, 0) is None and geometry.surface_points(model, 0) is None


@pytest.fixture(scope="module")
def arm_xz(tmp_path_factory) -> taskfile.TaskSpec:
    obstacles = ("floor", "far_table", "shelf")
    return arm_xz_model.load(tmp_path_factory.mktemp("arm_xz"), scene=arm_xz_model.FAR_TABLE, obstacles=obstacles)


def test_an_arm_that_moves_in_x_z_is_seen_from_the_front(arm_xz, spec):
    assert geometry.motion_view(geometry.reach(arm_xz)) == "front"
    assert geometry.motion_view(geometry.reach(spec)) == "top"  # the puck slides in x-y


def test_the_view_box_is_the_reach_and_the_goal_not_the_planes(arm_xz):
    found = geometry.reach(arm_xz)
    # the two links of 0.2 m about (0, 0, 0.5), the capsules' bounding spheres reaching 0.12 m further
    assert np.all(found.low >= [-0.52 - 1e-9, -0.12 - 1e-9, -0.02 - 1e-9])
    assert np.all(found.high <= [0.52 + 1e-9, 0.12 + 1e-9, 1.02 + 1e-9])
    low, high = geometry.view_box(arm_xz, found, geometry.fixed_scene(arm_xz).data)
    size = float(np.max(high - low))
    assert size < 1.3  # neither the 20 m floor nor the table 6 m away
    assert np.all(low <= [0.15, -0.05, 0.2]) and np.all(high >= [0.4, 0.05, 0.62])  # the shelf and the goal in it
    assert high[0] < 5.5 - 0.1 * size
