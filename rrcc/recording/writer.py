"""Rerun recordings of training: what the robot did, decision by decision (issue 5).

This is the only module that imports rerun (pinned: rerun-sdk 0.41.0; its API
changes between releases). Everything goes through one explicit
``rr.RecordingStream``; nothing touches rerun's global recording.

A :class:`Recorder` writes one recording (an ``.rrd`` file, and/or a spawned
viewer). It can hold several seeds (entity paths start with ``seed_<n>``);
``rrcc.train`` writes one file per seed, each its own recording, and
``review`` opens them side by side. Give Recorders the same ``recording_id``
to have the viewer merge their files into one recording.

Entity layout::

    scene/walls/<geom>, scene/obstacles/<geom>   static: the task's obstacle geoms, real shapes
    scene/fixed/<geom>                           static: other fixed geoms (e.g. the arm's base)
    scene/goal                                   static: the TaskSpec's goal box
    seed_<n>/<track>/robot/<geom>                each robot geom: its shape, then one
                                                 Transform3D per logged physics step
    seed_<n>/<track>/qpos                        full qpos per logged physics step (Scalars)
    seed_<n>/<track>/trail/d<k>                  decision k of the current episode: the robot
                                                 at its decision point (dark) and the path of
                                                 the reaching point during it (LineStrips3D)
    seed_<n>/<track>/decisions                   per decision (at its start): episode,
                                                 step_in_episode, decision, steps, outcome, greedy
    seed_<n>/<track>/scalars/{q,td,outcome,steps}  per decision (at its end)
    seed_<n>/<track>/log                         one line of text per decision
    curves/seed_<n>/{reward_100,episode_length}  learning curves (``decision`` timeline only)

``<track>`` is ``train`` for training episodes and ``greedy`` for greedy evaluations,
so an evaluation never overwrites the training robot.

Timelines:

- ``sim_time`` (duration): the seed's physics steps × the model's timestep. Two
  instants that are not physics steps also take one step each, so that latest-at
  queries show them: the reset before an episode's first decision, and the put-back
  after a collision (the contact pose stays visible for one step). Decisions of
  episodes that are not logged still advance the clock when ``log_decision`` is
  called for them, so call it for every decision to keep ``sim_time`` the run's
  clock (it filters by itself); calling it only for wanted episodes also works, and
  then ``sim_time`` counts only the logged steps.
- ``decision`` (sequence): the caller's decision counter. A greedy evaluation is
  placed at the last training decision seen for its seed (it happened after it).
- ``episode`` (sequence): the caller's episode number (greedy evaluations: as given).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import uuid
import warnings
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from rrcc import pathplot
from rrcc.decisions import OUTCOMES, Decision
from rrcc.taskfile import TaskSpec

TRACKS = ("train", "greedy")
TIMELINES = ("sim_time", "decision", "episode")
_ROW_ID = "rerun.controls.RowId"
_GEOM = mujoco.mjtGeom
_TRAIL_COLOURS = {"train": ((0.55, 0.2, 0.05), (0.8, 0.1, 0.1)), "greedy": ((0.05, 0.2, 0.55), (0.1, 0.45, 0.95))}
_GREEDY_RGBA = (0.2, 0.45, 0.95, 1.0)


def _rgba(values) -> np.ndarray:
    return np.round(np.clip(np.asarray(values, dtype=np.float64), 0, 1) * 255).astype(np.uint8)


def _trail_style(g: int) -> dict[tuple[bool, bool], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per (greedy, with path) the strips' lengths, colours and radii of a trail drawing of a
    robot with g geoms: g segments, then (with path) the path and g more segments; the path's
    length is filled in per drawing."""
    style = {}
    for greedy in (False, True):
        dark, accent = (_rgba32(c) for c in _TRAIL_COLOURS[TRACKS[greedy]])
        style[greedy, False] = (np.full(g, 2), np.full(g, dark, np.uint32), np.full(g, 0.004))
        style[greedy, True] = (np.r_[np.full(g, 2), 0, np.full(g, 2)],
                               np.r_[np.full(g, dark, np.uint32), np.uint32(accent), np.full(g, dark, np.uint32)],
                               np.r_[np.full(g, 0.004), 0.002, np.full(g, 0.004)])
    return style


