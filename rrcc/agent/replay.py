"""Experience replay: past decisions learnt from again, k times per real decision, and
an episode that ended in the goal replayed from its last decision back to its first.

In the kinematic motion mode a decision is deterministic, so a stored transition
(s, a, r, discount, s') is exactly what the environment would give again; replaying
it is a Dyna-style planning step with a perfect model of the decisions already
seen. An update costs a few µs (eqs. 9-11 on the sparse features), the real
decision several hundred (MuJoCo's motion, then a Gibbs search in s'), so many
replayed updates per real decision are cheap.

The max over a' in s' (Q-learning) is not searched again: a Gibbs search costs
~80 µs, some 20 updates. The transition keeps the best cell the search in s' met
when it happened (SARSA: the cell chosen in s'), and a replay reads its Q with the
current weights. That is the same approximation of the max the online update
makes (the best Q met), with the search's result reused: a lower bound on the max
of the current Q, close to it while the weights change little between the decision
and its replays.

Backward replay (Lin 1992's "lessons" replayed in reverse) carries the goal's reward
down the whole path at once: each update reads s' after the update of the decision
that followed it.

States are stored, not their features (N floats, not up to T_s indices): the
features are recomputed (~2 µs) so that a buffer of 10^5 arm16 transitions fits in
~30 MB.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from rrcc.agent import coding, qfunction
from rrcc.agent.coding import ActionTable, StateTable
from rrcc.agent.rule import UpdateRule, td_update


class Transitions(NamedTuple):
    """A buffer's rows, as the replay kernel reads them (``Buffer.rows``)."""

    states: np.ndarray
    """(capacity, N_state) s."""
    cells: np.ndarray
    """(capacity, N_action) int64, the action's cell."""
    rewards: np.ndarray
    """(capacity,) r."""
    discounts: np.ndarray
    """(capacity,) gamma times the step's discount."""
    next_states: np.ndarray
    """(capacity, N_state) s'."""
    next_cells: np.ndarray
    """(capacity, N_action) int64: the best cell met in s' (Q-learning) or the one chosen (SARSA)."""


class Buffer:
    """A ring buffer of the last ``capacity`` transitions (s, cell, r, discount, s', cell')."""

    def __init__(self, capacity: int, state_dim: int, action_dim: int) -> None:
        self.states = np.zeros((capacity, state_dim))
        self.next_states = np.zeros((capacity, state_dim))
        self.cells = np.zeros((capacity, action_dim), dtype=np.int64)
        self.next_cells = np.zeros((capacity, action_dim), dtype=np.int64)
        self.rewards = np.zeros(capacity)
        self.discounts = np.zeros(capacity)
        self.size = 0  # transitions held
        self.added = 0  # transitions ever added; the next goes to row added % capacity

    @property
    def capacity(self) -> int:
        return self.rewards.size

    def rows(self) -> Transitions:
        """Every row (those held: the first ``size``, in ring order)."""
        return Transitions(self.states, self.cells, self.rewards, self.discounts, self.next_states, self.next_cells)

    def add(
        self,
        state: np.ndarray,
        cell: np.ndarray,
        r_t: float,
        discount_t: float,
        next_state: np.ndarray,
        next_cell: np.ndarray | None,
    ) -> None:
        """Store one transition, over the oldest when full. ``next_cell`` (the best cell
        met in s' for Q-learning, the chosen one for SARSA) is unused when
        ``discount_t`` is 0 and may then be None."""
        i = self.added % self.capacity
        self.states[i], self.cells[i], self.next_states[i] = state, cell, next_state
        self.next_cells[i] = 0 if next_cell is None else next_cell
        self.rewards[i], self.discounts[i] = r_t, discount_t
        self.added += 1
        self.size = min(self.size + 1, self.capacity)

    def episode_rows(self, start: int) -> np.ndarray:
        """Rows of the transitions added since ``added`` was ``start``, newest first
        (those still held)."""
        first = max(start, self.added - self.size)
        return np.arange(self.added - 1, first - 1, -1, dtype=np.int64) % self.capacity

    def to_arrays(self, prefix: str = "replay_") -> dict[str, np.ndarray]:
        """The held rows and the counters, for an .npz file."""
        n = self.size
        return {
            prefix + "states": self.states[:n],
            prefix + "next_states": self.next_states[:n],
            prefix + "cells": self.cells[:n],
            prefix + "next_cells": self.next_cells[:n],
            prefix + "rewards": self.rewards[:n],
            prefix + "discounts": self.discounts[:n],
            prefix + "added": np.array(self.added, dtype=np.int64),
        }

    def load_arrays(self, arrays: dict[str, np.ndarray], prefix: str = "replay_") -> None:
        """Restore what ``to_arrays`` wrote (into a buffer of the same capacity and sizes)."""
        n = arrays[prefix + "rewards"].size
        if n > self.capacity:
            raise ValueError(
                f"replay buffer: expected at most {self.capacity} saved transitions (replay_capacity), found {n}"
            )
        for name in ("states", "next_states", "cells", "next_cells", "rewards", "discounts"):
            getattr(self, name)[:n] = arrays[prefix + name]
        self.size, self.added = n, int(arrays[prefix + "added"])


@numba.njit(cache=True)
def replay(
    w: np.ndarray, picks: np.ndarray, rows: Transitions, state: StateTable, action: ActionTable, rule: UpdateRule
) -> None:
    """The TD update of each transition ``rows[picks[i]]`` in turn, on the weights as the
    previous one left them; q_t is Q(s', cell') with those weights (0 if the discount is 0)."""
    # Arrays taken out of the records once: a field read in the loop counts a reference.
    states, cells, rewards, discounts = rows.states, rows.cells, rows.rewards, rows.discounts
    next_states, next_cells = rows.next_states, rows.next_cells
    masks, low, high, state_cells, action_masks = state.masks, state.low, state.high, state.cells, action.masks
    f = np.empty(64 * masks.shape[2], dtype=np.int64)
    g = np.empty(64 * action_masks.shape[2], dtype=np.int64)
    swords = np.empty(masks.shape[2], dtype=np.uint64)
    awords = np.empty(action_masks.shape[2], dtype=np.uint64)
    for i in picks:
        q_t = 0.0
        if discounts[i] != 0.0:
            nf = coding.active_into(masks, coding.cell_of(next_states[i], low, high, state_cells), swords, f)
            ng = coding.active_into(action_masks, next_cells[i], awords, g)
            q_t = qfunction.value(w, f[:nf], g[:ng], rule.norm)
        nf = coding.active_into(masks, coding.cell_of(states[i], low, high, state_cells), swords, f)
        ng = coding.active_into(action_masks, cells[i], awords, g)
        td_update(w, f[:nf], g[:ng], rewards[i], discounts[i], q_t, rule)
