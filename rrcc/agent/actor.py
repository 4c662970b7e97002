"""The coarse-coding Q agent of Kimura 2007 behind acme's actor interface.

One decision: code the state (rrcc.agent.coding), sum the active weight rows into the
action weights v (rrcc.agent.qfunction), select by Gibbs sampling or flat enumeration
(rrcc.agent.selection), and after the outcome update Q(s, a) with the TD error
(rrcc.agent.rule). For Q-learning the max over a' in s' is the best Q met while
selecting in s', so ``observe`` selects in s' at once and keeps that choice for
the ``select_action`` that follows on the same observation.

Randomness: one seed, split by ``SeedSequence(seed).spawn(2)`` into the stream
that draws the features and the stream that selects actions.

Speed: a decision is one compiled call (``rrcc.agent.kernel.decide``: the selection's
uniforms, the state's features, the action weights, the selection and, from ``observe``,
the update of the previous decision) on records and work arrays built once per agent
(benchmarks/bench_agent.py). The uniforms are the action stream's next ones, drawn in
the kernel by ``rrcc.agent.pcg64`` on the Generator's own state where it can (else by
``rng.random(out=...)`` before the call): the same numbers either way.

Replay (``replay`` > 0, rrcc.agent.replay): after each real update, ``observe`` stores the
transition and makes ``replay`` more updates on stored ones, drawn from the action
stream; with ``replay`` = 0 nothing is stored and nothing more is drawn.

Traces (``trace_decay`` > 0, rrcc.agent.traces): ``observe`` applies each TD error to the
episode's earlier decisions too, after the kernel's update of the newest.
"""

from __future__ import annotations

import json
import math
import os
from typing import NamedTuple

import numpy as np

from rrcc import inputs
from rrcc.agent import coding, kernel, pcg64, qfunction, replay, selection, traces
from rrcc.agent.selection import Choice
from rrcc.config import AgentConfig, from_mapping
from rrcc.inputs import InputError
from rrcc.spaces import GridBox

FORMAT = "rrcc-agent-1"


class Parts(NamedTuple):
    """What an agent is made of, all else derived from it: drawn from a seed (``drawn``)
    or read from an agent file (``Agent.load``)."""

    config: AgentConfig
    state_space: GridBox
    action_space: GridBox
    state_coding: coding.Coding
    action_coding: coding.Coding
    weights: np.ndarray
    """(T_s + 2) x (T_a + 2), the compact form of rrcc.agent.qfunction."""
    rng: np.random.Generator
    """The action stream."""
    decisions: int = 0


def drawn(state: GridBox, action: GridBox, config: AgentConfig, seed: int) -> Parts:
    """The parts of a new agent for these grids and settings, its features drawn from ``seed``."""
    feature_seed, action_seed = np.random.SeedSequence(seed).spawn(2)
    qfunction.check_size(coding.feature_count(state, config, "state"), coding.feature_count(action, config, "action"))
    if config.selection == "flat":
        selection.check_flat(action, config.flat_limit)
    draw = np.random.default_rng(feature_seed)
    state_coding = coding.from_config(state, config, "state", draw)
    action_coding = coding.from_config(action, config, "action", draw)
    weights = qfunction.constant(
        state_coding.n_features, action_coding.n_features, config.initial_q, state_coding.norm * action_coding.norm
    )
    return Parts(config, state, action, state_coding, action_coding, weights, np.random.default_rng(action_seed))


