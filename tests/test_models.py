"""The MJCF models against the paper's numbers (docs/paper.md) and closed-form planar geometry."""

from __future__ import annotations

import importlib.metadata
import operator
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import planar
import pytest

import rrcc
import rrcc.env.physics
from rrcc import cli, resources
from rrcc.env import taskfile

MODELS = Path(__file__).resolve().parents[1] / "models"
_FLOAT32 = 1e-7  # MuJoCo stores mesh vertices in single precision


def _compiled(name: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MODELS / name))


@pytest.mark.parametrize("links", [3, 4, 8, 16, 32])
def test_committed_arm_models_are_what_the_builder_writes(links, capsys):
    assert cli.main(["make-arm", "--links", str(links)]) == 0
    assert capsys.readouterr().out == (MODELS / f"arm{links}.xml").read_text()


def test_committed_rod_model_is_what_the_builder_writes(capsys):
    assert cli.main(["make-rod"]) == 0
    assert capsys.readouterr().out == (MODELS / "rod_maze.xml").read_text()


def test_make_arm_rejects_too_few_links(capsys):
    assert cli.main(["make-arm", "--links", "1"]) == 2
    assert "found 1" in capsys.readouterr().err


@pytest.mark.parametrize("links", [3, 4, 8, 16, 32])
def test_tip_site_is_planar_forward_kinematics(links):
    model = _compiled(f"arm{links}.xml")
    data = mujoco.MjData(model)
    rng = np.random.default_rng(links)
    limit = 0.75 * np.pi
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
    for _ in range(50):
        q = rng.uniform(-limit, limit, size=links)
        for i, angle in enumerate(q, start=1):
            data.joint(f"joint_{i}").qpos[0] = angle
        mujoco.mj_kinematics(model, data)
        points = planar.arm_points(q)
        np.testing.assert_allclose(data.site_xpos[tip], [*points[-1], 0.0], atol=1e-12)
        for i in range(1, links + 1):  # each link's body sits on its joint
            np.testing.assert_allclose(data.body(f"link_{i}").xpos[:2], points[i - 1], atol=1e-12)


@pytest.mark.parametrize("links", [3, 4, 8, 16, 32])
def test_arm_joints_are_limited_to_three_quarters_pi(links):
    model = _compiled(f"arm{links}.xml")
    for i in range(1, links + 1):
        joint = model.joint(f"joint_{i}")
        assert model.jnt_limited[joint.id]
        np.testing.assert_allclose(joint.range, [-0.75 * np.pi, 0.75 * np.pi], rtol=1e-15)
        assert model.actuator(f"servo_{i}").trnid[0] == joint.id


