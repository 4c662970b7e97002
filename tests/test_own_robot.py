"""Bringing your own robot: examples/reacher3d, a 3-D arm with torque motors only."""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import rrcc
from rrcc import DecisionEnvironment
from rrcc.env import names as labelling
from rrcc.env import taskfile
from rrcc.view import geometry

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "reacher3d"
TASK = EXAMPLE / "task.toml"
DEG = np.pi / 180
GOAL_BOX = (np.array([0.45, 0.24, 0.24]), np.array([0.57, 0.35, 0.34]))
JOINTS = ("shoulder_yaw", "shoulder_pitch", "elbow", "wrist")


def reach(q, point: str = "fingertip") -> np.ndarray:
    """Closed-form position of the fingertip (or the hand body's origin): pitch, elbow
    and wrist turn about y in the plane that the yaw turns about z; the shoulder is
    0.14 above the floor, the links 0.3 and 0.25, the fingertip 0.08 beyond the wrist."""
    yaw, pitch, elbow, wrist = q
    lengths = [0.3, 0.25] + ([0.08] if point == "fingertip" else [])
    angles = np.cumsum([pitch, elbow, wrist])[: len(lengths)]
    r = sum(length * math.sin(a) for length, a in zip(lengths, angles))
    h = 0.14 + sum(length * math.cos(a) for length, a in zip(lengths, angles))
    return np.array([r * math.cos(yaw), r * math.sin(yaw), h])


def inside(p) -> bool:
    return bool(np.all(p >= GOAL_BOX[0]) and np.all(p <= GOAL_BOX[1]))


@pytest.fixture(scope="module")
def spec() -> taskfile.TaskSpec:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return taskfile.load(TASK)


def env_in(spec, mode: str, seed: int = 0) -> DecisionEnvironment:
    return DecisionEnvironment(dataclasses.replace(spec, motion=dataclasses.replace(spec.motion, mode=mode)), seed=seed)


def names(model, geoms) -> set[str]:
    return {model.geom(int(g)).name for g in np.ravel(geoms)}


def test_loading_adds_servos_and_says_so():
    with pytest.warns(
        UserWarning,
        match="added position servos for shoulder_yaw, shoulder_pitch, elbow, wrist "
        r"\(kp=1000.0, kv=20.0\)",
    ) as record:
        env = rrcc.load(TASK, seed=0)
    assert str(TASK) in str(record[0].message)
    assert record[0].filename == __file__  # the warning points at the caller, not into rrcc
    spec = env.task_spec
    assert spec.added_servos == JOINTS
    model = spec.model
    assert model.nu == 8  # the four motors are kept, idle
    for joint, servo in zip(JOINTS, spec.servos):
        actuator = model.actuator(int(servo))
        assert actuator.name == f"rrcc_servo_{joint}"
        assert actuator.trnid[0] == model.joint(joint).id
        np.testing.assert_array_equal(actuator.gainprm[:1], [1000.0])
        np.testing.assert_array_equal(actuator.biasprm[:3], [0.0, -1000.0, -20.0])
        # not the model's motor defaults: no -1..1 control range, gear 1
        assert not model.actuator_ctrllimited[int(servo)] and actuator.gear[0] == 1.0


def test_initial_state_has_no_contacts_at_all(spec):
    env = env_in(spec, "dynamic")
    env.reset()
    assert env.physics.data.ncon == 0  # not even between the turret and its pedestal


def test_names_patterns_and_groups_resolve(spec):
    model = spec.model
    assert spec.state.names == JOINTS and spec.action.names == JOINTS  # "shoulder_*" in model order
    assert names(model, spec.obstacle_geoms) == {"floor", "pillar_a", "pillar_b", "shelf"}  # shelf: group 3
    assert names(model, spec.robot_geoms) == {"turret", "upper_arm", "forearm", "palm", "fingertip"}
    assert spec.point_kind == "geom" and spec.point_name == "fingertip"
    np.testing.assert_array_equal(spec.goal_low, GOAL_BOX[0])


def test_fingertip_and_hand_are_closed_form_forward_kinematics(spec):
    env = env_in(spec, "kinematic")
    env.reset()
    physics = env.physics
    rng = np.random.default_rng(0)
    low, high = spec.state.low, spec.state.high
    for _ in range(30):
        q = rng.uniform(low, high)
        physics.data.qpos[spec.state_qpos] = q
        physics.forward()
        np.testing.assert_allclose(physics.point_position(), reach(q), atol=1e-12)
        np.testing.assert_allclose(physics.named.data.xpos["hand"], reach(q, "hand"), atol=1e-12)