def _rgba32(rgb) -> int:
    """An opaque colour as rerun's packed 0xRRGGBBAA."""
    r, g, b = _rgba(rgb)[:3].tolist()
    return (r << 24) | (g << 16) | (b << 8) | 255


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def _geom_shape(model: mujoco.MjModel, geom: int, rgba) -> rr.AsComponents | None:
    """The geom as a rerun archetype in the geom's own frame; None for planes, height fields, SDFs."""
    kind, size = int(model.geom_type[geom]), model.geom_size[geom]
    colour = _rgba(rgba)
    if kind == _GEOM.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[colour], fill_mode="solid")
    if kind == _GEOM.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[colour], fill_mode="solid")
    if kind == _GEOM.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[colour], fill_mode="solid")
    if kind == _GEOM.mjGEOM_CAPSULE:  # rerun's capsule starts at its origin and runs along +z
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]],
                             colors=[colour])
    if kind == _GEOM.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[colour], fill_mode="solid")
    if kind == _GEOM.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        vert = model.mesh_vert[model.mesh_vertadr[mesh]:model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]]
        face = model.mesh_face[model.mesh_faceadr[mesh]:model.mesh_faceadr[mesh] + model.mesh_facenum[mesh]]
        corners = vert[face].astype(np.float32)  # flat shading: each face its own three vertices
        normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        return rr.Mesh3D(vertex_positions=corners.reshape(-1, 3),
                         triangle_indices=np.arange(3 * len(face), dtype=np.uint32).reshape(-1, 3),
                         vertex_normals=np.repeat(normals, 3, axis=0), albedo_factor=colour)
    return None


def _geom_rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    mat = int(model.geom_matid[geom])
    return model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]


@dataclasses.dataclass(frozen=True)
class _Group:
    """Robot geoms of one kind drawn as the instances of one entity (or one mesh geom alone):
    one row per physics step carries every instance's pose, far smaller than one entity per geom."""

    entity: str
    columns: np.ndarray  # which of the robot geoms (indices into Kinematics.geoms)
    kind: int

    def shape(self, model: mujoco.MjModel, geoms: np.ndarray, names: list[str], rgba) -> rr.AsComponents:
        """The instances' shapes, colours and names (their poses come per row)."""
        g = geoms[self.columns]
        size = model.geom_size[g]
        colours = [_rgba(rgba if rgba is not None else _geom_rgba(model, x)) for x in g]
        labels = [names[j] for j in self.columns]
        if self.kind == _GEOM.mjGEOM_CAPSULE:
            return rr.Capsules3D(lengths=2 * size[:, 1], radii=size[:, 0], colors=colours, labels=labels,
                                 show_labels=False)
        if self.kind == _GEOM.mjGEOM_CYLINDER:
            return rr.Cylinders3D(lengths=2 * size[:, 1], radii=size[:, 0], colors=colours, labels=labels,
                                  show_labels=False, fill_mode="solid")
        if self.kind == _GEOM.mjGEOM_BOX:
            return rr.Boxes3D(half_sizes=size, colors=colours, labels=labels, show_labels=False, fill_mode="solid")
        if self.kind in (_GEOM.mjGEOM_SPHERE, _GEOM.mjGEOM_ELLIPSOID):
            half = np.where(self.kind == _GEOM.mjGEOM_SPHERE, size[:, :1], size)
            return rr.Ellipsoids3D(half_sizes=half, colors=colours, labels=labels, show_labels=False,
                                   fill_mode="solid")
        return _geom_shape(model, int(g[0]), colours[0])  # a mesh

    def pose_columns(self, model: mujoco.MjModel, geoms: np.ndarray, xpos: np.ndarray, xmat: np.ndarray,
                     quat: np.ndarray) -> rr.ComponentColumnList:
        """Each row's instance poses from geom poses (rows, g, ...) of all robot geoms."""
        c = self.columns
        xpos, quat = xpos[:, c], _xyzw(quat[:, c])
        rows, k = xpos.shape[:2]
        if self.kind == _GEOM.mjGEOM_MESH:
            return rr.Transform3D.columns(translation=xpos[:, 0], quaternion=quat[:, 0])
        if self.kind == _GEOM.mjGEOM_CAPSULE:  # rerun's capsule starts at its origin and runs along +z
            base = xpos - model.geom_size[geoms[c], 1][None, :, None] * xmat[:, c][..., 2]
            columns = rr.Capsules3D.columns(translations=base.reshape(-1, 3), quaternions=quat.reshape(-1, 4))
        else:
            kind = {int(_GEOM.mjGEOM_CYLINDER): rr.Cylinders3D, int(_GEOM.mjGEOM_BOX): rr.Boxes3D}.get(
                self.kind, rr.Ellipsoids3D)
            columns = kind.columns(centers=xpos.reshape(-1, 3), quaternions=quat.reshape(-1, 4))
        return columns.partition(np.full(rows, k))


