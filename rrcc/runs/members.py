"""The members of a checkpoint file, read once and checked to the value.

Each check compares a member with what the run's own settings, its task and the seed
imply: its dtype and shape, finiteness, ranges (coding rectangles on the boxes' grids,
joint positions inside the model's ranges, counters consistent with the curve and the
episodes), and, where the seed decides it, the value itself (the rectangles the seed
draws, the features of a stored state). A member that fails is a ``CheckpointError``
naming the file, the member, what was expected and what was found; nothing read from
a file reaches MuJoCo or a compiled kernel before its check.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import zipfile
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from rrcc.agent import traces
from rrcc.agent.actor import FORMAT, Agent
from rrcc.config import AgentConfig
from rrcc.env.environment import DecisionEnvironment
from rrcc.env.task import Reach
from rrcc.runs.folder import RunFolderError
from rrcc.runs.loop import LoopState

Q_LIMIT = 1e10
"""The largest |Q| a checkpoint may hold beyond ``initial_q``: rewards of at most 1 a
decision give |Q| <= 1 / (1 - gamma) (or the episode's length); a weight beyond
norm x Q_LIMIT is not one that learning wrote."""
STATE_LIMIT = mujoco.mjMAXVAL
"""MuJoCo's own bound for a sane state value (it warns of a bad qpos, qvel or qacc beyond it)."""
LOOP_TIMING = ("seconds", "agent_seconds")
"""The loop state's figures of time: outside its digest, so that two runs of one seed agree."""
_PCG64_KEYS = ("bit_generator", "state", "has_uint32", "uinteger")


class CheckpointError(RunFolderError):
    """A checkpoint that cannot be used: unreadable, altered since rrcc wrote it, not this
    run's, seed's or task's, or holding a value that no run of it can hold."""


def npy_bytes(array: np.ndarray) -> bytes:
    """The .npy file of ``array`` (what an .npz holds per member), no pickle."""
    out = io.BytesIO()
    np.lib.format.write_array(out, np.asarray(array), allow_pickle=False)
    return out.getvalue()


def digest(raw: bytes) -> str:
    return hashlib.sha256(raw).hexdigest()


def loop_state_digest(fields: dict[str, Any]) -> str:
    """The digest of a loop state's fields, its timing aside."""
    kept = {k: v for k, v in fields.items() if k not in LOOP_TIMING}
    return digest(json.dumps(kept, sort_keys=True).encode())


def weights_problem(weights: np.ndarray, norm: float, initial_q: float) -> str | None:
    """What is wrong with Q weights (not finite, or beyond what learning writes), or None."""
    finite = np.isfinite(weights)
    if not finite.all():
        return f"{int(weights.size - np.count_nonzero(finite))} weights are not finite"
    limit = norm * (Q_LIMIT + abs(initial_q))
    largest = float(np.max(np.abs(weights))) if weights.size else 0.0
    return f"a weight of {largest:.6g} is beyond {limit:.6g} (norm x {Q_LIMIT:g})" if largest > limit else None


class Members:
    """The members of one checkpoint file (its raw .npy bytes, read once), each parsed and
    checked as it is taken; ``left`` says which were never taken."""

    def __init__(self, path: Path, data: bytes):
        self.path = path
        self.raw: dict[str, bytes] = {}
        try:
            with zipfile.ZipFile(io.BytesIO(data)) as archive:
                for info in archive.infolist():
                    name = info.filename[:-4]
                    if not info.filename.endswith(".npy") or info.compress_type != zipfile.ZIP_STORED:
                        raise CheckpointError(
                            f"{path}: {info.filename!r} is not an array (.npy) stored as rrcc stores it"
                        )
                    if name in self.raw:
                        raise CheckpointError(f"{path}: member {name!r} appears twice")
                    self.raw[name] = archive.read(info)  # checks the zip's CRC-32
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError, ValueError, NotImplementedError) as err:
            if isinstance(err, CheckpointError):
                raise
            raise CheckpointError(f"{path}: not a readable checkpoint ({type(err).__name__}: {err})") from None
        self._taken: set[str] = set()

    def has(self, name: str) -> bool:
        return name in self.raw

    def left(self) -> list[str]:
        return sorted(set(self.raw) - self._taken)

    def error(self, name: str, expected: str, found: Any) -> CheckpointError:
        shown = found if isinstance(found, str) else repr(found)
        return CheckpointError(f"{self.path}: member {name!r}: expected {expected}, found {shown[:160]}")

    def array(self, name: str, dtype: str | np.dtype, shape: tuple[int | None, ...]) -> np.ndarray:
        """Member ``name`` as a writeable array: its dtype exactly ``dtype`` ("U": text of
        any length), its shape ``shape`` (None: any length)."""
        if name not in self.raw:
            raise CheckpointError(f"{self.path}: member {name!r} is missing")
        self._taken.add(name)
        array = self._parse(name)
        fits_dtype = array.dtype.kind == "U" if dtype == "U" else array.dtype == np.dtype(dtype)
        if not fits_dtype:
            raise self.error(name, f"dtype {'<U' if dtype == 'U' else np.dtype(dtype).str}", f"dtype {array.dtype.str}")
        fits = len(array.shape) == len(shape) and all(e is None or e == f for e, f in zip(shape, array.shape))
        if not fits:
            raise self.error(name, f"shape {tuple('any' if e is None else e for e in shape)}", f"shape {array.shape}")
        return array

    def _parse(self, name: str) -> np.ndarray:
        """The .npy bytes of a member as an array, its header checked against its length
        before anything is allocated; no pickled objects."""
        raw = io.BytesIO(self.raw[name])
        try:
            version = np.lib.format.read_magic(raw)
            if version not in ((1, 0), (2, 0)):
                raise ValueError(f".npy version {version}, expected 1.0 or 2.0")
            read_header = (
                np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            )
            shape, fortran, dtype = read_header(raw)
        except (ValueError, OSError, EOFError, SyntaxError, TypeError) as err:
            raise self.error(name, "an array (.npy)", f"{type(err).__name__}: {err}") from None
        data = raw.read()
        size = math.prod(shape) * dtype.itemsize
        if dtype.hasobject or size != len(data):
            found = "Python objects" if dtype.hasobject else f"{len(data)} bytes of data for shape {shape}"
            raise self.error(name, f"{size} bytes of {dtype.str} data", found)
        return np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C").copy()

    def floats(self, name: str, shape: tuple[int | None, ...], limit: float = STATE_LIMIT) -> np.ndarray:
        """A float64 member whose every value is finite and at most ``limit`` in size."""
        x = self.array(name, np.float64, shape)
        bad = ~(np.isfinite(x) & (np.abs(x) <= limit))
        if bad.any():
            at = tuple(int(i) for i in np.argwhere(bad)[0])
            raise self.error(name, f"finite numbers of at most {limit:g} in size", f"{float(x[at])!r} at {at}")
        return x

    def ints(self, name: str, shape: tuple[int | None, ...], low, high) -> np.ndarray:
        """An int64 member whose values lie in [low, high] (per column where arrays)."""
        x = self.array(name, np.int64, shape)
        bad = (x < low) | (x > high)
        if np.any(bad):
            at = tuple(int(i) for i in np.argwhere(bad)[0])
            raise self.error(name, f"integers in [{_shown(low)}, {_shown(high)}]", f"{int(x[at])} at {at}")
        return x

    def text(self, name: str) -> str:
        return str(self.array(name, "U", ()))

    def json(self, name: str) -> Any:
        text = self.text(name)
        try:
            return json.loads(text)
        except (ValueError, RecursionError) as err:
            raise self.error(name, "JSON text", f"{type(err).__name__}: {str(err)[:120]}") from None


