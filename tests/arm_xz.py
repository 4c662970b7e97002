"""A two-link arm that moves in the x-z plane (hinges about y) under a shelf, over a 20 m floor,
with more of a scene as a test asks (a table far off, a crate): the inline model of the picture
tests (geometry, pathplot, render)."""

from __future__ import annotations

from pathlib import Path

from rrcc.env import taskfile

MODEL = """
<mujoco>
  <option gravity="0 0 0"/>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.1"/>
    {scene}
    <geom name="shelf" type="box" pos="0.25 0 0.6" size="0.1 0.05 0.02"/>
    <body name="upper" pos="0 0 0.5">
      <joint name="shoulder" type="hinge" axis="0 1 0" range="-115 115"/>
      <geom name="upper" type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
      <body name="lower" pos="0.2 0 0">
        <joint name="elbow" type="hinge" axis="0 1 0" range="-115 115"/>
        <geom name="lower" type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
        <site name="tip" pos="0.2 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position joint="shoulder" kp="10"/>
    <position joint="elbow" kp="10"/>
  </actuator>
</mujoco>"""
FAR_TABLE = '<geom name="far_table" type="box" pos="6 0 0.5" size="0.5 0.5 0.5"/>'
CRATE = '<geom name="crate" type="box" pos="-0.3 0 0.2" size="0.05 0.05 0.05" group="3"/>'

TASK = """
[task]
model = "arm.xml"
{task}
[state]
joints = ["shoulder", "elbow"]
grid = 4
[action]
joints = ["shoulder", "elbow"]
cells = 4
[goal]
site = "tip"
low = [0.3, -0.05, 0.2]
high = [0.4, 0.05, 0.3]
[obstacles]
geoms = {obstacles}
{more_obstacles}
[motion]
mode = "kinematic"
speed = 1.0
"""


def load(
    folder: Path, *, scene: str = "", obstacles: tuple[str, ...] = ("floor", "shelf"), task: str = "", more: str = ""
) -> taskfile.TaskSpec:
    """The arm, with ``scene`` (MJCF) beside it, and its task file (``obstacles`` by name, ``task``
    and ``more`` added to its [task] and [obstacles] tables) written into ``folder``, loaded."""
    (folder / "arm.xml").write_text(MODEL.format(scene=scene))
    names = "[" + ", ".join(f'"{name}"' for name in obstacles) + "]"
    (folder / "task.toml").write_text(TASK.format(obstacles=names, task=task, more_obstacles=more))
    return taskfile.load(folder / "task.toml")
