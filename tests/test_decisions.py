"""Decisions (macro-motions) on the arm, checked against closed-form geometry."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import planar
import pytest

from rrcc import DecisionEnvironment, cli, resources
from rrcc.env import taskfile
from rrcc.env.environment import UnstablePhysics

MODES = ["kinematic", "dynamic"]
DEG = np.pi / 180
INITIAL8 = np.array([-135, 0, 0, 0, 0, 0, 0, 0]) * DEG


@functools.cache
def _spec(name: str) -> taskfile.TaskSpec:
    return taskfile.load(name)


def make_env(name: str = "arm8", mode: str = "kinematic", **motion) -> DecisionEnvironment:
    """The bundled task with its motion settings changed."""
    spec = _spec(name)
    motion = dataclasses.replace(spec.motion, mode=mode, **motion)
    return DecisionEnvironment(dataclasses.replace(spec, motion=motion), seed=0)


def place(env: DecisionEnvironment, q) -> None:
    """Start a new episode and put the arm at rest at relative angles q, servos holding it."""
    env.reset()
    physics, spec = env.physics, env.task_spec
    with physics.reset_context():
        for i, angle in enumerate(q, start=1):
            physics.named.data.qpos[f"joint_{i}"] = angle
        physics.data.ctrl[spec.servos] = physics.data.qpos[spec.action_qpos]


def state(env: DecisionEnvironment) -> np.ndarray:
    return env.physics.data.qpos[env.task_spec.action_qpos].copy()


def contact_names(env: DecisionEnvironment) -> set[tuple[str, str]]:
    model = env.physics.model
    return {tuple(sorted((model.id2name(a, "geom"), model.id2name(b, "geom")))) for a, b in env.last_decision.contacts}


def first_contact_fraction(start, end, clearance, resolution=1500) -> float:
    """The fraction of the straight joint-space line start-end at which the closed-form
    clearance first goes negative."""
    for t in np.linspace(0.0, 1.0, resolution + 1):
        if clearance(planar.arm_points(start + t * (end - start))) < 0:
            return float(t)
    return np.inf


def obstacle_2_clearance(points) -> float:
    return planar.chain_clearance(points, {"obstacle_2": planar.ARM_OBSTACLES["obstacle_2"]})


def free(q) -> bool:
    points = planar.arm_points(q)
    return planar.chain_clearance(points, planar.ARM_OBSTACLES) > 0 and planar.self_clearance(points) > 0


# Link 2 onwards swings clockwise from pointing down-left to up-left, through obstacle 2
# (which it first touches near -181 deg) to a free pose beyond it.
ACROSS_START = INITIAL8
ACROSS_END = INITIAL8 + np.array([0, -90, 0, 0, 0, 0, 0, 0]) * DEG


@functools.cache
def across_contact_fraction() -> float:
    return first_contact_fraction(ACROSS_START, ACROSS_END, obstacle_2_clearance)


def test_the_motion_across_obstacle_2_is_known_to_cross_it():
    assert free(ACROSS_START) and free(ACROSS_END)
    t = across_contact_fraction()
    assert 0.3 < t < 0.7


@pytest.mark.parametrize("mode", MODES)
def test_motion_across_obstacle_2_ends_in_collision_before_it(mode):
    env = make_env(mode=mode)
    place(env, ACROSS_START)
    timestep = env.step(ACROSS_END)
    decision = env.last_decision
    assert decision.outcome == "collision"
    assert timestep.reward == 0.0 and timestep.discount == 1.0 and timestep.mid()
    assert {b for _, b in contact_names(env)} == {"obstacle_2"}
    assert env.physics.data.ncon == 0  # where it rests is contact-free (MuJoCo) ...
    rest = state(env)
    assert free(rest)  # ... and by closed-form geometry
    t_contact = across_contact_fraction()
    t_rest = (rest[1] - ACROSS_START[1]) / (ACROSS_END[1] - ACROSS_START[1])
    assert 0.0 < t_rest < t_contact  # on the near side: it never went through
    if mode == "kinematic":  # the contact was found at the first step past the crossing
        steps = decision.steps
        n = int(np.ceil(90 * DEG / env.task_spec.joint_step[1]))
        assert (steps - 1) / n < t_contact <= steps / n + 1e-3


@pytest.mark.parametrize("mode", MODES)
def test_folding_the_arm_onto_itself_is_a_self_collision(mode):
    env = make_env(mode=mode)
    start = np.array([100.6, 0, 0, 0, 100, 0, 0, 0]) * DEG  # up, then bent left: clear of all
    folded = np.array([100.6, 0, 0, 0, 100, 135, 135, 135]) * DEG
    assert free(start) and planar.self_clearance(planar.arm_points(folded)) < 0
    place(env, start)
    env.step(folded)
    assert env.last_decision.outcome == "collision"
    spec, model = env.task_spec, env.physics.model
    for a, b in env.last_decision.contacts:
        assert a in spec.robot_geoms and b in spec.robot_geoms
        i, j = sorted(int(model.id2name(g, "geom").split("_")[1]) for g in (a, b))
        assert j - i >= 2  # links that are not neighbours
    rest = state(env)
    assert env.physics.data.ncon == 0 and planar.self_clearance(planar.arm_points(rest)) > 0


# The tip rises through the goal's lower edge: the second half of the arm turns from
# 200.6 deg (tip below the goal) towards 169.4 deg (tip at the goal's centre).
BELOW_GOAL = np.array([100.6, 0, 0, 0, 100, 0, 0, 0]) * DEG
AT_GOAL = planar.goal_configuration(8)


@pytest.mark.parametrize("mode", MODES)
def test_reaching_the_goal_gives_reward_one_then_resets(mode):
    env = make_env(mode=mode)
    assert not planar.in_box(planar.arm_points(BELOW_GOAL)[-1], planar.ARM_GOAL)
    assert planar.in_box(planar.arm_points(AT_GOAL)[-1], planar.ARM_GOAL)
    place(env, BELOW_GOAL)
    timestep = env.step(AT_GOAL)
    decision = env.last_decision
    assert decision.outcome == "goal"
    assert timestep.last() and timestep.reward == 1.0 and timestep.discount == 0.0
    q = decision.final_qpos[env.task_spec.action_qpos]
    tip = planar.arm_points(q)[-1]
    assert planar.in_box(tip, planar.ARM_GOAL)
    np.testing.assert_allclose(timestep.observation["tip"][:2], tip, atol=1e-9)
    before = decision.qpos[-2][env.task_spec.action_qpos]  # the motion stops on entering
    assert not planar.in_box(planar.arm_points(before)[-1], planar.ARM_GOAL)
    after = env.step(BELOW_GOAL)
    assert after.first() and env.last_decision is None and env.decisions == 0
    np.testing.assert_array_equal(after.observation["position"], INITIAL8)


@pytest.mark.parametrize("mode", MODES)
def test_free_motion_arrives_at_the_targets(mode):
    env = make_env(mode=mode)
    targets = np.array([-120, -60, 10, 20, -30, 0, 40, 30]) * DEG
    line = [INITIAL8 + t * (targets - INITIAL8) for t in np.linspace(0, 1, 200)]
    assert all(free(q) for q in line)
    place(env, INITIAL8)
    timestep = env.step(targets)
    decision = env.last_decision
    assert decision.outcome == "arrived"
    motion = env.task_spec.motion
    if mode == "kinematic":
        np.testing.assert_allclose(state(env), targets, atol=1e-12)
        assert decision.steps == int(np.ceil(np.max(np.abs(targets - INITIAL8)) / env.task_spec.joint_step[0]))
        # every row is on the straight line, no joint moving more than one step's worth
        path = decision.qpos[:, env.task_spec.action_qpos]
        assert np.max(np.abs(np.diff(path, axis=0))) <= env.task_spec.joint_step[0] + 1e-12
    else:
        assert np.max(np.abs(state(env) - targets)) <= motion.tolerance
        assert np.max(np.abs(timestep.observation["velocity"])) <= motion.settle_velocity
    assert timestep.mid() and timestep.reward == 0.0


# (start, targets, expected outcome, what the motion touches): none marginal.
FIXED_MOTIONS = [
    (INITIAL8, np.array([-120, -60, 10, 20, -30, 0, 40, 30]) * DEG, "arrived", set()),
    (INITIAL8, INITIAL8 + np.array([0, -30, 0, 0, 0, 0, 0, 0]) * DEG, "arrived", set()),
    (ACROSS_START, ACROSS_END, "collision", {"obstacle_2"}),
    (INITIAL8, INITIAL8 + np.array([60, 0, 0, 0, 0, 0, 0, 0]) * DEG, "collision", {"wall_bottom"}),
    (
        np.array([40, 0, 0, 0, 100, 0, 0, 0]) * DEG,
        np.array([40, 0, 0, 0, 40, 0, 0, 0]) * DEG,
        "collision",
        {"wall_top"},
    ),
    (BELOW_GOAL, np.array([130, 0, 0, 0, 100, 0, 0, 0]) * DEG, "collision", {"obstacle_2"}),
    (BELOW_GOAL, np.array([40, 0, 0, 0, 100, 0, 0, 0]) * DEG, "arrived", set()),
    (BELOW_GOAL, AT_GOAL, "goal", set()),
    (BELOW_GOAL, np.array([100.6, 0, 0, 0, 100, 135, 135, 135]) * DEG, "collision", {"self"}),
]


def test_both_motion_modes_agree_on_fixed_motions():
    for start, targets, outcome, _touched in FIXED_MOTIONS:  # by closed-form geometry
        line = [start + t * (targets - start) for t in np.linspace(0, 1, 120)]
        assert free(start) and all(free(q) for q in line[:-1]) == (outcome != "collision")
    envs = {mode: make_env(mode=mode) for mode in MODES}
    for start, targets, outcome, touched in FIXED_MOTIONS:
        for mode, env in envs.items():
            place(env, start)
            env.step(targets)
            assert env.last_decision.outcome == outcome, (mode, start, targets)
            names = {b if not b.startswith("link_") else "self" for _, b in contact_names(env)}
            assert names == touched, (mode, start, targets)


@pytest.mark.parametrize("mode", MODES)
def test_same_seed_gives_bit_identical_trajectories(mode, tmp_path):
    task = tmp_path / "jittered.toml"
    text = (resources.bundled_dir("tasks") / "arm4.toml").read_text()
    task.write_text(
        text.replace("[initial]\n", "[initial]\njitter = 0.2\n").replace('mode = "kinematic"', f'mode = "{mode}"')
    )

    def rollout(seed: int) -> list[np.ndarray]:
        env = DecisionEnvironment(taskfile.load(task), seed=seed)
        rng = np.random.default_rng(0)
        box = env.task_spec.action
        out = [env.reset().observation["position"]]
        for _ in range(12):
            timestep = env.step(rng.uniform(box.low, box.high))
            out.append(env.last_decision.qpos if env.last_decision else timestep.observation["position"])
        return out

    first, again, other = rollout(7), rollout(7), rollout(8)
    assert all(a.shape == b.shape and np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert not np.array_equal(first[0], other[0])  # the seed draws the jittered start


def test_backoff_is_the_margin_back_along_the_path():
    env = make_env(collision="backoff", backoff=0.1)
    place(env, ACROSS_START)
    env.step(ACROSS_END)
    decision = env.last_decision
    k = decision.steps
    n = 50  # 90 deg in steps of pi/100
    last_free = ACROSS_START[1] + (k - 1) / n * (ACROSS_END[1] - ACROSS_START[1])
    expected = ACROSS_START.copy()
    expected[1] = last_free + 0.1  # joint 2 moved down: back off is up
    np.testing.assert_allclose(state(env), expected, atol=1e-12)
    assert decision.qpos.shape[0] == k + 2  # start, k steps, and where it was put
    np.testing.assert_allclose(decision.qpos[k - 1][env.task_spec.action_qpos][1], last_free, atol=1e-12)
    assert obstacle_2_clearance(planar.arm_points(decision.qpos[k][env.task_spec.action_qpos])) < 0


def test_backoff_is_measured_on_the_joint_that_moved_most():
    env = make_env(collision="backoff", backoff=0.1)
    end = ACROSS_START + np.array([0, -90, -45, 0, 0, 0, 0, 0]) * DEG
    place(env, ACROSS_START)
    env.step(end)
    decision = env.last_decision
    assert decision.outcome == "collision"
    last_free = decision.qpos[decision.steps - 1][env.task_spec.action_qpos]
    np.testing.assert_allclose(state(env) - last_free, [0, 0.1, 0.05, 0, 0, 0, 0, 0], atol=1e-12)


def test_stop_leaves_the_arm_at_the_last_contact_free_step():
    env = make_env(collision="stop")
    place(env, ACROSS_START)
    env.step(ACROSS_END)
    decision = env.last_decision
    k = decision.steps
    np.testing.assert_array_equal(decision.final_qpos, decision.qpos[k - 1])
    np.testing.assert_array_equal(env.physics.data.qpos, decision.qpos[k - 1])
    assert obstacle_2_clearance(planar.arm_points(state(env))) > 0
    # one more step along the same line touches the obstacle again, at once
    env.step(ACROSS_END)
    assert env.last_decision.outcome == "collision" and env.last_decision.steps == 1
    np.testing.assert_array_equal(env.physics.data.qpos, decision.qpos[k - 1])


def test_backoff_after_a_first_step_collision_goes_back_past_the_start():
    stop, backoff = make_env(collision="stop"), make_env(collision="backoff", backoff=0.1)
    place(stop, ACROSS_START)
    stop.step(ACROSS_END)
    pinned = state(stop)  # one small step from obstacle 2
    place(backoff, pinned)
    backoff.step(ACROSS_END)
    assert backoff.last_decision.outcome == "collision" and backoff.last_decision.steps == 1
    expected = pinned + np.array([0, 0.1, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(state(backoff), expected, atol=1e-12)
    assert backoff.physics.data.ncon == 0 and free(state(backoff))


def test_backoff_stops_at_the_joint_limits():
    # Joint 1 sits 0.03 rad inside its lower limit, joint 2 bent until the arm is one
    # step from the bottom wall; then joint 1 swings the arm down into the wall, and
    # backing off the full 0.1 rad would leave the action box.
    low = _spec("arm8").action.low[0]
    stop, backoff = make_env(collision="stop"), make_env(collision="backoff", backoff=0.1)
    start = INITIAL8 + np.array([0.03, 0, 0, 0, 0, 0, 0, 0])
    place(stop, start)
    stop.step(start + np.array([0, 30, 0, 0, 0, 0, 0, 0]) * DEG)
    assert contact_names(stop) == {("link_8", "wall_bottom")}
    pinned = state(stop)
    place(backoff, pinned)
    backoff.step(pinned + np.array([60, 0, 0, 0, 0, 0, 0, 0]) * DEG)
    decision = backoff.last_decision
    assert decision.outcome == "collision" and decision.steps <= 2
    expected = pinned.copy()
    expected[0] = low
    np.testing.assert_allclose(state(backoff), expected, atol=1e-12)
    assert backoff.physics.data.ncon == 0


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", resources.bundled_tasks())
def test_compiled_motions_give_the_reference_loops_decisions(name, mode):
    spec = _spec(name)
    spec = dataclasses.replace(spec, motion=dataclasses.replace(spec.motion, mode=mode))
    compiled, reference = DecisionEnvironment(spec, seed=0), DecisionEnvironment(spec, seed=0, compiled=False)
    assert compiled.compiled and not reference.compiled
    rng = np.random.default_rng(1)
    box = spec.action
    outcomes = set()
    compiled.reset(), reference.reset()
    for _ in range(150):  # chained, as an agent takes them, through resets after the goal
        targets = rng.uniform(box.low, box.high)
        a, b = compiled.step(targets), reference.step(targets)
        assert a.step_type == b.step_type and a.reward == b.reward
        one, other = compiled.last_decision, reference.last_decision
        assert (one is None) == (other is None)
        if one is not None:
            assert (one.outcome, one.steps) == (other.outcome, other.steps)
            assert one.qpos.shape == other.qpos.shape and np.array_equal(one.qpos, other.qpos)
            assert np.array_equal(one.contacts, other.contacts)
            outcomes.add(one.outcome)
        for field in ("qpos", "qvel", "ctrl", "qacc_warmstart"):
            assert np.array_equal(getattr(compiled.physics.data, field), getattr(reference.physics.data, field))
    assert "collision" in outcomes and len(outcomes) >= 2


def _two_link_task(
    folder, *, timestep: float, kp: float, kv: float = 1.0, integrator: str = "Euler"
) -> taskfile.TaskSpec:
    """A planar two-link arm with position servos, in dynamic mode: the model's timestep,
    integrator and servo gains as given."""
    (folder / "two.xml").write_text(f"""<mujoco model="two">
  <compiler angle="radian"/>
  <option timestep="{timestep}" gravity="0 0 0" integrator="{integrator}"/>
  <worldbody>
    <geom name="wall_floor" type="box" pos="0 -1 0" size="2 0.05 0.05"/>
    <body name="link_1">
      <joint name="joint_1" type="hinge" axis="0 0 1" range="-3 3" limited="true"/>
      <geom name="link_1" type="capsule" fromto="0 0 0 0.4 0 0" size="0.02" mass="1"/>
      <body name="link_2" pos="0.4 0 0">
        <joint name="joint_2" type="hinge" axis="0 0 1" range="-3 3" limited="true"/>
        <geom name="link_2" type="capsule" fromto="0 0 0 0.4 0 0" size="0.02" mass="1"/>
        <site name="tip" pos="0.4 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="servo_1" joint="joint_1" kp="{kp}" kv="{kv}"/>
    <position name="servo_2" joint="joint_2" kp="{kp}" kv="{kv}"/>
  </actuator>