def _shown(value) -> str:
    return str(np.asarray(value).tolist())


# --- the agent --------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Loop:
    """What the loop's members say the agent must hold: its decision count, whether a
    choice in s' is pending (a MID TimeStep) and the state it was made in."""

    done: int
    mid: bool
    position: np.ndarray
    episode_length: int


def check_agent(m: Members, reference: Agent, config: AgentConfig, loop: Loop | None) -> None:
    """The agent's members: settings and spaces the run's, the rectangles ``reference``
    (the seed's own agent) draws, weights, RNG, counters and pending choices in range."""
    if m.text("format") != FORMAT:
        raise m.error("format", FORMAT, m.text("format"))
    _same_json(m, "config", config.to_dict(), "the run's agent settings (its settings.json and task file)")
    for side in ("state", "action"):
        box = reference.state_space if side == "state" else reference.action_space
        _same_json(m, f"{side}_space", box.to_dict(), f"the task's {side} box")
        _check_coding(m, side, getattr(reference, f"{side}_coding"), box)
    sc, ac = reference.state_coding, reference.action_coding
    weights = m.array("weights", np.float64, (sc.n_features + 2, ac.n_features + 2))
    problem = weights_problem(weights, sc.norm * ac.norm, config.initial_q)
    if problem:
        raise m.error("weights", "Q weights that learning can write", problem)
    _check_rng(m)
    done = m.ints("decisions", (), 0, np.iinfo(np.int64).max)
    if loop is not None and int(done) != loop.done:
        raise m.error("decisions", f"{loop.done}, the loop's decision count", int(done))
    # With the loop's members, each optional member is there exactly when the loop says so
    # (one left over is refused by the caller); an agent file alone may hold any of them.
    cells = reference.action_space.cells
    if _present(m, "previous_cell", loop is not None and loop.done > 0, loop):
        m.ints("previous_cell", (cells.size,), 0, cells - 1)
    q_limit = Q_LIMIT + abs(config.initial_q)
    if _present(m, "next_cell", loop is not None and loop.mid, loop):
        position = m.floats("next_observation", (reference.state_space.ndim,))
        if loop is not None and position.tobytes() != loop.position.tobytes():
            raise m.error("next_observation", f"the pending TimeStep's position {loop.position.tolist()}", position)
        _choice(m, "next_", reference, reference.features(position), q_limit)
    if _present(m, "pending_cell", False, loop):  # a checkpoint is saved between decisions: none pending
        _choice(m, "pending_", reference, None, q_limit)
    if reference.buffer is not None:
        _check_buffer(m, reference, config, loop)
    if reference.trace is not None:
        _check_trace(m, reference)


