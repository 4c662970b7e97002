"""`rrcc render`: the scene drawn from the MuJoCo model, without a display."""

from __future__ import annotations

import warnings

import arm_xz
import matplotlib.image as mpimg
import numpy as np
import pytest

from rrcc import cli
from rrcc.env import taskfile
from rrcc.view import offscreen, render


def test_a_planar_task_gets_a_top_view_with_the_goal_over_everything(tmp_path, capsys):
    out = tmp_path / "arm8.png"
    assert cli.main(["render", "arm8", "--out", str(out), "--style", "outlines"]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out} (top view)"
    image = mpimg.imread(out)[..., :3]
    # the goal's edge colour (#1a9e3f) is drawn, and the reaching point's red (#d62728)
    for colour in ((0x1A, 0x9E, 0x3F), (0xD6, 0x27, 0x28)):
        close = np.all(np.abs(image - np.array(colour) / 255) < 0.02, axis=-1)
        assert close.sum() > 20, colour


def test_all_three_views_on_request(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = taskfile.load("jaco")
    drawn = render.render(spec, tmp_path / "jaco.png", view="all", style="outlines")
    assert drawn.views == ["top", "front", "side"] and not drawn.three_d
    height, width = mpimg.imread(tmp_path / "jaco.png").shape[:2]
    assert width > 2.5 * height


@pytest.fixture(scope="module")
def arm(tmp_path_factory) -> taskfile.TaskSpec:
    """The x-z arm (tests/arm_xz.py) with a light, a table far off and a crate that is an
    obstacle by its group only."""
    return arm_xz.load(
        tmp_path_factory.mktemp("arm"),
        scene='<light pos="0 0 3"/>' + arm_xz.FAR_TABLE + arm_xz.CRATE,
        obstacles=("floor", "far_table", "shel*"),
        task='description = "two links in x-z under a shelf"',
        more="groups = [3]",
    )


def test_an_x_z_arm_is_drawn_from_the_front_framed_by_its_reach_not_the_floor(arm, tmp_path):
    drawn = render.render(arm, tmp_path / "arm.png", style="outlines")
    assert drawn.views == ["front"]
    assert float(np.max(drawn.high - drawn.low)) < 1.3  # the 20 m floor and the table 6 m away stay out
    assert drawn.high[0] < 5.0


def test_labels_only_for_the_obstacles_the_task_file_names_all_with_labels(arm, tmp_path):
    named = render.render(arm, tmp_path / "named.png", style="outlines")
    assert named.labels == ["shelf"]  # a pattern names it; the floor is a plane, the table out of view
    every = render.render(arm, tmp_path / "all.png", style="outlines", labels="all")
    assert sorted(every.labels) == ["crate", "shelf"]  # the crate is an obstacle by its group only


def test_without_a_headless_opengl_the_outlines_are_drawn_with_a_note(arm, tmp_path):
    image, note = offscreen.picture(arm, (np.zeros(3), np.ones(3)), "front", backends=("off",))
    assert image is None and note.startswith("no 3-D picture") and "off:" in note
    with pytest.raises(ValueError, match="expected view in top/front/side/auto/all"):
        render.render(arm, tmp_path / "x.png", view="below")


@pytest.mark.slow  # two child processes, each with an OpenGL context
def test_the_3d_picture_shows_the_goal_box_where_mujoco_can_render(arm, tmp_path):
    low, high = np.array([-0.5, -0.3, 0.0]), np.array([0.5, 0.3, 1.0])
    image, note = offscreen.picture(arm, (low, high), "front", size=(320, 240))
    if image is None:
        pytest.skip(note)
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8
    greenish = (image[..., 1].astype(int) - image[..., 0] > 40) & (image[..., 1].astype(int) - image[..., 2] > 40)
    assert greenish.sum() > 50  # the translucent goal box
    drawn = render.render(arm, tmp_path / "both.png")
    assert drawn.three_d and "MUJOCO_GL=" in drawn.note
    height, width = mpimg.imread(tmp_path / "both.png").shape[:2]
    assert width > 1.6 * height  # the 3-D picture beside the front view


def test_a_checkpoints_greedy_path_is_drawn_pose_by_pose(tmp_path, capsys):
    run = tmp_path / "run"
    assert (
        cli.main(["train", "arm3", "--seeds", "1", "--decisions", "300", "--eval-episodes", "1", "--out", str(run)])
        == 0
    )
    capsys.readouterr()
    assert cli.main(["eval", str(run / "seed_0")]) == 0
    listed = [line for line in capsys.readouterr().out.splitlines() if line[:3].strip().isdigit()]
    out = tmp_path / "path.png"
    assert cli.main(["render", "arm3", "--path", str(run / "seed_0"), "--out", str(out), "--style", "outlines"]) == 0
    said = capsys.readouterr().out
    assert f": {len(listed)} decision{'s' * (len(listed) != 1)}, " in said  # the same greedy rollout as `rrcc eval`'s
    image = mpimg.imread(out)[..., :3]
    path_blue = np.all(np.abs(image - np.array((0x3B, 0x6F, 0xB6)) / 255) < 0.02, axis=-1)
    assert path_blue.sum() > 20 * len(listed)  # an outline and a number per pose
    capsys.readouterr()
    other = tmp_path / "other.png"
    assert cli.main(["render", "arm8", "--path", str(run / "seed_0"), "--out", str(other)]) == 2
    assert "trained task 'arm3', found 'arm8'" in capsys.readouterr().err and not other.exists()
    without = tmp_path / "scene.png"
    assert cli.main(["render", "arm3", "--out", str(without), "--style", "outlines"]) == 0
    assert not np.any(np.all(np.abs(mpimg.imread(without)[..., :3] - np.array((0x3B, 0x6F, 0xB6)) / 255) < 0.02, -1))


def _tip(shoulder: float, elbow: float) -> np.ndarray:
    """The x-z arm's tip in closed form: a hinge about +y turns x (1, 0, 0) into (cos, 0, -sin)."""
    a, b = shoulder, shoulder + elbow
    return np.array([0.2 * np.cos(a) + 0.2 * np.cos(b), 0.0, 0.5 - 0.2 * np.sin(a) - 0.2 * np.sin(b)])


def test_a_path_is_drawn_along_each_motion_not_only_at_its_ends(arm, tmp_path):
    first = np.linspace([0.0, 0.0], [0.8, -0.4], 30)
    second = np.linspace([0.8, -0.4], [-0.5, 1.2], 20)
    motion = render._motion(arm, [first, second])
    np.testing.assert_array_equal(motion.ends, [first[-1], second[-1]])
    assert len(motion.between) == 2 * render._BETWEEN  # faint poses inside each motion
    assert all(any(np.array_equal(q, row) for row in (*first[1:-1], *second[1:-1])) for q in motion.between)
    expected = [_tip(*q) for q in first] + [np.full(3, np.nan)] + [_tip(*q) for q in second]
    np.testing.assert_allclose(motion.trail, expected, atol=1e-9)
    drawn = render.render(arm, tmp_path / "path.png", paths=[first, second], style="outlines")
    image = mpimg.imread(tmp_path / "path.png")[..., :3]
    assert drawn.views == ["front"]
    assert np.sum(np.all(np.abs(image - np.array((0x3B, 0x6F, 0xB6)) / 255) < 0.02, axis=-1)) > 200
