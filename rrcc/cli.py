"""The ``rrcc`` command line: ``rrcc COMMAND --help`` says what each does."""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from collections.abc import Sequence

import numpy as np


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``rrcc`` command; the exit status (0 on success, 2 on bad input)."""
    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_help()
        return 2
    try:
        return int(args.run(args) or 0)
    except (ValueError, FileNotFoundError) as err:
        print(f"rrcc {args.command}: error: {err}", file=sys.stderr)
        return 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rrcc", description=__doc__)
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    make_arm = commands.add_parser("make-arm", help="print the MJCF of a planar N-link arm")
    make_arm.add_argument("--links", type=int, required=True, help="number of links (>= 2)")
    make_arm.set_defaults(run=_make_arm)

    make_rod = commands.add_parser("make-rod", help="print the MJCF of the rod in the maze")
    make_rod.set_defaults(run=lambda args: print(_mjcf().make_rod_maze(), end=""))

    tasks = commands.add_parser("tasks", help="list the bundled tasks")
    tasks.set_defaults(run=_tasks)

    demo = commands.add_parser("demo", help="roll out uniformly random decisions and print what happened")
    demo.add_argument("task", help="a bundled task name or a task file path")
    demo.add_argument("--decisions", type=int, default=20)
    demo.add_argument("--seed", type=int, default=0)
    demo.set_defaults(run=_demo)

    return parser


def _mjcf():
    from rrcc import mjcf

    return mjcf


def _make_arm(args: argparse.Namespace) -> None:
    print(_mjcf().make_arm(args.links), end="")


def _tasks(args: argparse.Namespace) -> None:
    from rrcc import resources

    for name in resources.bundled_tasks():
        print(name)


def _demo(args: argparse.Namespace) -> None:
    import rrcc

    env = rrcc.load(args.task, seed=args.seed)
    spec = env.task_spec
    rng = np.random.default_rng(args.seed)
    timestep = env.reset()
    print(f"{spec.name}: {spec.state.ndim}-D state, {spec.action.ndim}-D action, "
          f"{spec.motion.mode} motion; start tip {_xy(timestep.observation['tip'])}")
    outcomes: Counter[str] = Counter()
    for i in range(args.decisions):
        targets = spec.action.centre_of(rng.integers(0, spec.action.cells))
        timestep = env.step(targets)
        decision = env.last_decision
        if decision is None:  # the step after a LAST step resets
            print(f"{i + 1:4d}  reset to the initial state")
            continue
        outcomes[decision.outcome] += 1
        print(f"{i + 1:4d}  {decision.outcome:9s} after {decision.steps:4d} steps, "
              f"tip {_xy(timestep.observation['tip'])}, reward {timestep.reward:g}")
    print("outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))


def _xy(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


if __name__ == "__main__":
    sys.exit(main())