class Agent:
    """Q(s, a) on random rectangular (or grid) features of the state and action grids."""

    def __init__(self, env=None, seed: int = 0, *, parts: Parts | None = None, **overrides) -> None:
        """An agent for ``env`` (its ``task_spec`` gives the spaces and the task file's agent
        settings) with settings changed by ``overrides``, its features drawn from ``seed``;
        or the agent made of ``parts`` (as ``from_spaces`` and ``load`` make one)."""
        if parts is None:
            if env is None:
                raise TypeError("Agent: expected an environment or parts, found neither")
            spec = env.task_spec
            parts = drawn(spec.state, spec.action, spec.agent.replace(**overrides), seed)
        elif env is not None or overrides:
            raise TypeError("Agent: expected an environment (and settings) or parts, found both")
        config, action = parts.config, parts.action_space
        self.config = config
        self.state_space, self.action_space = parts.state_space, action
        self.state_coding, self.action_coding = parts.state_coding, parts.action_coding
        self.weights = parts.weights
        self.rng = parts.rng
        self.decisions = parts.decisions
        self.last_td = math.nan
        self.last_q = math.nan
        self._kernel = kernel.build(config, parts.state_space, action, parts.state_coding, parts.action_coding)
        self._plain = self._kernel.plain()  # what the compiled calls are handed
        # Read out once for the calls around a decision (features, learn, the trace): the
        # state table's arrays, the action masks, the update rule as handed over.
        state = self._kernel.state
        self._masks, self._low, self._high, self._cells = state.masks, state.low, state.high, state.cells
        self._action_masks, self._rule = self._kernel.action.masks, tuple(self._kernel.rule)
        sweeps = config.sweeps_for(action.ndim)
        self._uniforms = np.empty(selection.draws(config.selection, config.width_samples, sweeps, action.ndim))
        self._pending = None  # (state features, Choice) awaiting its outcome
        self._next = None  # (observation, state features, Choice) chosen in s'
        self._previous = None  # cell of the last decision, for chain_start "previous"
        self._best = np.zeros(action.ndim, dtype=np.int64)  # best cell met by the last selection
        self._n_state = parts.state_coding.n_features  # the most state features active at once
        self._state_name = f"agent state ({', '.join(parts.state_space.names)})"
        self.buffer = (
            replay.Buffer(config.replay_capacity, parts.state_space.ndim, action.ndim)
            if config.replay or config.replay_backward
            else None
        )
        self._episode_start = 0  # buffer.added when the episode began
        self._pending_state = None  # s of the pending decision, for the replay buffer
        lam = config.trace_decay_for(action.ndim)
        self.trace = traces.Trace(config.gamma * lam, parts.state_coding.n_features, action.ndim) if lam > 0 else None

    @classmethod
    def from_spaces(cls, state: GridBox, action: GridBox, config: AgentConfig, seed: int = 0) -> Agent:
        """An agent for the given state and action grids, its features drawn from ``seed``."""
        return cls(parts=drawn(state, action, config, seed))

    @property
    def norm(self) -> float:
        """‖F‖₁‖G‖₁ (T_s·T_a with complements, 1 for the grid): Q(s, a) is the sum of its
        active weights over it."""
        return self._kernel.rule.norm

    @property
    def rng(self) -> np.random.Generator:
        """The action stream: the selections' uniforms, replay's picks."""
        return self._rng

    @rng.setter
    def rng(self, value: np.random.Generator) -> None:
        self._rng = value
        self._stream = pcg64.address(value)  # 0: numpy draws the uniforms, not the kernel

    def __getstate__(self) -> dict:
        """For copy and pickle: everything but the stream's address, which is this
        object's own (a copy finds its generator's in ``__setstate__``)."""
        state = self.__dict__.copy()
        del state["_stream"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.rng = state["_rng"]

    # -- values and selection, no learning ------------------------------------------

    def features(self, state: np.ndarray) -> np.ndarray:
        """Indices (int64) of the state's active base features."""
        return coding.active_at_point(self._masks, self._state_array(state), self._low, self._high, self._cells)

    def _state_array(self, state: np.ndarray) -> np.ndarray:
        """The state as the kernels take it: finite float64 of the state box's size (InputError otherwise)."""
        return inputs.numbers(self._state_name, state, self._low.shape)

    def _action_cell(self, action: np.ndarray, name: str) -> np.ndarray:
        """The cell holding the joint targets ``action`` (finite; clipped into the box)."""
        return self.action_space.cell_of(inputs.numbers(name, action, (self.action_space.ndim,)))

    def _features_in(self, features: np.ndarray, name: str) -> np.ndarray:
        """Active state features handed in: int64 indices of the state coding's features."""
        return inputs.indices(name, features, self._n_state, (np.size(features),))

    def _temperature(self, temperature: float | None, name: str) -> float:
        if temperature is None:
            return float(self.config.temperature_at(self.decisions))
        t = inputs.number(name, temperature)
        if t < 0:
            raise InputError(f"{name}: expected a temperature >= 0, found {t!r}")
        return t

    def q_value(self, state: np.ndarray, action: np.ndarray) -> float:
        """Q(s, a) of eq. 6; ``action`` is joint targets, read as the cell holding them."""
        g = self.action_coding.active(self._action_cell(action, "Agent.q_value: action"))
        return qfunction.value(self.weights, self.features(state), g, self.norm)

    def act(self, state: np.ndarray, *, temperature: float | None = None) -> Choice:
        """Select an action in ``state`` without learning (consumes the action stream).
        ``temperature`` defaults to the schedule's; 0 gives the greedy sweeps."""
        return self._decide(self._state_array(state), self._temperature(temperature, "Agent.act: temperature"))[1]

    def select(self, features: np.ndarray, *, temperature: float | None = None) -> Choice:
        """Select an action for a state given by its active ``features`` (``act`` without
        the coding of the state)."""
        temperature = self._temperature(temperature, "Agent.select: temperature")
        v = qfunction.action_weights(self.weights, self._features_in(features, "Agent.select: features"))
        cell, best = np.empty(self._best.size, dtype=np.int64), np.zeros(self._best.size, dtype=np.int64)
        uniforms = self.rng.random(out=self._uniforms)
        previous = _NO_CELL if self._previous is None else self._previous
        q, best_q = kernel.select(v, uniforms, temperature, previous, cell, best, self._plain)
        return Choice(self.action_space.centre_of(cell), cell, q, best_q)

    def _decide(
        self,
        x: np.ndarray,
        temperature: float,
        learn_f: np.ndarray | None = None,
        learn_cell: np.ndarray | None = None,
        r_t: float = 0.0,
        discount_t: float = 0.0,
    ) -> tuple[np.ndarray, Choice]:
        """(active features, choice) in the state ``x`` (as ``_state_array`` gives it),
        as ``select(features(x))`` does, in one compiled call; given the features
        ``learn_f`` and ``learn_cell`` of the previous decision, its reward and discount,
        then ``learn`` on it with the choice's Q as q_t. Python work here is per
        decision: keep it short."""
        cell, f = np.empty(self._best.size, dtype=np.int64), np.empty(self._n_state, dtype=np.int64)
        action = np.empty(cell.size)
        learn, stream = learn_f is not None, self._stream
        count, q, best_q, q_tm1, error = kernel.decide(
            x,
            temperature,
            (f, cell, self._best, action),
            _NO_CELL if self._previous is None else self._previous,
            (True, learn_f, learn_cell, r_t, discount_t) if learn else (False, _NO_CELL, cell, r_t, discount_t),
            self.weights,
            stream,
            self._uniforms if stream else self._rng.random(out=self._uniforms),
            self._plain,
        )
        if learn:
            self.decisions += 1
            self.last_td, self.last_q = error, q_tm1
        return f[:count], Choice(action, cell, q, best_q)

    # -- acme actor interface ------------------------------------------------------

    def observe_first(self, timestep) -> None:
        """Start an episode: forget any choice made for the previous one."""
        self._pending = self._next = None
        if self.buffer is not None:
            self._episode_start = self.buffer.added
        if self.trace is not None:
            self.trace.clear()

    def select_action(self, timestep) -> np.ndarray:
        """Joint targets (cell centres, float64, shape (N_action,)) for the timestep's
        state: the choice ``observe`` already made there, else a fresh selection."""
        position = timestep.observation["position"]
        if self._next is not None and _same_state(self._next[0], position):  # checked when observed
            obs, f, chosen = self._next
        else:
            obs = self._state_array(position)
            f, chosen = self._decide(obs, float(self.config.temperature_at(self.decisions)))
        self._next = None
        self._pending = (f, chosen)
        self._previous = chosen.cell
        if self.buffer is not None:
            self._pending_state = obs.copy()
        return chosen.action

    def observe(self, action: np.ndarray, next_timestep) -> None:
        """Learn from one transition (eqs. 9-11): the action returned by the last
        ``select_action``, its reward and next state. Selects in s' unless the step
        is LAST with discount 0 (nothing to bootstrap)."""
        if self._pending is None:
            raise RuntimeError("Agent.observe: no action awaits an outcome; call select_action first")
        cfg = self.config
        f, chosen = self._pending
        if action is chosen.action or _same(np.asarray(action), chosen.action):
            cell = chosen.cell
        else:
            cell = self._action_cell(action, "Agent.observe: action")
        discount_t = cfg.gamma * inputs.number("Agent.observe: discount", next_timestep.discount)
        r_t = inputs.number("Agent.observe: reward", next_timestep.reward)
        last = next_timestep.last()
        self._next = None
        if not last or discount_t != 0.0:
            # Select in s' and learn on (s, a) in one call: the max Q met in s' (or,
            # for SARSA, the chosen Q) is q_t.
            obs = self._state_array(next_timestep.observation["position"])
            temperature = float(cfg.temperature_at(self.decisions + 1))
            f_t, chosen_t = self._decide(obs, temperature, f, cell, r_t, discount_t)
            if not last:
                self._next = (obs.copy(), f_t, chosen_t)
            next_cell = chosen_t.cell if self._kernel.rule.sarsa else self._best
        else:
            self._learn(f, cell, r_t, discount_t, 0.0)
            next_cell = None
        self._pending = None
        if self.trace is not None:
            # The episode's end clears the trace; so does, for Q-learning with Watkins's cut,
            # an exploratory choice in s' (not the best cell the search met).
            keep = not last and (self._kernel.rule.sarsa or not cfg.trace_cut or _same(self._best, chosen_t.cell))
            self._trace_step(f, cell, keep)
        if self.buffer is not None:
            self.buffer.add(self._pending_state, cell, r_t, discount_t, _position(next_timestep), next_cell)
            if cfg.replay:
                # Drawn uniformly with replacement from the action stream.
                self._replay(self.rng.integers(0, self.buffer.size, cfg.replay))
            if cfg.replay_backward and last and discount_t == 0.0:
                self._replay(np.tile(self.buffer.episode_rows(self._episode_start), cfg.replay_backward))

    def _trace_step(self, f: np.ndarray, cell: np.ndarray, keep: bool) -> None:
        """The last TD error applied to the trace's decisions; then the decision just
        learnt from joins the trace (``keep``) or the trace is cleared."""
        t = self.trace
        kernel.trace(self.weights, self.last_td, tuple(t.rows()), t.size, self._action_masks, self._rule)
        if keep:
            t.push(f, cell)
        else:
            t.clear()

    def replay(self, picks: np.ndarray) -> None:
        """The TD updates of the replay buffer's transitions ``picks`` (row indices), in
        order, q_t read at the stored cell of s' (rrcc.agent.replay); the decision count and
        ``last_td`` stay as they are."""
        if self.buffer is None:
            raise InputError("Agent.replay: this agent keeps no replay buffer (its replay and replay_backward are 0)")
        self._replay(inputs.indices("Agent.replay: picks", picks, self.buffer.size, (np.size(picks),)))

    def _replay(self, picks: np.ndarray) -> None:
        kernel.replay_rows(self.weights, picks, tuple(self.buffer.rows()), self._plain)

    def learn(self, features: np.ndarray, cell: np.ndarray, r_t: float, discount_t: float, q_t: float) -> float:
        """One TD update of Q(s, a) (eqs. 9-11) for the active state ``features`` and
        the action ``cell``; ``q_t`` is the max (Q-learning) or the chosen Q (SARSA)
        in s'. Sets ``last_q``, ``last_td``, counts the decision; returns the TD error."""
        features = self._features_in(features, "Agent.learn: features")
        cell = inputs.indices("Agent.learn: cell", cell, self.action_space.cells, (self.action_space.ndim,))
        r_t, discount_t, q_t = (inputs.number(f"Agent.learn: {n}", v) for n, v in zip(_LEARNT, (r_t, discount_t, q_t)))
        return self._learn(features, cell, r_t, discount_t, q_t)

    def _learn(self, features: np.ndarray, cell: np.ndarray, r_t: float, discount_t: float, q_t: float) -> float:
        q_tm1, error = kernel.learn(
            self.weights, features, cell, float(r_t), float(discount_t), float(q_t), self._action_masks, self._rule
        )
        self.decisions += 1
        self.last_td, self.last_q = error, q_tm1
        return error

    # -- persistence -------------------------------------------------------------

    def save(self, path: str | os.PathLike) -> None:
        """Write the agent to one .npz file at ``path`` (no pickle): settings, spaces,
        features, weights, RNG state, decision count, any pending choice and the replay buffer."""
        arrays = {
            "format": np.array(FORMAT),
            "config": np.array(json.dumps(self.config.to_dict())),
            "state_space": np.array(json.dumps(self.state_space.to_dict())),
            "action_space": np.array(json.dumps(self.action_space.to_dict())),
            "weights": self.weights,
            "rng": np.array(json.dumps(self.rng.bit_generator.state)),
            "decisions": np.array(self.decisions, dtype=np.int64),
            **self.state_coding.to_arrays("state_"),
            **self.action_coding.to_arrays("action_"),
        }
        if self._previous is not None:
            arrays["previous_cell"] = self._previous
        if self._pending is not None:
            arrays.update(_choice_arrays("pending_", *self._pending))
        if self.buffer is not None:
            arrays.update(self.buffer.to_arrays())
            arrays["replay_episode_start"] = np.array(self._episode_start, dtype=np.int64)
            if self._pending_state is not None:
                arrays["pending_state"] = self._pending_state
        if self.trace is not None:
            arrays.update(self.trace.to_arrays())
        if self._next is not None:
            arrays["next_observation"] = self._next[0]
            arrays.update(_choice_arrays("next_", *self._next[1:]))
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike, env=None) -> Agent:
        """The agent saved at ``path``, bit for bit. With ``env``, its state and action
        spaces must match the saved ones (ValueError naming the fields otherwise);
        the saved settings are used, not the env's task defaults. Whatever the compiled
        calls index with or sum is checked first (``InputError`` naming the member)."""
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        if str(arrays.get("format", "")) != FORMAT:
            raise ValueError(
                f"{path}: expected an rrcc agent file ({FORMAT}), found format {str(arrays.get('format', 'none'))!r}"
            )
        try:
            parts = _parts(path, arrays, env)
        except KeyError as err:
            raise InputError(f"{path}: expected an rrcc agent file, found no member {err.args[0]!r}") from None
        except json.JSONDecodeError as err:
            raise InputError(f"{path}: a member is not valid JSON ({err})") from None
        agent = cls(parts=parts)
        _check_file(path, arrays, agent)
        agent._resume(arrays)
        return agent

    def _resume(self, arrays: dict[str, np.ndarray]) -> None:
        """What ``save`` wrote of a decision in flight: the previous cell, the pending and the
        next choice, the replay buffer's and the trace's rows."""
        self._previous = arrays.get("previous_cell")
        if self.buffer is not None and "replay_added" in arrays:
            self.buffer.load_arrays(arrays)
            self._episode_start = int(arrays["replay_episode_start"])
            self._pending_state = arrays.get("pending_state")
        if self.trace is not None and "trace_counts" in arrays:
            self.trace.load_arrays(arrays)
        if "pending_cell" in arrays:
            self._pending = _choice_from(arrays, "pending_", self.action_space)
        if "next_cell" in arrays:
            self._next = (arrays["next_observation"], *_choice_from(arrays, "next_", self.action_space))


