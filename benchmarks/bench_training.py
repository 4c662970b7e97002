"""The whole training loop on one core: decisions/s, the agent's share, and what
rerun logging at its default setting costs; or this code against a git revision.

    python benchmarks/bench_training.py --task arm8 --decisions 20000 --repeats 3 --json out.json
    python benchmarks/bench_training.py --compare efa9516 --decisions 20000 --repeats 3 --json out.json

Each repeat trains one seed in this process (``rrcc.runs.train.train_seed``), once
without a recording and once with ``--rerun`` at the default episode filter,
alternating so that both see the same machine load; the table gives medians and
the ratio of the medians.

With ``--compare REV`` the revision is checked out beside this one (``git worktree
add``) and installed into a temporary venv that shares this environment's
packages (the same numpy, MuJoCo and numba: only rrcc differs; pip's cache
builds it). Both train the same seed with ``rrcc train`` in their own processes,
interleaved, alternating which goes first, after a warm-up run each (numba's
compile); decisions/s is each run's own loop rate (``result.json``). Pin the
whole benchmark to one core with ``taskset -c 1 python ...`` to compare on one.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import site
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from rrcc.runs import train
from rrcc.runs.folder import load_spec, write_settings
from rrcc.runs.options import RunOptions


def _one(task: str, decisions: int, seed: int, rerun: bool, every: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        options = RunOptions(
            task=task,
            out=tmp,
            decisions=decisions,
            seeds=(seed,),
            eval_episodes=0,
            checkpoint_every=decisions,
            rerun="bench.rrd" if rerun else None,
            rerun_every=every,
        )
        write_settings(options, load_spec(options))  # a run folder, as rrcc train makes it
        start = time.perf_counter()
        result = train.train_seed(options, seed)
        wall = time.perf_counter() - start
        rrd = Path(tmp) / f"seed_{seed}" / "bench.rrd"
        size = rrd.stat().st_size if rrd.exists() else 0
    return {
        "loop_decisions_per_second": result["decisions_per_second"],
        "agent_share": result["agent_share"],
        "wall_seconds": wall,
        "rrd_bytes": size,
    }


_TRAIN = "import sys; from rrcc.cli import main; sys.exit(main(sys.argv[1:]))"
_REPO = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def installed(rev: str) -> Iterator[str]:
    """A Python interpreter with git revision ``rev`` of rrcc installed (a temporary
    venv sharing this environment's packages), removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="rrcc-compare-") as tmp:
        src, venv = Path(tmp) / "src", Path(tmp) / "venv"
        subprocess.run(["git", "-C", str(_REPO), "worktree", "add", "--detach", "--quiet", str(src), rev], check=True)
        try:
            subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
            python = str(venv / "bin" / "python")
            packages = subprocess.run(
                [python, "-c", "import site; print(site.getsitepackages()[0])"],
                check=True,
                capture_output=True,
                text=True,
            ).stdout.strip()
            # This environment's packages after the venv's own (where the revision's rrcc goes).
            Path(packages, "_shared_environment.pth").write_text(site.getsitepackages()[0] + "\n")
            subprocess.run(
                [sys.executable, "-m", "pip", "--python", python, "install", "--quiet", "--no-deps", str(src)],
                check=True,
            )
            yield python
        finally:
            subprocess.run(["git", "-C", str(_REPO), "worktree", "remove", "--force", str(src)], check=False)


def _train(python: str, task: str, decisions: int, seed: int) -> dict:
    """Train one seed with ``rrcc train`` under ``python``; its loop rate and wall time."""
    with tempfile.TemporaryDirectory() as tmp:  # also the working folder: no checkout on sys.path
        argv = [
            python,
            "-c",
            _TRAIN,
            "train",
            task,
            "--out",
            str(Path(tmp) / "run"),
            "--seeds",
            f"{seed},",
            "--workers",
            "1",
            "--decisions",
            str(decisions),
            "--eval-episodes",
            "0",
            "--checkpoint-every",
            str(decisions),
        ]
        start = time.perf_counter()
        subprocess.run(argv, cwd=tmp, check=True, capture_output=True, env={**os.environ, "PYTHONPATH": ""})
        wall = time.perf_counter() - start
        result = json.loads((Path(tmp) / "run" / f"seed_{seed}" / "result.json").read_text())
    return {"decisions_per_second": result["decisions_per_second"], "wall_seconds": wall}


def compare(args) -> dict:
    """This code against revision ``args.compare``: the same seed, interleaved."""
    with installed(args.compare) as old:
        sides = {"current": sys.executable, args.compare: old}
        for python in sides.values():
            _train(python, args.task, 500, 0)  # numba's compile and cache, the imports
        runs = {name: [] for name in sides}
        for r in range(args.repeats):
            order = list(sides) if r % 2 == 0 else list(sides)[::-1]
            for name in order:
                runs[name].append(_train(sides[name], args.task, args.decisions, args.seed))
    rates = {name: statistics.median(run["decisions_per_second"] for run in rows) for name, rows in runs.items()}
    pairs = [  # each repeat's two runs, made one after the other
        mine["decisions_per_second"] / theirs["decisions_per_second"]
        for mine, theirs in zip(runs["current"], runs[args.compare])
    ]
    figures = {
        "task": args.task,
        "decisions": args.decisions,
        "repeats": args.repeats,
        "seed": args.seed,
        "revision": args.compare,
        "decisions_per_second": rates,
        "ratio": rates["current"] / rates[args.compare],
        "pair_ratios": pairs,
        "pair_ratio_median": statistics.median(pairs),
        "runs": runs,
    }
    print(
        f"{args.task}, seed {args.seed}, {args.decisions} decisions of training per run, medians of "
        f"{args.repeats} interleaved runs"
    )
    print(f"{'code':20s}{'decisions/s':>12s}")
    for name, rate in rates.items():
        print(f"{name:20s}{rate:12.0f}")
    print(f"current / {args.compare}: {figures['ratio']:.2f}x")
    print(
        f"each repeat's pair of runs: {', '.join(f'{r:.2f}x' for r in pairs)} "
        f"(median {figures['pair_ratio_median']:.2f}x)"
    )
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="arm8")
    parser.add_argument("--decisions", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rerun-every", type=int, default=50, help="the recorder's episode filter")
    parser.add_argument("--compare", metavar="REV", help="compare with this git revision (see above)")
    parser.add_argument("--seed", type=int, default=0, help="the seed trained by --compare (default 0)")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args()
    if args.compare:
        figures = compare(args)
        if args.json:
            args.json.write_text(json.dumps(figures, indent=1) + "\n")
        return

    _one(args.task, 500, 0, False, args.rerun_every)  # warm numba's cache and the imports
    plain, logged = [], []
    for r in range(args.repeats):
        plain.append(_one(args.task, args.decisions, r, False, args.rerun_every))
        logged.append(_one(args.task, args.decisions, r, True, args.rerun_every))

    def med(rows, key):
        return statistics.median(row[key] for row in rows)

    figures = {
        "task": args.task,
        "decisions": args.decisions,
        "repeats": args.repeats,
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
    print(
        f"{'with rerun, every ' + str(args.rerun_every) + 'th episode':34s}"
        f"{figures['decisions_per_second_logged']:12.0f}{med(logged, 'agent_share'):13.1%}"
    )
    print(
        f"logging slows training by {figures['logging_slowdown']:+.1%}; "
        f"recording {figures['rrd_bytes_per_1k_decisions'] / 1024:.1f} KiB per 1k decisions"
    )
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1) + "\n")


if __name__ == "__main__":
    main()
