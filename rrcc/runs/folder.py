"""A run folder's records: settings.json and the task's copy, the checks that let
``--resume`` continue exactly the run that was started, and the JSON and CSV files
written whole.

A JSON record rrcc writes carries a ``checksum`` of its content (``write_record``);
``read_record`` refuses one whose content no longer matches it, naming the file: a
record changed by hand or by a fault is never taken for the one rrcc wrote.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from rrcc import config, resources, schema, storage
from rrcc.env import check, taskfile
from rrcc.runs.names import CHECKPOINT, SETTINGS, TASK_COPY, seed_folders
from rrcc.runs.options import RunOptions

CHECKSUM = "checksum"
"""The key of a record's own checksum: ``sha256:`` and the SHA-256 of the rest (``checksum``)."""


STARTED = "seeds_started"
"""The key of settings.json listing every seed the run has trained (``started_seeds``)."""


class RunFolderError(ValueError):
    """A file of a run folder that cannot be used: missing, unreadable, altered since rrcc
    wrote it, or not this run's; the message names the file and what was wrong."""


def load_spec(options: RunOptions) -> taskfile.TaskSpec:
    """The task of a run about to start (the task file as it is now), with the run's
    motion override applied."""
    return _checked(taskfile.load(options.task), options)


def run_spec(options: RunOptions, run: Path | None = None) -> taskfile.TaskSpec:
    """The task of the run started in ``run`` (default ``options.folder``), as the run's own
    copy holds it: the task file itself if it is still there (and the same bytes as the
    copy), else the copy read in its place. RunFolderError if the copy is missing or differs."""
    run = options.folder if run is None else run
    copy = run / TASK_COPY
    if not copy.is_file():
        raise RunFolderError(
            f"{copy}: the run's copy of its task file is missing (it is how --resume and eval know "
            f"what the run trained); restore it from {options.task} if that file is unchanged since the run started"
        )
    kept = copy.read_bytes()
    try:
        path = resources.task_path(options.task)
    except FileNotFoundError:  # the user's file is gone: the run's copy stands in for it
        return _checked(taskfile.load(options.task, content=kept), options)
    if path.read_bytes() != kept:
        raise RunFolderError(
            f"{path} has changed since the run in {run} started (it is the task {run / SETTINGS} names; "
            f"the run's copy: {copy}); restore it, or train the changed task as a new run"
        )
    return _checked(taskfile.load(path), options)


def _checked(spec: taskfile.TaskSpec, options: RunOptions) -> taskfile.TaskSpec:
    check.refuse_bad_start(spec)
    return spec if options.motion is None else spec.with_motion(mode=options.motion)


def agent_config(spec: taskfile.TaskSpec, options: RunOptions) -> config.AgentConfig:
    """The agent settings of a run: the task file's, with the run's overrides, for the task's numbers of joints
    (``AgentConfig.for_components``: T, K and λ) and the run's budget (``AgentConfig.for_budget``). A run
    being resumed keeps what its settings.json records for those left unset: one resumed with a larger
    ``--decisions`` keeps its schedule, and one started under other defaults keeps its features, sweeps and
    traces, so its checkpoints go on as they were."""
    settings = spec.agent.replace(**options.agent)
    if (options.folder / SETTINGS).is_file():
        started = read_settings(options.folder).get("agent", {})
        kept = {k: started[k] for k in config.RULED if getattr(settings, k) is None and started.get(k) is not None}
        settings = settings.replace(**kept)
    return settings.for_components(spec.state.ndim, spec.action.ndim).for_budget(options.decisions)


def resumed_schedule(spec: taskfile.TaskSpec, options: RunOptions) -> str | None:
    """What resuming the run in ``options.folder`` to ``options.decisions`` does to the anneal of T, in a
    sentence (None when the budget is not larger or T is constant): the span stays the one the run started
    with, so T goes on along it, or stays at its end value, over the added decisions."""
    before = saved_options(options.folder).decisions
    settings = agent_config(spec, options)
    if options.decisions <= before or settings.temperature_end is None:
        return None
    span, end, after = settings.anneal_span, settings.temperature_end, options.decisions
    t_before, t_after = settings.temperature_at(before), settings.temperature_at(after)
    head = f"--resume from {before:,} to {after:,} decisions: the anneal keeps its span of {span:,} decisions"
    if span <= before:
        what = f"so T stays at its end value {end:g} over the {after - before:,} added decisions"
    elif span >= after:
        what = f"so T goes on from {t_before:.4g} to {t_after:.4g}"
    else:
        what = f"so T goes on from {t_before:.4g} to {end:g} at decision {span:,} and stays there"
    ruled = spec.agent.replace(**options.agent).anneal_decisions is None
    tail = f" (a run started with --decisions {after} anneals over all of them)" if ruled else ""
    return f"{head}, {what}{tail}"


def read_settings(out: str | Path) -> dict[str, Any]:
    """The record in a run folder's settings.json (checked against its checksum); a
    FileNotFoundError or RunFolderError naming it."""
    path = Path(out) / SETTINGS
    if not path.is_file():
        started = [str(p) for p in Path(out).glob(f"seed_*/{CHECKPOINT}")][:1]
        if started:
            raise FileNotFoundError(
                f"{path} does not exist, but {started[0]} does: the run's settings are lost; "
                "restore settings.json from a copy of the run (without it nothing says how the run was trained)"
            )
        raise FileNotFoundError(f"{path} does not exist: {out} is not a run folder (or the run never started)")
    record = read_json(path)
    if not isinstance(record, dict) or not isinstance(record.get("options"), dict):
        found = f"keys {sorted(record)}" if isinstance(record, dict) else type(record).__name__
        raise RunFolderError(f'{path}: expected a run\'s settings with its "options" table, found {found}')
    return verified(path, record)


