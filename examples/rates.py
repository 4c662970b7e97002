"""Random decisions per second of each task given, through the decision environment, one process.

    PYTHONPATH=ASSETS python examples/rates.py arm8 jaco_table manipulator examples/*/task.toml

300 random decisions (action cells drawn uniformly) after one that compiles the motion
kernels; wall-clock rate and rate per CPU second of this process (time.process_time),
which a machine shared with other work changes much less than the wall clock.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from rrcc.env import taskfile
from rrcc.env.environment import DecisionEnvironment


def rates(task: str, decisions: int = 300, seed: int = 0) -> tuple[float, float]:
    """(decisions per wall second, decisions per CPU second) of random decisions on ``task``."""
    spec = taskfile.load(task)
    env = DecisionEnvironment(spec, seed=seed)
    rng = np.random.default_rng(seed)
    env.reset()
    env.step(spec.action.centre_of(rng.integers(0, spec.action.cells)))  # compiles the kernels
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(decisions):
        env.step(spec.action.centre_of(rng.integers(0, spec.action.cells)))
    return decisions / (time.perf_counter() - wall), decisions / (time.process_time() - cpu)


if __name__ == "__main__":
    for name in sys.argv[1:]:
        per_wall, per_cpu = rates(name)
        print(f"{name}: {per_wall:.0f} decisions/s wall, {per_cpu:.0f} per CPU second")
