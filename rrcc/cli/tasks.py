"""Commands on a task: ``check``, ``render`` and ``demo``."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from rrcc.cli.common import check_args, xy
from rrcc.env import check, taskfile
from rrcc.env.environment import DecisionEnvironment
from rrcc.runs.checkpoint import open_checkpoint
from rrcc.runs.folder import load_spec
from rrcc.runs.loop import DecisionCollector, evaluate
from rrcc.runs.options import RunOptions, task_argument
from rrcc.view import render


def check_command(args: argparse.Namespace) -> int:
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


def render_command(args: argparse.Namespace) -> None:
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)  # as train makes its --out
    options = {"view": args.view, "labels": args.labels, "style": args.style}
    if args.path is None:
        _said(args.out, render.render(taskfile.load(args.task), args.out, **options))
        return
    spec, agent, run = open_checkpoint(args.path)
    task = task_argument(args.task)
    if task != run.task:
        raise ValueError(f"--path: the run at {args.path} trained task {run.task!r}, found {task!r}")
    collector = DecisionCollector()
    result = evaluate(agent, spec, temperature=0.0, cap=run.eval_cap, seed=args.seed, logger=collector)
    paths = [d.qpos for d in collector.decisions]
    ends = "reaches the goal" if result["reached"] else "does not reach the goal"
    count = f"{len(paths)} decision{'s' * (len(paths) != 1)}"
    title = f"{spec.name}: greedy path, {count}, {ends}\n(blue: where each ends, the point's trail; orange: the start)"
    _said(args.out, render.render(spec, args.out, paths=paths, title=title, **options), f": {count}, {ends}")


def _said(out, drawn: render.Rendered, tail: str = "") -> None:
    views = f"{', '.join(drawn.views)} view{'s' * (len(drawn.views) > 1)}"
    print(f"wrote {out} ({'3-D and ' * drawn.three_d}{views}){tail}")
    if drawn.note and not drawn.three_d:
        print(f"note: {drawn.note}; drew the matplotlib views (see the README, 'Pictures')")


def demo_command(args: argparse.Namespace) -> None:
    check_args(args)
    spec = load_spec(RunOptions(task=args.task, motion=args.motion))  # loaded, checked and overridden as a run's
    env = DecisionEnvironment(spec, seed=args.seed)
    rng = np.random.default_rng(args.seed)
    timestep = env.reset()
    print(
        f"{spec.description or spec.name}: {spec.state.ndim}-D state, {spec.action.ndim}-D action, "
        f"{spec.motion.mode} motion; start tip {xy(timestep.observation['tip'])}"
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
            f"tip {xy(timestep.observation['tip'])}, reward {timestep.reward:g}{hit}"
        )
    print("outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))