def _world_polygon(model: mujoco.MjModel, geom: str) -> np.ndarray:
    """The xy outline (distinct vertices) of a prism mesh geom in world coordinates."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    g = model.geom(geom)
    mesh = model.mesh(int(model.geom_dataid[g.id]))
    local = model.mesh_vert[mesh.vertadr[0] : mesh.vertadr[0] + mesh.vertnum[0]]
    world = local @ data.geom_xmat[g.id].reshape(3, 3).T + data.geom_xpos[g.id]
    np.testing.assert_allclose(np.unique(np.round(world[:, 2], 6)), [-0.05, 0.05], atol=_FLOAT32)
    _, first = np.unique(np.round(world[:, :2], 6), axis=0, return_index=True)
    return world[np.sort(first), :2]


@pytest.mark.parametrize(
    "model_name, polygons", [("rod_maze.xml", planar.ROD_OBSTACLES), ("arm8.xml", planar.ARM_OBSTACLES)]
)
def test_obstacles_are_the_papers_convex_polygons(model_name, polygons):
    model = _compiled(model_name)
    names = [model.geom(g).name for g in range(model.ngeom) if model.geom(g).name.startswith("obstacle_")]
    assert sorted(names) == sorted(polygons)
    for name, polygon in polygons.items():
        found = _world_polygon(model, name)
        assert len(found) == len(polygon)
        for vertex in polygon:  # each of the paper's vertices is one of the mesh's
            assert np.min(np.max(np.abs(found - vertex), axis=1)) < _FLOAT32


@pytest.mark.parametrize("model_name, box", [("rod_maze.xml", planar.ROD_GOAL), ("arm3.xml", planar.ARM_GOAL)])
def test_goal_box_is_the_papers_region_and_never_collides(model_name, box):
    model = _compiled(model_name)
    goal = model.geom("goal")
    (x0, y0), (x1, y1) = box
    np.testing.assert_allclose(goal.pos[:2], [(x0 + x1) / 2, (y0 + y1) / 2], atol=1e-12)
    np.testing.assert_allclose(goal.size[:2], [(x1 - x0) / 2, (y1 - y0) / 2], atol=1e-12)
    assert goal.contype[0] == 0 and goal.conaffinity[0] == 0


@pytest.mark.parametrize("model_name", ["rod_maze.xml", "arm4.xml"])
def test_walls_enclose_the_unit_square(model_name):
    model = _compiled(model_name)
    inner = {"wall_left": (0, -1), "wall_right": (0, +1), "wall_bottom": (1, -1), "wall_top": (1, +1)}
    for name, (axis, side) in inner.items():
        wall = model.geom(name)
        face = wall.pos[axis] - side * wall.size[axis]  # the face towards the arena
        assert face == pytest.approx(0.0 if side < 0 else 1.0, abs=1e-12)
        other = 1 - axis
        assert wall.pos[other] - wall.size[other] <= 0.0 and wall.pos[other] + wall.size[other] >= 1.0


def test_rod_is_a_capsule_of_length_point_four_about_its_centre():
    model = _compiled("rod_maze.xml")
    data = mujoco.MjData(model)
    for x, y, theta in [(0.3, 0.3, 0.5 * np.pi), (0.6, 0.7, 0.3), (0.15, 0.8, 2.9)]:
        data.joint("joint_x").qpos[0], data.joint("joint_y").qpos[0] = x, y
        data.joint("joint_theta").qpos[0] = theta
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.site("centre").xpos, [x, y, 0.0], atol=1e-12)
        rod = model.geom("rod")
        half = rod.size[1]
        axis = data.geom("rod").xmat.reshape(3, 3)[:, 2]  # a capsule's axis is its local z
        ends = np.array([data.geom("rod").xpos - half * axis, data.geom("rod").xpos + half * axis])[:, :2]
        expected = planar.rod_points(x, y, theta)
        if np.dot(ends[1] - ends[0], expected[1] - expected[0]) < 0:
            ends = ends[::-1]
        np.testing.assert_allclose(ends, expected, atol=1e-12)
        assert rod.size[0] == pytest.approx(planar.RADIUS)


@pytest.mark.parametrize("name", resources.bundled_tasks())
def test_initial_state_is_contact_free(name):
    spec = taskfile.load(name)
    data = mujoco.MjData(spec.model)
    data.qpos[:] = spec.initial_qpos
    mujoco.mj_kinematics(spec.model, data)
    mujoco.mj_collision(spec.model, data)
    assert data.ncon == 0
    q = spec.initial_qpos[spec.state_qpos]
    if name.startswith("arm"):  # the same, from closed-form geometry, with room to spare
        points, radius = planar.arm_points(q), planar.link_radius(q.size)
        assert planar.chain_clearance(points, planar.ARM_OBSTACLES, radius) > 0.005
        assert planar.self_clearance(points, radius) > 0.005
        assert not planar.in_box(points[-1], planar.ARM_GOAL)
    elif name == "rod_maze":
        points = planar.rod_points(*q)
        assert planar.chain_clearance(points, planar.ROD_OBSTACLES) > 0.005
        assert not planar.in_box(q[:2], planar.ROD_GOAL)


def test_physics_queries_name_the_contacts_and_the_goal():
    spec = taskfile.load("arm3")
    physics = rrcc.env.physics.Physics.for_task(spec)
    model = physics.model
    # The arm pointing left at y = 0.5 lies along obstacle 2; one pointing up-left is clear.
    for q, touching in [((np.pi, 0.0, 0.0), {"obstacle_2"}), ((0.75 * np.pi, 0.0, 0.0), set())]:
        assert (planar.chain_clearance(planar.arm_points(np.array(q)), planar.ARM_OBSTACLES) < 0) == bool(touching)
        with physics.reset_context():
            physics.data.qpos[:] = q
        pairs = physics.collisions()
        assert {model.id2name(int(g), "geom") for g in pairs.ravel()} - {f"link_{i}" for i in (1, 2, 3)} == touching
        np.testing.assert_allclose(physics.point_position()[:2], planar.arm_points(np.array(q))[-1], atol=1e-12)
        assert not physics.in_goal()
    with physics.reset_context():
        physics.data.qpos[:] = planar.goal_configuration(3)
    assert physics.in_goal() and len(physics.collisions()) == 0


def test_importing_rrcc_needs_no_display():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "PYOPENGL_PLATFORM")}
    code = "import os, rrcc; env = rrcc.load('arm3'); env.reset(); print(os.environ['MUJOCO_GL'])"
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(rrcc.__file__).parents[1],
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "disable"


# --- the install ------------------------------------------------------------------


def _release(version: str) -> tuple[int, ...]:
    return tuple(int(part) for part in re.match(r"\d+(?:\.\d+)*", version).group().split("."))


def _satisfies(version: str, specifiers: str) -> bool:
    """``version`` within ``">=4.1,<4.2"`` (the operators pyproject uses), release numbers compared."""
    ops = {">=": operator.ge, "<": operator.lt, "==": operator.eq, ">": operator.gt, "<=": operator.le}
    for spec in specifiers.split(","):
        op, bound = re.match(r"(>=|<=|==|<|>)\s*(\S+)", spec.strip()).groups()
        have, want = _release(version), _release(bound)
        width = max(len(have), len(want))
        if not ops[op](have + (0,) * (width - len(have)), want + (0,) * (width - len(want))):
            return False
    return True


def test_the_pinned_mujoco_and_dm_control_are_the_installed_pair_and_agree():
    project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    pins = dict(re.match(r"([A-Za-z0-9_-]+)(.*)", d).groups() for d in project["project"]["dependencies"])
    for name in ("mujoco", "dm-control"):
        assert _satisfies(importlib.metadata.version(name), pins[name]), (name, pins[name])
    # what dm-control itself requires of MuJoCo admits the lowest MuJoCo rrcc allows
    wanted = next(r for r in importlib.metadata.requires("dm-control") if re.match(r"mujoco\b(?![-_])", r))
    lowest = re.search(r">=\s*(\S+?)(,|$)", pins["mujoco"]).group(1)
    assert _satisfies(lowest, wanted[len("mujoco") :].split(";")[0])


def test_a_mujoco_that_cannot_load_is_one_line_naming_the_package_to_reinstall(tmp_path):
    # A mujoco package whose library file is gone, as a neighbour's `pip install mujoco==3.3.0`
    # leaves MuJoCo 4.1: the loader's own OSError, from ctypes.
    fake = tmp_path / "mujoco"
    fake.mkdir()
    (fake / "__init__.py").write_text(
        "import ctypes, os\nctypes.CDLL(os.path.join(os.path.dirname(__file__), 'libmujoco.so.4.1.0'))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run(
        [sys.executable, "-m", "rrcc", "check", "arm3"], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 1 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr
    assert out.stderr.startswith("rrcc: MuJoCo cannot load (")
    assert "libmujoco.so.4.1.0: cannot open shared object file" in out.stderr
    assert out.stderr.rstrip().endswith(
        "reinstall mujoco 4.1.0 (pip uninstall -y mujoco && pip install --force-reinstall --no-deps "
        '"mujoco-core==4.1.0" "mujoco-studio==4.1.0" "mujoco==4.1.0")'
    )
    # and for a program: an ImportError with the same line
    code = "import rrcc; rrcc.load('arm3')"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.stderr.strip().splitlines()[-1].startswith("ImportError: rrcc: MuJoCo cannot load (")
