"""`rrcc check` and the checks run at load, each on a small inline MJCF robot made to fail it."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pytest

import rrcc
from rrcc import cli
from rrcc.env import check, names, reach, servos, taskfile
from rrcc.env.environment import DecisionEnvironment
from rrcc.env.physics import Physics
from rrcc.env.task import Reach as ReachTask
from rrcc.runs.train import REACH_SAMPLES, REACH_STARTS

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "reacher3d" / "task.toml"

# A planar two-link arm about z: links of 0.3 m along x at zero, the tip site at x = 0.6.
ROBOT = """
<mujoco>
  <compiler angle="radian"/>
  <option timestep="{timestep}" gravity="0 0 0"/>
  <worldbody>
    <geom name="wall" type="box" pos="{wall}" size="0.05 0.1 0.05" contype="{wall_contype}"
          conaffinity="{wall_contype}"/>
    <body name="upper">
      <joint name="j1" type="hinge" axis="0 0 1" range="-3 3" armature="{armature}"/>
      <geom name="link_1" type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.3"
            contype="{link_contype}" conaffinity="{link_contype}"/>
      <body name="fore" pos="0.3 0 0">
        <joint name="j2" type="hinge" axis="0 0 1" range="-3 3" armature="{armature}"/>
        <inertial pos="0.15 0 0" mass="0.3" diaginertia="0.0001 0.002 0.002"/>
        <geom name="link_2" type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
        <geom type="sphere" pos="0.3 0 0" size="0.01"/>
        <site name="tip" pos="0.3 0 0"/>
      </body>
    </body>
  </worldbody>
  {actuators}
</mujoco>
"""
TASK = """
[task]
model = "robot.xml"
{gains}
[state]
joints = ["j1", "j2"]
grid = 10
[action]
joints = ["j1", "j2"]
cells = 10
[goal]
site = "tip"
low = {goal_low}
high = {goal_high}
[initial]
qpos = {{ j1 = {j1}, j2 = 0.0 }}
[obstacles]
geoms = ["wall"]
[motion]
mode = "{mode}"
speed = 3.0
max_steps = 1000
"""
FAR = "-0.45 -0.3 0"  # the wall, out of the way of the start and of the goal
DEFAULTS = dict(
    timestep=0.002,
    wall=FAR,
    wall_contype=1,
    link_contype=1,
    armature=0.01,
    actuators="",
    gains="",
    goal_low="[-0.1, 0.45]",
    goal_high="[0.1, 0.65]",
    j1=0.0,
    mode="kinematic",
)


def write(tmp_path: Path, **changes) -> Path:
    """The two-link robot and its task file with ``changes``; the task file's path."""
    values = {**DEFAULTS, **changes}
    (tmp_path / "robot.xml").write_text(ROBOT.format(**values))
    path = tmp_path / "task.toml"
    path.write_text(TASK.format(**values))
    return path


def load(path: Path) -> taskfile.TaskSpec:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return taskfile.load(path)


def findings(spec, **kwargs) -> list[check.Finding]:
    return check.run(
        spec,
        DecisionEnvironment(spec, seed=0),
        samples=kwargs.pop("samples", 500),
        decisions=kwargs.pop("decisions", 30),
        **kwargs,
    )


def messages(found, level) -> str:
    return "\n".join(f.message for f in found if f.level == level)


def test_a_good_task_passes_every_check(tmp_path):
    spec = load(write(tmp_path))
    found = findings(spec)
    assert [f.level for f in found] == ["ok"] * 5, check.report(spec, found)
    assert [f.topic for f in found] == ["start", "contacts", "servos", "reach", "decisions"]


def test_a_start_in_collision_is_refused_at_load_naming_the_pair_and_depth(tmp_path):
    # The wall's top face at y = +0.008 and link_2's underside at y = -0.02: 2.8 cm deep.
    path = write(tmp_path, wall="0.45 -0.092 0")
    with pytest.raises(
        rrcc.TaskFileError,
        match=r"task.toml: \[initial\]: the initial state is in collision: "
        r"link_2 touches wall, 2\.8 cm deep",
    ):
        rrcc.load(path)
    spec = load(path)  # the task file itself is fine; using it is not
    found = check.start_findings(spec)
    assert [f.level for f in found] == ["error"]


