"""The learning curves of every seed of a run together, as a recording of its own: each seed's
reward over the last 100 decisions, their mean and mean ± sd, one view per run."""

from __future__ import annotations

import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from rrcc.view.recording.layout import curves_blueprint
from rrcc.view.recording.reader import read_curves
from rrcc.view.recording.shapes import rgba8

_MEAN_RGB = (0.1, 0.1, 0.1)
_SD_RGB = (0.45, 0.45, 0.45)
_SEED_RGBS = ((0.85, 0.45, 0.15), (0.15, 0.45, 0.85), (0.2, 0.65, 0.3), (0.75, 0.2, 0.55), (0.55, 0.45, 0.1))

Curve = tuple[np.ndarray, np.ndarray]
"""A learning curve: decisions, and the reward over the last 100 decisions at each."""


def seed_curves(files: Sequence[Path]) -> dict[int, Curve]:
    """The learning curve of each seed in ``files`` (a run's recordings, resumed segments in order:
    where a later segment has a point at a decision an earlier one has too, the later one's)."""
    found: dict[int, list[Curve]] = {}
    for path in files:
        for seed, curve in read_curves(path).items():
            found.setdefault(seed, []).append(curve)
    curves = {}
    for seed, parts in sorted(found.items()):
        decisions = np.concatenate([d for d, _ in parts])[::-1]
        values = np.concatenate([v for _, v in parts])[::-1]
        kept, first = np.unique(decisions, return_index=True)  # first from the end: the latest segment's
        curves[seed] = (kept, values[first])
    return curves


def mean_and_sd(curves: Mapping[int, Curve]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At each decision some seed has a point for: the decision, the mean over the seeds that
    have one, and their sample standard deviation (NaN where only one seed has a point)."""
    decisions = np.unique(np.concatenate([d for d, _ in curves.values()])) if curves else np.zeros(0, np.int64)
    table = np.full((len(curves), len(decisions)), np.nan)
    for row, (d, v) in enumerate(curves.values()):
        table[row, np.searchsorted(decisions, d)] = v
    counts = np.sum(~np.isnan(table), axis=0)
    mean = np.nansum(table, axis=0) / np.maximum(counts, 1)
    spread = np.nansum((table - mean) ** 2, axis=0)
    sd = np.where(counts > 1, np.sqrt(spread / np.maximum(counts - 1, 1)), np.nan)
    return decisions, mean, sd


def write_curves(runs: Mapping[str, Mapping[int, Curve]], path: Path) -> Path:
    """The curves recording of ``runs`` (a label -> each seed's curve) at ``path``, with its own
    application id and blueprint (:func:`rrcc.view.recording.layout.curves_blueprint`)."""
    recording_id = str(uuid.uuid4())
    rec = rr.RecordingStream(f"rrcc learning curves {recording_id[:8]}", recording_id=recording_id)
    rec.set_log_time_enabled(False)
    rec.set_sinks(rr.FileSink(path))
    rec.send_blueprint(curves_blueprint(list(runs)))
    rec.send_recording_name("learning curves: " + ", ".join(runs))
    for i, curves in enumerate(runs.values()):
        root = f"runs/{i}"
        for k, (seed, (decisions, values)) in enumerate(curves.items()):
            _series(rec, f"{root}/seed_{seed}", f"seed {seed}", _SEED_RGBS[k % len(_SEED_RGBS)], 1.0, decisions, values)
        decisions, mean, sd = mean_and_sd(curves)
        n = len(curves)
        _series(rec, f"{root}/mean", f"mean of {n} seed{'s' * (n != 1)}", _MEAN_RGB, 3.0, decisions, mean)
        banded = ~np.isnan(sd)
        for name, sign in (("mean_plus_sd", "+"), ("mean_minus_sd", "−")):
            values = mean + (sd if sign == "+" else -sd)
            _series(rec, f"{root}/{name}", f"mean {sign} sd", _SD_RGB, 1.5, decisions[banded], values[banded])
    rec.flush()
    rec.disconnect()
    return path


def _series(rec, entity: str, name: str, rgb, width: float, decisions: np.ndarray, values: np.ndarray) -> None:
    rec.log(entity, rr.SeriesLines(names=[name], colors=[rgba8(rgb)], widths=[width]), static=True)
    if len(decisions):
        rec.send_columns(
            entity,
            indexes=[rr.TimeColumn("decision", sequence=np.asarray(decisions, np.int64))],
            columns=rr.Scalars.columns(scalars=np.asarray(values, np.float64)),
        )
