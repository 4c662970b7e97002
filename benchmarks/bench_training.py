"""The whole training loop on one core: decisions/s, the agent's share, and what
rerun logging at its default setting costs.

    python benchmarks/bench_training.py --task arm8 --decisions 20000 --repeats 3 --json out.json

Each repeat trains one seed in this process (``rrcc.train.train_seed``), once
without a recording and once with ``--rerun`` at the default episode filter,
alternating so that both see the same machine load; the table gives medians and
the ratio of the medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from rrcc import runs, train


def _one(task: str, decisions: int, seed: int, rerun: bool, every: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        options = runs.RunOptions(task=task, out=tmp, decisions=decisions, seeds=(seed,),
                                   eval_episodes=0, checkpoint_every=decisions,
                                   rerun="bench.rrd" if rerun else None, rerun_every=every)
        start = time.perf_counter()
        result = train.train_seed(options, seed)
        wall = time.perf_counter() - start
        rrd = Path(tmp) / f"seed_{seed}" / "bench.rrd"
        size = rrd.stat().st_size if rrd.exists() else 0
    return {"loop_decisions_per_second": result["decisions_per_second"], "agent_share": result["agent_share"],
            "wall_seconds": wall, "rrd_bytes": size}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="arm8")
    parser.add_argument("--decisions", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rerun-every", type=int, default=50, help="the recorder's episode filter")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args()

    _one(args.task, 500, 0, False, args.rerun_every)  # warm numba's cache and the imports
    plain, logged = [], []
    for r in range(args.repeats):
        plain.append(_one(args.task, args.decisions, r, False, args.rerun_every))
        logged.append(_one(args.task, args.decisions, r, True, args.rerun_every))

    def med(rows, key):
        return statistics.median(row[key] for row in rows)

    figures = {
        "task": args.task, "decisions": args.decisions, "repeats": args.repeats,
        "rerun_every": args.rerun_every,
        "decisions_per_second": med(plain, "loop_decisions_per_second"),
        "agent_share": med(plain, "agent_share"),
        "decisions_per_second_logged": med(logged, "loop_decisions_per_second"),
        "logging_slowdown": med(plain, "loop_decisions_per_second") / med(logged, "loop_decisions_per_second") - 1,
        "rrd_bytes_per_1k_decisions": med(logged, "rrd_bytes") * 1000 / args.decisions,
        "runs": {"plain": plain, "logged": logged},
    }
    print(f"{args.task}, {args.decisions} decisions of training per repeat, medians of {args.repeats}, one core")
    print(f"{'':34s}{'decisions/s':>12s}{'agent share':>13s}")
    print(f"{'training loop':34s}{figures['decisions_per_second']:12.0f}{figures['agent_share']:13.1%}")
    print(f"{'with rerun, every ' + str(args.rerun_every) + 'th episode':34s}"
          f"{figures['decisions_per_second_logged']:12.0f}{med(logged, 'agent_share'):13.1%}")
    print(f"logging slows training by {figures['logging_slowdown']:+.1%}; "
          f"recording {figures['rrd_bytes_per_1k_decisions'] / 1024:.1f} KiB per 1k decisions")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1) + "\n")


if __name__ == "__main__":
    main()
