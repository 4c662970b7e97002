"""The coarse-coding Q agent of Kimura 2007 behind acme's actor interface.

One decision: code the state (rrcc.agent.coding), sum the active weight rows into the
action weights v (rrcc.agent.qfunction), select by Gibbs sampling or flat enumeration
(rrcc.agent.selection), and after the outcome update Q(s, a) with the TD error
(rrcc.agent.td). For Q-learning the max over a' in s' is the best Q met while
selecting in s', so ``observe`` selects in s' at once and keeps that choice for
the ``select_action`` that follows on the same observation.

Randomness: one seed, split by ``SeedSequence(seed).spawn(2)`` into the stream
that draws the features and the stream that selects actions.

Speed: a decision is one compiled call (``_decide``: the selection's uniforms, the
state's features, the action weights, the selection and, from ``observe``, the update
of the previous decision) on work arrays allocated once per agent
(benchmarks/bench_agent.py). The uniforms are the action stream's next ones, drawn in
the kernel by ``rrcc.agent.pcg64`` on the Generator's own state where it can (else by
``rng.random(out=...)`` before the call): the same numbers either way.

Replay (``replay`` > 0, rrcc.agent.replay): after each real update, ``observe`` stores the
transition and makes ``replay`` more updates on stored ones, drawn from the action
stream; with ``replay`` = 0 nothing is stored or drawn, and every run is as before.

Traces (``trace_decay`` > 0, rrcc.agent.traces): ``observe`` applies each TD error to the
episode's earlier decisions too, after the kernel's update of the newest.
"""

from __future__ import annotations

import json
import math
import os

import numba
import numpy as np

from rrcc.agent import coding, pcg64, qfunction, replay, selection, traces, workspace
from rrcc.agent.selection import Choice
from rrcc.config import AgentConfig, from_mapping
from rrcc.spaces import GridBox

FORMAT = "rrcc-agent-1"


