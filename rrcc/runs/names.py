"""The layout of a run folder: every file name a run writes, in one place.

A run is a folder::

    settings.json          the options asked for and the settings they resolved to
    task.toml              the task file as it was read
    .rrcc.lock             held by the process writing the run (rrcc.storage)
    seed_<n>/checkpoint.npz  the latest checkpoint: agent, environment and loop state, one file
    seed_<n>/episodes.csv  each episode's end, length and how it ended (appended at each checkpoint)
    seed_<n>/curve.csv     reward summed over each window of ``window`` decisions
    seed_<n>/result.json   the seed's figures once it has finished
    seed_<n>/NAME.rrd, NAME.1.rrd, ...  with --rerun: the recording, one file per resumed segment
    summary.json, curve.png

Every file is replaced whole or appended and committed by a checkpoint
(``rrcc.storage``): a kill at any moment leaves a run that ``--resume`` continues
exactly, or refuses with a named ``CheckpointError``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

SETTINGS = "settings.json"
SUMMARY = "summary.json"
TASK_COPY = "task.toml"
CURVE_PNG = "curve.png"
CHECKPOINT = "checkpoint.npz"
EPISODES = "episodes.csv"
EPISODES_HEADER = ["end_decision", "length", "outcome"]
CURVE = "curve.csv"
RESULT = "result.json"


def seed_dir(run: str | Path, seed: int) -> Path:
    """The folder of one seed of the run in ``run``."""
    return Path(run) / f"seed_{seed}"


def seed_of(folder: str | Path) -> int | None:
    """The seed whose folder ``folder`` is (``seed_<n>``), or None if it is not one."""
    name = Path(folder).name
    digits = name[len("seed_") :]
    ok = name.startswith("seed_") and digits.isascii() and digits.isdigit() and len(digits) < 12
    return int(digits) if ok else None


def seed_folders(run: str | Path) -> list[tuple[int, Path]]:
    """The seed folders in the run folder ``run``, as (seed, folder), by seed."""
    found = [(seed_of(p), p) for p in Path(run).glob("seed_*") if p.is_dir()]
    return sorted((seed, p) for seed, p in found if seed is not None)


def recording_file(run: str | Path, seed: int, name: str, segment: int = 0) -> Path:
    """Seed ``seed``'s recording named ``name`` of ``segment`` (0: NAME.rrd, k: NAME.k.rrd)."""
    path = Path(name)
    file = path.name if segment == 0 else f"{path.stem}.{segment}{path.suffix or '.rrd'}"
    return seed_dir(run, seed) / file


METRICS: dict[str, Callable[[dict], float | None]] = {
    "reward_100": lambda r: r["curve"][-1] if r["curve"] else 0.0,
    "greedy_path": lambda r: r["greedy_path_length"],
    "greedy_reach_rate": lambda r: r["greedy_reach_rate"],
    "sample_reach_rate": lambda r: r["sample_reach_rate"],
    "first_goal": lambda r: r["first_goal"],
    "goals": lambda r: r["goals"],
    "decisions_per_second": lambda r: r["decisions_per_second"],
}
"""Per-seed figures of a ``result.json`` that sweep tables and ``sweep-plot`` read (None: not reached)."""