# Yaw 30, pitch 60, elbow 30: the forearm and hand point straight out, 0.29 high.
AT_GOAL = np.array([30, 60, 30, 0]) * DEG
ABOVE_GOAL = np.array([30, 45, 30, 0]) * DEG  # x and y inside the box, z above it


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_reaches_the_3d_goal_in_a_hand_made_configuration(spec, mode):
    assert inside(reach(AT_GOAL))
    tip = reach(ABOVE_GOAL)
    assert inside(np.r_[tip[:2], 0.3]) and not inside(tip)
    env = env_in(spec, mode)
    env.reset()
    timestep = env.step(ABOVE_GOAL)  # the third dimension counts: not in the goal
    assert env.last_decision.outcome == "arrived" and timestep.reward == 0.0
    np.testing.assert_allclose(timestep.observation["tip"], tip, atol=0.01)
    env.reset()
    timestep = env.step(AT_GOAL)
    decision = env.last_decision
    assert decision.outcome == "goal" and timestep.last()
    assert timestep.reward == 1.0 and timestep.discount == 0.0
    assert inside(timestep.observation["tip"])
    assert inside(reach(decision.final_qpos[spec.state_qpos]))
    assert not inside(reach(decision.qpos[-2][spec.state_qpos]))
    if mode == "dynamic":
        motors = [spec.model.actuator(n).id for n in ("yaw_motor", "pitch_motor", "elbow_motor", "wrist_motor")]
        assert np.all(env.physics.data.ctrl[motors] == 0.0)


# (targets from upright, what the motion runs into): pillar_a by its name pattern, the
# shelf by its geom group, the floor by its name.
INTO = [((-35.5, 90, 0, 0), "pillar_a"), ((-153.4, 60, 30, 0), "shelf"), ((0, 90, 60, 0), "floor")]


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_runs_into_obstacles_named_patterned_and_grouped(spec, mode):
    env = env_in(spec, mode)
    for targets, obstacle in INTO:
        env.reset()
        env.step(np.array(targets) * DEG)
        decision = env.last_decision
        assert decision.outcome == "collision", targets
        assert obstacle in names(spec.model, decision.contacts)
        assert env.physics.data.ncon == 0  # backed off to a contact-free state


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_random_decisions_run_and_are_deterministic(spec, mode):
    def rollout():
        env = env_in(spec, mode, seed=1)
        rng = np.random.default_rng(1)
        env.reset()
        out = []
        for _ in range(6):
            timestep = env.step(rng.uniform(spec.action.low, spec.action.high))
            assert timestep.observation["tip"].shape == (3,)
            if env.last_decision is not None:
                out.append((env.last_decision.outcome, env.last_decision.qpos))
        return out

    first, again = rollout(), rollout()
    assert [o for o, _ in first] == [o for o, _ in again]
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(first, again))


def test_a_body_can_be_the_reaching_point(tmp_path):
    hand = reach(AT_GOAL, "hand")
    text = TASK.read_text().replace('model = "robot.xml"', f'model = "{EXAMPLE / "robot.xml"}"')
    text = text.replace('geom = "fingertip"', 'body = "hand"')
    text = text.replace("low = [0.45, 0.24, 0.24]", f"low = {(hand - 0.03).tolist()}")
    text = text.replace("high = [0.57, 0.35, 0.34]", f"high = {(hand + 0.03).tolist()}")
    path = tmp_path / "hand.toml"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = rrcc.load(path, seed=0)
    assert env.task_spec.point_kind == "body" and env.task_spec.point_name == "hand"
    env.reset()
    np.testing.assert_allclose(env.physics.point_position(), reach(np.zeros(4), "hand"), atol=1e-12)
    timestep = env.step(AT_GOAL)
    assert env.last_decision.outcome == "goal" and timestep.reward == 1.0
    assert np.all(np.abs(timestep.observation["tip"] - hand) <= 0.03)


# --- a real robot: dm_control's Kinova Jaco, loaded where dm_control is installed ------------


def test_the_jaco_task_loads_the_arm_in_place_with_our_scene_added():
    import dm_control

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = taskfile.load("jaco")
    installed = Path(dm_control.__file__).resolve().parent / "third_party" / "kinova" / "jaco_arm.xml"
    assert spec.model_path == installed  # nothing copied: the file dm_control ships
    model = spec.model
    assert model.njnt == 6 and spec.added_servos == ("joint_1", "joint_2", "joint_3")
    assert names(model, spec.obstacle_geoms) == {"scene/floor", "scene/wall"}
    assert model.nmesh == 5  # the arm's meshes, found beside its file
    assert model.nexclude == 1  # and its own <exclude>, kept


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_the_jaco_reaches_its_goal_behind_the_wall(mode):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = taskfile.load("jaco")
    env = env_in(spec, mode)
    env.reset()
    # elbow up and over the wall, the wrist down behind it (found by `rrcc check`'s reach sample)
    timestep = env.step([0.0, 4.2, 1.6])
    assert env.last_decision.outcome == "goal", env.last_decision.outcome
    tip = timestep.observation["tip"]
    assert np.all(tip >= spec.goal_low) and np.all(tip <= spec.goal_high)
    assert tip[0] < -0.26 and tip[2] < 0.35  # behind the wall and below its top


