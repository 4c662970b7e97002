"""Feature codings of a GridBox: random rectangular coarse coding (Kimura 2007,
sec. 3, eqs. 4-5) and the regular grid coding that the paper compares it with.

Both are sets of axis-aligned rectangles on the box's cell grid: feature j is 1
at cell c iff ``lo[j, n] <= c[n] <= hi[j, n]`` for every dimension n. A component
a feature ignores gets the full interval ``[0, cells[n] - 1]``, so the test needs
no special case. Features are handed around as *active indices* (the j with
f_j = 1); the complementary half of eq. 4 (F_{T+j} = 1 - f_j) is implicit and
handled by rrcc.agent.qfunction.

Per dimension and cell, a bit mask (uint64 words) holds the features whose
interval contains the cell; the features active at a point are the AND of one
mask per dimension. The Gibbs conditionals in rrcc.agent.selection reuse the masks.

Compiled kernels read the state and the action coding on their boxes as a ``StateTable``
and an ``ActionTable``, built once per agent.
"""

from __future__ import annotations

import dataclasses
from typing import Literal, NamedTuple, get_args

import numba
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros

from rrcc import config
from rrcc.config import DEFAULT_GRID_CELLS, AgentConfig
from rrcc.spaces import GridBox

Side = Literal["state", "action"]


@dataclasses.dataclass(frozen=True, eq=False)
class Coding:
    """T rectangles on a grid with ``cells[n]`` cells along dimension n.

    ``kind == "random"`` codes with complementary pairs (2T entries, exactly T
    ones); ``kind == "grid"`` has exclusive cells, exactly one active feature.
    """

    kind: config.Coding
    """The coding (the agent setting 'coding'): "random" rectangles or a "grid"."""
    cells: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    sensitive: np.ndarray
    masks: np.ndarray = dataclasses.field(init=False, repr=False)
    """(N, max cells, words) uint64: bit j of masks[n, d] set iff lo[j, n] <= d <= hi[j, n]."""
    sensitive_masks: np.ndarray = dataclasses.field(init=False, repr=False)
    """(N, words) uint64: bit j of row n set iff feature j is sensitive to dimension n."""
    lo_by_dim: np.ndarray = dataclasses.field(init=False, repr=False)
    """(N, T) int64, ``lo`` transposed so that one dimension's bounds are contiguous."""
    hi_by_dim: np.ndarray = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        # Own copies, left writeable: numba's dispatch of read-only arrays (a
        # GridBox's) costs ~1.5 µs each and compiles a second signature.
        cells = np.array(self.cells, dtype=np.int64)
        lo = np.array(self.lo, dtype=np.int64)
        hi = np.array(self.hi, dtype=np.int64)
        sensitive = np.array(self.sensitive, dtype=bool)
        if self.kind not in get_args(config.Coding):
            raise ValueError(f"Coding: expected kind one of {list(get_args(config.Coding))}, found {self.kind!r}")
        if lo.ndim != 2 or lo.shape != hi.shape or lo.shape != sensitive.shape or lo.shape[1] != cells.size:
            raise ValueError(
                f"Coding: expected lo, hi, sensitive of shape (T, {cells.size}), "
                f"found {lo.shape}, {hi.shape}, {sensitive.shape}"
            )
        derived = {
            "cells": cells,
            "lo": lo,
            "hi": hi,
            "sensitive": sensitive,
            "masks": _cell_masks(lo, hi, cells),
            "sensitive_masks": _pack_bits(sensitive.T),
            "lo_by_dim": np.ascontiguousarray(lo.T),
            "hi_by_dim": np.ascontiguousarray(hi.T),
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)

    @property
    def n_features(self) -> int:
        """T, the number of base features (rectangles)."""
        return self.lo.shape[0]

    @property
    def complement(self) -> bool:
        """Whether the coding has complementary pairs (eq. 4): true for the random coding."""
        return self.kind == "random"

    @property
    def norm(self) -> int:
        """‖F‖₁, the same for every point: T with complementary pairs, 1 for the grid."""
        return self.n_features if self.complement else 1

    def active(self, cell: np.ndarray) -> np.ndarray:
        """Indices j (ascending, int64) of the base features with f_j = 1 at ``cell``."""
        cell = np.ascontiguousarray(cell, dtype=np.int64)
        if cell.shape != self.cells.shape or np.any(cell < 0) or np.any(cell >= self.cells):
            raise ValueError(f"Coding.active: expected cell indices below {self.cells.tolist()}, found {cell.tolist()}")
        return active_at_cell(self.masks, cell)

    def vector(self, cell: np.ndarray) -> np.ndarray:
        """The full feature vector F (float64): 2T entries [f, 1 - f] for the random
        coding (eq. 4), T one-hot entries for the grid."""
        f = np.zeros(self.n_features)
        f[self.active(cell)] = 1.0
        return np.concatenate([f, 1.0 - f]) if self.complement else f

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        """The arrays that define the coding, keyed ``prefix + name`` (for np.savez)."""
        return {
            prefix + "kind": np.array(self.kind),
            prefix + "cells": self.cells,
            prefix + "lo": self.lo,
            prefix + "hi": self.hi,
            prefix + "sensitive": self.sensitive,
        }

    @classmethod
    def from_arrays(cls, arrays, prefix: str) -> Coding:
        """Inverse of ``to_arrays``."""
        return cls(
            kind=str(arrays[prefix + "kind"]),
            cells=arrays[prefix + "cells"],
            lo=arrays[prefix + "lo"],
            hi=arrays[prefix + "hi"],
            sensitive=arrays[prefix + "sensitive"],
        )