</mujoco>""")
    (folder / "two.toml").write_text("""[task]
model = "two.xml"
max_decisions = 50
[state]
joints = "joint_*"
grid = 4
[action]
joints = "joint_*"
cells = 4
[goal]
site = "tip"
low = [0.45, 0.45]
high = [0.55, 0.55]
[obstacles]
geoms = ["wall_*"]
[motion]
mode = "dynamic"
speed = 5.0
max_steps = 200
""")
    return taskfile.load(folder / "two.toml")


UNSTABLE = [  # (timestep, kp, kv, integrator, what gives it away)
    (0.5, 100.0, 1.0, "Euler", "bad qacc"),  # MuJoCo resets the state to qpos0: only its warning tells
    (0.002, 1e9, 1.0, "Euler", "bad qacc"),
    (0.1, 1e4, 6.0, "implicitfast", "'joint_1' at .* outside its range"),  # no NaN: the arm flies off
]


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("timestep, kp, kv, integrator, reason", UNSTABLE)
def test_a_diverging_dynamic_motion_is_an_error_not_a_decision(
    tmp_path, timestep, kp, kv, integrator, reason, compiled
):
    spec = _two_link_task(tmp_path, timestep=timestep, kp=kp, kv=kv, integrator=integrator)
    env = DecisionEnvironment(spec, seed=0, compiled=compiled)
    env.reset()
    with pytest.raises(
        UnstablePhysics,
        match=rf"two\.toml: the dynamic motion of decision 1 diverged .*{reason}"
        rf".*timestep is {timestep:g} s",
    ):
        env.step([1.0, -1.0])
    assert env.last_decision is None  # nothing to learn from


def test_the_same_arm_with_sound_numbers_is_stable(tmp_path):
    env = DecisionEnvironment(_two_link_task(tmp_path, timestep=0.002, kp=100.0), seed=0)
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(20):
        env.step(rng.uniform(env.task_spec.action.low, env.task_spec.action.high))
        assert np.all(np.abs(env.physics.data.qpos) <= 3.05)
    assert env.last_decision.outcome in ("arrived", "collision", "goal", "timeout")


def test_training_on_an_unstable_model_stops_with_an_error_naming_it(tmp_path, capsys):
    _two_link_task(tmp_path, timestep=0.5, kp=100.0)
    code = cli.main(
        [
            "train",
            str(tmp_path / "two.toml"),
            "--out",
            str(tmp_path / "run"),
            "--seeds",
            "1",
            "--workers",
            "1",
            "--decisions",
            "50",
            "--window",
            "10",
            "--eval-episodes",
            "0",
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "two.toml: the dynamic motion of decision 1 diverged" in err and "Traceback" not in err


def _divergence_by_numpy(physics, rows: np.ndarray) -> tuple[int, int] | str | None:
    """Physics.divergence's limit and finiteness tests, as plain numpy: the first
    (row, limited joint) beyond half its range's width past a limit, row-major."""
    model, spec = physics.model.ptr, physics._spec
    names = {*spec.state.names, *spec.action.names}
    task = np.array([model.joint(j).name in names for j in range(model.njnt)])
    limited = np.flatnonzero(model.jnt_limited.astype(bool) & (model.jnt_type >= 2) & task)
    ranges = model.jnt_range[limited]
    if not (np.isfinite(rows).all() and np.isfinite(physics.data.qvel).all()):
        return "not finite"
    q = rows[:, model.jnt_qposadr[limited]]
    slack = 0.5 * (ranges[:, 1] - ranges[:, 0])
    out = np.argwhere((q < ranges[:, 0] - slack) | (q > ranges[:, 1] + slack))
    return (int(out[0][0]), int(limited[out[0][1]])) if len(out) else None


