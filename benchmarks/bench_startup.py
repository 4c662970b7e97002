"""How long the command line takes to answer: ``rrcc --help``, ``rrcc tasks`` and a
command's ``--help``, each a whole new process, against a bare ``python -c pass``.

The command line builds its parser from light modules and imports a command's module
only when that command runs (rrcc/cli/__init__.py), so these should cost little more
than Python's own start-up. Runs are interleaved (each round runs every command once),
and each command's median over the rounds is reported with its median excess over the
bare interpreter measured in the same rounds.

    python benchmarks/bench_startup.py --repeats 9 --json out.json
    python benchmarks/bench_startup.py --against /path/to/an/older/checkout   # both, interleaved
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = str(Path(__file__).resolve().parents[1])  # this checkout

COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "rrcc --help": [sys.executable, "-m", "rrcc", "--help"],
    "rrcc tasks": [sys.executable, "-m", "rrcc", "tasks"],
    "rrcc train --help": [sys.executable, "-m", "rrcc", "train", "--help"],
    "rrcc demo arm3 --decisions 1": [sys.executable, "-m", "rrcc", "demo", "arm3", "--decisions", "1"],
}


def wall_seconds(argv: list[str], checkout: str) -> float:
    """One run's wall time, with the rrcc package of ``checkout`` (run from an empty folder, so
    that ``python -m`` does not take the package of the current folder instead)."""
    env = {**os.environ, "PYTHONPATH": checkout}
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as empty:
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True, env=env, cwd=empty)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=7, help="interleaved rounds (default: 7)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    parser.add_argument("--against", metavar="CHECKOUT", help="also time an other checkout's rrcc, interleaved")
    args = parser.parse_args()
    runs = {name: (argv, HERE) for name, argv in COMMANDS.items()}
    if args.against:
        runs.update(
            {f"{name} [{args.against}]": (argv, args.against) for name, argv in COMMANDS.items() if "rrcc" in name}
        )
    for argv, checkout in runs.values():  # warm the file cache and numba's cache once
        wall_seconds(argv, checkout)
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(args.repeats):
        for name, (argv, checkout) in runs.items():
            times[name].append(wall_seconds(argv, checkout))
    bare = times["python -c pass"]
    rows = []
    for name, seconds in times.items():
        excess = [s - b for s, b in zip(seconds, bare)]
        rows.append({"command": name, "median_s": statistics.median(seconds), "excess_s": statistics.median(excess)})
    print(f"{'command':48s} {'median s':>9s} {'over python':>12s}   ({args.repeats} interleaved rounds)")
    for r in rows:
        print(f"{r['command']:48s} {r['median_s']:9.3f} {r['excess_s']:12.3f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"repeats": args.repeats, "against": args.against, "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
