"""The agent's compiled calls: a whole decision in one call (``decide``), and the entries
through which ``rrcc.Agent`` hands its records to the kernels below.

A ``Kernel`` holds what these calls read besides a decision's own arguments, each part
built once per agent by the module that owns it (``build``): the state and action codings
on their boxes (``coding.state_table``, ``coding.action_table``), the selection's
settings (``selection.settings_for``), the update rule (``rule.update_rule``) and the
work buffers (``workspace.work_buffers``).

Python hands the records over as plain tuples (``Kernel.plain``; a Held or Transitions as
``tuple(...)``): numba finds the type of a plain tuple of arrays and numbers in C, that of
a NamedTuple in Python on every call, some ten times slower (several µs per decision).
The entries name them again (``named``; free in compiled code), and every kernel below
them takes the records. Each array handed over costs its unboxing, so ``learn`` and
``trace``, a few µs of work each, are handed only the action masks and the rule.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from rrcc.agent import coding, pcg64, qfunction, replay, selection, traces, workspace
from rrcc.agent.coding import ActionTable, Coding, StateTable
from rrcc.agent.rule import UpdateRule, td_update, update_rule
from rrcc.agent.selection import Settings
from rrcc.agent.workspace import Buffers
from rrcc.config import AgentConfig
from rrcc.spaces import GridBox


class Kernel(NamedTuple):
    """What the agent's compiled calls read besides a decision's own arguments."""

    state: StateTable
    """The state coding on the state box."""
    action: ActionTable
    """The action coding on the action box."""
    selection: Settings
    """How a selection searches."""
    rule: UpdateRule
    """Eqs. 9-11's settings."""
    buffers: Buffers
    """The work buffers of one decision."""

    def plain(self) -> tuple:
        """The records as plain tuples, what Python hands the entries (see the module docstring)."""
        return tuple(tuple(part) for part in self)


def build(config: AgentConfig, state: GridBox, action: GridBox, state_coding: Coding, action_coding: Coding) -> Kernel:
    """The Kernel of an agent with these settings, boxes and codings."""
    rule = update_rule(config, state_coding, action_coding)
    action_table = coding.action_table(action_coding, action)
    return Kernel(
        state=coding.state_table(state_coding, state),
        action=action_table,
        selection=selection.settings_for(config, rule.norm, action.ndim),
        rule=rule,
        buffers=workspace.work_buffers(action_table, config.width_samples),
    )


@numba.njit(cache=True)
def named(kernel: tuple) -> Kernel:
    """The Kernel whose ``plain()`` is ``kernel``."""
    state, action, settings, rule, buffers = kernel
    return Kernel(StateTable(*state), ActionTable(*action), Settings(*settings), UpdateRule(*rule), Buffers(*buffers))


@numba.njit(cache=True)
def decide(
    x: np.ndarray,
    temperature: float,
    out: tuple,
    previous: np.ndarray,
    learn: tuple,
    w: np.ndarray,
    stream: int,
    uniforms: np.ndarray,
    kernel: tuple,
) -> tuple[int, float, float, float, float]:
    """One decision in state ``x``: the uniforms drawn (``pcg64.fill``) unless ``stream``
    is 0 (drawn already), then into ``out`` = (f, cell, best_cell, action) the state's
    active features, the selection (``selection.choose``; ``previous`` the last decision's
    cell, empty if none), the best cell met and the chosen cell's centre (as
    GridBox.centre_of computes it). Then, if ``learn`` = (True, f, cell, r_t, discount_t)
    of the previous decision, eqs. 9-11 for it with q_t the best Q met (Q-learning) or
    the chosen Q (SARSA), on the weights ``w`` before this update. Returns (number of features, Q chosen, best Q met,
    Q(s, a) before the update, TD error; NaN for both when not learning)."""
    k = named(kernel)
    state, table, settings, rule = k.state, k.action, k.selection, k.rule
    f, cell, best_cell, action = out
    if stream != 0:
        pcg64.fill(stream, uniforms)
    work = workspace.work_views(k.buffers, table, settings.n_random)
    count = _features_into(x, state, f)
    qfunction.action_weights_into(w, f[:count], work.v)
    q, best_q = selection.choose(work.v, table, settings, uniforms, temperature, previous, cell, work.best, work)
    best_cell[:] = work.best
    coding.centre_into(cell, table.low, table.high, table.cells, action)
    learning, learn_f, learn_cell, r_t, discount_t = learn
    q_tm1, error = np.nan, np.nan
    if learning:
        g = work.g[: coding.active_into(table.masks, learn_cell, work.words, work.g)]
        q_tm1, error = td_update(w, learn_f, g, r_t, discount_t, q if rule.sarsa else best_q, rule)
    return count, q, best_q, q_tm1, error


@numba.njit(cache=True)
def _features_into(x: np.ndarray, state: StateTable, f: np.ndarray) -> int:
    """The active features of the point ``x`` written into ``f``; returns their count."""
    cell = coding.cell_of(x, state.low, state.high, state.cells)
    return coding.active_into(state.masks, cell, np.empty(state.masks.shape[2], dtype=np.uint64), f)


@numba.njit(cache=True)
def select(
    v: np.ndarray,
    uniforms: np.ndarray,
    temperature: float,
    previous: np.ndarray,
    cell: np.ndarray,
    best_cell: np.ndarray,
    kernel: tuple,
) -> tuple[float, float]:
    """``selection.choose`` for the action weights ``v``, in the kernel's work arrays."""
    k = named(kernel)
    work = workspace.work_views(k.buffers, k.action, k.selection.n_random)
    return selection.choose(v, k.action, k.selection, uniforms, temperature, previous, cell, best_cell, work)


@numba.njit(cache=True)
def learn(
    w: np.ndarray,
    f: np.ndarray,
    cell: np.ndarray,
    r_t: float,
    discount_t: float,
    q_t: float,
    masks: np.ndarray,
    rule: tuple,
) -> tuple[float, float]:
    """``rule.td_update`` for the active state features ``f`` and the action ``cell``
    (``masks``: the action coding's; ``rule``: the kernel's UpdateRule, plain)."""
    return td_update(w, f, coding.active_at_cell(masks, cell), r_t, discount_t, q_t, UpdateRule(*rule))


@numba.njit(cache=True)
def trace(w: np.ndarray, error: float, held: tuple, size: int, masks: np.ndarray, rule: tuple) -> None:
    """``traces.apply`` of the TD ``error`` to the first ``size`` rows of ``held`` (a Held)
    (``masks``: the action coding's; ``rule``: the kernel's UpdateRule, plain)."""
    traces.apply(w, error, traces.Held(*held), size, masks, UpdateRule(*rule))


@numba.njit(cache=True)
def replay_rows(w: np.ndarray, picks: np.ndarray, rows: tuple, kernel: tuple) -> None:
    """``replay.replay`` of the transitions ``picks`` of ``rows`` (a Transitions)."""
    k = named(kernel)
    replay.replay(w, picks, replay.Transitions(*rows), k.state, k.action, k.rule)