def _robot_groups(model: mujoco.MjModel, geoms: np.ndarray, names: list[str]) -> list[_Group]:
    """The robot's geoms grouped by kind: capsules, boxes, ... as one entity each; meshes alone."""
    plural = {int(_GEOM.mjGEOM_CAPSULE): "capsules", int(_GEOM.mjGEOM_CYLINDER): "cylinders",
              int(_GEOM.mjGEOM_BOX): "boxes", int(_GEOM.mjGEOM_SPHERE): "spheres",
              int(_GEOM.mjGEOM_ELLIPSOID): "ellipsoids"}
    kinds = model.geom_type[geoms].astype(int)
    groups = [_Group(name, np.flatnonzero(kinds == kind), kind)
              for kind, name in plural.items() if (kinds == kind).any()]
    groups += [_Group(names[j], np.array([j]), int(_GEOM.mjGEOM_MESH))
               for j in np.flatnonzero(kinds == _GEOM.mjGEOM_MESH)]
    skipped = [names[j] for j in range(len(geoms)) if kinds[j] not in plural and kinds[j] != _GEOM.mjGEOM_MESH]
    if skipped:
        warnings.warn(f"Recorder: robot geoms {', '.join(skipped)} are of a type rerun cannot draw; left out",
                      stacklevel=3)
    return groups


@dataclasses.dataclass
class _Seed:
    clock: int = 0  # physics steps (and reset / put-back ticks) so far
    last_train_decision: int = 0


@dataclasses.dataclass
class _Track:
    """One seed's training or greedy robot: what is logged for it, buffered until a flush."""

    root: str
    last_qpos: np.ndarray | None = None
    episodes: int = 0
    rows: int = 0  # physics-step rows buffered
    steps: list = dataclasses.field(default_factory=list)  # (times, xpos, xmat, quat, qpos) per decision
    starts: list = dataclasses.field(default_factory=list)  # (times, info) at each decision's start
    ends: list = dataclasses.field(default_factory=list)  # (times, q, td, outcome, steps, text) at its end
    trail: dict = dataclasses.field(default_factory=dict)  # slot -> [(times, strips, colours, radii)]


