"""Corruption: a small run of arm3 built once; then every member of its checkpoint and
every record file of its folder altered, cut, swapped with another seed's or another
task's, or deleted, and ``rrcc eval`` and ``rrcc train --resume`` run on it in a child
process. Each case ends in a named error (exit 1 or 2, the file named) or in the very
result of the unmutated run: never a traceback, a signal, or a different result with
exit 0.

A checkpoint member is altered two ways: *re-saved* (a valid zip, its record left as
rrcc wrote it: the member's SHA-256 tells it apart) and *forged* (the record's SHA-256
updated too, as a deliberate editor would: the values' own checks must catch what no
run can hold). A forged member whose values are plausible (another seed's weights) is
beyond any check; those cases need only end without a traceback or a signal.

``RRCC_CORRUPTION_TABLE=FILE pytest tests/test_corruption.py`` writes the table of
docs/reliability.md (what was tried, what each gives) from the cases run.
"""

from __future__ import annotations

import io
import json
import multiprocessing
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rrcc import cli, resources
from rrcc.cli import figures, tasks, training  # noqa: F401 (loaded here, so that each forked child has them)
from rrcc.runs import folder, members
from rrcc.runs.records import RESULT_TIMING

FORK = multiprocessing.get_context("fork")
ROOT = Path(cli.__file__).resolve().parents[1]
OPTIONS = [
    "--window", "50", "--eval-episodes", "2", "--eval-cap", "5", "--checkpoint-every", "100",
    "--sweeps", "5", "--width-samples", "20", "--replay", "2", "--trace-decay", "0.5", "--no-trace-cut",
]  # fmt: skip
DECISIONS, EXTENDED = 215, 300  # 215 ends mid-episode: a pending choice and a trace are saved
LOOP_TIMING = ("seconds", "agent_seconds")
SUMMARY_TIMING = ("mean_decisions_per_second", "mean_wall_seconds")
TABLE: list[dict] = []


def _task(path: Path, low: str, high: str) -> Path:
    """arm3 with episodes of at most 30 decisions and the goal box [low, high] (so that
    goals, truncations and a long episode list all happen in a few hundred decisions)."""
    text = (resources.bundled_dir("tasks") / "arm3.toml").read_text()
    for old, new in (("max_decisions = 500", "max_decisions = 30"), ("low = [0.3, 0.8]", f"low = [{low}]")):
        assert old in text
        text = text.replace(old, new)
    path.write_text(text.replace("high = [0.5, 0.9]", f"high = [{high}]"))
    return path


