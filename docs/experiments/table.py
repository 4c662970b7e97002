"""Print docs/results.md's table rows for finished `rrcc train` runs.

    python docs/experiments/table.py RUNS/arm3-15k-trace08-10 RUNS/rod-10k-trace08-10 ...

One row per run folder, from its summary.json and each seed's result.json: seeds
whose greedy path is at most 4 decisions, seeds whose greedy policy reaches the goal,
the median and the longest of their greedy paths, the mean greedy reach rate, the
final reward/100 (mean ± std over seeds), the goals per seed, the median first goal,
decisions per seed, wall time per seed and decisions/s.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path


def row(folder: Path) -> str:
    summary = json.loads((folder / "summary.json").read_text())
    seeds = summary["seeds"]
    paths = [s["greedy_path_length"] for s in seeds if s["greedy_path_length"] is not None]
    rewards = [s["curve"][-1] for s in seeds]
    firsts = [s["first_goal"] for s in seeds if s["first_goal"] is not None]
    goals = [s["goals"] for s in seeds]
    cells = [
        folder.name,
        f"{sum(p <= 4 for p in paths)}/{len(seeds)}",
        f"{len(paths)}/{len(seeds)}",
        f"{statistics.median(paths):g}" if paths else "-",
        f"{max(paths):g}" if paths else "-",
        f"{100 * statistics.mean(s['greedy_reach_rate'] for s in seeds):.0f}%",
        f"{statistics.mean(rewards):.1f} ± {statistics.pstdev(rewards):.1f}",
        f"{min(goals):,}-{max(goals):,}",
        f"{statistics.median(firsts):g}" if firsts else "-",
        f"{summary['decisions']:,}",
        f"{summary['mean_wall_seconds']:.0f} s",
        f"{summary['mean_decisions_per_second']:,.0f}",
    ]
    return "| " + " | ".join(cells) + " |"


HEADER = (
    "| run | ≤ 4 | greedy reaches goal | median greedy path | longest | greedy reach rate | reward/100 at end "
    "| goals per seed | first goal (median) | decisions per seed | wall per seed | decisions/s |\n" + "|---" * 12 + "|"
)


def main(folders: list[str]) -> None:
    print(HEADER)
    for folder in folders:
        print(row(Path(folder)))


if __name__ == "__main__":
    main(sys.argv[1:])