def _present(m: Members, name: str, required: bool, loop: Loop | None) -> bool:
    """Whether to check member ``name``: the loop requires it, or (without the loop) it is there."""
    return required or (loop is None and m.has(name))


def _same_json(m: Members, name: str, expected: Any, what: str) -> None:
    found, wanted = m.json(name), json.loads(json.dumps(expected))
    if found != wanted:
        if isinstance(found, dict) and isinstance(wanted, dict):
            keys = [k for k in sorted(set(found) | set(wanted)) if found.get(k, "<none>") != wanted.get(k, "<none>")]
            shown = ", ".join(f"{k} {found.get(k, '<none>')!r} (expected {wanted.get(k, '<none>')!r})" for k in keys)
            raise m.error(name, what, shown)
        raise m.error(name, what, found)


def _check_coding(m: Members, side: str, coding, box) -> None:
    """A coding's rectangles: on the box's grid, and the very ones the seed draws."""
    if m.text(f"{side}_kind") != coding.kind:
        raise m.error(f"{side}_kind", repr(coding.kind), m.text(f"{side}_kind"))
    m.ints(f"{side}_cells", (box.ndim,), box.cells, box.cells)
    shape = (coding.n_features, box.ndim)
    # A grid coding's empty rectangle is (lo, hi) = (1, 0): both still on [0, cells].
    lo, hi = (m.ints(f"{side}_{end}", shape, 0, box.cells) for end in ("lo", "hi"))
    sensitive = m.array(f"{side}_sensitive", np.bool_, shape)
    for name, found, drawn in (
        ("lo", lo, coding.lo),
        ("hi", hi, coding.hi),
        ("sensitive", sensitive, coding.sensitive),
    ):
        if not np.array_equal(found, drawn):
            at = tuple(int(i) for i in np.argwhere(found != drawn)[0])
            raise m.error(f"{side}_{name}", f"the rectangles this seed draws ({drawn[at]!r} at {at})", found[at])


