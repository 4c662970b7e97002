"""How many of an agent's state features the states of random decisions never activate
(the paper's section 6.1: "about 30 percent of the coarse-coding features are not used").

    python docs/experiments/unused_features.py rod_maze arm3 arm8 arm16 arm32

Per task: the agent of seed 0 with the defaults (T_s = 200 as the defaults had it on every task when
docs/results.md's figures were made; above 8 joints they now grow with N), 3,000 uniformly random decisions of
its decision environment (episodes restarting at the goal or the cap), and the count
of the T_s state rectangles active in none of the states met.
"""

from __future__ import annotations

import sys

import numpy as np

import rrcc

DECISIONS = 3000


def unused(task: str, seed: int = 0) -> tuple[int, int, float]:
    """(features never active, T_s, mean active features per state)."""
    env = rrcc.load(task, seed=seed)
    agent = rrcc.Agent(env, seed=seed, state_features=200, action_features=200)
    counts = np.zeros(agent.state_coding.n_features, dtype=np.int64)
    rng = np.random.default_rng(seed)
    box = env.task_spec.action
    timestep = env.reset()
    for _ in range(DECISIONS):
        counts[agent.features(timestep.observation["position"])] += 1
        timestep = env.step(rng.uniform(box.low, box.high))
        if timestep.last():
            timestep = env.reset()
    return int(np.count_nonzero(counts == 0)), counts.size, counts.sum() / DECISIONS


def main(tasks: list[str]) -> None:
    print("| task | state features never active | of T_s | active per state (mean) |\n|---|---|---|---|")
    for task in tasks:
        never, total, mean = unused(task)
        print(f"| {task} | {never} ({100 * never / total:.1f}%) | {total} | {mean:.1f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
