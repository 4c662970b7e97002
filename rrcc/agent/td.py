"""Temporal-difference errors of one transition, as pure functions (rlax style).

Arguments are named by time: ``q_tm1`` is Q(s_{t-1}, a_{t-1}) before the update,
``r_t`` the reward of the transition, ``discount_t`` = gamma times the
transition's dm_env discount (0 at a goal, 1 at a truncation, so a truncated
episode still bootstraps), ``q_t`` / ``max_q_t`` the value of the next state.
Compiled with numba so that the agent's per-decision kernel calls them too.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True)
def q_learning_td(q_tm1: float, r_t: float, discount_t: float, max_q_t: float) -> float:
    """Q-learning TD error r_t + discount_t · max_a Q(s_t, a) - q_tm1 (Watkins 1989;
    Kimura 2007, eq. 9; eq. 10 adds alpha times it to Q). rrcc passes as ``max_q_t`` the best Q met while selecting
    in s_t (Gibbs sweeps and random actions), Kimura's approximation of the max."""
    return r_t + discount_t * max_q_t - q_tm1


@numba.njit(cache=True)
def sarsa_td(q_tm1: float, r_t: float, discount_t: float, q_t: float) -> float:
    """SARSA TD error r_t + discount_t · Q(s_t, a_t) - q_tm1 with a_t the action
    actually selected in s_t (Rummery & Niranjan 1994; Kimura 2007, sec. 4.3:
    eq. 9 with the max replaced by the selected action's value, then eq. 10)."""
    return r_t + discount_t * q_t - q_tm1
