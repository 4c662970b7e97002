"""Print the results table of docs/results.md from run folders' summary.json.

    python docs/experiments/table.py runs/rod_maze runs/rod_maze-grid ...
"""

import json
import statistics
import sys
from pathlib import Path


def row(run: Path) -> str:
    s = json.loads((run / "summary.json").read_text())
    seeds = s["seeds"]
    n = len(seeds)
    lengths = [r["greedy_path_length"] for r in seeds if r["greedy_path_length"] is not None]
    greedy_rate = statistics.mean(r["greedy_reach_rate"] for r in seeds)
    sample = [r["sample_reach_rate"] for r in seeds if r["sample_reach_rate"] is not None]
    finals = [r["curve"][-1] for r in seeds]
    firsts = [r["first_goal"] for r in seeds if r["first_goal"] is not None]
    median_length = f"{statistics.median(lengths):g}" if lengths else "-"
    return (f"| {run.name} | {s['coding']} | {len(lengths)}/{n} | {median_length} "
            f"| {f'{max(lengths):g}' if lengths else '-'} | {greedy_rate:.0%} "
            f"| {statistics.mean(sample):.0%} | {statistics.mean(finals):.1f} ± {statistics.pstdev(finals):.1f} "
            f"| {f'{statistics.median(firsts):g}' if firsts else '-'} | {s['decisions']:,} "
            f"| {statistics.mean(r['wall_seconds'] for r in seeds):.0f} s "
            f"| {statistics.mean(r['decisions_per_second'] for r in seeds):,.0f} |")


def main() -> None:
    print("| run | coding | greedy reaches goal | median greedy path | longest | greedy reach rate "
          "| T=0.1 reach rate | reward/100 at end | first goal (median) | decisions per seed "
          "| wall per seed | decisions/s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for arg in sys.argv[1:]:
        print(row(Path(arg)))


if __name__ == "__main__":
    main()
