"""Sweeps: many training runs from one TOML file, one ordinary run folder per (cell, seed).

A sweep file names a base task and settings, optional named variants (``[[cells]]``)
and axes (``[axes]``: lists of values); its cells are every variant crossed with the
product of the axes. Every (cell, seed) is a *unit*: a ``RunOptions`` with one seed,
trained by ``rrcc.runs.train.train_seed(options, seed, resume=True)`` into
``DIR/<cell>/seed_<n>/``, a run folder that ``rrcc eval``, ``review`` and ``compare``
read as they read any. ``run`` skips finished units, resumes interrupted ones from
their checkpoints, runs the rest on an executor (``rrcc.runs.executors``) and writes
``DIR/results.csv`` and ``DIR/results.md``, one row per cell.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import json
import math
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rrcc import config, resources, schema
from rrcc.env import taskfile
from rrcc.env.tables import read_toml
from rrcc.runs import train
from rrcc.runs.folder import (
    RunFolderError,
    agent_config,
    check_resume,
    load_spec,
    read_json,
    saved_options,
    write_csv,
    write_json,
    write_settings,
)
from rrcc.runs.names import CURVE_PNG, METRICS, RESULT, SETTINGS, SUMMARY, seed_dir
from rrcc.runs.options import SESSION_ONLY, RunOptions
from rrcc.runs.records import read_result
from rrcc.view import plots

AGENT_KEYS = config.FIELD_NAMES
RUN_KEYS = tuple(
    f.name
    for f in dataclasses.fields(RunOptions)
    if f.name not in ("task", "out", "seeds", "agent", "rerun_spawn", *SESSION_ONLY)
)
META_KEYS = {"sweep": ("description",), "cells": ("name",)}
LAYOUT = "sweep.json"
"""The sweep's folder: its cells, their seeds and values (what ``sweep-plot`` reads)."""
SWEEP_COPY = "sweep.toml"
RESULTS_CSV = "results.csv"
RESULTS_MD = "results.md"


class SweepFileError(ValueError):
    """A sweep file that cannot be used; the message names the file, the table, the key and the value."""


@dataclasses.dataclass(frozen=True)
class Cell:
    """One configuration of a sweep, trained over its seeds."""

    name: str
    """The cell's folder name: its variant's name, then ``key=value`` per axis, joined by commas."""
    settings: dict[str, Any]
    """Every setting the sweep file gives it: ``task``, ``seeds``, agent settings, run options."""

    @property
    def seeds(self) -> tuple[int, ...]:
        return self.settings.get("seeds", (0,))

    def options(self, out: Path, seeds: tuple[int, ...] | None = None) -> RunOptions:
        """The cell's run options; with one seed, those of its unit (``unit_folder``)."""
        seeds = self.seeds if seeds is None else seeds
        folder = unit_folder(out, self.name, seeds[0]) if len(seeds) == 1 else out / self.name
        agent = {k: v for k, v in self.settings.items() if k in AGENT_KEYS}
        run = {k: v for k, v in self.settings.items() if k in RUN_KEYS}
        return RunOptions(task=self.settings["task"], out=str(folder), seeds=seeds, agent=agent, **run)

    def units(self, out: Path) -> list[RunOptions]:
        return [self.options(out, (seed,)) for seed in self.seeds]


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A loaded, checked sweep file."""

    path: Path
    description: str
    cells: tuple[Cell, ...]
    varied: tuple[str, ...]
    """The settings that differ between cells (axes first, then those the variants set)."""

    def units(self, out: Path) -> list[RunOptions]:
        """Every (cell, seed) unit, cell by cell."""
        return [unit for cell in self.cells for unit in cell.units(out)]


def unit_folder(out: Path, cell: str, seed: int) -> Path:
    """The run folder of a cell's unit of ``seed``: ``out/<cell>/seed_<n>``, an ordinary run
    of that one seed (whose own folder is ``seed_<n>`` again, inside it)."""
    return seed_dir(out / cell, seed)


def unit_result(options: RunOptions) -> Path:
    """The result.json that a unit's seed writes when it has finished."""
    return seed_dir(options.folder, options.seeds[0]) / RESULT


