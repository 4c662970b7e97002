"""Does the greedy search, not Q, stop arm32's greedy policy short? The trained weights of each
seed of a run, evaluated greedily (T = 0) with the K the run trained with and with more sweeps.

    python docs/experiments/greedy_search.py runs/rule-arm32-200k-held --sweeps 100 400

For each seed folder: its checkpoint's weights in an agent of the same settings but ``sweeps``,
whose features are drawn from the same seed (so they are the checkpoint's: checked), then as many
greedy rollouts as the run's evaluation made, from a fresh action stream of the seed (the same for
every K, so the K alone differs). Prints the greedy reach rate and median path per seed and K.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rrcc.agent.actor import Agent
from rrcc.runs.checkpoint import open_checkpoint
from rrcc.runs.loop import Evaluation
from rrcc.runs.train import median_length


def greedy(seed_folder: Path, sweeps: int) -> tuple[float, float | None]:
    """(greedy reach rate, median path as ``rrcc train`` reports it: none unless half reach) with ``sweeps``."""
    spec, trained, options = open_checkpoint(seed_folder)
    seed = int(seed_folder.name.removeprefix("seed_"))
    agent = Agent.from_spaces(spec.state, spec.action, trained.config.replace(sweeps=sweeps), seed)
    if not np.array_equal(agent.state_coding.lo, trained.state_coding.lo):
        raise RuntimeError(f"{seed_folder}: the agent of seed {seed} draws other features than its checkpoint's")
    agent.weights[:] = trained.weights
    evaluation = Evaluation(agent, spec, seed=seed)
    paths = [evaluation.rollout(temperature=0.0, cap=options.eval_cap) for _ in range(max(options.eval_episodes, 1))]
    return float(np.mean([p["reached"] for p in paths])), median_length(paths)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="a run folder (RUN/seed_N/checkpoint.npz)")
    parser.add_argument("--sweeps", type=int, nargs="+", default=[100, 400])
    args = parser.parse_args()
    seeds = sorted(args.run.glob("seed_*"), key=lambda p: int(p.name.removeprefix("seed_")))
    print("| seed | " + " | ".join(f"K = {k}: reach, path" for k in args.sweeps) + " |")
    print("|---|" + "---|" * len(args.sweeps))
    for folder in seeds:
        cells = []
        for k in args.sweeps:
            rate, path = greedy(folder, k)
            cells.append(f"{rate:.0%}, {'-' if path is None else f'{path:g}'}")
        print(f"| {folder.name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
