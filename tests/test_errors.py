"""Bad task files and bad actions: each error names the file, the key and the value."""

from __future__ import annotations

import re

import numpy as np
import pytest

import rrcc
from rrcc import TaskFileError, cli, resources
from rrcc.env import taskfile

# arm3.toml with an [agent] table (the bundled one has none: it takes the defaults)
BASE = (resources.bundled_dir("tasks") / "arm3.toml").read_text() + "\n[agent]\nalpha = 0.2\ntemperature = 0.4 \n"

# (case, text replaced in arm3.toml, its replacement, the key named, the value named)
BAD_TASKS = [
    ("unknown key", "[motion]\n", "[motion]\nspeedy = 3\n", "[motion]: unknown key 'speedy'", "3"),
    ("unknown table", "[agent]\n", "[extras]\nx = 1\n\n[agent]\n", "'extras'", "{'x': 1}"),
    ("unknown agent key", "[agent]\n", "[agent]\nfoo = 7\n", "[agent]: unknown key 'foo'", "7"),
    ("missing model", 'model = "arm3.xml"\n', "", "[task] is missing the key 'model'", None),
    ("missing goal corner", "low = [0.3, 0.8]\n", "", "[goal] is missing the key 'low'", None),
    ("missing reaching point", 'site = "tip"\n', "", "[goal] needs exactly one of site, body, geom", None),
    ("missing table", '[goal]\nsite = "tip"\nlow = [0.3, 0.8]\nhigh = [0.5, 0.9]\n', "", "missing table [goal]", None),
    (
        "unknown joint",
        'joints = "joint_*"             # theta_1',
        'joints = ["joint_1", "elbow"] #',
        "[state] joints",
        "'elbow'",
    ),
    ("unknown site", 'site = "tip"', 'site = "finger"', "[goal] site", "'finger'"),
    ("unknown body", 'site = "tip"', 'body = "hand"', "[goal] body", "'hand'"),
    (
        "unknown geom",
        'geoms = ["wall_*", "obstacle_*"]',
        'geoms = ["wall_*", "pillar_*"]',
        "[obstacles] geoms",
        "'pillar_*'",
    ),
    ("unknown keyframe", "[initial]\n", '[initial]\nkeyframe = "home"\n', "[initial] keyframe", "'home'"),
    (
        "unknown initial joint",
        "qpos = { joint_1 = -2.356194490192345 }",
        "qpos = { shoulder = 1.0 }",
        "[initial] qpos.shoulder",
        "'shoulder'",
    ),
    ("state above the joint limit", "grid = 10 ", "high = 3.0\ngrid = 10 ", "[state] high", "3.0"),
    ("action below the joint limit", "cells = 10 ", "low = [-3.5, 0, 0]\ncells = 10 ", "[action] low", "-3.5"),
    ("empty range", "grid = 10 ", "low = 1.0\nhigh = 0.5\ngrid = 10 ", "[state] low/high", "[1.0, 0.5]"),
    (
        "initial state outside the state box",
        "grid = 10 ",
        "low = [-2.0, -2.3, -2.3]\ngrid = 10 ",
        "[initial] qpos.joint_1",
        "-2.356194490192345",
    ),
    (
        "initial state outside the range",
        "qpos = { joint_1 = -2.356194490192345 }",
        "qpos = { joint_1 = 3.0 }",
        "[initial] qpos.joint_1",
        "3.0",
    ),
    ("grid not a number", "grid = 10 ", 'grid = "ten" ', "[state] grid", "'ten'"),
    ("no cells", "cells = 10 ", "cells = 0 ", "[action] cells", "0"),
    ("fractional cells", "cells = 10 ", "cells = 2.5 ", "[action] cells", "2.5"),
    ("cells of the wrong length", "cells = 10 ", "cells = [10, 10] ", "[action] cells", "[10, 10]"),
    ("fractional decisions", "max_decisions = 500", "max_decisions = 1.5", "[task] max_decisions", "1.5"),
    ("flag not a boolean", "self_collision = true", 'self_collision = "yes"', "[obstacles] self_collision", "'yes'"),
    ("speed a boolean", "speed = 15.707963267948966", "speed = true", "[motion] speed", "True"),
    ("speed not positive", "speed = 15.707963267948966", "speed = [1, 0, 2]", "[motion] speed", "[1, 0, 2]"),
    ("tolerance not a number", "tolerance = 0.01 ", 'tolerance = "small" ', "[motion] tolerance", "'small'"),
    ("servo gain negative", "max_decisions = 500", "max_decisions = 500\nservo_kp = -5", "[task] servo_kp", "-5"),
    ("bad motion mode", 'mode = "kinematic"', 'mode = "fast"', "[motion] mode", "'fast'"),
    ("bad collision rule", 'collision = "backoff"', 'collision = "bounce"', "[motion] collision", "'bounce'"),
    ("no steps", "max_steps = 2000", "max_steps = 0", "[motion] max_steps", "0"),
    ("negative backoff", "backoff = 0.1", "backoff = -1", "[motion] backoff", "-1"),
    ("infinite jitter", "[initial]\n", "[initial]\njitter = inf\n", "[initial] jitter", "inf"),
    (
        "bad geom group",
        'geoms = ["wall_*", "obstacle_*"]',
        'geoms = ["wall_*"]\ngroups = [9]',
        "[obstacles] groups",
        "9",
    ),
    (
        "goal box of four numbers",
        "low = [0.3, 0.8]",
        "low = [0.3, 0.8, 0, 1]",
        "[goal] low/high",
        "[[0.3, 0.8, 0.0, 1.0], [0.5, 0.9]]",
    ),
    ("bad agent value", "alpha = 0.2", 'alpha = "big"', "[agent]: agent setting 'alpha'", "'big'"),
    ("model file missing", 'model = "arm3.xml"', 'model = "nothing.xml"', "[task] model", "'nothing.xml'"),
]


