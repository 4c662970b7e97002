"""Eligibility traces over the sparse features: Watkins's Q(λ) and SARSA(λ).

With accumulating traces the linear update is w += α δ_t e_t with
e_t = Σ_k (γλ)^(t-k) φ(s_k, a_k), the sum over the episode's decisions so far
(Sutton & Barto 2018, sec. 12.7 and 12.10). The update is linear in φ, so it is the
same as the one-decision update of eq. 11 (rrcc.agent.qfunction.update) made once per
past decision k with the step scaled by (γλ)^(t-k). A ``Trace`` keeps the past
decisions as they were learnt from (active state features, action cell) with their
coefficients; the agent's own kernel makes the update of the newest decision
(coefficient 1), ``apply`` the others, on the same δ.

A coefficient below ``CUTOFF`` is dropped: (γλ)^k falls under it after
ln(CUTOFF) / ln(γλ) decisions, so a trace holds at most that many rounded down (32
at γλ = 0.81, 21 at 0.72).
Watkins's Q(λ) clears the trace after an exploratory action, one whose cell is not
the best the search met (``cut``); SARSA(λ) never does. An episode's end clears it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from rrcc.agent import coding, qfunction
from rrcc.agent.rule import UpdateRule

CUTOFF = 1e-3
"""The smallest coefficient (γλ)^k a trace keeps."""


def length(decay: float) -> int:
    """Rows a trace with factor ``decay`` = γλ allocates: the most decisions it holds,
    floor(ln(CUTOFF) / ln(γλ)), and one more, so that a coefficient that rounding keeps
    at the cutoff's edge still has a row."""
    if decay <= CUTOFF:
        return 1
    if decay >= 1.0:
        raise ValueError(f"trace: expected gamma x trace_decay below 1, found {decay!r}")
    return int(math.floor(math.log(CUTOFF) / math.log(decay))) + 1


class Held(NamedTuple):
    """A trace's rows, as ``apply`` reads them (``Trace.rows``): decision i of the first
    ``size`` is (features[i, :counts[i]], cells[i]) with coefficient coefficients[i]."""

    features: np.ndarray
    """(rows, T_s) int64: the active state features, padded."""
    counts: np.ndarray
    """(rows,) int64: how many of each row's features are real."""
    cells: np.ndarray
    """(rows, N_action) int64: the action cells."""
    coefficients: np.ndarray
    """(rows,) float64: (γλ)^k of the decision k back."""


class Trace:
    """The decisions of the current episode that still carry eligibility, oldest first."""

    def __init__(self, decay: float, n_state_features: int, action_dim: int) -> None:
        self.decay = float(decay)
        n = length(self.decay)
        self.features = np.zeros((n, n_state_features), dtype=np.int64)
        self.counts = np.zeros(n, dtype=np.int64)
        self.cells = np.zeros((n, action_dim), dtype=np.int64)
        self.coefficients = np.zeros(n)
        self.size = 0

    def clear(self) -> None:
        self.size = 0

    def rows(self) -> Held:
        """Every row (the first ``size`` hold decisions)."""
        return Held(self.features, self.counts, self.cells, self.coefficients)

    def push(self, features: np.ndarray, cell: np.ndarray) -> None:
        """Decay every held coefficient by γλ and add the decision just learnt from,
        at γλ (its own update, at 1, is done): the trace the next update reads."""
        n = self.size
        c = self.coefficients
        c[:n] *= self.decay
        keep = int(np.count_nonzero(c[:n] >= CUTOFF))  # decayed in order: the oldest drop first
        drop = n - keep
        if drop:
            for a in (self.features, self.counts, self.cells, c):
                a[:keep] = a[drop:n]
        self.features[keep, : features.size] = features
        self.counts[keep] = features.size
        self.cells[keep] = cell
        c[keep] = self.decay
        self.size = keep + 1

    def to_arrays(self, prefix: str = "trace_") -> dict[str, np.ndarray]:
        n = self.size
        return {
            prefix + "features": self.features[:n],
            prefix + "counts": self.counts[:n],
            prefix + "cells": self.cells[:n],
            prefix + "coefficients": self.coefficients[:n],
        }

    def load_arrays(self, arrays: dict[str, np.ndarray], prefix: str = "trace_") -> None:
        n = arrays[prefix + "counts"].size
        if n > self.counts.size or arrays[prefix + "features"].shape[1:] != self.features.shape[1:]:
            raise ValueError(
                f"trace: expected at most {self.counts.size} saved decisions of {self.features.shape[1]} features, "
                f"found {arrays[prefix + 'features'].shape}"
            )
        for name in ("features", "counts", "cells", "coefficients"):
            getattr(self, name)[:n] = arrays[prefix + name]
        self.size = n


@numba.njit(cache=True)
def apply(w: np.ndarray, error: float, held: Held, size: int, masks: np.ndarray, rule: UpdateRule) -> None:
    """w += α δ c_k φ_k for the first ``size`` decisions k of ``held`` (eq. 11 with its
    step scaled by c_k), δ = ``error``; ``masks`` are the action coding's."""
    # Arrays taken out of the records once: a field read in the loop counts a reference.
    features, counts, cells, coefficients = held.features, held.counts, held.cells, held.coefficients
    g = np.empty(64 * masks.shape[2], dtype=np.int64)
    words = np.empty(masks.shape[2], dtype=np.uint64)
    for i in range(size):
        ng = coding.active_into(masks, cells[i], words, g)
        step = qfunction.eta(rule.alpha, error * coefficients[i], rule.norm, rule.literal)
        qfunction.update(w, features[i, : counts[i]], g[:ng], step, rule.complement)