def _check_rng(m: Members) -> None:
    """The action stream's state: a PCG64 state as numpy writes it."""
    state = m.json("rng")
    expected = "a PCG64 state {bit_generator, state: {state, inc}, has_uint32, uinteger}"
    inner = state.get("state") if isinstance(state, dict) else None
    ok = (
        isinstance(state, dict)
        and sorted(state) == sorted(_PCG64_KEYS)
        and state["bit_generator"] == "PCG64"
        and isinstance(inner, dict)
        and sorted(inner) == ["inc", "state"]
        and all(_integer(inner[k], 2**128) for k in ("state", "inc"))
        and inner["inc"] % 2 == 1  # PCG64's increment is odd
        and state["has_uint32"] in (0, 1)
        and _integer(state["has_uint32"], 2)
        and _integer(state["uinteger"], 2**32)
    )
    if not ok:
        raise m.error("rng", expected, json.dumps(state))


def _integer(x: Any, below: int) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and 0 <= x < below


def _choice(m: Members, prefix: str, reference: Agent, features: np.ndarray | None, q_limit: float) -> None:
    """A choice kept for the next decision: its state's features, its cell and Q values."""
    n = reference.state_coding.n_features
    found = m.ints(prefix + "features", (None,), 0, n - 1)
    if features is not None and not np.array_equal(found, features):
        raise m.error(prefix + "features", f"the features of its state {features.tolist()}", found.tolist())
    if features is None and (found.size > n or np.any(np.diff(found) <= 0)):
        raise m.error(prefix + "features", f"distinct ascending feature indices, at most {n}", found.tolist())
    cells = reference.action_space.cells
    m.ints(prefix + "cell", (cells.size,), 0, cells - 1)
    m.floats(prefix + "q", (2,), q_limit)


def _check_buffer(m: Members, reference: Agent, config: AgentConfig, loop: Loop | None) -> None:
    """The replay buffer's rows and counters (rrcc.agent.replay.Buffer.to_arrays)."""
    added = int(m.ints("replay_added", (), 0, np.iinfo(np.int64).max))
    if loop is not None and added != loop.done:
        raise m.error("replay_added", f"{loop.done}, one transition a decision", added)
    n = min(added, config.replay_capacity)
    ns, cells = reference.state_space.ndim, reference.action_space.cells
    for name in ("states", "next_states"):
        m.floats(f"replay_{name}", (n, ns))
    for name in ("cells", "next_cells"):
        m.ints(f"replay_{name}", (n, cells.size), 0, cells - 1)
    rewards = m.floats("replay_rewards", (n,), 1.0)
    if np.any(rewards < 0):
        raise m.error("replay_rewards", "rewards in [0, 1]", rewards[rewards < 0][0])
    discounts = m.floats("replay_discounts", (n,), 1.0)
    if not np.all((discounts == 0.0) | (discounts == config.gamma)):
        raise m.error("replay_discounts", f"0 or gamma ({config.gamma})", discounts[discounts != 0.0][0])
    ended = rewards == Reach.reward_of("goal")  # the goal's reward, and only the goal, ends an episode
    if config.gamma > 0 and np.any((discounts == 0.0) != ended):
        at = int(np.flatnonzero((discounts == 0.0) != ended)[0])
        raise m.error("replay_discounts", f"0 exactly where the reward is the goal's (row {at})", discounts[at])
    start = int(m.ints("replay_episode_start", (), 0, added))
    if loop is not None and start != loop.done - loop.episode_length:
        raise m.error("replay_episode_start", f"{loop.done - loop.episode_length}, where the episode began", start)
    if _present(m, "pending_state", loop is not None and loop.done > 0, loop):
        m.floats("pending_state", (ns,))