def _child(argv: list[str], out: str) -> None:
    """``rrcc ARGV`` in a forked process, its stdout and stderr to files; its exit status."""
    for fd, name in ((1, "stdout"), (2, "stderr")):
        handle = os.open(f"{out}.{name}", os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(handle, fd)
    with open(1, "w", closefd=False) as stdout, open(2, "w", closefd=False) as stderr:
        sys.stdout, sys.stderr = stdout, stderr
        code = cli.main(argv)
    os._exit(code)


def _rrcc(argv: list[str], log: Path) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``rrcc ARGV`` in a forked child (-N: signal N)."""
    process = FORK.Process(target=_child, args=(argv, str(log)))
    process.start()
    process.join(timeout=300)
    return process.exitcode, *(Path(f"{log}.{n}").read_text() for n in ("stdout", "stderr"))


def _outcome(run: Path) -> dict:
    """What a resumed run must reproduce, timing aside: its seed's files, every member of its
    checkpoint, its summary."""
    seed = run / "seed_0"
    result = json.loads((seed / "result.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    found = {
        "curve.csv": (seed / "curve.csv").read_bytes(),
        "episodes.csv": (seed / "episodes.csv").read_bytes(),
        "result": {k: v for k, v in result.items() if k not in RESULT_TIMING},
        "summary": {k: v for k, v in summary.items() if k not in (*SUMMARY_TIMING, "seeds")},
    }
    with np.load(seed / "checkpoint.npz") as data:
        for name in data.files:
            found[name] = data[name].tobytes()
        state = json.loads(str(data["loop_state"]))
    found["loop_state"] = {k: v for k, v in state.items() if k not in LOOP_TIMING}
    return found


def _commands(run: Path, task: Path, decisions: int) -> dict[str, list[str]]:
    return {
        "eval": ["eval", str(run / "seed_0"), "--cap", "5"],
        "resume": ["train", str(task), "--out", str(run), "--resume", "--decisions", str(decisions), "--workers", "1"],
    }


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The run (seed 0, 215 decisions), the same run of seed 1, a run of another task, and
    what eval and a resume to 300 (and to 215: a finished seed) give on a copy of the first."""
    tmp = tmp_path_factory.mktemp("corruption")
    task = _task(tmp / "arm3c.toml", "0.1, 0.5", "0.65, 0.95")
    other_task = _task(tmp / "arm3d.toml", "0.15, 0.55", "0.6, 0.95")
    built = {}
    for name, path, seeds in (("run", task, "0,"), ("seed_run", task, "1,"), ("task_run", other_task, "0,")):
        built[name] = tmp / name
        argv = ["train", str(path), "--out", str(built[name]), "--decisions", str(DECISIONS), "--seeds", seeds]
        assert cli.main([*argv, *OPTIONS, "--workers", "1"]) == 0  # here: the children inherit what it compiled
    built["other_seed"] = built["seed_run"] / "seed_1"
    built["other_task"] = built["task_run"] / "seed_0"
    reference = {}
    for decisions in (EXTENDED, DECISIONS):
        copy = tmp / f"reference-{decisions}"
        shutil.copytree(built["run"], copy)
        commands = _commands(copy, task, decisions)
        code, out, err = _rrcc(commands["eval"], tmp / f"eval-{decisions}")
        assert code == 0, err
        reference[f"eval-{decisions}"] = out
        code, _, err = _rrcc(commands["resume"], tmp / f"resume-{decisions}")
        assert code == 0, err
        reference[decisions] = _outcome(copy)
    yield {"tmp": tmp, "task": task, "reference": reference, **built}
    table = os.environ.get("RRCC_CORRUPTION_TABLE")
    if table:
        Path(table).write_text(_table(TABLE))


def _judge(runs: dict, copy: Path, named: list[Path], case: str, decisions: int = EXTENDED, plausible=False) -> None:
    """Run eval, then the resume, on ``copy``; each a named error naming one of ``named``,
    or exit 0 with the unmutated run's result (``plausible``: a forged value no check can
    tell from a real one, which need only end cleanly)."""
    seen = {}
    for command, argv in _commands(copy, runs["task"], decisions).items():
        code, out, err = _rrcc(argv, copy.parent / f"{copy.name}-{command}")
        assert code >= 0, f"{case}: {command} was killed by signal {-code}:\n{err}"
        assert "Traceback" not in err, f"{case}: {command}:\n{err}"
        if code == 0:
            if command == "eval":
                same = out == runs["reference"][f"eval-{decisions}"]
            else:
                same = _outcome(copy) == runs["reference"][decisions]
            assert same or plausible, f"{case}: {command} exited 0 with another result\n{err}"
            seen[command] = "same result" if same else "exit 0, another result (a plausible forgery)"
        else:
            assert code in (1, 2), f"{case}: {command} exited {code}:\n{err}"
            assert any(str(p) in err for p in named), f"{case}: {command} did not name {named}:\n{err}"
            seen[command] = f"exit {code}: {_gist(err, copy)}"
    TABLE.append({"case": case, **seen})


def _gist(err: str, copy: Path) -> str:
    """The error's message, the copy's folder and long numbers shortened, for the table."""
    line = next((x for x in err.splitlines() if ": error: " in x), err.strip().splitlines()[-1])
    text = line.split(": error: ", 1)[-1].replace(str(copy) + "/", "").replace(str(copy), "RUN")
    text = re.sub(r"/\S*/(arm3[cd]\.toml)", r"\1", text)
    text = re.sub(r"\b[0-9a-f]{40,}\b", "…", text)
    return (text[:150] + ("…" if len(text) > 150 else "")).replace("|", "\\|")  # a dtype's "|b1": not a cell


def _table(rows: list[dict]) -> str:
    lines = ["| what was done | `rrcc eval` | `rrcc train --resume` |", "|---|---|---|"]
    for row in rows:
        resume = "the same" if row.get("resume") == row.get("eval") else row.get("resume", "")
        lines.append(f"| {row['case']} | {row.get('eval', '')} | {resume} |".replace("\n", " "))
    return "\n".join(lines) + "\n"


def _copy(runs: dict, name: str) -> Path:
    copy = runs["tmp"] / "cases" / name
    if copy.exists():
        shutil.rmtree(copy)
    shutil.copytree(runs["run"], copy)
    return copy


# --- checkpoint members ------------------------------------------------------------


def _read(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as archive:
        return {i.filename[:-4]: archive.read(i) for i in archive.infolist()}


def _write(path: Path, raw: dict[str, bytes], forge: bool) -> None:
    """The members as a valid zip (stored, as numpy writes it); ``forge``: the record's
    SHA-256 of every member updated to match."""
    if forge and "loop_meta" in raw:
        try:
            meta = json.loads(str(_array(raw["loop_meta"])))
        except ValueError:  # the record itself mutated: nothing to update
            meta = None
        if isinstance(meta, dict):
            digests = {}
            for name, data in raw.items():
                if name == "loop_state":
                    try:
                        fields = json.loads(str(_array(data)))
                    except ValueError:
                        fields = None
                    digests[name] = members.loop_state_digest(fields if isinstance(fields, dict) else {"": fields})
                elif name != "loop_meta":
                    digests[name] = members.digest(data)
            meta["members"] = digests
            raw = {**raw, "loop_meta": members.npy_bytes(np.array(json.dumps(meta)))}
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as archive:
        for name, data in raw.items():
            archive.writestr(name + ".npy", data)


def _array(raw: bytes) -> np.ndarray:
    return np.lib.format.read_array(io.BytesIO(raw), allow_pickle=False)


def _json_number(value, number: float):
    """``value`` (parsed JSON) with its first number replaced, or None if it has none."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return number
    items = (
        list(value.items()) if isinstance(value, dict) else list(enumerate(value)) if isinstance(value, list) else []
    )
    for key, item in items:
        changed = _json_number(item, number)
        if changed is not None:
            value = dict(value) if isinstance(value, dict) else list(value)
            value[key] = changed
            return value
    return None


def _text(x: np.ndarray):
    try:
        return json.loads(str(x))
    except ValueError:
        return str(x)


def _set_value(x: np.ndarray, number: float) -> np.ndarray:
    """``x`` with its first value ``number`` (an integer array becomes float64; text: the
    first number of its JSON, or the text "nan")."""
    if x.dtype.kind == "U":
        value = _json_number(_text(x), number)
        return np.array(json.dumps(value) if value is not None else repr(number))
    y = x.astype(np.float64) if x.dtype.kind != "f" else x.copy()
    if y.size == 0:
        return np.full(1, number)
    y.flat[0] = number
    return y


def _other_dtype(x: np.ndarray) -> np.ndarray:
    kinds = {"f": np.float32, "i": np.int32, "u": np.int64, "b": np.uint8}
    return np.array(str(x).encode()) if x.dtype.kind == "U" else x.astype(kinds[x.dtype.kind])


def _other_shape(x: np.ndarray) -> np.ndarray:
    if x.ndim == 0:
        return x.reshape(1)
    return x[:-1] if x.shape[0] else np.zeros((1, *x.shape[1:]), dtype=x.dtype)


def _extra(x: np.ndarray) -> np.ndarray:
    """One more: a key in a JSON object, an element along the first axis."""
    value = _text(x) if x.dtype.kind == "U" else None
    if isinstance(value, dict):
        return np.array(json.dumps({**value, "extra": 1}))
    if x.ndim == 0:
        return np.stack([x, x])
    return np.concatenate([x, x[:1] if x.shape[0] else np.zeros((1, *x.shape[1:]), dtype=x.dtype)])


ARRAY_MUTATIONS = {
    "NaN": lambda x: _set_value(x, float("nan")),
    "inf": lambda x: _set_value(x, float("inf")),
    "1e300": lambda x: _set_value(x, 1e300),
    "wrong dtype": _other_dtype,
    "wrong shape": _other_shape,
    "extra field": _extra,
}
MUTATIONS = [*ARRAY_MUTATIONS, "truncated", "deleted", "another seed's", "another task's"]


def _mutated(runs: dict, raw: dict[str, bytes], name: str, kind: str) -> dict[str, bytes] | None:
    """The members with ``name`` mutated by ``kind``; None if that mutation does not apply."""
    raw = dict(raw)
    if kind in ARRAY_MUTATIONS:
        raw[name] = members.npy_bytes(ARRAY_MUTATIONS[kind](_array(raw[name])))
    elif kind == "truncated":
        raw[name] = raw[name][: len(raw[name]) // 2]
    elif kind == "deleted":
        del raw[name]
    else:
        other = _read(runs["other_seed" if kind == "another seed's" else "other_task"] / "checkpoint.npz")
        if name not in other or other[name] == raw[name]:
            return None
        raw[name] = other[name]
    return raw


MEMBERS = sorted(  # the members of the checkpoint this module's run writes (checked in test_the_run_holds_them)
    [
        *("format", "config", "state_space", "action_space", "weights", "rng", "decisions", "previous_cell"),
        *(f"{side}_{part}" for side in ("state", "action") for part in ("kind", "cells", "lo", "hi", "sensitive")),
        *(f"next_{part}" for part in ("observation", "features", "cell", "q")),
        *(f"replay_{part}" for part in ("states", "next_states", "cells", "next_cells", "rewards", "discounts")),
        *("replay_added", "replay_episode_start", "pending_state"),
        *(f"trace_{part}" for part in ("features", "counts", "cells", "coefficients")),
        *(f"loop_env_{part}" for part in ("qpos", "qvel", "act", "ctrl", "qacc_warmstart", "time", "decisions")),
        *(f"loop_env_task_random{part}" for part in ("", "_meta", "_gauss")),
        *(f"loop_obs_{part}" for part in ("position", "velocity", "tip")),
        *("loop_timestep", "loop_state", "loop_meta"),
    ]
)
# Forged swaps that no check can tell from this seed's own values: another seed's weights,
# action stream, choices and replayed transitions are as plausible as this seed's.
PLAUSIBLE = {
    "weights", "rng", "previous_cell", "next_cell", "next_q", "replay_cells", "replay_next_cells",
    "replay_states", "replay_next_states", "replay_rewards", "pending_state", "trace_cells", "trace_coefficients",
    "loop_env_task_random", "loop_env_task_random_meta", "loop_env_time", "loop_env_ctrl", "loop_timestep",
}  # fmt: skip


def _member_case(runs: dict, name: str, kind: str, forge: bool) -> None:
    copy = _copy(runs, f"{name}-{kind}-{'forged' if forge else 'resaved'}".replace(" ", "_").replace("'", ""))
    path = copy / "seed_0" / "checkpoint.npz"
    mutated = _mutated(runs, _read(path), name, kind)
    if mutated is None:
        pytest.skip(f"{kind} of {name}: the same bytes")
    _write(path, mutated, forge)
    how = "forged (its SHA-256 updated)" if forge else "re-saved"
    plausible = forge and kind in ("another seed's", "another task's") and name in PLAUSIBLE
    _judge(runs, copy, [path], f"member `{name}`: {kind}, {how}", plausible=plausible)


def test_the_run_holds_every_member_and_kind(runs):
    """The cases below cover every member this run's checkpoint holds."""
    assert sorted(_read(runs["run"] / "seed_0" / "checkpoint.npz")) == MEMBERS
    episodes = (runs["run"] / "seed_0" / "episodes.csv").read_text()
    assert "goal" in episodes and "truncated" in episodes


# Fast: every member once, forged, the mutation rotating through the kinds; every kind on
# the weights and the joint positions (NaN joint positions once crashed MuJoCo), forged,
# and a few re-saved. Slow: every member with every kind that is a distinct test of it,
# forged, and re-saved with NaN (the member's SHA-256 refuses any change).
FAST = sorted(
    {(name, MUTATIONS[i % len(MUTATIONS)], True) for i, name in enumerate(MEMBERS)}
    | {(name, kind, True) for name in ("weights", "loop_env_qpos") for kind in MUTATIONS}
    | {("weights", "NaN", False), ("loop_env_qpos", "NaN", False), ("loop_state", "extra field", False)}
)


def _distinct(name: str, kind: str) -> bool:
    """Whether ``kind`` tests something of member ``name`` that its other kinds do not: inf
    and 1e300 turn an integer member into a float one, as NaN does; a cut .npy is a cut .npy."""
    if kind in ("inf", "1e300"):
        return name not in INTEGER_MEMBERS
    return kind != "truncated" or name in ("weights", "loop_state", "rng")


INTEGER_MEMBERS = {
    "decisions", "previous_cell", "next_features", "next_cell", "replay_cells", "replay_next_cells", "replay_added",
    "replay_episode_start", "trace_features", "trace_counts", "trace_cells", "loop_env_decisions",
    "loop_env_task_random", "loop_env_task_random_meta", "state_sensitive", "action_sensitive",
    *(f"{side}_{part}" for side in ("state", "action") for part in ("cells", "lo", "hi")),
}  # fmt: skip
SLOW = [
    (name, kind, forge)
    for name in MEMBERS
    for kind in MUTATIONS
    for forge in (True, False)
    if ((forge and _distinct(name, kind)) or kind == "NaN") and (name, kind, forge) not in FAST
]


@pytest.mark.parametrize(("name", "kind", "forge"), FAST)
def test_a_mutated_member_is_named_or_harmless(runs, name, kind, forge):
    _member_case(runs, name, kind, forge)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "kind", "forge"), SLOW)
