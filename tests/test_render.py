"""`rrcc render`: the scene drawn from the MuJoCo model, without a display."""

from __future__ import annotations

import warnings

import matplotlib.image as mpimg
import mujoco
import numpy as np
import pytest

from rrcc import cli
from rrcc.env import taskfile
from rrcc.view import render


def test_a_planar_task_gets_a_top_view_with_the_goal_over_everything(tmp_path, capsys):
    out = tmp_path / "arm8.png"
    assert cli.main(["render", "arm8", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out} (top view)"
    image = mpimg.imread(out)[..., :3]
    # the goal's edge colour (#1a9e3f) is drawn, and the reaching point's red (#d62728)
    for colour in ((0x1A, 0x9E, 0x3F), (0xD6, 0x27, 0x28)):
        close = np.all(np.abs(image - np.array(colour) / 255) < 0.02, axis=-1)
        assert close.sum() > 20, colour


def test_a_3d_task_gets_three_views(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = taskfile.load("jaco")
    assert render.render(spec, tmp_path / "jaco.png") == ["top", "front", "side"]
    height, width = mpimg.imread(tmp_path / "jaco.png").shape[:2]
    assert width > 2.5 * height


def test_outlines_are_the_geoms_projected():
    model = mujoco.MjModel.from_xml_string("""
<mujoco><worldbody>
  <geom name="b" type="box" pos="1 2 3" size="0.1 0.2 0.3" euler="0 0 90"/>
  <geom name="c" type="capsule" fromto="0 0 0 0 0 1" size="0.05"/>
</worldbody></mujoco>""")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    box = render._hull(render._surface_points(model, data, 0)[:, [0, 1]])
    # turned 90 degrees about z: 0.4 wide in x, 0.2 in y
    np.testing.assert_allclose(box.min(axis=0), [0.8, 1.9], atol=1e-9)
    np.testing.assert_allclose(box.max(axis=0), [1.2, 2.1], atol=1e-9)
    assert len(box) == 4
    capsule = render._surface_points(model, data, 1)
    np.testing.assert_allclose(capsule[:, 2].min(), -0.05, atol=1e-9)
    np.testing.assert_allclose(capsule[:, 2].max(), 1.05, atol=1e-9)
    assert np.max(np.hypot(capsule[:, 0], capsule[:, 1])) == pytest.approx(0.05)


def test_the_hull_holds_every_point_and_is_made_of_them():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(200, 2))
    hull = render._hull(points)
    edges = np.roll(hull, -1, axis=0) - hull
    to_points = points[None, :, :] - hull[:, None, :]
    cross = edges[:, None, 0] * to_points[..., 1] - edges[:, None, 1] * to_points[..., 0]
    assert np.all(cross >= -1e-8)  # counter-clockwise, every point on the inner side of every edge
    assert all(any(np.allclose(h, p) for p in points) for h in hull)
    assert len(render._hull(np.array([[0, 0], [1, 1], [2, 2]]))) == 2  # collinear: a segment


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
    assert cli.main(["render", "arm3", "--path", str(run / "seed_0"), "--out", str(out)]) == 0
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
    assert cli.main(["render", "arm3", "--out", str(without)]) == 0
    assert not np.any(np.all(np.abs(mpimg.imread(without)[..., :3] - np.array((0x3B, 0x6F, 0xB6)) / 255) < 0.02, -1))