# --- reading a sweep file ---------------------------------------------------------


def load(path: str | Path) -> Sweep:
    """Read and check a sweep file; every cell's settings are validated (agent settings
    against its task's) before anything runs. Raises ``SweepFileError``."""
    path = Path(path)
    if not path.is_file():
        raise SweepFileError(f"sweep file {str(path)!r} does not exist")
    data = read_toml(path, error=SweepFileError)
    for key in data:
        if key not in ("sweep", "axes", "cells"):
            raise SweepFileError(
                f"{path}: unknown table or key {key!r}; expected the tables [sweep], [axes] and [[cells]]"
            )
    base = _table(data.get("sweep", {}), path, "[sweep]")
    description = base.pop("description", "")
    axes = _axes(data.get("axes", {}), path)
    variants = _variants(data.get("cells", []), path)
    for key in axes:
        if key in base:
            raise SweepFileError(f"{path}: {key!r} is both in [sweep] and an axis in [axes]; keep one")
    cells = []
    for name, own in variants:
        for key in own:
            if key in axes:
                raise SweepFileError(f"{path}: cell {name!r} sets {key!r}, which is also an axis in [axes]")
        for values in itertools.product(*axes.values()):
            chosen = dict(zip(axes, values))
            label = ",".join(([name] if name else []) + [f"{k}={_label(v)}" for k, v in chosen.items()])
            cells.append(Cell(label or "base", {**base, **own, **chosen}))
    varied = list(axes) + [k for _, own in variants for k in own if k not in axes]
    sweep = Sweep(path, str(description), tuple(cells), tuple(dict.fromkeys(varied)))
    _check_cells(sweep)
    return sweep


def _table(table: Any, path: Path, where: str) -> dict[str, Any]:
    """The settings of one table, each coerced to its type; meta keys as they are."""
    if not isinstance(table, dict):
        raise SweepFileError(f"{path}: {where}: expected a table, found {table!r}")
    meta = META_KEYS["sweep" if where == "[sweep]" else "cells"]
    return {key: value if key in meta else _value(key, value, path, where) for key, value in table.items()}


def _value(key: str, value: Any, path: Path, where: str) -> Any:
    source = f"{path}: {where}"
    if key == "task":
        return _task(value, path, where)
    if key == "seeds":
        return _seeds(value, path, where)
    kind = config.AgentConfig if key in AGENT_KEYS else RunOptions if key in RUN_KEYS else None
    if kind is not None:
        try:
            return schema.coerce(
                kind, key, value, source=source, what="agent setting" if kind is config.AgentConfig else "run option"
            )
        except ValueError as err:
            raise SweepFileError(str(err)) from None
    raise SweepFileError(
        f"{source}: unknown key {key!r} (value {value!r}); expected task, seeds, an agent "
        f"setting ({', '.join(AGENT_KEYS)}) or a run option ({', '.join(RUN_KEYS)})"
    )


def _task(value: Any, path: Path, where: str) -> str:
    """A bundled task name as it is; a task file (relative to the sweep file) as its absolute path."""
    if not isinstance(value, str) or not value:
        raise SweepFileError(
            f"{path}: {where}: task: expected a bundled task name or a task file path, found {value!r}"
        )
    if value.endswith(".toml") or "/" in value:
        candidate = path.parent / value
        if not candidate.is_file():
            raise SweepFileError(f"{path}: {where}: task: no task file {value!r} (looked for {candidate})")
        return str(candidate.resolve())
    if value not in resources.bundled_tasks():
        raise SweepFileError(
            f"{path}: {where}: task: unknown task {value!r}; bundled: "
            f"{', '.join(resources.bundled_tasks())} (or give a task file path)"
        )
    return value


def _seeds(value: Any, path: Path, where: str) -> tuple[int, ...]:
    """A count N (seeds 0..N-1) or a list of distinct seeds."""
    if isinstance(value, int) and not isinstance(value, bool) and value >= 1:
        return tuple(range(value))
    if (
        isinstance(value, list)
        and value
        and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)
        and len(set(value)) == len(value)
    ):
        return tuple(value)
    raise SweepFileError(
        f"{path}: {where}: seeds: expected a count >= 1 or a list of distinct seeds >= 0, found {value!r}"
    )