def test_every_mutation_of_every_member_is_named_or_harmless(runs, name, kind, forge):
    _member_case(runs, name, kind, forge)


def _member(name: str, change):
    """The members with member ``name`` replaced by ``change(its array)``."""
    return lambda raw: {**raw, name: members.npy_bytes(change(_array(raw[name])))}


def _corner(x: np.ndarray) -> np.ndarray:
    y = x.copy()
    y[0, 0] = 10**9
    return y


def _json_member(name: str, change):
    return _member(name, lambda x: np.array(json.dumps(change(json.loads(str(x))))))


ISSUE_CASES = {  # issue 21's own examples, each forged (its SHA-256 updated)
    "NaN joint positions": _member("loop_env_qpos", lambda x: np.full_like(x, np.nan)),
    "float32 weights": _member("weights", lambda x: x.astype(np.float32)),
    "weights of 1e300": _member("weights", lambda x: np.full_like(x, 1e300)),
    "a coding rectangle's low corner at 1e9": _member("state_lo", _corner),
    "a NaN observation": _member("loop_obs_position", lambda x: np.full_like(x, np.nan)),
    "a garbage RNG state": _member("rng", lambda x: np.array('{"bit_generator": "PCG64", "state": 7}')),
    "loop_state with an unknown field": _json_member("loop_state", lambda f: {**f, "speed": 1}),
    "loop_meta without done": _json_member("loop_meta", lambda m: {k: v for k, v in m.items() if k != "done"}),
}


