"""How a sweep scales on this machine: units per minute with 1 and 2 local worker
processes, and on a local Ray cluster with 1 and 2 CPUs.

    python benchmarks/bench_sweep.py --task rod_maze --units 8 --decisions 3000 --json out.json

Each configuration runs the same sweep (``--units`` seeds of one cell) into a fresh
folder through ``rrcc.runs.sweep.run``; units/minute is over the sweep's own time, Ray's
start-up (timed apart, once per cluster) excluded. Every configuration must give the
same curves as the first (checked), so the figures compare equal work.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from rrcc.runs import executors
from rrcc.runs import sweep as sweeps


def _sweep_file(folder: Path, task: str, units: int, decisions: int) -> Path:
    path = folder / "bench.toml"
    path.write_text(
        f'[sweep]\ntask = "{task}"\nseeds = {units}\ndecisions = {decisions}\n'
        f"checkpoint_every = {max(decisions // 4, 1)}\neval_episodes = 2\n"
    )
    return path


def _curves(out: Path) -> dict[str, list]:
    return {str(p.relative_to(out)): json.loads(p.read_text())["curve"] for p in sorted(out.glob("*/*/*/result.json"))}


def _timed(sweep: sweeps.Sweep, out: Path, executor) -> float:
    start = time.perf_counter()
    outcome = sweeps.run(sweep, out, executor)
    assert outcome["ran"] == len(sweep.units(out)), outcome
    return time.perf_counter() - start


def _ray_runs(sweep: sweeps.Sweep, tmp: Path, cpus: int) -> tuple[float, float]:
    import ray

    start = time.perf_counter()
    ray.init(address="local", num_cpus=cpus, include_dashboard=False, log_to_driver=False)
    startup = time.perf_counter() - start
    try:
        seconds = _timed(sweep, tmp / f"ray{cpus}", executors.RayCluster("local"))
    finally:
        ray.shutdown()
    return startup, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="rod_maze")
    parser.add_argument("--units", type=int, default=8, help="units (seeds of one cell) per sweep")
    parser.add_argument("--decisions", type=int, default=3000, help="decisions per unit")
    parser.add_argument("--no-ray", action="store_true", help="the local pool only")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        sweep = sweeps.load(_sweep_file(tmp, args.task, args.units, args.decisions))
        for workers in (1, 2):
            seconds = _timed(sweep, tmp / f"local{workers}", executors.LocalPool(workers))
            rows.append({"executor": "local pool", "workers": workers, "startup_seconds": 0.0, "seconds": seconds})
        if not args.no_ray:
            for cpus in (1, 2):
                startup, seconds = _ray_runs(sweep, tmp, cpus)
                rows.append(
                    {"executor": "ray (local)", "workers": cpus, "startup_seconds": startup, "seconds": seconds}
                )
        reference = _curves(tmp / "local1")
        for row in rows:
            folder = tmp / (f"local{row['workers']}" if row["executor"] == "local pool" else f"ray{row['workers']}")
            row["same_curves"] = _curves(folder) == reference
            row["units_per_minute"] = 60 * args.units / row["seconds"]
    load = os.getloadavg()[0]
    print(
        f"{args.units} units of {args.task}, {args.decisions} decisions each; load average at the end {load:.1f} "
        f"on {os.cpu_count()} cores"
    )
    print("| executor | workers | units/minute | sweep seconds | start-up seconds | same curves |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['executor']} | {r['workers']} | {r['units_per_minute']:.1f} | {r['seconds']:.1f} "
            f"| {r['startup_seconds']:.1f} | {r['same_curves']} |"
        )
    if args.json:
        figures = {
            "task": args.task,
            "units": args.units,
            "decisions": args.decisions,
            "load_average": load,
            "cores": os.cpu_count(),
            "rows": rows,
        }
        args.json.write_text(json.dumps(figures, indent=1) + "\n")


if __name__ == "__main__":
    main()