class Recorder:
    """Logs a task's scene once, then decisions and learning curves, to a rerun recording."""

    def __init__(self, spec: TaskSpec, path: str | Path | None = None, *, spawn: bool = False,
                 episodes_every: int = 50, step_stride: int = 1, recording_name: str | None = None,
                 application_id: str = "rrcc", greedy: bool = True, trail: int = 100,
                 recording_id: str | None = None):
        """Write an .rrd at ``path`` and/or stream to a spawned viewer (``spawn``; a viewer that
        cannot be started is a warning). Log every ``episodes_every``-th training episode
        (0: none) and, when ``greedy``, every greedy evaluation; every ``step_stride``-th
        physics step of each logged decision (always its first and last); keep the last
        ``trail`` decisions of an episode drawn."""
        for name, value, low in (("episodes_every", episodes_every, 0), ("step_stride", step_stride, 1),
                                 ("trail", trail, 1)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"Recorder: expected {name} an integer >= {low}, found {value!r}")
        if path is None and not spawn:
            raise ValueError("Recorder: expected a path to write to or spawn=True, found neither")
        self.spec = spec
        self.path = Path(path) if path is not None else None
        self.episodes_every, self.step_stride, self.greedy, self.trail = episodes_every, step_stride, greedy, trail
        self._dt_ns = int(round(spec.model.opt.timestep * 1e9))
        self._kin = pathplot.Kinematics.of_robot(spec)
        self._axes = pathplot.geom_axes(spec.model, self._kin.geoms)
        self._names = [pathplot.geom_name(spec.model, g) for g in self._kin.geoms]
        self._groups = _robot_groups(spec.model, self._kin.geoms, self._names)
        self._trail_style = _trail_style(len(self._axes))
        self.flush_rows = 20_000  # physics-step rows a track buffers before sending them
        self._seeds: dict[int, _Seed] = {}
        self._tracks: dict[tuple[int, str], _Track] = {}
        self._closed = False
        self._rec = rr.RecordingStream(application_id, recording_id=recording_id or str(uuid.uuid4()))
        self._rec.set_log_time_enabled(False)
        sinks = [rr.FileSink(self.path)] if self.path is not None else []
        if spawn and _spawn_viewer(self._rec):
            sinks.append(rr.GrpcSink())
        if not sinks:
            self._closed = True
            warnings.warn("Recorder: no viewer and no file: nothing will be recorded", stacklevel=2)
            return
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._rec.set_sinks(*sinks)
        if recording_name:
            self._rec.send_recording_name(recording_name)
        self._rec.send_property("rrcc", rr.AnyValues(
            task=spec.name, task_file=str(spec.path), model_file=str(spec.model_path),
            timestep=float(spec.model.opt.timestep), episodes_every=episodes_every, step_stride=step_stride,
            robot_geoms=self._names))
        self._log_scene()
        self._rec.send_blueprint(blueprint(spec, []))

    # --- what to log ------------------------------------------------------
    def wants_episode(self, episode: int, *, greedy: bool = False) -> bool:
        """Whether an episode is logged: every ``episodes_every``-th training episode (0 included)
        and every greedy evaluation (when the Recorder was made with ``greedy=True``)."""
        if greedy:
            return self.greedy
        return self.episodes_every > 0 and episode >= 0 and episode % self.episodes_every == 0

    # --- the scene --------------------------------------------------------
    def _log_scene(self) -> None:
        spec, model, rec = self.spec, self.spec.model, self._rec
        data = mujoco.MjData(model)
        data.qpos[:] = spec.initial_qpos
        mujoco.mj_kinematics(model, data)
        robot, obstacles = set(spec.robot_geoms.tolist()), set(spec.obstacle_geoms.tolist())
        goal_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "goal")
        for g in range(model.ngeom):
            name = pathplot.geom_name(model, g)
            if g in robot or g == goal_geom:
                continue
            shape = _geom_shape(model, g, _geom_rgba(model, g))
            if shape is None:
                continue
            part = ("walls" if name.startswith("wall") else "obstacles") if g in obstacles else "fixed"
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
            rec.log(f"scene/{part}/{name}", shape,
                    rr.Transform3D(translation=data.geom_xpos[g], quaternion=_xyzw(quat)), static=True)
        low, high = spec.goal_low.astype(float), spec.goal_high.astype(float)
        if low.size == 2:  # a 2-D goal box: draw it as thick as the goal geom (or the robot)
            half = model.geom_size[goal_geom, 2] if goal_geom >= 0 else 0.05
            low, high = np.append(low, -half), np.append(high, half)
        rec.log("scene/goal", rr.Boxes3D(mins=[low[:3]], sizes=[(high - low)[:3]], labels=["goal"],
                                         colors=[_rgba((0.2, 0.8, 0.3, 0.35))], fill_mode="solid"), static=True)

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
            self._rec.log(f"{track.root}/robot/{group.entity}",
                          group.shape(self.spec.model, self._kin.geoms, self._names, _GREEDY_RGBA if greedy else None))
        qnames = _qpos_names(self.spec.model)
        self._rec.log(f"{track.root}/qpos", rr.SeriesLines(names=qnames), static=True)
        self._rec.log(f"{track.root}/scalars/outcome",
                      rr.SeriesPoints(names=["outcome: " + ", ".join(f"{i} {o}" for i, o in enumerate(OUTCOMES))],
                                      markers=["circle"], marker_sizes=[2.0]), static=True)
        return track

    def _seed(self, seed: int) -> _Seed:
        state = self._seeds.get(seed)
        if state is None:
            state = self._seeds[seed] = _Seed()
            self._rec.log(f"curves/seed_{seed}/reward_100", rr.SeriesLines(names=[f"seed {seed}"]), static=True)
            self._rec.log(f"curves/seed_{seed}/episode_length", rr.SeriesLines(names=[f"seed {seed}"]),
                          static=True)
            self._rec.send_blueprint(blueprint(self.spec, sorted(self._seeds)))
        return state

    # --- decisions --------------------------------------------------------
    def log_decision(self, *, seed: int, episode: int, decision: int, step_in_episode: int, record: Decision,
                     q: float | None, td: float | None, greedy: bool = False) -> None:
        """Log one decision (if its episode is wanted; otherwise only advance the seed's clock):
        the robot at every ``step_stride``-th physics step, its decision point and the reaching
        point's path into the trail, and its outcome, Q of the chosen action and TD error."""
        if self._closed:
            return
        state = self._seed(seed)
        first = step_in_episode == 0
        steps = int(record.steps)
        collided = len(record.qpos) == steps + 2  # the put-back row
        start = state.clock + first
        state.clock = start + steps + collided
        if not greedy:
            state.last_train_decision = max(state.last_train_decision, decision)
        if not self.wants_episode(episode, greedy=greedy):
            return
        rows = np.arange(0, steps + 1, self.step_stride)
        if rows[-1] != steps:
            rows = np.append(rows, steps)
        if collided:
            rows = np.append(rows, steps + 1)
        ticks = rows  # the put-back row (steps + 1) comes one tick after the last step
        ns = (start + ticks) * self._dt_ns
        decision_t = state.last_train_decision if greedy else decision
        track = self._track(seed, greedy, int(ns[0]), decision_t, episode)
        if first:
            self._flush(track)  # the previous episode, so that its trail is cleared after it
            track.episodes += 1
            self._set_time(ns[0], decision_t, episode)
            self._rec.log(f"{track.root}/trail", rr.Clear(recursive=True))
        qpos = record.qpos[rows]
        poses = self._kin(qpos)
        keep = 0
        if not first and track.last_qpos is not None and np.array_equal(qpos[0], track.last_qpos):
            keep = 1  # the previous decision's last row, already logged at this very time
        at_start, at_end = (int(ns[0]), decision_t, episode), (int(ns[-1]), decision_t, episode)
        track.steps.append(((ns[keep:], decision_t, episode), poses.xpos[keep:], poses.xmat[keep:],
                            poses.body_quat[keep:], qpos[keep:]))
        track.rows += len(rows) - keep
        track.starts.append((at_start, (episode, step_in_episode, decision, steps, record.outcome, greedy,
                                        track.episodes - 1)))
        q_text = "" if q is None else f", Q {q:.4f}"
        td_text = "" if td is None else f", TD {td:+.4f}"
        text = (f"episode {episode} decision {step_in_episode} ({TRACKS[greedy]}): {record.outcome} "
                f"after {steps} steps{q_text}{td_text}")
        track.ends.append((at_end, q, td, OUTCOMES.index(record.outcome), steps, text))
        k = step_in_episode % self.trail
        if first:  # the decision point, while the decision runs (later ones: the previous slot's end)
            self._add_trail(track, k, at_start, poses, greedy, path=False)
        self._add_trail(track, k, at_end, poses, greedy, path=True)
        track.last_qpos = record.qpos[-1]
        if track.rows >= self.flush_rows:
            self._flush(track)

    def _add_trail(self, track: _Track, slot: int, at: tuple, poses: pathplot.Poses, greedy: bool, *,
                   path: bool) -> None:
        """Buffer one drawing of a trail slot: the robot at the decision's start as segments and,
        with ``path``, the reaching point's path and the robot where the decision left it."""
        rows = [0, len(poses.xpos) - 1] if path else [0]
        ends = pathplot.segments(poses.xpos[rows], poses.xmat[rows], self._axes).reshape(-1, 3)
        g = len(self._axes)
        lengths, colours, radii = self._trail_style[greedy, path]
        if path:
            points = np.vstack([ends[:2 * g], poses.point, ends[2 * g:]])
            lengths = lengths.copy()
            lengths[g] = len(poses.point)
        else:
            points = ends
        track.trail.setdefault(slot, []).append((at, points, lengths, colours, radii))

    def _flush(self, track: _Track) -> None:
        """Send a track's buffered rows as columns: one send_columns per entity and component
        group, which costs a fraction of one log call per row."""
        if not track.steps and not track.trail:
            return
        rec, root = self._rec, track.root
        if track.steps:
            times = self._time_columns(*_join_times([t for t, *_ in track.steps]))
            xpos = np.concatenate([x for _, x, _, _, _ in track.steps])
            xmat = np.concatenate([x for _, _, x, _, _ in track.steps])
            quat = pathplot.quat_mul(np.concatenate([x for _, _, _, x, _ in track.steps]), self._kin.geom_quat)
            for group in self._groups:
                rec.send_columns(f"{root}/robot/{group.entity}", indexes=times,
                                 columns=group.pose_columns(self.spec.model, self._kin.geoms, xpos, xmat, quat))
            rec.send_columns(f"{root}/qpos", indexes=times, columns=rr.Scalars.columns(
                scalars=np.concatenate([x for *_, x in track.steps])))
        if track.starts:
            times = self._time_columns(*_join_times([t for t, _ in track.starts]))
            info = list(zip(*(i for _, i in track.starts)))
            rec.send_columns(f"{root}/decisions", indexes=times, columns=rr.AnyValues.columns(
                episode=np.array(info[0], np.int64), step_in_episode=np.array(info[1], np.int64),
                decision=np.array(info[2], np.int64), steps=np.array(info[3], np.int64),
                outcome=list(info[4]), greedy=np.array(info[5], bool), track_episode=np.array(info[6], np.int64)))
        if track.ends:
            ns, decision, episode = _join_times([e[0] for e in track.ends])
            for name, column in (("q", 1), ("td", 2), ("outcome", 3), ("steps", 4)):
                given = np.array([e[column] is not None for e in track.ends])
                if given.any():
                    values = np.array([e[column] for e in track.ends if e[column] is not None], dtype=np.float64)
                    rec.send_columns(f"{root}/scalars/{name}",
                                     indexes=self._time_columns(ns[given], decision[given], episode[given]),
                                     columns=rr.Scalars.columns(scalars=values))
            rec.send_columns(f"{root}/log", indexes=self._time_columns(ns, decision, episode),
                             columns=rr.TextLog.columns(text=[e[5] for e in track.ends]))
        for slot, drawings in sorted(track.trail.items()):
            times = self._time_columns(*_join_times([d[0] for d in drawings]))
            rec.send_columns(f"{root}/trail/d{slot:03d}", indexes=times, columns=_strip_columns(drawings))
        track.steps, track.starts, track.ends, track.trail, track.rows = [], [], [], {}, 0

    @staticmethod
    def _time_columns(ns, decision, episode) -> list[rr.TimeColumn]:
        """The three timelines' columns for rows at ``ns`` (scalars broadcast)."""
        ns = np.atleast_1d(np.asarray(ns, dtype=np.int64))
        return [rr.TimeColumn("sim_time", duration=ns.astype("timedelta64[ns]")),
                rr.TimeColumn("decision", sequence=np.broadcast_to(np.asarray(decision, np.int64), ns.shape)),
                rr.TimeColumn("episode", sequence=np.broadcast_to(np.asarray(episode, np.int64), ns.shape))]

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


