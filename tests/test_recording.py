"""Recordings written headlessly and read back with rerun's own reader, checked against the
environment's trajectories and against closed-form planar geometry (tests/planar.py)."""

from __future__ import annotations

import numpy as np
import planar
import pytest

import rrcc
from rrcc import cli
from rrcc.env import taskfile
from rrcc.env.environment import OUTCOMES
from rrcc.view import recording

EPISODES = 5
DECISIONS_PER_EPISODE = 6
EVERY = 2  # episodes 0, 2 and 4 are logged


def _run(env, rng, n: int) -> list:
    """n decisions to random targets from the initial state: their Decision records."""
    spec = env.action_spec()
    env.reset()
    out = []
    for _ in range(n):
        timestep = env.step(rng.uniform(spec.minimum, spec.maximum))
        out.append(env.last_decision)
        if timestep.last():
            break
    return out


@pytest.fixture(scope="module")
def arm4_run(tmp_path_factory):
    """Five training episodes of seed 3 (every second one logged), a greedy one, learning
    curves, and seed 5's first episode, in one recording; the records the environment made."""
    path = tmp_path_factory.mktemp("rec") / "arm4.rrd"
    env = rrcc.load("arm4")
    rng = np.random.default_rng(7)
    spec = env.task_spec
    episodes, decision = [], 0
    with recording.Recorder(spec, path, episodes_every=EVERY, recording_name="arm4 test") as rec:
        for episode in range(EPISODES):
            records = _run(env, rng, DECISIONS_PER_EPISODE)
            for k, record in enumerate(records):
                rec.log_decision(
                    seed=3,
                    episode=episode,
                    decision=decision,
                    step_in_episode=k,
                    record=record,
                    q=0.01 * decision,
                    td=-0.001 * decision,
                )
                decision += 1
            rec.log_curve(seed=3, decision=decision, reward_100=float(episode), episode_length=len(records))
            episodes.append(records)
        greedy = _run(env, rng, 4)
        for k, record in enumerate(greedy):
            rec.log_decision(
                seed=3, episode=-1, decision=k, step_in_episode=k, record=record, q=0.5, td=None, greedy=True
            )
        other = _run(env, rng, 3)
        for k, record in enumerate(other):
            rec.log_decision(seed=5, episode=0, decision=k, step_in_episode=k, record=record, q=None, td=None)
    return {
        "path": path,
        "spec": spec,
        "episodes": episodes,
        "greedy": greedy,
        "other": other,
        "read": recording.read_recording(path),
    }


def _trajectory(records) -> np.ndarray:
    """Consecutive decisions' qpos rows without the repeated row at each boundary."""
    rows = [records[0].qpos]
    rows += [
        r.qpos[1:] if np.array_equal(r.qpos[0], prev.qpos[-1]) else r.qpos for prev, r in zip(records, records[1:])
    ]
    return np.vstack(rows)


def test_entities_and_timelines_are_there(arm4_run):
    read = arm4_run["read"]
    for entity in [
        "/scene/goal",
        "/scene/walls/wall_left",
        "/scene/obstacles/obstacle_1",
        "/seed_3/train/robot/capsules",
        "/seed_3/train/qpos",
        "/seed_3/train/trail/d000",
        "/seed_3/train/decisions",
        "/seed_3/train/scalars/q",
        "/seed_3/train/scalars/td",
        "/seed_3/train/scalars/outcome",
        "/seed_3/train/log",
        "/seed_3/greedy/robot/capsules",
        "/seed_3/greedy/qpos",
        "/seed_5/train/qpos",
        "/curves/seed_3/reward_100",
        "/curves/seed_3/episode_length",
    ]:
        assert entity in read.entities, entity
    assert {"sim_time", "decision", "episode"} <= read.timelines
    assert read.seeds == [3, 5]
    assert read.blueprints >= 1
    assert read.properties["task"] == "arm4"
    assert read.properties["task_file"] == "bundled:arm4.toml"  # found again by its name
    assert read.episode_path(track="train").task_file == ""
    assert read.properties["run_folder"] == "."
    for value in read.properties.values():  # no path of the machine that recorded
        assert not any(str(v).startswith("/") for v in (value if isinstance(value, list) else [value]))
    assert "arm4 test" in read.application_id and read.recording_id[:8] in read.application_id


