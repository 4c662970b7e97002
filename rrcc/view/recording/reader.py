"""Recordings read back: an .rrd's entities, columns over time, and one episode's path.

Read with rerun's chunk API (``rerun.chunk.RrdReader``, ``Chunk.to_record_batch``). A file
rerun cannot read (empty, truncated inside a frame, not an .rrd) is a :class:`RecordingError`
naming it, not rerun's RuntimeError.
Rerun's dataframe API (``ChunkStore.reader``) is not used: it keeps one row per
index value (the latest), so the rows a decision shares on the ``decision``
timeline would be lost, and it needs datafusion besides.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

BUNDLED = "bundled:"
"""How a recording's properties name a file that comes with rrcc (``bundled:arm8.toml``)."""


class RecordingError(ValueError):
    """A file that is not a readable rerun recording: the message names it and says why."""


@dataclasses.dataclass(frozen=True)
class Column:
    """One component of one entity over time: rows in (time, log order) order."""

    times: dict[str, np.ndarray]
    """Per timeline the value of each row (int64; ``sim_time`` in nanoseconds)."""
    values: list
    """Each row's value, as Python data (a list per row for batch components)."""

    def array(self) -> np.ndarray:
        """The values as one float array (rows, ...); rows must have equal shapes."""
        return np.asarray(self.values, dtype=np.float64)


@dataclasses.dataclass(frozen=True)
class RecordedPath:
    """One episode's trajectory as recorded."""

    seed: int
    track: str
    episode: int
    """The caller's episode number."""
    outcome: str
    """The last decision's outcome."""
    qpos: np.ndarray
    """The logged qpos rows (n, nq), in time order, without repeats."""
    decision_rows: np.ndarray
    """Indices into ``qpos`` of each decision's start, then of the final row."""
    sim_time: np.ndarray
    """Seconds on the ``sim_time`` timeline of each row."""
    task: str
    task_file: str
    """The task file where the recording says it is (relative paths resolved from the
    recording's folder); empty for a bundled task, which ``task`` names."""


@dataclasses.dataclass(frozen=True)
class _Part:
    """The rows of one component in one chunk."""

    times: dict[str, np.ndarray]
    row_ids: pa.Array
    values: list


