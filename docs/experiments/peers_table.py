"""Print docs/results.md's peers table from benchmarks/peers.py's JSON files.

    python docs/experiments/peers_table.py benchmarks/results/peers_*.json

One row per file, task, algorithm and budget: the seeds, the decisions of training, the
decisions after which the greedy path was first at most 4 (a range over seeds;
"never" for a seed that did not get there), the final greedy paths, and the
training decisions/s and wall time per seed (ranges). rrcc rows name the agent
settings that differ from the defaults.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from rrcc.config import AgentConfig

DEFAULTS = AgentConfig().to_dict()


def _span(values: list[float], fmt: str = "{:,.0f}") -> str:
    lo, hi = fmt.format(min(values)), fmt.format(max(values))
    return lo if lo == hi else f"{lo}-{hi}"


def _seeds(seeds: list[int]) -> str:
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def _label(run: dict) -> str:
    if run["algo"] != "rrcc":
        return run["algo"].upper()
    changed = {k: v for k, v in run.get("agent", {}).items() if DEFAULTS.get(k) != v}
    return "rrcc, " + (", ".join(f"{k} {v}" for k, v in changed.items()) or "defaults")


def rows(paths: list[str]) -> list[str]:
    out = []
    for path in paths:
        groups: dict[tuple[str, str, int], list[dict]] = {}
        for run in json.loads(Path(path).read_text())["runs"]:
            groups.setdefault((run["task"], _label(run), run["decisions"]), []).append(run)
        for (task, label, _), runs in groups.items():
            firsts = [r["first_path_within_threshold"] for r in runs]
            reached = sorted(f for f in firsts if f is not None)
            first = ", ".join([f"{f:,}" for f in reached] + ["never"] * (len(firsts) - len(reached)))
            finals = [r["final_path"] for r in runs if r["final_path"] is not None]
            final = _span(finals, "{:g}") if finals else "does not reach"
            cells = [
                task,
                label,
                _seeds([r["seed"] for r in runs]),
                f"{runs[0]['decisions']:,}",
                first,
                final,
                _span([r["decisions_per_second"] for r in runs]),
                _span([r["wall_seconds"] for r in runs]) + " s",
            ]
            out.append("| " + " | ".join(cells) + " |")
    return out


if __name__ == "__main__":
    print("\n".join(rows(sys.argv[1:])))