@pytest.mark.parametrize("case, old, new, key, value", BAD_TASKS, ids=[c[0] for c in BAD_TASKS])
def test_bad_task_file_is_rejected_naming_file_key_and_value(tmp_path, case, old, new, key, value):
    assert BASE.count(old) >= 1
    path = tmp_path / "bad.toml"
    path.write_text(BASE.replace(old, new, 1))
    with pytest.raises(TaskFileError) as err:
        taskfile.load(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ")
    assert key in message
    if value is not None:
        assert re.search(rf"found {re.escape(value)}|\(value {re.escape(value)}\)", message), message


def test_base_task_file_loads(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(BASE)
    assert taskfile.load(path).action.names == ("joint_1", "joint_2", "joint_3")


def test_a_preset_is_the_start_the_other_keys_override(tmp_path):
    path = tmp_path / "paper.toml"
    path.write_text(BASE + 'preset = "paper"\nsensitivity = 0.6\n')
    agent = taskfile.load(path).agent
    paper = rrcc.config.PRESETS["paper"]
    assert (agent.temperature_end, agent.width_floor, agent.sweeps) == (None, 0.0, paper["sweeps"]) == (None, 0.0, 40)
    assert agent.sensitivity == 0.6 and agent.temperature_at(10**6) == 0.4  # T constant, the paper's
    path.write_text(BASE + 'preset = "papr"\n')
    with pytest.raises(TaskFileError, match=r"paper.toml: \[agent\]: preset 'papr' is not one of \['paper'\]"):
        taskfile.load(path)


def test_a_bundled_task_without_agent_table_gets_the_defaults():
    spec = taskfile.load(resources.bundled_dir("tasks") / "arm8.toml")
    assert spec.agent == rrcc.config.AgentConfig()


def test_a_table_that_is_a_value_is_rejected(tmp_path):
    path = tmp_path / "bad.toml"
    without = re.sub(r"\[initial\]\nqpos = .*\n", "", BASE)
    assert "[initial]" not in without
    path.write_text(without.replace("[task]\n", "initial = 3\n\n[task]\n"))
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: [initial]: expected a table, found 3")):
        taskfile.load(path)


def test_bad_toml_names_the_file_and_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BASE.replace("[agent]\n", "[agent\n"))
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: not valid TOML") + ".*line 42"):
        taskfile.load(path)


def test_model_that_is_not_mjcf_is_rejected(tmp_path):
    (tmp_path / "broken.xml").write_text("<mujoco><worldbody><body name='x'></mujoco>")
    path = tmp_path / "bad.toml"
    path.write_text(BASE.replace('model = "arm3.xml"', 'model = "broken.xml"'))
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: [task] model") + ".*broken.xml.*does not load"):
        taskfile.load(path)


def test_missing_task_file_is_named():
    with pytest.raises(FileNotFoundError, match="no_such_task"):
        taskfile.load("no_such_task")
    with pytest.raises(FileNotFoundError, match=re.escape("'missing.toml' does not exist")):
        taskfile.load("missing.toml")


@pytest.fixture(scope="module")
def arm3():
    env = rrcc.load("arm3", seed=0)
    env.reset()
    return env


@pytest.mark.parametrize(
    "action, expected",
    [
        (np.zeros(2), r"expected joint targets of shape \(3,\) for joint_1, joint_2, joint_3, found shape \(2,\)"),
        (np.zeros((1, 3)), r"expected joint targets of shape \(3,\) .* found shape \(1, 3\)"),
        (0.0, r"expected joint targets of shape \(3,\) .* found shape \(\)"),
        ([0.0, np.nan, 0.0], r"joint target for 'joint_2' is not finite: \[0.0, nan, 0.0\]"),
        ([0.0, 0.0, -np.inf], r"joint target for 'joint_3' is not finite"),
        (
            [3.0, 0.0, 0.0],
            r"joint target 3.0 for 'joint_1' is outside its range \[-2.356194490192345, "
            r"2.356194490192345\]",
        ),
        ([0.0, -2.4, 0.0], r"joint target -2.4 for 'joint_2' is outside its range"),
    ],
)
def test_bad_action_is_rejected(arm3, action, expected):
    before = arm3.physics.data.qpos.copy()
    with pytest.raises(ValueError, match=expected):
        arm3.step(action)
    np.testing.assert_array_equal(arm3.physics.data.qpos, before)  # nothing moved


def test_action_at_the_joint_limit_is_accepted(arm3):
    limit = 0.75 * np.pi
    arm3.step([-limit, 0.0, limit])
    assert arm3.last_decision is not None


# --- numbers that used to escape as tracebacks (OverflowError, MemoryError, ZeroDivisionError) ---

HOSTILE_NUMBERS = [
    (
        "speed too small to ever arrive",
        "speed = 15.707963267948966",
        "speed = 1e-320",
        "[motion] speed",
        "[1e-320, 1e-320, 1e-320]",
    ),
    ("a billion state cells", "grid = 10 ", "grid = 1000000000 ", "[state] grid", "1000000000"),
    ("a billion action cells", "cells = 10 ", "cells = 1000000000 ", "[action] cells", "1000000000"),
    ("cells beyond int64", "grid = 10 ", "grid = 1e30 ", "[state] grid", "1e+30"),
    (
        "a trillion steps per motion",
        "max_steps = 2000",
        "max_steps = 1000000000000",
        "[motion] max_steps",
        "1000000000000",
    ),
    ("no state joints", 'joints = "joint_*"             # theta_1', "joints = []   #", "[state] joints", "[]"),
    (
        "an integer too large for a float",
        "tolerance = 0.01 ",
        "tolerance = 1" + "0" * 400 + " ",
        "[motion] tolerance",
        None,
    ),
    (
        "infinite agent temperature",
        "temperature = 0.4 ",
        "temperature = inf ",
        "[agent]: agent setting 'temperature'",
        "inf",
    ),
    ("a diverging step size", "alpha = 0.2", "alpha = 1e300", "[agent]: agent setting 'alpha'", "1e+300"),
]


@pytest.mark.parametrize("case, old, new, key, value", HOSTILE_NUMBERS, ids=[c[0] for c in HOSTILE_NUMBERS])
def test_hostile_numbers_are_named(tmp_path, case, old, new, key, value):
    test_bad_task_file_is_rejected_naming_file_key_and_value(tmp_path, case, old, new, key, value)


@pytest.mark.parametrize("timestep", ["0", "-0.002"])
def test_a_model_timestep_that_is_not_positive_is_named(tmp_path, timestep):
    model = (resources.bundled_dir("models") / "arm3.xml").read_text()
    (tmp_path / "arm3.xml").write_text(model.replace('timestep="0.002"', f'timestep="{timestep}"'))
    path = tmp_path / "bad.toml"
    path.write_text(BASE)
    with pytest.raises(
        TaskFileError,
        match=re.escape(f"{path}: [task] model") + ".*<option timestep>: expected a "
        "positive number of seconds, found " + re.escape(str(float(timestep))),
    ):
        taskfile.load(path)


def test_a_task_file_that_is_not_utf8_is_named(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b"\xff\xfe" + BASE.encode())
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: not UTF-8 text")):
        taskfile.load(path)


def test_a_jittered_start_in_collision_is_refused_before_a_run_starts(tmp_path, capsys):
    path = tmp_path / "stuck.toml"
    path.write_text(
        BASE.replace(
            "qpos = { joint_1 = -2.356194490192345 }",
            "qpos = { joint_1 = -2.35, joint_2 = -2.0258620689655173 }\njitter = 1e-6",
        )
    )
    out = tmp_path / "run"
    assert cli.main(["train", str(path), "--out", str(out), "--decisions", "10", "--window", "5"]) == 2
    err = capsys.readouterr().err
    assert f"{path}: [initial] jitter" in err and "Traceback" not in err
    assert not out.exists()


def test_a_number_beyond_what_python_reads_is_named(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text(BASE.replace("max_decisions = 500", "max_decisions = " + "9" * 5000))
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: a number beyond what Python reads")):
        taskfile.load(path)


@pytest.mark.parametrize("operation", [5, 8])
def test_a_full_disk_before_a_run_exists_says_to_run_the_command_again(tmp_path, monkeypatch, capsys, operation):
    """ENOSPC at settings.json's write (the 5th file operation: the task's copy takes 4) or
    at the flush of its folder after the replace (the 8th, settings.json then in place):
    the run never started, so the advice is the same command, not --resume; it works."""
    from rrcc import storage

    argv = ["train", "arm3", "--out", str(tmp_path / "run"), "--decisions", "20", "--window", "10"]
    argv += ["--sweeps", "2", "--width-samples", "5", "--eval-episodes", "0", "--workers", "1"]
    monkeypatch.setenv(storage.FAULT_ENV, f"enospc-at:{operation}")
    monkeypatch.setattr(storage, "_operations", 0)
    assert cli.main(argv) == 1
    err = capsys.readouterr().err
    assert f"writing {tmp_path / 'run' / 'settings.json'}" in err and "run the same command again" in err, err
    assert "--resume" not in err.replace("not --resume", "")
    monkeypatch.delenv(storage.FAULT_ENV)
    assert cli.main(argv) == 0


def test_render_into_a_missing_folder_creates_it(tmp_path, capsys):
    out = tmp_path / "new" / "folder" / "scene.png"
    assert cli.main(["render", "arm3", "--out", str(out)]) == 0
    assert out.stat().st_size > 0


@pytest.mark.parametrize(
    ("text", "expected"),
    [("{}", "expected a run's summary with the keys"), ("[1]", "expected a run's summary (a JSON object), found list")],
)
def test_compare_of_a_summary_that_is_not_one_is_named(tmp_path, capsys, text, expected):
    (tmp_path / "summary.json").write_text(text)
    assert cli.main(["compare", str(tmp_path), "--out", str(tmp_path / "c.png")]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path / 'summary.json'}: {expected}" in err and "Traceback" not in err
