"""What rerun logging costs a decision loop: arm8, random targets, kinematic motion.

Times the same seeded loop (the environment only, no agent: the worst case for the
relative overhead, since training adds the agent's time per decision) three ways:
without a Recorder, with one at the default setting (every 50th episode and its
decisions), and with every episode logged. Reports seconds per 1k decisions, the
overhead relative to the bare loop, and the .rrd size per 1k decisions logged.

    python benchmarks/bench_recording.py --decisions 20000 --repeats 3 --json out.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import rrcc
from rrcc.view.recording import Recorder


def run_loop(decisions: int, *, seed: int, recorder: Recorder | None) -> dict:
    """The seeded random-target loop; its wall time and how many decisions were logged."""
    env = rrcc.load("arm8")
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    targets = rng.uniform(spec.minimum, spec.maximum, size=(decisions, spec.shape[0]))
    env.reset()
    episode = step_in_episode = logged = 0
    start = time.perf_counter()
    for i in range(decisions):
        timestep = env.step(targets[i])
        if recorder is not None:
            if recorder.wants_episode(episode):
                logged += 1
            recorder.log_decision(
                seed=seed,
                episode=episode,
                decision=i,
                step_in_episode=step_in_episode,
                record=env.last_decision,
                q=0.0,
                td=0.0,
            )
            if (i + 1) % 100 == 0:
                recorder.log_curve(seed=seed, decision=i + 1, reward_100=0.0)
        step_in_episode += 1
        if timestep.last():
            env.reset()
            episode += 1
            step_in_episode = 0
    if recorder is not None:
        recorder.close()
    return {"seconds": time.perf_counter() - start, "logged": logged, "episodes": episode + 1}


def measure(decisions: int, repeats: int, seed: int, folder: Path) -> dict:
    settings = {"none": None, "default (every 50th episode)": {}, "every episode": {"episodes_every": 1}}
    results: dict[str, dict] = {}
    for _ in range(repeats):  # interleaved, so that drifting machine load hits every setting alike
        for name, kwargs in settings.items():
            path = folder / f"{len(results.get(name, {}).get('runs', []))}_{name.split()[0]}.rrd"
            recorder = None if kwargs is None else Recorder(rrcc.env.taskfile.load("arm8"), path, **kwargs)
            run = run_loop(decisions, seed=seed, recorder=recorder)
            run["bytes"] = path.stat().st_size if recorder is not None else 0
            results.setdefault(name, {"runs": []})["runs"].append(run)
    base = statistics.median(r["seconds"] for r in results["none"]["runs"])
    report = {
        "task": "arm8",
        "motion": "kinematic",
        "decisions": decisions,
        "repeats": repeats,
        "python": sys.version.split()[0],
        "settings": {},
    }
    for name, entry in results.items():
        runs = entry["runs"]
        seconds = statistics.median(r["seconds"] for r in runs)
        logged = runs[0]["logged"]
        size = statistics.median(r["bytes"] for r in runs)
        report["settings"][name] = {
            "seconds_per_1k_decisions": 1000 * seconds / decisions,
            "overhead": seconds / base - 1.0,
            "decisions_logged": logged,
            "episodes": runs[0]["episodes"],
            "rrd_bytes": size,
            "rrd_bytes_per_1k_logged": 1000 * size / logged if logged else None,
            "logging_ms_per_logged_decision": 1000 * (seconds - base) / logged if logged else None,
        }
    return report


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="also write the report here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        report = measure(args.decisions, args.repeats, args.seed, Path(folder))
    print(f"arm8, random targets, kinematic motion, {args.decisions} decisions, median of {args.repeats}")
    for name, row in report["settings"].items():
        size = row["rrd_bytes_per_1k_logged"]
        print(
            f"  {name:30s} {row['seconds_per_1k_decisions']:7.3f} s/1k decisions  overhead {row['overhead']:+7.1%}"
            f"  logged {row['decisions_logged']:6d}" + (f"  {size / 1e6:6.2f} MB per 1k logged" if size else "")
        )
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