def test_a_start_inside_the_goal_is_refused(tmp_path):
    path = write(tmp_path, j1=math.pi / 2)  # tip at (0, 0.6): inside the goal box
    with pytest.raises(
        rrcc.TaskFileError,
        match=r"the reaching point site 'tip' starts at \(0\.000, 0\.600, "
        r"0\.000\), inside the goal box",
    ):
        rrcc.load(path)


def test_training_refuses_a_start_in_collision_before_writing_anything(tmp_path, capsys):
    path = write(tmp_path, wall="0.45 -0.092 0")
    out = tmp_path / "run"
    assert cli.main(["train", str(path), "--seeds", "1", "--decisions", "10", "--window", "10", "--out", str(out)]) == 2
    assert "link_2 touches wall" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("link_contype", [0, 1])
def test_a_link_that_can_touch_nothing_is_named(tmp_path, link_contype):
    # The wall across link_1's sweep to j1 = pi/2 (x -0.05..0.05, y 0.05..0.25), clear of link_2's.
    spec = load(write(tmp_path, link_contype=link_contype, wall="0 0.15 0"))
    found = check.contact_findings(spec)
    env = DecisionEnvironment(spec, seed=0)
    env.reset()
    env.step([math.pi / 2, 0.0])
    if link_contype:
        assert [f.level for f in found] == ["ok"]
        assert env.last_decision.outcome == "collision"
        assert check.contact_labels(spec.model, env.last_decision.contacts, spec.robot_geoms) == ["link_1 - wall"]
    else:
        assert messages(found, "warn") == (
            "robot body upper has no geom that can touch anything (link_1: contype/conaffinity 0/0): "
            "it passes through every obstacle"
        )
        assert env.last_decision.outcome == "goal"  # and it did: straight through the wall


def test_an_obstacle_nothing_can_touch_is_named(tmp_path):
    spec = load(write(tmp_path, wall_contype=0))
    found = messages(check.contact_findings(spec), "warn").splitlines()
    assert (
        "1 obstacle can be touched by no robot geom (contype/conaffinity 0/0, exclusions, parent-child): wall" in found
    )
    # and the links, adjacent to each other, now have nothing to touch either: one line for both bodies
    assert found[0] == (
        "2 robot bodies have no geom that can touch anything (3 geoms, contype/conaffinity 1/1): "
        "they pass through every obstacle: upper, fore"
    )
    assert len(found) == 2


def test_a_goal_beyond_the_reach_sphere_is_a_proven_error(tmp_path):
    spec = load(write(tmp_path, goal_low="[1.0, 1.0]", goal_high="[1.2, 1.2]"))
    found = findings(spec)
    reach = [f for f in found if f.topic == "reach"]
    # the links are 0.3 + 0.3 from joint j1 at the origin; the box's nearest corner is sqrt(2) m away
    assert reach[0].level == "error"
    assert reach[0].message == (
        "the goal box [1.000, 1.000]..[1.200, 1.200] cannot be reached: the goal box is "
        f"{math.sqrt(2):.3g} m from joint 'j1' at (0.000, 0.000, 0.000), beyond the 0.6 m site 'tip' can be "
        "from it (the links from there, and any slide's travel)"
    )
    assert "decisions" not in [f.topic for f in found]  # not worth running


def test_a_goal_just_inside_the_reach_sphere_is_not_called_unreachable(tmp_path):
    # 0.59 m out along x: only the straight arm gets there, which random poses never hit
    spec = load(write(tmp_path, goal_low="[0.59, -0.005]", goal_high="[0.62, 0.005]"))
    found = check.reach_findings(spec, 200, np.random.default_rng(0))
    assert found[0].level in ("ok", "warn")


def test_a_3d_goal_off_the_plane_of_a_planar_arm_is_unreachable(tmp_path):
    spec = load(write(tmp_path, goal_low="[-0.1, 0.45, 0.2]", goal_high="[0.1, 0.65, 0.3]"))
    found = check.reach_findings(spec, 300, np.random.default_rng(0))
    assert found[0].level == "error"
    assert "stays in the plane at 0 m along it, which misses the goal box" in found[0].message


UNSTABLE = '<actuator><position joint="j1" kp="{kp}" kv="0"/><position joint="j2" kp="{kp}" kv="0"/></actuator>'


