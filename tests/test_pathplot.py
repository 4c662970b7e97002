"""Paths drawn in the paper's style, checked against closed-form planar geometry (tests/planar.py)."""

from __future__ import annotations

import dataclasses

import arm_xz
import numpy as np
import planar
import pytest

import rrcc
from rrcc import cli
from rrcc.cli import figures
from rrcc.env import taskfile
from rrcc.view import pathplot, recording

PNG = b"\x89PNG\r\n\x1a\n"


def _decisions(task: str, n: int, seed: int) -> tuple:
    env = rrcc.load(task)
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    env.reset()
    out = []
    for _ in range(n):
        env.step(rng.uniform(spec.minimum, spec.maximum))
        out.append(env.last_decision)
    return env.task_spec, out


def _same_segments(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether segments (n, 2, 2) a and b are the same, each in either direction."""
    same = np.isclose(a, b, atol=1e-9).all(axis=(1, 2))
    return bool(np.all(same | np.isclose(a[:, ::-1], b, atol=1e-9).all(axis=(1, 2))))


def test_trajectory_of_joins_decisions_at_their_shared_rows():
    _, records = _decisions("arm4", 4, seed=2)
    qpos, marks = pathplot.trajectory_of(records)
    assert len(qpos) == sum(len(r.qpos) for r in records) - (len(records) - 1)
    for k, r in enumerate(records):
        np.testing.assert_array_equal(qpos[marks[k]], r.qpos[0])  # each decision starts at its mark
        np.testing.assert_array_equal(qpos[marks[k] : marks[k] + len(r.qpos)], r.qpos)
    np.testing.assert_array_equal(qpos[marks[-1]], records[-1].qpos[-1])
    with pytest.raises(ValueError, match="at least one"):
        pathplot.trajectory_of([])


def test_drawn_arm_poses_are_the_trajectory_rows(tmp_path):
    spec, records = _decisions("arm8", 5, seed=4)
    qpos, marks = pathplot.trajectory_of(records)
    drawn = pathplot.plot_path(spec, qpos, tmp_path / "arm8.png", decision_rows=marks, motion_every=3)
    assert (tmp_path / "arm8.png").read_bytes()[:8] == PNG
    assert drawn.decision_segments.shape == (len(marks), 8, 2, 2)
    for segments, row in zip(drawn.decision_segments, marks):
        points = planar.arm_points(qpos[row])
        assert _same_segments(segments, np.stack([points[:-1], points[1:]], axis=1))
    tip = np.array([planar.arm_points(q)[-1] for q in qpos])
    np.testing.assert_allclose(drawn.point_path, tip, atol=1e-9)
    light = np.setdiff1d(np.arange(0, len(qpos), 3), marks)
    assert len(drawn.motion_segments) == len(light)
    for obstacle, polygon in planar.ARM_OBSTACLES.items():  # drawn from the mesh, as the paper gives it
        drawn_corners = {tuple(np.round(p, 6)) for p in drawn.obstacles[obstacle]}
        assert drawn_corners == {tuple(np.round(p, 6)) for p in np.asarray(polygon, float)}


def test_the_rod_is_drawn_from_its_capsule(tmp_path):
    spec, records = _decisions("rod_maze", 3, seed=0)
    qpos, marks = pathplot.trajectory_of(records)
    drawn = pathplot.plot_path(spec, qpos[marks], tmp_path / "rod.png")  # decision points only
    assert (tmp_path / "rod.png").stat().st_size > 0
    for segments, q in zip(drawn.decision_segments, qpos[marks]):
        assert _same_segments(segments, planar.rod_points(*q)[None])
    assert set(drawn.obstacles) == {*planar.ROD_OBSTACLES, "wall_left", "wall_right", "wall_bottom", "wall_top"}
    for obstacle, polygon in planar.ROD_OBSTACLES.items():
        assert {tuple(np.round(p, 6)) for p in drawn.obstacles[obstacle]} == {
            tuple(np.round(p, 6)) for p in np.asarray(polygon, float)
        }


def test_bad_rows_are_refused_with_what_was_expected(tmp_path):
    spec = taskfile.load("arm4")
    with pytest.raises(ValueError, match="expected qpos rows of 4 numbers"):
        pathplot.plot_path(spec, np.zeros((3, 5)), tmp_path / "x.png")
    with pytest.raises(ValueError, match="decision rows"):
        pathplot.plot_path(spec, np.zeros((3, 4)), tmp_path / "x.png", decision_rows=[0, 3])


def test_a_recorded_greedy_episode_is_drawn(tmp_path):
    spec, training = _decisions("arm4", 4, seed=5)
    _, greedy = _decisions("arm4", 3, seed=6)
    path = tmp_path / "run.rrd"
    with recording.Recorder(spec, path, episodes_every=1) as rec:
        for k, r in enumerate(training):
            rec.log_decision(seed=0, episode=0, decision=k, step_in_episode=k, record=r, q=0.0, td=0.0)
        for k, r in enumerate(greedy):
            rec.log_decision(seed=0, episode=-1, decision=k, step_in_episode=k, record=r, q=0.0, td=None, greedy=True)
    read = recording.read_recording(path)
    found = read.episode_path()
    qpos, marks = pathplot.trajectory_of(greedy)
    assert (found.track, found.seed, found.episode, found.task) == ("greedy", 0, -1, "arm4")
    np.testing.assert_array_equal(found.qpos, qpos)
    np.testing.assert_array_equal(found.decision_rows, marks)
    assert found.outcome == greedy[-1].outcome
    train = read.episode_path(track="train")
    np.testing.assert_array_equal(train.qpos, pathplot.trajectory_of(training)[0])
    drawn = _drawn_by_cli(["plot-path", str(path), "--out", str(tmp_path / "path.png")])
    assert (tmp_path / "path.png").read_bytes()[:8] == PNG
    np.testing.assert_array_equal(drawn.qpos[drawn.decision_rows], qpos[marks])


def test_a_checkpoints_greedy_rollout_is_drawn(tmp_path, monkeypatch):
    spec, records = _decisions("arm4", 3, seed=8)

    @dataclasses.dataclass
    class Choice:
        action: np.ndarray
        q: float

    class Replay:  # an agent that replays the targets of known decisions
        def __init__(self):
            self.targets = iter([r.targets for r in records])

        def act(self, state, *, temperature=None):
            return Choice(next(self.targets), 0.0)

    monkeypatch.setattr(figures, "open_checkpoint", lambda source: (spec, Replay(), None))
    drawn = _drawn_by_cli(["plot-path", "a checkpoint", "--out", str(tmp_path / "greedy.png"), "--cap", "3"])
    assert (tmp_path / "greedy.png").read_bytes()[:8] == PNG
    np.testing.assert_array_equal(drawn.qpos, pathplot.trajectory_of(records)[0])


def _drawn_by_cli(argv: list[str]) -> pathplot.PathDrawing:
    """Run ``rrcc plot-path``; what it drew."""
    drawn, plot_path = [], pathplot.plot_path

    def spy(*args, **kwargs):
        drawn.append(plot_path(*args, **kwargs))
        return drawn[-1]

    pathplot.plot_path = spy
    try:
        assert cli.main(argv) == 0
    finally:
        pathplot.plot_path = plot_path
    (out,) = drawn
    return out


def test_an_arm_that_moves_in_x_z_is_drawn_in_its_plane(tmp_path):
    spec = arm_xz.load(tmp_path)
    qpos = np.linspace([0.0, 0.0], [1.0, -1.5], 25)
    drawn = pathplot.plot_path(spec, qpos, tmp_path / "front.png", decision_rows=[0, 24])
    assert drawn.view == "front"
    a, b = qpos[:, 0], qpos.sum(axis=1)  # a hinge about +y turns x (1, 0, 0) into (cos, 0, -sin)
    tip = np.stack([0.2 * np.cos(a) + 0.2 * np.cos(b), 0.5 - 0.2 * np.sin(a) - 0.2 * np.sin(b)], axis=1)
    np.testing.assert_allclose(drawn.point_path, tip, atol=1e-9)
    corners = {tuple(np.round(p, 9)) for p in drawn.obstacles["shelf"]}
    assert corners == {(0.15, 0.58), (0.35, 0.58), (0.35, 0.62), (0.15, 0.62)}  # the shelf seen from the front
    top = pathplot.plot_path(spec, qpos, tmp_path / "top.png", view="top")
    np.testing.assert_allclose(top.point_path[:, 1], 0.0, atol=1e-9)  # from above, a line along x
