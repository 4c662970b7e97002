"""A box with a regular grid per dimension: the discretisation that the codings
and the action selection share (docs/paper.md, "Action grid": each action component
is cut into D equal cells, and states are read as the cell of a state grid)."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True, eq=False)
class GridBox:
    """Named dimensions, each the interval [low, high] cut into ``cells`` equal cells."""

    names: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    cells: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.names)
        low = np.asarray(self.low, dtype=np.float64).reshape(-1)
        high = np.asarray(self.high, dtype=np.float64).reshape(-1)
        cells = np.asarray(self.cells, dtype=np.int64).reshape(-1)
        if cells.size == 1:
            cells = np.full(n, cells[0], dtype=np.int64)
        if not (low.size == high.size == cells.size == n):
            raise ValueError(
                f"GridBox: expected {n} values for low, high and cells, found {low.size}, {high.size}, {cells.size}"
            )
        if np.any(high <= low) or np.any(cells < 1):
            raise ValueError(
                f"GridBox: expected low < high and cells >= 1, found "
                f"low={low.tolist()}, high={high.tolist()}, cells={cells.tolist()}"
            )
        for name, value in (("low", low), ("high", high), ("cells", cells)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def ndim(self) -> int:
        return len(self.names)

    @property
    def size(self) -> int:
        """Number of joint cells, the product of ``cells`` (a Python int: it can be huge)."""
        out = 1
        for c in self.cells.tolist():
            out *= int(c)
        return out

    def cell_of(self, x: np.ndarray) -> np.ndarray:
        """Cell index per dimension of the point(s) ``x`` (clipped into the box; clipped
        before the cast, so that a point far outside is the edge cell, not int64's wrap)."""
        frac = (np.asarray(x, dtype=np.float64) - self.low) / (self.high - self.low)
        return np.clip(np.floor(frac * self.cells), 0, self.cells - 1).astype(np.int64)

    def centre_of(self, cell: np.ndarray) -> np.ndarray:
        """Centre of the given cell(s), in the box's units."""
        cell = np.asarray(cell, dtype=np.float64)
        return self.low + (cell + 0.5) * (self.high - self.low) / self.cells

    def centres(self, dim: int) -> np.ndarray:
        """The centres of every cell of dimension ``dim``, in its units."""
        return self.low[dim] + (np.arange(self.cells[dim]) + 0.5) * (self.high[dim] - self.low[dim]) / self.cells[dim]

    def to_dict(self) -> dict:
        return {
            "names": list(self.names),
            "low": self.low.tolist(),
            "high": self.high.tolist(),
            "cells": self.cells.tolist(),
        }


def as_slice(indices) -> slice | np.ndarray:
    """A run of consecutive indices as a slice (a view, cheaper to index with than fancy
    indexing), else the indices as an array."""
    indices = np.asarray(indices, dtype=np.int64)
    if indices.size and np.array_equal(indices, np.arange(indices[0], indices[0] + indices.size)):
        return slice(int(indices[0]), int(indices[0]) + indices.size)
    return indices
