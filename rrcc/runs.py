"""A training run on disk: its options, its folder, its checkpoints, and the checks
that let ``--resume`` continue exactly the run that was started.

A run is a folder::

    settings.json          the options asked for and the settings they resolved to
    task.toml              the task file as it was read
    seed_<n>/curve.csv     reward summed over each window of ``window`` decisions
    seed_<n>/episodes.csv  each episode's end, length and how it ended
    seed_<n>/checkpoint.npz, seed_<n>/loop.npz   the latest checkpoint (agent; environment and loop)
    seed_<n>/result.json   the seed's figures once it has finished
    summary.json, curve.png
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import dm_env
import numpy as np

from rrcc import check, config, resources, settings, taskfile
from rrcc.agent import Agent
from rrcc.decisions import DecisionEnvironment
from rrcc.loop import LoopState

SETTINGS = "settings.json"
SUMMARY = "summary.json"
TASK_COPY = "task.toml"


def parse_seeds(text: str) -> tuple[int, ...]:
    """``--seeds``: a count N (seeds 0..N-1) or a comma-separated list like 0,3,7."""
    try:
        parts = [int(p) for p in text.replace(" ", "").split(",") if p]
    except ValueError:
        raise ValueError(f"expected a count or a comma-separated list of integers, found {text!r}") from None
    if len(parts) == 1 and "," not in text:
        if parts[0] < 1:
            raise ValueError(f"expected a count >= 1, found {text!r}")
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
    decisions: int = 20_000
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
        for name, low in (("decisions", 1), ("window", 1), ("checkpoint_every", 1), ("eval_cap", 1),
                          ("eval_episodes", 0), ("rerun_every", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"option {settings.flag(name)}: expected an integer >= {low}, found {value!r}")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"option --seeds: expected distinct seeds, found {list(self.seeds)}")
        modes = settings.choices(RunOptions, "motion")
        if self.motion not in (None, *modes):
            raise ValueError(f"option --motion: expected one of {list(modes)}, found {self.motion!r}")
        if not self.eval_temperature >= 0:
            raise ValueError(f"option --eval-temperature: expected a number >= 0, found {self.eval_temperature!r}")

    @property
    def folder(self) -> Path:
        """The run's folder: ``out``, or runs/TASK[-CODING] by default."""
        if self.out is not None:
            return Path(self.out)
        coding = self.agent.get("coding", "")
        return Path("runs") / f"{Path(self.task).stem}{'-' + coding if coding else ''}"

    def to_dict(self) -> dict[str, Any]:
        return settings.to_dict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any], *, source: str) -> RunOptions:
        return settings.from_mapping(cls, values, source=source, what="option")


def task_argument(name_or_path: str) -> str:
    """A task as a run records it: a bundled name as it is, a task file as its absolute
    path (so that ``eval`` and ``--resume`` find it from any folder)."""
    path = Path(name_or_path)
    return str(resources.task_path(name_or_path)) if path.suffix == ".toml" or path.exists() else name_or_path


def load_spec(options: RunOptions) -> taskfile.TaskSpec:
    """The task of a run, with the run's motion override applied."""
    spec = taskfile.load(options.task)
    check.refuse_bad_start(spec)
    return spec if options.motion is None else spec.with_motion(mode=options.motion)


def agent_config(spec: taskfile.TaskSpec, options: RunOptions) -> config.AgentConfig:
    """The agent settings of a run: the task file's, with the run's overrides."""
    return spec.agent.replace(**options.agent)


def saved_options(out: str | Path) -> RunOptions:
    """The options a run in ``out`` was started with."""
    path = Path(out) / SETTINGS
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: {out} is not a run folder (or the run never started)")
    saved = json.loads(path.read_text())["options"]
    return RunOptions.from_dict(saved, source=str(path))


def check_resume(options: RunOptions, spec: taskfile.TaskSpec) -> None:
    """Refuse to resume a run with other options (but ``decisions``) or a changed task file."""
    out = options.folder
    saved = saved_options(out).to_dict()
    for key, value in options.to_dict().items():
        if key not in ("decisions", "out") and saved[key] != value:
            raise ValueError(f"--resume: option {settings.flag(key)} was {saved[key]!r} in {out / SETTINGS}, "
                             f"found {value!r}")
    if (out / TASK_COPY).read_bytes() != spec.path.read_bytes():
        raise ValueError(f"--resume: {spec.path} has changed since the run in {out} started "
                         f"(its copy: {out / TASK_COPY})")