def test_divergence_finds_the_first_state_beyond_a_limit_as_numpy_does():
    env = DecisionEnvironment(taskfile.load("arm8"), seed=0)
    env.reset()
    physics, model = env.physics, env.physics.model.ptr
    rng = np.random.default_rng(0)
    for trial in range(200):
        rows = np.repeat(physics.data.qpos[None], 6, axis=0)
        for _ in range(trial % 4):  # 0 to 3 joints pushed, some far enough to count
            joint = int(rng.integers(model.njnt))
            low, high = model.jnt_range[joint]
            rows[rng.integers(6), model.jnt_qposadr[joint]] = rng.choice([low, high]) + rng.uniform(-2, 2) * (
                high - low
            )
        if trial % 50 == 49:
            rows[rng.integers(6), rng.integers(model.nq)] = rng.choice([np.nan, np.inf])
        expected = _divergence_by_numpy(physics, rows)
        found = physics.divergence(rows)
        if expected is None:
            assert found is None
        elif expected == "not finite":
            assert found == "qpos or qvel is not finite"
        else:
            row, joint = expected
            value = rows[row, model.jnt_qposadr[joint]]
            assert found.startswith(f"joint {model.joint(joint).name!r} at {value:.6g}, outside its range"), found


def test_a_passive_joint_past_its_limit_is_not_divergence_a_task_joint_is():
    # dm_control's manipulator: its fingertips (1 g, soft limits) swing past their range and come back
    # while the arm moves; the arm's joints are the task's.
    env = DecisionEnvironment(taskfile.load("manipulator"), seed=0)
    env.reset()
    physics, model = env.physics, env.physics.model.ptr
    for joint, counts in (("fingertip", False), ("thumbtip", False), ("arm_shoulder", True), ("arm_wrist", True)):
        rows = np.repeat(physics.data.qpos[None], 3, axis=0)
        low, high = model.joint(joint).range
        rows[1, model.joint(joint).qposadr[0]] = high + 0.6 * (high - low)
        assert (_divergence_by_numpy(physics, rows) is not None) == counts, joint
        found = physics.divergence(rows)
        assert (found is not None and found.startswith(f"joint {joint!r}")) if counts else found is None, found
    rows = np.repeat(physics.data.qpos[None], 3, axis=0)
    rows[2, model.joint("fingertip").qposadr[0]] = np.nan
    assert physics.divergence(rows) == "qpos or qvel is not finite"  # a passive joint still diverges as NaN


@pytest.mark.parametrize("compiled", [True, False])
def test_targets_within_a_rounding_slack_are_clipped_and_beyond_it_refused(compiled):
    env = DecisionEnvironment(taskfile.load("arm8"), seed=0, compiled=compiled)
    box = env.task_spec.action
    env.reset()
    inside = (box.low + box.high) / 2
    env.step(inside)
    assert np.array_equal(env.last_decision.targets, inside)
    assert env.last_decision.targets is not inside  # a copy: the caller's array stays the caller's
    env.reset()
    nudged = box.high + 1e-12 * (box.high - box.low)
    env.step(nudged)
    assert np.array_equal(env.last_decision.targets, box.high)
    env.reset()
    with pytest.raises(ValueError, match="is outside its range"):
        env.step(box.high + 1e-6 * (box.high - box.low))
