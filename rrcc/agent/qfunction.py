"""The linear Q-function of Kimura 2007, eq. 6, and its update, eq. 11.

Eq. 6 is Q(s, a) = F(s)ᵀ W G(a) / (T_s T_a) with F = [f, 1 - f], G = [g, 1 - g]
(f, g the 0/1 vectors of the T_s state and T_a action base features) and W of
shape 2T_s × 2T_a. Writing W in four T_s × T_a blocks and expanding,

    Fᵀ W G = fᵀ A g + fᵀ b + cᵀ g + e,    A = W11 - W12 - W21 + W22,
    b = (W12 - W22) 1,   c = (W21 - W22)ᵀ 1,   e = 1ᵀ W22 1,

that is Fᵀ W G = [f, 1]ᵀ M [g, 1] with M = [[A, b], [cᵀ, e]]. The update of
eq. 11, W += η F Gᵀ, becomes (substituting the four block updates) the
rank-one step M += η x yᵀ, x = [2f - 1, T_s - |f|], y = [2g - 1, T_a - |g|].

x has no zero entry, so that step would touch all (T_s + 1)(T_a + 1) weights.
Split x = x̂ - 1̂ with x̂ = [2f, T_s - |f|] (sparse) and 1̂ = [1, …, 1, 0], and y
alike. We store Ŵ, shape (T_s + 2) × (T_a + 2), one more "ones" row and column,
with M = B Ŵ B'ᵀ, B = [I, -1̂], B' = [I, -1̂']. Then

    eq. 11:  Ŵ += η [x̂, 1] [ŷ, 1]ᵀ          (|f| + 2)(|g| + 2) weights,
    eq. 6:   Fᵀ W G = f̃ᵀ Ŵ g̃,   f̃ = Bᵀ[f, 1] = [f, 1, -|f|],  g̃ alike,

both sums over a few weights, exactly equal to the dense forms up to rounding.
Rows 0..T_s-1 are the base features, row T_s the always-active "bias", row
T_s + 1 the "ones"; the same for columns.

The grid coding has no complements and one active feature a side: Ŵ[:T_s, :T_a]
= W, the bias and ones rows and columns stay zero, the normaliser is 1 and an
update adds η to the one active weight.

Features arrive as active indices (rrcc.agent.coding); ``norm`` is ‖F‖₁‖G‖₁, the
number of active (j, k) pairs, T_s T_a with complements and 1 for the grid.
"""

from __future__ import annotations

import numba
import numpy as np

from rrcc.config import Update

MAX_WEIGHTS = 1 << 27
"""Refuse weight matrices above this many entries (1 GiB of float64): a memory
guard against e.g. a 6^8 grid coding, not a learning setting."""


def zeros(t_s: int, t_a: int) -> np.ndarray:
    """All-zero weights Ŵ of shape (T_s + 2, T_a + 2), float64 (Q = 0 everywhere)."""
    check_size(t_s, t_a)
    return np.zeros((t_s + 2, t_a + 2))


def constant(t_s: int, t_a: int, q: float, norm: float) -> np.ndarray:
    """Weights Ŵ with Q = ``q`` at every (s, a): only the bias-bias weight is set, which
    every Q reads once (f̃ and g̃ hold a 1 there), with either coding."""
    w = zeros(t_s, t_a)
    w[t_s, t_a] = q * norm
    return w


def check_size(t_s: int, t_a: int) -> None:
    """Raise ValueError if a (T_s + 2) × (T_a + 2) weight matrix is too large to hold."""
    entries = (t_s + 2) * (t_a + 2)
    if entries > MAX_WEIGHTS:
        raise ValueError(
            f"Q weights: {t_s} state features x {t_a} action features need {entries:,} "
            f"weights, expected at most {MAX_WEIGHTS:,}; use fewer (grid) cells"
        )


