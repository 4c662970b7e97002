"""Values handed in from outside (a caller's argument, a file's array) checked before a
compiled kernel or MuJoCo is given them: a kernel indexes without bounds checks and
MuJoCo trusts its state, so an index out of range or a NaN there is a crash or a
poisoned run, not an error. Each check raises an ``InputError`` naming the argument,
what was expected and what was found; each is a few numpy calls on a few dozen
values, made once where the value comes in.
"""

from __future__ import annotations

import math

import numpy as np

_FLOAT64 = np.dtype(np.float64)


class InputError(ValueError):
    """A value that a compiled kernel or MuJoCo cannot be handed: of the wrong kind or
    shape, not finite, or an index out of range."""


def _kind(name: str, x: np.ndarray, kinds: str, what: str, shape: tuple[int, ...] | None) -> None:
    if x.dtype.kind not in kinds:
        raise InputError(f"{name}: expected {what}, found dtype {x.dtype}")
    if shape is not None and x.shape != shape:
        raise InputError(f"{name}: expected {what} of shape {shape}, found shape {x.shape}")


def _first(bad: np.ndarray, x: np.ndarray) -> str:
    at = np.unravel_index(int(np.flatnonzero(bad)[0]), x.shape) if x.ndim else ()
    return f"{x[at].item()!r} at {tuple(int(i) for i in at)}"


def numbers(name: str, value, shape: tuple[int, ...] | None = None, limit: float = math.inf) -> np.ndarray:
    """``value`` as a C-contiguous float64 array (itself when it is one) of ``shape`` (any
    if None), every entry finite and at most ``limit`` in size; InputError otherwise."""
    x = value if type(value) is np.ndarray else np.asarray(value)
    usual = x.dtype is _FLOAT64 and x.ndim == 1 and x.shape == shape and x.flags.c_contiguous and limit == math.inf
    if usual and math.isfinite(sum(x.tolist())):  # a few hundred ns: a finite sum has finite terms
        return x
    _kind(name, x, "biuf", "real numbers", shape)
    if x.dtype != np.float64 or not x.flags.c_contiguous:
        x = np.asarray(x, dtype=np.float64, order="C")  # ascontiguousarray would make a 0-d array 1-d
    if not np.isfinite(x).all():
        raise InputError(f"{name}: expected finite numbers, found {_first(~np.isfinite(x), x)}")
    if limit < math.inf and x.size and np.abs(x).max() > limit:
        raise InputError(f"{name}: expected numbers of at most {limit:g} in size, found {_first(np.abs(x) > limit, x)}")
    return x


def number(name: str, value) -> float:
    """``value`` as a finite float; InputError otherwise."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a finite number, found {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name}: expected a finite number, found {x!r}")
    return x


def indices(name: str, value, below, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a C-contiguous int64 array of ``shape`` (any if None), each entry in
    [0, ``below``) (an int, or an array that broadcasts against it: a bound per
    dimension); InputError otherwise."""
    x = value if type(value) is np.ndarray else np.asarray(value)
    if x.size == 0 and x.dtype.kind == "f" and shape is None:
        x = x.astype(np.int64)  # np.asarray([]) is float64
    _kind(name, x, "iu", "integers", shape)
    x = np.asarray(x, dtype=np.int64, order="C")
    bad = (x < 0) | (x >= below)
    if bad.any():
        bound = np.broadcast_to(below, x.shape)[np.unravel_index(int(np.flatnonzero(bad)[0]), x.shape)]
        raise InputError(f"{name}: expected integers in [0, {int(bound)}), found {_first(bad, x)}")
    return x
