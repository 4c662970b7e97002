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

from rrcc.agent import coding, kernel, pcg64, qfunction, replay, selection, traces
from rrcc.agent.selection import Choice
from rrcc.config import AgentConfig, from_mapping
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
        self._uniforms = np.empty(selection.draws(config.selection, config.width_samples, config.sweeps, action.ndim))
        self._pending = None  # (state features, Choice) awaiting its outcome
        self._next = None  # (observation, state features, Choice) chosen in s'
        self._previous = None  # cell of the last decision, for chain_start "previous"
        self._best = np.zeros(action.ndim, dtype=np.int64)  # best cell met by the last selection
        self._n_state = parts.state_coding.n_features  # the most state features active at once
        self.buffer = (
            replay.Buffer(config.replay_capacity, parts.state_space.ndim, action.ndim)
            if config.replay or config.replay_backward
            else None
        )
        self._episode_start = 0  # buffer.added when the episode began
        self._pending_state = None  # s of the pending decision, for the replay buffer
        self.trace = (
            traces.Trace(config.gamma * config.trace_decay, parts.state_coding.n_features, action.ndim)
            if config.trace_decay > 0
            else None
        )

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
        x = np.ascontiguousarray(state, dtype=np.float64)
        if x.shape != self._low.shape:
            box = self.state_space
            raise ValueError(f"agent state: expected shape ({box.ndim},) for {list(box.names)}, found {x.shape}")
        return x

    def q_value(self, state: np.ndarray, action: np.ndarray) -> float:
        """Q(s, a) of eq. 6; ``action`` is joint targets, read as the cell holding them."""
        g = self.action_coding.active(self.action_space.cell_of(action))
        return qfunction.value(self.weights, self.features(state), g, self.norm)

    def act(self, state: np.ndarray, *, temperature: float | None = None) -> Choice:
        """Select an action in ``state`` without learning (consumes the action stream).
        ``temperature`` defaults to the schedule's; 0 gives the greedy sweeps."""
        if temperature is None:
            temperature = self.config.temperature_at(self.decisions)
        return self._decide(self._state_array(state), float(temperature))[1]

    def select(self, features: np.ndarray, *, temperature: float | None = None) -> Choice:
        """Select an action for a state given by its active ``features`` (``act`` without
        the coding of the state)."""
        if temperature is None:
            temperature = self.config.temperature_at(self.decisions)
        v = qfunction.action_weights(self.weights, features)
        cell, best = np.empty(self._best.size, dtype=np.int64), np.zeros(self._best.size, dtype=np.int64)
        uniforms = self.rng.random(out=self._uniforms)
        previous = _NO_CELL if self._previous is None else self._previous
        q, best_q = kernel.select(v, uniforms, float(temperature), previous, cell, best, self._plain)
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
        obs = self._state_array(timestep.observation["position"])
        if self._next is not None and _same(self._next[0], obs):
            _, f, chosen = self._next
        else:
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
        if action is chosen.action or _same(np.asarray(action, dtype=np.float64), chosen.action):
            cell = chosen.cell
        else:
            cell = self.action_space.cell_of(action)
        discount_t = cfg.gamma * float(next_timestep.discount)
        r_t = float(next_timestep.reward)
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
            self.learn(f, cell, r_t, discount_t, 0.0)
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
                self.replay(self.rng.integers(0, self.buffer.size, cfg.replay))
            if cfg.replay_backward and last and discount_t == 0.0:
                self.replay(np.tile(self.buffer.episode_rows(self._episode_start), cfg.replay_backward))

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
        picks = np.asarray(picks, dtype=np.int64)
        kernel.replay_rows(self.weights, picks, tuple(self.buffer.rows()), self._plain)

    def learn(self, features: np.ndarray, cell: np.ndarray, r_t: float, discount_t: float, q_t: float) -> float:
        """One TD update of Q(s, a) (eqs. 9-11) for the active state ``features`` and
        the action ``cell``; ``q_t`` is the max (Q-learning) or the chosen Q (SARSA)
        in s'. Sets ``last_q``, ``last_td``, counts the decision; returns the TD error."""
        cell = np.asarray(cell, dtype=np.int64)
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
        the saved settings are used, not the env's task defaults."""
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        if str(arrays.get("format", "")) != FORMAT:
            raise ValueError(
                f"{path}: expected an rrcc agent file ({FORMAT}), found format {str(arrays.get('format', 'none'))!r}"
            )
        spaces = {side: _box(json.loads(str(arrays[f"{side}_space"]))) for side in ("state", "action")}
        if env is not None:
            _check_spaces(path, spaces["state"], env.task_spec.state, "state")
            _check_spaces(path, spaces["action"], env.task_spec.action, "action")
        config = from_mapping(json.loads(str(arrays["config"])), source=f"{path}: config")
        state = json.loads(str(arrays["rng"]))
        bit_generator = getattr(np.random, state["bit_generator"])()
        bit_generator.state = state
        codings = [coding.Coding.from_arrays(arrays, side) for side in ("state_", "action_")]
        shape = tuple(c.n_features + 2 for c in codings)
        if arrays["weights"].shape != shape:
            raise ValueError(
                f"{path}: weights: expected shape {shape} for the saved features, found {arrays['weights'].shape}"
            )
        parts = Parts(
            config,
            spaces["state"],
            spaces["action"],
            *codings,
            np.array(arrays["weights"]),
            np.random.Generator(bit_generator),
            int(arrays["decisions"]),
        )
        agent = cls(parts=parts)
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


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two float64 arrays hold the same numbers (bytes: quicker than array_equal)."""
    return a is b or (a.shape == b.shape and a.tobytes() == b.tobytes())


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


_NO_CELL = np.zeros(0, dtype=np.int64)
"""No previous cell (and no features: not learning), for the kernels."""
