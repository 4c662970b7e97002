"""Property-based fuzz of task files, settings and command lines (hypothesis).

The only outcomes allowed: a valid task (which then resets and takes a decision), or
a ``TaskFileError`` / ``ValueError`` that names the file, the table or setting, and
the value. ``rrcc`` itself never shows a traceback for user input."""

from __future__ import annotations

import json
import math
import re
import shutil
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import rrcc
from rrcc import cli, config, resources
from rrcc.env import taskfile
from rrcc.env.environment import UnstablePhysics
from rrcc.runs.options import RunOptions

BASE = tomllib.loads((resources.bundled_dir("tasks") / "arm3.toml").read_text())
MODEL = (resources.bundled_dir("models") / "arm3.xml").read_text()
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _string(text: str) -> str:
    """A TOML basic string (JSON's, with the characters TOML wants escaped that JSON leaves)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{_string(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"


def _toml(data: dict) -> str:
    lines = []
    for table, keys in data.items():
        if not isinstance(keys, dict):
            lines.append(f"{_string(table)} = {_toml_value(keys)}")
            continue
        lines.append(f"[{_string(table)}]")
        lines += [f"{_string(k)} = {_toml_value(v)}" for k, v in keys.items()]
    return "\n".join(lines) + "\n"


def test_the_serialiser_round_trips_the_base_task():
    assert tomllib.loads(_toml(BASE)) == BASE


SCALARS = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 2, 10, 10_000, 10_001, 10**9, 10**12, 0.0, 1e-320, 1e-3, 0.5, 1e30, 1e300]),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=6),
    st.sampled_from(
        [
            "joint_*",
            "joint_1",
            "tip",
            "wall_*",
            "kinematic",
            "dynamic",
            "stop",
            "random",
            "grid",
            "q",
            "sarsa",
            "literal",
            "flat",
            "none",
            "",
        ]
    ),
    st.booleans(),
)
VALUES = st.one_of(
    SCALARS,
    st.lists(SCALARS, max_size=4),
    st.dictionaries(st.sampled_from(["joint_1", "joint_2", "nothing"]), SCALARS, max_size=2),
)
TABLES = sorted(BASE) + ["extras"]
EXTRA_KEYS = {
    "task": ["servo_kp", "servo_kv"],
    "goal": ["body", "geom"],
    "initial": ["keyframe", "jitter"],
    "obstacles": ["groups"],
    "state": ["low", "high"],
    "action": ["low", "high"],
}
KEYS = sorted({k for t in BASE.values() for k in t} | {k for ks in EXTRA_KEYS.values() for k in ks})


@st.composite
def _edit(draw):
    """(table, key, value or None to delete): mostly a key the table may hold."""
    table = draw(st.sampled_from(TABLES))
    own = sorted(BASE.get(table, {})) + EXTRA_KEYS.get(table, [])
    key = draw(st.sampled_from(own) if own and draw(st.integers(0, 9)) else st.sampled_from(KEYS + ["unknown"]))
    return table, key, draw(st.one_of(VALUES, st.none()))


EDITS = st.lists(_edit(), min_size=1, max_size=3)
TIMESTEPS = st.one_of(st.none(), st.sampled_from([0.0, -0.002, 1e-9, 0.5, 1e300]), st.floats(1e-6, 0.1))


def _edited(edits, timestep, folder: Path) -> Path:
    data = json.loads(json.dumps(BASE))
    for table, key, value in edits:
        if value is None:  # None: delete the key (or the whole table)
            data.get(table, {}).pop(key, None) if key != "unknown" else data.pop(table, None)
        else:
            data.setdefault(table, {})[key] = value
    model = MODEL if timestep is None else MODEL.replace('timestep="0.002"', f'timestep="{timestep!r}"')
    (folder / "model.xml").write_text(model)
    if isinstance(data.get("task"), dict) and data["task"].get("model") == "arm3.xml":
        data["task"]["model"] = "model.xml"
    path = folder / "fuzzed.toml"
    path.write_text(_toml(data))
    return path


@FUZZ
@given(edits=EDITS, timestep=TIMESTEPS)
@example(edits=[("motion", "mode", None)], timestep=0.5)  # found by CI: dynamic (the default) at 0.5 s diverges
def test_a_fuzzed_task_file_is_a_task_or_a_named_error(edits, timestep):
    folder = Path(tempfile.mkdtemp())
    try:
        path = _edited(edits, timestep, folder)
        try:
            spec = taskfile.load(path)
        except TaskFileErrorTypes as err:
            message = str(err)
            assert message.startswith(f"{path}: "), message
            assert re.search(r"\[[a-z_]+\]|not valid TOML|unknown table", message), message  # the table
            assert re.search(
                r"found |\(value |missing|needs exactly|not valid TOML|does not (load|compile)|"
                r"could ever collide|<option timestep>",
                message,
            ), message  # the value, or what is missing
            return
        env = rrcc.DecisionEnvironment(spec, seed=0)
        try:
            timestep_ = env.reset()
        except taskfile.TaskFileError as err:  # rrcc.env.task: no contact-free jittered start (see docs/reliability.md)
            assert f"{path}: [initial] jitter" in str(err)
            return
        try:
            env.step(spec.action.centre_of(np.zeros(spec.action.ndim, dtype=int)))
        except UnstablePhysics as err:  # a dynamic motion at a timestep MuJoCo cannot integrate (e.g. 0.5 s)
            assert re.match(rf"{re.escape(str(path))}: the dynamic motion of decision 1 diverged", str(err)), err
            assert "the model's timestep is" in str(err), err
            return
        assert np.all(np.isfinite(timestep_.observation["position"]))
    finally:
        shutil.rmtree(folder)


TaskFileErrorTypes = (taskfile.TaskFileError,)  # one error type for every kind of bad task file
AGENT_FIELDS = list(config.FIELD_NAMES)


@FUZZ
@given(values=st.dictionaries(st.sampled_from(AGENT_FIELDS + ["bogus"]), VALUES, min_size=1, max_size=4))
def test_fuzzed_agent_settings_are_valid_or_name_the_setting(values):
    try:
        cfg = config.from_mapping(values, source="fuzz")
    except ValueError as err:
        message = str(err)
        assert message.startswith("fuzz: "), message
        assert any(f"'{name}'" in message for name in values), message
        return
    for name in ("alpha", "temperature", "width_floor", "gamma"):
        assert math.isfinite(getattr(cfg, name))
    assert config.MIN_SENSITIVITY <= cfg.sensitivity_for(8) <= 1.0
    assert cfg.alpha > 0 and cfg.temperature >= 0 and cfg.width_samples <= config.MAX_WIDTH_SAMPLES


RUN_FIELDS = [
    "decisions",
    "seeds",
    "window",
    "checkpoint_every",
    "eval_cap",
    "eval_episodes",
    "eval_temperature",
    "motion",
    "rerun_every",
    "agent",
    "out",
]


@FUZZ
@given(values=st.dictionaries(st.sampled_from(RUN_FIELDS), VALUES, max_size=4))
def test_fuzzed_run_options_are_valid_or_name_the_option(values):
    try:
        options = RunOptions.from_dict({"task": "arm3", **values}, source="settings.json")
    except ValueError as err:
        message = str(err)
        assert message.startswith("settings.json: "), message
        assert any(re.search(rf"\b{name}\b|--{name.replace('_', '-')}", message) for name in values), message
        return
    assert 1 <= options.window <= options.decisions
    assert all(0 <= s < 2**32 for s in options.seeds) and math.isfinite(options.eval_temperature)


FLAG_VALUES = st.one_of(
    st.sampled_from(
        [
            "0",
            "-1",
            "1",
            "2",
            "1e300",
            "inf",
            "nan",
            "-inf",
            "99999999999",
            "2.5",
            "abc",
            "",
            "none",
            "0,1",
            "-1,2",
            "4294967296,",
            "3x3",
            "1e-320",
        ]
    ),
    st.text(alphabet="0123456789.,-e", max_size=6),
)
FLAGS = [
    "--alpha",
    "--temperature",
    "--temperature-end",
    "--width-floor",
    "--gamma",
    "--sensitivity",
    "--sweeps",
    "--width-samples",
    "--seeds",
    "--window",
    "--eval-temperature",
    "--eval-cap",
    "--state-features",
    "--grid-state-cells",
    "--anneal-decisions",
    "--checkpoint-every",
]


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


@pytest.fixture(scope="module")
def fuzz_folder(tmp_path_factory):
    return tmp_path_factory.mktemp("cli")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(flags=st.lists(st.tuples(st.sampled_from(FLAGS), FLAG_VALUES), min_size=1, max_size=3))
def test_a_fuzzed_command_line_exits_without_a_traceback(fuzz_folder, capsys, flags):
    """`rrcc train` with hostile flag values: exit 0 (a valid tiny run), 1 or 2, and a
    message, never a traceback. Sizes are bounded so that a valid run stays tiny."""
    out = Path(tempfile.mkdtemp(dir=fuzz_folder)) / "run"
    argv = [
        "train",
        "arm3",
        "--out",
        str(out),
        "--decisions",
        "2",
        "--window",
        "1",
        "--eval-episodes",
        "0",
        "--eval-cap",
        "1",
        "--workers",
        "1",
        "--state-features",
        "20",
        "--action-features",
        "20",
        "--width-samples",
        "20",
        "--sweeps",
        "2",
    ]
    for flag, value in flags:
        if (
            flag
            in (
                "--state-features",
                "--width-samples",
                "--sweeps",
                "--seeds",
                "--grid-state-cells",
                "--eval-cap",
                "--checkpoint-every",
            )
            and _number(value) is not None
        ):
            value = value if abs(_number(value)) <= 50 else "99999999999"  # large: only as a refused value
        argv += [f"{flag}={value}"]
    try:
        code = cli.main(argv)
    except SystemExit as exit_:  # argparse's own refusal (e.g. an empty value), with its usage message
        code = exit_.code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert code in (0, 1, 2), (code, err)
    if code:
        assert "error" in err, err
