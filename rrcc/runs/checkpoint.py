"""Checkpoints: one file per seed holding the agent, the environment and the loop,
checked on load to be this run's, seed's and task's."""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import zipfile
from pathlib import Path

import dm_env
import numpy as np

from rrcc import config, storage
from rrcc.agent.actor import Agent
from rrcc.env import taskfile
from rrcc.env.environment import DecisionEnvironment
from rrcc.runs.folder import checkpoint_of, csv_bytes, load_spec, run_of_checkpoint, saved_options
from rrcc.runs.loop import LoopState
from rrcc.runs.names import CHECKPOINT, EPISODES, EPISODES_HEADER, SETTINGS
from rrcc.runs.options import RunOptions

# --- checkpoints ----------------------------------------------------------------
#
# A checkpoint is one file, seed_<n>/checkpoint.npz: the agent's own arrays (what
# ``Agent.load`` reads, so ``rrcc eval`` and ``plot-q`` open it as an agent file) and
# the environment and loop state under ``loop_`` names, with a record of the seed,
# the task, the decision count and the length of episodes.csv it commits. It is
# replaced whole (``rrcc.storage``): agent and loop state cannot come from two moments.

CHECKPOINT_FORMAT = "rrcc-checkpoint-2"
_LOOP = "loop_"  # no name of the agent's own starts so


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: unreadable, or not this run's, seed's or task's."""


def task_digest(spec: taskfile.TaskSpec) -> str:
    """The SHA-256 of the task file a run trains (its copy in the run folder is the same bytes)."""
    return hashlib.sha256(spec.path.read_bytes()).hexdigest()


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
        header = csv_bytes([EPISODES_HEADER])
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
        length = storage.append(self.folder / EPISODES, self._bytes, csv_bytes(new)) if new else self._bytes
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