def _check_trace(m: Members, reference: Agent) -> None:
    """The eligibility trace's decisions (rrcc.agent.traces.Trace.to_arrays)."""
    t = reference.trace
    n_max, n_features, cells = t.counts.size, reference.state_coding.n_features, reference.action_space.cells
    counts = m.ints("trace_counts", (None,), 0, n_features)
    if counts.size > n_max:
        raise m.error("trace_counts", f"at most {n_max} decisions (gamma x trace_decay {t.decay:g})", counts.size)
    n = counts.size
    m.ints("trace_features", (n, n_features), 0, n_features - 1)
    m.ints("trace_cells", (n, cells.size), 0, cells - 1)
    coefficients = m.floats("trace_coefficients", (n,), 1.0)
    if np.any(coefficients < traces.CUTOFF):
        raise m.error("trace_coefficients", f"coefficients in [{traces.CUTOFF:g}, 1]", coefficients.min())


# --- the environment, the pending TimeStep, the loop ------------------------------


def check_environment(m: Members, env: DecisionEnvironment, episode_length: int) -> dict[str, np.ndarray]:
    """The environment's snapshot members (``loop_env_*``), laid out as ``env.snapshot()``
    lays them out: finite physics within MuJoCo's bounds, joints within their ranges,
    the episode's decision count the loop's, a Mersenne Twister state; the snapshot."""
    layout = env.snapshot()
    state = {}
    for name, like in layout.items():
        member = f"loop_env_{name}"
        if like.dtype == np.float64:
            state[name] = m.floats(member, like.shape)
        else:
            state[name] = m.array(member, like.dtype, like.shape)
    if "qpos" in state:
        reason = env.physics.divergence(state["qpos"][None, :])  # a fresh environment: qpos alone decides
        if reason is not None:
            raise m.error("loop_env_qpos", "joint positions within the model's ranges", reason)
    if "time" in state and state["time"] < 0:
        raise m.error("loop_env_time", "a time >= 0", float(state["time"]))
    if "decisions" in state and state["decisions"].tolist() != [episode_length, 0]:
        raise m.error("loop_env_decisions", f"[{episode_length}, 0] (the loop's episode length)", state["decisions"])
    if "task_random" in state:
        meta = state["task_random_meta"].tolist()
        if not (0 <= meta[0] <= state["task_random"].size and meta[1] in (0, 1)) or not state["task_random"].any():
            raise m.error("loop_env_task_random", "a Mersenne Twister state (position, cached flag)", meta)
        if env.task_spec.jitter == 0:  # nothing draws from it: the seed's own state, as ``env`` has it now
            for name in ("task_random", "task_random_meta", "task_random_gauss"):
                if state[name].tobytes() != layout[name].tobytes():
                    raise m.error(
                        f"loop_env_{name}", "the task's random state of this seed (a task without jitter)", state[name]
                    )
    return state


def check_observation(m: Members, env: DecisionEnvironment) -> dict[str, np.ndarray]:
    """The pending TimeStep's observation (``loop_obs_*``): what the restored environment
    observes now, exactly."""
    now = env.task.get_observation(env.physics)
    observation = {}
    for name, value in now.items():
        found = m.floats(f"loop_obs_{name}", np.shape(value))
        if found.tobytes() != np.asarray(value, dtype=np.float64).tobytes():
            raise m.error(f"loop_obs_{name}", f"what the saved physics state observes, {np.asarray(value)}", found)
        observation[name] = found.copy()
    return observation


