"""The scan model of kinematic motions (rrcc.env.scan) prunes what the task never counts and
changes no decision: compiled motions that scan give the Python reference's decisions."""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest

from rrcc import DecisionEnvironment
from rrcc.env import kernels, scan, taskfile

# An arm with everything the scan model prunes: a floor that collides but is no obstacle;
# a crate resting in the table it stands on (two obstacles in contact: MuJoCo's own filter
# lets that pair through at every step), in a tree no joint of the task moves (it sleeps);
# a fixed base; a look-only sphere; and two hinges that the task never moves (joint_3,
# joint_4), so that link_2 and link_4 keep their distance: a pair the task counts (not
# neighbours) and MuJoCo tests (other welds), which never changes.
ARM = """<mujoco model="scanned">
  <compiler angle="radian"/>
  <option timestep="0.002" gravity="0 0 0"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <geom name="wall" type="box" pos="0.56 0.2 0.3" size="0.04 0.25 0.3"/>
    <geom name="table" type="box" pos="-0.4 0 0.1" size="0.2 0.2 0.1"/>
    <body name="crate" pos="-0.3 0 0.315">
      <freejoint name="crate"/>
      <geom name="crate" type="box" size="0.05 0.05 0.12"/>
    </body>
    <body name="base" pos="0 0 0.1">
      <geom name="base" type="cylinder" size="0.06 0.1"/>
      <body name="link_1" pos="0 0 0.1">
        <joint name="joint_1" axis="0 0 1" range="-3 3"/>
        <geom name="link_1" type="capsule" fromto="0 0 0 0 0 0.2" size="0.04"/>
        <geom name="link_1_look" type="sphere" size="0.07" contype="0" conaffinity="0"/>
        <body name="link_2" pos="0 0 0.2">
          <joint name="joint_2" axis="0 1 0" range="-2 2"/>
          <geom name="link_2" type="capsule" fromto="0 0 0 0.2 0 0" size="0.03"/>
          <body name="link_3" pos="0.2 0 0">
            <joint name="joint_3" axis="0 1 0" range="-2 2"/>
            <geom name="link_3" type="capsule" fromto="0 0 0 0.1 0 0" size="0.025"/>
            <body name="link_4" pos="0.1 0 0">
              <joint name="joint_4" axis="0 0 1" range="-2 2"/>
              <geom name="link_4" type="capsule" fromto="0 0 0 0.1 0 0" size="0.02"/>
              <body name="link_5" pos="0.1 0 0">
                <joint name="joint_5" axis="0 1 0" range="-2.5 2.5"/>
                <geom name="link_5" type="capsule" fromto="0 0 0 0.25 0 0" size="0.02"/>
                <site name="tip" pos="0.25 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""

TASK = """[task]
model = "arm.xml"
max_decisions = 40
[state]
joints = ["joint_1", "joint_2", "joint_5"]
grid = 4
[action]
joints = ["joint_1", "joint_2", "joint_5"]
cells = 4
[goal]
site = "tip"
low = [0.3, -0.1, 0.1]
high = [0.45, 0.1, 0.3]
[initial]
qpos = { joint_2 = -1.0, joint_3 = 0.3, joint_4 = 0.2 }
[obstacles]
geoms = ["wall", "table", "crate"]
[motion]
mode = "kinematic"
speed = 5.0
max_steps = 400
"""


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> taskfile.TaskSpec:
    folder = tmp_path_factory.mktemp("scanned")
    (folder / "arm.xml").write_text(ARM)
    (folder / "task.toml").write_text(TASK)
    return taskfile.load(folder / "task.toml")


def _geom(spec: taskfile.TaskSpec, name: str) -> int:
    return mujoco.mj_name2id(spec.model, mujoco.mjtObj.mjOBJ_GEOM, name)


def test_the_scan_tests_only_the_counted_pairs_that_can_change(spec):
    found = scan.for_task(spec)
    assert found is not None and scan.for_task(spec) is found  # built once per task
    g = functools.partial(_geom, spec)
    model = spec.model
    data = mujoco.MjData(model)
    data.qpos[:] = spec.initial_qpos
    mujoco.mj_forward(model, data)
    touching = {tuple(sorted(pair)) for pair in data.contact.geom[: data.ncon].tolist()}
    assert touching == {tuple(sorted(pair)) for pair in ((g("crate"), g("table")), (g("base"), g("link_1")))}
    assert spec.collision_pairs[g("link_2"), g("link_4")]  # counted: not neighbours ...
    assert not found.pairs[g("link_2"), g("link_4")]  # ... but no joint of the task moves them apart
    assert found.pairs[g("link_5"), g("wall")] and found.pairs[g("link_5"), g("crate")]
    assert found.pairs[g("link_5"), g("link_2")]  # joint_5 moves link_5 relative to link_2
    assert not found.pairs.any(axis=1)[[g("floor"), g("base"), g("link_1_look")]].any()
    assert not found.pairs[g("crate"), g("table")]
    # MuJoCo's own filter in the scan model: neither the floor nor two obstacles nor the rigid pair
    for a, b in [("floor", "link_5"), ("crate", "table"), ("link_2", "link_4"), ("base", "link_2")]:
        ca, cb = g(a), g(b)
        types, affinities = found.model.geom_contype, found.model.geom_conaffinity
        assert not (types[ca] & affinities[cb] or types[cb] & affinities[ca]), (a, b)
    data = scan.new_data(found)
    crate_tree = found.model.body_treeid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "crate")]
    assert data.tree_asleep[crate_tree] >= 0  # asleep: mj_kinematics skips it
    assert data.tree_asleep[found.model.body_treeid[found.model.geom_bodyid[g("link_5")]]] < 0


def test_scanning_motions_give_the_reference_loops_decisions(spec):
    compiled, reference = DecisionEnvironment(spec, seed=0), DecisionEnvironment(spec, seed=0, compiled=False)
    assert compiled.scans and compiled.compiled and not reference.compiled
    rng = np.random.default_rng(2)
    box, outcomes, floor, hits = spec.action, {}, 0, []
    compiled.reset(), reference.reset()
    for _ in range(300):  # chained, as an agent takes them, through resets after the goal
        targets = rng.uniform(box.low, box.high)
        a, b = compiled.step(targets), reference.step(targets)
        assert a.step_type == b.step_type and a.reward == b.reward and compiled.episode_end == reference.episode_end
        one, other = compiled.last_decision, reference.last_decision
        assert (one is None) == (other is None)
        if one is not None:
            assert (one.outcome, one.steps) == (other.outcome, other.steps)
            assert np.array_equal(one.qpos, other.qpos) and np.array_equal(one.contacts, other.contacts)
            outcomes[one.outcome] = outcomes.get(one.outcome, 0) + 1
            hits.append(one.contacts)
        for field in ("qpos", "qvel", "ctrl", "xpos", "geom_xpos"):
            assert np.array_equal(getattr(compiled.physics.data, field), getattr(reference.physics.data, field))
        assert compiled.physics.data.ncon == reference.physics.data.ncon
        floor += _geom(spec, "floor") in reference.physics.data.contact.geom[: reference.physics.data.ncon]
    assert {"goal", "collision", "arrived"} <= outcomes.keys() and floor > 0, (outcomes, floor)
    hit = {spec.model.geom(int(g)).name for g in np.concatenate(hits).ravel()}
    assert {"crate", "table", "wall"} <= hit, hit


def test_a_motion_from_a_state_the_scan_does_not_hold_is_not_scanned(spec):
    compiled, reference = DecisionEnvironment(spec, seed=0), DecisionEnvironment(spec, seed=0, compiled=False)
    targets = np.array([0.5, -0.6, 1.2])
    for env in (compiled, reference):
        env.reset()
        with env.physics.reset_context():
            env.physics.named.data.qpos["joint_3"] = -1.2  # a joint the task never moves, moved
    assert not kernels._scan_holds(compiled._motion, compiled.physics.data.qpos)
    compiled.step(targets), reference.step(targets)
    one, other = compiled.last_decision, reference.last_decision
    assert (one.outcome, one.steps) == (other.outcome, other.steps) and np.array_equal(one.qpos, other.qpos)


def test_the_paper_tasks_have_nothing_to_prune():
    for name in ("arm8", "rod_maze"):
        assert scan.for_task(taskfile.load(name)) is None
        assert not DecisionEnvironment(taskfile.load(name)).scans