class Recording:
    """What a recording holds, read back with rerun's own reader (``rerun.chunk.RrdReader``)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        reader, store = _open(self.path)
        self.application_id = store.application_id
        self.recording_id = store.recording_id
        self.blueprints = len(reader.blueprints())
        self.static: dict[str, dict[str, list]] = {}
        self.timelines: set[str] = set()
        self._parts: dict[tuple[str, str], list[_Part]] = {}
        with _named(self.path):
            for chunk in reader.stream(store=store):
                self._add(chunk)

    def _add(self, chunk) -> None:
        """File one chunk's columns: static values by entity, temporal rows by (entity, component)."""
        batch = chunk.to_record_batch()
        self.timelines.update(chunk.timeline_names)
        times, row_ids, data = {}, None, {}
        for field, column in zip(batch.schema, batch.columns):  # each column's kind is in its metadata
            meta = field.metadata or {}
            kind = meta.get(b"rerun:kind", b"").decode()
            if kind == "index":
                times[meta.get(b"rerun:index_name", field.name.encode()).decode()] = _int_times(column)
            elif kind == "control":  # the row ids
                row_ids = column
            elif kind == "data":
                data[field.name] = column.to_pylist()
        for name, values in data.items():
            if chunk.is_static:
                self.static.setdefault(chunk.entity_path, {})[name] = values[-1]
            else:
                self._parts.setdefault((chunk.entity_path, name), []).append(_Part(times, row_ids, values))

    @property
    def entities(self) -> set[str]:
        """Every entity path (with its leading slash) holding static or temporal data."""
        return set(self.static) | {e for e, _ in self._parts}

    def components(self, entity: str) -> set[str]:
        entity = _slash(entity)
        return set(self.static.get(entity, {})) | {c for e, c in self._parts if e == entity}

    def column(self, entity: str, component: str, *, timeline: str = "sim_time") -> Column:
        """The temporal rows of ``entity``'s ``component`` that have ``timeline``, sorted by it
        (rows at one time stay in the order they were logged)."""
        entity = _slash(entity)
        parts = [p for p in self._parts.get((entity, component), []) if timeline in p.times]
        if not parts:
            raise KeyError(f"{self.path}: no {component!r} of {entity!r} on the {timeline!r} timeline")
        names = set.intersection(*(set(p.times) for p in parts))
        times = {n: np.concatenate([p.times[n] for p in parts]) for n in names}
        values = [v for p in parts for v in p.values]
        order = _time_then_log_order(times[timeline], pa.concat_arrays([p.row_ids for p in parts]))
        return Column({n: t[order] for n, t in times.items()}, [values[i] for i in order])

    @property
    def properties(self) -> dict[str, object]:
        """The recorder's own notes on the run (task, task file, timestep, settings)."""
        props = self.static.get("/__properties/rrcc", {})
        return {k.split(":")[-1]: _scalar(v) for k, v in props.items()}

    @property
    def seeds(self) -> list[int]:
        return sorted({int(e.split("/")[1][len("seed_") :]) for e in self.entities if e.startswith("/seed_")})

    def decisions(self, *, seed: int, track: str = "train") -> list[dict]:
        """Each logged decision's record (episode, step_in_episode, decision, steps, outcome,
        greedy, track_episode) with its start ``sim_time`` in nanoseconds, in time order."""
        entity = f"/seed_{seed}/{track}/decisions"
        keys = [c for e, c in self._parts if e == entity]
        if not keys:
            return []
        columns = {k: self.column(entity, k) for k in keys}
        start = next(iter(columns.values())).times["sim_time"]
        return [
            {"sim_time": int(start[i]), **{k.split(":")[-1]: _scalar(c.values[i]) for k, c in columns.items()}}
            for i in range(len(start))
        ]

    def trajectory(self, *, seed: int, track: str = "train") -> tuple[np.ndarray, np.ndarray]:
        """All logged qpos rows of a track (n, nq) and their ``sim_time`` in nanoseconds."""
        column = self.column(f"/seed_{seed}/{track}/qpos", "Scalars:scalars")
        return column.array(), column.times["sim_time"]

    def episode_path(self, *, seed: int | None = None, track: str = "greedy", episode: int = -1) -> RecordedPath:
        """One logged episode of a track (``episode`` counts the track's logged episodes; -1 the
        last); with ``track="greedy"`` and no greedy episode logged, the training track's.
        By default: the last greedy episode of the first seed."""
        seeds = self.seeds
        if not seeds:
            raise ValueError(f"{self.path}: no seed logged a decision")
        seed = seeds[0] if seed is None else seed
        records = self.decisions(seed=seed, track=track)
        if not records and track == "greedy":
            track, records = "train", self.decisions(seed=seed, track="train")
        if not records:
            raise ValueError(f"{self.path}: seed {seed} logged no {track} decision")
        logged = sorted({r["track_episode"] for r in records})
        try:
            chosen = logged[episode]
        except IndexError:
            raise ValueError(
                f"{self.path}: seed {seed} logged {len(logged)} {track} episodes, found episode={episode}"
            ) from None
        mine = [r for r in records if r["track_episode"] == chosen]
        later = [r["sim_time"] for r in records if r["track_episode"] > chosen]
        qpos, ns = self.trajectory(seed=seed, track=track)
        inside = (ns >= mine[0]["sim_time"]) & (ns < (later[0] if later else np.iinfo(np.int64).max))
        qpos, ns = qpos[inside], ns[inside]
        starts = np.searchsorted(ns, [r["sim_time"] for r in mine], side="right") - 1
        props = self.properties
        return RecordedPath(
            seed=seed,
            track=track,
            episode=int(mine[0]["episode"]),
            outcome=str(mine[-1]["outcome"]),
            qpos=qpos,
            decision_rows=np.append(starts, len(qpos) - 1),
            sim_time=ns * 1e-9,
            task=str(props.get("task", "")),
            task_file=_resolved(self.path, props),
        )


def read_recording(path: str | Path) -> Recording:
    """Read an .rrd written by :class:`rrcc.view.recording.Recorder` (or any rerun recording) into memory."""
    return Recording(path)


