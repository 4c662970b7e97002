"""Checkpoints: one file per seed holding the agent, the environment and the loop,
read once and checked to the value on load (``rrcc.runs.members``) to be this run's,
seed's and task's, and the records of a finished seed checked against it.

A checkpoint is one file, seed_<n>/checkpoint.npz: the agent's own arrays (what
``Agent.save`` writes, so ``rrcc eval`` and ``plot-q`` open it as an agent file), the
environment's own snapshot (``DecisionEnvironment.snapshot``), the pending TimeStep and
the ``LoopState`` under ``loop_`` names, and a record (``loop_meta``) of the seed, the
task, the decision count, the length and SHA-256 of episodes.csv it commits and the
SHA-256 of every other member: a member changed after rrcc wrote it, even in a file
re-saved with valid zip checksums, is told apart. It is replaced whole
(``rrcc.storage``): agent and loop state cannot come from two moments.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import warnings
import zipfile
from pathlib import Path

import dm_env
import numpy as np

from rrcc import storage
from rrcc.agent.actor import Agent
from rrcc.env import taskfile
from rrcc.env.environment import DecisionEnvironment
from rrcc.runs import members
from rrcc.runs.folder import agent_config, checkpoint_of, csv_bytes, run_of_checkpoint, run_spec, saved_options
from rrcc.runs.loop import LoopState
from rrcc.runs.members import CheckpointError, Members
from rrcc.runs.names import CHECKPOINT, CURVE, EPISODES, EPISODES_HEADER, RESULT, SETTINGS, TASK_COPY, seed_of
from rrcc.runs.options import RunOptions
from rrcc.runs.records import curve_bytes, read_result

__all__ = ["CHECKPOINT_FORMAT", "CheckpointError", "Checkpoints", "open_checkpoint"]
CHECKPOINT_FORMAT = "rrcc-checkpoint-3"
_META = "loop_meta"
_META_KEYS = (
    "format",
    "seed",
    "task",
    "task_sha256",
    "motion",
    "done",
    "episodes",
    "episodes_bytes",
    "episodes_sha256",
    "window",
    "members",
)


class Checkpoints:
    """The checkpoints of one seed's folder of a run, and the episodes.csv they commit."""

    def __init__(self, folder: Path, *, seed: int, spec: taskfile.TaskSpec, options: RunOptions):
        self.folder, self.seed, self.spec, self.options = Path(folder), seed, spec, options
        self.agent_config = agent_config(spec, options)
        self.path = self.folder / CHECKPOINT
        copy = self.folder.parent / TASK_COPY  # the run's copy: the task file as the run trains it
        self.digest = hashlib.sha256(copy.read_bytes() if copy.is_file() else spec.path.read_bytes()).hexdigest()
        self._episodes = 0  # episodes written to episodes.csv and committed
        self._bytes = 0  # its committed length
        self._hash = hashlib.sha256()  # of its committed bytes

    def exists(self) -> bool:
        return self.path.exists()

    def start(self) -> None:
        """A seed started from nothing: episodes.csv with its header alone; a killed
        writer's temporaries removed. Refused (CheckpointError) over a folder whose
        files say that a checkpoint was written and has since gone."""
        storage.remove_temporaries(self.folder)
        self._refuse_lost_progress()
        header = csv_bytes([EPISODES_HEADER])
        storage.replace_bytes(self.folder / EPISODES, header)
        self._episodes, self._bytes, self._hash = 0, len(header), hashlib.sha256(header)

    def _refuse_lost_progress(self) -> None:
        """Without a checkpoint, a seed's folder may hold the header of episodes.csv and the
        episodes of a first checkpoint that never completed; anything more means one did."""
        found = [self.folder / name for name in (RESULT, CURVE) if (self.folder / name).exists()]
        segment = self.options.recording(self.seed, 1)
        if segment is not None and segment.exists():
            found.append(segment)
        ends = _episode_ends(self.folder / EPISODES)
        if ends and max(ends) > self.options.checkpoint_every:
            found.append(self.folder / EPISODES)
        if found:
            raise CheckpointError(
                f"{self.path} is missing, but {found[0]} says seed {self.seed} was checkpointed: its "
                f"progress is lost. Restore the checkpoint, or move {self.folder} away to train seed "
                f"{self.seed} again from the start (--resume does that for a seed without a folder)"
            )
        if ends:
            warnings.warn(
                f"seed {self.seed}: no {CHECKPOINT}, and the {len(ends)} episodes in {self.folder / EPISODES} "
                "were never committed (a run stopped in its first checkpoint leaves them): seed "
                f"{self.seed} starts again from decision 0",
                stacklevel=2,
            )

    def save(self, agent: Agent, env: DecisionEnvironment, state: LoopState, timestep: dm_env.TimeStep) -> None:
        """Append the episodes finished since the last checkpoint, then replace the
        checkpoint whole. Refuses (RunError) an agent whose weights no checkpoint may hold."""
        norm = agent.state_coding.norm * agent.action_coding.norm
        problem = members.weights_problem(agent.weights, norm, agent.config.initial_q)
        if problem:
            raise storage.RunError(
                f"seed {self.seed}: {problem} at decision {state.done}: learning diverged; "
                f"no checkpoint written, {self.path} is the last good one"
            )
        new = csv_bytes(state.episodes[self._episodes :]) if len(state.episodes) > self._episodes else b""
        length = storage.append(self.folder / EPISODES, self._bytes, new) if new else self._bytes
        committed = self._hash.copy()
        committed.update(new)
        fields = dataclasses.asdict(state)
        del fields["episodes"]
        loop = {f"loop_env_{k}": v for k, v in env.snapshot().items()}  # each owner's own state
        loop.update({f"loop_obs_{k}": np.asarray(v) for k, v in timestep.observation.items()})
        loop["loop_timestep"] = np.array(
            [int(timestep.step_type), timestep.reward or 0.0, 1.0 if timestep.discount is None else timestep.discount]
        )
        loop["loop_state"] = np.array(json.dumps(fields))
        meta = {
            "format": CHECKPOINT_FORMAT,
            "seed": self.seed,
            "task": self.spec.name,
            "task_sha256": self.digest,
            "motion": self.spec.motion.mode,
            "done": state.done,
            "episodes": len(state.episodes),
            "episodes_bytes": length,
            "episodes_sha256": committed.hexdigest(),
            "window": self.options.window,
        }

        def write(tmp: Path) -> None:
            agent.save(tmp)
            with zipfile.ZipFile(tmp, "a") as archive:  # an .npz is a zip of .npy members
                digests = {info.filename[:-4]: members.digest(archive.read(info)) for info in archive.infolist()}
                for name, array in loop.items():
                    raw = members.npy_bytes(array)
                    digests[name] = members.digest(raw)
                    _write_member(archive, name, raw)
                digests["loop_state"] = members.loop_state_digest(fields)
                _write_member(archive, _META, members.npy_bytes(np.array(json.dumps({**meta, "members": digests}))))

        storage.replace(self.path, write)
        self._episodes, self._bytes, self._hash = len(state.episodes), length, committed

    def load(self, env: DecisionEnvironment) -> tuple[Agent, LoopState, dm_env.TimeStep]:
        """The agent, loop state and pending TimeStep of the last ``save``, every member
        checked; ``env`` restored; episodes.csv cut to what the checkpoint commits."""
        storage.remove_temporaries(self.folder)
        data = self._bytes_of_file()
        meta, fields, observation, step = self._checked(Members(self.path, data), env)
        episodes, prefix = self._committed_episodes(meta)
        members.check_counters(self.folder / EPISODES, fields, episodes, env, self.options.window)
        agent = self._agent(data, env)
        storage.cut(self.folder / EPISODES, meta["episodes_bytes"])
        self._episodes, self._bytes, self._hash = len(episodes), len(prefix), hashlib.sha256(prefix)
        state = LoopState(**{**fields, "episodes": episodes})
        step_type, reward, discount = step
        timestep = dm_env.TimeStep(
            dm_env.StepType(step_type), reward if step_type else None, discount if step_type else None, observation
        )
        return agent, state, timestep

    def agent(self, path: Path | None = None) -> Agent:
        """The agent of the checkpoint at ``path`` (default: this seed's), every member of
        the file checked (an agent file without the loop's members: the agent's alone)."""
        self.path = path or self.path
        data = self._bytes_of_file()
        env, m = DecisionEnvironment(self.spec, seed=self.seed), Members(self.path, data)
        if m.has(_META):
            self._checked(m, env)
        else:
            members.check_agent(m, self._reference(), self.agent_config, None)
            self._refuse_left(m)
        return self._agent(data, env)

    def _bytes_of_file(self) -> bytes:
        try:
            return self.path.read_bytes()
        except OSError as err:
            raise CheckpointError(f"{self.path}: not readable ({err.strerror})") from None

    def _checked(self, m: Members, env: DecisionEnvironment) -> tuple:
        """Every member of a training checkpoint checked; ``env`` restored from it. The
        record, the loop state's fields, the observation and the TimeStep."""
        if not m.has(_META):
            raise CheckpointError(
                f"{self.path}: an agent file without the loop state of a training checkpoint; "
                f"--resume cannot continue it: move it away to train seed {self.seed} again"
            )
        meta = self._check_meta(m)
        fields = members.check_loop_fields(m, self.options.window)
        if fields["done"] != meta["done"] or fields["episode"] != meta["episodes"]:
            raise m.error("loop_state", f"done {meta['done']}, episode {meta['episodes']} (its record)", fields)
        step = members.check_timestep(m, fields["episode_length"])
        snapshot = members.check_environment(m, env, fields["episode_length"])
        env.restore(snapshot)
        observation = members.check_observation(m, env)
        loop = members.Loop(fields["done"], step[0] == 1, observation["position"], fields["episode_length"])
        members.check_agent(m, self._reference(), self.agent_config, loop)
        self._refuse_left(m)
        return meta, fields, observation, step

    def _check_meta(self, m: Members) -> dict:
        """The checkpoint's record: this run's, seed's and task's, and each member the one
        rrcc wrote (its SHA-256 the recorded one)."""
        meta = m.json(_META)
        if not isinstance(meta, dict) or sorted(meta) != sorted(_META_KEYS):
            found = sorted(meta) if isinstance(meta, dict) else type(meta).__name__
            if isinstance(meta, dict) and meta.get("format") != CHECKPOINT_FORMAT:
                found = f"format {meta.get('format')!r}: written by another version of rrcc"
            raise m.error(_META, f"a checkpoint record ({CHECKPOINT_FORMAT}) with {', '.join(_META_KEYS)}", found)
        expected = {
            "format": CHECKPOINT_FORMAT,
            "seed": self.seed,
            "task_sha256": self.digest,
            "motion": self.spec.motion.mode,
            "task": self.spec.name,
        }
        for key, value in expected.items():
            if meta[key] != value:
                raise CheckpointError(
                    f"{self.path}: a checkpoint of another run, seed or task: {key} is "
                    f"{meta[key]!r}, expected {value!r} for seed {self.seed} of this run"
                )
        if meta["window"] != self.options.window:
            raise CheckpointError(
                f"{self.path}: its loop keeps a curve point every {meta['window']!r} decisions, but "
                f"{self.folder.parent / SETTINGS} says --window {self.options.window}: not this run's settings"
            )
        for key in ("done", "episodes", "episodes_bytes"):
            if not (isinstance(meta[key], int) and not isinstance(meta[key], bool) and meta[key] >= 0):
                raise m.error(_META, f"{key}: an integer >= 0", meta[key])
        recorded = meta["members"]
        names = set(m.raw) - {_META}
        if not isinstance(recorded, dict) or set(recorded) != names:
            found = sorted(names ^ set(recorded)) if isinstance(recorded, dict) else recorded
            raise m.error(_META, "the SHA-256 of every member of the file, and of no other", found)
        for name in sorted(names):
            found = members.digest(m.raw[name]) if name != "loop_state" else members.loop_state_digest(_json_or(m))
            if recorded[name] != found:
                raise CheckpointError(
                    f"{self.path}: member {name!r} is not the one rrcc wrote (its SHA-256 is not the one "
                    "the checkpoint records): the file was changed after it was written"
                )
        return meta

    def _reference(self) -> Agent:
        """A new agent of this seed: the rectangles a checkpoint of it must hold."""
        spec = self.spec
        return Agent.from_spaces(spec.state, spec.action, self.agent_config, self.seed)

    def _refuse_left(self, m: Members) -> None:
        left = m.left()
        if left:
            raise CheckpointError(
                f"{self.path}: member {left[0]!r} is not one a checkpoint of this run holds at this point "
                f"({len(left)} such member{'s' * (len(left) > 1)})"
            )

    def _agent(self, data: bytes, env: DecisionEnvironment) -> Agent:
        """The agent of the file's (checked) bytes."""
        try:
            return Agent.load(io.BytesIO(data), env)
        except (KeyError, ValueError, TypeError) as err:  # a member the checks let through: a bug, named
            raise CheckpointError(f"{self.path}: its agent does not load ({type(err).__name__}: {err})") from None

    def _committed_episodes(self, meta: dict) -> tuple[list[tuple[int, int, str]], bytes]:
        """The episodes the checkpoint commits, and the committed bytes of episodes.csv."""
        path, length, count = self.folder / EPISODES, meta["episodes_bytes"], meta["episodes"]
        data = path.read_bytes() if path.is_file() else b""
        if len(data) < length:
            found = f"{len(data)} bytes" if path.is_file() else "missing"
            raise CheckpointError(
                f"{path}: {found}, but its checkpoint {self.path} committed {length}: the episode list was cut short"
            )
        prefix = data[:length]
        if members.digest(prefix) != meta["episodes_sha256"]:
            raise CheckpointError(
                f"{path}: its first {length} bytes are not the ones its checkpoint {self.path} committed "
                "(their SHA-256 differs): the episode list was changed after rrcc wrote it"
            )
        try:
            rows = list(csv.reader(io.StringIO(prefix.decode(), newline="")))
            episodes = [(int(end), int(n), outcome) for end, n, outcome in rows[1:]]
        except ValueError as err:
            raise CheckpointError(f"{path}: not an episode list ({err})") from None
        if not rows or rows[0] != EPISODES_HEADER or len(episodes) != count:
            raise CheckpointError(
                f"{path}: expected the header and {count} episodes that {self.path} commits, "
                f"found {len(rows) - 1 if rows else 0} rows"
            )
        return episodes, prefix

    def result(self, state: LoopState) -> dict | None:
        """The seed's result record (result.json), checked against the run's options, its
        task and the checkpoint's ``state``, and its curve.csv; None if there is none."""
        path = self.folder / RESULT
        if not path.exists():
            return None
        record = read_result(path, seed=self.seed, options=self.options, spec=self.spec)
        first = state.first_goal if state.first_goal >= 0 else None
        mine = {"decisions": state.done, "curve": state.curve, "goals": state.goals, "first_goal": first}
        for key, value in mine.items():
            if record[key] != value:
                raise CheckpointError(
                    f"{path}: {key} is {record[key]!r}, but its checkpoint {self.path} says {value!r}: not this "
                    f"seed's result; remove it and {CURVE}, and --resume evaluates seed {self.seed} again"
                )
        curve = self.folder / CURVE
        if not curve.is_file() or curve.read_bytes() != curve_bytes(record["curve"], self.options.window):
            raise CheckpointError(
                f"{curve}: {'missing' if not curve.is_file() else 'not the curve of ' + str(path)}; remove "
                f"it and {RESULT}, and --resume writes both again from the checkpoint"
            )
        return record


