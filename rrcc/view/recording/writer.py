"""The writer: a :class:`Recorder` logs a task's scene once, then decisions and learning curves.

Everything goes through one explicit ``rr.RecordingStream``; nothing touches
rerun's global recording. Rows are buffered per track and sent as columns
(``send_columns``), far cheaper than one ``log`` call per physics step. The
entity layout and the timelines are described in ``rrcc.view.recording``.
"""

from __future__ import annotations

import dataclasses
import os
import re
import uuid
import warnings
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

from rrcc import resources
from rrcc.env.environment import OUTCOMES, Decision
from rrcc.env.names import geom_label
from rrcc.env.taskfile import TaskSpec
from rrcc.view import geometry
from rrcc.view.recording.layout import SERIES, TRACKS, blueprint
from rrcc.view.recording.reader import BUNDLED
from rrcc.view.recording.shapes import (
    geom_rgba,
    geom_shape,
    qpos_names,
    rgba8,
    robot_groups,
    strip_columns,
    xyzw,
)
from rrcc.view.recording.viewer import grpc_url, spawn_viewer

_TRAIL_COLOURS = {"train": ((0.55, 0.2, 0.05), (0.8, 0.1, 0.1)), "greedy": ((0.05, 0.2, 0.55), (0.1, 0.45, 0.95))}
_GREEDY_RGBA = (0.2, 0.45, 0.95, 1.0)
_GOAL_RGBA = (0.2, 0.8, 0.3, 0.35)


