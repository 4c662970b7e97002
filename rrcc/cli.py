"""The ``rrcc`` command line: ``rrcc COMMAND --help`` says what each does."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
import warnings
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rrcc import (
    check,
    config,
    executors,
    mjcf,
    pathplot,
    plots,
    recording,
    render,
    resources,
    runs,
    settings,
    taskfile,
    train,
)
from rrcc import sweep as sweeps
from rrcc.decisions import DecisionEnvironment
from rrcc.loop import DecisionCollector, evaluate
from rrcc.recording import Recorder
from rrcc.runs import RunOptions
from rrcc.storage import RunError


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``rrcc`` command; the exit status (0 on success, 2 on bad input)."""
    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_help()
        return 2
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _note  # rrcc's own warnings read as notes, not as Python's source lines
            return int(args.run(args) or 0)
    except (ValueError, FileNotFoundError) as err:  # bad input: a task file, a flag, a run folder
        print(f"rrcc {args.command}: error: {err}", file=sys.stderr)
        return 2
    except RunError as err:  # a run that could not go on: what happened and what was kept
        print(f"rrcc {args.command}: error: {err}", file=sys.stderr)
        return 1
    except OSError as err:  # the machine: a folder that cannot be written, a device error
        print(f"rrcc {args.command}: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # outside training's own handling (which checkpoints first)
        print(f"rrcc {args.command}: interrupted", file=sys.stderr)
        return 130


def _note(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"rrcc: note: {message}", file=file or sys.stderr)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rrcc", description=__doc__)
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    make_arm = commands.add_parser("make-arm", help="print the MJCF of a planar N-link arm")
    make_arm.add_argument("--links", type=int, required=True, help="number of links (>= 2)")
    make_arm.set_defaults(run=_make_arm)

    make_rod = commands.add_parser("make-rod", help="print the MJCF of the rod in the maze")
    make_rod.set_defaults(run=lambda args: print(mjcf.make_rod_maze(), end=""))

    tasks = commands.add_parser("tasks", help="list the bundled tasks")
    tasks.set_defaults(run=_tasks)

    demo = commands.add_parser("demo", help="roll out uniformly random decisions and print what happened")
    demo.add_argument("task", help="a bundled task name or a task file path")
    demo.add_argument("--decisions", type=int, default=20)
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument(
        "--motion", choices=settings.choices(config.Motion, "mode"), help="override the task file's [motion] mode"
    )
    demo.set_defaults(run=_demo)

    _add_check(commands)

    render_parser = commands.add_parser("render", help="draw a task's scene at its initial pose (no display needed)")
    render_parser.add_argument("task", help="a bundled task name or a task file path")
    render_parser.add_argument("--out", default="scene.png", help="the PNG to write")
    render_parser.add_argument(
        "--path",
        metavar="CHECKPOINT",
        help="also draw where each decision of this checkpoint's greedy path ends (a run folder, a seed folder "
        "or a checkpoint file of a run of TASK)",
    )
    render_parser.add_argument("--seed", type=int, default=0, help="the greedy rollout's seed (with --path)")
    render_parser.set_defaults(run=_render)

    _add_train(commands)
    _add_eval(commands)
    _add_sweep(commands)

    _add_plots(commands)

    review = commands.add_parser("review", help="open a run's rerun recordings in the viewer")
    review.add_argument("paths", nargs="+", help="run folders or .rrd files")
    review.add_argument("--wait", action="store_true", help="keep the viewer in the foreground")
    review.set_defaults(run=_review)
    return parser


def _add_plots(commands) -> None:
    compare = commands.add_parser("compare", help="overlay the learning curves of several runs")
    compare.add_argument("runs", nargs="+", help="run folders (each with a summary.json)")
    compare.add_argument("--out", default="compare.png", help="the PNG to write")
    compare.add_argument("--labels", nargs="*", help="one label per run (default: task and coding)")
    compare.set_defaults(run=_compare)

    plot_q = commands.add_parser("plot-q", help="draw the learned Q over two action components (Fig. 12)")
    plot_q.add_argument("checkpoint", help="a run folder, a seed folder or a checkpoint.npz")
    plot_q.add_argument(
        "--dims",
        type=int,
        nargs=2,
        default=(1, 5),
        metavar=("I", "J"),
        help="the two action components, counted from 1 (default: 1 5)",
    )
    plot_q.add_argument("--out", default="q.png")
    plot_q.set_defaults(run=_plot_q)

    plot_path = commands.add_parser("plot-path", help="draw a greedy path in the paper's style")
    plot_path.add_argument("source", help="a recording (.rrd) or a run folder / seed folder / checkpoint")
    plot_path.add_argument("--out", default="path.png")
    plot_path.add_argument("--cap", type=int, help="decisions before giving up (default: the run's --eval-cap)")
    plot_path.set_defaults(run=_plot_path)


def _add_check(commands) -> None:
    chk = commands.add_parser(
        "check",
        help="check a task before training it: start, contacts, servos, "
        "reachability, random decisions (exit 1 if it cannot work)",
    )
    chk.add_argument("task", help="a bundled task name or a task file path")
    chk.add_argument("--samples", type=int, default=2000, help="random poses for the reachability sample")
    chk.add_argument("--decisions", type=int, default=200, help="random decisions from the start")
    chk.add_argument("--seed", type=int, default=0)
    chk.add_argument(
        "--motion", choices=settings.choices(config.Motion, "mode"), help="override the task file's [motion] mode"
    )
    chk.set_defaults(run=_check)


def _check(args: argparse.Namespace) -> int:
    for name in ("samples", "decisions"):
        if getattr(args, name) < 1:
            raise ValueError(f"option --{name}: expected an integer >= 1, found {getattr(args, name)}")
    spec = taskfile.load(args.task)
    if args.motion:
        spec = spec.with_motion(mode=args.motion)
    found = check.run(
        spec, DecisionEnvironment(spec, seed=args.seed), samples=args.samples, decisions=args.decisions, seed=args.seed
    )
    print(check.report(spec, found))
    return 1 if any(f.level == "error" for f in found) else 0


def _render(args: argparse.Namespace) -> None:
    if args.path is None:
        views = render.render(taskfile.load(args.task), args.out)
        print(f"wrote {args.out} ({', '.join(views)} view{'s' * (len(views) > 1)})")
        return
    spec, agent, options = runs.open_checkpoint(args.path)
    task = runs.task_argument(args.task)
    if task != options.task:
        raise ValueError(f"--path: the run at {args.path} trained task {options.task!r}, found {task!r}")
    collector = DecisionCollector()
    result = evaluate(agent, spec, temperature=0.0, cap=options.eval_cap, seed=args.seed, logger=collector)
    poses = [d.final_qpos for d in collector.decisions]
    ends = "reaches the goal" if result["reached"] else "does not reach the goal"
    count = f"{len(poses)} decision{'s' * (len(poses) != 1)}"
    title = f"{spec.name}: greedy path, {count}, {ends}\n(blue: where each ends; orange: the start)"
    views = render.render(spec, args.out, poses=poses, title=title)
    print(f"wrote {args.out} ({', '.join(views)} view{'s' * (len(views) > 1)}): {count}, {ends}")


def _add_train(commands) -> None:
    train_parser = commands.add_parser("train", help="train on a task over several seeds, headless")
    train_parser.add_argument("task", help="a bundled task name (see `rrcc tasks`) or a task file path")
    run_group = train_parser.add_argument_group("run options")
    settings.add_flags(run_group, RunOptions, prefix="run_", skip=("task", "agent"))
    run_group.add_argument("--workers", type=int, default=None, help="worker processes (default: the cores)")
    run_group.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its checkpoints, with its settings (a larger --decisions extends it)",
    )
    agent_group = train_parser.add_argument_group("agent settings (override the task file's [agent] table)")
    settings.add_flags(agent_group, config.AgentConfig, prefix="agent_", show_defaults=False)
    train_parser.set_defaults(run=_train)