def _parts(path, arrays: dict[str, np.ndarray], env) -> Parts:
    """The Parts an agent file holds (its coding's cells those of its boxes, its weights finite)."""
    spaces = {side: _box(json.loads(str(arrays[f"{side}_space"]))) for side in ("state", "action")}
    if env is not None:
        _check_spaces(path, spaces["state"], env.task_spec.state, "state")
        _check_spaces(path, spaces["action"], env.task_spec.action, "action")
    config = from_mapping(json.loads(str(arrays["config"])), source=f"{path}: config")
    codings = [coding.Coding.from_arrays(arrays, side) for side in ("state_", "action_")]
    for side, code in zip(("state", "action"), codings):
        found, grid = code.cells.tolist(), spaces[side].cells.tolist()
        if found != grid:
            raise InputError(f"{path}: {side}_cells: expected the {side} grid's {grid}, found {found}")
    shape = tuple(c.n_features + 2 for c in codings)
    weights = inputs.numbers(f"{path}: weights", arrays["weights"])
    if weights.shape != shape:
        raise ValueError(f"{path}: weights: expected shape {shape} for the saved features, found {weights.shape}")
    decisions = inputs.indices(f"{path}: decisions", arrays["decisions"], np.iinfo(np.int64).max, ())
    rng = _generator(path, str(arrays["rng"]))
    return Parts(config, *spaces.values(), *codings, np.array(weights), rng, int(decisions))


