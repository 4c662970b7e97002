"""The bundled real-arm tasks are real tests: no single decision from the start reaches the goal."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rrcc.env import taskfile
from rrcc.env.environment import DecisionEnvironment


def _first_decisions_into_the_goal(task: str, sample: int | None, seed: int = 0) -> tuple[int, int]:
    """How many of the first decisions (every action cell, or ``sample`` of them drawn with
    ``seed``) end in the goal, and how many were tried, all from the initial state."""
    spec = taskfile.load(task)
    env = DecisionEnvironment(spec, seed=seed)
    cells = np.broadcast_to(spec.action.cells, (spec.action.ndim,))
    every = np.array(list(itertools.product(*(range(int(c)) for c in cells))))
    chosen = every if sample is None else every[np.random.default_rng(seed).choice(len(every), sample, replace=False)]
    env.reset()
    start = env.snapshot()
    goals = 0
    for index in chosen:
        env.restore(start)
        env.step(spec.action.centre_of(index))
        goals += env.last_decision.outcome == "goal"
    return goals, len(chosen)


@pytest.mark.slow
def test_no_straight_joint_move_takes_the_jaco_under_the_table():
    assert _first_decisions_into_the_goal("jaco_table", None) == (0, 1000)


@pytest.mark.slow
def test_no_straight_joint_move_takes_the_manipulator_under_the_table():
    assert _first_decisions_into_the_goal("manipulator", 1000) == (0, 1000)  # all 10,000: 0 as well (docs/results.md)