class Agent:
    """Q(s, a) on random rectangular (or grid) features of the state and action grids."""

    def __init__(self, env, seed: int = 0, **overrides) -> None:
        """An agent for ``env`` (its ``task_spec`` gives the spaces and the task
        file's agent settings), with settings changed by ``overrides``."""
        spec = env.task_spec
        other = Agent.from_spaces(spec.state, spec.action, spec.agent.replace(**overrides), seed)
        self.__dict__.update(other.__dict__)

    @classmethod
    def from_spaces(cls, state: GridBox, action: GridBox, config: AgentConfig, seed: int = 0) -> Agent:
        """An agent for the given state and action grids, its features drawn from ``seed``."""
        feature_seed, action_seed = np.random.SeedSequence(seed).spawn(2)
        qfunction.check_size(
            coding.feature_count(state, config, "state"), coding.feature_count(action, config, "action")
        )
        if config.selection == "flat":
            selection.check_flat(action, config.flat_limit)
        draw = np.random.default_rng(feature_seed)
        state_coding = coding.from_config(state, config, "state", draw)
        action_coding = coding.from_config(action, config, "action", draw)
        weights = qfunction.constant(
            state_coding.n_features, action_coding.n_features, config.initial_q, state_coding.norm * action_coding.norm
        )
        return cls._assemble(
            state, action, config, state_coding, action_coding, weights, np.random.default_rng(action_seed)
        )

    @classmethod
    def _assemble(cls, state, action, config, state_coding, action_coding, weights, rng, decisions: int = 0) -> Agent:
        agent = cls.__new__(cls)
        agent.config = config
        agent.state_space, agent.action_space = state, action
        agent.state_coding, agent.action_coding = state_coding, action_coding
        agent.weights = weights  # (T_s + 2) x (T_a + 2), the compact form of rrcc.agent.qfunction
        agent.rng = rng
        agent.decisions = decisions
        agent.last_td = math.nan
        agent.last_q = math.nan
        agent._norm = float(state_coding.norm * action_coding.norm)
        # Writeable copies of the box bounds: numba dispatches read-only arrays slowly.
        agent._low, agent._high = state.low.copy(), state.high.copy()
        agent._work = workspace.workspace(action_coding, config.width_samples)
        agent._uniforms = np.empty(selection.draws(config.selection, config.width_samples, config.sweeps, action.ndim))
        agent._ndim, agent._n_state = action.ndim, state_coding.n_features
        agent._start_code = selection.START_CODES[config.chain_start]
        # What _decide reads besides the decision's own arguments, in its order.
        sc, ac = state_coding, action_coding
        agent._static = (
            agent._low,
            agent._high,
            sc.masks,
            sc.cells,
            agent._norm,
            ac.masks,
            ac.sensitive_masks,
            ac.lo_by_dim,
            ac.hi_by_dim,
            ac.cells,
            action.low.copy(),
            action.high.copy(),
            config.selection == "flat",
            config.width_samples,
            config.sweeps,
            float(config.width_floor * agent._norm),
            config.rule == "sarsa",
            config.alpha,
            config.update == "literal",
            sc.complement,
            *workspace.work_buffers(ac, config.width_samples),
        )
        agent._pending = None  # (state features, Choice) awaiting its outcome
        agent._next = None  # (observation, state features, Choice) chosen in s'
        agent._previous = None  # cell of the last decision, for chain_start "previous"
        agent._best = np.zeros(action.ndim, dtype=np.int64)  # best cell met by the last selection
        agent.buffer = (
            replay.Buffer(config.replay_capacity, state.ndim, action.ndim)
            if config.replay or config.replay_backward
            else None
        )
        agent._episode_start = 0  # buffer.added when the episode began
        agent.trace = (
            traces.Trace(config.gamma * config.trace_decay, state_coding.n_features, action.ndim)
            if config.trace_decay > 0
            else None
        )
        agent._pending_state = None  # s of the pending decision, for the replay buffer
        return agent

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
        sc = self.state_coding
        return coding.active_at_point(sc.masks, self._state_array(state), self._low, self._high, sc.cells)

    def _state_array(self, state: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(state, dtype=np.float64)
        if x.shape != self._low.shape:
            box = self.state_space
            raise ValueError(f"agent state: expected shape ({box.ndim},) for {list(box.names)}, found {x.shape}")
        return x

    def q_value(self, state: np.ndarray, action: np.ndarray) -> float:
        """Q(s, a) of eq. 6; ``action`` is joint targets, read as the cell holding them."""
        g = self.action_coding.active(self.action_space.cell_of(action))
        return qfunction.value(self.weights, self.features(state), g, self._norm)

    def act(self, state: np.ndarray, *, temperature: float | None = None) -> Choice:
        """Select an action in ``state`` without learning (consumes the action stream).
        ``temperature`` defaults to the schedule's; 0 gives the greedy sweeps."""
        if temperature is None:
            temperature = self.config.temperature_at(self.decisions)
        return self._decide(self._state_array(state), float(temperature))[1]

    def select(self, features: np.ndarray, *, temperature: float | None = None) -> Choice:
        """Select an action for a state given by its active ``features`` (``act`` without
        the coding of the state)."""
        cfg = self.config
        if temperature is None:
            temperature = cfg.temperature_at(self.decisions)
        v = qfunction.action_weights(self.weights, features)
        return selection.select(
            self.action_coding,
            self.action_space,
            v,
            self._norm,
            self.rng.random(out=self._uniforms),
            method=cfg.selection,
            n_random=cfg.width_samples,
            sweeps=cfg.sweeps,
            temperature=temperature,
            width_floor=cfg.width_floor,
            start=cfg.chain_start,
            previous=self._previous,
            work=self._work,
        )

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
        code = self._start_code
        if code == 1 and self._previous is not None:
            cell = self._previous.copy()
        else:
            code = 2 if code == 1 else code
            cell = np.empty(self._ndim, dtype=np.int64)
        action, f = np.empty(self._ndim), np.empty(self._n_state, dtype=np.int64)
        learn, stream = learn_f is not None, self._stream
        count, q, best_q, q_tm1, error = _decide(
            x,
            f,
            cell,
            self._best,
            action,
            stream,
            self._uniforms if stream else self._rng.random(out=self._uniforms),
            self.weights,
            temperature,
            code,
            learn,
            learn_f if learn else _NO_FEATURES,
            learn_cell if learn else cell,
            r_t,
            discount_t,
            *self._static,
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
            next_cell = chosen_t.cell if cfg.rule == "sarsa" else self._best
        else:
            self.learn(f, cell, r_t, discount_t, 0.0)
            next_cell = None
        self._pending = None
        if self.trace is not None:
            # The episode's end clears the trace; so does, for Q-learning with Watkins's cut,
            # an exploratory choice in s' (not the best cell the search met).
            keep = not last and (cfg.rule == "sarsa" or not cfg.trace_cut or _same(self._best, chosen_t.cell))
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
        cfg, t = self.config, self.trace
        traces.apply(
            self.weights,
            self.last_td,
            t.features,
            t.counts,
            t.cells,
            t.coefficients,
            t.size,
            self.action_coding.masks,
            cfg.alpha,
            self._norm,
            cfg.update == "literal",
            self.state_coding.complement,
        )
        if keep:
            t.push(f, cell)
        else:
            t.clear()

    def replay(self, picks: np.ndarray) -> None:
        """The TD updates of the replay buffer's transitions ``picks`` (row indices), in
        order, q_t read at the stored cell of s' (rrcc.agent.replay); the decision count and
        ``last_td`` stay as they are."""
        buf, cfg, sc = self.buffer, self.config, self.state_coding
        picks = np.asarray(picks, dtype=np.int64)
        replay.replay(
            self.weights,
            picks,
            buf.states,
            buf.cells,
            buf.rewards,
            buf.discounts,
            buf.next_states,
            buf.next_cells,
            self._low,
            self._high,
            sc.masks,
            sc.cells,
            self.action_coding.masks,
            self._norm,
            cfg.rule == "sarsa",
            cfg.alpha,
            cfg.update == "literal",
            sc.complement,
        )

    def learn(self, features: np.ndarray, cell: np.ndarray, r_t: float, discount_t: float, q_t: float) -> float:
        """One TD update of Q(s, a) (eqs. 9-11) for the active state ``features`` and
        the action ``cell``; ``q_t`` is the max (Q-learning) or the chosen Q (SARSA)
        in s'. Sets ``last_q``, ``last_td``, counts the decision; returns the TD error."""
        cfg = self.config
        g = coding.active_at_cell(self.action_coding.masks, np.asarray(cell, dtype=np.int64))
        q_tm1, error = replay.td_update(
            self.weights,
            features,
            g,
            float(r_t),
            float(discount_t),
            float(q_t),
            cfg.rule == "sarsa",
            cfg.alpha,
            self._norm,
            cfg.update == "literal",
            self.state_coding.complement,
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
        agent = cls._assemble(
            spaces["state"],
            spaces["action"],
            config,
            *codings,
            np.array(arrays["weights"]),
            np.random.Generator(bit_generator),
            int(arrays["decisions"]),
        )
        agent._previous = arrays.get("previous_cell")
        if agent.buffer is not None and "replay_added" in arrays:
            agent.buffer.load_arrays(arrays)
            agent._episode_start = int(arrays["replay_episode_start"])
            agent._pending_state = arrays.get("pending_state")
        if agent.trace is not None and "trace_counts" in arrays:
            agent.trace.load_arrays(arrays)
        if "pending_cell" in arrays:
            agent._pending = _choice_from(arrays, "pending_", agent.action_space)
        if "next_cell" in arrays:
            agent._next = (arrays["next_observation"], *_choice_from(arrays, "next_", agent.action_space))
        return agent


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


_NO_FEATURES = np.zeros(0, dtype=np.int64)


@numba.njit(cache=True)
def _decide(
    x: np.ndarray,
    f: np.ndarray,
    cell: np.ndarray,
    best_cell: np.ndarray,
    action: np.ndarray,
    stream: int,
    uniforms: np.ndarray,
    w: np.ndarray,
    temperature: float,
    start: int,
    learn: bool,
    learn_f: np.ndarray,
    learn_cell: np.ndarray,
    r_t: float,
    discount_t: float,
    low: np.ndarray,
    high: np.ndarray,
    state_masks: np.ndarray,
    state_cells: np.ndarray,
    norm: float,
    masks: np.ndarray,
    sensitive: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    cells: np.ndarray,
    action_low: np.ndarray,
    action_high: np.ndarray,
    flat: bool,
    n_random: int,
    sweeps: int,
    floor: float,
    sarsa: bool,
    alpha: float,
    literal: bool,
    complement: bool,
    floats: np.ndarray,
    words: np.ndarray,
    ints: np.ndarray,
) -> tuple[int, float, float, float, float]:
    """One decision in state ``x``: the uniforms drawn (``pcg64.fill``) unless ``stream``
    is 0 (drawn already), its active features into ``f``, then the selection
    into ``cell`` and ``action`` (the cell's centre, as GridBox.centre_of computes it) and
    the best cell met into ``best_cell``,
    then, if ``learn``, eqs. 9-11 for (``learn_f``, ``learn_cell``) with q_t the best
    Q met (Q-learning) or the chosen Q (SARSA), on the weights before this update.
    The arguments from ``low`` on are Agent._static. Returns (number of features,
    Q chosen, best Q met, Q(s, a) before the update, TD error)."""
    if stream != 0:
        pcg64.fill(stream, uniforms)
    work = workspace.work_views(floats, words, ints, masks.shape[2], cells.size, lo.shape[1], cells.max() + 1, n_random)
    state_cell = coding.cell_of(x, low, high, state_cells)
    count = coding.active_into(state_masks, state_cell, np.empty(state_masks.shape[2], dtype=np.uint64), f)
    qfunction.action_weights_into(w, f[:count], work.v)
    q, best_q = selection.choose(
        work.v,
        norm,
        masks,
        sensitive,
        lo,
        hi,
        cells,
        uniforms,
        flat,
        n_random,
        sweeps,
        temperature,
        floor,
        start,
        cell,
        work.best,
        work,
    )
    best_cell[:] = work.best
    for n in range(cell.size):
        action[n] = action_low[n] + (cell[n] + 0.5) * (action_high[n] - action_low[n]) / cells[n]
    q_tm1, error = np.nan, np.nan
    if learn:
        g = work.g[: coding.active_into(masks, learn_cell, work.words, work.g)]
        q_tm1, error = replay.td_update(
            w, learn_f, g, r_t, discount_t, best_q if not sarsa else q, sarsa, alpha, norm, literal, complement
        )
    return count, q, best_q, q_tm1, error