class StateTable(NamedTuple):
    """The state coding on its box, as compiled kernels read it (``state_table``): a
    point's cell and the features active there."""

    masks: np.ndarray
    """(N, max cells, words) uint64: ``Coding.masks``."""
    cells: np.ndarray
    """(N,) int64: cells per dimension."""
    low: np.ndarray
    """(N,) float64: the box's lower bounds."""
    high: np.ndarray
    """(N,) float64: the box's upper bounds."""


class ActionTable(NamedTuple):
    """The action coding on its box, as compiled kernels read it (``action_table``): the
    features active at a cell, the intervals the Gibbs conditionals read, the cells' centres."""

    masks: np.ndarray
    """(N, max cells, words) uint64: ``Coding.masks``."""
    sensitive: np.ndarray
    """(N, words) uint64: ``Coding.sensitive_masks``."""
    lo: np.ndarray
    """(N, T) int64: ``Coding.lo_by_dim``."""
    hi: np.ndarray
    """(N, T) int64: ``Coding.hi_by_dim``."""
    cells: np.ndarray
    """(N,) int64: cells per dimension."""
    low: np.ndarray
    """(N,) float64: the box's lower bounds."""
    high: np.ndarray
    """(N,) float64: the box's upper bounds."""


# The bounds are copied, writeable: numba dispatches a GridBox's read-only arrays slowly.


def state_table(code: Coding, box: GridBox) -> StateTable:
    """``code`` on ``box`` for the kernels that code points."""
    return StateTable(code.masks, code.cells, box.low.copy(), box.high.copy())


def action_table(code: Coding, box: GridBox) -> ActionTable:
    """``code`` on ``box`` for the kernels that select and learn actions."""
    return ActionTable(
        code.masks, code.sensitive_masks, code.lo_by_dim, code.hi_by_dim, code.cells, box.low.copy(), box.high.copy()
    )


def random_coding(box: GridBox, n_features: int, sensitivity: float, rng: np.random.Generator) -> Coding:
    """T random rectangles on ``box``'s grid (Kimura 2007, sec. 5).

    Each component is sensitive with probability ``sensitivity``; a feature with
    no sensitive component is redrawn. On a sensitive component the interval is
    [min, max] of two cells drawn uniformly (independently, so lo == hi is
    possible) from that component's cells: narrow intervals are more likely than
    wide ones, and a cell near the middle is covered more often than one at an edge.
    """
    cells = box.cells
    sensitive = rng.random((n_features, box.ndim)) < sensitivity
    empty = ~sensitive.any(axis=1)
    while empty.any():
        sensitive[empty] = rng.random((int(empty.sum()), box.ndim)) < sensitivity
        empty = ~sensitive.any(axis=1)
    ends = rng.integers(0, cells, size=(2, n_features, box.ndim))
    lo = np.where(sensitive, ends.min(axis=0), 0)
    hi = np.where(sensitive, ends.max(axis=0), cells - 1)
    return Coding(kind="random", cells=cells, lo=lo, hi=hi, sensitive=sensitive)


def grid_coding(box: GridBox, coarse: np.ndarray) -> Coding:
    """The regular grid of ``coarse[n]`` exclusive cells per dimension over ``box``,
    one feature per coarse cell (C order), expressed on ``box``'s fine grid.

    Fine cell i of a dimension with F fine cells belongs to the coarse cell that
    holds its centre, floor((i + 1/2) · G / F), so every fine cell lies in exactly
    one coarse cell. When G does not divide F a coarse boundary moves to the
    nearest fine-cell boundary; when G > F some coarse cells hold no fine cell and
    their features are never active (lo > hi).
    """
    coarse = np.asarray(coarse, dtype=np.int64)
    bounds_lo, bounds_hi = [], []
    for fine, g in zip(box.cells.tolist(), coarse.tolist()):
        owner = ((2 * np.arange(fine) + 1) * g) // (2 * fine)
        starts = np.searchsorted(owner, np.arange(g), side="left")
        ends = np.searchsorted(owner, np.arange(g), side="right") - 1
        empty = starts > ends
        bounds_lo.append(np.where(empty, 1, starts))
        bounds_hi.append(np.where(empty, 0, ends))
    index = np.indices(coarse.tolist()).reshape(box.ndim, -1)
    lo = np.stack([bounds_lo[n][index[n]] for n in range(box.ndim)], axis=1)
    hi = np.stack([bounds_hi[n][index[n]] for n in range(box.ndim)], axis=1)
    return Coding(kind="grid", cells=box.cells, lo=lo, hi=hi, sensitive=np.ones(lo.shape, dtype=bool))


