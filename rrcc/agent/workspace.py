"""The work arrays of the selection kernels (``rrcc.agent.selection``), allocated once per
agent: three flat buffers (float64, uint64, int64, a ``Buffers``) and the named views cut
from them in compiled code (a ``Work``)."""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from rrcc.agent.coding import ActionTable


class Work(NamedTuple):
    """Work arrays of one decision, views into three buffers allocated once
    (``work_buffers``) and cut by ``work_views``."""

    v: np.ndarray
    """(T_a + 1,) the action weights of the state (rrcc.agent.qfunction.action_weights)."""
    values: np.ndarray
    """(M,) norm·Q of the random actions."""
    up: np.ndarray
    """(T_a,) Boltzmann factor of each action feature (``factors``)."""
    down: np.ndarray
    """(T_a,) its inverse."""
    out: np.ndarray
    """(D + 1,) the varying part of a conditional over the cells of one dimension."""
    diff: np.ndarray
    """(D + 1,) its difference array."""
    ratio: np.ndarray
    """(D + 1,) the ratio array of its Boltzmann weights."""
    scratch: np.ndarray
    """(D + 1,) a CDF."""
    words: np.ndarray
    """(words,) uint64, a feature bit set."""
    before: np.ndarray
    """(words,) uint64, AND of the masks of the dimensions already resampled."""
    others: np.ndarray
    """(words,) uint64, the features a conditional visits."""
    after: np.ndarray
    """(N + 1, words) uint64, AND of the masks of the dimensions after each."""
    cell: np.ndarray
    """(N,) int64, a random action."""
    chain_best: np.ndarray
    """(N,) int64, the best cell the chain met."""
    best: np.ndarray
    """(N,) int64, the best cell met, for callers that do not keep it."""
    g: np.ndarray
    """(T_a,) int64, the action features active at a cell."""


class Buffers(NamedTuple):
    """The three flat buffers a Work is cut from (``work_buffers``)."""

    floats: np.ndarray
    """float64: v, the random actions' values, the factors, the conditional's arrays."""
    words: np.ndarray
    """uint64: the bit sets."""
    ints: np.ndarray
    """int64: cells and action features."""


@numba.njit(cache=True)
def _dims(table: ActionTable) -> tuple[int, int, int, int]:
    """Words per bit set, N, T_a and D + 1 of selections over ``table``'s cells."""
    return table.masks.shape[2], table.cells.size, table.lo.shape[1], table.cells.max() + 1


@numba.njit(cache=True)
def _layout(n_words: int, ndim: int, t_a: int, size: int, n_random: int) -> tuple[int, int, int]:
    """Lengths of the float64, uint64 and int64 buffers of a Work."""
    return (t_a + 1) + n_random + 2 * t_a + 4 * size, (ndim + 4) * n_words, 3 * ndim + t_a


def work_buffers(table: ActionTable, n_random: int) -> Buffers:
    """The buffers of selections over the action ``table``'s cells with M = ``n_random``."""
    n_floats, n_words, n_ints = _layout(*_dims(table), n_random)
    return Buffers(np.ones(n_floats), np.zeros(n_words, dtype=np.uint64), np.zeros(n_ints, dtype=np.int64))


@numba.njit(cache=True)
def work_views(buffers: Buffers, table: ActionTable, n_random: int) -> Work:
    """The Work cut from ``buffers`` (``work_buffers`` of ``table`` and ``n_random``)."""
    n_words, ndim, t_a, size = _dims(table)
    floats, words, ints = buffers.floats, buffers.words, buffers.ints
    v, rest = floats[: t_a + 1], floats[t_a + 1 :]
    values, rest = rest[:n_random], rest[n_random:]
    up, down, rest = rest[:t_a], rest[t_a : 2 * t_a], rest[2 * t_a :]
    return Work(
        v,
        values,
        up,
        down,
        rest[:size],
        rest[size : 2 * size],
        rest[2 * size : 3 * size],
        rest[3 * size : 4 * size],
        words[:n_words],
        words[n_words : 2 * n_words],
        words[2 * n_words : 3 * n_words],
        words[3 * n_words :].reshape(ndim + 1, n_words),
        ints[:ndim],
        ints[ndim : 2 * ndim],
        ints[2 * ndim : 3 * ndim],
        ints[3 * ndim :],
    )
