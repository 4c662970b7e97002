"""docs/results.md's "Real arms" rows from the finished run folders RUNS/TASK-MODE.

    python examples/real_arms_table.py RUNS [RATES]

A run folder is ``rrcc train TASK --seeds 10 --motion MODE --out RUNS/TASK-MODE``;
RATES is what ``python examples/rates.py TASK ...`` printed, one line a task.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

from rrcc.runs.names import SUMMARY
from rrcc.runs.records import read_summary

RUNS = Path(sys.argv[1] if len(sys.argv) > 1 else "runs")
RATES = Path(sys.argv[2]) if len(sys.argv) > 2 else None
ARMS = [  # name, task, package, check verdict, picture
    (
        "Kinova Jaco under a table (bundled)",
        "jaco_table",
        "dm_control",
        "0 errors, 1 warning (no random decision reached the goal)",
        "real_jaco_table.png",
    ),
    (
        "planar manipulator under a table (bundled)",
        "manipulator",
        "dm_control",
        "0 errors, 1 warning (no random decision reached the goal)",
        "real_manipulator.png",
    ),
    (
        "planar manipulator, mouth of its cup",
        "examples/manipulator_cup",
        "dm_control",
        "0 errors, 0 warnings",
        "real_manipulator_cup.png",
    ),
    (
        "Pusher behind a block",
        "examples/pusher_block",
        "gymnasium",
        "0 errors, 1 warning (9 arm bodies have no colliding geom)",
        "real_pusher_block.png",
    ),
    ("Fetch over a wall", "examples/fetch_wall", "gymnasium-robotics", "0 errors, 0 warnings", "real_fetch_wall.png"),
    (
        "Franka in the kitchen",
        "examples/franka_kitchen",
        "gymnasium-robotics",
        "0 errors, 0 warnings",
        "real_franka_kitchen.png",
    ),
    (
        "Sawyer over the reach-wall wall",
        "examples/sawyer_wall",
        "metaworld",
        "0 errors, 1 warning (11 arm bodies have no colliding geom)",
        "real_sawyer_wall.png",
    ),
]


def mode(task: str, motion: str) -> tuple[str, str, str]:
    """Seeds whose greedy policy reaches the goal / seeds, their median path, decisions/s: from the
    run's summary.json, every value checked (``rrcc.runs.records.read_summary``)."""
    path = RUNS / f"{Path(task).name}-{motion}" / SUMMARY
    if not path.is_file():
        return "not run", "-", "-"
    rs = read_summary(path)["seeds"]
    lengths = [r["greedy_path_length"] for r in rs if r["greedy_path_length"] is not None]
    return (
        f"{len(lengths)}/{len(rs)}",
        f"{statistics.median(lengths):g}" if lengths else "-",
        f"{statistics.median(r['decisions_per_second'] for r in rs):.0f}",
    )


def per_cpu_second() -> dict[str, str]:
    """Task -> random decisions per CPU second, from RATES ("TASK: N decisions/s wall, M per CPU second")."""
    if RATES is None:
        return {}
    found = {}
    for line in RATES.read_text().splitlines():
        task, _, rest = line.partition(": ")
        found[task.removesuffix("/task.toml")] = f"{int(rest.split(', ')[1].split()[0]):,}"
    return found


if __name__ == "__main__":
    rates = per_cpu_second()
    for name, task, package, verdict, picture in ARMS:
        k, d = mode(task, "kinematic"), mode(task, "dynamic")
        cells = [name, package, f"`{task}`", verdict, f"[picture](img/{picture})", k[0], d[0]]
        print("| " + " | ".join([*cells, f"{k[1]} / {d[1]}", f"{k[2]} / {d[2]}", rates.get(task, "-")]) + " |")
