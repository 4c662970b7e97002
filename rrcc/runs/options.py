"""A training run's options: what ``rrcc train`` was asked to do, and its seeds."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from rrcc import config, resources, schema
from rrcc.runs.names import recording_file

MAX_SEEDS = 10_000
"""Seeds one run may train (a count beyond it is a typo, not a plan)."""
SEED_LIMIT = 2**32
"""Seeds are integers in [0, 2^32): the task's random state takes no other."""
SESSION_ONLY = ("rerun_viewer",)
"""Options of one ``rrcc train`` session, not of the run: not stored, not compared on --resume."""


def parse_seeds(text: str) -> tuple[int, ...]:
    """``--seeds``: a count N (seeds 0..N-1) or a comma-separated list like 0,3,7."""
    try:
        parts = [int(p) for p in text.replace(" ", "").split(",") if p]
    except ValueError:
        raise ValueError(f"expected a count or a comma-separated list of integers, found {text!r}") from None
    if len(parts) == 1 and "," not in text:
        if not 1 <= parts[0] <= MAX_SEEDS:
            raise ValueError(f"expected a count from 1 to {MAX_SEEDS:,}, found {text!r}")
        return tuple(range(parts[0]))
    return tuple(parts)


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """What one training run does; stored in ``settings.json``. Every field is a
    ``rrcc train`` flag of the same name."""

    task: str
    """A bundled task name or a task file path."""
    out: str | None = None
    """The run's output folder (default: runs/TASK, or runs/TASK-CODING with --coding)."""
    decisions: int = 40_000
    """Decisions of training per seed."""
    seeds: tuple[int, ...] = dataclasses.field(default=(0,), metadata={"parse": parse_seeds})
    """A count N (seeds 0..N-1) or a list like 0,3,7."""
    agent: dict[str, Any] = dataclasses.field(default_factory=dict)
    """Agent settings that override the task file's ``[agent]`` table."""
    motion: config.MotionMode | None = None
    """Override of the task file's motion mode."""
    window: int = 100
    """Decisions per point of the learning curve."""
    checkpoint_every: int = 5_000
    """Decisions between checkpoints (one is also written on Ctrl-C and at the end)."""
    eval_cap: int = 50
    """Decisions after which an evaluation episode counts as not reaching the goal."""
    eval_episodes: int = 20
    """Evaluation episodes per policy (greedy and low-temperature) at the end."""
    eval_temperature: float = 0.1
    """Temperature of the sampled evaluation policy."""
    rerun: str | None = None
    """Record to rerun: each seed to seed_<n>/<this file name> in the run folder."""
    rerun_every: int = 50
    """Log every n-th training episode to the recording (greedy evaluations always)."""
    rerun_spawn: bool = False
    """Also stream the recordings to a rerun viewer of rrcc's own on a free port (without a display:
    the web viewer, served while the run lasts); never to one found on rerun's default port."""
    rerun_viewer: str | None = None
    """Stream the recordings to the rerun viewer you started at this address (PORT, HOST:PORT or
    rerun+http://HOST:PORT/proxy); this session's, not kept in settings.json."""
    rerun_stride: int = 1
    """Log every n-th physics step of a logged decision (its first and last always): the recording's size."""

    def __post_init__(self) -> None:
        for name, low in (
            ("decisions", 1),
            ("window", 1),
            ("checkpoint_every", 1),
            ("eval_cap", 1),
            ("eval_episodes", 0),
            ("rerun_every", 1),
            ("rerun_stride", 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"option {schema.flag(name)}: expected an integer >= {low}, found {value!r}")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds) or len(self.seeds) > MAX_SEEDS:
            raise ValueError(
                f"option --seeds: expected 1 to {MAX_SEEDS:,} distinct seeds, found {_short(list(self.seeds))}"
            )
        for seed in self.seeds:
            if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_LIMIT:
                raise ValueError(f"option --seeds: expected integers from 0 to 2^32 - 1, found {seed!r}")
        if self.window > self.decisions:
            raise ValueError(
                f"option --window: expected at most --decisions ({self.decisions}) decisions per "
                f"curve point, found {self.window}: the curve would be empty"
            )
        modes = schema.choices(RunOptions, "motion")
        if self.motion not in (None, *modes):
            raise ValueError(f"option --motion: expected one of {list(modes)}, found {self.motion!r}")
        if not (isinstance(self.eval_temperature, (int, float)) and 0 <= self.eval_temperature < float("inf")):
            raise ValueError(
                f"option --eval-temperature: expected a finite number >= 0, found {self.eval_temperature!r}"
            )

    @property
    def folder(self) -> Path:
        """The run's folder: ``out``, or runs/TASK[-CODING] by default."""
        if self.out is not None:
            return Path(self.out)
        coding = self.agent.get("coding", "")
        return Path("runs") / f"{Path(self.task).stem}{'-' + coding if coding else ''}"

    def to_dict(self) -> dict[str, Any]:
        """The options a run keeps (settings.json) and --resume compares: all but the session's viewer."""
        return {k: v for k, v in schema.to_dict(self).items() if k not in SESSION_ONLY}

    def recording(self, seed: int, segment: int = 0) -> Path | None:
        """Seed ``seed``'s recording file of ``segment`` (0: NAME.rrd, k: NAME.k.rrd), or None
        without --rerun."""
        if not self.rerun:
            return None
        return recording_file(self.folder, seed, self.rerun, segment)

    @classmethod
    def from_dict(cls, values: dict[str, Any], *, source: str) -> RunOptions:
        return schema.from_mapping(cls, values, source=source, what="option")


def task_argument(name_or_path: str) -> str:
    """A task as a run records it: a bundled name as it is, a task file as its absolute
    path (so that ``eval`` and ``--resume`` find it from any folder; one gone since a run
    started is still that run's task: ``rrcc.runs.folder.run_spec`` reads the run's copy)."""
    return str(Path(name_or_path).resolve()) if resources.is_task_file(name_or_path) else name_or_path


def _short(values: list) -> str:
    return str(values) if len(values) <= 8 else f"[{', '.join(map(str, values[:8]))}, ... ({len(values)} in all)]"