def test_an_unstable_servo_of_the_model_is_an_error_in_dynamic_mode(tmp_path):
    spec = load(write(tmp_path, actuators=UNSTABLE.format(kp=1e5), mode="dynamic", armature=0.0))
    found = check.servo_findings(spec)
    assert found[0].level == "error"
    assert found[0].message.startswith("unstable servo at timestep 0.002 s: one step grows errors by ")
    kinematic = check.servo_findings(spec.with_motion(mode="kinematic"))
    assert kinematic[0].level == "warn" and "(unused in kinematic motion)" in kinematic[0].message


def test_unstable_gains_in_the_task_file_are_refused(tmp_path):
    path = write(tmp_path, gains="servo_kp = 100000\nservo_kv = 0", mode="dynamic", armature=0.0)
    with pytest.raises(
        rrcc.TaskFileError,
        match=r"\[task\] servo_kp/servo_kv: expected gains stable at the "
        r"timestep 0.002 s, found kp=100000, kv=0: unstable servo",
    ):
        taskfile.load(path)


@pytest.mark.parametrize("integrator", ["Euler", "implicitfast"])
def test_the_stability_estimate_matches_what_mujoco_does(integrator, tmp_path, monkeypatch):
    """Just below the kp where the estimate crosses 1 MuJoCo settles; just above it blows up."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the working folder

    def model(kp):
        return mujoco.MjModel.from_xml_string(f"""
<mujoco><option timestep="0.01" gravity="0 0 0" integrator="{integrator}"/><worldbody><body>
<joint name="j" type="hinge" axis="0 0 1" damping="0.001" armature="0.0005"/>
<geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" mass="0.05"/></body></worldbody>
<actuator><position joint="j" kp="{kp}" kv="0.02"/></actuator></mujoco>""")

    def radius(kp):
        m = model(kp)
        return servos.assess(m, m.qpos0, np.array([0]), *servos.gains_of(m, np.array([0]))).radius

    lo, hi = 1.0, 1e4  # bisect for radius = 1
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if radius(mid) < 1 else (lo, mid)
    for kp, blows_up in ((0.95 * lo, False), (1.05 * lo, True)):
        m = model(kp)
        data = mujoco.MjData(m)
        data.qpos[0] = 0.1
        for _ in range(3000):
            mujoco.mj_step(m, data)
        assert (data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0) == blows_up, kp


def test_derived_gains_follow_the_inertia_and_say_so_once_in_dynamic_mode(tmp_path):
    path = write(tmp_path, mode="dynamic")
    with pytest.warns(
        UserWarning,
        match=r"gains from the joint-space inertia at the initial pose for 50 rad/s "
        r"\(0.1/timestep\), damping ratio 1",
    ) as record:
        spec = taskfile.load(path)
    assert len(record) == 1
    # j2 alone: its body's inertia about z, 0.3 kg at 0.15 m (parallel axes), and the armature
    inertia_j2 = 0.002 + 0.3 * 0.15**2 + 0.01
    kp, kv = servos.gains_of(spec.model, spec.servos)
    assert kp[1] == pytest.approx(inertia_j2 * 50.0**2, rel=1e-9)
    assert kv[1] == pytest.approx(2 * inertia_j2 * 50.0, rel=1e-9)
    env = DecisionEnvironment(spec, seed=0)
    env.reset()
    env.step([0.5, -0.5])
    assert env.last_decision.outcome == "arrived"
    np.testing.assert_allclose(env.physics.data.qpos, [0.5, -0.5], atol=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # kinematic: the servos are never used, nothing to say
        taskfile.load(write(tmp_path, mode="kinematic"))


def test_a_typo_is_an_unknown_key_with_the_nearest_valid_one(tmp_path):
    path = write(tmp_path)
    path.write_text(path.read_text().replace("grid = 10", "grids = 10"))
    with pytest.raises(rrcc.TaskFileError, match=r"\[state\]: unknown key 'grids' \(value 10\); did you mean 'grid'\?"):
        taskfile.load(path)
    path.write_text(path.read_text().replace("grids = 10", "grid = 10").replace("max_steps", "max_step"))
    with pytest.raises(rrcc.TaskFileError, match=r"\[motion\]: unknown key 'max_step' .*did you mean 'max_steps'"):
        taskfile.load(path)


def test_contacts_mujoco_makes_are_ones_can_touch_allows():
    spec = load(EXAMPLE)
    model = spec.model
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(400):
        data.qpos[spec.action_qpos] = rng.uniform(spec.action.low, spec.action.high)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        seen |= {(int(c.geom[0]), int(c.geom[1])) for c in data.contact[: data.ncon]}
    assert len(seen) > 5
    assert all(check.can_touch(model, a, b) for a, b in seen)
    assert not check.can_touch(model, model.geom("palm").id, model.geom("fingertip").id)  # one body


def test_unnamed_geoms_are_labelled_by_body_and_index(tmp_path):
    spec = load(write(tmp_path))
    labels = [names.geom_label(spec.model, g) for g in range(spec.model.ngeom)]
    assert labels == ["wall", "link_1", "link_2", "fore/geom#1"]


def test_the_command_exits_0_on_a_good_task_and_1_on_a_bad_one(tmp_path, capsys):
    good = write(tmp_path)
    assert cli.main(["check", str(good), "--samples", "300", "--decisions", "20"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1] == "0 errors, 0 warnings: ready to train"
    bad = write(tmp_path, goal_low="[1.0, 1.0]", goal_high="[1.2, 1.2]")
    assert cli.main(["check", str(bad), "--samples", "300"]) == 1
    assert "cannot be reached: the goal box is" in capsys.readouterr().out


def test_no_goal_in_the_random_decisions_is_a_loud_warning():
    spec = taskfile.load("arm3")
    found = check.decision_findings(DecisionEnvironment(spec, seed=0), 40, np.random.default_rng(0))
    assert found[0].level == "warn" and "NONE REACHED THE GOAL" in found[0].message


# --- reach: a goal behind a narrow slot ------------------------------------------

SLOT_LINKS, SLOT_LINK = 5, 0.1
SLOT_HALF_GAP, SLOT_RADIUS = 0.0105, 0.008  # a 2.1 cm slot for a 1.6 cm thick arm
SLOT_GOAL = (np.array([0.38, -0.03]), np.array([0.45, 0.03]))


def _slot_arm(tmp_path: Path) -> taskfile.TaskSpec:
    """A planar 5-link arm (0.1 m links from the origin) and a wall at x = 0.25 with a slot at
    y = 0; the goal lies beyond the wall, 0.38-0.45 m out: only a nearly straight arm threaded
    through the slot gets there."""
    half = (0.5 - SLOT_HALF_GAP) / 2  # each wall piece from the slot to y = +-0.5
    links = "".join(
        f'<body name="link_{i}" pos="{0 if i == 1 else SLOT_LINK} 0 0"><joint name="joint_{i}" range="-150 150"/>'
        f'<geom name="link_{i}" fromto="0 0 0 {SLOT_LINK} 0 0"/>'
        for i in range(1, SLOT_LINKS + 1)
    )
    (tmp_path / "slot.xml").write_text(f"""
