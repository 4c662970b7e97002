"""The ``rrcc`` command line: ``rrcc COMMAND --help`` says what each does.

This module builds the parser alone, from light modules: a command's own module
(``rrcc.cli.tasks``, ``rrcc.cli.training``, ``rrcc.cli.figures``), with MuJoCo,
numba, rerun and matplotlib behind it, is imported only when that command runs, so
that ``rrcc --help``, ``rrcc tasks`` and every ``--help`` answer at once.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence

from rrcc import config, resources, schema, versions
from rrcc.env import mjcf
from rrcc.interrupts import quiet_while_loading
from rrcc.runs.names import METRICS
from rrcc.runs.options import RunOptions
from rrcc.storage import RunError


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``rrcc`` command; the exit status (0 on success, 2 on bad input)."""
    with quiet_while_loading():  # a Ctrl-C while the parser is built: exit 130, one line
        parser = _parser()
        args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_help()
        return 2
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _note  # rrcc's own warnings read as notes, not as Python's source lines
            return int(_command(args.run)(args) or 0)
    except (ValueError, FileNotFoundError) as err:  # bad input: a task file, a flag, a run folder
        print(f"rrcc {args.command}: error: {err}", file=sys.stderr)
        return 2
    except RunError as err:  # a run that could not go on: what happened and what was kept
        print(f"rrcc {args.command}: error: {err}", file=sys.stderr)
        return 1
    except (OSError, ImportError) as err:  # the machine: a folder that cannot be written, a broken install
        broken = versions.mujoco_failure(err)
        if broken is None and not isinstance(err, OSError):
            raise
        print(broken or f"rrcc {args.command}: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # outside training's own handling (which checkpoints first)
        print(f"rrcc {args.command}: interrupted", file=sys.stderr)
        return 130


def _command(run):
    """A parser's ``run``: a function, or ``"MODULE:NAME"`` of a command module, imported now."""
    if callable(run):
        return run
    module, _, name = run.partition(":")
    with quiet_while_loading():
        return getattr(importlib.import_module(f"rrcc.cli.{module}"), name)


def _note(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"rrcc: note: {message}", file=file or sys.stderr)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rrcc", description="The rrcc command line: rrcc COMMAND --help says what each does."
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    make_arm = commands.add_parser("make-arm", help="print the MJCF of a planar N-link arm")
    make_arm.add_argument("--links", type=int, required=True, help="number of links (>= 2)")
    make_arm.set_defaults(run=_make_arm)

    make_rod = commands.add_parser("make-rod", help="print the MJCF of the rod in the maze")
    make_rod.set_defaults(run=_make_rod)

    tasks = commands.add_parser("tasks", help="list the bundled tasks")
    tasks.set_defaults(run=_tasks)

    demo = commands.add_parser("demo", help="roll out uniformly random decisions and print what happened")
    demo.add_argument("task", help="a bundled task name or a task file path")
    demo.add_argument("--decisions", type=int, default=20)
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument(
        "--motion", choices=schema.choices(config.Motion, "mode"), help="override the task file's [motion] mode"
    )
    demo.set_defaults(run="tasks:demo_command")

    _add_check(commands)

    _add_render(commands)

    _add_train(commands)
    _add_eval(commands)
    _add_sweep(commands)

    _add_plots(commands)

    _add_review(commands)
    return parser


def _add_render(commands) -> None:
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
    _add_view(render_parser, extra=("all",))
    render_parser.add_argument(
        "--labels",
        action="store_const",
        const="all",
        default="named",
        help="label every obstacle in view (default: only those the task file names)",
    )
    render_parser.add_argument(
        "--style",
        choices=("auto", "3d", "outlines"),
        default="auto",
        help="auto: a 3-D picture by MuJoCo's offscreen renderer beside the outlines where EGL or OSMesa works, "
        "else the outlines alone (with a note); 3d: fail without it; outlines: never",
    )
    render_parser.set_defaults(run="tasks:render_command")


def _add_view(parser, extra: tuple[str, ...] = ()) -> None:
    parser.add_argument(
        "--view",
        choices=("auto", "top", "front", "side", *extra),
        default="auto",
        help="the plane drawn: top (x-y), front (x-z), side (y-z)"
        + (", all three" if extra else "")
        + "; auto: the plane the reaching point moves in most over random poses",
    )


def _add_review(commands) -> None:
    review = commands.add_parser(
        "review",
        help="open runs' rerun recordings in a viewer of rrcc's own (the web viewer when there is no display)",
    )
    review.add_argument("paths", nargs="+", help="run folders, seed folders or .rrd files (several: side by side)")
    how = review.add_mutually_exclusive_group()
    how.add_argument(
        "--web",
        action="store_true",
        help="serve rerun's web viewer and the recordings from this machine until Ctrl-C (the default without "
        "a display); prints the address to open and the ssh -L line for another machine",
    )
    how.add_argument(
        "--serve",
        action="store_true",
        help="serve only the .rrd files over HTTP (CORS allowed) for a viewer elsewhere, until Ctrl-C",
    )
    how.add_argument(
        "--screenshot",
        metavar="OUT.png",
        help="write a picture of the web viewer once every recording has loaded, one per recording side by "
        "side (needs `pip install 'rrcc[review]'` and the system's Chromium)",
    )
    review.add_argument(
        "--port",
        type=int,
        help="the port the recordings are served on (the native viewer's gRPC port; default: a free one)",
    )
    review.add_argument("--web-port", type=int, help="the web viewer's port (default: a free one)")
    review.add_argument(
        "--bind",
        default="127.0.0.1",
        help="the address the servers listen on (default: 127.0.0.1, this machine only; 0.0.0.0: every interface)",
    )
    review.set_defaults(run="figures:review_command")


def _add_plots(commands) -> None:
    compare = commands.add_parser("compare", help="overlay the learning curves of several runs")
    compare.add_argument("runs", nargs="+", help="run folders (each with a summary.json)")
    compare.add_argument("--out", default="compare.png", help="the PNG to write")
    compare.add_argument("--labels", nargs="*", help="one label per run (default: task and coding)")
    compare.set_defaults(run="figures:compare_command")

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
    plot_q.set_defaults(run="figures:plot_q_command")

    plot_path = commands.add_parser("plot-path", help="draw a greedy path in the paper's style")
    plot_path.add_argument("source", help="a recording (.rrd) or a run folder / seed folder / checkpoint")
    plot_path.add_argument("--out", default="path.png")
    plot_path.add_argument("--cap", type=int, help="decisions before giving up (default: the run's --eval-cap)")
    _add_view(plot_path)
    plot_path.set_defaults(run="figures:plot_path_command")


def _add_check(commands) -> None:
    chk = commands.add_parser(
        "check",
        help="check a task before training it: start, contacts, servos, "
        "reachability, random decisions (exit 1 if it cannot work)",
    )
    chk.add_argument("task", help="a bundled task name or a task file path")
    chk.add_argument(
        "--samples",
        type=int,
        default=2000,
        help="random poses for the reach check; the goal-directed search after them has up to a quarter as many starts",
    )
    chk.add_argument("--decisions", type=int, default=200, help="random decisions from the start")
    chk.add_argument("--seed", type=int, default=0)
    chk.add_argument(
        "--motion", choices=schema.choices(config.Motion, "mode"), help="override the task file's [motion] mode"
    )
    chk.set_defaults(run="tasks:check_command")


def _add_train(commands) -> None:
    train_parser = commands.add_parser("train", help="train on a task over several seeds, headless")
    train_parser.add_argument("task", help="a bundled task name (see `rrcc tasks`) or a task file path")
    run_group = train_parser.add_argument_group("run options")
    schema.add_flags(run_group, RunOptions, prefix="run_", skip=("task", "agent"))
    run_group.add_argument("--workers", type=int, default=None, help="worker processes (default: the cores)")
    run_group.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its checkpoints, with its settings (a larger --decisions extends it)",
    )
    agent_group = train_parser.add_argument_group("agent settings (override the task file's [agent] table)")
    schema.add_flags(agent_group, config.AgentConfig, prefix="agent_", show_defaults=False)
    train_parser.set_defaults(run="training:train_command")


