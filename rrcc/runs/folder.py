"""A run folder's records: settings.json and the task's copy, the checks that let
``--resume`` continue exactly the run that was started, and the JSON and CSV files
written whole."""

from __future__ import annotations

import csv
import io
import json
import uuid
from pathlib import Path
from typing import Any

from rrcc import config, schema, storage
from rrcc.env import check, taskfile
from rrcc.runs.names import CHECKPOINT, SETTINGS, TASK_COPY
from rrcc.runs.options import RunOptions


def load_spec(options: RunOptions) -> taskfile.TaskSpec:
    """The task of a run, with the run's motion override applied."""
    spec = taskfile.load(options.task)
    check.refuse_bad_start(spec)
    return spec if options.motion is None else spec.with_motion(mode=options.motion)


def agent_config(spec: taskfile.TaskSpec, options: RunOptions) -> config.AgentConfig:
    """The agent settings of a run: the task file's, with the run's overrides, for the run's budget
    (``AgentConfig.for_budget``). The budget is the one the run started with: a run resumed with a larger
    ``--decisions`` keeps the schedule its settings.json records, so its checkpoints go on as they were."""
    settings = spec.agent.replace(**options.agent)
    if settings.anneal_decisions is None and (options.folder / SETTINGS).is_file():
        started = read_settings(options.folder).get("agent", {}).get("anneal_decisions")
        return settings.for_budget(options.decisions if started is None else started)
    return settings.for_budget(options.decisions)


def read_settings(out: str | Path) -> dict[str, Any]:
    """The record in a run folder's settings.json; FileNotFoundError or ValueError naming it."""
    path = Path(out) / SETTINGS
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: {out} is not a run folder (or the run never started)")
    record = read_json(path)
    if not isinstance(record, dict) or not isinstance(record.get("options"), dict):
        found = f"keys {sorted(record)}" if isinstance(record, dict) else type(record).__name__
        raise ValueError(f'{path}: expected a run\'s settings with its "options" table, found {found}')
    return record


def saved_options(out: str | Path) -> RunOptions:
    """The options a run in ``out`` was started with."""
    return RunOptions.from_dict(read_settings(out)["options"], source=str(Path(out) / SETTINGS))


def check_resume(options: RunOptions, spec: taskfile.TaskSpec) -> None:
    """Refuse to resume a run with other options (but a larger ``decisions``) or a changed task file."""
    out = options.folder
    saved = saved_options(out)
    for key, value in options.to_dict().items():
        if key not in ("decisions", "out") and saved.to_dict()[key] != value:
            raise ValueError(
                f"--resume: option {schema.flag(key)} was {saved.to_dict()[key]!r} in {out / SETTINGS}, found {value!r}"
            )
    if options.decisions < saved.decisions:
        raise ValueError(
            f"--resume: option --decisions {options.decisions} is less than the run's "
            f"{saved.decisions} ({out / SETTINGS}): a run is extended, never cut short"
        )
    copy = out / TASK_COPY
    if not copy.is_file() or copy.read_bytes() != spec.path.read_bytes():
        raise ValueError(f"--resume: {spec.path} has changed since the run in {out} started (its copy: {copy})")


def check_folder(options: RunOptions, resume: bool) -> None:
    """Refuse an --out that is a file, or a new run in a folder that holds something."""
    out = options.folder
    for parent in (out, *out.parents):
        if parent.exists() and not parent.is_dir():
            raise ValueError(f"option --out: {parent} is a file, expected a folder for the run ({out})")
    if not resume and out.is_dir() and any(not _unstarted(p) for p in out.iterdir()):
        raise ValueError(
            f"output folder {out} is not empty: pass --resume to continue that run, or choose another --out"
        )


def _unstarted(path: Path) -> bool:
    """Whether a run folder's entry is what a start killed before its settings.json was
    written leaves: the lock, a temporary, the task file's copy (settings.json comes last)."""
    return (
        path.name == storage.LOCK
        or path.name.endswith(storage.TEMPORARY)
        or (path.name == TASK_COPY and not (path.parent / SETTINGS).exists())
    )


def write_settings(options: RunOptions, spec: taskfile.TaskSpec) -> None:
    """The run folder's ``settings.json`` and the task file's copy (a resumed run keeps
    its run id, which names its recordings)."""
    out = options.folder
    out.mkdir(parents=True, exist_ok=True)
    previous = read_settings(out) if (out / SETTINGS).is_file() else {}
    record = {
        "options": options.to_dict(),
        "task": spec.name,
        "task_path": str(spec.path),
        "motion": spec.motion.mode,
        "agent": agent_config(spec, options).to_dict(),
        "run_id": previous.get("run_id") or str(uuid.uuid4()),
    }
    storage.replace_bytes(out / TASK_COPY, spec.path.read_bytes())
    write_json(out / SETTINGS, record)  # last: a folder with settings.json is a started run


def recording_id(options: RunOptions, seed: int) -> str | None:
    """The rerun recording id of a seed, the same for each of its segments (so that the
    viewer shows them as one recording); None for a run folder without a run id."""
    run_id = read_settings(options.folder).get("run_id")
    return str(uuid.uuid5(uuid.UUID(run_id), f"seed_{seed}")) if run_id else None


def checkpoint_of(source: str | Path) -> Path:
    """The checkpoint a run folder (its first seed), a seed folder or a file names."""
    path = Path(source)
    if path.is_dir() and (path / SETTINGS).exists():
        seeds = sorted(path.glob(f"seed_*/{CHECKPOINT}"))
        if not seeds:
            raise FileNotFoundError(f"{path}: no seed_*/{CHECKPOINT} in this run folder")
        path = seeds[0]
    elif path.is_dir():
        path = path / CHECKPOINT
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {str(path)!r} does not exist")
    return path


def run_of_checkpoint(path: Path) -> Path:
    """The run folder a seed's checkpoint belongs to."""
    return path.parent.parent


def write_csv(path: Path, header: list[str], rows) -> None:
    storage.replace_bytes(path, csv_bytes([header, *rows]))


def write_json(path: Path, value: Any) -> None:
    storage.replace_bytes(path, (json.dumps(value, indent=1) + "\n").encode())


def read_json(path: Path) -> Any:
    """A JSON file rrcc wrote; ValueError naming the file if it is not JSON."""
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from None


def csv_bytes(rows) -> bytes:
    text = io.StringIO(newline="")
    csv.writer(text).writerows(rows)
    return text.getvalue().encode()