def _join_times(times: list[tuple]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate (ns, decision, episode) entries (ns a scalar or an array) into three row arrays."""
    ns = [np.atleast_1d(np.asarray(t[0], dtype=np.int64)) for t in times]
    sizes = [len(n) for n in ns]
    return (np.concatenate(ns), np.repeat([t[1] for t in times], sizes).astype(np.int64),
            np.repeat([t[2] for t in times], sizes).astype(np.int64))


class _Arrow:
    """An arrow array standing in for a rerun component batch (no per-element conversion)."""

    def __init__(self, array: pa.Array):
        self.array = array

    def as_arrow_array(self) -> pa.Array:
        return self.array


_VEC3_TYPE = pa.list_(pa.field("item", pa.float32(), nullable=False), 3)
_STRIP_TYPE = pa.list_(pa.field("item", _VEC3_TYPE, nullable=False))


def _strip_columns(drawings: list[tuple]) -> list[rr.ComponentColumn]:
    """LineStrips3D columns (strips, colours, radii) for buffered trail drawings, one row each:
    built as arrow arrays directly, since rerun converts line strips one by one."""
    points = np.concatenate([d[1] for d in drawings]).astype(np.float32)
    lengths = np.concatenate([d[2] for d in drawings]).astype(np.int32)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    inner = pa.FixedSizeListArray.from_arrays(points.ravel(), type=_VEC3_TYPE)
    strips = pa.ListArray.from_arrays(pa.array(offsets), inner, type=_STRIP_TYPE)
    colours = pa.array(np.concatenate([d[3] for d in drawings]).astype(np.uint32), pa.uint32())
    radii = pa.array(np.concatenate([d[4] for d in drawings]).astype(np.float32))
    per_row = [len(d[2]) for d in drawings]
    return [rr.ComponentColumn(rr.LineStrips3D.descriptor_strips(), _Arrow(strips), lengths=per_row),
            rr.ComponentColumn(rr.LineStrips3D.descriptor_colors(), _Arrow(colours), lengths=per_row),
            rr.ComponentColumn(rr.LineStrips3D.descriptor_radii(), _Arrow(radii), lengths=per_row)]


def _qpos_names(model: mujoco.MjModel) -> list[str]:
    """A name for each qpos entry: its joint's name (suffixed with the index for multi-entry joints)."""
    names = [f"qpos_{i}" for i in range(model.nq)]
    for j in range(model.njnt):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint_{j}"
        adr = int(model.jnt_qposadr[j])
        width = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}.get(int(model.jnt_type[j]), 1)
        for i in range(width):
            names[adr + i] = name if width == 1 else f"{name}[{i}]"
    return names