@pytest.mark.parametrize("case", ISSUE_CASES)
def test_the_issue_s_examples_are_named(runs, case):
    copy = _copy(runs, re.sub(r"\W+", "_", f"issue-{case}"))
    path = copy / "seed_0" / "checkpoint.npz"
    _write(path, ISSUE_CASES[case](_read(path)), forge=True)
    _judge(runs, copy, [path], f"issue 21: {case}, forged")
    assert not TABLE[-1]["eval"].startswith("same") and not TABLE[-1]["resume"].startswith("same")


# --- the checkpoint file, and the record files -------------------------------------


def _flip(path: Path, at: float) -> None:
    data = bytearray(path.read_bytes())
    data[int(at * (len(data) - 1))] ^= 0x10
    path.write_bytes(bytes(data))


def _cut(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _edit_json(change):
    def edit(runs: dict, path: Path) -> None:
        path.write_text(json.dumps(change(json.loads(path.read_text()))))

    return edit


def _forge_json(change, skip=()):
    """A JSON record changed and its checksum updated to match."""

    def edit(runs: dict, path: Path) -> None:
        record = change(json.loads(path.read_text()))
        record["checksum"] = folder.checksum(record, skip)
        path.write_text(json.dumps(record))

    return edit


def _first_number(number):
    return lambda record: _json_number(record, number) if _json_number(record, number) is not None else record


def _set(key, value):
    def change(record):
        record = dict(record)
        record[key] = value
        return record

    return change


def _edit_csv(change):
    def edit(runs: dict, path: Path) -> None:
        rows = [line.split(",") for line in path.read_text().splitlines()]
        path.write_text("\n".join(",".join(r) for r in change(rows)) + "\n")

    return edit


def _cell(value: str):
    """The first number of the last row replaced by ``value``."""
    return lambda rows: [*rows[:-1], [value, *rows[-1][1:]]]


FILE_CASES = {
    "truncated": lambda runs, p: _cut(p),
    "zero bytes": lambda runs, p: p.write_bytes(b""),
    "a bit flipped at a third": lambda runs, p: _flip(p, 1 / 3),
    "a bit flipped at the end": lambda runs, p: _flip(p, 1.0),
    "deleted": lambda runs, p: p.unlink(),
    "another seed's": "other_seed",
    "another task's": "other_task",
}
JSON_CASES = {
    "{}": lambda runs, p: p.write_text("{}"),
    "[1]": lambda runs, p: p.write_text("[1]"),
    "garbage": lambda runs, p: p.write_bytes(b"\xff{not json"),
    "a 5000-digit number": lambda runs, p: p.write_text('{"seed": ' + "9" * 5000 + "}"),
    "NaN": _edit_json(_first_number(float("nan"))),
    "inf": _edit_json(_first_number(float("inf"))),
    "1e300": _edit_json(_first_number(1e300)),
    "an extra field": _edit_json(_set("extra", 1)),
}
RESULT_FORGED = {
    "NaN in the curve, checksum updated": _forge_json(lambda r: {**r, "curve": [float("nan"), *r["curve"][1:]]}),
    "1e300 goals, checksum updated": _forge_json(_set("goals", 1e300), RESULT_TIMING),
    "a wrong type, checksum updated": _forge_json(_set("decisions", "215"), RESULT_TIMING),
    "a curve one point short, checksum updated": _forge_json(lambda r: {**r, "curve": r["curve"][:-1]}, RESULT_TIMING),
    "a target outside the box, checksum updated": _forge_json(
        lambda r: {**r, "greedy_path": [{**r["greedy_path"][0], "targets": [9.0, 0.0, 0.0]}]}, RESULT_TIMING
    ),
    "an extra field, checksum updated": _forge_json(_set("extra", 1), RESULT_TIMING),
}
SETTINGS_FORGED = {
    "window 51, checksum updated": _forge_json(
        lambda r: {**r, "options": {**r["options"], "window": 51}},
    ),
    "an unknown option, checksum updated": _forge_json(lambda r: {**r, "options": {**r["options"], "extra": 1}}),
}
CSV_CASES = {
    "NaN": _edit_csv(_cell("nan")),
    "inf": _edit_csv(_cell("inf")),
    "1e300": _edit_csv(_cell("1e300")),
    "a wrong type": _edit_csv(_cell("x")),
    "a row one field short": _edit_csv(lambda rows: [*rows[:-1], rows[-1][:-1]]),
    "an extra field": _edit_csv(lambda rows: [*rows[:-1], [*rows[-1], "1"]]),
    "an extra row": _edit_csv(lambda rows: [*rows, rows[-1]]),
}
TOML_CASES = {
    "an extra line": lambda runs, p: p.write_text(p.read_text() + "\n# changed\n"),
}
RECORDS = {
    "seed_0/checkpoint.npz": FILE_CASES | {"an extra member": "extra member"},
    "seed_0/result.json": FILE_CASES | JSON_CASES | RESULT_FORGED,
    "seed_0/curve.csv": FILE_CASES | CSV_CASES,
    "seed_0/episodes.csv": FILE_CASES | CSV_CASES,
    "settings.json": FILE_CASES | JSON_CASES | SETTINGS_FORGED,
    "summary.json": FILE_CASES | JSON_CASES,
    "task.toml": FILE_CASES | TOML_CASES,
}
FILE_PARAMS = [(file, case) for file, cases in RECORDS.items() for case in cases]


def _record_case(runs: dict, file: str, case: str, decisions: int) -> None:
    copy = _copy(runs, re.sub(r"\W+", "_", f"{file}-{case}-{decisions}"))
    path = copy / file
    action = RECORDS[file][case]
    if action in ("other_seed", "other_task"):
        source = runs[action] / path.name if path.parent != copy else runs[action].parent / path.name
        if source.read_bytes() == path.read_bytes():
            pytest.skip("the same bytes")
        shutil.copy(source, path)
    elif action == "extra member":
        raw = _read(path)
        _write(path, {**raw, "extra": members.npy_bytes(np.zeros(3))}, forge=True)
    else:
        action(runs, path)
    named = [path, copy / "seed_0" / "checkpoint.npz", copy / "seed_0"] if file == "seed_0/checkpoint.npz" else [path]
    if file == "task.toml":  # the copy, or the task file it must equal
        named.append(runs["task"])
    mode = f", resumed at {decisions} (finished)" if decisions == DECISIONS else ""
    _judge(runs, copy, named, f"`{file}`: {case}{mode}", decisions)


FAST_FILES = [
    *((f"seed_0/{name}", case) for name in ("checkpoint.npz",) for case in FILE_CASES),
    *(("seed_0/result.json", case) for case in (*JSON_CASES, "another task's", "1e300 goals, checksum updated")),
    *(("settings.json", case) for case in ("[1]", "another seed's", "window 51, checksum updated")),
    ("seed_0/curve.csv", "NaN"),
    ("seed_0/episodes.csv", "a bit flipped at a third"),
    ("summary.json", "{}"),
    ("task.toml", "deleted"),
    ("task.toml", "another task's"),
]


@pytest.mark.parametrize(("file", "case"), FAST_FILES)
def test_a_mutated_record_file_is_named_or_harmless(runs, file, case):
    _record_case(runs, file, case, EXTENDED)


@pytest.mark.slow
@pytest.mark.parametrize(("file", "case"), [p for p in FILE_PARAMS if p not in FAST_FILES])
def test_every_mutation_of_every_record_file_is_named_or_harmless(runs, file, case):
    _record_case(runs, file, case, EXTENDED)


@pytest.mark.slow
@pytest.mark.parametrize(("file", "case"), [p for p in FILE_PARAMS if p[0] != "summary.json"])
def test_a_mutated_record_of_a_finished_seed_is_named_or_harmless(runs, file, case):
    """The same on a seed resumed with the decisions it finished with: its records read back."""
    _record_case(runs, file, case, DECISIONS)


def test_the_user_task_file_deleted_after_the_start_is_replaced_by_the_run_copy(runs, tmp_path):
    """The run keeps its own copy of the task file: resume and eval use it."""
    task = shutil.copy(runs["task"], tmp_path / runs["task"].name)
    copy = _copy(runs, "user-task-deleted")
    settings = json.loads((copy / "settings.json").read_text())
    settings["options"]["task"] = settings["task_path"] = str(task)
    settings["checksum"] = folder.checksum(settings)
    (copy / "settings.json").write_text(json.dumps(settings))
    Path(task).unlink()
    for command, argv in _commands(copy, Path(task), EXTENDED).items():
        code, out, err = _rrcc(argv, tmp_path / command)
        assert code == 0, err
        if command == "eval":
            assert out == runs["reference"][f"eval-{EXTENDED}"]
    assert _outcome(copy) == runs["reference"][EXTENDED]


# --- values drawn by hypothesis ----------------------------------------------------

NUMERIC = [n for n in MEMBERS if n not in ("format", "config", "state_space", "action_space", "rng")]
NUMERIC = [n for n in NUMERIC if not n.endswith("_kind") and n not in ("loop_state", "loop_meta")]


@st.composite
def _member_values(draw):
    """A member and a value for one of its elements: any float, or an integer of any size."""
    name = draw(st.sampled_from(NUMERIC))
    value = draw(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-(2**70), 2**70)))
    return name, draw(st.integers(0, 10**6)), value