def _write_member(archive: zipfile.ZipFile, name: str, raw: bytes) -> None:
    with archive.open(name + ".npy", "w", force_zip64=True) as member:
        member.write(raw)


def _json_or(m: Members) -> dict:
    """The loop state's fields for its digest (any JSON; ``check_loop_fields`` checks them)."""
    fields = m.json("loop_state")
    return fields if isinstance(fields, dict) else {"": fields}


def _episode_ends(path: Path) -> list[int]:
    """The end decisions of the rows of an uncommitted episodes.csv that read as integers."""
    if not path.is_file():
        return []
    ends = []
    for row in csv.reader(io.StringIO(path.read_bytes().decode(errors="replace"), newline="")):
        if row and row[0].isascii() and row[0].isdigit() and len(row[0]) < 19:
            ends.append(int(row[0]))
    return ends


def open_checkpoint(source: str | Path) -> tuple[taskfile.TaskSpec, Agent, RunOptions]:
    """The task (as the run trained it), the agent and the options of a checkpoint given
    as a run folder, a seed folder or a checkpoint file; every member checked."""
    path = checkpoint_of(source)
    run = run_of_checkpoint(path)
    if not (run / SETTINGS).is_file():
        raise FileNotFoundError(
            f"{path}: no {SETTINGS} in {run}: expected a checkpoint inside a run folder "
            f"(RUN/seed_N/{CHECKPOINT}), whose settings say how it was trained ({run / SETTINGS} does not exist)"
        )
    options = saved_options(run)
    seed = seed_of(path.parent)
    if seed is None or seed not in options.seeds:
        raise CheckpointError(
            f"{path}: expected a checkpoint in the folder of one of the run's seeds (seed_N, N in "
            f"{list(options.seeds)} as {run / SETTINGS} says), found it in {path.parent.name!r}"
        )
    spec = run_spec(options, run)
    agent = Checkpoints(path.parent, seed=seed, spec=spec, options=options).agent(path)
    return spec, agent, options