def _axes(table: Any, path: Path) -> dict[str, list]:
    if not isinstance(table, dict):
        raise SweepFileError(f"{path}: [axes]: expected a table of lists, found {table!r}")
    axes = {}
    for key, values in table.items():
        if key == "seeds":
            raise SweepFileError(
                f"{path}: [axes]: seeds is not an axis (every cell trains its seeds); set seeds in [sweep] or in a cell"
            )
        if not isinstance(values, list) or not values:
            raise SweepFileError(f"{path}: [axes] {key}: expected a non-empty list of values, found {values!r}")
        coerced = [_value(key, v, path, f"[axes] {key}") for v in values]
        if len({json.dumps(v) for v in coerced}) != len(coerced):
            raise SweepFileError(f"{path}: [axes] {key}: expected distinct values, found {values!r}")
        axes[key] = coerced
    return axes


def _variants(cells: Any, path: Path) -> list[tuple[str | None, dict[str, Any]]]:
    """The named variants of ``[[cells]]`` (or one unnamed variant without them)."""
    if not isinstance(cells, list) or not all(isinstance(c, dict) for c in cells):
        raise SweepFileError(f"{path}: cells: expected [[cells]] tables, found {cells!r}")
    variants = []
    for i, table in enumerate(cells):
        name = table.get("name")
        if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
            raise SweepFileError(
                f"{path}: [[cells]] number {i + 1}: name: expected a folder name (no '/'), found {name!r}"
            )
        if name in (n for n, _ in variants):
            raise SweepFileError(f"{path}: [[cells]] name {name!r}: two cells have this name")
        own = _table(table, path, f"[[cells]] {name!r}")
        own.pop("name")
        variants.append((name, own))
    return variants or [(None, {})]


def _label(value: Any) -> str:
    """An axis value as a cell name shows it (a task file by its stem)."""
    if value is None:
        return "none"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, str) and value.endswith(".toml"):
        return Path(value).stem
    if isinstance(value, (list, tuple)):
        return "x".join(_label(v) for v in value)
    return str(value).replace("/", "_")


def _check_cells(sweep: Sweep) -> None:
    """Every cell: a task, valid run options, agent settings valid against its task's."""
    for cell in sweep.cells:
        where = f"{sweep.path}: cell {cell.name!r}"
        if "task" not in cell.settings:
            raise SweepFileError(f"{where}: no task: set task in [sweep], in [axes] or in every cell")
        try:
            options = cell.options(Path("."))
            agent_config(_spec(options.task, options.motion), options)
        except taskfile.TaskFileError:
            raise
        except ValueError as err:
            raise SweepFileError(f"{where}: {str(err).removeprefix('overrides: ')}") from None


@functools.lru_cache(maxsize=64)
@functools.cache
def _spec(task: str, motion: str | None) -> taskfile.TaskSpec:
    """A cell's task (read once a process: every unit of a cell has the same)."""
    return load_spec(RunOptions(task=task, motion=motion))


# --- running ----------------------------------------------------------------------


def unit_record(options: RunOptions) -> dict | None:
    """A unit's result record, every value checked (``rrcc.runs.records.read_result``: a
    named error for a changed or broken one), or None while it has none."""
    path = unit_result(options)
    if not path.is_file():
        return None
    return read_result(path, seed=options.seeds[0], options=options, spec=_spec(options.task, options.motion))


def finished(options: RunOptions) -> bool:
    """Whether a unit has its result for its full budget (as ``train_seed`` judges it)."""
    record = unit_record(options)
    return record is not None and record["decisions"] >= options.decisions