def read_curves(path: str | Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Each seed's learning curve in a recording, read alone (rerun's stream filter skips the
    rest of the file): seed -> (decisions, reward over the last 100 decisions), by decision."""
    path = Path(path)
    reader, store = _open(path)
    found: dict[int, list[tuple[np.ndarray, list]]] = {}
    with _named(path):
        for chunk in reader.stream(store=store).filter(content="/curves/**", has_timeline="decision"):
            if not chunk.entity_path.endswith("/reward_100"):
                continue
            batch = chunk.to_record_batch()
            seed = int(chunk.entity_path.split("/")[2][len("seed_") :])
            for field, column in zip(batch.schema, batch.columns):
                meta = field.metadata or {}
                if meta.get(b"rerun:kind") == b"index" and meta.get(b"rerun:index_name", b"").decode() == "decision":
                    decisions = _int_times(column)
                elif meta.get(b"rerun:kind") == b"data" and field.name == "Scalars:scalars":
                    values = [v[0] for v in column.to_pylist()]
            found.setdefault(seed, []).append((decisions, values))
    curves = {}
    for seed, parts in sorted(found.items()):
        decisions = np.concatenate([d for d, _ in parts])
        values = np.array([v for _, vs in parts for v in vs], dtype=np.float64)
        order = np.argsort(decisions, kind="stable")
        curves[seed] = (decisions[order], values[order])
    return curves


def _open(path: Path):
    """rerun's reader on ``path`` and its first recording store; RecordingError naming the file
    when it is missing, empty, truncated or not a recording."""
    from rerun.chunk import RrdReader

    if not path.is_file():
        raise RecordingError(f"{path}: no such recording (.rrd) file")
    with _named(path):
        reader = RrdReader(path)
        stores = reader.recordings()
    if not stores:
        raise RecordingError(f"{path}: not a rerun recording (no recording store in it)")
    return reader, stores[0]


@contextlib.contextmanager
def _named(path: Path) -> Iterator[None]:
    """Turns rerun's errors while reading ``path`` into a RecordingError naming it."""
    try:
        yield
    except (RuntimeError, ValueError) as err:
        # rerun-sdk 0.41 raises RuntimeError ("Failed to read RRD file at ...: Failed to decode
        # frame: ...") for an empty, truncated or foreign file
        if isinstance(err, RecordingError):
            raise
        size = path.stat().st_size if path.is_file() else 0
        why = str(err).split(": ", 1)[-1] if str(err).startswith("Failed to read RRD file") else str(err)
        raise RecordingError(
            f"{path}: not a readable rerun recording ({size:,} bytes; expected an .rrd written by "
            f"rerun-sdk 0.41, found: {why})"
        ) from None


def _resolved(path: Path, props: dict) -> str:
    """The recording's task file on this machine: relative paths (rrcc's recordings hold
    only those) from the recording's folder through its run folder; "" for a bundled task
    or none named."""
    task_file = str(props.get("task_file", "") or "")
    if not task_file or task_file.startswith(BUNDLED):
        return ""
    return str((path.parent / str(props.get("run_folder", ".") or ".") / task_file).resolve())


def _slash(entity: str) -> str:
    return entity if entity.startswith("/") else "/" + entity


def _int_times(column: pa.Array) -> np.ndarray:
    if pa.types.is_duration(column.type) or pa.types.is_timestamp(column.type):
        column = column.cast(pa.int64())
    return np.asarray(column.to_numpy(zero_copy_only=False), dtype=np.int64)


def _time_then_log_order(times: np.ndarray, row_ids: pa.Array) -> np.ndarray:
    """The order of rows by time, rows at one time in the order they were logged (their row ids).

    Rerun 0.41.0 has no public call that orders rows by row id: its row ids are TUIDs (time,
    then a counter) stored as 16 big-endian bytes, so comparing the bytes orders them.
    """
    table = pa.table({"time": times, "row": row_ids})
    return pc.sort_indices(table, sort_keys=[("time", "ascending"), ("row", "ascending")]).to_numpy()


def _scalar(value):
    return value[0] if isinstance(value, list) and len(value) == 1 else value