def _spawn_viewer(rec: rr.RecordingStream) -> bool:
    """Start a rerun viewer for ``rec`` to stream to; a warning and False when there is none."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        warnings.warn("Recorder: spawn=True but there is no display: not starting a viewer", stacklevel=3)
        return False
    try:
        rec.spawn(connect=False)
    except Exception as err:  # rerun raises RuntimeError or OSError, depending on what is missing
        warnings.warn(f"Recorder: could not start a rerun viewer ({err}); recording without one", stacklevel=3)
        return False
    return True


# --- the viewer's layout ------------------------------------------------------

def blueprint(spec: TaskSpec, seeds: Sequence[int]) -> rrb.Blueprint:
    """The default layout: the scene seen from above (one tab per seed) beside the learning
    curves, the per-decision scalars, the joint positions and the decision log, on the
    ``decision`` timeline (play ``sim_time`` to watch the motion)."""
    points = np.vstack([o for part in pathplot.scene_outlines(spec).values() for o in part.values()]
                       + [spec.goal_low[None, :2], spec.goal_high[None, :2]])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = np.r_[(low + high) / 2, 0.0]
    # straight down from high enough that the whole arena fits a roughly square view
    eye = rrb.EyeControls3D(position=centre + [0.0, 0.0, 1.2 * float(np.max(high - low))],
                            look_target=centre, eye_up=[0.0, 1.0, 0.0])

    def spatial(name: str, contents: list[str]) -> rrb.Spatial3DView:
        return rrb.Spatial3DView(name=name, origin="/", contents=contents, eye_controls=eye, line_grid=False)

    if seeds:
        scenes = [spatial(f"seed {s}", ["+ /scene/**", f"+ /seed_{s}/**"]) for s in seeds]
    else:
        scenes = [spatial(spec.name, ["+ /scene/**"])]
    first = f"seed_{seeds[0]}" if seeds else "seed_0"
    plots = rrb.Vertical(
        rrb.TimeSeriesView(name="reward over the last 100 decisions", origin="/curves",
                           contents=[f"+ /curves/seed_{s}/reward_100" for s in seeds] or ["+ /curves/**"]),
        rrb.TimeSeriesView(name="Q and TD error of each decision", origin="/",
                           contents=[f"+ /seed_{s}/{t}/scalars/{k}" for s in seeds for t in TRACKS
                                     for k in ("q", "td")] or ["- /**"]),
        rrb.TimeSeriesView(name=f"joint positions ({first.replace('_', ' ')})", origin=f"/{first}",
                           contents=[f"+ /{first}/{t}/qpos" for t in TRACKS]),
        rrb.TextLogView(name="decisions", origin="/", contents=[f"+ /seed_{s}/**" for s in seeds] or ["- /**"]),
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Tabs(*scenes) if len(scenes) > 1 else scenes[0], plots, column_shares=[3, 2]),
        rrb.TimePanel(timeline="decision"),
        collapse_panels=False,
    )


# --- opening recordings -----------------------------------------------------

def viewer_command(paths: Sequence[str | Path]) -> list[str]:
    """The command that opens ``paths`` (``.rrd`` files, or folders searched for them) in rerun's
    viewer, the ``rerun`` executable that ships with rerun-sdk."""
    files: list[Path] = []
    for p in map(Path, paths):
        found = sorted(p.rglob("*.rrd")) if p.is_dir() else [p]
        missing = [f for f in found if not f.is_file()]
        if not found or missing:
            raise FileNotFoundError(f"{p}: no rerun recording (.rrd) there")
        files.extend(found)
    exe = shutil.which("rerun", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    if exe is None:
        import rerun_cli

        bundled = Path(rerun_cli.__file__).parent / "rerun"
        if not bundled.is_file():
            raise FileNotFoundError("no rerun viewer: neither a `rerun` executable on PATH nor rerun_cli's own")
        exe = str(bundled)
    return [exe, *map(str, files)]


def review(paths: Sequence[str | Path], *, spawn: bool = True) -> None:
    """Open recordings in rerun's viewer: in a process of its own when ``spawn`` (returns at once),
    otherwise in the foreground until the viewer is closed."""
    command = viewer_command(paths)
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        warnings.warn("review: no display here; run `rerun --web-viewer FILE.rrd` and open the printed address, "
                      "or copy the .rrd files to a machine with a display", stacklevel=2)
    if spawn:
        subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    else:
        subprocess.run(command, check=False)


# --- reading recordings back ------------------------------------------------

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


class Recording:
    """What a recording holds, read back with rerun's own reader (``rerun.chunk.RrdReader``)."""

    def __init__(self, path: str | Path):
        from rerun.chunk import RrdReader

        self.path = Path(path)
        reader = RrdReader(self.path)
        stores = reader.recordings()
        if not stores:
            raise ValueError(f"{self.path}: not a rerun recording (no recording store in it)")
        self.application_id = stores[0].application_id
        self.recording_id = stores[0].recording_id
        self.blueprints = len(reader.blueprints())
        self.static: dict[str, dict[str, list]] = {}
        self.timelines: set[str] = set()
        parts: dict[tuple[str, str], list[tuple[dict[str, np.ndarray], list]]] = {}
        for chunk in reader.stream(store=stores[0]):
            batch = chunk.to_record_batch()
            entity = chunk.entity_path
            times, data = {}, {}
            for field, column in zip(batch.schema, batch.columns):
                meta = field.metadata or {}
                kind = meta.get(b"rerun:kind", b"").decode()
                if kind == "index":
                    times[meta.get(b"rerun:index_name", field.name.encode()).decode()] = _int_times(column)
                elif kind == "control":
                    times[_ROW_ID] = _row_ids(column)
                else:
                    data[field.name] = column.to_pylist()
            self.timelines.update(n for n in times if n != _ROW_ID)
            for name, values in data.items():
                if chunk.is_static:
                    self.static.setdefault(entity, {})[name] = values[-1]
                else:
                    parts.setdefault((entity, name), []).append((times, values))
        self._parts = parts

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
        parts = [p for p in self._parts.get((entity, component), []) if timeline in p[0]]
        if not parts:
            raise KeyError(f"{self.path}: no {component!r} of {entity!r} on the {timeline!r} timeline")
        names = set.intersection(*(set(t) for t, _ in parts))
        times = {n: np.concatenate([t[n] for t, _ in parts]) for n in names}
        values = [v for _, vs in parts for v in vs]
        row_id = times.pop(_ROW_ID)
        order = np.lexsort((row_id[:, 1], row_id[:, 0], times[timeline]))
        return Column({n: t[order] for n, t in times.items()}, [values[i] for i in order])

    @property
    def properties(self) -> dict[str, object]:
        """The recorder's own notes on the run (task, task file, timestep, settings)."""
        props = self.static.get("/__properties/rrcc", {})
        return {k.split(":")[-1]: (v[0] if isinstance(v, list) and len(v) == 1 else v) for k, v in props.items()}

    @property
    def seeds(self) -> list[int]:
        return sorted({int(e.split("/")[1][len("seed_"):]) for e in self.entities if e.startswith("/seed_")})

    def decisions(self, *, seed: int, track: str = "train") -> list[dict]:
        """Each logged decision's record (episode, step_in_episode, decision, steps, outcome,
        greedy, track_episode) with its start ``sim_time`` in nanoseconds, in time order."""
        entity = f"/seed_{seed}/{track}/decisions"
        keys = [c for e, c in self._parts if e == entity]
        if not keys:
            return []
        columns = {k: self.column(entity, k) for k in keys}
        start = next(iter(columns.values())).times["sim_time"]
        return [{"sim_time": int(start[i]), **{k.split(":")[-1]: _scalar(c.values[i]) for k, c in columns.items()}}
                for i in range(len(start))]

    def trajectory(self, *, seed: int, track: str = "train") -> tuple[np.ndarray, np.ndarray]:
        """All logged qpos rows of a track (n, nq) and their ``sim_time`` in nanoseconds."""
        column = self.column(f"/seed_{seed}/{track}/qpos", "Scalars:scalars")
        return column.array(), column.times["sim_time"]

    def episode_path(self, *, seed: int | None = None, track: str = "greedy", episode: int = -1) -> RecordedPath:
        """One logged episode of a track (``episode`` counts the track's logged episodes; -1 the
        last); with ``track="greedy"`` and no greedy episode logged, the training track's."""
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
            raise ValueError(f"{self.path}: seed {seed} logged {len(logged)} {track} episodes, "
                             f"found episode={episode}") from None
        mine = [r for r in records if r["track_episode"] == chosen]
        later = [r["sim_time"] for r in records if r["track_episode"] > chosen]
        qpos, ns = self.trajectory(seed=seed, track=track)
        inside = (ns >= mine[0]["sim_time"]) & (ns < (later[0] if later else np.iinfo(np.int64).max))
        qpos, ns = qpos[inside], ns[inside]
        starts = np.searchsorted(ns, [r["sim_time"] for r in mine], side="right") - 1
        props = self.properties
        return RecordedPath(seed=seed, track=track, episode=int(mine[0]["episode"]), outcome=str(mine[-1]["outcome"]),
                            qpos=qpos, decision_rows=np.append(starts, len(qpos) - 1), sim_time=ns * 1e-9,
                            task=str(props.get("task", "")), task_file=str(props.get("task_file", "")))


def read_recording(path: str | Path) -> Recording:
    """Read an .rrd written by :class:`Recorder` (or any rerun recording) back into memory."""
    return Recording(path)


def _slash(entity: str) -> str:
    return entity if entity.startswith("/") else "/" + entity


def _int_times(column: pa.Array) -> np.ndarray:
    if pa.types.is_duration(column.type) or pa.types.is_timestamp(column.type):
        column = column.cast(pa.int64())
    return np.asarray(column.to_numpy(zero_copy_only=False), dtype=np.int64)


def _row_ids(column: pa.Array) -> np.ndarray:
    """Row ids (rerun TUIDs: 8 bytes of time, 8 of a counter, big-endian), sorted like TUIDs
    when sorted by column 0 then column 1: (n, 2) uint64."""
    raw = np.frombuffer(column.buffers()[1], dtype=">u8", offset=column.offset * 16, count=2 * len(column))
    return raw.reshape(-1, 2).astype(np.uint64)


def _scalar(value):
    return value[0] if isinstance(value, list) and len(value) == 1 else value