def from_dense(w: np.ndarray, complement: bool) -> np.ndarray:
    """Ŵ for the dense eq. 6 weights ``w`` (2T_s × 2T_a with complements, else T_s × T_a)."""
    if not complement:
        out = np.zeros((w.shape[0] + 2, w.shape[1] + 2))
        out[:-2, :-2] = w
        return out
    t_s, t_a = w.shape[0] // 2, w.shape[1] // 2
    w11, w12 = w[:t_s, :t_a], w[:t_s, t_a:]
    w21, w22 = w[t_s:, :t_a], w[t_s:, t_a:]
    out = np.zeros((t_s + 2, t_a + 2))  # the ones row and column zero: M = B Ŵ B'ᵀ = Ŵ[:-1, :-1]
    out[:t_s, :t_a] = w11 - w12 - w21 + w22
    out[:t_s, t_a] = (w12 - w22).sum(axis=1)
    out[t_s, :t_a] = (w21 - w22).sum(axis=0)
    out[t_s, t_a] = w22.sum()
    return out


def step_size(alpha: float, td: float, norm: float, update: Update) -> float:
    """η of eq. 11: alpha·td ("normalised": Q(s, a) moves by alpha·td) or
    alpha·td / norm ("literal" eq. 11: Q(s, a) moves by alpha·td / norm)."""
    return eta(alpha, td, norm, update == "literal")


@numba.njit(cache=True)
def eta(alpha: float, td: float, norm: float, literal: bool) -> float:
    """``step_size`` with the update rule as a flag, for compiled callers."""
    return alpha * td / norm if literal else alpha * td


@numba.njit(cache=True)
def _row_value(row: np.ndarray, g: np.ndarray) -> float:
    """One row of Ŵ read with g̃ = [g, 1, -|g|]."""
    t_a = row.size - 2
    total = row[t_a] - g.size * row[t_a + 1]
    for k in g:
        total += row[k]
    return total


@numba.njit(cache=True)
def value(w: np.ndarray, f: np.ndarray, g: np.ndarray, norm: float) -> float:
    """Q(s, a) of eq. 6 for active state features ``f`` and action features ``g``."""
    t_s = w.shape[0] - 2
    total = _row_value(w[t_s], g) - f.size * _row_value(w[t_s + 1], g)
    for j in f:
        total += _row_value(w[j], g)
    return total / norm


@numba.njit(cache=True)
def action_weights(w: np.ndarray, f: np.ndarray) -> np.ndarray:
    """u, of size T_a + 1, such that norm·Q(s, a) = u[T_a] + Σ_{k active in a} u[k]
    for the state with active features ``f`` (the action side of f̃ᵀ Ŵ g̃)."""
    u = np.empty(w.shape[1] - 1)
    action_weights_into(w, f, u)
    return u


@numba.njit(cache=True)
def action_weights_into(w: np.ndarray, f: np.ndarray, u: np.ndarray) -> None:
    """``action_weights`` written into ``u`` (size T_a + 1)."""
    t_s, t_a = w.shape[0] - 2, w.shape[1] - 2
    bias, ones = w[t_s], w[t_s + 1]
    for k in range(t_a + 1):
        u[k] = bias[k] - f.size * ones[k]
    ones_column = bias[t_a + 1] - f.size * ones[t_a + 1]
    for j in f:
        row = w[j]
        for k in range(t_a + 1):
            u[k] += row[k]
        ones_column += row[t_a + 1]
    # g̃'s -|g| on the ones column becomes -(its weight) on each active feature.
    for k in range(t_a):
        u[k] -= ones_column


@numba.njit(cache=True)
def update(w: np.ndarray, f: np.ndarray, g: np.ndarray, eta: float, complement: bool) -> None:
    """Eq. 11 in place: Ŵ += η [x̂, 1][ŷ, 1]ᵀ (see the module docstring), or
    with no complements Ŵ[j, k] += η on the active pairs."""
    t_s, t_a = w.shape[0] - 2, w.shape[1] - 2
    if not complement:
        for j in f:
            row = w[j]
            for k in g:
                row[k] += eta
        return
    # Rows: η·[x̂, 1] = η·[2f, T_s - |f|, 1]; columns: [ŷ, 1] = [2g, T_a - |g|, 1].
    for a in range(f.size + 2):
        if a < f.size:
            row, x = w[f[a]], 2.0 * eta
        elif a == f.size:
            row, x = w[t_s], eta * (t_s - f.size)
        else:
            row, x = w[t_s + 1], eta
        for k in g:
            row[k] += x * 2.0
        row[t_a] += x * (t_a - g.size)
        row[t_a + 1] += x