def _with_value(raw: dict[str, bytes], name: str, index: int, value) -> dict[str, bytes] | None:
    x = _array(raw[name])
    if x.size == 0:
        return None
    y = x.copy()
    try:
        y.flat[index % x.size] = value
    except (OverflowError, ValueError, TypeError):
        return None  # a value its dtype cannot hold: what wrong dtype covers
    return {**raw, name: members.npy_bytes(y)} if y.tobytes() != x.tobytes() else None


@pytest.mark.parametrize("forge", [False, True])
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(drawn=_member_values())
def test_any_value_of_any_member_is_named_or_harmless(runs, forge, drawn):
    """Re-saved: refused (its SHA-256), whatever the value. Forged: refused, or (a value as
    plausible as the real one) it runs on, never with a traceback or a signal."""
    name, index, value = drawn
    copy = _copy(runs, f"hypothesis-{'forged' if forge else 'resaved'}")
    path = copy / "seed_0" / "checkpoint.npz"
    mutated = _with_value(_read(path), name, index, value)
    if mutated is None:
        return
    _write(path, mutated, forge)
    _judge(runs, copy, [path], f"member `{name}`[{index}] = {value!r}", plausible=forge)
    TABLE.pop()  # drawn values are not rows of the table


# --- the real command line ---------------------------------------------------------