def prepare(sweep: Sweep, out: Path) -> list[RunOptions]:
    """Create every unit's run folder (``settings.json``, the task's copy) or check that
    an existing one is the same unit (``check_resume``); the units, in order."""
    units = sweep.units(out)
    for options in units:
        spec = _spec(options.task, options.motion)
        if (options.folder / SETTINGS).exists():
            check_resume(options, spec)
        else:
            write_settings(options, spec)
    record = {
        "sweep": str(sweep.path.resolve()),
        "description": sweep.description,
        "varied": list(sweep.varied),
        "cells": [{"name": c.name, "seeds": list(c.seeds), "values": cell_values(sweep, c)} for c in sweep.cells],
    }
    write_json(out / LAYOUT, record)
    (out / SWEEP_COPY).write_bytes(sweep.path.read_bytes())
    return units


def cell_values(sweep: Sweep, cell: Cell) -> dict[str, Any]:
    """The cell's resolved value of ``task`` and of each varied setting (as the run used it)."""
    options = cell.options(Path("."))
    spec = _spec(options.task, options.motion)
    agent = agent_config(spec, options)
    values: dict[str, Any] = {"task": spec.name}
    for key in sweep.varied:
        if key in AGENT_KEYS:
            values[key] = schema.to_dict(agent)[key]
        elif key == "motion":
            values[key] = spec.motion.mode
        elif key == "seeds":
            values[key] = len(cell.seeds)
        elif key != "task":
            values[key] = schema.to_dict(options)[key]
    return values


@dataclasses.dataclass
class Status:
    """Progress of a whole sweep, updated from the units' reports (``rrcc.runs.executors``)."""

    cell_of: dict[str, str]
    """Every unit's folder -> its cell's name."""
    todo: dict[str, int]
    """The folders of the units to run -> their budgets (decisions)."""
    started: float = dataclasses.field(default_factory=time.perf_counter)
    ended: set[str] = dataclasses.field(default_factory=set)
    running: dict[str, dict] = dataclasses.field(default_factory=dict)
    first_done: dict[str, int] = dataclasses.field(default_factory=dict)
    gained: int = 0
    """Decisions trained in this session by units that have ended."""

    def update(self, report: dict) -> None:
        unit = report["unit"]
        if report.get("event") == "end":
            last = self.running.pop(unit, None)
            if last is not None:
                self.gained += last["done"] - self.first_done[unit]
            self.ended.add(unit)
        elif "done" in report:
            self.first_done.setdefault(unit, report["done"])
            self.running[unit] = report

    def cells_done(self) -> int:
        """Cells none of whose units is still to run."""
        open_cells = {self.cell_of[u] for u in self.todo if u not in self.ended}
        return len(set(self.cell_of.values()) - open_cells)

    def rate(self) -> float:
        """Decisions per second trained in this session, over all units."""
        gained = self.gained + sum(r["done"] - self.first_done[u] for u, r in self.running.items())
        elapsed = time.perf_counter() - self.started
        return gained / elapsed if elapsed > 0 else 0.0

    def eta_seconds(self) -> float | None:
        """Decisions left over this session's rate; None before any rate is known."""
        rate = self.rate()
        if rate <= 0:
            return None
        left = sum(
            total - self.running.get(u, {}).get("done", 0) for u, total in self.todo.items() if u not in self.ended
        )
        return left / rate

    def line(self) -> str:
        """One line of progress: cells and units done, the units running, the rate, the ETA."""
        done = len(self.cell_of) - len(self.todo) + len(self.ended)
        running = ", ".join(
            f"{self.cell_of[u]} s{r['seed']} {100 * r['done'] // max(r['total'], 1)}%"
            for u, r in sorted(self.running.items())
        )
        eta = self.eta_seconds()
        return (
            f"cells {self.cells_done()}/{len(set(self.cell_of.values()))} done, units {done}/{len(self.cell_of)}"
            f", {len(self.running)} running{f' ({running})' if running else ''}, {self.rate():,.0f} decisions/s"
            f", ETA {'?' if eta is None else _duration(eta)}"
        )


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    return (
        f"{seconds // 3600}h{seconds % 3600 // 60:02d}m" if seconds >= 3600 else f"{seconds // 60}m{seconds % 60:02d}s"
    )


Progress = Callable[[dict, Status], None]


