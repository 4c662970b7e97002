"""The README documents every key that a task file may hold, and every key of a run's records."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

from rrcc import cli, config
from rrcc.env import constraints, taskfile

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "README.md").read_text()


def _documented(table: str) -> set[str]:
    """The keys in the first column of the table under the heading ``### `[table]` ...``."""
    section = re.search(rf"^### `\[{table}\]`.*?$(.*?)(?=^##)", DOC, re.S | re.M)
    assert section, f"no section for [{table}]"
    keys = set()
    for cell in re.findall(r"^\| (.+?) \|", section.group(1), re.M):
        keys |= set(re.findall(r"`([a-z_]+)`", cell))
    return keys


def test_every_agent_setting_is_documented():
    fields = {f.name for f in dataclasses.fields(config.AgentConfig)}
    assert _documented("agent") == fields | {"preset"}  # preset: the task file's start, not a setting


def test_every_key_the_loader_reads_is_documented():
    source = "".join(Path(module.__file__).read_text() for module in (taskfile, constraints))
    read = set(re.findall(r"""\.(?:take|numbers|number|joint_names)\(\s*"([a-z_]+)\"""", source))
    documented = set()
    for table in ("task", "state", "goal", "initial", "obstacles", "motion"):
        documented |= _documented(table)
    read |= set(taskfile.POINT_KINDS)
    assert read - documented == set()
    assert {"grid", "cells", "joints"} <= documented


def test_worked_example_is_the_example_task_file():
    example = (ROOT / "examples" / "reacher3d" / "task.toml").read_text()
    shown = re.search(r"`examples/reacher3d/task.toml`:\n\n```toml\n(.*?)```", DOC, re.S).group(1)
    assert shown == example


def test_the_run_records_are_documented(tmp_path):
    """Every key of result.json and summary.json, as a real run writes them, has a README row."""
    out = tmp_path / "run"
    assert (
        cli.main(["train", "arm3", "--seeds", "1", "--decisions", "200", "--eval-episodes", "1", "--out", str(out)])
        == 0
    )
    rows = {}
    for file, keys in re.findall(r"^\| (result\.json|summary\.json) \| (.+?) \|", DOC, re.M):
        rows.setdefault(file, set()).update(re.findall(r"`([a-z_0-9]+)`", keys))
    result = json.loads((out / "seed_0" / "result.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert rows["result.json"] == set(result)
    assert rows["summary.json"] == set(summary)