def _python_m_rrcc(argv: list[str]) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "rrcc", *argv], capture_output=True, text=True, env=env, timeout=600)


@pytest.mark.parametrize(
    "case",
    ["NaN joint positions, forged", pytest.param("result.json of {}", marks=pytest.mark.slow)],
)
def test_python_m_rrcc_names_the_file(runs, case):
    """``python -m rrcc`` itself, in a subprocess: NaN joint positions (which once crashed
    MuJoCo with a segfault) and a result.json of ``{}`` are named, exit 2 (eval, which
    reads no result.json, evaluates as before)."""
    copy = _copy(runs, re.sub(r"\W+", "_", f"subprocess-{case}"))
    if case.startswith("NaN"):
        path = copy / "seed_0" / "checkpoint.npz"
        _write(path, _mutated(runs, _read(path), "loop_env_qpos", "NaN"), forge=True)
    else:
        path = copy / "seed_0" / "result.json"
        path.write_text("{}")
    for command, argv in _commands(copy, runs["task"], EXTENDED).items():
        done = _python_m_rrcc(argv)
        if command == "eval" and path.name == "result.json":  # eval reads no result.json
            assert done.returncode == 0 and done.stdout == runs["reference"][f"eval-{EXTENDED}"], done.stderr
            continue
        assert done.returncode == 2, done.stderr
        assert str(path) in done.stderr and "Traceback" not in done.stderr


if __name__ == "__main__":  # the table of docs/reliability.md, from a run of every case
    table = Path(sys.argv[1] if len(sys.argv) > 1 else "corruption-table.md").resolve()
    os.environ["RRCC_CORRUPTION_TABLE"] = str(table)
    sys.exit(pytest.main([__file__, "-q", "-p", "no:cacheprovider"]))
