"""The agent's settings: one documented dataclass, read from a task file's
``[agent]`` table, overridable from Python (``rrcc.Agent(env, alpha=0.1)``) and
from the command line (``rrcc train arm8 --alpha 0.1``).

Every field is a setting of the paper (READING.md names them) or one that
measurement showed to matter; none is a constant buried in code.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal, get_args

Coding = Literal["random", "grid"]
Selection = Literal["gibbs", "flat"]
Rule = Literal["q", "sarsa"]
Update = Literal["normalised", "literal"]
ChainStart = Literal["best_random", "previous", "random"]


@dataclasses.dataclass(frozen=True)
class AgentConfig:
    """Settings of the coarse-coding Q agent (Kimura 2007, eqs. 4-11)."""

    coding: Coding = "random"
    """Feature coding of state and action: random rectangles or a regular grid."""
    state_features: int = 200
    """T_s: random rectangular features over the state (2·T_s with complements)."""
    action_features: int = 200
    """T_a: random rectangular features over the action (2·T_a with complements)."""
    sensitivity: float = 0.3
    """p: probability that a feature is sensitive to each input component."""
    grid_state_cells: tuple[int, ...] = (6,)
    """Grid coding: cells per state dimension (one value for all, or one each)."""
    grid_action_cells: tuple[int, ...] = (6,)
    """Grid coding: cells per action dimension (one value for all, or one each)."""
    alpha: float = 0.2
    """Step size: one update moves Q(s, a) by alpha·td (see ``update``)."""
    gamma: float = 0.9
    """Discount per decision."""
    temperature: float = 0.4
    """T of eq. 7 at the start of the run (0 means greedy)."""
    temperature_end: float | None = None
    """If set, T is annealed linearly to this value over ``anneal_decisions``."""
    anneal_decisions: int = 0
    """Decisions over which T goes linearly from ``temperature`` to ``temperature_end``; 0 means over the whole training run (``rrcc train`` fills in its ``--decisions``)."""
    selection: Selection = "gibbs"
    """Gibbs sampling (eq. 8) or flat enumeration of all D^N action cells (eq. 7)."""
    sweeps: int = 40
    """K: Gibbs sweeps per decision."""
    width_samples: int = 200
    """M: random actions whose Q mean and standard deviation set offset and width."""
    width_floor: float = 0.0
    """Least width of eq. 7, in Q units (0: none, the paper's). The width is the spread of Q over the M random actions, so selection ignores the scale of Q; with a floor, Q differences far below it no longer decide the action, and an agent whose Q has shrunk towards 0 explores again instead of repeating one action."""
    chain_start: ChainStart = "best_random"
    """Where the Gibbs chain starts: the best of the M random actions, the previous action, or a random one."""
    rule: Rule = "q"
    """Learning rule: Q-learning (max by the Gibbs search in s') or SARSA."""
    update: Update = "normalised"
    """'normalised': one update moves Q(s,a) by alpha·td; 'literal': eq. 11 as printed (alpha·td/(T_s·T_a))."""
    flat_limit: int = 2_000_000
    """Flat selection refuses action spaces with more than this many cells."""

    def __post_init__(self) -> None:
        for name, choices in _LITERALS.items():
            value = getattr(self, name)
            if value not in choices:
                raise ValueError(f"agent setting {name!r}: expected one of {list(choices)}, found {value!r}")
        _check(self.state_features >= 1, "state_features", "a positive integer", self.state_features)
        _check(self.action_features >= 1, "action_features", "a positive integer", self.action_features)
        _check(0.0 < self.sensitivity <= 1.0, "sensitivity", "a probability in (0, 1]", self.sensitivity)
        _check(self.alpha > 0.0, "alpha", "a positive number", self.alpha)
        _check(0.0 <= self.gamma <= 1.0, "gamma", "a number in [0, 1]", self.gamma)
        _check(self.temperature >= 0.0, "temperature", "a number >= 0", self.temperature)
        _check(self.temperature_end is None or self.temperature_end >= 0.0,
               "temperature_end", "a number >= 0 or none", self.temperature_end)
        _check(self.anneal_decisions >= 0, "anneal_decisions", "an integer >= 0", self.anneal_decisions)
        _check(self.sweeps >= 0, "sweeps", "an integer >= 0", self.sweeps)
        _check(self.width_floor >= 0.0, "width_floor", "a number >= 0", self.width_floor)
        _check(self.width_samples >= 2, "width_samples", "an integer >= 2", self.width_samples)
        _check(self.flat_limit >= 1, "flat_limit", "a positive integer", self.flat_limit)
        for name in ("grid_state_cells", "grid_action_cells"):
            cells = getattr(self, name)
            _check(len(cells) >= 1 and all(int(c) >= 1 for c in cells), name,
                   "positive integers", cells)

    def temperature_at(self, decision: int) -> float:
        """The temperature T in force at the given decision index (0-based)."""
        if self.temperature_end is None or self.anneal_decisions <= 0:
            return self.temperature
        frac = min(decision / self.anneal_decisions, 1.0)
        return self.temperature + frac * (self.temperature_end - self.temperature)

    def replace(self, **changes: Any) -> "AgentConfig":
        """A copy with the given settings changed (validated, unknown names rejected)."""
        return from_mapping({**dataclasses.asdict(self), **changes}, source="overrides")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON/TOML-friendly dict of every setting."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()}


_LITERALS = {
    "coding": get_args(Coding),
    "selection": get_args(Selection),
    "rule": get_args(Rule),
    "update": get_args(Update),
    "chain_start": get_args(ChainStart),
}
_INT_FIELDS = {"state_features", "action_features", "anneal_decisions", "sweeps", "width_samples", "flat_limit"}
_FLOAT_FIELDS = {"sensitivity", "alpha", "gamma", "temperature", "temperature_end", "width_floor"}
_TUPLE_FIELDS = {"grid_state_cells", "grid_action_cells"}
FIELD_NAMES = tuple(f.name for f in dataclasses.fields(AgentConfig))


def field_docs() -> dict[str, str]:
    """Each setting's docstring (the string under its field above), for ``--help``."""
    import ast
    import inspect

    body = ast.parse(inspect.getsource(AgentConfig)).body[0].body
    docs = {}
    for node, after in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str)):
            docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def _check(ok: bool, name: str, expected: str, found: Any) -> None:
    if not ok:
        raise ValueError(f"agent setting {name!r}: expected {expected}, found {found!r}")