def _trail_style(g: int) -> dict[tuple[bool, bool], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per (greedy, with path) the strips' lengths, colours and radii of a trail drawing of a
    robot with g geoms: g segments, then (with path) the path and g more segments; the path's
    length is filled in per drawing."""
    style = {}
    for greedy in (False, True):
        dark, accent = (_rgba32(c) for c in _TRAIL_COLOURS[TRACKS[greedy]])
        style[greedy, False] = (np.full(g, 2), np.full(g, dark, np.uint32), np.full(g, 0.004))
        style[greedy, True] = (
            np.r_[np.full(g, 2), 0, np.full(g, 2)],
            np.r_[np.full(g, dark, np.uint32), np.uint32(accent), np.full(g, dark, np.uint32)],
            np.r_[np.full(g, 0.004), 0.002, np.full(g, 0.004)],
        )
    return style


def _rgba32(rgb) -> int:
    """An opaque colour as rerun's packed 0xRRGGBBAA."""
    r, g, b = rgba8(rgb)[:3].tolist()
    return (r << 24) | (g << 16) | (b << 8) | 255


@dataclasses.dataclass
class _Seed:
    clock: int = 0  # physics steps (and reset / put-back ticks) so far
    last_train_decision: int = -1
    last_train_episode: int = -1
    greedy_after: tuple[int, int] | None = None  # (decision, episode) the current greedy run follows
    greedy_decisions: int = 0  # decisions and episodes of that greedy run so far
    greedy_episodes: int = 0


@dataclasses.dataclass
class _Track:
    """One seed's training or greedy robot: what is logged for it, buffered until a flush."""

    root: str
    last_qpos: np.ndarray | None = None
    last_decision: int | None = None  # where its last decision is on the ``decision`` timeline
    episodes: int = 0
    rows: int = 0  # physics-step rows buffered
    steps: list = dataclasses.field(default_factory=list)  # (times, xpos, xmat, quat, qpos) per decision
    starts: list = dataclasses.field(default_factory=list)  # (times, info) at each decision's start
    ends: list = dataclasses.field(default_factory=list)  # (times, q, td, outcome, steps, text) at its end
    trail: dict = dataclasses.field(default_factory=dict)  # slot -> [(times, strips, colours, radii)]


class Recorder:
    """Logs a task's scene once, then decisions and learning curves, to a rerun recording."""

    def __init__(
        self,
        spec: TaskSpec,
        path: str | Path | None = None,
        *,
        spawn: bool = False,
        viewer: str | None = None,
        episodes_every: int = 50,
        step_stride: int = 1,
        recording_name: str | None = None,
        application_id: str | None = None,
        greedy: bool = True,
        trail: int = 25,
        recording_id: str | None = None,
        root: str | Path | None = None,
    ):
        """Write an .rrd at ``path`` and/or stream to a viewer: the one at ``viewer`` (an
        address, HOST:PORT or rerun+http://HOST:PORT/proxy) or, with ``spawn``, one started
        for this Recorder on a free port of its own (a viewer that cannot be started is a
        warning); never to a viewer found on rerun's default port. Log every
        ``episodes_every``-th training episode (0: none) and, when ``greedy``, every greedy
        evaluation; every ``step_stride``-th physics step of each logged decision (always its
        first and last); keep the last ``trail`` decisions of an episode drawn. The application
        id is the recording's own (its name and id: the viewer keeps a blueprint per application);
        the paths in its properties are relative to ``root`` (default: the recording's folder)."""
        for name, value, low in (
            ("episodes_every", episodes_every, 0),
            ("step_stride", step_stride, 1),
            ("trail", trail, 1),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"Recorder: expected {name} an integer >= {low}, found {value!r}")
        if path is None and not spawn and viewer is None:
            raise ValueError("Recorder: expected a path to write to, a viewer or spawn=True, found none")
        self.spec = spec
        self.path = Path(path) if path is not None else None
        self.episodes_every, self.step_stride, self.greedy, self.trail = episodes_every, step_stride, greedy, trail
        self._dt_ns = int(round(spec.model.opt.timestep * 1e9))
        self._kin = geometry.Kinematics.of_robot(spec)
        self._axes = geometry.geom_axes(spec.model, self._kin.geoms)
        self._names = [geom_label(spec.model, g) for g in self._kin.geoms]
        self._groups = robot_groups(spec.model, self._kin.geoms, self._names)
        self._trail_style = _trail_style(len(self._axes))
        self.flush_rows = 20_000  # physics-step rows a track buffers before sending them
        self._seeds: dict[int, _Seed] = {}
        self._tracks: dict[tuple[int, str], _Track] = {}
        recording_id = recording_id or str(uuid.uuid4())
        # rerun 0.41 takes letters, digits, spaces, '-' and '_' in an application id as they are
        own = re.sub(r"[^A-Za-z0-9 _-]", "-", f"{recording_name or spec.name} {recording_id[:8]}")
        self.application_id = application_id or own
        self._rec = rr.RecordingStream(self.application_id, recording_id=recording_id)
        self._rec.set_log_time_enabled(False)
        self._closed = not self._open_sinks(spawn, viewer)
        if self._closed:
            warnings.warn("Recorder: no viewer and no file: nothing will be recorded", stacklevel=2)
            return
        self._send_properties(recording_name, Path(root) if root is not None else None)
        self._log_scene()
        self._rec.send_blueprint(blueprint(spec, []))

    def _send_properties(self, recording_name: str | None, root: Path | None) -> None:
        """The recording's name and what the reader needs to know of the task and the logging.
        Paths are relative: the task and model files to ``root`` (``bundled:NAME`` for rrcc's
        own, which the task's name finds), ``root`` to the recording's folder."""
        spec = self.spec
        here = self.path.parent if self.path is not None else Path.cwd()
        root = root if root is not None else here
        if recording_name:
            self._rec.send_recording_name(recording_name)
        self._rec.send_property(
            "rrcc",
            rr.AnyValues(
                task=spec.name,
                task_file=_relative(spec.path, root),
                model_file=_relative(spec.model_path, root),
                run_folder=os.path.relpath(root.resolve(), here.resolve()),
                timestep=float(spec.model.opt.timestep),
                episodes_every=self.episodes_every,
                step_stride=self.step_stride,
                robot_geoms=self._names,
            ),
        )

    def _open_sinks(self, spawn: bool, viewer: str | None) -> bool:
        """Point the stream at the file and/or a viewer (the one named, else one spawned);
        False when there is neither."""
        sinks = [rr.FileSink(self.path)] if self.path is not None else []
        if viewer is None and spawn:
            viewer = spawn_viewer()
        if viewer is not None:
            sinks.append(rr.GrpcSink(grpc_url(viewer)))
        if not sinks:
            return False
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._rec.set_sinks(*sinks)
        return True

    # --- what to log ------------------------------------------------------
    def wants_episode(self, episode: int, *, greedy: bool = False) -> bool:
        """Whether an episode is logged: every ``episodes_every``-th training episode (0 included)
        and every greedy evaluation (when the Recorder was made with ``greedy=True``)."""
        if greedy:
            return self.greedy
        return self.episodes_every > 0 and episode >= 0 and episode % self.episodes_every == 0

    # --- the scene --------------------------------------------------------
    def _log_scene(self) -> None:
        """The fixed geoms in their shapes and poses (``rrcc.view.geometry.fixed_scene``) and the goal box."""
        spec, model, rec = self.spec, self.spec.model, self._rec
        scene = geometry.fixed_scene(spec)
        data = scene.data
        for part, geoms in scene.parts.items():
            for g in geoms.tolist():
                shape = geom_shape(model, g, geom_rgba(model, g))
                if shape is None:
                    continue
                quat = np.empty(4)
                mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
                rec.log(
                    f"scene/{part}/{geom_label(model, g)}",
                    shape,
                    rr.Transform3D(translation=data.geom_xpos[g], quaternion=xyzw(quat)),
                    static=True,
                )
        low, high = spec.goal_low.astype(float), spec.goal_high.astype(float)
        if low.size == 2:  # a 2-D goal box: draw it as thick as its marker geom (or the robot)
            marker = scene.goal_markers[0] if len(scene.goal_markers) else -1
            half = model.geom_aabb[marker, 5] if marker >= 0 else 0.05
            z = data.geom_xpos[marker, 2] if marker >= 0 else 0.0
            low, high = np.append(low, z - half), np.append(high, z + half)
        rec.log(
            "scene/goal",
            rr.Boxes3D(
                mins=[low[:3]], sizes=[(high - low)[:3]], labels=["goal"], colors=[rgba8(_GOAL_RGBA)], fill_mode="solid"
            ),
            static=True,
        )

    def _track(self, seed: int, greedy: bool, ns: int, decision: int, episode: int) -> _Track:
        key = (seed, TRACKS[greedy])
        track = self._tracks.get(key)
        if track is not None:
            return track
        track = self._tracks[key] = _Track(root=f"seed_{seed}/{key[1]}")
        # The robot's shapes are logged at its first row, not static: before that the track
        # has no pose, and a shape without one would stand at the world origin.
        self._set_time(ns, decision, episode)
        for group in self._groups:
            self._rec.log(
                f"{track.root}/robot/{group.entity}",
                group.shape(self.spec.model, self._kin.geoms, self._names, _GREEDY_RGBA if greedy else None),
            )
        names = [f"{n} ({key[1]})" for n in qpos_names(self.spec.model)]
        self._rec.log(f"{track.root}/qpos", rr.SeriesLines(names=names), static=True)
        for name, (label, colours) in SERIES.items():
            self._rec.log(
                f"{track.root}/scalars/{name}",
                rr.SeriesLines(names=[f"{label} ({key[1]})"], colors=[rgba8(colours[key[1]])]),
                static=True,
            )
        self._rec.log(
            f"{track.root}/scalars/outcome",
            rr.SeriesPoints(
                names=["outcome: " + ", ".join(f"{i} {o}" for i, o in enumerate(OUTCOMES))],
                markers=["circle"],
                marker_sizes=[2.0],
            ),
            static=True,
        )
        return track

    def _seed(self, seed: int) -> _Seed:
        state = self._seeds.get(seed)
        if state is None:
            state = self._seeds[seed] = _Seed()
            for name, label in (("reward_100", "reward/100"), ("episode_length", "episode length")):
                series = rr.SeriesLines(names=[f"{label}, seed {seed}"])
                self._rec.log(f"curves/seed_{seed}/{name}", series, static=True)
            self._rec.send_blueprint(blueprint(self.spec, sorted(self._seeds)))
        return state

    # --- decisions --------------------------------------------------------
    def log_decision(
        self,
        *,
        seed: int,
        episode: int,
        decision: int,
        step_in_episode: int,
        record: Decision,
        q: float | None,
        td: float | None,
        greedy: bool = False,
    ) -> None:
        """Log one decision (if its episode is wanted; otherwise only advance the seed's clock):
        the robot at every ``step_stride``-th physics step, its decision point and the reaching
        point's path into the trail, and its outcome, Q of the chosen action and TD error."""
        if self._closed:
            return
        state = self._seed(seed)
        first = step_in_episode == 0
        start = self._advance_clock(state, record, first=first, decision=None if greedy else decision)
        if not greedy:
            state.last_train_episode = max(state.last_train_episode, episode)
        if not self.wants_episode(episode, greedy=greedy):
            return
        rows = self._logged_rows(record)
        ns = (start + rows) * self._dt_ns  # the put-back row (steps + 1) comes one tick after the last step
        at = _greedy_place(state, first) if greedy else (decision, episode)
        track = self._track(seed, greedy, int(ns[0]), *at)
        if first:
            track.episodes += 1
            self._set_time(ns[0], *at)
            self._rec.log(f"{track.root}/trail", rr.Clear(recursive=True))
            if track.last_decision is not None and at[0] > track.last_decision + 1:
                self._break_series(track, int(ns[0]) - 1, at[0] - 1, at[1] - 1)
        track.last_decision = at[0]
        self._buffer_decision(
            track, record, rows, ns, at, greedy=greedy, info=(episode, step_in_episode, decision), q=q, td=td
        )
        if track.rows >= self.flush_rows:
            self._flush(track)

    def _break_series(self, track: _Track, ns: int, decision: int, episode: int) -> None:
        """End a track's line series before an episode that does not follow the last one logged
        (the episodes between were not logged): a Clear there leaves a gap in the plots."""
        self._set_time(ns, decision, episode)
        for entity in ("qpos", *(f"scalars/{name}" for name in SERIES)):
            self._rec.log(f"{track.root}/{entity}", rr.Clear(recursive=False))

    @staticmethod
    def _advance_clock(state: _Seed, record: Decision, *, first: bool, decision: int | None) -> int:
        """Move the seed's clock past one decision (a reset tick before an episode's first, a
        put-back tick after a collision); return the tick the decision starts at. ``decision``:
        the training decision's number, None for a greedy one."""
        start = state.clock + first
        state.clock = start + int(record.steps) + _collided(record)
        if decision is not None:
            state.last_train_decision = max(state.last_train_decision, decision)
        return start

    def _logged_rows(self, record: Decision) -> np.ndarray:
        """The rows of a decision's qpos that are logged: every ``step_stride``-th physics step,
        always the last, and the put-back row after a collision."""
        steps = int(record.steps)
        rows = np.arange(0, steps + 1, self.step_stride)
        if rows[-1] != steps:
            rows = np.append(rows, steps)
        if _collided(record):
            rows = np.append(rows, steps + 1)
        return rows

    def _buffer_decision(
        self,
        track: _Track,
        record: Decision,
        rows: np.ndarray,
        ns: np.ndarray,
        at: tuple[int, int],
        *,
        greedy: bool,
        info: tuple[int, int, int],
        q: float | None,
        td: float | None,
    ) -> None:
        """Buffer one wanted decision's rows: poses and qpos, its record at its start, its
        scalars and log line at its end, and its trail drawings. ``at``: the decision's place
        on the ``decision`` and ``episode`` timelines; ``info``: the caller's numbers."""
        episode, step_in_episode, decision = info
        first, steps = step_in_episode == 0, int(record.steps)
        qpos = record.qpos[rows]
        poses = self._kin(qpos)
        keep = 0
        if not first and track.last_qpos is not None and np.array_equal(qpos[0], track.last_qpos):
            keep = 1  # the previous decision's last row, already logged at this very time
        at_start, at_end = (int(ns[0]), *at), (int(ns[-1]), *at)
        track.steps.append(
            (
                (ns[keep:], *at),
                poses.xpos[keep:],
                poses.xmat[keep:],
                poses.body_quat[keep:],
                qpos[keep:],
            )
        )
        track.rows += len(rows) - keep
        track.starts.append(
            (at_start, (episode, step_in_episode, decision, steps, record.outcome, greedy, track.episodes - 1))
        )
        q_text = "" if q is None else f", Q {q:.4f}"
        td_text = "" if td is None else f", TD {td:+.4f}"
        where = f"greedy evaluation {track.episodes}" if greedy else f"episode {episode}"
        text = f"{where} decision {step_in_episode}: {record.outcome} after {steps} steps{q_text}{td_text}"
        track.ends.append((at_end, q, td, OUTCOMES.index(record.outcome), steps, text))
        k = step_in_episode % self.trail
        if first:  # the decision point, while the decision runs (later ones: the previous slot's end)
            self._add_trail(track, k, at_start, poses, greedy, path=False)
        self._add_trail(track, k, at_end, poses, greedy, path=True)
        track.last_qpos = record.qpos[-1]

    def _add_trail(
        self, track: _Track, slot: int, at: tuple, poses: geometry.Poses, greedy: bool, *, path: bool
    ) -> None:
        """Buffer one drawing of a trail slot: the robot at the decision's start as segments and,
        with ``path``, the reaching point's path and the robot where the decision left it."""
        rows = [0, len(poses.xpos) - 1] if path else [0]
        ends = geometry.segments(poses.xpos[rows], poses.xmat[rows], self._axes).reshape(-1, 3)
        g = len(self._axes)
        lengths, colours, radii = self._trail_style[greedy, path]
        if path:
            points = np.vstack([ends[: 2 * g], poses.point, ends[2 * g :]])
            lengths = lengths.copy()
            lengths[g] = len(poses.point)
        else:
            points = ends
        track.trail.setdefault(slot, []).append((at, points, lengths, colours, radii))

    # --- sending the buffered rows ------------------------------------------
    def _flush(self, track: _Track) -> None:
        """Send a track's buffered rows as columns: one send_columns per entity and component
        group, which costs a fraction of one log call per row."""
        if not track.steps and not track.trail:
            return
        if track.steps:
            self._send_steps(track)
        if track.starts:
            self._send_starts(track)
        if track.ends:
            self._send_ends(track)
        for slot, drawings in sorted(track.trail.items()):
            times = self._time_columns(*_join_times([d[0] for d in drawings]))
            self._rec.send_columns(f"{track.root}/trail/d{slot:03d}", indexes=times, columns=strip_columns(drawings))
        track.steps, track.starts, track.ends, track.trail, track.rows = [], [], [], {}, 0

    def _send_steps(self, track: _Track) -> None:
        """The robot's instance poses (on every timeline) and the full qpos (on ``sim_time``
        only: on the others a decision's rows share one time, and the lines would stack
        vertically) at every buffered physics-step row."""
        times = self._time_columns(*_join_times([t for t, *_ in track.steps]))
        xpos = np.concatenate([x for _, x, _, _, _ in track.steps])
        xmat = np.concatenate([x for _, _, x, _, _ in track.steps])
        quat = geometry.quat_mul(np.concatenate([x for _, _, _, x, _ in track.steps]), self._kin.geom_quat)
        for group in self._groups:
            self._rec.send_columns(
                f"{track.root}/robot/{group.entity}",
                indexes=times,
                columns=group.pose_columns(self.spec.model, self._kin.geoms, xpos, xmat, quat),
            )
        self._rec.send_columns(
            f"{track.root}/qpos",
            indexes=times[:1],
            columns=rr.Scalars.columns(scalars=np.concatenate([x for *_, x in track.steps])),
        )

    def _send_starts(self, track: _Track) -> None:
        """Each buffered decision's record, at its start."""
        times = self._time_columns(*_join_times([t for t, _ in track.starts]))
        info = list(zip(*(i for _, i in track.starts)))
        self._rec.send_columns(
            f"{track.root}/decisions",
            indexes=times,
            columns=rr.AnyValues.columns(
                episode=np.array(info[0], np.int64),
                step_in_episode=np.array(info[1], np.int64),
                decision=np.array(info[2], np.int64),
                steps=np.array(info[3], np.int64),
                outcome=list(info[4]),
                greedy=np.array(info[5], bool),
                track_episode=np.array(info[6], np.int64),
            ),
        )

    def _send_ends(self, track: _Track) -> None:
        """Each buffered decision's scalars (those given) and log line, at its end."""
        ns, decision, episode = _join_times([e[0] for e in track.ends])
        for name, column in (("q", 1), ("td", 2), ("outcome", 3), ("steps", 4)):
            given = np.array([e[column] is not None for e in track.ends])
            if given.any():
                values = np.array([e[column] for e in track.ends if e[column] is not None], dtype=np.float64)
                self._rec.send_columns(
                    f"{track.root}/scalars/{name}",
                    indexes=self._time_columns(ns[given], decision[given], episode[given]),
                    columns=rr.Scalars.columns(scalars=values),
                )
        self._rec.send_columns(
            f"{track.root}/log",
            indexes=self._time_columns(ns, decision, episode),
            columns=rr.TextLog.columns(text=[e[5] for e in track.ends]),
        )

    @staticmethod
    def _time_columns(ns, decision, episode) -> list[rr.TimeColumn]:
        """The three timelines' columns for rows at ``ns`` (scalars broadcast)."""
        ns = np.atleast_1d(np.asarray(ns, dtype=np.int64))
        return [
            rr.TimeColumn("sim_time", duration=ns.astype("timedelta64[ns]")),
            rr.TimeColumn("decision", sequence=np.broadcast_to(np.asarray(decision, np.int64), ns.shape)),
            rr.TimeColumn("episode", sequence=np.broadcast_to(np.asarray(episode, np.int64), ns.shape)),
        ]

    def _set_time(self, ns: int, decision: int, episode: int) -> None:
        self._rec.set_time("sim_time", duration=np.timedelta64(int(ns), "ns"))
        self._rec.set_time("decision", sequence=int(decision))
        self._rec.set_time("episode", sequence=int(episode))

    # --- learning curves --------------------------------------------------
    def log_curve(self, *, seed: int, decision: int, reward_100: float, episode_length: int | None = None) -> None:
        """One point of the seed's learning curves, on the ``decision`` timeline: the reward summed
        over the last 100 decisions and, if given, the length of the last finished episode."""
        if self._closed:
            return
        state = self._seed(seed)
        state.last_train_decision = max(state.last_train_decision, decision)
        self._rec.reset_time()
        self._rec.set_time("decision", sequence=int(decision))
        self._rec.log(f"curves/seed_{seed}/reward_100", rr.Scalars(float(reward_100)))
        if episode_length is not None:
            self._rec.log(f"curves/seed_{seed}/episode_length", rr.Scalars(float(episode_length)))
        self._rec.reset_time()

    # --- the end ------------------------------------------------------------
    def flush(self) -> None:
        """Send every buffered row to the file / viewer now (a checkpoint does, so that a
        kill after it loses none of the recording); logging goes on."""
        if self._closed:
            return
        for track in self._tracks.values():
            self._flush(track)
        self._rec.flush()

    def close(self) -> None:
        """Flush everything to the file / viewer and detach; safe to call twice."""
        if self._closed:
            return
        for track in self._tracks.values():
            self._flush(track)
        self._closed = True
        self._rec.flush()
        self._rec.disconnect()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _greedy_place(state: _Seed, first: bool) -> tuple[int, int]:
    """Where a greedy decision goes on the ``decision`` and ``episode`` timelines: after the last
    training decision and episode seen for its seed, one decision (and episode) after another."""
    after = (state.last_train_decision, state.last_train_episode)
    if state.greedy_after != after:  # training went on since the last greedy evaluation
        state.greedy_after, state.greedy_decisions, state.greedy_episodes = after, 0, 0
    state.greedy_episodes += first
    state.greedy_decisions += 1
    return after[0] + state.greedy_decisions, after[1] + max(state.greedy_episodes, 1)


def _relative(path: Path, root: Path) -> str:
    """A task or model file as a recording names it: relative to ``root`` (the run folder), or
    ``bundled:NAME`` for one of rrcc's own (found again by the task's name on any machine)."""
    path = path.resolve()
    if any(path.is_relative_to(resources.bundled_dir(kind).resolve()) for kind in ("tasks", "models")):
        return f"{BUNDLED}{path.name}"
    return os.path.relpath(path, root.resolve())


def _collided(record: Decision) -> bool:
    """Whether a decision ended in a collision: its qpos has the put-back row after its steps."""
    return len(record.qpos) == int(record.steps) + 2


def _join_times(times: list[tuple]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate (ns, decision, episode) entries (ns a scalar or an array) into three row arrays."""
    ns = [np.atleast_1d(np.asarray(t[0], dtype=np.int64)) for t in times]
    sizes = [len(n) for n in ns]
    return (
        np.concatenate(ns),
        np.repeat([t[1] for t in times], sizes).astype(np.int64),
        np.repeat([t[2] for t in times], sizes).astype(np.int64),
    )