<mujoco><compiler angle="degree"/><option timestep="0.002" gravity="0 0 0"/>
  <default><joint type="hinge" axis="0 0 1" damping="0.02" armature="0.05"/>
    <geom type="capsule" size="{SLOT_RADIUS}"/></default>
  <worldbody>
    <geom name="wall_low" type="box" pos="0.25 {-(SLOT_HALF_GAP + half)} 0" size="0.01 {half} 0.05"/>
    <geom name="wall_high" type="box" pos="0.25 {SLOT_HALF_GAP + half} 0" size="0.01 {half} 0.05"/>
    {links}<site name="tip" pos="{SLOT_LINK} 0 0"/>{"</body>" * SLOT_LINKS}
  </worldbody>
</mujoco>""")
    (tmp_path / "slot.toml").write_text(f"""
[task]
model = "slot.xml"
[state]
joints = "joint_*"
grid = 8
[action]
joints = "joint_*"
cells = 9
[goal]
site = "tip"
low = {SLOT_GOAL[0].tolist()}
high = {SLOT_GOAL[1].tolist()}
[initial]
qpos = {{ joint_1 = 1.5 }}
[obstacles]
geoms = ["wall_*"]
[motion]
mode = "kinematic"
speed = 3.0
""")
    return load(tmp_path / "slot.toml")


def _free_in_goal(model: mujoco.MjModel, qpos: np.ndarray) -> bool:
    """Raw MuJoCo, not rrcc: the tip inside the goal box and no contact at all (in this model
    every contact MuJoCo makes is one the task counts)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    tip = data.site("tip").xpos[:2]
    return bool(np.all(tip >= SLOT_GOAL[0]) and np.all(tip <= SLOT_GOAL[1]) and data.ncon == 0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_goal_behind_a_narrow_slot_random_poses_miss_is_found_by_the_search(tmp_path, seed):
    spec = _slot_arm(tmp_path)
    model = spec.model
    # The test's difficulty, independently: 2,000 uniform poses (the old check's count) by raw
    # MuJoCo put the tip in the goal a few times, never contact-free.
    rng = np.random.default_rng(seed)
    poses = rng.uniform(np.radians(-150), np.radians(150), (2000, SLOT_LINKS))
    assert not any(_free_in_goal(model, q) for q in poses)
    found = reach.search(spec, Physics.for_task(spec), np.random.default_rng(seed), samples=2000, starts=500)
    assert found.free == 0  # rrcc's random stage misses it too
    assert found.found_by == "search" and found.starts <= 60
    assert _free_in_goal(model, found.pose)
    # the same verdict for every seed, and never an error
    verdict = check.reach_findings(spec, 2000, np.random.default_rng(seed))
    assert verdict[0].level == "ok" and "a goal-directed search" in verdict[0].message


def test_a_search_that_finds_nothing_is_a_warning_and_the_decisions_still_run(tmp_path):
    # The goal box inside the wall: in reach of the arm, never contact-free, and geometry
    # cannot prove it.
    spec = load(write(tmp_path, wall="0 0.55 0", goal_low="[-0.02, 0.53]", goal_high="[0.02, 0.57]"))
    found = findings(spec, samples=200)
    reach_line = next(f for f in found if f.topic == "reach")
    assert reach_line.level == "warn"
    assert "found none from 50 starts either. Not proof that none exists" in reach_line.message
    assert "touching link_2 - wall" in reach_line.message or "fore/geom#1 - wall" in reach_line.message
    assert "decisions" in [f.topic for f in found]
    assert not [f for f in found if f.level == "error"]


def test_the_reach_sphere_is_the_sum_of_the_link_lengths(tmp_path):
    bound = reach.bound(_slot_arm(tmp_path), Physics.for_task(_slot_arm(tmp_path)))
    assert bound.joint == "joint_1"
    np.testing.assert_allclose(bound.centre, 0.0, atol=1e-12)
    assert bound.radius == pytest.approx(SLOT_LINKS * SLOT_LINK, rel=1e-12)
    np.testing.assert_allclose(np.abs(bound.axis), [0, 0, 1])


# --- dynamics: robots as they ship ------------------------------------------------

WELD = """<equality><weld {name} body1="target" body2="fore"/></equality>"""
MOCAP = (
    '<body name="target" mocap="true" pos="0.3 0 0">'
    '<geom type="sphere" size="0.01" contype="0" conaffinity="0"/></body>'
)


def _welded(tmp_path: Path, name: str = "", motion: str = "") -> taskfile.TaskSpec:
    """The two-link arm, dynamic, its forearm welded to a mocap body where it starts (as
    metaworld's Sawyer and gymnasium-robotics' Fetch weld their hands)."""
    path = write(tmp_path, mode="dynamic", actuators=WELD.format(name=name))
    model = tmp_path / "robot.xml"
    model.write_text(model.read_text().replace("<worldbody>", "<worldbody>" + MOCAP))
    path.write_text(path.read_text() + motion)
    return load(path)


def test_a_weld_to_a_mocap_body_is_named_and_switching_it_off_frees_the_motions(tmp_path):
    welded = _welded(tmp_path)
    found = check.dynamics_findings(welded)
    assert found[0].level == "warn"
    assert found[0].message.startswith(
        "equality#0 (weld of mocap body 'target' to body 'fore') holds what the action joints move"
    )
    assert found[0].message.endswith('to switch it off: [motion] disable_equality = ["equality#0"]')
    timeouts = check.decision_findings(DecisionEnvironment(welded, seed=0), 10, np.random.default_rng(0))
    assert "10 of 10 decisions (100%) hit the step cap" in messages(timeouts, "warn")

    free = _welded(tmp_path, motion='disable_equality = ["equality#0"]\n')
    assert free.disabled_equality == ("equality#0",) and free.model.eq_active0[0] == 0
    env = DecisionEnvironment(free, seed=0)
    env.reset()
    assert env.physics.data.eq_active[0] == 0  # every reset starts with it off
    outcomes = []
    rng = np.random.default_rng(0)
    for _ in range(10):
        env.step(free.action.centre_of(rng.integers(0, free.action.cells)))
        outcomes.append(env.last_decision.outcome if env.last_decision else "reset")
    assert "timeout" not in outcomes and "arrived" in outcomes
    assert [f.level for f in check.dynamics_findings(free)] == ["ok"]
    assert "switched off by [motion] disable_equality: equality#0" in check.dynamics_findings(free)[0].message


def test_a_named_weld_is_named_and_switched_off_by_its_name_or_a_pattern(tmp_path):
    named = _welded(tmp_path, name='name="grip"')
    assert check.dynamics_findings(named)[0].message.startswith("grip (weld of mocap body 'target' to body 'fore')")
    assert _welded(tmp_path, name='name="grip"', motion='disable_equality = "gr*"\n').disabled_equality == ("grip",)
    with pytest.raises(rrcc.TaskFileError, match=r"\[motion\] disable_equality: expected names or equality#k labels"):
        _welded(tmp_path, name='name="grip"', motion='disable_equality = ["equality#3"]\n')


# Two finger joints on the forearm, coupled to each other by a joint equality and a fixed
# tendon, as dm_control's manipulator couples its hand: they move with the arm and resist
# no action joint. A coupling of the elbow j2 to a finger does.
FINGERS = (
    '<body name="finger" pos="0.3 0 0"><joint name="f1" type="hinge" axis="0 0 1" range="-1 1"/>'
    '<geom type="sphere" size="0.005" mass="0.01" contype="0" conaffinity="0"/>'
    '<body name="tip2" pos="0.02 0 0"><joint name="f2" type="hinge" axis="0 0 1" range="-1 1"/>'
    '<geom type="sphere" size="0.005" mass="0.01" contype="0" conaffinity="0"/></body></body>'
)
COUPLED = """<tendon><fixed name="{tendon}"><joint joint="{a}" coef="1"/><joint joint="f2" coef="-1"/></fixed></tendon>
<equality><joint joint1="{a}" joint2="f2"/><tendon name="couple" tendon1="{tendon}"/></equality>"""


def _coupled(tmp_path: Path, joint: str) -> taskfile.TaskSpec:
    path = write(tmp_path, mode="dynamic", actuators=COUPLED.format(tendon="pair", a=joint))
    model = tmp_path / "robot.xml"
    model.write_text(model.read_text().replace('<site name="tip"', FINGERS + '<site name="tip"'))
    return load(path)


def test_a_coupling_of_the_hands_own_joints_is_not_named_one_of_an_action_joint_is(tmp_path):
    hand = check.dynamics_findings(_coupled(tmp_path, "f1"))
    assert [f.level for f in hand] == ["ok"], hand
    elbow = check.dynamics_findings(_coupled(tmp_path, "j2"))
    assert [f.message.split(" holds")[0] for f in elbow if f.level == "warn"] == [
        "equality#0 (joint coupling of 'j2' to 'f2')",
        "couple (a tendon constraint)",
    ]


def test_weld_findings_are_for_dynamic_mode_only(tmp_path):
    assert check.dynamics_findings(_welded(tmp_path).with_motion(mode="kinematic")) == []


# A planar arm in the vertical x-z plane: shoulder and elbow are action joints (servos added),
# the wrist has no actuator and falls under gravity.
HANGING = """
<mujoco><compiler angle="radian"/><option timestep="0.002"/>
  <default><joint type="hinge" axis="0 1 0" damping="0.05" armature="0.01"/>
    <geom type="capsule" size="0.02" mass="0.3"/></default>
  <worldbody>
    <geom name="floor" type="plane" pos="0 0 -1" size="2 2 0.1"/>
    <body name="upper"><joint name="shoulder" range="-3 3"/><geom fromto="0 0 0 0.3 0 0"/>
      <body name="fore" pos="0.3 0 0"><joint name="elbow" range="-3 3"/><geom fromto="0 0 0 0.3 0 0"/>
        <body name="hand" pos="0.3 0 0"><joint name="wrist" range="-3 3"/><geom fromto="0 0 0 0.1 0 0"/>
          <site name="tip" pos="0.1 0 0"/></body></body></body>
  </worldbody>
</mujoco>"""
HANGING_TASK = """
[task]
model = "hanging.xml"
[state]
joints = ["shoulder", "elbow"]
grid = 6
[action]
joints = ["shoulder", "elbow"]
cells = 6
[goal]
site = "tip"
low = [0.3, -0.1, -0.5]
high = [0.5, 0.1, -0.3]
[obstacles]
geoms = ["floor"]
[motion]
mode = "dynamic"
speed = 2.0
max_steps = 500
"""


def _hanging(tmp_path: Path, motion: str = "") -> taskfile.TaskSpec:
    (tmp_path / "hanging.xml").write_text(HANGING)
    (tmp_path / "hanging.toml").write_text(HANGING_TASK + motion)
    return load(tmp_path / "hanging.toml")


def test_a_joint_without_an_actuator_that_moves_at_rest_is_named(tmp_path):
    found = check.dynamics_findings(_hanging(tmp_path))
    moved = [f.message for f in found if "that no actuator holds" in f.message]
    assert len(moved) == 1 and all(f.level == "warn" for f in found)
    assert "1 joint that no actuator holds moves more than [motion] tolerance 0.01: wrist " in moved[0]
    assert "keep them still with [motion] hold = [JOINT, ...] or gravcomp = true" in moved[0]
    # the independent account: at the horizontal start gravity pulls the wrist's 0.3 kg, centred
    # 0.05 m out, with 0.3 * 9.81 * 0.05 N m about its axis, and no actuator pushes back
    spec = _hanging(tmp_path)
    data = mujoco.MjData(spec.model)
    mujoco.mj_forward(spec.model, data)
    wrist = spec.model.joint("wrist")
    assert abs(data.qfrc_bias[wrist.dofadr[0]]) == pytest.approx(0.3 * 9.81 * 0.05, rel=1e-6)
    assert wrist.id not in spec.model.actuator_trnid[:, 0]


@pytest.mark.parametrize("motion", ['hold = ["wrist"]\n', "gravcomp = true\n"])
def test_holding_or_compensating_gravity_keeps_the_joint_still(tmp_path, motion):
    spec = _hanging(tmp_path, motion)
    found = check.dynamics_findings(spec)
    assert not [f for f in found if "that no actuator holds" in f.message], found
    physics = Physics.for_task(spec)
    ReachTask(spec, random=0).initialize_episode(physics)
    for _ in range(500):
        mujoco.mj_step(physics.model.ptr, physics.data.ptr)
    assert abs(physics.data.ptr.joint("wrist").qpos[0]) < spec.motion.tolerance
    if "hold" in motion:
        assert spec.held_joints == ("wrist",) and "held by [motion] hold: wrist" in found[-1].message
    else:
        assert [f.level for f in found] == ["ok"], found
        assert spec.gravcomp and spec.model.ngravcomp == 3  # the three bodies the action joints move


def test_hold_refuses_action_joints(tmp_path):
    with pytest.raises(rrcc.TaskFileError, match=r"\[motion\] hold: expected joints that are not action joints"):
        _hanging(tmp_path, 'hold = ["elbow"]\n')


# --- what check prints ------------------------------------------------------------


def test_a_servo_without_damping_prints_kv_0(tmp_path):
    spec = load(write(tmp_path, actuators=UNSTABLE.format(kp=10)))
    kv = servos.gains_of(spec.model, spec.servos)[1]
    assert not np.signbit(kv).any()
    assert ", kv 0;" in check.servo_findings(spec)[0].message


def test_a_visual_copy_beside_a_colliding_geom_is_counted_not_warned(tmp_path):
    # fore has link_2 (colliding) and an unnamed sphere: made visual-only, it is a copy
    path = write(tmp_path)
    model = tmp_path / "robot.xml"
    model.write_text(
        model.read_text().replace('<geom type="sphere"', '<geom type="sphere" contype="0" conaffinity="0"')
    )
    found = check.contact_findings(load(path))
    assert [f.level for f in found] == ["ok"]
    assert found[0].message.endswith("(1 visual-only geom beside colliding ones on their bodies)")


def test_a_share_of_timeouts_that_matters_is_a_warning_saying_why(tmp_path):
    path = write(tmp_path)
    path.write_text(path.read_text().replace("max_steps = 1000", "max_steps = 60"))  # 0.36 rad at most
    spec = load(path)
    found = check.decision_findings(DecisionEnvironment(spec, seed=0), 20, np.random.default_rng(0))
    warned = [f.message for f in found if "hit the step cap" in f.message]
    timeouts = int(re.search(r"timeout (\d+)", found[0].message).group(1))
    assert timeouts >= 2 and len(warned) == 1
    assert warned[0].startswith(f"{timeouts} of 20 decisions ({100 * timeouts / 20:.0f}%) hit the step cap")
    assert f"{timeouts} of them longer than that at [motion] speed" in warned[0]


def test_the_report_is_titled_by_the_task_description(tmp_path):
    path = write(tmp_path)
    path.write_text(path.read_text().replace('model = "robot.xml"', 'model = "robot.xml"\ndescription = "two links"'))
    spec = load(path)
    assert check.report(spec, []).splitlines()[0].startswith(f"two links ({path}): 2-D state")


def test_the_added_servos_are_noted_when_a_command_switches_to_dynamic_motion(tmp_path, capsys):
    path = write(tmp_path)  # kinematic in the file: nothing said at load
    assert cli.main(["demo", str(path), "--decisions", "1"]) == 0
    assert "added position servos" not in capsys.readouterr().err
    assert cli.main(["demo", str(path), "--decisions", "1", "--motion", "dynamic"]) == 0
    assert "rrcc: note: " in capsys.readouterr().err


def test_the_models_own_servo_on_another_joint_holds_it_where_the_task_starts_it(tmp_path):
    servo = '<actuator><position name="wrist_servo" joint="wrist" kp="50" kv="1"/></actuator>'
    (tmp_path / "hanging.xml").write_text(HANGING.replace("</worldbody>", "</worldbody>" + servo))
    (tmp_path / "hanging.toml").write_text(
        HANGING_TASK.replace("[obstacles]", "[initial]\nqpos = { wrist = 0.5 }\n[obstacles]")
    )
    spec = load(tmp_path / "hanging.toml")
    assert spec.other_servos.tolist() == [spec.model.actuator("wrist_servo").id]
    env = DecisionEnvironment(spec, seed=0)
    env.reset()
    assert env.physics.data.ctrl[spec.other_servos].tolist() == [0.5]  # not 0: it would swing the wrist there
    env.step([0.2, -0.2])
    # 50 N m/rad against the hand's 0.15 N m of weight: it sags by some 0.003 rad, not 0.5
    assert abs(env.physics.data.qpos[spec.model.joint("wrist").qposadr[0]] - 0.5) < 0.01


@pytest.mark.parametrize(
    "changes, level, said",
    [
        ({}, None, None),  # the default goal: reachable, no word
        # the goal box inside the wall: the search finds no contact-free pose, and cannot prove it
        (
            dict(wall="0 0.55 0", goal_low="[-0.02, 0.53]", goal_high="[0.02, 0.57]"),
            "WARNING",
            "0 of 200 random poses|none of them contact-free.*found none from 16 starts either. Not proof",
        ),
        # beyond the links' reach: proven, an error line (train still trains)
        (dict(goal_low="[1.0, 1.0]", goal_high="[1.2, 1.2]"), "ERROR", "cannot be reached: the goal box is"),
    ],
)
def test_train_warns_of_a_goal_the_reach_test_finds_no_way_to_and_trains_anyway(tmp_path, capfd, changes, level, said):
    path = write(tmp_path, **changes)
    out = tmp_path / "run"
    assert cli.main(["train", str(path), "--seeds", "1", "--decisions", "20", "--window", "10", "--out", str(out)]) == 0
    assert (out / "summary.json").is_file()  # trained
    err = capfd.readouterr().err
    loud = [line for line in err.splitlines() if line.startswith(("rrcc: WARNING", "rrcc: ERROR"))]
    if level is None:
        assert loud == []
        return
    # one line, check's own verdict (check.reach_findings on train's budget), naming the task file
    expected = check.reach_findings(load(path), REACH_SAMPLES, np.random.default_rng(0), starts=REACH_STARTS)
    assert len(loud) == 1 and loud[0].startswith(f"rrcc: {level}: {path}: {expected[0].message}. Training anyway")
    assert re.search(said, loud[0])