def coerce(name: str, value: Any, *, source: str = "agent settings") -> Any:
    """Convert one raw value (from TOML, JSON or a CLI string) to the field's type."""
    if name not in FIELD_NAMES:
        raise ValueError(f"{source}: unknown agent setting {name!r}; known: {', '.join(FIELD_NAMES)}")
    try:
        if name in _TUPLE_FIELDS:
            if isinstance(value, str):
                value = [v for v in value.replace("x", ",").split(",") if v.strip()]
            if isinstance(value, (int, float)):
                value = [value]
            out = tuple(int(v) for v in value)
            if any(float(v) != int(v) for v in value):
                raise ValueError
            return out
        if name in _INT_FIELDS:
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise ValueError
            return int(value)
        if name in _FLOAT_FIELDS:
            if value is None or (isinstance(value, str) and value.lower() in ("none", "null", "")):
                if name == "temperature_end":
                    return None
                raise ValueError
            if isinstance(value, bool):
                raise ValueError
            return float(value)
        return str(value)
    except (TypeError, ValueError):
        kind = ("integers" if name in _TUPLE_FIELDS else
                "an integer" if name in _INT_FIELDS else "a number")
        raise ValueError(f"{source}: agent setting {name!r}: expected {kind}, found {value!r}") from None


def from_mapping(values: dict[str, Any], *, source: str = "agent settings") -> AgentConfig:
    """Build a validated AgentConfig from raw values; errors name ``source`` and the key."""
    kwargs = {name: coerce(name, value, source=source) for name, value in values.items()}
    try:
        return AgentConfig(**kwargs)
    except ValueError as err:
        raise ValueError(f"{source}: {err}") from None