def test_a_model_in_a_missing_package_is_a_clear_error(tmp_path):
    path = tmp_path / "t.toml"
    text = (Path(__file__).resolve().parents[1] / "tasks" / "jaco.toml").read_text()
    path.write_text(text.replace("dm_control:third_party", "no_such_package_xyz:third_party"))
    with pytest.raises(
        taskfile.TaskFileError,
        match=r"\[task\] model: expected an MJCF file inside an installed "
        r"package .*no Python package 'no_such_package_xyz'",
    ):
        taskfile.load(path)
    path.write_text(text.replace("jaco_arm.xml", "jaco_leg.xml"))
    with pytest.raises(taskfile.TaskFileError, match=r"has no file 'third_party/kinova/jaco_leg.xml'"):
        taskfile.load(path)


# --- models as other packages ship them: unnamed geoms, unnamed keyframes ----------------

SHIPPED = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <geom type="plane" size="1 1 0.1"/>
    <body name="table" pos="0.5 0 0.2">
      <geom type="box" size="0.2 0.2 0.01"/>
      <geom name="top" type="box" pos="0 0 0.02" size="0.1 0.1 0.01"/>
      <geom type="box" pos="0.1 0 0.05" size="0.02 0.02 0.02"/>
      <body name="leg" pos="0 0 -0.1"><geom type="box" size="0.02 0.02 0.1"/></body>
    </body>
    <body name="arm" pos="0 0 0.5">
      <joint name="j1" type="hinge" axis="0 0 1" range="-3 3"/>
      <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
      <body pos="0.2 0 0"><joint name="j2" type="hinge" axis="0 0 1" range="-3 3"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/><site name="tip" pos="0.2 0 0"/></body>
    </body>
  </worldbody>
  <keyframe><key qpos="0.5 -0.25"/></keyframe>
</mujoco>"""
SHIPPED_TASK = """
[task]
model = "shipped.xml"
[state]
joints = ["j1", "j2"]
grid = 4
[action]
joints = ["j1", "j2"]
cells = 4
[goal]
site = "tip"
low = [-0.1, 0.3]
high = [0.1, 0.4]
[initial]
{initial}
[obstacles]
{obstacles}
[motion]
speed = 1.0
"""


def _shipped(tmp_path: Path, obstacles: str = 'geoms = "table/geom#2"', initial: str = "") -> taskfile.TaskSpec:
    (tmp_path / "shipped.xml").write_text(SHIPPED)
    path = tmp_path / "shipped.toml"
    path.write_text(SHIPPED_TASK.format(obstacles=obstacles, initial=initial))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return taskfile.load(path)


def test_unnamed_geoms_are_named_as_rrcc_prints_them(tmp_path):
    spec = _shipped(tmp_path)
    model = spec.model
    labels = [labelling.geom_label(model, g) for g in range(model.ngeom)]
    assert labels == [
        "world/geom#0",
        "table/geom#0",
        "top",
        "table/geom#2",
        "leg/geom#0",
        "arm/geom#0",
        "body#4/geom#0",
    ]
    # the task file takes the label it prints: the table's geom #2, counted from 0 over all its geoms
    assert spec.obstacle_geoms.tolist() == [3]
    assert model.geom_pos[3].tolist() == [0.1, 0.0, 0.05]
    # patterns over labels, and the same labels in the pictures and the recordings' scene
    assert _shipped(tmp_path, 'geoms = ["table/*"]').obstacle_geoms.tolist() == [1, 3]
    outlines = geometry.scene_outlines(spec)
    assert set(outlines["obstacles"]) == {"table/geom#2"}
    with pytest.raises(rrcc.TaskFileError, match=r"\[obstacles\] geoms: expected names, body/geom#k labels"):
        _shipped(tmp_path, 'geoms = ["table/geom#7"]')


def test_bodies_select_their_geoms_and_those_of_the_bodies_they_carry(tmp_path):
    spec = _shipped(tmp_path, 'bodies = ["table"]')
    assert spec.obstacle_geoms.tolist() == [1, 2, 3, 4]  # the table's three and its leg's
    assert _shipped(tmp_path, 'bodies = "le*"').obstacle_geoms.tolist() == [4]
    # a body the robot moves gives no obstacle: robot geoms never are
    assert _shipped(tmp_path, 'bodies = ["table", "arm"]').obstacle_geoms.tolist() == [1, 2, 3, 4]
    with pytest.raises(rrcc.TaskFileError, match=r"\[obstacles\] bodies: expected names or patterns of bodies"):
        _shipped(tmp_path, 'bodies = ["chair"]')


@pytest.mark.parametrize("keyframe", ["0", '"0"'])
def test_an_unnamed_keyframe_is_chosen_by_its_index(tmp_path, keyframe):
    spec = _shipped(tmp_path, initial=f"keyframe = {keyframe}")
    np.testing.assert_array_equal(spec.initial_qpos, [0.5, -0.25])
    with pytest.raises(
        rrcc.TaskFileError,
        match=r"\[initial\] keyframe: expected the name or index \(0 to 0\) of a keyframe of the model "
        r"\(it has #0 unnamed\), found 1",
    ):
        _shipped(tmp_path, initial="keyframe = 1")