def write_settings(options: RunOptions, spec: taskfile.TaskSpec) -> None:
    """Create the run folder with its ``settings.json`` and the task file's copy."""
    out = options.folder
    out.mkdir(parents=True, exist_ok=True)
    record = {"options": options.to_dict(), "task": spec.name, "task_path": str(spec.path),
              "motion": spec.motion.mode, "agent": agent_config(spec, options).to_dict()}
    write_json(out / SETTINGS, record)
    (out / TASK_COPY).write_bytes(spec.path.read_bytes())


def seed_dir(options: RunOptions, seed: int) -> Path:
    return options.folder / f"seed_{seed}"


def checkpoint_of(source: str | Path) -> Path:
    """The checkpoint a run folder (its first seed), a seed folder or a file names."""
    path = Path(source)
    if path.is_dir() and (path / SETTINGS).exists():
        seeds = sorted(path.glob("seed_*/checkpoint.npz"))
        if not seeds:
            raise FileNotFoundError(f"{path}: no seed_*/checkpoint.npz in this run folder")
        path = seeds[0]
    elif path.is_dir():
        path = path / "checkpoint.npz"
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {str(path)!r} does not exist")
    return path


def run_of_checkpoint(path: Path) -> Path:
    """The run folder a seed's checkpoint belongs to."""
    return path.parent.parent


# --- checkpoints ----------------------------------------------------------------

def save_checkpoint(folder: Path, agent: Agent, env: DecisionEnvironment, state: LoopState,
                    timestep: dm_env.TimeStep) -> None:
    """Write agent, environment and loop state; each file replaced whole, never half-written."""
    agent_tmp = folder / "checkpoint.tmp.npz"
    agent.save(agent_tmp)
    loop_state = {f"env_{k}": v for k, v in env.snapshot().items()}
    loop_state.update({f"obs_{k}": np.asarray(v) for k, v in timestep.observation.items()})
    loop_state["timestep"] = np.array([int(timestep.step_type), timestep.reward or 0.0,
                                       1.0 if timestep.discount is None else timestep.discount])
    loop_state["loop"] = np.array(json.dumps(dataclasses.asdict(state)))
    loop_tmp = folder / "loop.tmp.npz"
    with open(loop_tmp, "wb") as fh:
        np.savez(fh, **loop_state)
    os.replace(agent_tmp, folder / "checkpoint.npz")
    os.replace(loop_tmp, folder / "loop.npz")


def has_checkpoint(folder: Path) -> bool:
    return (folder / "loop.npz").exists()


def load_checkpoint(folder: Path, env: DecisionEnvironment) -> tuple[Agent, LoopState, dm_env.TimeStep]:
    """The agent, loop state and pending TimeStep of ``save_checkpoint``; ``env`` restored."""
    agent = Agent.load(folder / "checkpoint.npz", env)
    with np.load(folder / "loop.npz") as data:
        env.restore({k[4:]: data[k] for k in data.files if k.startswith("env_")})
        observation = {k[4:]: data[k].copy() for k in data.files if k.startswith("obs_")}
        step_type, reward, discount = data["timestep"].tolist()
        fields = json.loads(str(data["loop"]))
    state = LoopState(**{**fields, "episodes": [tuple(e) for e in fields["episodes"]]})
    timestep = dm_env.TimeStep(dm_env.StepType(int(step_type)), reward if step_type else None,
                               discount if step_type else None, observation)
    return agent, state, timestep


# --- files written whole --------------------------------------------------------

def write_csv(path: Path, header: list[str], rows) -> None:
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)
    os.replace(tmp, path)


def write_json(path: Path, value: Any) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(value, indent=1) + "\n")
    os.replace(tmp, path)


def read_json(path: Path) -> Any:
    return json.loads(path.read_text())


def open_checkpoint(source: str | Path) -> tuple[taskfile.TaskSpec, Agent, RunOptions]:
    """The task (as the run trained it), the agent and the options of a checkpoint given
    as a run folder, a seed folder or a checkpoint file."""
    path = checkpoint_of(source)
    options = saved_options(run_of_checkpoint(path))
    spec = load_spec(options)
    return spec, Agent.load(path, DecisionEnvironment(spec)), options
