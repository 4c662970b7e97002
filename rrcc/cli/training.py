"""Commands that train and evaluate: ``train``, ``eval``, ``sweep`` and ``sweep-plot``."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from rrcc import config, schema
from rrcc.cli.common import check_args, xy
from rrcc.runs import executors, train
from rrcc.runs import sweep as sweeps
from rrcc.runs.checkpoint import open_checkpoint
from rrcc.runs.folder import saved_options, started_seeds
from rrcc.runs.loop import evaluate
from rrcc.runs.names import CURVE_PNG, SUMMARY
from rrcc.runs.options import RunOptions, task_argument
from rrcc.view.recording import Recorder, grpc_url, own_viewer


def train_command(args: argparse.Namespace) -> int:
    given = schema.given_flags(args, RunOptions, prefix="run_", what="option")
    overrides = schema.given_flags(args, config.AgentConfig, prefix="agent_", what="agent setting")
    if overrides:
        given["agent"] = overrides
    task = task_argument(args.task)
    options = RunOptions(task=task, **given)
    if args.resume:
        saved = saved_options(options.folder)
        if saved.task != task:
            raise ValueError(
                f"--resume: the run in {options.folder} trained task {saved.task!r} "
                f"({options.folder / 'settings.json'}), found {task!r}"
            )
        options = dataclasses.replace(saved, **given)
        _say_seeds(options)
    if options.rerun_viewer is not None:
        address = grpc_url(options.rerun_viewer, what="option --rerun-viewer")
        options = dataclasses.replace(options, rerun_viewer=address)
    own = options.rerun_spawn and options.rerun_viewer is None  # one viewer of rrcc's own for every seed
    with own_viewer() if own else contextlib.nullcontext(options.rerun_viewer) as address:
        options = dataclasses.replace(options, rerun_viewer=address)
        summary = train.run(options, workers=args.workers, resume=args.resume, progress=_Progress(), warn=_loud)
    out = options.folder
    if "interrupted" in summary:
        print(
            f"interrupted; checkpoints are in {out}. Continue with: rrcc train {args.task} --out {out} --resume",
            file=sys.stderr,
        )
        return 130
    _print_summary(summary, out)
    return 0


def _say_seeds(options: RunOptions) -> None:
    """On ``--resume --seeds``: which seeds start, and which stay as they are, out of this summary."""
    started = started_seeds(options.folder)
    added = [s for s in options.seeds if s not in started]
    left = [s for s in started if s not in options.seeds]
    if added:
        note = f"rrcc: note: seeds {added} are new to the run in {options.folder}: they start from decision 0"
        print(note, file=sys.stderr)
    if left:
        print(
            f"rrcc: note: seeds {left} of the run in {options.folder} are not in --seeds: their folders stay "
            "as they are, out of this summary (name them again to continue them)",
            file=sys.stderr,
        )


def _loud(line: str) -> None:
    print(f"rrcc: {line}", file=sys.stderr, flush=True)


class _Progress:
    """Progress of the seeds: a live line on a terminal, a few lines per seed otherwise."""

    def __init__(self):
        self._tty = sys.stderr.isatty()
        self._latest: dict[int, dict] = {}
        self._quarters: dict[int, int] = {}

    def __call__(self, report: dict) -> None:
        seed = report["seed"]
        self._latest[seed] = report
        if self._tty:
            line = "  ".join(_short(r) for r in sorted(self._latest.values(), key=lambda r: r["seed"]))
            print("\r" + line[:200].ljust(120), end="", file=sys.stderr, flush=True)
            if all(r.get("evaluated", 0) == r.get("rollouts", -1) for r in self._latest.values()):
                print(file=sys.stderr)
            return
        if "rollouts" in report:  # the end-of-training evaluation: its start, half-way and its end
            if report["evaluated"] in (1, report["rollouts"] // 2, report["rollouts"]):
                print(f"seed {seed}: evaluated {report['evaluated']}/{report['rollouts']} rollouts", file=sys.stderr)
            return
        quarter = 4 * report["done"] // report["total"]
        if quarter > self._quarters.get(seed, 0):
            self._quarters[seed] = quarter
            print(
                f"seed {seed}: {report['done']}/{report['total']} decisions, {report['goals']} goals, "
                f"reward/100 {report['reward_100']:.1f}, {report['decisions_per_second']:.0f} decisions/s",
                file=sys.stderr,
                flush=True,
            )


def _short(r: dict) -> str:
    if "rollouts" in r:
        return f"s{r['seed']} eval {r['evaluated']}/{r['rollouts']}"
    return (
        f"s{r['seed']} {100 * r['done'] // r['total']:3d}% goals {r['goals']} "
        f"r100 {r['reward_100']:.0f} {r['decisions_per_second']:.0f}/s"
    )


def _print_summary(summary: dict, out: Path) -> None:
    title = summary.get("description") or summary["task"]
    print(f"{title} ({summary['coding']} coding), {summary['decisions']} decisions per seed:")
    for r in summary["seeds"]:
        length, rate = r["greedy_path_length"], r["greedy_reach_rate"]
        goals = "no goal" if r["first_goal"] is None else f"{r['goals']} goals, the first at decision {r['first_goal']}"
        greedy = (
            f"greedy path {length:g} decisions ({rate:.0%} of greedy rollouts reach the goal)"
            if length is not None
            else f"greedy policy short of the goal (only {rate:.0%} of greedy rollouts reach it)"
        )
        reward = r["curve"][-1] if r["curve"] else 0
        print(
            f"  seed {r['seed']}: {goals}, final reward/100 {reward:.0f}, {greedy}, "
            f"{r['decisions_per_second']:.0f} decisions/s"
        )
    print(
        f"greedy reached the goal in {summary['greedy_reached']}/{len(summary['seeds'])} seeds"
        + (f", median path {summary['greedy_median_length']:g}" if summary["greedy_median_length"] else "")
    )
    print(f"written to {out}/ ({SUMMARY}, {CURVE_PNG}, seed_*/)")


def eval_command(args: argparse.Namespace) -> int:
    check_args(args)
    spec, agent, options = open_checkpoint(args.checkpoint)
    recorder = None
    if args.rerun or args.rerun_spawn:
        recorder = Recorder(spec, args.rerun, spawn=args.rerun_spawn, recording_name=f"{spec.name} evaluation")
    try:
        result = evaluate(
            agent, spec, temperature=args.temperature, cap=args.cap or options.eval_cap, seed=args.seed, logger=recorder
        )
    finally:
        if recorder is not None:
            recorder.close()
    names = spec.action.names
    for i, step in enumerate(result["path"], start=1):
        targets = ", ".join(f"{n}={v:+.3f}" for n, v in zip(names, step["targets"]))
        print(f"{i:3d}  {step['outcome']:9s} tip {xy(np.array(step['tip']))}  Q {step['q']:.3f}  {targets}")
    if result["reached"]:
        print(f"path length: {result['length']} decisions")
    else:
        print(f"path length: not reached after {len(result['path'])} decisions")
    return 0


def sweep_command(args: argparse.Namespace) -> int:
    sweep = sweeps.load(args.file)
    out = Path(args.out) if args.out else Path("runs") / Path(args.file).stem
    if args.ray:
        executor = executors.RayCluster(args.ray, retries=args.retries, cpus=args.workers)
    else:
        executor = executors.LocalPool(args.workers)
    outcome = sweeps.run(sweep, out, executor, progress=_SweepProgress())
    if outcome["interrupted"]:
        print(
            f"interrupted: {len(outcome['interrupted'])} units stopped at their checkpoints. "
            f"Continue with the same command: rrcc sweep {args.file} --out {out}",
            file=sys.stderr,
        )
        return 130
    print((Path(outcome["out"]) / sweeps.RESULTS_MD).read_text(), end="")
    print(
        f"{outcome['ran']} units trained, {outcome['skipped']} were already finished; "
        f"written to {out}/ ({sweeps.RESULTS_CSV}, {sweeps.RESULTS_MD}, <cell>/seed_<n>/)"
    )
    return 0


class _SweepProgress:
    """The sweep's progress: a live line on a terminal; otherwise a line when a unit ends
    and at most every 30 s."""

    def __init__(self):
        self._tty = sys.stderr.isatty()
        self._last = 0.0

    def __call__(self, report: dict, status: sweeps.Status) -> None:
        if self._tty:
            print("\r" + status.line()[:200].ljust(120), end="", file=sys.stderr, flush=True)
            return
        now = time.monotonic()
        if report.get("event") == "end" or now - self._last > 30:
            self._last = now
            print(status.line(), file=sys.stderr, flush=True)


def sweep_plot_command(args: argparse.Namespace) -> None:
    out = args.out or str(Path(args.folder) / f"sweep_{args.y}_{args.x}.png")
    sweeps.plot(args.folder, args.x, args.y, out)
    print(f"wrote {out}")
