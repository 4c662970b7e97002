"""The linear Q-function of Kimura 2007, eq. 6, and its update, eq. 11.

Eq. 6 is Q(s, a) = F(s)ᵀ W G(a) / (T_s T_a) with F = [f, 1 - f], G = [g, 1 - g]
(f, g the 0/1 vectors of the T_s state and T_a action base features) and W of
shape 2T_s × 2T_a. Writing W in four T_s × T_a blocks and expanding,

    F ᵀW G = fᵀ A g + fᵀ b + cᵀ g + e,    A = W11 - W12 - W21 + W22,
    b = (W12 - W22) 1,   c = (W21 - W22)ᵀ 1,   e = 1ᵀ W22 1.

We store only M = [[A, b], [cᵀ, e]], shape (T_s + 1) × (T_a + 1): with a last
"bias" row and column that are always active, F ᵀW G is the sum of M over the
active rows × active columns, a sum of a few weights. The update of eq. 11,
W += η F Gᵀ, keeps that form: substituting the four block updates gives
ΔA = η (2f - 1)(2g - 1)ᵀ, Δb = η (2f - 1)(T_a - |g|), Δc = η (T_s - |f|)(2g - 1),
Δe = η (T_s - |f|)(T_a - |g|), i.e. the rank-one step M += η x yᵀ with
x = [2f - 1, T_s - |f|], y = [2g - 1, T_a - |g|].

The grid coding has no complements and one active feature a side: then
M[:T_s, :T_a] = W, the bias row and column stay zero, the normaliser is 1 and
an update adds η to the one active weight.

Features arrive as active indices (rrcc.coding); ``norm`` is ‖F‖₁‖G‖₁, the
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
    """All-zero weights M of shape (T_s + 1, T_a + 1), float64 (Q = 0 everywhere)."""
    check_size(t_s, t_a)
    return np.zeros((t_s + 1, t_a + 1))


def check_size(t_s: int, t_a: int) -> None:
    """Raise ValueError if a (T_s + 1) × (T_a + 1) weight matrix is too large to hold."""
    entries = (t_s + 1) * (t_a + 1)
    if entries > MAX_WEIGHTS:
        raise ValueError(f"Q weights: {t_s} state features x {t_a} action features need {entries:,} "
                         f"weights, expected at most {MAX_WEIGHTS:,}; use fewer (grid) cells")


def from_dense(w: np.ndarray, complement: bool) -> np.ndarray:
    """M for the dense eq. 6 weights ``w`` (2T_s × 2T_a with complements, else T_s × T_a)."""
    if not complement:
        m = np.zeros((w.shape[0] + 1, w.shape[1] + 1))
        m[:-1, :-1] = w
        return m
    t_s, t_a = w.shape[0] // 2, w.shape[1] // 2
    w11, w12 = w[:t_s, :t_a], w[:t_s, t_a:]
    w21, w22 = w[t_s:, :t_a], w[t_s:, t_a:]
    m = np.empty((t_s + 1, t_a + 1))
    m[:t_s, :t_a] = w11 - w12 - w21 + w22
    m[:t_s, t_a] = (w12 - w22).sum(axis=1)
    m[t_s, :t_a] = (w21 - w22).sum(axis=0)
    m[t_s, t_a] = w22.sum()
    return m


def step_size(alpha: float, td: float, norm: int, update: Update) -> float:
    """η of the update M += η x yᵀ: alpha·td ("normalised": Q(s, a) moves by
    alpha·td) or alpha·td / norm ("literal" eq. 11: Q(s, a) moves by alpha·td / norm)."""
    return alpha * td if update == "normalised" else alpha * td / norm


@numba.njit(cache=True)
def value(m: np.ndarray, f: np.ndarray, g: np.ndarray, norm: float) -> float:
    """Q(s, a) of eq. 6 for active state features ``f`` and action features ``g``."""
    t_s, t_a = m.shape[0] - 1, m.shape[1] - 1
    total = 0.0
    for i in range(f.size + 1):
        row = m[f[i]] if i < f.size else m[t_s]
        total += row[t_a]
        for k in g:
            total += row[k]
    return total / norm


@numba.njit(cache=True)
def action_weights(m: np.ndarray, f: np.ndarray) -> np.ndarray:
    """v with v[k] = Σ_j F_j(s) w_jk in the compact form: the sum of the bias row and
    the rows active in s. norm·Q(s, a) = v[T_a] + Σ_{k active in a} v[k]."""
    v = m[m.shape[0] - 1].copy()
    for j in f:
        row = m[j]
        for k in range(v.size):
            v[k] += row[k]
    return v


@numba.njit(cache=True)
def update(m: np.ndarray, f: np.ndarray, g: np.ndarray, eta: float, complement: bool) -> None:
    """Eq. 11 in place, W += η F Gᵀ: M += η x yᵀ (see the module docstring), or
    with no complements M[j, k] += η on the active pairs."""
    if not complement:
        for j in f:
            for k in g:
                m[j, k] += eta
        return
    t_s, t_a = m.shape[0] - 1, m.shape[1] - 1
    step = np.full(t_a + 1, -eta)
    for k in g:
        step[k] = eta
    step[t_a] = eta * (t_a - g.size)
    sign = np.full(t_s + 1, -1.0)
    for j in f:
        sign[j] = 1.0
    sign[t_s] = t_s - f.size
    for j in range(t_s + 1):
        row, x = m[j], sign[j]
        for k in range(t_a + 1):
            row[k] += x * step[k]
