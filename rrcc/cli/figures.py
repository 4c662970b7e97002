"""Commands that draw or open what runs wrote: ``compare``, ``plot-q``, ``plot-path`` and ``review``."""

from __future__ import annotations

import argparse
from pathlib import Path

from rrcc.cli.common import check_args
from rrcc.env import taskfile
from rrcc.runs.checkpoint import open_checkpoint
from rrcc.runs.loop import DecisionCollector, evaluate
from rrcc.runs.records import read_summary
from rrcc.view import pathplot, plots, recording


def compare_command(args: argparse.Namespace) -> None:
    found = []
    for i, folder in enumerate(args.runs):
        path = Path(folder) / "summary.json"
        if not path.exists():
            raise FileNotFoundError(f"{folder}: no summary.json (has the run finished?)")
        summary = read_summary(path)
        label = (
            args.labels[i] if args.labels and i < len(args.labels) else f"{summary['task']} {summary['coding']} coding"
        )
        found.append((label, summary))
    plots.learning_curves(found, args.out)
    print(f"wrote {args.out}")


def plot_q_command(args: argparse.Namespace) -> None:
    spec, agent, _ = open_checkpoint(args.checkpoint)
    i, j = (d - 1 for d in args.dims)
    for d in (i, j):
        if not 0 <= d < spec.action.ndim:
            raise ValueError(f"option --dims: expected components 1..{spec.action.ndim}, found {d + 1}")
    state = spec.initial_qpos[spec.state_qpos]
    values, centres = plots.q_grid(agent, spec, state, (i, j))
    plots.q_landscape(
        values,
        centres,
        (spec.action.names[i], spec.action.names[j]),
        args.out,
        title=f"{spec.name}: Q in the initial state ({agent.config.coding} coding)",
    )
    print(f"wrote {args.out}")


def plot_path_command(args: argparse.Namespace) -> None:
    check_args(args)
    source = Path(args.source)
    if source.suffix == ".rrd":
        path = recording.read_recording(_segments(source)[-1]).episode_path()  # a resumed run's last segment
        spec = taskfile.load(path.task_file if Path(path.task_file).is_file() else path.task)
        qpos, marks = path.qpos, path.decision_rows
        title = f"{spec.name} seed {path.seed}, {path.track} episode: {len(marks) - 1} decisions ({path.outcome})"
    else:
        spec, agent, options = open_checkpoint(args.source)
        collector = DecisionCollector()
        result = evaluate(agent, spec, temperature=0.0, cap=args.cap or options.eval_cap, logger=collector)
        qpos, marks = pathplot.trajectory_of(collector.decisions)
        outcome = f"goal in {result['length']}" if result["reached"] else f"no goal after {len(result['path'])}"
        title = f"{spec.name}: greedy path, {outcome} decisions"
    drawn = pathplot.plot_path(spec, qpos, args.out, decision_rows=marks, title=title, view=args.view)
    print(f"wrote {args.out} ({drawn.view} view)")


def review_command(args: argparse.Namespace) -> None:
    recording.review([s for p in args.paths for s in _segments(Path(p))], spawn=not args.wait)


def _segments(path: Path) -> list[Path]:
    """A recording and the segments a resumed run added beside it (NAME.rrd, NAME.1.rrd,
    ...); a run folder or anything else as it is."""
    if path.suffix != ".rrd" or not path.is_file():
        return [path]
    found = [path]
    while (segment := path.with_name(f"{path.stem}.{len(found)}.rrd")).is_file():
        found.append(segment)
    return found
