"""Fixtures for the agent tests: small grids, and feature vectors computed by
brute force from a coding's definition (not through its masks)."""

import numpy as np
import pytest


def _box(cells, low=-1.0, high=1.0):
    from rrcc.spaces import GridBox  # here, so that this conftest never breaks collection

    cells = np.asarray(cells)
    n = cells.size
    return GridBox(names=tuple(f"q{i}" for i in range(n)), low=np.full(n, low), high=np.full(n, high), cells=cells)


def _dense(coding, cell) -> np.ndarray:
    """F at ``cell``: f_j = 1 iff the cell is inside feature j's interval on every
    component j is sensitive to; [f, 1 - f] for the random coding."""
    f = np.zeros(coding.n_features)
    for j in range(coding.n_features):
        f[j] = all(coding.lo[j, n] <= cell[n] <= coding.hi[j, n] for n in range(len(cell)) if coding.sensitive[j, n])
    return np.concatenate([f, 1.0 - f]) if coding.kind == "random" else f


@pytest.fixture
def make_box():
    """GridBox with ``cells`` per dimension over [low, high]."""
    return _box


@pytest.fixture
def dense_features():
    """Brute-force feature vector F(cell) of a coding."""
    return _dense


def _hypothesis_profiles() -> None:
    """CI draws the same examples every run (derandomize), so that a red run can be re-run
    and a green one means the same; elsewhere hypothesis keeps exploring."""
    import os

    from hypothesis import settings

    settings.register_profile("ci", derandomize=True, deadline=None)
    if os.environ.get("CI"):
        settings.load_profile("ci")


_hypothesis_profiles()