def from_config(box: GridBox, config: AgentConfig, side: Side, rng: np.random.Generator) -> Coding:
    """The ``side`` coding that ``config`` asks for (the random one draws from ``rng``)."""
    if config.coding == "random":
        return random_coding(box, config.features_for(side, box.ndim), config.sensitivity_for(box.ndim), rng)
    return grid_coding(box, grid_cells(box, config, side))


def feature_count(box: GridBox, config: AgentConfig, side: Side) -> int:
    """T of the ``side`` coding that ``config`` asks for, known before drawing it."""
    if config.coding == "random":
        return config.features_for(side, box.ndim)
    return int(np.prod(grid_cells(box, config, side).astype(object)))


def grid_cells(box: GridBox, config: AgentConfig, side: Side) -> np.ndarray:
    """Coarse cells per dimension of the ``side`` grid coding (one value means all)."""
    name = f"grid_{side}_cells"
    coarse = getattr(config, name)
    if coarse is None:  # the most cells per dimension within DEFAULT_GRID_CELLS, at least 2
        per_dim = 2
        while (per_dim + 1) ** box.ndim <= DEFAULT_GRID_CELLS:
            per_dim += 1
        coarse = (per_dim,)
    if len(coarse) not in (1, box.ndim):
        raise ValueError(
            f"agent setting {name!r}: expected 1 or {box.ndim} values "
            f"(one per {side} dimension {list(box.names)}), found {list(coarse)}"
        )
    return np.broadcast_to(np.asarray(coarse, dtype=np.int64), (box.ndim,))


def _pack_bits(bits: np.ndarray) -> np.ndarray:
    """Pack the last axis of a bool array into little-endian uint64 words."""
    words = -(-bits.shape[-1] // 64)
    padded = np.zeros(bits.shape[:-1] + (64 * words,), dtype=bool)
    padded[..., : bits.shape[-1]] = bits
    return np.ascontiguousarray(np.packbits(padded, axis=-1, bitorder="little").view("<u8"))


def _cell_masks(lo: np.ndarray, hi: np.ndarray, cells: np.ndarray) -> np.ndarray:
    d = np.arange(int(cells.max()))
    inside = (lo.T[:, None, :] <= d[None, :, None]) & (d[None, :, None] <= hi.T[:, None, :])
    inside &= d[None, :, None] < cells[:, None, None]
    return _pack_bits(inside)


@numba.njit(cache=True)
def gather_bits(words: np.ndarray, out: np.ndarray) -> int:
    """Write the indices of the set bits of ``words`` to ``out``; return their count."""
    count = 0
    for w in range(words.size):
        word = words[w]
        while word:
            out[count] = 64 * w + np.int64(trailing_zeros(word))
            count += 1
            word &= word - np.uint64(1)
    return count


@numba.njit(cache=True)
def active_words(masks: np.ndarray, cell: np.ndarray, words: np.ndarray) -> None:
    """Set ``words`` to the bit set of the features whose rectangle holds ``cell``
    (the AND over dimensions n of masks[n, cell[n]])."""
    words[:] = masks[0, cell[0]]
    for n in range(1, cell.size):
        row = masks[n, cell[n]]
        for w in range(words.size):
            words[w] &= row[w]


@numba.njit(cache=True)
def active_at_cell(masks: np.ndarray, cell: np.ndarray) -> np.ndarray:
    """Indices (int64, ascending) of the features whose rectangle holds ``cell``."""
    out = np.empty(64 * masks.shape[2], dtype=np.int64)
    return out[: active_into(masks, cell, np.empty(masks.shape[2], dtype=np.uint64), out)]


@numba.njit(cache=True)
def active_into(masks: np.ndarray, cell: np.ndarray, words: np.ndarray, out: np.ndarray) -> int:
    """``active_at_cell`` written into ``out`` (``words``: work space); returns the count."""
    active_words(masks, cell, words)
    return gather_bits(words, out)


@numba.njit(cache=True)
def cell_of(x: np.ndarray, low: np.ndarray, high: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """GridBox.cell_of for one point, the same float operations in the same order."""
    cell = np.empty(x.size, dtype=np.int64)
    for n in range(x.size):
        c = np.floor((x[n] - low[n]) / (high[n] - low[n]) * cells[n])
        cell[n] = np.int64(min(max(c, 0.0), cells[n] - 1.0))
    return cell


@numba.njit(cache=True)
def centre_into(cell: np.ndarray, low: np.ndarray, high: np.ndarray, cells: np.ndarray, out: np.ndarray) -> None:
    """GridBox.centre_of for one cell, written into ``out``: the same float operations in the same order."""
    for n in range(cell.size):
        out[n] = low[n] + (cell[n] + 0.5) * (high[n] - low[n]) / cells[n]


@numba.njit(cache=True)
def active_at_point(
    masks: np.ndarray, x: np.ndarray, low: np.ndarray, high: np.ndarray, cells: np.ndarray
) -> np.ndarray:
    """Indices of the features active at the point ``x`` of the box [low, high]."""
    return active_at_cell(masks, cell_of(x, low, high, cells))
