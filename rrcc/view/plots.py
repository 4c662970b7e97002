"""Plots of runs in the paper's form (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rrcc import storage


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def learning_curves(runs: list[tuple[str, dict]], out: str | Path, *, title: str = "") -> Path:
    """Mean reward per window of decisions against decisions, standard-deviation error
    bars, one line per run (as Kimura's Figs. 5 and 9-11); the PNG's path."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    for label, summary in runs:
        mean = np.asarray(summary["mean_curve"])
        std = np.asarray(summary["std_curve"])
        window = summary["window"]
        x = (np.arange(mean.size) + 1) * window
        every = max(1, mean.size // 25)  # error bars at ~25 points keep the plot readable
        (line,) = ax.plot(x, mean, label=f"{label} ({len(summary['seeds'])} seeds)")
        ax.errorbar(
            x[every - 1 :: every],
            mean[every - 1 :: every],
            yerr=std[every - 1 :: every],
            fmt="none",
            ecolor=line.get_color(),
            alpha=0.6,
            capsize=2,
        )
    ax.set_xlabel("decisions")
    ax.set_ylabel(f"reward per {runs[0][1]['window']} decisions" if runs else "reward")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    return _save(plt, fig, ax, out, title)


def q_grid(agent, spec, state: np.ndarray, dims: tuple[int, int], base: np.ndarray | None = None):
    """Q over action components ``dims`` (0-based) on the action grid in ``state``, the other
    components at ``base`` (default: the greedy action): (values, centres of each component)."""
    greedy = agent.act(state, temperature=0.0).action if base is None else np.asarray(base, float)
    i, j = dims
    ci, cj = spec.action.centres(i), spec.action.centres(j)
    values = np.empty((ci.size, cj.size))
    for a, x in enumerate(ci):
        for b, y in enumerate(cj):
            action = greedy.copy()
            action[i], action[j] = x, y
            values[a, b] = agent.q_value(state, action)
    return values, (ci, cj)


def q_landscape(
    values: np.ndarray,
    centres: tuple[np.ndarray, np.ndarray],
    names: tuple[str, str],
    out: str | Path,
    *,
    title: str = "",
) -> Path:
    """Q over two action components (``values[i, j]`` at ``centres[0][i], centres[1][j]``)
    as a surface, as the paper's Fig. 12; the PNG's path."""
    plt = _pyplot()
    fig = plt.figure(figsize=(6.5, 5), dpi=120)
    ax = fig.add_subplot(projection="3d")
    x, y = np.meshgrid(centres[0], centres[1], indexing="ij")
    ax.plot_surface(x, y, values, cmap="viridis", edgecolor="k", linewidth=0.2)
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_zlabel("Q")
    return _save(plt, fig, ax, out, title)


def sweep_lines(
    series: list[tuple[str, list[tuple[object, list[float]]]]], x: str, y: str, out: str | Path, *, title: str = ""
) -> Path:
    """A sweep's metric ``y`` against its setting ``x``: per line (label, [(x value, the
    seeds' values)]) the mean over seeds with standard-deviation error bars; numeric x values
    on a numeric axis, others as categories in order of first appearance; the PNG's path."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    values = [v for _, points in series for v, _ in points]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    categories = list(dict.fromkeys(str(v) for v in values))
    for label, points in series:
        xs = [float(v) if numeric else categories.index(str(v)) for v, _ in points]
        means = [float(np.mean(seeds)) for _, seeds in points]
        sds = [float(np.std(seeds)) for _, seeds in points]
        ax.errorbar(xs, means, yerr=sds, marker="o", capsize=3, label=label or y)
    if not numeric:
        ax.set_xticks(range(len(categories)), categories)
    ax.set_xlabel(x)
    ax.set_ylabel(f"{y} (mean ± sd over seeds)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return _save(plt, fig, ax, out, title)


def _save(plt, fig, ax, out: str | Path, title: str) -> Path:
    if title:
        ax.set_title(title)
    fig.tight_layout()
    out = Path(out)
    # whole or not at all: a run's curve.png is never left half-written (rrcc.storage)
    storage.replace(out, lambda tmp: fig.savefig(tmp, format=out.suffix.lstrip(".").lower() or "png"))
    plt.close(fig)
    return out