def run(sweep: Sweep, out: str | Path, executor, *, progress: Progress | None = None) -> dict:
    """Run every unit not yet finished on ``executor`` (``rrcc.runs.executors``), then write the
    results; a record of what ran (``ran``, ``skipped``, ``interrupted`` units) and the rows."""
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    units = prepare(sweep, out)
    todo = [u for u in units if not finished(u)]
    status = Status(
        cell_of={str(u.folder): u.folder.parent.name for u in units}, todo={str(u.folder): u.decisions for u in todo}
    )

    def report(message: dict) -> None:
        status.update(message)
        if progress is not None:
            progress(message, status)

    if todo:
        executor.run(todo, report)
    interrupted = [str(u.folder) for u in todo if not finished(u)]
    rows = write_results(sweep, out)
    return {
        "units": len(units),
        "ran": len(todo) - len(interrupted),
        "skipped": len(units) - len(todo),
        "interrupted": interrupted,
        "rows": rows,
        "out": str(out),
    }


# --- results ----------------------------------------------------------------------

COLUMNS = (
    "seeds",
    "decisions",
    "greedy_reached",
    "greedy_median_path",
    "greedy_longest",
    "greedy_reach_rate",
    "sample_reach_rate",
    "reward_100_mean",
    "reward_100_sd",
    "first_goal_median",
    "wall_seconds",
    "decisions_per_second",
)


def cell_results(cell: Cell, out: Path) -> list[dict] | None:
    """The result records of a cell's seeds, or None unless every one has finished."""
    records = [unit_record(u) for u in cell.units(out)]
    if not all(r is not None and r["decisions"] >= u.decisions for r, u in zip(records, cell.units(out))):
        return None
    return records


def row(results: list[dict], decisions: int) -> dict[str, Any]:
    """A cell's figures over its seeds (as docs/results.md reports them)."""
    lengths = [r["greedy_path_length"] for r in results if r["greedy_path_length"] is not None]
    finals = [METRICS["reward_100"](r) for r in results]
    firsts = [r["first_goal"] for r in results if r["first_goal"] is not None]
    samples = [r["sample_reach_rate"] for r in results if r["sample_reach_rate"] is not None]
    return {
        "seeds": len(results),
        "decisions": decisions,
        "greedy_reached": len(lengths),
        "greedy_median_path": statistics.median(lengths) if lengths else None,
        "greedy_longest": max(lengths) if lengths else None,
        "greedy_reach_rate": statistics.mean(r["greedy_reach_rate"] for r in results),
        "sample_reach_rate": statistics.mean(samples) if samples else None,
        "reward_100_mean": statistics.mean(finals),
        "reward_100_sd": statistics.pstdev(finals),
        "first_goal_median": statistics.median(firsts) if firsts else None,
        "wall_seconds": statistics.mean(r["wall_seconds"] for r in results),
        "decisions_per_second": statistics.mean(r["decisions_per_second"] or 0.0 for r in results),
    }


def write_results(sweep: Sweep, out: Path) -> list[dict]:
    """Each finished cell's ``summary.json`` and ``curve.png`` (and each unit's ``summary.json``,
    so ``rrcc compare`` reads cells and units alike), then ``results.csv`` and ``results.md``
    over the finished cells; their rows."""
    rows = []
    for cell in sweep.cells:
        results = cell_results(cell, out)
        if results is None:
            continue
        options = cell.options(out)
        spec = _spec(options.task, options.motion)
        for unit, result in zip(cell.units(out), results):
            if not (unit.folder / SUMMARY).exists():
                write_json(unit.folder / SUMMARY, train.summarise(unit, spec, [result]))
        summary = train.summarise(options, spec, results)
        if not (out / cell.name / SUMMARY).exists() or read_json(out / cell.name / SUMMARY) != summary:
            write_json(out / cell.name / SUMMARY, summary)
            plots.learning_curves(
                [(cell.name, summary)], out / cell.name / CURVE_PNG, title=f"{cell.name}: {len(results)} seeds"
            )
        rows.append({"cell": cell.name, **cell_values(sweep, cell), **row(results, options.decisions)})
    header = ["cell", "task", *[k for k in sweep.varied if k != "task"], *COLUMNS]
    write_csv(out / RESULTS_CSV, header, [[_csv(r.get(k)) for k in header] for r in rows])
    (out / RESULTS_MD).write_text(markdown(header, rows, sweep))
    return rows