def _train(args: argparse.Namespace) -> int:
    given = settings.given_flags(args, RunOptions, prefix="run_", what="option")
    overrides = settings.given_flags(args, config.AgentConfig, prefix="agent_", what="agent setting")
    if overrides:
        given["agent"] = overrides
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"option --workers: expected an integer >= 1, found {args.workers}")
    task = runs.task_argument(args.task)
    options = RunOptions(task=task, **given)
    if args.resume:
        saved = runs.saved_options(options.folder)
        if saved.task != task:
            raise ValueError(f"--resume: the run in {options.folder} trained task {saved.task!r}, found {task!r}")
        options = dataclasses.replace(saved, **given)
    summary = train.run(options, workers=args.workers, resume=args.resume, progress=_Progress())
    out = options.folder
    if "interrupted" in summary:
        print(
            f"interrupted; checkpoints are in {out}. Continue with: rrcc train {args.task} --out {out} --resume",
            file=sys.stderr,
        )
        return 130
    _print_summary(summary, out)
    return 0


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
            line = "  ".join(
                f"s{r['seed']} {100 * r['done'] // r['total']:3d}% goals {r['goals']} "
                f"r100 {r['reward_100']:.0f} {r['decisions_per_second']:.0f}/s"
                for r in sorted(self._latest.values(), key=lambda r: r["seed"])
            )
            print("\r" + line[:200].ljust(120), end="", file=sys.stderr, flush=True)
            if all(r["done"] == r["total"] for r in self._latest.values()):
                print(file=sys.stderr)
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


