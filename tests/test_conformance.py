"""The same invariants over every bundled task file (after dm_control's suite_test)."""

from __future__ import annotations

import dataclasses
import unittest

import dm_env
import mujoco
import numpy as np
import planar
import pytest
from dm_env import test_utils

import rrcc
from rrcc import resources
from rrcc.env import kernels, taskfile
from rrcc.env.environment import OUTCOMES, DecisionEnvironment
from rrcc.env.task import control_environment

TASKS = ["arm3", "arm4", "arm8", "arm16", "arm32", "rod_maze"]  # the planar tasks; jaco has tests/test_own_robot.py,
# jaco_table and manipulator tests/test_real_arms.py


def test_the_bundled_tasks():
    assert resources.bundled_tasks() == [
        "arm16",
        "arm3",
        "arm32",
        "arm4",
        "arm8",
        "jaco",
        "jaco_table",
        "manipulator",
        "rod_maze",
    ]


def _joint_limits(spec: taskfile.TaskSpec) -> tuple[np.ndarray, np.ndarray]:
    ranges = np.array([spec.model.joint(name).range for name in spec.action.names])
    return ranges[:, 0], ranges[:, 1]


@pytest.mark.parametrize("name", TASKS)
def test_specs_and_observations_conform(name):
    env = rrcc.load(name, seed=0)
    spec = env.task_spec
    n = spec.state.ndim
    observation_spec = env.observation_spec()
    assert set(observation_spec) == {"position", "velocity", "tip"}
    assert {k: v.shape for k, v in observation_spec.items()} == {"position": (n,), "velocity": (n,), "tip": (3,)}
    assert all(v.dtype == np.float64 for v in observation_spec.values())
    action_spec = env.action_spec()
    assert action_spec.shape == (spec.action.ndim,) and action_spec.dtype == np.float64
    low, high = _joint_limits(spec)  # the bundled tasks act over the joints' whole range
    np.testing.assert_array_equal(action_spec.minimum, low)
    np.testing.assert_array_equal(action_spec.maximum, high)
    rng = np.random.default_rng(0)
    timestep = env.reset()
    assert timestep.first()
    for _ in range(25):
        for key, value in timestep.observation.items():
            observation_spec[key].validate(value)
        timestep = env.step(rng.uniform(action_spec.minimum, action_spec.maximum))
        decision = env.last_decision
        if decision is not None:
            assert decision.outcome in OUTCOMES
            extra = 1 if decision.outcome == "collision" else 0
            assert decision.qpos.shape == (decision.steps + 1 + extra, spec.model.nq)
            np.testing.assert_array_equal(decision.final_qpos[spec.state_qpos], timestep.observation["position"])
            assert (decision.outcome == "goal") == timestep.last()
            assert timestep.reward == (1.0 if decision.outcome == "goal" else 0.0)


