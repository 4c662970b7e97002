"""A training run on disk: its options, its folder, its checkpoints, and the checks
that let ``--resume`` continue exactly the run that was started.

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

import csv
import dataclasses
import hashlib
import io
import json
import uuid
import zipfile
from pathlib import Path
from typing import Any

import dm_env
import numpy as np

from rrcc import check, config, resources, settings, storage, taskfile
from rrcc.agent import Agent
from rrcc.decisions import DecisionEnvironment
from rrcc.loop import LoopState

SETTINGS = "settings.json"
SUMMARY = "summary.json"
TASK_COPY = "task.toml"


MAX_SEEDS = 10_000
"""Seeds one run may train (a count beyond it is a typo, not a plan)."""
SEED_LIMIT = 2**32
"""Seeds are integers in [0, 2^32): the task's random state takes no other."""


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
    """Also stream the recordings to a rerun viewer (spawned if none runs)."""

    def __post_init__(self) -> None:
        for name, low in (
            ("decisions", 1),
            ("window", 1),
            ("checkpoint_every", 1),
            ("eval_cap", 1),
            ("eval_episodes", 0),
            ("rerun_every", 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"option {settings.flag(name)}: expected an integer >= {low}, found {value!r}")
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
        modes = settings.choices(RunOptions, "motion")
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
        return settings.to_dict(self)

    def recording(self, seed: int, segment: int = 0) -> Path | None:
        """Seed ``seed``'s recording file of ``segment`` (0: NAME.rrd, k: NAME.k.rrd), or None
        without --rerun."""
        if not self.rerun:
            return None
        name = Path(self.rerun)
        file = name.name if segment == 0 else f"{name.stem}.{segment}{name.suffix or '.rrd'}"
        return self.folder / f"seed_{seed}" / file

    @classmethod
    def from_dict(cls, values: dict[str, Any], *, source: str) -> RunOptions:
        return settings.from_mapping(cls, values, source=source, what="option")


def task_argument(name_or_path: str) -> str:
    """A task as a run records it: a bundled name as it is, a task file as its absolute
    path (so that ``eval`` and ``--resume`` find it from any folder)."""
    return str(resources.task_path(name_or_path)) if resources.is_task_file(name_or_path) else name_or_path


def load_spec(options: RunOptions) -> taskfile.TaskSpec:
    """The task of a run, with the run's motion override applied."""
    spec = taskfile.load(options.task)
    check.refuse_bad_start(spec)
    return spec if options.motion is None else spec.with_motion(mode=options.motion)


def agent_config(spec: taskfile.TaskSpec, options: RunOptions) -> config.AgentConfig:
    """The agent settings of a run: the task file's, with the run's overrides."""
    return spec.agent.replace(**options.agent)


def _short(values: list) -> str:
    return str(values) if len(values) <= 8 else f"[{', '.join(map(str, values[:8]))}, ... ({len(values)} in all)]"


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
                f"--resume: option {settings.flag(key)} was {saved.to_dict()[key]!r} in "
                f"{out / SETTINGS}, found {value!r}"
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


def seed_dir(options: RunOptions, seed: int) -> Path:
    return options.folder / f"seed_{seed}"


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


# --- checkpoints ----------------------------------------------------------------
#
# A checkpoint is one file, seed_<n>/checkpoint.npz: the agent's own arrays (what
# ``Agent.load`` reads, so ``rrcc eval`` and ``plot-q`` open it as an agent file) and
# the environment and loop state under ``loop_`` names, with a record of the seed,
# the task, the decision count and the length of episodes.csv it commits. It is
# replaced whole (``rrcc.storage``): agent and loop state cannot come from two moments.

CHECKPOINT = "checkpoint.npz"
EPISODES = "episodes.csv"
EPISODES_HEADER = ["end_decision", "length", "outcome"]
CHECKPOINT_FORMAT = "rrcc-checkpoint-2"
_LOOP = "loop_"  # no name of the agent's own starts so


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: unreadable, or not this run's, seed's or task's."""


def task_digest(spec: taskfile.TaskSpec) -> str:
    """The SHA-256 of the task file a run trains (its copy in the run folder is the same bytes)."""
    return hashlib.sha256(spec.path.read_bytes()).hexdigest()


def _csv_bytes(rows) -> bytes:
    text = io.StringIO(newline="")
    csv.writer(text).writerows(rows)
    return text.getvalue().encode()


class Checkpoints:
    """The checkpoints of one seed's folder, and the episodes.csv they commit."""

    def __init__(self, folder: Path, *, seed: int, spec: taskfile.TaskSpec, agent: config.AgentConfig):
        self.folder, self.seed, self.spec, self.agent_config = Path(folder), seed, spec, agent
        self.path = self.folder / CHECKPOINT
        self.digest = task_digest(spec)
        self._episodes = 0  # episodes written to episodes.csv and committed
        self._bytes = 0  # its committed length

    def exists(self) -> bool:
        return self.path.exists()

    def start(self) -> None:
        """A seed started from nothing: episodes.csv with its header alone; a killed
        writer's temporaries removed."""
        storage.remove_temporaries(self.folder)
        header = _csv_bytes([EPISODES_HEADER])
        storage.replace_bytes(self.folder / EPISODES, header)
        self._episodes, self._bytes = 0, len(header)

    def save(self, agent: Agent, env: DecisionEnvironment, state: LoopState, timestep: dm_env.TimeStep) -> None:
        """Append the episodes finished since the last checkpoint, then replace the
        checkpoint whole. Refuses (RunError) an agent whose weights are not finite."""
        if not np.all(np.isfinite(agent.weights)):
            bad = int(np.size(agent.weights) - np.count_nonzero(np.isfinite(agent.weights)))
            raise storage.RunError(
                f"seed {self.seed}: {bad} Q weights are not finite at decision {state.done}: "
                f"learning diverged; no checkpoint written, {self.path} is the last good one"
            )
        new = state.episodes[self._episodes :]
        length = storage.append(self.folder / EPISODES, self._bytes, _csv_bytes(new)) if new else self._bytes
        meta = {
            "format": CHECKPOINT_FORMAT,
            "seed": self.seed,
            "task": self.spec.name,
            "task_sha256": self.digest,
            "motion": self.spec.motion.mode,
            "done": state.done,
            "episodes": len(state.episodes),
            "episodes_bytes": length,
        }
        fields = dataclasses.asdict(state)
        del fields["episodes"]
        arrays = {f"{_LOOP}env_{k}": v for k, v in env.snapshot().items()}
        arrays.update({f"{_LOOP}obs_{k}": np.asarray(v) for k, v in timestep.observation.items()})
        arrays[f"{_LOOP}timestep"] = np.array(
            [int(timestep.step_type), timestep.reward or 0.0, 1.0 if timestep.discount is None else timestep.discount]
        )
        arrays[f"{_LOOP}state"] = np.array(json.dumps(fields))
        arrays[f"{_LOOP}meta"] = np.array(json.dumps(meta))

        def write(tmp: Path) -> None:
            agent.save(tmp)
            with zipfile.ZipFile(tmp, "a") as archive:  # an .npz is a zip of .npy members
                for name, array in arrays.items():
                    with archive.open(name + ".npy", "w", force_zip64=True) as member:
                        np.lib.format.write_array(member, np.asarray(array), allow_pickle=False)

        storage.replace(self.path, write)
        self._episodes, self._bytes = len(state.episodes), length

    def load(self, env: DecisionEnvironment) -> tuple[Agent, LoopState, dm_env.TimeStep]:
        """The agent, loop state and pending TimeStep of the last ``save``, checked to be
        this seed's, task's and run's; ``env`` restored; episodes.csv cut to what it commits."""
        storage.remove_temporaries(self.folder)
        agent, members = self._read(env)
        meta = json.loads(str(members[f"{_LOOP}meta"]))
        fields = json.loads(str(members[f"{_LOOP}state"]))
        self._check(meta, agent, fields)
        episodes = self._committed_episodes(meta)
        try:
            env.restore({k[len(_LOOP) + 4 :]: v for k, v in members.items() if k.startswith(f"{_LOOP}env_")})
        except (KeyError, ValueError, IndexError) as err:
            raise CheckpointError(f"{self.path}: its environment state does not fit {self.spec.name}: {err}") from None
        observation = {k[len(_LOOP) + 4 :]: v.copy() for k, v in members.items() if k.startswith(f"{_LOOP}obs_")}
        step_type, reward, discount = members[f"{_LOOP}timestep"].tolist()
        state = LoopState(**{**fields, "episodes": episodes})
        timestep = dm_env.TimeStep(
            dm_env.StepType(int(step_type)), reward if step_type else None, discount if step_type else None, observation
        )
        return agent, state, timestep

    def _read(self, env: DecisionEnvironment) -> tuple[Agent, dict[str, np.ndarray]]:
        path = self.path
        try:
            agent = Agent.load(path, env)
            with np.load(path, allow_pickle=False) as data:
                members = {k: data[k] for k in data.files if k.startswith(_LOOP)}
        except CheckpointError:
            raise
        except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as err:
            raise CheckpointError(
                f"{path}: not a readable checkpoint ({type(err).__name__}: {err}); move it "
                f"away to train seed {self.seed} again from the start"
            ) from None
        if f"{_LOOP}meta" not in members:
            older = (
                " (beside a loop.npz: written by an older rrcc, which kept the loop apart)"
                if (self.folder / "loop.npz").exists()
                else ""
            )
            raise CheckpointError(
                f"{path}: an agent file without the loop state of a training checkpoint{older}; "
                f"--resume cannot continue it: move it away to train seed {self.seed} again"
            )
        return agent, members

    def _check(self, meta: dict, agent: Agent, fields: dict) -> None:
        expected = {
            "format": CHECKPOINT_FORMAT,
            "seed": self.seed,
            "task_sha256": self.digest,
            "motion": self.spec.motion.mode,
        }
        for key, value in expected.items():
            if meta.get(key) != value:
                raise CheckpointError(
                    f"{self.path}: a checkpoint of another run, seed or task: {key} is "
                    f"{meta.get(key)!r}, expected {value!r} for seed {self.seed} of this run"
                )
        if not meta["done"] == fields["done"] == agent.decisions:
            raise CheckpointError(
                f"{self.path}: its agent has learned from {agent.decisions} decisions but its "
                f"loop state is at {fields['done']} (record: {meta['done']}): not one checkpoint"
            )
        if agent.config != self.agent_config:
            raise CheckpointError(
                f"{self.path}: its agent settings differ from the run's ({self.folder.parent / SETTINGS})"
            )

    def _committed_episodes(self, meta: dict) -> list[tuple[int, int, str]]:
        path, length, count = self.folder / EPISODES, meta["episodes_bytes"], meta["episodes"]
        size = path.stat().st_size if path.exists() else 0
        if size < length:
            raise CheckpointError(
                f"{path}: {size} bytes, but its checkpoint {self.path} committed {length}: "
                "the episode list was cut short"
            )
        storage.cut(path, length)
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        if not rows or rows[0] != EPISODES_HEADER or len(rows) - 1 != count:
            raise CheckpointError(
                f"{path}: expected the header and {count} episodes that {self.path} commits, "
                f"found {len(rows) - 1 if rows else 0} rows"
            )
        try:
            episodes = [(int(end), int(n), outcome) for end, n, outcome in rows[1:]]
        except ValueError as err:
            raise CheckpointError(f"{path}: not an episode list ({err})") from None
        self._episodes, self._bytes = count, length
        return episodes


# --- files written whole --------------------------------------------------------


def write_csv(path: Path, header: list[str], rows) -> None:
    storage.replace_bytes(path, _csv_bytes([header, *rows]))


def write_json(path: Path, value: Any) -> None:
    storage.replace_bytes(path, (json.dumps(value, indent=1) + "\n").encode())


def read_json(path: Path) -> Any:
    """A JSON file rrcc wrote; ValueError naming the file if it is not JSON."""
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from None


def open_checkpoint(source: str | Path) -> tuple[taskfile.TaskSpec, Agent, RunOptions]:
    """The task (as the run trained it), the agent and the options of a checkpoint given
    as a run folder, a seed folder or a checkpoint file."""
    path = checkpoint_of(source)
    run = run_of_checkpoint(path)
    if not (run / SETTINGS).is_file():
        raise FileNotFoundError(
            f"{path}: no {SETTINGS} in {run}: expected a checkpoint inside a run folder "
            f"(RUN/seed_N/{CHECKPOINT}), whose settings say how it was trained"
        )
    options = saved_options(run)
    spec = load_spec(options)
    try:
        agent = Agent.load(path, DecisionEnvironment(spec))
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(err).__name__}: {err})") from None
    return spec, agent, options