@pytest.mark.parametrize("task, obstacles", [("arm8", planar.ARM_OBSTACLES), ("rod_maze", planar.ROD_OBSTACLES)])
def test_scene_holds_every_obstacle_in_its_shape(tmp_path, task, obstacles):
    spec = taskfile.load(task)
    recording.Recorder(spec, tmp_path / "scene.rrd").close()
    read = recording.read_recording(tmp_path / "scene.rrd")
    scene = {e for e in read.static if e.startswith("/scene/")}
    assert {e for e in scene if e.startswith("/scene/obstacles/")} == {f"/scene/obstacles/{n}" for n in obstacles}
    walls = {e for e in scene if e.startswith("/scene/walls/")}
    assert walls == {f"/scene/walls/wall_{side}" for side in ("left", "right", "bottom", "top")}
    for name, polygon in obstacles.items():  # the mesh, posed, seen from above: the paper's polygon
        static = read.static[f"/scene/obstacles/{name}"]
        vertices = np.asarray(static["Mesh3D:vertex_positions"], dtype=np.float64)
        rotation = _matrix(static["Transform3D:quaternion"][0])
        world = vertices @ rotation.T + np.asarray(static["Transform3D:translation"][0])
        top = {tuple(np.round(v, 5)) for v in world[:, :2]}
        assert top == {tuple(np.round(v, 5)) for v in np.asarray(polygon, dtype=float)}, name
    inner = []  # the walls' inner faces bound the unit square
    for side in ("left", "right", "bottom", "top"):
        static = read.static[f"/scene/walls/wall_{side}"]
        centre = np.asarray(static["Transform3D:translation"][0])
        half = np.asarray(static["Boxes3D:half_sizes"][0])
        inner.append(
            {
                "left": centre[0] + half[0],
                "right": centre[0] - half[0],
                "bottom": centre[1] + half[1],
                "top": centre[1] - half[1],
            }[side]
        )
    np.testing.assert_allclose(inner, [0.0, 1.0, 0.0, 1.0], atol=1e-9)
    goal = read.static["/scene/goal"]
    np.testing.assert_allclose(
        np.asarray(goal["Boxes3D:centers"][0])[:2], (spec.goal_low + spec.goal_high) / 2, atol=1e-6
    )


def _matrix(xyzw) -> np.ndarray:
    x, y, z, w = xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_logged_joint_positions_are_the_environments_trajectory(arm4_run):
    read = arm4_run["read"]
    qpos, ns = read.trajectory(seed=3, track="train")
    logged = [arm4_run["episodes"][e] for e in range(0, EPISODES, EVERY)]
    np.testing.assert_array_equal(qpos, np.vstack([_trajectory(records) for records in logged]))
    assert np.all(np.diff(ns) > 0)  # one row per instant
    # The clock: physics steps, plus one tick for each reset and each put-back.
    dt = round(arm4_run["spec"].model.opt.timestep * 1e9)
    clock, expected = 0, []
    for e, records in enumerate(arm4_run["episodes"]):
        clock += 1
        for k, r in enumerate(records):
            rows = np.arange(len(r.qpos))
            if e % EVERY == 0:
                expected.append((clock + rows[1 if k else 0 :]) * dt)
            clock += r.steps + (r.outcome == "collision")
    np.testing.assert_array_equal(ns, np.concatenate(expected))
    greedy, _ = read.trajectory(seed=3, track="greedy")
    np.testing.assert_array_equal(greedy, _trajectory(arm4_run["greedy"]))
    other, _ = read.trajectory(seed=5, track="train")
    np.testing.assert_array_equal(other, _trajectory(arm4_run["other"]))


