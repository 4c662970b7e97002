"""The update rule of one decision (Kimura 2007, eqs. 9-11): its settings as one record,
derived once per agent from the agent settings and the codings, and the compiled update.

``UpdateRule`` holds what the TD error and the step of eq. 11 depend on besides the
transition: the step size, Q-learning or SARSA, the normalised or literal step, whether
the codings have complements and their norm ‖F‖₁‖G‖₁. The agent's kernel, the replay
kernel and the traces read these from the record, not from the settings.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from rrcc.agent import qfunction
from rrcc.agent.coding import Coding
from rrcc.agent.td import q_learning_td, sarsa_td
from rrcc.config import AgentConfig


class UpdateRule(NamedTuple):
    """Eqs. 9-11 as an agent's settings and codings fix them (``update_rule``)."""

    alpha: float
    """The step size (agent setting ``alpha``)."""
    sarsa: bool
    """SARSA's TD error (agent setting ``rule`` = "sarsa"), else Q-learning's."""
    literal: bool
    """Eq. 11 as printed, alpha·td / norm (``update`` = "literal"), else alpha·td."""
    complement: bool
    """Whether the codings have complementary pairs (the random coding)."""
    norm: float
    """‖F‖₁‖G‖₁: the number of active (j, k) pairs of every (s, a)."""


def update_rule(config: AgentConfig, state: Coding, action: Coding) -> UpdateRule:
    """The update rule of an agent with these settings and codings."""
    return UpdateRule(
        alpha=config.alpha,
        sarsa=config.rule == "sarsa",
        literal=config.update == "literal",
        complement=state.complement,
        norm=float(state.norm * action.norm),
    )


@numba.njit(cache=True)
def td_update(
    w: np.ndarray, f: np.ndarray, g: np.ndarray, r_t: float, discount_t: float, q_t: float, rule: UpdateRule
) -> tuple[float, float]:
    """Eqs. 9-11 in place on ``w`` for the active state features ``f`` and action
    features ``g``: returns (Q(s, a) before the update, the TD error)."""
    q_tm1 = qfunction.value(w, f, g, rule.norm)
    error = sarsa_td(q_tm1, r_t, discount_t, q_t) if rule.sarsa else q_learning_td(q_tm1, r_t, discount_t, q_t)
    qfunction.update(w, f, g, qfunction.eta(rule.alpha, error, rule.norm, rule.literal), rule.complement)
    return q_tm1, error
