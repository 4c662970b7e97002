"""Commands that draw or open what runs wrote: ``compare``, ``plot-q``, ``plot-path`` and ``review``."""

from __future__ import annotations

import argparse
import sys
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


def review_command(args: argparse.Namespace) -> int:
    for name in ("port", "web_port"):
        value = getattr(args, name)
        if value is not None and not 0 < value < 65536:
            raise ValueError(f"option --{name.replace('_', '-')}: expected a port from 1 to 65535, found {value}")
    runs = _labelled([_review_run(Path(p)) for p in args.paths])
    if args.screenshot:
        mode = "screenshot"
    elif args.serve:
        mode = "serve"
    elif args.web or recording.no_display():
        mode = "web"
        if not args.web:
            print("rrcc review: no display here: serving rerun's web viewer instead (--web)", file=sys.stderr)
    else:
        mode = "native"
    shot = Path(args.screenshot) if args.screenshot else None
    recording.review(runs, mode=mode, bind=args.bind, port=args.port, web_port=args.web_port, screenshot=shot)
    return 0


def _review_run(path: Path) -> recording.Run:
    """A review argument's recordings: a file with its segments, or every recording in a folder
    (a run folder or a seed folder), each with its segments."""
    if path.is_file():
        return recording.Run(path.parent.name, [_segments(path)])
    found = sorted(path.rglob("*.rrd")) if path.is_dir() else []
    firsts = [f for f in found if not _is_segment(f)]
    if not firsts:
        raise FileNotFoundError(f"{path}: no rerun recording (.rrd) there")
    return recording.Run(path.resolve().name, [_segments(f) for f in firsts])


def _labelled(runs: list[recording.Run]) -> list[recording.Run]:
    """The runs, a label that another run already has numbered (arm3, arm3 (2), ...)."""
    seen: dict[str, int] = {}
    out = []
    for run in runs:
        seen[run.label] = seen.get(run.label, 0) + 1
        label = run.label if seen[run.label] == 1 else f"{run.label} ({seen[run.label]})"
        out.append(recording.Run(label, run.recordings))
    return out


def _is_segment(path: Path) -> bool:
    """Whether a recording is a resumed run's later segment (NAME.k.rrd beside NAME.rrd)."""
    stem, _, k = path.stem.rpartition(".")
    return bool(stem) and k.isdigit() and path.with_name(f"{stem}.rrd").is_file()


def _segments(path: Path) -> list[Path]:
    """A recording and the segments a resumed run added beside it (NAME.rrd, NAME.1.rrd,
    ...); a run folder or anything else as it is."""
    if path.suffix != ".rrd" or not path.is_file():
        return [path]
    found = [path]
    while (segment := path.with_name(f"{path.stem}.{len(found)}.rrd")).is_file():
        found.append(segment)
    return found