class _DmEnvContract(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own contract tests, on a task truncated after 10 decisions so that the
    longer action sequence also crosses LAST -> FIRST."""

    __test__ = False  # run below, once per task, not collected on its own
    task = "arm3"

    def make_object_under_test(self):
        spec = dataclasses.replace(taskfile.load(self.task), max_decisions=10)
        return DecisionEnvironment(spec, seed=0)

    def make_action_sequence(self):
        box = self.environment.task_spec.action
        rng = np.random.default_rng(0)
        for _ in range(40):
            yield rng.uniform(box.low, box.high)


CONTRACT = [name for name in dir(_DmEnvContract) if name.startswith("test_")]


@pytest.mark.parametrize("check", CONTRACT)
@pytest.mark.parametrize("name", TASKS)
def test_dm_env_contract(name, check):
    case = _DmEnvContract(check)
    case.task = name
    result = unittest.TestResult()
    case.run(result)
    assert result.testsRun == 1 and result.wasSuccessful(), [e for _, e in result.failures + result.errors]


@pytest.mark.parametrize("name", TASKS)
def test_same_seed_same_decisions(name):
    def rollout():
        env = rrcc.load(name, seed=3)
        rng = np.random.default_rng(3)
        box = env.task_spec.action
        env.reset()
        rows = []
        for _ in range(15):
            timestep = env.step(rng.uniform(box.low, box.high))
            rows.append(env.last_decision.qpos if env.last_decision else timestep.observation["position"])
        return rows

    first, again = rollout(), rollout()
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))


def _names(model: mujoco.MjModel, kind: mujoco.mjtObj, count: int, start: int = 0) -> list[str]:
    return [mujoco.mj_id2name(model, kind, i) or "" for i in range(start, count)]


@pytest.mark.parametrize("name", TASKS)
def test_every_model_element_is_named(name):
    model = taskfile.load(name).model
    geoms = _names(model, mujoco.mjtObj.mjOBJ_GEOM, model.ngeom)
    bodies = _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody, start=1)  # 0 is the world
    joints = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    actuators = _names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu)
    sites = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
    for kind, names in [("geom", geoms), ("body", bodies), ("joint", joints), ("actuator", actuators), ("site", sites)]:
        assert all(names), f"{name}: an unnamed {kind}"
    assert {"wall_left", "wall_right", "wall_bottom", "wall_top", "goal"} <= set(geoms)
    if name.startswith("arm"):
        links = int(name[3:])
        expected = [f"obstacle_{i}" for i in (1, 2)] + [f"link_{i}" for i in range(1, links + 1)]
        assert set(expected) <= set(geoms)
        assert joints == [f"joint_{i}" for i in range(1, links + 1)]
        assert actuators == [f"servo_{i}" for i in range(1, links + 1)]
        assert sites == ["tip"]
        assert {f"link_{i}" for i in range(1, links + 1)} <= set(bodies)
    else:
        assert {f"obstacle_{i}" for i in range(1, 5)} | {"rod"} <= set(geoms)
        assert joints == ["joint_x", "joint_y", "joint_theta"]
        assert actuators == ["servo_x", "servo_y", "servo_theta"]
        assert sites == ["centre"] and bodies == ["rod"]


@pytest.mark.parametrize("name", TASKS)
def test_obstacles_and_robot_geoms_are_resolved(name):
    spec = taskfile.load(name)
    model = spec.model
    obstacles = {model.geom(g).name for g in spec.obstacle_geoms}
    robot = {model.geom(g).name for g in spec.robot_geoms}
    assert obstacles == {
        g for g in _names(model, mujoco.mjtObj.mjOBJ_GEOM, model.ngeom) if g.startswith(("wall_", "obstacle_"))
    }
    assert robot == ({"rod"} if name == "rod_maze" else {f"link_{i}" for i in range(1, int(name[3:]) + 1)})
    assert spec.added_servos == ()


def _goal_state(name: str) -> np.ndarray:
    """State-joint positions that put the reaching point at the goal's centre."""
    if name == "rod_maze":
        return np.array([0.85, 0.65, 0.5 * np.pi])  # upright: clear of obstacle 1 below
    return planar.goal_configuration(int(name[3:]))


@pytest.mark.parametrize("name", TASKS)
def test_goal_state_is_contact_free_with_the_point_in_the_goal(name):
    spec = taskfile.load(name)
    q = _goal_state(name)
    data = mujoco.MjData(spec.model)
    data.qpos[spec.state_qpos] = q
    mujoco.mj_kinematics(spec.model, data)
    mujoco.mj_collision(spec.model, data)
    assert data.ncon == 0
    points = planar.rod_points(*q) if name == "rod_maze" else planar.arm_points(q)
    point = q[:2] if name == "rod_maze" else points[-1]
    obstacles = planar.ROD_OBSTACLES if name == "rod_maze" else planar.ARM_OBSTACLES
    assert planar.chain_clearance(points, obstacles) > 0
    assert planar.in_box(point, planar.ROD_GOAL if name == "rod_maze" else planar.ARM_GOAL)


@pytest.mark.parametrize("name", TASKS)
def test_control_environment_steps_and_terminates_in_the_goal(name):
    spec = taskfile.load(name)
    env = control_environment(spec, seed=0)
    assert set(env.observation_spec()) == {"position", "velocity", "tip"}
    timestep = env.reset()
    np.testing.assert_array_equal(timestep.observation["position"], spec.initial_qpos[spec.state_qpos])
    hold = spec.initial_qpos[spec.action_qpos]
    for _ in range(5):  # holding the initial state: nothing happens, nothing ends
        timestep = env.step(hold)
        assert timestep.mid() and timestep.reward == 0.0 and timestep.discount == 1.0
    np.testing.assert_allclose(timestep.observation["position"], hold, atol=1e-6)
    q = _goal_state(name)
    with env.physics.reset_context():
        env.physics.data.qpos[spec.state_qpos] = q
        env.physics.data.ctrl[spec.servos] = q
    timestep = env.step(q)
    assert timestep.last() and timestep.reward == 1.0 and timestep.discount == 0.0
    np.testing.assert_allclose(
        timestep.observation["tip"][:2], q[:2] if name == "rod_maze" else planar.arm_points(q)[-1], atol=1e-3
    )
    assert env.step(q).first()  # dm_env: the step after LAST starts a new episode


@pytest.mark.parametrize("name", TASKS)
def test_control_environment_is_a_dm_env(name):
    env = control_environment(taskfile.load(name), seed=0)
    assert isinstance(env, dm_env.Environment)
    action_spec = env.action_spec()
    low, high = _joint_limits(taskfile.load(name))
    np.testing.assert_array_equal(action_spec.minimum, low)
    np.testing.assert_array_equal(action_spec.maximum, high)
    rng = np.random.default_rng(1)
    env.reset()
    target = rng.uniform(low, high)
    for _ in range(3):
        timestep = env.step(target)
        for key, value in timestep.observation.items():
            env.observation_spec()[key].validate(value)


def test_truncation_after_max_decisions_keeps_discount_one(tmp_path):
    task = tmp_path / "short.toml"
    text = (resources.bundled_dir("tasks") / "arm3.toml").read_text()
    task.write_text(text.replace("max_decisions = 500", "max_decisions = 3"))
    env = DecisionEnvironment(taskfile.load(task), seed=0)
    env.reset()
    hold = env.task_spec.initial_qpos[env.task_spec.action_qpos]
    steps = [env.step(hold) for _ in range(3)]
    assert [s.step_type for s in steps] == [dm_env.StepType.MID] * 2 + [dm_env.StepType.LAST]
    assert steps[-1].discount == 1.0 and steps[-1].reward == 0.0
    assert env.step(hold).first()


@pytest.mark.parametrize("name", TASKS)
def test_the_compiled_kernels_read_mujocos_contacts_as_its_bindings_do(name):
    """rrcc.env.kernels reads ncon and the contacts' geoms from MjData's memory at offsets
    it found itself: on this task's model, at random states, they must be MuJoCo's."""
    assert kernels.available()  # this MuJoCo release: else every decision runs the Python loop
    spec = taskfile.load(name)
    model, data = spec.model, mujoco.MjData(spec.model)
    mj = kernels.handles(model, data, data.site_xpos[0])
    rng = np.random.default_rng(0)
    low, high = _joint_limits(spec)
    counts = []
    for _ in range(200):
        data.qpos[spec.action_qpos] = rng.uniform(low, high)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        assert kernels.contact_count(mj) == data.ncon
        pairs = [(kernels.contact_geom(mj, i, 0), kernels.contact_geom(mj, i, 1)) for i in range(data.ncon)]
        assert pairs == [tuple(g) for g in data.contact.geom.tolist()]
        counts.append(data.ncon)
    assert min(counts) == 0 and max(counts) >= 3  # states with none and with several


def test_the_environment_says_how_each_decision_ends_the_episode(tmp_path):
    """``Decision.reached`` and ``episode_end`` (what the loop and the gym wrapper ask) agree
    with the TimeStep by dm_env's rules and with the goal box by coordinates: a decision
    reached the goal only with the tip inside it (a collision's back-off may leave it
    there too: its way back is not tested for the goal), and an episode ends only by the
    goal (discount 0) or by its time limit (discount 1, after max_decisions)."""
    task = tmp_path / "near.toml"  # arm3 with a goal box where random decisions go now and then
    text = (resources.bundled_dir("tasks") / "arm3.toml").read_text()
    text = text.replace("low = [0.3, 0.8]", "low = [0.45, 0.2]").replace("high = [0.5, 0.9]", "high = [0.75, 0.42]")
    task.write_text(text.replace("max_decisions = 500", "max_decisions = 8"))
    spec = taskfile.load(task)
    env = DecisionEnvironment(spec, seed=0)
    rng, box, goal = np.random.default_rng(3), spec.action, ((0.45, 0.2), (0.75, 0.42))
    env.reset()
    ends = {"goal": 0, "truncated": 0, None: 0}
    for _ in range(300):
        timestep = env.step(rng.uniform(box.low, box.high))
        decision = env.last_decision
        if decision is None:  # the step after a LAST step starts a new episode
            assert timestep.first() and env.episode_end is None
            continue
        inside = planar.in_box(timestep.observation["tip"], goal)
        assert decision.reached <= inside
        assert decision.reached or not inside or decision.outcome == "collision"
        expected = None if timestep.mid() else "goal" if timestep.discount == 0.0 else "truncated"
        assert env.episode_end == expected and timestep.reward == float(decision.reached)
        assert (expected == "truncated") == (env.decisions == 8 and not decision.reached)
        ends[env.episode_end] += 1
    assert all(ends.values()), ends
