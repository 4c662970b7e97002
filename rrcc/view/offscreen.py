"""The scene in 3-D with the model's own meshes, by MuJoCo's offscreen renderer (``mujoco.Renderer``).

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first imported, and rrcc
imports it with rendering off (``rrcc/__init__.py``). So the picture is taken in a child
process (``python -m rrcc.view.offscreen REQUEST OUT``) started with ``MUJOCO_GL=egl``,
then ``osmesa``: EGL needs ``libegl1`` (Mesa's software EGL will do, no GPU), OSMesa
``libosmesa6`` (Debian/Ubuntu: ``apt-get install libegl1 libosmesa6``). Where neither
works, :func:`picture` returns no image and says why; ``rrcc render`` then draws its
matplotlib views alone and prints that note.

What is drawn: the scene at the task's initial pose with its own visual geoms (MuJoCo's
default geom groups 0-2), the goal box (translucent green), the reaching point (red), and
for a path the robot at each decision's end (translucent blue) and the reaching point's
trail along every macro-motion (blue).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from rrcc.env import taskfile
from rrcc.env.taskfile import TaskSpec

BACKENDS = ("egl", "osmesa")
"""The headless OpenGL backends tried, in order."""
CAMERAS = {"top": (90.0, -60.0), "front": (62.0, -18.0), "side": (152.0, -18.0)}
"""View -> the free camera's (azimuth, elevation) in degrees: oblique to the view's plane."""
_GOAL, _POINT, _GHOST, _TRAIL = (
    (0.1, 0.62, 0.25, 0.3),
    (0.84, 0.15, 0.16, 1),
    (0.23, 0.44, 0.71, 0.35),
    (0.23, 0.44, 0.71, 1),
)


def picture(
    spec: TaskSpec,
    box: tuple[np.ndarray, np.ndarray],
    view: str,
    *,
    ends: np.ndarray | None = None,
    trail: np.ndarray | None = None,
    size: tuple[int, int] = (640, 480),
    backends: tuple[str, ...] = BACKENDS,
) -> tuple[np.ndarray | None, str]:
    """The scene as an RGB image (height, width, 3) of uint8, or None, and a note: which
    backend drew it, or why none could. ``box`` (low, high) is what the camera frames;
    ``ends`` (k, nq) the qpos rows where decisions ended; ``trail`` (n, 3) the reaching
    point's path, drawn as segments (NaN rows break it between macro-motions)."""
    nq = spec.model.nq
    tried = []
    with tempfile.TemporaryDirectory(prefix="rrcc-render-") as folder:
        request, out = Path(folder) / "request.npz", Path(folder) / "image.npy"
        np.savez(
            request,
            task=str(spec.path),
            low=box[0],
            high=box[1],
            view=view,
            ends=np.zeros((0, nq)) if ends is None else np.asarray(ends, float).reshape(-1, nq),
            trail=np.zeros((0, 3)) if trail is None else np.asarray(trail, float).reshape(-1, 3),
            size=np.asarray(size, dtype=np.int64),
        )
        for backend in backends:
            env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
            done = subprocess.run(
                [sys.executable, "-m", "rrcc.view.offscreen", str(request), str(out)],
                env=env,
                capture_output=True,
                text=True,
                timeout=300,
            )
            if done.returncode == 0 and out.is_file():
                return np.load(out), f"3-D picture by MuJoCo's renderer (MUJOCO_GL={backend})"
            lines = [line for line in done.stderr.strip().splitlines() if line.strip()]
            tried.append(f"{backend}: {lines[-1] if lines else f'exit {done.returncode}'}")
    why = "; ".join(tried) if tried else "no backend tried"
    return None, f"no 3-D picture: MuJoCo's offscreen renderer found no headless OpenGL ({why})"


def _camera(low: np.ndarray, high: np.ndarray, view: str) -> mujoco.MjvCamera:
    """A free camera on the box's centre that sees the whole box (MuJoCo's default 45 degree fovy)."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (low + high) / 2
    camera.distance = 0.62 * float(np.max(high - low)) / np.tan(np.radians(22.5))
    camera.azimuth, camera.elevation = CAMERAS[view]
    return camera


def _add(scene: mujoco.MjvScene, kind, size, pos, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom], kind, np.asarray(size, float), np.asarray(pos, float), np.eye(3).ravel(), rgba
    )
    scene.ngeom += 1


def _ghosts(spec: TaskSpec, data: mujoco.MjData, renderer: mujoco.Renderer, ends: np.ndarray) -> None:
    """The robot at each row of ``ends``, translucent blue; other moving bodies' copies hidden."""
    model, scene = spec.model, renderer.scene
    robot = set(spec.robot_geoms.tolist())
    option, perturb = mujoco.MjvOption(), mujoco.MjvPerturb()
    for qpos in ends:
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        first = scene.ngeom
        mujoco.mjv_addGeoms(model, data, option, perturb, mujoco.mjtCatBit.mjCAT_DYNAMIC, scene)
        for i in range(first, scene.ngeom):
            geom = scene.geoms[i]
            ours = geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid in robot
            geom.rgba[:] = _GHOST if ours else (0, 0, 0, 0)


def _draw(request: dict) -> np.ndarray:
    """The child's work: the image the request asks for."""
    spec = taskfile.load(str(request["task"]))
    model = spec.model
    low, high, view = request["low"], request["high"], str(request["view"])
    width, height = (int(v) for v in request["size"])
    width, height = min(width, model.vis.global_.offwidth), min(height, model.vis.global_.offheight)
    data = mujoco.MjData(model)
    data.qpos[:] = spec.initial_qpos
    mujoco.mj_forward(model, data)
    point = data.site_xpos if spec.point_kind == "site" else data.geom_xpos if spec.point_kind == "geom" else data.xpos
    start = point[spec.point_id].copy()
    extent = float(np.max(high - low))
    with mujoco.Renderer(model, height, width) as renderer:
        renderer.update_scene(data, camera=_camera(low, high, view))
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False  # a second pass, for glossy floors only
        _ghosts(spec, data, renderer, request["ends"])
        scene = renderer.scene
        goal_low = np.asarray(spec.goal_low, float)
        goal_high = np.asarray(spec.goal_high, float)
        if goal_low.size == 2:
            goal_low, goal_high = np.append(goal_low, low[2]), np.append(goal_high, high[2])
        _add(scene, mujoco.mjtGeom.mjGEOM_BOX, (goal_high - goal_low) / 2, (goal_low + goal_high) / 2, _GOAL)
        trail = request["trail"]
        for a, b in zip(trail[:-1], trail[1:]):
            if np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and scene.ngeom < scene.maxgeom:
                mujoco.mjv_connector(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_LINE, 3.0, a, b)
                scene.geoms[scene.ngeom].rgba[:] = _TRAIL
                scene.ngeom += 1
        _add(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.015 * extent] * 3, start, _POINT)
        return renderer.render().copy()


def main(argv: list[str]) -> int:
    request_path, out = argv
    with np.load(request_path) as found:
        request = {key: found[key] for key in found.files}
    np.save(out, _draw(request))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