def _print_summary(summary: dict, out: Path) -> None:
    print(f"{summary['task']} ({summary['coding']} coding), {summary['decisions']} decisions per seed:")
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
    print(f"written to {out}/ (summary.json, curve.png, seed_*/)")


def _add_eval(commands) -> None:
    ev = commands.add_parser("eval", help="run the greedy policy of a checkpoint and print its path")
    ev.add_argument("checkpoint", help="a run folder, a seed folder or a checkpoint.npz")
    ev.add_argument("--temperature", type=float, default=0.0, help="0 = greedy (default)")
    ev.add_argument("--cap", type=int, help="decisions before giving up (default: the run's --eval-cap)")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--rerun", metavar="FILE.rrd", help="record the evaluation episode to rerun")
    ev.add_argument("--rerun-spawn", action="store_true", help="also open the rerun viewer")
    ev.set_defaults(run=_eval)


def _check_args(args: argparse.Namespace) -> None:
    """The plain flags of eval, demo and plot-path, checked like a run's options."""
    for name in ("cap", "decisions"):
        value = getattr(args, name, None)
        if value is not None and value < 1:
            raise ValueError(f"option --{name}: expected an integer >= 1, found {value}")
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed < runs.SEED_LIMIT:
        raise ValueError(f"option --seed: expected an integer from 0 to 2^32 - 1, found {seed}")
    temperature = getattr(args, "temperature", None)
    if temperature is not None and not 0 <= temperature < float("inf"):
        raise ValueError(f"option --temperature: expected a finite number >= 0, found {temperature}")


def _eval(args: argparse.Namespace) -> int:
    _check_args(args)
    spec, agent, options = runs.open_checkpoint(args.checkpoint)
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
        print(f"{i:3d}  {step['outcome']:9s} tip {_xy(np.array(step['tip']))}  Q {step['q']:.3f}  {targets}")
    if result["reached"]:
        print(f"path length: {result['length']} decisions")
    else:
        print(f"path length: not reached after {len(result['path'])} decisions")
    return 0


def _compare(args: argparse.Namespace) -> None:
    found = []
    for i, folder in enumerate(args.runs):
        path = Path(folder) / "summary.json"
        if not path.exists():
            raise FileNotFoundError(f"{folder}: no summary.json (has the run finished?)")
        summary = json.loads(path.read_text())
        label = (
            args.labels[i] if args.labels and i < len(args.labels) else f"{summary['task']} {summary['coding']} coding"
        )
        found.append((label, summary))
    plots.learning_curves(found, args.out)
    print(f"wrote {args.out}")


def _plot_q(args: argparse.Namespace) -> None:
    spec, agent, _ = runs.open_checkpoint(args.checkpoint)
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