def started_seeds(out: str | Path) -> list[int]:
    """Every seed the run in ``out`` has trained (``--resume --seeds`` adds to them; a seed left
    out of a resumed run keeps its folder and stays the run's)."""
    record = read_settings(out)
    started = record.get(STARTED, record["options"].get("seeds"))
    if not isinstance(started, list) or not all(type(s) is int and s >= 0 for s in started):
        raise RunFolderError(f"{Path(out) / SETTINGS}: {STARTED}: expected a list of seeds, found {started!r:.80}")
    return started


def saved_options(out: str | Path) -> RunOptions:
    """The options a run in ``out`` was started with."""
    return RunOptions.from_dict(read_settings(out)["options"], source=str(Path(out) / SETTINGS))


def check_resume(options: RunOptions, spec: taskfile.TaskSpec) -> None:
    """Refuse to resume a run with other options (but a larger ``decisions`` and other
    ``seeds``), a changed task file, or seed folders that are not the run's."""
    out = options.folder
    saved = saved_options(out)
    for key, value in options.to_dict().items():
        if key not in ("decisions", "out", "seeds") and saved.to_dict()[key] != value:
            raise ValueError(
                f"--resume: option {schema.flag(key)} was {saved.to_dict()[key]!r} in {out / SETTINGS}, found {value!r}"
            )
    if options.decisions < saved.decisions:
        raise ValueError(
            f"--resume: option --decisions {options.decisions} is less than the run's "
            f"{saved.decisions} ({out / SETTINGS}): a run is extended, never cut short"
        )
    started = started_seeds(out)
    strangers = [folder for seed, folder in seed_folders(out) if seed not in started]
    if strangers:
        raise RunFolderError(
            f"--resume: {strangers[0]} is not a seed of the run in {out} ({out / SETTINGS} names seeds "
            f"{started}): the settings are not this folder's, or the seed folder was moved in"
        )
    copy = out / TASK_COPY
    if not copy.is_file():
        raise RunFolderError(f"--resume: {copy}, the run's copy of its task file, is missing")
    if spec.path.is_file() and copy.read_bytes() != spec.path.read_bytes():  # (gone: ``run_spec`` reads the copy)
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
    its run id, which names its recordings, and its copy, which ``run_spec`` checked)."""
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
        STARTED: sorted({*(started_seeds(out) if previous else ()), *options.seeds}),
    }
    try:
        if not previous:
            storage.replace_bytes(out / TASK_COPY, spec.path.read_bytes())
        write_record(out / SETTINGS, record)  # last: a folder with settings.json is a started run
    except storage.DiskFull as err:
        if previous:
            raise
        # Nothing to resume: the run never started (settings.json is what says it did; a
        # failure to flush the folder after its replace leaves one, taken back here).
        (out / SETTINGS).unlink(missing_ok=True)
        raise storage.DiskFull(err.path, err.error, then="run the same command again (not --resume)") from None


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


# --- files written whole --------------------------------------------------------


def write_csv(path: Path, header: list[str], rows) -> None:
    storage.replace_bytes(path, csv_bytes([header, *rows]))


def write_json(path: Path, value: Any) -> None:
    storage.replace_bytes(path, (json.dumps(value, indent=1) + "\n").encode())


def read_json(path: Path) -> Any:
    """A JSON file rrcc wrote; RunFolderError naming the file if it is not JSON."""
    try:
        return json.loads(path.read_bytes().decode())
    except (ValueError, RecursionError) as err:  # a decode error, or numbers or nesting beyond Python's limits
        raise RunFolderError(f"{path}: not valid JSON ({type(err).__name__}: {str(err)[:200]})") from None


def checksum(record: dict[str, Any], skip: Iterable[str] = ()) -> str:
    """``sha256:`` and the SHA-256 of ``record`` as canonical JSON, without its checksum
    and the keys ``skip``."""
    kept = {k: v for k, v in record.items() if k != CHECKSUM and k not in skip}
    return "sha256:" + hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest()


def write_record(path: Path, record: dict[str, Any], skip: Iterable[str] = ()) -> None:
    """``record`` as JSON with its ``checksum`` (of all but the keys ``skip``)."""
    write_json(path, {**record, CHECKSUM: checksum(record, skip)})


def verified(path: Path, record: dict[str, Any], skip: Iterable[str] = ()) -> dict[str, Any]:
    """``record`` without its checksum, if the checksum matches; RunFolderError otherwise."""
    found = record.get(CHECKSUM)
    if found is None:
        raise RunFolderError(
            f"{path}: it has no {CHECKSUM}: it was written by an rrcc from before checksums (or changed by "
            "hand), and this version cannot resume or read such a run: start it again, in a new folder"
        )
    if found != checksum(record, skip):
        raise RunFolderError(
            f"{path}: its {CHECKSUM} does not match its content: the file was changed after rrcc wrote it "
            "(by hand, by another program or by a fault of the disk)"
        )
    return {k: v for k, v in record.items() if k != CHECKSUM}


def csv_bytes(rows) -> bytes:
    text = io.StringIO(newline="")
    csv.writer(text).writerows(rows)
    return text.getvalue().encode()