def test_logged_robot_poses_are_the_closed_form_arm(arm4_run):
    read = arm4_run["read"]
    qpos, _ = read.trajectory(seed=3, track="train")
    base = read.column("/seed_3/train/robot/capsules", "Capsules3D:translations").array()
    quat = read.column("/seed_3/train/robot/capsules", "Capsules3D:quaternions").array()
    assert base.shape == (len(qpos), 4, 3) and quat.shape == (len(qpos), 4, 4)
    lengths = read.column("/seed_3/train/robot/capsules", "Capsules3D:lengths", timeline="decision").array()
    np.testing.assert_allclose(lengths[-1], planar.ARM_LENGTH / 4, atol=1e-6)
    for i in range(0, len(qpos), 7):
        # rerun's capsule runs from its translation along its z axis: it must cover the link
        points = planar.arm_points(qpos[i])
        axis = np.array([_matrix(q)[:, 2] for q in quat[i]])
        ends = np.stack([base[i], base[i] + lengths[-1][:, None] * axis], axis=1)[:, :, :2]
        assert _same_segments(ends, np.stack([points[:-1], points[1:]], axis=1)), (i, ends, points)
        np.testing.assert_allclose(base[i, :, 2], 0.0, atol=1e-6)


def _same_segments(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether segments (n, 2, 2) a and b are the same, each in either direction."""
    same = np.isclose(a, b, atol=1e-6).all(axis=(1, 2))
    flipped = np.isclose(a[:, ::-1], b, atol=1e-6).all(axis=(1, 2))
    return bool(np.all(same | flipped))


def test_the_episode_filter_keeps_exactly_the_wanted_episodes(arm4_run):
    read = arm4_run["read"]
    train = read.decisions(seed=3, track="train")
    assert sorted({d["episode"] for d in train}) == list(range(0, EPISODES, EVERY))
    assert len(train) == sum(len(arm4_run["episodes"][e]) for e in range(0, EPISODES, EVERY))
    assert [d["outcome"] for d in train] == [
        r.outcome for e in range(0, EPISODES, EVERY) for r in arm4_run["episodes"][e]
    ]
    greedy = read.decisions(seed=3, track="greedy")
    assert len(greedy) == len(arm4_run["greedy"]) and all(d["greedy"] for d in greedy)
    assert {d["decision"] for d in greedy} == set(range(len(arm4_run["greedy"])))
    episodes = read.column("/seed_3/train/robot/capsules", "Capsules3D:translations").times["episode"]
    assert set(episodes.tolist()) == set(range(0, EPISODES, EVERY))
    # joint positions only against sim_time: on decision and episode a decision's rows would stack
    assert set(read.column("/seed_3/train/qpos", "Scalars:scalars").times) == {"sim_time"}
    rec = recording.Recorder.__new__(recording.Recorder)
    rec.episodes_every, rec.greedy = 50, True
    assert [e for e in range(201) if rec.wants_episode(e)] == [0, 50, 100, 150, 200]
    assert rec.wants_episode(-1, greedy=True) and not rec.wants_episode(-1)
    rec.episodes_every, rec.greedy = 0, False
    assert not any(rec.wants_episode(e) for e in range(10)) and not rec.wants_episode(0, greedy=True)


def test_per_decision_scalars_and_curves(arm4_run):
    read = arm4_run["read"]
    train = [r for e in range(0, EPISODES, EVERY) for r in arm4_run["episodes"][e]]
    outcome = read.column("/seed_3/train/scalars/outcome", "Scalars:scalars").array()[:, 0]
    assert outcome.tolist() == [OUTCOMES.index(r.outcome) for r in train]
    steps = read.column("/seed_3/train/scalars/steps", "Scalars:scalars").array()[:, 0]
    assert steps.tolist() == [r.steps for r in train]
    q = read.column("/seed_3/train/scalars/q", "Scalars:scalars", timeline="decision")
    np.testing.assert_allclose(q.array()[:, 0], 0.01 * q.times["decision"])
    assert "Scalars:scalars" not in read.components("/seed_3/greedy/scalars/td")  # td=None is not logged
    assert "Scalars:scalars" not in read.components("/seed_5/train/scalars/q")
    curve = read.column("/curves/seed_3/reward_100", "Scalars:scalars", timeline="decision")
    assert curve.array()[:, 0].tolist() == [float(e) for e in range(EPISODES)]
    assert "sim_time" not in curve.times


def test_the_trail_draws_each_decision_point_and_the_tip_path(arm4_run):
    read = arm4_run["read"]
    records = arm4_run["episodes"][EPISODES - 1 - (EPISODES - 1) % EVERY]
    column = read.column("/seed_3/train/trail/d001", "LineStrips3D:strips")
    strips = column.values[-1]  # the last episode's decision 1: start pose, tip path, end pose
    start = planar.arm_points(records[1].qpos[0])
    end = planar.arm_points(records[1].qpos[-1])
    assert _same_segments(np.array(strips[:4])[:, :, :2], np.stack([start[:-1], start[1:]], axis=1))
    assert _same_segments(np.array(strips[5:])[:, :, :2], np.stack([end[:-1], end[1:]], axis=1))
    tip = np.array([planar.arm_points(q)[-1] for q in records[1].qpos])
    np.testing.assert_allclose(np.array(strips[4])[:, :2], tip, atol=1e-6)
    clears = read.column("/seed_3/train/trail", "Clear:is_recursive")
    assert len(clears.values) == len(range(0, EPISODES, EVERY)) + 0  # one at each logged episode's start


def test_step_stride_keeps_first_and_last_rows(tmp_path):
    env = rrcc.load("arm4")
    records = _run(env, np.random.default_rng(1), 3)
    with recording.Recorder(env.task_spec, tmp_path / "s.rrd", step_stride=4) as rec:
        for k, r in enumerate(records):
            rec.log_decision(seed=0, episode=0, decision=k, step_in_episode=k, record=r, q=None, td=None)
    qpos, _ = recording.read_recording(tmp_path / "s.rrd").trajectory(seed=0)
    expected = []
    for k, r in enumerate(records):
        rows = sorted(set(range(0, r.steps + 1, 4)) | {r.steps} | set(range(r.steps + 1, len(r.qpos))))
        expected.append(r.qpos[rows[1 if k else 0 :]])
    np.testing.assert_array_equal(qpos, np.vstack(expected))


def test_settings_are_checked_and_a_missing_viewer_is_a_warning(tmp_path, monkeypatch):
    spec = taskfile.load("arm4")
    with pytest.raises(ValueError, match="episodes_every"):
        recording.Recorder(spec, tmp_path / "x.rrd", episodes_every=-1)
    with pytest.raises(ValueError, match="step_stride"):
        recording.Recorder(spec, tmp_path / "x.rrd", step_stride=0)
    with pytest.raises(ValueError, match="path"):
        recording.Recorder(spec)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.warns(UserWarning, match="viewer"):
        rec = recording.Recorder(spec, tmp_path / "x.rrd", spawn=True)
    rec.close()
    rec.close()  # twice is fine
    assert "/scene/goal" in recording.read_recording(tmp_path / "x.rrd").entities
    with pytest.warns(UserWarning) as caught:
        nothing = recording.Recorder(spec, None, spawn=True)
    assert any("nothing will be recorded" in str(w.message) for w in caught)
    nothing.log_decision(
        seed=0,
        episode=0,
        decision=0,
        step_in_episode=0,  # a no-op, not an error
        record=_run(rrcc.load("arm4"), np.random.default_rng(0), 1)[0],
        q=None,
        td=None,
    )
    nothing.close()


def test_greedy_evaluations_have_their_own_place_on_the_timelines(arm4_run):
    """The greedy episode comes after the training on every timeline: its decisions one after
    another after the last training decision seen (the last curve point's), as the next episode."""
    read = arm4_run["read"]
    trained = sum(len(r) for r in arm4_run["episodes"])
    greedy = read.column("/seed_3/greedy/decisions", "decision")
    assert np.ravel(greedy.values).tolist() == list(range(len(arm4_run["greedy"])))  # the caller's numbers, kept
    np.testing.assert_array_equal(greedy.times["decision"], trained + 1 + np.arange(len(arm4_run["greedy"])))
    assert set(greedy.times["episode"].tolist()) == {EPISODES}  # the episode after the last one, 4
    train_ns = read.column("/seed_3/train/qpos", "Scalars:scalars").times["sim_time"]
    assert read.column("/seed_3/greedy/qpos", "Scalars:scalars").times["sim_time"].min() > train_ns.max()
    log = read.column("/seed_3/greedy/log", "TextLog:text")
    assert all(str(v[0]).startswith("greedy evaluation 1 decision ") for v in log.values)


def test_line_series_break_where_episodes_were_not_logged(arm4_run, tmp_path):
    """A Clear on each line series just before a logged episode that does not follow the last one
    logged (episodes 2 and 4 of 0, 2, 4): the plots show a gap there, not a line across."""
    read = arm4_run["read"]
    dt = round(arm4_run["spec"].model.opt.timestep * 1e9)
    clock, starts, first_decision, decision = 0, {}, {}, 0
    for e, records in enumerate(arm4_run["episodes"]):
        clock += 1  # the reset tick: the episode's first row
        starts[e], first_decision[e] = clock * dt, decision
        clock += sum(r.steps + (r.outcome == "collision") for r in records)
        decision += len(records)
    for entity in ("qpos", "scalars/q", "scalars/td"):
        clears = read.column(f"/seed_3/train/{entity}", "Clear:is_recursive")
        np.testing.assert_array_equal(clears.times["sim_time"], [starts[2] - 1, starts[4] - 1])
        np.testing.assert_array_equal(clears.times["decision"], [first_decision[2] - 1, first_decision[4] - 1])
        assert clears.values == [[False], [False]]
    assert "Clear:is_recursive" not in read.components("/seed_3/greedy/qpos")  # consecutive: no gap
    env = rrcc.load("arm4")
    path = tmp_path / "every.rrd"
    with recording.Recorder(env.task_spec, path, episodes_every=1) as rec:
        decision = 0
        for episode in range(3):
            for k, r in enumerate(_run(env, np.random.default_rng(episode), 2)):
                rec.log_decision(seed=0, episode=episode, decision=decision, step_in_episode=k, record=r, q=0.0, td=0.0)
                decision += 1
    assert "Clear:is_recursive" not in recording.read_recording(path).components("/seed_0/train/qpos")


def test_series_are_named(tmp_path):
    env = rrcc.load("arm4")
    records = _run(env, np.random.default_rng(3), 2)
    path = tmp_path / "named.rrd"
    with recording.Recorder(env.task_spec, path) as rec:
        for k, r in enumerate(records):
            rec.log_decision(seed=2, episode=0, decision=k, step_in_episode=k, record=r, q=0.1, td=0.0)
            rec.log_decision(seed=2, episode=-1, decision=k, step_in_episode=k, record=r, q=0.1, td=None, greedy=True)
    static = recording.read_recording(path).static
    assert static["/seed_2/train/scalars/q"]["SeriesLines:names"] == ["Q of the chosen action (train)"]
    assert static["/seed_2/train/scalars/td"]["SeriesLines:names"] == ["TD error (train)"]
    assert static["/seed_2/greedy/scalars/q"]["SeriesLines:names"] == ["Q of the chosen action (greedy)"]
    names = [f"joint_{i} (train)" for i in range(1, 5)]
    assert static["/seed_2/train/qpos"]["SeriesLines:names"] == names


def test_a_run_folders_recording_names_paths_relative_to_it(tmp_path):
    """A task file of one's own is named relative to the run folder, not by an absolute path,
    and the reader finds it again from the recording's folder."""
    own = tmp_path / "tasks" / "mine.toml"
    own.parent.mkdir()
    bundled = taskfile.load("arm4").path
    own.write_text(bundled.read_text().replace('"arm4.xml"', f'"{(bundled.parent.parent / "models" / "arm4.xml")}"'))
    spec = taskfile.load(own)
    run = tmp_path / "runs" / "mine"
    path = run / "seed_0" / "path.rrd"
    records = _run(rrcc.load(own), np.random.default_rng(0), 2)
    with recording.Recorder(spec, path, root=run) as rec:
        for k, r in enumerate(records):
            rec.log_decision(seed=0, episode=-1, decision=k, step_in_episode=k, record=r, q=0.0, td=None, greedy=True)
    read = recording.read_recording(path)
    assert read.properties["task_file"] == "../../tasks/mine.toml"
    assert read.properties["run_folder"] == ".."
    assert read.properties["model_file"] == "bundled:arm4.xml"
    assert read.episode_path().task_file == str(own.resolve())


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # rerun's note on the truncated file
@pytest.mark.parametrize(
    "damage",
    [
        lambda good: b"",
        lambda good: good[: len(good) // 2],
        lambda good: bytes(range(256)) * 8,
        lambda good: b"task = 'not a recording'\n",
    ],
    ids=["empty", "truncated", "garbage", "text"],
)
def test_an_unreadable_recording_is_a_named_error(tmp_path, arm4_run, damage, capsys):
    path = tmp_path / "bad.rrd"
    path.write_bytes(damage(arm4_run["path"].read_bytes()))
    with pytest.raises(recording.RecordingError, match=r"bad\.rrd: not a readable rerun recording"):
        recording.read_recording(path).episode_path()
    assert cli.main(["plot-path", str(path), "--out", str(tmp_path / "path.png")]) == 2
    assert f"rrcc plot-path: error: {path}: not a readable rerun recording" in capsys.readouterr().err
    with pytest.raises(recording.RecordingError, match=r"bad\.rrd"):
        recording.read_curves(path)
    with pytest.raises(recording.RecordingError, match=r"nothing\.rrd: no such recording"):
        recording.read_recording(tmp_path / "nothing.rrd")


def test_blueprints_name_only_their_own_seeds():
    spec = taskfile.load("arm4")
    layout = recording.blueprint(spec, [1]).root_container
    plots = [type(v).__name__ for v in layout.contents[1].contents]
    assert plots == ["TimeSeriesView", "TimeSeriesView", "TextLogView"]
    named = " ".join(" ".join(map(str, v.contents)) + f" {v.origin} {v.name}" for v in _views(layout))
    assert "seed_1" in named and "seed_0" not in named and "seed 0" not in named
    jaco = recording.blueprint(taskfile.load("jaco"), [0]).root_container
    scene = jaco.contents[0]  # the 3-D arm: the top view beside a perspective view
    assert [type(v).__name__ for v in scene.contents] == ["Spatial3DView", "Spatial3DView"]
    assert recording.layout.is_3d(taskfile.load("jaco")) and not recording.layout.is_3d(spec)


def _views(container):
    """Every view inside a blueprint container, depth first."""
    import rerun.blueprint as rrb

    for item in container.contents:
        if isinstance(item, rrb.Container):
            yield from _views(item)
        else:
            yield item


def test_blueprint_has_a_scene_per_seed_beside_the_plots():
    import rerun.blueprint as rrb

    spec = taskfile.load("arm4")
    blueprint = recording.blueprint(spec, [0, 1])
    assert isinstance(blueprint, rrb.Blueprint)
    layout = blueprint.root_container
    views = [type(v).__name__ for v in layout.contents[1].contents]
    assert type(layout.contents[0]).__name__ == "Tabs" and len(layout.contents[0].contents) == 2
    assert views == ["TimeSeriesView", "TimeSeriesView", "TextLogView"]
    assert blueprint.time_panel.timeline == "sim_time"