def _plot_path(args: argparse.Namespace) -> None:
    _check_args(args)
    source = Path(args.source)
    if source.suffix == ".rrd":
        path = recording.read_recording(_segments(source)[-1]).episode_path()  # a resumed run's last segment
        spec = taskfile.load(path.task_file if Path(path.task_file).is_file() else path.task)
        qpos, marks = path.qpos, path.decision_rows
        title = f"{spec.name} seed {path.seed}, {path.track} episode: {len(marks) - 1} decisions ({path.outcome})"
    else:
        spec, agent, options = runs.open_checkpoint(args.source)
        collector = DecisionCollector()
        result = evaluate(agent, spec, temperature=0.0, cap=args.cap or options.eval_cap, logger=collector)
        qpos, marks = pathplot.trajectory_of(collector.decisions)
        outcome = f"goal in {result['length']}" if result["reached"] else f"no goal after {len(result['path'])}"
        title = f"{spec.name}: greedy path, {outcome} decisions"
    pathplot.plot_path(spec, qpos, args.out, decision_rows=marks, title=title)
    print(f"wrote {args.out}")


def _review(args: argparse.Namespace) -> None:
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


def _make_arm(args: argparse.Namespace) -> None:
    print(mjcf.make_arm(args.links), end="")


def _tasks(args: argparse.Namespace) -> None:
    for name in resources.bundled_tasks():
        print(name)


def _demo(args: argparse.Namespace) -> None:
    _check_args(args)
    spec = taskfile.load(args.task)
    if args.motion:
        spec = spec.with_motion(mode=args.motion)
    check.refuse_bad_start(spec)
    env = DecisionEnvironment(spec, seed=args.seed)
    rng = np.random.default_rng(args.seed)
    timestep = env.reset()
    print(
        f"{spec.name}: {spec.state.ndim}-D state, {spec.action.ndim}-D action, "
        f"{spec.motion.mode} motion; start tip {_xy(timestep.observation['tip'])}"
    )
    outcomes: Counter[str] = Counter()
    for i in range(args.decisions):
        targets = spec.action.centre_of(rng.integers(0, spec.action.cells))
        timestep = env.step(targets)
        decision = env.last_decision
        if decision is None:  # the step after a LAST step resets
            print(f"{i + 1:4d}  reset to the initial state")
            continue
        outcomes[decision.outcome] += 1
        hits = check.contact_labels(spec.model, decision.contacts[:1], spec.robot_geoms)
        hit = f", hit {hits[0]}" if hits else ""
        print(
            f"{i + 1:4d}  {decision.outcome:9s} after {decision.steps:4d} steps, "
            f"tip {_xy(timestep.observation['tip'])}, reward {timestep.reward:g}{hit}"
        )
    print("outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))


def _xy(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


# --- sweeps ----------------------------------------------------------------------


def _add_sweep(commands) -> None:
    sweep = commands.add_parser("sweep", help="train every cell of a sweep file over its seeds; run it again to resume")
    sweep.add_argument("file", help="a sweep file (TOML; the README's Sweeps section lists its keys)")
    sweep.add_argument("--out", help="the sweep's folder (default: runs/<the sweep file's name>)")
    sweep.add_argument(
        "--workers",
        type=int,
        help="local worker processes (default: the cores); with --ray local, the CPUs of the cluster it starts",
    )
    sweep.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="run the units as Ray tasks on the cluster at ADDRESS "
        "(HEAD:6379), or 'local' to start one in this process",
    )
    sweep.add_argument(
        "--retries",
        type=int,
        default=3,
        help="with --ray: how often a unit whose worker died is run again (default: 3)",
    )
    sweep.set_defaults(run=_sweep)
    plot = commands.add_parser("sweep-plot", help="a sweep's figure against one of its settings, over seeds")
    plot.add_argument("folder", help="a sweep's folder (rrcc sweep --out)")
    plot.add_argument("--x", required=True, help="the setting on the x axis (an axis or a setting the cells vary)")
    plot.add_argument(
        "--y",
        default="reward_100",
        choices=list(sweeps.METRICS),
        help="the per-seed figure (default: reward_100, the final reward per window)",
    )
    plot.add_argument("--out", help="the PNG to write (default: FOLDER/sweep_<y>_<x>.png)")
    plot.set_defaults(run=_sweep_plot)


def _sweep(args: argparse.Namespace) -> int:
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
        f"written to {out}/ (results.csv, results.md, <cell>/seed_<n>/)"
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


def _sweep_plot(args: argparse.Namespace) -> None:
    out = args.out or str(Path(args.folder) / f"sweep_{args.y}_{args.x}.png")
    sweeps.plot(args.folder, args.x, args.y, out)
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
