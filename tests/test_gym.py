"""rrcc.env.gym: the decision environment behind gymnasium's API, checked on a tiny inline
task whose geometry is checked by hand, and on the bundled tasks."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
import warnings
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import rrcc.env.gym  # noqa: E402
from rrcc import resources  # noqa: E402

# A puck on two slide joints in the unit square; a box obstacle stands over
# 0.3 <= x <= 0.7, 0 <= y <= 0.7. From (0.1, 0.1) the straight line to the goal
# (x, y >= 0.8) crosses it; up to (0.1, 0.9) and then right to (0.9, 0.9) does not
# (the puck's radius 0.02 clears the obstacle's top at 0.7 and its left side at 0.3).
PUCK_XML = """
<mujoco model="puck">
  <option timestep="0.002"/>
  <worldbody>
    <geom name="obstacle" type="box" pos="0.5 0.35 0" size="0.2 0.35 0.05"/>
    <body name="puck">
      <joint name="x" type="slide" axis="1 0 0" range="0 1"/>
      <joint name="y" type="slide" axis="0 1 0" range="0 1"/>
      <geom name="disc" type="sphere" size="0.02" mass="1"/>
      <site name="centre"/>
    </body>
  </worldbody>
</mujoco>
"""
# The state box is the joints' limits, [0, 1]^2; the action box differs from it.
PUCK_TOML = """
[task]
model = "puck.xml"
max_decisions = 3
[state]
joints = ["x", "y"]
grid = 10
[action]
joints = ["x", "y"]
low = [0.05, 0.1]
high = [0.95, 0.9]
cells = 10
[goal]
site = "centre"
low = [0.8, 0.8]
high = [1.0, 1.0]
[initial]
qpos = { x = 0.1, y = 0.1 }
[obstacles]
geoms = ["obstacle"]
[motion]
mode = "kinematic"
speed = 5.0
"""


def puck(tmp_path, **extra) -> rrcc.env.gym.DecisionEnv:
    """The puck task; ``extra`` adds keys to [initial] (say jitter)."""
    (tmp_path / "puck.xml").write_text(PUCK_XML)
    text = PUCK_TOML.replace("[initial]\n", "[initial]\n" + "".join(f"{k} = {v}\n" for k, v in extra.items()))
    (tmp_path / "puck.toml").write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rrcc adds the servos the puck has none of, and says so
        return rrcc.env.gym.make(tmp_path / "puck.toml", seed=0)


def test_check_env_passes_on_the_puck(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*render modes.*")  # no gymnasium spec: made directly
        check_env(puck(tmp_path), skip_render_check=True)


@pytest.mark.parametrize("name", resources.bundled_tasks())
def test_check_env_passes_on_every_bundled_task(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*render modes.*")
        check_env(rrcc.env.gym.make(name, seed=0), skip_render_check=True)


def test_the_action_corners_map_to_the_action_box_corners(tmp_path):
    env = puck(tmp_path)
    corners = {
        (-1, -1): (0.05, 0.1),
        (-1, 1): (0.05, 0.9),
        (1, -1): (0.95, 0.1),
        (1, 1): (0.95, 0.9),
        (0, 0): (0.5, 0.5),
    }
    for action, targets in corners.items():
        np.testing.assert_allclose(env.targets_of(np.array(action, dtype=np.float32)), targets, rtol=0, atol=1e-15)
    # The box's ends exactly, not one rounding past them (rrcc refuses targets outside).
    assert env.targets_of(np.ones(2)).tolist() == [0.95, 0.9]
    assert env.targets_of(-np.ones(2)).tolist() == [0.05, 0.1]
    np.testing.assert_array_equal(env.targets_of(np.array([3.0, -7.0])), [0.95, 0.1])  # clipped


def test_the_arm8_corners_are_its_joint_limits():
    env = rrcc.env.gym.make("arm8", seed=0)
    limit = 0.75 * np.pi  # +-135 degrees, every joint (models/arm8.xml)
    signs = np.array([1, -1, 1, 1, -1, -1, 1, -1])
    np.testing.assert_allclose(env.targets_of(signs), signs * limit, rtol=1e-12)


def test_the_known_path_reaches_the_goal_with_reward_one(tmp_path):
    env = puck(tmp_path)
    observation, info = env.reset(seed=0)
    np.testing.assert_allclose(observation, [-0.8, -0.8], atol=1e-7)  # 2 * 0.1 - 1
    assert info == {"decisions": 0}
    # Up to (0.1, 0.9): x = 0.1 is (0.1 - 0.05) / 0.9 of the way along the action box.
    observation, reward, terminated, truncated, info = env.step(np.array([-8 / 9, 1.0]))
    assert (reward, terminated, truncated, info) == (0.0, False, False, {"outcome": "arrived", "decisions": 1})
    np.testing.assert_allclose(observation, [-0.8, 0.8], atol=1e-6)
    observation, reward, terminated, truncated, info = env.step(np.array([8 / 9, 1.0]))  # to (0.9, 0.9)
    assert (reward, terminated, truncated, info) == (1.0, True, False, {"outcome": "goal", "decisions": 2})
    x = (observation[0] + 1) / 2  # the motion stops on entering the goal, one 0.01 step past x = 0.8
    assert 0.8 <= x <= 0.81 + 1e-6
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(2))


def test_the_straight_line_to_the_goal_collides(tmp_path):
    env = puck(tmp_path)
    env.reset(seed=0)
    observation, reward, terminated, truncated, info = env.step(np.ones(2))
    assert (reward, terminated, truncated, info["outcome"]) == (0.0, False, False, "collision")
    x, _ = (observation + 1) / 2
    assert x + 0.02 < 0.3 + 1e-6  # put back clear of the obstacle's left side


def test_an_episode_is_truncated_at_max_decisions(tmp_path):
    env = puck(tmp_path)
    env.reset(seed=0)
    for i, action in enumerate([[-8 / 9, 1.0], [-8 / 9, -1.0], [-8 / 9, 1.0]], start=1):
        _, reward, terminated, truncated, info = env.step(np.array(action))
        assert (reward, terminated, truncated, info["decisions"]) == (0.0, False, i == 3, i)
    observation, info = env.reset()
    assert info["decisions"] == 0
    np.testing.assert_allclose(observation, [-0.8, -0.8], atol=1e-7)


def test_observations_are_the_scaled_positions_inside_the_bounds():
    env = rrcc.env.gym.make("rod_maze", seed=0)
    box = env.decision_env.task_spec.state
    observation, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        assert observation.dtype == np.float32 and env.observation_space.contains(observation)
        position = env.decision_env.physics.data.qpos[env.decision_env.task_spec.state_qpos]
        expected = [2 * (p - lo) / (hi - lo) - 1 for p, lo, hi in zip(position, box.low, box.high)]
        np.testing.assert_allclose(observation, expected, atol=1e-6)
        observation, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, size=3))
        if terminated or truncated:
            observation, _ = env.reset()


def test_reset_seed_draws_the_jitter(tmp_path):
    env = puck(tmp_path, jitter=0.05)
    first = [env.reset(seed=s)[0] for s in (1, 2, 1, 2**40)]
    np.testing.assert_array_equal(first[0], first[2])
    assert not np.array_equal(first[0], first[1]) and not np.array_equal(first[0], first[3])
    assert all(np.all(np.abs((o + 1) / 2 - 0.1) <= 0.05 + 1e-6) for o in first)


def test_rrcc_imports_without_gymnasium_and_rrcc_gym_names_the_extra():
    code = (
        "import sys; sys.modules['gymnasium'] = None\n"
        "import rrcc, rrcc.env.environment\n"
        "try:\n    import rrcc.env.gym\nexcept ImportError as err:\n    print(err)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "rrcc[gym]" in out and "gymnasium" in out


def test_importing_rrcc_does_not_import_gymnasium():
    code = "import sys, rrcc, rrcc.env.environment; print('gymnasium' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


# --- gymnasium ids ----------------------------------------------------------------

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"
# What a peer's script runs: gymnasium alone, the environment named by its id.
PEER_SCRIPT = """
import sys, gymnasium
import numpy as np
env = gymnasium.make(sys.argv[1], **dict(a.split("=", 1) for a in sys.argv[2:]))
observation, _ = env.reset(seed=3)
step = env.step(np.linspace(-1, 1, env.action_space.shape[0], dtype=np.float32))
print(env.spec.id, observation.tolist(), step[0].tolist(), step[1], step[4]["outcome"])
"""


def _peer(*args: str, prelude: str = "", env: dict | None = None) -> list[str]:
    code = prelude + PEER_SCRIPT
    run = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr
    return run.stdout.split(" ", 1)


def _direct(task) -> str:
    """What ``PEER_SCRIPT`` prints after its id, from ``rrcc.env.gym.make`` in this process."""
    env = rrcc.env.gym.make(task)
    observation, _ = env.reset(seed=3)
    step = env.step(np.linspace(-1, 1, env.action_space.shape[0], dtype=np.float32))
    return f"{observation.tolist()} {step[0].tolist()} {step[1]} {step[4]['outcome']}\n"


def test_the_pyproject_entry_point_is_register_envs():
    table = tomllib.loads(PYPROJECT.read_text())["project"]["entry-points"]["gymnasium.envs"]
    assert table == {"rrcc": "rrcc.env.gym:register_envs"}
    point = metadata.EntryPoint(name="rrcc", value=table["rrcc"], group="gymnasium.envs")
    assert point.load() is rrcc.env.gym.register_envs


def test_every_bundled_task_is_registered_and_a_task_file_through_a_kwarg(tmp_path):
    rrcc.env.gym.register_envs()  # again: changes nothing
    for task in resources.bundled_tasks():
        assert gymnasium.spec(f"rrcc/{task}-v0").kwargs == {"task": task}
    puck(tmp_path)  # writes puck.toml
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rrcc adds the servos the puck has none of
        env = gymnasium.make("rrcc/Task-v0", task=str(tmp_path / "puck.toml"))
    assert env.unwrapped.decision_env.task_spec.name == "puck"
    with pytest.raises(ValueError, match="expected task= a task file path"):
        gymnasium.make("rrcc/Task-v0")


def test_a_script_that_imports_only_gymnasium_makes_the_tasks_by_id(tmp_path):
    """gymnasium 1.x imports the module an id names before ``module:`` (``make`` then builds it)."""
    assert _peer("rrcc.env.gym:rrcc/arm8-v0") == ["rrcc/arm8-v0", _direct("arm8")]
    puck(tmp_path)
    task = f"task={tmp_path / 'puck.toml'}"
    assert _peer("rrcc.env.gym:rrcc/Task-v0", task) == ["rrcc/Task-v0", _direct(tmp_path / "puck.toml")]


def test_gymnasiums_plugin_loader_registers_the_tasks_from_the_entry_point(tmp_path):
    """The ``gymnasium.envs`` entry point as installed metadata (a dist-info made from this
    pyproject.toml, not the one installed here), loaded as gymnasium 0.26-0.29 did at import:
    then ``gymnasium.make("rrcc/arm8-v0")`` with no import of rrcc in the script."""
    table = tomllib.loads(PYPROJECT.read_text())["project"]["entry-points"]["gymnasium.envs"]
    info = tmp_path / "rrcc_entry_point-0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: rrcc-entry-point\nVersion: 0\n")
    (info / "entry_points.txt").write_text("[gymnasium.envs]\n" + "".join(f"{k} = {v}\n" for k, v in table.items()))
    loader = (
        "from importlib.metadata import entry_points\n"
        "import gymnasium\n"
        "for plugin in entry_points(group='gymnasium.envs'):\n"
        "    with gymnasium.envs.registration.namespace(plugin.name):\n"
        "        plugin.load()()\n"
    )
    environ = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    assert _peer("rrcc/arm8-v0", prelude=loader, env=environ) == ["rrcc/arm8-v0", _direct("arm8")]