def check_timestep(m: Members, episode_length: int) -> tuple[int, float, float]:
    """The pending TimeStep's (step type, reward, discount): FIRST at an episode's start,
    else MID (a LAST step is followed by a reset before anything is saved)."""
    step_type, reward, discount = m.floats("loop_timestep", (3,), 1.0).tolist()
    expected = 0 if episode_length == 0 else 1
    if step_type != expected or reward < 0 or discount < 0:
        kind = "FIRST" if expected == 0 else "MID"
        raise m.error(
            "loop_timestep", f"[{expected}, reward >= 0, discount >= 0] ({kind})", [step_type, reward, discount]
        )
    return expected, reward, discount


def check_loop_fields(m: Members, window: int) -> dict[str, Any]:
    """The loop state's fields (``loop_state``, without its episodes): of the right kinds,
    and its counters consistent with each other."""
    fields = m.json("loop_state")
    names = [f.name for f in dataclasses.fields(LoopState) if f.name != "episodes"]
    if not isinstance(fields, dict) or sorted(fields) != sorted(names):
        found = sorted(fields) if isinstance(fields, dict) else type(fields).__name__
        raise m.error("loop_state", f"a JSON object with the fields {', '.join(names)}", found)
    for name in ("done", "episode", "episode_length", "goals"):
        if not _integer(fields[name], 2**63):
            raise m.error("loop_state", f"{name}: an integer >= 0", fields[name])
    first = fields["first_goal"]
    if not (_int(first) and (first == -1 or 1 <= first <= fields["done"])):
        raise m.error("loop_state", f"first_goal: -1 or a decision up to {fields['done']}", fields["first_goal"])
    curve = fields["curve"]
    if not isinstance(curve, list) or len(curve) != fields["done"] // window:
        length = len(curve) if isinstance(curve, list) else curve
        raise m.error("loop_state", f"curve: {fields['done'] // window} points ({fields['done']} decisions)", length)
    for name, value in [*(("curve", v) for v in curve), *((n, fields[n]) for n in ("window_sum", *LOOP_TIMING))]:
        if not (_number(value) and value >= 0):
            raise m.error("loop_state", f"{name}: finite numbers >= 0", value)
    if fields["agent_seconds"] > fields["seconds"] or fields["goals"] > fields["done"]:
        raise m.error("loop_state", "agent_seconds <= seconds and goals <= done", fields)
    return fields


def _int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def check_counters(path: Path, fields: dict[str, Any], episodes: list, env: DecisionEnvironment, window: int) -> None:
    """The loop's counters against its episode list (episodes.csv): each episode's end
    and length, how it ended by the task's rules, and the goals, the first goal and the
    learning curve they make."""
    task, end = env.task, 0
    goal = task.reward_of("goal")
    windows = [0.0] * (fields["done"] // window + 1)
    for i, (last, length, outcome) in enumerate(episodes):
        by_rules = (outcome == "truncated" and task.truncates(length)) or (
            outcome == "goal" and not task.truncates(length - 1)
        )
        if last - end != length or length < 1 or last > fields["done"] or not by_rules:
            raise CheckpointError(
                f"{path}: row {i + 2}: {[last, length, outcome]} is not an episode after decision {end}"
            )
        if outcome == "goal":
            windows[(last - 1) // window] += goal
        end = last
    goals = [e for e, _, outcome in episodes if outcome == "goal"]
    counted = {
        "done": end + fields["episode_length"],
        "episode": len(episodes),
        "goals": len(goals),
        "first_goal": goals[0] if goals else -1,
        "curve": windows[: fields["done"] // window],
        "window_sum": windows[-1],
    }
    for name, value in counted.items():
        if fields[name] != value:
            raise CheckpointError(
                f"{path}: the checkpoint's loop state has {name} {fields[name]!r}, its episodes make {value!r}"
            )
    if task.truncates(fields["episode_length"]):
        raise CheckpointError(f"{path}: an episode of {fields['episode_length']} decisions goes on past its time limit")
