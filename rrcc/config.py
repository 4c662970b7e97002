"""The settings a task file holds: the agent's (``[agent]``) and the motion's (``[motion]``).

Each is one documented dataclass (``rrcc.schema`` turns its fields into parsing,
errors and command-line flags). An agent setting is read from a task file's
``[agent]`` table, overridable from Python (``rrcc.Agent(env, alpha=0.1)``) and
from the command line (``rrcc train arm8 --alpha 0.1``). Every field is a setting
of the paper (docs/paper.md names them) or one that measurement showed to matter;
none is a constant buried in code.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

from rrcc import schema

MAX_CELLS = 10_000
"""Cells per dimension of a grid (a task's state and action grids, a grid coding): more
would take memory to no end (a coding's masks hold one entry per cell)."""
MAX_FEATURES = 1_000_000
"""Random rectangles per side (the weights are bounded further by rrcc.agent.qfunction)."""
MAX_ALPHA = 2.0
"""The largest step size of the normalised update."""
MAX_SWEEPS = 10_000
MAX_WIDTH_SAMPLES = 100_000
MAX_STEPS = 1_000_000
"""Physics steps one motion may take (a motion's trajectory is held in memory)."""

Coding = Literal["random", "grid"]
Selection = Literal["gibbs", "flat"]
Rule = Literal["q", "sarsa"]
Update = Literal["normalised", "literal"]
ChainStart = Literal["best_random", "previous", "random"]
MotionMode = Literal["kinematic", "dynamic"]
CollisionRule = Literal["backoff", "stop"]


MIN_SENSITIVITY = 0.01
"""The least p: a feature sensitive to no component is redrawn, (1 - p)^N of the time,
so below 1% making the agent would take forever."""
SENSITIVE_COMPONENTS = 2.4
"""The default p makes a rectangle sensitive to this many of a coding's n components on average:
p = 2.4 / n, the paper's p = 0.3 at N = 8; arm16 learns with 0.15 and not with 0.3 (docs/results.md)."""
MAX_DEFAULT_SENSITIVITY = 0.6
"""The default p for a coding of few components (n <= 4): the paper's rod's."""
BASE_COMPONENTS = 8
"""The paper's 8-link arm: the default features and sweeps are its settings for a coding over up to this many
components, and grow with the components above it (``AgentConfig.features_for``, ``AgentConfig.sweeps_for``)."""
BASE_FEATURES = 200
"""The default T_s and T_a for up to 8 components (the paper's); above, 200·(n / 8)^1.5: 566 at 16, 1,600 at 32."""
BASE_SWEEPS = 40
"""The default K for up to 8 action components (the paper's); above, 5 more per 2 components (rounded down):
60 at 16, 100 at 32."""
MANY_COMPONENTS_TRACE_DECAY = 0.9
"""The default λ of Watkins's Q(λ) for an action of more than 8 components (none below, where the best λ differs
per task): arm16 reaches the goal greedily in 9/10 seeds within 40,000 decisions with it, 7/10 without."""
UNBUDGETED_ANNEAL_DECISIONS = 40_000
"""The anneal's span where none is set and no budget is known (``AgentConfig.anneal_span``): the span every run had
before the anneal followed the budget, and ``rrcc train``'s default budget."""
DEFAULT_GRID_CELLS = 256
"""The default regular grid has at most this many cells per side: the paper's baselines (6^3, 4^4, 2^8)."""


@dataclasses.dataclass(frozen=True)
class AgentConfig:
    """Settings of the coarse-coding Q agent (Kimura 2007, eqs. 4-11)."""

    coding: Coding = "random"
    """Feature coding of state and action: random rectangles or a regular grid."""
    state_features: int | None = None
    """T_s: random rectangular features over the state (2·T_s with complements; none: 200 for a state of up to 8
    components, the paper's, and 200·(n / 8)^1.5 for n above: 566 at 16, 1,600 at 32)."""
    action_features: int | None = None
    """T_a: random rectangular features over the action (2·T_a with complements; none: as ``state_features``, by
    the action's components)."""
    sensitivity: float | None = None
    """p: probability that a feature is sensitive to each input component (none: 2.4 / n for a coding over n
    components, at most 0.6, so a rectangle is sensitive to about 2.4 of them: 0.3 at N = 8, 0.15 at N = 16)."""
    grid_state_cells: tuple[int, ...] | None = None
    """Grid coding: cells per state dimension (one value for all, or one each; none: the most that keep the grid
    within 256 cells, at least 2: the paper's 6^3, 4^4 and 2^8)."""
    grid_action_cells: tuple[int, ...] | None = None
    """Grid coding: cells per action dimension (as ``grid_state_cells``)."""
    alpha: float = 0.2
    """Step size: one update moves Q(s, a) by alpha·td (see ``update``)."""
    gamma: float = 0.9
    """Discount per decision."""
    temperature: float = 0.4
    """T of eq. 7 at the start of the run (0 means greedy)."""
    temperature_end: float | None = 0.1
    """If set, T is annealed linearly to this value over ``anneal_decisions`` (none: T stays constant, the paper's)."""
    anneal_decisions: int | None = None
    """Decisions over which T goes linearly from ``temperature`` to ``temperature_end`` (> 0 with ``temperature_end``);
    T stays at ``temperature_end`` after them. None: the run's own budget (``rrcc train --decisions``, a sweep cell's
    ``decisions``; a resumed run keeps the span it started with), or 40,000 where no budget is known (an agent made
    in Python: pass ``anneal_decisions`` to match a run)."""
    selection: Selection = "gibbs"
    """Gibbs sampling (eq. 8) or flat enumeration of all D^N action cells (eq. 7)."""
    sweeps: int | None = None
    """K: Gibbs sweeps per decision (none: 40 for an action of up to 8 components, the paper's, and 2.5 more per
    component above: 60 at 16, 100 at 32, where the search must climb more coordinates)."""
    width_samples: int = 200
    """M: random actions whose Q mean and standard deviation set offset and width."""
    width_floor: float = 0.01
    """Least width of eq. 7, in Q units (0: none, the paper's). The width is the spread of Q over the M random actions,
    so selection ignores the scale of Q; with a floor, Q differences far below it no longer decide the action, and
    an agent whose Q has shrunk towards 0 explores again instead of repeating one action."""
    chain_start: ChainStart = "best_random"
    """Where the Gibbs chain starts: the best of the M random actions, the previous action, or a random one."""
    rule: Rule = "q"
    """Learning rule: Q-learning (max by the Gibbs search in s') or SARSA."""
    update: Update = "normalised"
    """'normalised': one update moves Q(s,a) by alpha·td; 'literal': eq. 11 as printed (alpha·td/(T_s·T_a))."""
    flat_limit: int = 2_000_000
    """Flat selection refuses action spaces with more than this many cells."""
    replay: int = 0
    """Experience replay: TD updates on stored past decisions (drawn uniformly) after each real one (0: none, the
    paper's). Exact in kinematic mode, where a decision is deterministic; the max in s' is read at the best cell the
    search in s' met when the decision was made (rrcc.agent.replay)."""
    replay_backward: int = 0
    """Backward replay: when an episode ends in the goal (discount 0), its decisions are replayed from the last to the
    first this many times (0: never), so the goal's reward reaches the start of the path in one pass
    (rrcc.agent.replay)."""
    replay_capacity: int = 20000
    """Replay buffer: the last this many decisions are kept (with ``replay`` or ``replay_backward`` > 0)."""
    initial_q: float = 0.0
    """Q(s, a) everywhere before learning (0, the paper's). Above 0 is optimism: each decision lowers the Q of what it
    tried, and of what generalises from it, towards gamma times what follows, so selection turns to what was tried
    least until the first goals are met."""
    trace_decay: float | None = None
    """λ of eligibility traces (0: none, the paper's): each TD error also updates the episode's earlier decisions,
    decision k back by (gamma·λ)^k (Watkins's Q(λ) or SARSA(λ), rrcc.agent.traces). None: 0 for an action of up to
    8 components, and 0.9 above with Q-learning and its cut (Watkins's Q(λ); SARSA(λ) and naive Q(λ) hurt the arms)."""
    trace_cut: bool = True
    """Q-learning with traces: clear them after an exploratory action (the chosen cell is not the best the search
    met), Watkins's Q(λ); false keeps them (naive Q(λ)). SARSA(λ) never clears them within an episode."""

    def __post_init__(self) -> None:
        for name in ("coding", "selection", "rule", "update", "chain_start"):
            options = schema.choices(AgentConfig, name)
            _check(getattr(self, name) in options, name, f"one of {list(options)}", getattr(self, name))
        for name in ("state_features", "action_features"):
            _check(
                getattr(self, name) is None or 1 <= getattr(self, name) <= MAX_FEATURES,
                name,
                f"an integer from 1 to {MAX_FEATURES:,} or none",
                getattr(self, name),
            )
        p_range = f"a probability in [{MIN_SENSITIVITY}, 1] or none"  # see MIN_SENSITIVITY
        p_ok = self.sensitivity is None or MIN_SENSITIVITY <= self.sensitivity <= 1.0
        _check(p_ok, "sensitivity", p_range, self.sensitivity)
        if self.update == "normalised":
            _check(
                0.0 < self.alpha <= MAX_ALPHA,
                "alpha",
                f"a number in (0, {MAX_ALPHA:g}] (one update moves Q "
                f"by alpha x td: beyond {MAX_ALPHA:g}, repeating it makes the error grow)",
                self.alpha,
            )
        else:
            _check(0.0 < self.alpha < math.inf, "alpha", "a finite positive number", self.alpha)
        _check(0.0 <= self.gamma <= 1.0, "gamma", "a number in [0, 1]", self.gamma)
        _check(0.0 <= self.temperature < math.inf, "temperature", "a finite number >= 0", self.temperature)
        _check(
            self.temperature_end is None or 0.0 <= self.temperature_end < math.inf,
            "temperature_end",
            "a finite number >= 0 or none",
            self.temperature_end,
        )
        span_ok = self.anneal_decisions is None or self.anneal_decisions >= 0
        _check(span_ok, "anneal_decisions", "an integer >= 0 or none (the run's budget)", self.anneal_decisions)
        if self.temperature_end is not None and self.anneal_decisions is not None and self.anneal_decisions <= 0:
            raise ValueError(
                f"agent setting 'temperature_end' ({self.temperature_end!r}) needs a positive "
                f"'anneal_decisions' to anneal over, found anneal_decisions = {self.anneal_decisions!r}"
            )
        sweeps_ok = self.sweeps is None or 0 <= self.sweeps <= MAX_SWEEPS
        _check(sweeps_ok, "sweeps", f"an integer from 0 to {MAX_SWEEPS:,} or none", self.sweeps)
        _check(0.0 <= self.width_floor < math.inf, "width_floor", "a finite number >= 0", self.width_floor)
        _check(
            2 <= self.width_samples <= MAX_WIDTH_SAMPLES,
            "width_samples",
            f"an integer from 2 to {MAX_WIDTH_SAMPLES:,}",
            self.width_samples,
        )
        _check(self.flat_limit >= 1, "flat_limit", "a positive integer", self.flat_limit)
        self._check_extensions()
        for name in ("grid_state_cells", "grid_action_cells"):
            cells = getattr(self, name)
            _check(
                cells is None or (len(cells) >= 1 and all(1 <= int(c) <= MAX_CELLS for c in cells)),
                name,
                f"integers from 1 to {MAX_CELLS:,}",
                cells,
            )

    def _check_extensions(self) -> None:
        """The settings rrcc adds to the paper's learning rule: replay, the initial Q, traces."""
        _check(self.replay >= 0, "replay", "an integer >= 0", self.replay)
        _check(self.replay_backward >= 0, "replay_backward", "an integer >= 0", self.replay_backward)
        _check(self.replay_capacity >= 1, "replay_capacity", "a positive integer", self.replay_capacity)
        _check(math.isfinite(self.initial_q), "initial_q", "a finite number", self.initial_q)
        lam = self.trace_decay
        _check(lam is None or 0.0 <= lam <= 1.0, "trace_decay", "a number in [0, 1] or none", lam)
        _check(
            lam is None or self.gamma * lam < 1.0,
            "trace_decay",
            f"a number with gamma x trace_decay below 1 (gamma = {self.gamma!r})",
            self.trace_decay,
        )

    def sensitivity_for(self, ndim: int) -> float:
        """p for a random coding over ``ndim`` components: the setting, or by default 2.4 / ndim, at most 0.6."""
        if self.sensitivity is not None:
            return self.sensitivity
        return max(MIN_SENSITIVITY, min(MAX_DEFAULT_SENSITIVITY, SENSITIVE_COMPONENTS / ndim))

    def features_for(self, side: Literal["state", "action"], ndim: int) -> int:
        """T of a random coding of ``side`` over ``ndim`` components: the setting, or by default 200 up to 8
        components and 200·(ndim / 8)^1.5 above (the paper's T at N = 8; arm32 learns with 1,600, docs/results.md)."""
        setting = self.state_features if side == "state" else self.action_features
        if setting is not None:
            return setting
        return round(BASE_FEATURES * max(1.0, ndim / BASE_COMPONENTS) ** 1.5)

    def sweeps_for(self, ndim: int) -> int:
        """K for an action of ``ndim`` components: the setting, or by default 40 up to 8 components and 2.5 more
        per component above (a greedy search of 40 sweeps stops short of Q's maximum over 32 joints)."""
        if self.sweeps is not None:
            return self.sweeps
        return BASE_SWEEPS + 5 * max(0, ndim - BASE_COMPONENTS) // 2

    def trace_decay_for(self, ndim: int) -> float:
        """λ for an action of ``ndim`` components: the setting, or by default 0 up to 8 components and 0.9 above
        with Watkins's Q(λ) (``rule = "q"``, ``trace_cut``; 0 otherwise)."""
        if self.trace_decay is not None:
            return self.trace_decay
        watkins = self.rule == "q" and self.trace_cut
        return MANY_COMPONENTS_TRACE_DECAY if ndim > BASE_COMPONENTS and watkins else 0.0

    def for_components(self, state_ndim: int, action_ndim: int) -> AgentConfig:
        """These settings for a state of ``state_ndim`` and an action of ``action_ndim`` components, with the
        features, sweeps and λ left unset written out as their rules give them, so that a run's settings.json names
        what it trains with and a resumed run keeps it whatever later defaults say (p, one setting for two codings
        of possibly different sizes, stays a rule: ``sensitivity_for``)."""
        return self.replace(
            state_features=self.features_for("state", state_ndim),
            action_features=self.features_for("action", action_ndim),
            sweeps=self.sweeps_for(action_ndim),
            trace_decay=self.trace_decay_for(action_ndim),
        )

    def for_budget(self, decisions: int) -> AgentConfig:
        """These settings for a run of ``decisions`` decisions: an anneal span left unset (none) spans the budget;
        one that is set, by a task file, a preset or a flag, stays as it is."""
        if self.anneal_decisions is not None:
            return self
        return self.replace(anneal_decisions=decisions)

    @property
    def anneal_span(self) -> int:
        """The decisions the anneal of T spans: ``anneal_decisions``, or 40,000 where it is unset (no budget known)."""
        return UNBUDGETED_ANNEAL_DECISIONS if self.anneal_decisions is None else self.anneal_decisions

    def temperature_at(self, decision: int) -> float:
        """The temperature T in force at the given decision index (0-based)."""
        if self.temperature_end is None:
            return self.temperature
        frac = min(decision / self.anneal_span, 1.0)
        return self.temperature + frac * (self.temperature_end - self.temperature)

    def replace(self, **changes: Any) -> AgentConfig:
        """A copy with the given settings changed (validated, unknown names rejected)."""
        return from_mapping({**dataclasses.asdict(self), **changes}, source="overrides")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON/TOML-friendly dict of every setting."""
        return schema.to_dict(self)


FIELD_NAMES = tuple(f.name for f in dataclasses.fields(AgentConfig))
RULED = ("state_features", "action_features", "sweeps", "trace_decay", "anneal_decisions")
"""The settings that, left unset, ``for_components`` (the task's joints) and ``for_budget`` (the run's decisions)
fill in for a run: settings.json records the values, and a resumed run keeps them."""

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {
        "state_features": 200,
        "action_features": 200,
        "sensitivity": 0.3,  # the paper's p for N = 8 (the rod's: 0.6)
        "alpha": 0.2,
        "gamma": 0.9,
        "temperature": 0.4,
        "temperature_end": None,  # T constant
        "anneal_decisions": 0,
        "width_floor": 0.0,  # eq. 7 as printed
        "sweeps": 40,
        "width_samples": 200,
    },
}
"""Named sets of agent settings a task file's ``[agent]`` table can start from (``preset = "paper"``: Kimura
2007's, as docs/paper.md reads them; with ``[motion] collision = "stop"`` the paper's whole experiment)."""


def field_docs() -> dict[str, str]:
    """Each agent setting's docstring, for ``--help`` and the README."""
    return schema.field_docs(AgentConfig)


def _check(ok: bool, name: str, expected: str, found: Any) -> None:
    schema.check(ok, "agent setting", name, expected, found)


def coerce(name: str, value: Any, *, source: str = "agent settings") -> Any:
    """Convert one raw value (from TOML, JSON or a CLI string) to the setting's type."""
    return schema.coerce(AgentConfig, name, value, source=source, what="agent setting")


def from_mapping(values: dict[str, Any], *, source: str = "agent settings") -> AgentConfig:
    """Build a validated AgentConfig from raw values; errors name ``source`` and the key."""
    return schema.from_mapping(AgentConfig, values, source=source, what="agent setting")


@dataclasses.dataclass(frozen=True)
class Motion:
    """How one decision's macro-motion is simulated (a task file's ``[motion]`` table)."""

    speed: tuple[float, ...]
    """Largest speed of each action joint (rad/s or m/s; one value for all, or one each): a joint moves at most speed x
    timestep per physics step."""
    mode: MotionMode = "dynamic"
    """'kinematic': qpos set along the line, mj_kinematics + mj_collision per step (the paper's model); 'dynamic':
    position servos tracking the line under MuJoCo's dynamics."""
    tolerance: float = 0.01
    """Dynamic mode: a motion has arrived when every joint is this close to its target (rad or m) ..."""
    settle_velocity: float = 0.05
    """... and no joint moves faster than this (rad/s or m/s)."""
    max_steps: int = 2000
    """Physics steps after which a motion ends as 'timeout'."""
    collision: CollisionRule = "backoff"
    """After a collision: 'backoff' puts the robot back ``backoff`` further along its path, 'stop' at the last contact-
    free step."""
    backoff: float = 0.1
    """How far the robot backs off after a collision, on the joint that moved most (rad or m)."""

    def __post_init__(self) -> None:
        speed = tuple(float(v) for v in self.speed)
        object.__setattr__(self, "speed", speed)
        for name in ("mode", "collision"):
            options = schema.choices(Motion, name)
            schema.check(
                getattr(self, name) in options, "motion setting", name, f"one of {list(options)}", getattr(self, name)
            )
        schema.check(
            len(speed) >= 1 and all(0 < v < math.inf for v in speed),
            "motion setting",
            "speed",
            "finite positive speeds (rad/s or m/s)",
            list(speed),
        )
        for name in ("tolerance", "settle_velocity"):
            schema.check(
                0 < getattr(self, name) < math.inf,
                "motion setting",
                name,
                "a finite positive number",
                getattr(self, name),
            )
        schema.check(
            isinstance(self.max_steps, int) and 1 <= self.max_steps <= MAX_STEPS,
            "motion setting",
            "max_steps",
            f"an integer from 1 to {MAX_STEPS:,}",
            self.max_steps,
        )
        schema.check(
            0 <= self.backoff < math.inf, "motion setting", "backoff", "a finite number >= 0 (rad or m)", self.backoff
        )

    def replace(self, **changes: Any) -> Motion:
        return dataclasses.replace(self, **changes)