def _generator(path, text: str) -> np.random.Generator:
    """The action stream of an agent file: a PCG64 Generator (what ``drawn`` makes)."""
    bits = np.random.PCG64()
    try:
        state = json.loads(text)
        if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
            raise ValueError("not a PCG64 state")
        bits.state = state
    except (ValueError, TypeError, KeyError) as err:
        raise InputError(f"{path}: rng: expected a PCG64 state, found {text[:100]!r} ({err})") from None
    return np.random.Generator(bits)


def _check_file(path, arrays: dict[str, np.ndarray], agent: Agent) -> None:
    """What ``Agent._resume`` hands the compiled calls, in range and finite: the cells and
    features of the pending and next choices, the replay buffer's rows, the trace's."""
    cells, n_f, ns = agent.action_space.cells, agent._n_state, agent.state_space.ndim

    def ints(name: str, below, shape: tuple[int, ...]) -> None:
        inputs.indices(f"{path}: {name}", arrays[name], below, shape)

    def floats(name: str, shape: tuple[int, ...]) -> None:
        inputs.numbers(f"{path}: {name}", arrays[name], shape)

    if "previous_cell" in arrays:
        ints("previous_cell", cells, (cells.size,))
    for prefix in ("pending_", "next_"):
        if prefix + "cell" in arrays:
            ints(prefix + "features", n_f, (np.size(arrays[prefix + "features"]),))
            ints(prefix + "cell", cells, (cells.size,))
            floats(prefix + "q", (2,))
    for name in ("next_observation", "pending_state"):
        if name in arrays:
            floats(name, (ns,))
    if agent.buffer is not None and "replay_added" in arrays:
        n = np.size(arrays["replay_rewards"])
        for name in ("replay_rewards", "replay_discounts"):
            floats(name, (n,))
        for name in ("replay_states", "replay_next_states"):
            floats(name, (n, ns))
        for name in ("replay_cells", "replay_next_cells"):
            ints(name, cells, (n, cells.size))
        ints("replay_added", np.iinfo(np.int64).max, ())
        ints("replay_episode_start", int(arrays["replay_added"]) + 1, ())
    if agent.trace is not None and "trace_counts" in arrays:
        n = np.size(arrays["trace_counts"])
        ints("trace_counts", n_f + 1, (n,))
        ints("trace_features", n_f, (n, n_f))
        ints("trace_cells", cells, (n, cells.size))
        floats("trace_coefficients", (n,))


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two float64 arrays hold the same numbers (bytes: quicker than array_equal)."""
    return a is b or (a.shape == b.shape and a.tobytes() == b.tobytes())


def _same_state(a: np.ndarray, b) -> bool:
    """Whether ``b`` is the float64 array of the (checked) state ``a``."""
    return type(b) is np.ndarray and b.dtype == a.dtype and _same(a, b)


def _position(timestep) -> np.ndarray:
    return np.asarray(timestep.observation["position"], dtype=np.float64)


def _choice_arrays(prefix: str, f: np.ndarray, chosen: Choice) -> dict[str, np.ndarray]:
    return {prefix + "features": f, prefix + "cell": chosen.cell, prefix + "q": np.array([chosen.q, chosen.best_q])}


def _choice_from(arrays, prefix: str, box: GridBox) -> tuple[np.ndarray, Choice]:
    cell = arrays[prefix + "cell"]
    q, best_q = arrays[prefix + "q"].tolist()
    return arrays[prefix + "features"], Choice(box.centre_of(cell), cell, q, best_q)


def _box(d: dict) -> GridBox:
    return GridBox(
        names=tuple(d["names"]), low=np.array(d["low"]), high=np.array(d["high"]), cells=np.array(d["cells"])
    )


def _check_spaces(path, saved: GridBox, env_box: GridBox, side: str) -> None:
    """Raise ValueError naming every field where the env's ``side`` space differs."""
    found, expected = saved.to_dict(), env_box.to_dict()
    wrong = [
        f"{side}.{name}: expected {expected[name]} (environment), found {found[name]} (file)"
        for name in ("names", "low", "high", "cells")
        if found[name] != expected[name]
    ]
    if wrong:
        raise ValueError(f"{path}: agent does not fit the environment's {side} space: " + "; ".join(wrong))


_LEARNT = ("r_t", "discount_t", "q_t")
_NO_CELL = np.zeros(0, dtype=np.int64)
"""No previous cell (and no features: not learning), for the kernels."""
