"""What several commands check the same way."""

from __future__ import annotations

import argparse

import numpy as np

from rrcc.runs.options import SEED_LIMIT


def check_args(args: argparse.Namespace) -> None:
    """The plain flags of eval, demo and plot-path, checked like a run's options."""
    for name in ("cap", "decisions"):
        value = getattr(args, name, None)
        if value is not None and value < 1:
            raise ValueError(f"option --{name}: expected an integer >= 1, found {value}")
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed < SEED_LIMIT:
        raise ValueError(f"option --seed: expected an integer from 0 to 2^32 - 1, found {seed}")
    temperature = getattr(args, "temperature", None)
    if temperature is not None and not 0 <= temperature < float("inf"):
        raise ValueError(f"option --temperature: expected a finite number >= 0, found {temperature}")


def xy(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"
