"""docs/results.md's peers tables from benchmarks/peers.py's JSON files (its per-seed records).

    python docs/experiments/peers_table.py benchmarks/results/peers_*.json
    python docs/experiments/peers_table.py --stats --plot docs/img/peers_profile.png runs/peers/*.json
    python docs/experiments/peers_table.py --speed benchmarks/results/peers_speed/*.json

Without --stats: one row per file, task, algorithm and budget: the seeds, the decisions of
training, the decisions after which the greedy path was first at most 4 (over seeds; "never"
for a seed that did not get there), the final greedy paths, and the training decisions/s and
wall time per seed (ranges). rrcc rows name the agent settings that differ from the defaults.

With --stats (rliable, the [peers] extra): one row per task and algorithm over all the files'
seeds. A run's figure is the decisions to a greedy path of at most 4, censored at the task's
horizon H (--horizon TASK=DECISIONS; by default the smallest budget of the task's runs, and never
past the budget of a run that did not get there): a run that did not get there within H counts
as H. rrcc's rows are one budget each (it sets the anneal); SAC's and PPO's pool their runs of
any budget, which their defaults do not depend on. The row gives the
interquartile mean (IQM) of that figure over the seeds with its 95% stratified bootstrap
confidence interval (rliable.library.get_interval_estimates, percentile method), and the
seeds within H. --plot draws one performance profile per task (rliable): the fraction of runs
whose score 1 - decisions/H is at least tau (a run not within H: none), with its bootstrap band.

With --speed: per task, each algorithm's training decisions/s over the files' runs (median and
range) and the ratio of rrcc's median to each peer's, for runs made at the same time side by side
(run_all.sh's "side by side" block), where a ratio is fair; across loads it is not.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np

from rrcc import config
from rrcc.config import AgentConfig

REPS = 10_000
"""Bootstrap resamples of each interval (rliable's default is 50,000; 10,000 moves these bounds by under 1%)."""


def _span(values: list[float], fmt: str = "{:,.0f}") -> str:
    lo, hi = fmt.format(min(values)), fmt.format(max(values))
    return lo if lo == hi else f"{lo}-{hi}"


def _seeds(seeds: list[int]) -> str:
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def _label(run: dict) -> str:
    if run["algo"] != "rrcc":
        return run["algo"].upper()
    agent = run.get("agent", {})
    # The defaults as the rules resolve them for the run's joints (T, K, λ) and budget (the anneal's span); a
    # record from before 24 December names no joints, and was made when every N had the paper's T, K and no λ.
    state_n, action_n = run.get("components", (config.BASE_COMPONENTS, config.BASE_COMPONENTS))
    defaults = AgentConfig().for_components(state_n, action_n).to_dict()
    changed = {k: v for k, v in agent.items() if defaults.get(k) != v}
    if changed.get("anneal_decisions") == run["decisions"] and defaults["anneal_decisions"] is None:
        del changed["anneal_decisions"]  # the default span: the run's budget
    return "rrcc, " + (", ".join(f"{k} {v}" for k, v in changed.items()) or "defaults")


def _runs(path: str) -> list[dict]:
    return json.loads(Path(path).read_text())["runs"]


def rows(paths: list[str]) -> list[str]:
    out = []
    for path in paths:
        groups: dict[tuple[str, str, int], list[dict]] = {}
        for run in _runs(path):
            groups.setdefault((run["task"], _label(run), run["decisions"]), []).append(run)
        for (task, label, _), runs in groups.items():
            firsts = [r["first_path_within_threshold"] for r in runs]
            reached = sorted(f for f in firsts if f is not None)
            first = ", ".join([f"{f:,}" for f in reached] + ["never"] * (len(firsts) - len(reached)))
            finals = [r["final_path"] for r in runs if r["final_path"] is not None]
            final = _span(finals, "{:g}") if finals else "does not reach"
            cells = [
                task,
                label,
                _seeds([r["seed"] for r in runs]),
                f"{runs[0]['decisions']:,}",
                first,
                final,
                _span([r["decisions_per_second"] for r in runs]),
                _span([r["wall_seconds"] for r in runs]) + " s",
            ]
            out.append("| " + " | ".join(cells) + " |")
    return out


# --- statistics over seeds (rliable) ------------------------------------------------


def groups(paths: list[str]) -> dict[str, dict[str, list[dict]]]:
    """Every file's runs by task, then by algorithm label (in the order first met). rrcc's label names
    its budget, which sets its schedule; SAC's and PPO's defaults do not depend on it, so their runs of
    one seed agree up to the shorter budget and runs of any budget are pooled."""
    out: dict[str, dict[str, list[dict]]] = {}
    for path in paths:
        for run in _runs(path):
            label = _label(run) + (f", {run['decisions']:,} decisions" if run["algo"] == "rrcc" else "")
            out.setdefault(run["task"], {}).setdefault(label, []).append(run)
    return out


def censored(run: dict, horizon: int) -> float:
    """Decisions to a greedy path <= 4, or ``horizon`` if not within it (nor within the run's budget)."""
    first = run["first_path_within_threshold"]
    return float(horizon) if first is None or first > horizon else float(first)


def horizons(tasks: dict[str, dict[str, list[dict]]], given: dict[str, int]) -> dict[str, int]:
    """Each task's horizon: the one given, else the smallest budget of its runs. A run that did not get
    there within a budget shorter than the horizon is refused: where it would have got is unknown."""
    out = {}
    for task, by in tasks.items():
        h = out[task] = given.get(task, min(r["decisions"] for runs in by.values() for r in runs))
        for label, runs in by.items():
            for r in runs:
                if r["first_path_within_threshold"] is None and r["decisions"] < h:
                    raise ValueError(
                        f"--horizon {task}={h}: expected at most the budget of every run that did not get a "
                        f"greedy path <= 4, found {label} seed {r['seed']} with {r['decisions']:,} decisions"
                    )
    return out


def interval_table(tasks: dict[str, dict[str, list[dict]]], horizon: dict[str, int], reps: int = REPS) -> list[str]:
    """The IQM rows: task, algorithm, seeds, horizon, IQM [95% CI], seeds within H, decisions/s (median)."""
    from rliable import library as rly
    from rliable import metrics

    head = [
        "| task | algorithm | seeds | horizon H | decisions to a greedy path <= 4: IQM [95% CI] | within H "
        "| training decisions/s (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    out = []
    for task, by in tasks.items():
        h = horizon[task]
        scores = {label: np.array([[censored(r, h)] for r in runs]) for label, runs in by.items()}
        # rliable's bootstrap draws from numpy's global state (a RandomState handed to it did not make the bounds
        # repeat: they moved by ~100 decisions between runs): seeded per task, as the profiles are
        np.random.seed(0)  # noqa: NPY002
        points, intervals = rly.get_interval_estimates(scores, metrics.aggregate_iqm, reps=reps)
        for label, runs in by.items():
            lo, hi = np.ravel(intervals[label])
            within = sum(
                r["first_path_within_threshold"] is not None and r["first_path_within_threshold"] <= h for r in runs
            )
            cells = [
                task,
                label,
                f"{len(runs)} ({_seeds(sorted(r['seed'] for r in runs))})",
                f"{h:,}",
                f"{points[label]:,.0f} [{lo:,.0f}, {hi:,.0f}]",
                f"{within}/{len(runs)}",
                f"{statistics.median(r['decisions_per_second'] for r in runs):,.0f}",
            ]
            out.append("| " + " | ".join(cells) + " |")
    return head + out


def speed_table(paths: list[str]) -> list[str]:
    """Per task and algorithm: runs, training decisions/s (median, range), and rrcc's median over it."""
    by: dict[str, dict[str, list[float]]] = {}
    for path in paths:
        for run in _runs(path):
            by.setdefault(run["task"], {}).setdefault(run["algo"], []).append(run["decisions_per_second"])
    out = [
        "| task | algorithm | runs | training decisions/s: median (range) | rrcc's median / this median |",
        "|---|---|---|---|---|",
    ]
    for task, algos in by.items():
        ours = statistics.median(algos["rrcc"]) if "rrcc" in algos else None
        for algo, speeds in algos.items():
            median = statistics.median(speeds)
            ratio = "" if ours is None or algo == "rrcc" else f"{ours / median:.1f}x"
            cells = [task, algo.upper() if algo != "rrcc" else algo, str(len(speeds))]
            cells += [f"{median:,.0f}" + (f" ({_span(speeds)})" if len(speeds) > 1 else ""), ratio]
            out.append("| " + " | ".join(cells) + " |")
    return out


COLORS = {"rrcc": "tab:blue", "SAC": "tab:orange", "PPO": "tab:green"}
"""Each algorithm's colour in every panel (a second rrcc setting of a task: grey)."""


def score(run: dict, horizon: int) -> float:
    """The performance profile's score: 1 - decisions/H for a run with a greedy path <= 4 within H, else -1."""
    first = run["first_path_within_threshold"]
    return -1.0 if first is None or first > horizon else 1.0 - first / horizon


def _at_least(scores: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """The fraction of runs whose score is at least each tau (so tau = 0 counts every run within H)."""
    return np.array([np.mean(scores >= t) for t in taus])


def profile_plot(tasks: dict[str, dict[str, list[dict]]], horizon: dict[str, int], path: str, reps: int) -> None:
    """One performance profile per task: the fraction of runs whose score 1 - decisions/H is at least tau."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from rliable import library as rly
    from rliable import plot_utils

    taus = np.linspace(0.0, 1.0, 101)
    cols = min(4, len(tasks))  # at most four panels a row, so that each stays legible
    rows_ = -(-len(tasks) // cols)
    fig, axes = plt.subplots(rows_, cols, figsize=(4.2 * cols, 3.6 * rows_), squeeze=False)
    for ax in axes.flat[len(tasks) :]:
        ax.set_visible(False)
    for ax, (task, by) in zip(axes.flat, tasks.items()):
        h = horizon[task]
        scores = {label: np.array([[score(r, h)] for r in runs]) for label, runs in by.items()}
        # rliable's profile bootstrap takes no random state and draws from numpy's global one: seeded per
        # panel, so that the same records give the same bands
        np.random.seed(0)  # noqa: NPY002
        profiles, cis = rly.create_performance_profile(scores, taus, custom_profile_func=_at_least, reps=reps)
        colors, used = {}, set()
        for label, runs in by.items():
            algo = "rrcc" if runs[0]["algo"] == "rrcc" else label
            colors[label] = COLORS.get(algo) if algo not in used else "tab:grey"
            used.add(algo)
        plot_utils.plot_performance_profiles(
            profiles,
            taus,
            performance_profile_cis=cis,
            colors=colors,
            ax=ax,
            xlabel=r"score $\tau$ (1 - decisions / H)",
            ylabel="fraction of runs $\\geq \\tau$" if ax in axes[:, 0] else "",
        )
        ax.set_title(f"{task}, H = {h:,}", fontsize="medium")
        handles = [Line2D([0], [0], color=colors[label]) for label in by]
        labels = [f"{label} ({len(runs)} seeds)" for label, runs in by.items()]
        ax.legend(handles, labels, fontsize="x-small", loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _horizon(text: str) -> tuple[str, int]:
    task, sep, value = text.partition("=")
    if not sep or not value.isdigit() or int(value) < 1:
        raise argparse.ArgumentTypeError(f"expected TASK=DECISIONS (a positive integer), found {text!r}")
    return task, int(value)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("files", nargs="+", help="benchmarks/peers.py JSON files")
    parser.add_argument("--stats", action="store_true", help="the IQM table over seeds (rliable)")
    parser.add_argument("--horizon", nargs="+", type=_horizon, default=[], metavar="TASK=DECISIONS")
    parser.add_argument("--plot", default=None, help="with --stats: write the performance profiles here")
    parser.add_argument("--reps", type=int, default=REPS, help="bootstrap resamples")
    parser.add_argument("--speed", action="store_true", help="decisions/s per algorithm and rrcc's ratio to each")
    args = parser.parse_args(argv)
    if args.speed:
        print("\n".join(speed_table(args.files)))
        return
    if not args.stats:
        print("\n".join(rows(args.files)))
        return
    tasks = groups(args.files)
    horizon = horizons(tasks, dict(args.horizon))
    print("\n".join(interval_table(tasks, horizon, args.reps)))
    if args.plot:
        profile_plot(tasks, horizon, args.plot, min(args.reps, 2_000))


if __name__ == "__main__":
    main()