def _csv(value: Any) -> Any:
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return json.dumps(value)
    return "" if value is None else value


def markdown(header: list[str], rows: list[dict], sweep: Sweep) -> str:
    """The results as a Markdown table, in docs/results.md's form."""
    names = [
        *header[: header.index("seeds")],
        "greedy reaches goal",
        "median greedy path",
        "longest",
        "greedy reach rate",
        "sampled reach rate",
        "reward/100 at end",
        "first goal (median)",
        "decisions per seed",
        "wall per seed",
        "decisions/s",
    ]
    lines = [
        f"# {sweep.path.name}" + (f": {sweep.description}" if sweep.description else ""),
        "",
        "| " + " | ".join(names) + " |",
        "|" + "---|" * len(names),
    ]
    for r in rows:
        own = [_md(r.get(k)) for k in header[: header.index("seeds")]]
        figures = [
            f"{r['greedy_reached']}/{r['seeds']}",
            _md(r["greedy_median_path"]),
            _md(r["greedy_longest"]),
            f"{r['greedy_reach_rate']:.0%}",
            _percent(r["sample_reach_rate"]),
            f"{r['reward_100_mean']:.1f} ± {r['reward_100_sd']:.1f}",
            _md(r["first_goal_median"]),
            f"{r['decisions']:,}",
            f"{r['wall_seconds']:.0f} s",
            f"{r['decisions_per_second']:,.0f}",
        ]
        lines.append("| " + " | ".join(own + figures) + " |")
    return "\n".join(lines) + "\n"


def _md(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{value:.0%}"


# --- sweep-plot -------------------------------------------------------------------


def plot(out: str | Path, x: str, y: str, png: str | Path) -> Path:
    """``y`` (a per-seed metric) against the varied setting ``x``: mean ± sd over seeds,
    one line per value of the other varied settings; the PNG's path."""
    out = Path(out)
    if not (out / LAYOUT).exists():
        raise FileNotFoundError(f"{out}: no {LAYOUT}: not a sweep folder (run `rrcc sweep FILE --out {out}`)")
    layout = read_json(out / LAYOUT)
    if not isinstance(layout, dict) or not {"sweep", "varied", "cells"} <= layout.keys():
        raise RunFolderError(f"{out / LAYOUT}: expected a sweep's layout (sweep, varied, cells), found {layout!r:.200}")
    varied = layout["varied"]
    if x not in varied:
        raise ValueError(f"option --x: expected one of the sweep's varied settings {varied}, found {x!r}")
    if y not in METRICS:
        raise ValueError(f"option --y: expected one of {list(METRICS)}, found {y!r}")
    lines: dict[str, dict[Any, list[float]]] = {}
    for cell in layout["cells"]:
        others = ", ".join(f"{k}={_label(v)}" for k, v in cell["values"].items() if k != x and k in varied)
        points = lines.setdefault(others, {})
        for seed in cell["seeds"]:
            unit = unit_folder(out, cell["name"], seed)
            if (seed_dir(unit, seed) / RESULT).is_file():
                value = METRICS[y](unit_record(dataclasses.replace(saved_options(unit), out=str(unit))))
                if value is not None and math.isfinite(value):
                    points.setdefault(_key(cell["values"][x]), []).append(float(value))
    series = [
        (label, sorted(points.items(), key=lambda kv: _order(kv[0]))) for label, points in lines.items() if points
    ]
    if not series:
        raise ValueError(f"{out}: no finished unit has a value of {y!r} yet")
    return plots.sweep_lines(series, x, y, png, title=Path(layout["sweep"]).name)


def _key(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def _order(value: Any) -> tuple:
    return (0, value, "") if isinstance(value, (int, float)) and value is not None else (1, 0, str(value))