def _add_eval(commands) -> None:
    ev = commands.add_parser("eval", help="run the greedy policy of a checkpoint and print its path")
    ev.add_argument("checkpoint", help="a run folder, a seed folder or a checkpoint.npz")
    ev.add_argument("--temperature", type=float, default=0.0, help="0 = greedy (default)")
    ev.add_argument("--cap", type=int, help="decisions before giving up (default: the run's --eval-cap)")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--rerun", metavar="FILE.rrd", help="record the evaluation episode to rerun")
    ev.add_argument("--rerun-spawn", action="store_true", help="also open the rerun viewer")
    ev.set_defaults(run="training:eval_command")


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
    sweep.set_defaults(run="training:sweep_command")
    plot = commands.add_parser("sweep-plot", help="a sweep's figure against one of its settings, over seeds")
    plot.add_argument("folder", help="a sweep's folder (rrcc sweep --out)")
    plot.add_argument("--x", required=True, help="the setting on the x axis (an axis or a setting the cells vary)")
    plot.add_argument(
        "--y",
        default="reward_100",
        choices=list(METRICS),
        help="the per-seed figure (default: reward_100, the final reward per window)",
    )
    plot.add_argument("--out", help="the PNG to write (default: FOLDER/sweep_<y>_<x>.png)")
    plot.set_defaults(run="training:sweep_plot_command")


def _make_arm(args: argparse.Namespace) -> None:
    print(mjcf.make_arm(args.links), end="")


def _make_rod(args: argparse.Namespace) -> None:
    print(mjcf.make_rod_maze(), end="")


def _tasks(args: argparse.Namespace) -> None:
    for name in resources.bundled_tasks():
        print(name)
