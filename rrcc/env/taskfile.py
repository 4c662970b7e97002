"""Task files: one short TOML file per experiment, checked against its model.

A task names a model, the joints that form the state and the action (with
their grids), the point that must reach the goal box, the initial state, the
obstacles, the motion settings and the agent's schema. ``load`` reads one,
compiles its model (adding a position servo to every action joint that has
none) and resolves every name to an index, so that nothing later has to look a
name up. Every error names the file, the key and the value at fault.
The README documents the format field by field.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from rrcc import config as config_lib
from rrcc import resources, schema
from rrcc.env import constraints
from rrcc.env import servos as servo_lib
from rrcc.env.names import body_label, geom_labels, listing, matching
from rrcc.env.tables import Table, TaskFileError, finite, nearest, read_toml
from rrcc.spaces import GridBox

POINT_KINDS = ("site", "body", "geom")
_SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
MAX_CELLS = config_lib.MAX_CELLS
HOLD_PREFIX = constraints.HOLD_PREFIX


@dataclasses.dataclass(frozen=True, eq=False)
class TaskSpec:
    """A loaded task: its compiled model and every name resolved to an index."""

    name: str
    path: Path
    model_path: Path
    model: mujoco.MjModel
    state: GridBox
    action: GridBox
    state_qpos: np.ndarray  # qpos addresses of the state joints
    state_dof: np.ndarray  # dof addresses of the state joints
    action_qpos: np.ndarray
    action_dof: np.ndarray
    servos: np.ndarray  # actuator id driving each action joint
    other_servos: np.ndarray  # the model's position servos on other joints: they hold them where the task starts
    other_servo_qpos: np.ndarray  # the qpos address of each one's joint
    point_kind: str
    point_name: str
    point_id: int
    goal_low: np.ndarray
    goal_high: np.ndarray
    initial_qpos: np.ndarray
    jitter: float
    robot_geoms: np.ndarray
    obstacle_geoms: np.ndarray
    collision_pairs: np.ndarray  # ngeom x ngeom bool: contacts that end a motion
    motion: config_lib.Motion
    max_decisions: int
    agent: config_lib.AgentConfig
    added_servos: tuple[str, ...]
    description: str  # [task] description: what the task is, for people ("" when not given)
    disabled_equality: tuple[str, ...]  # labels of the equality constraints [motion] switched off
    held_joints: tuple[str, ...]  # the joints [motion] hold keeps at their initial value
    gravcomp: bool  # [motion] gravcomp: gravity compensated on the bodies the action joints move
    servo_note: str  # what rrcc chose for the servos it added ("" when it added none), said in dynamic mode
    settings: dict  # the task file as read, for the record of a run

    @property
    def joint_step(self) -> np.ndarray:
        """The largest displacement of each action joint in one physics step (rad or m):
        its speed times the model's timestep."""
        return np.asarray(self.motion.speed) * self.model.opt.timestep

    def with_motion(self, **changes) -> TaskSpec:
        """This task with motion settings changed (e.g. ``mode="dynamic"``); switched to dynamic
        motion, it says what servos rrcc added, as ``load`` does for a dynamic task file."""
        spec = dataclasses.replace(self, motion=self.motion.replace(**changes))
        if self.motion.mode != "dynamic":
            spec.note_servos()
        return spec

    def note_servos(self) -> None:
        """Warn (to the first caller outside rrcc) what servos rrcc added, in dynamic motion:
        kinematic motions never run them."""
        if self.servo_note and self.motion.mode == "dynamic":
            warnings.warn(f"{self.path}: {self.servo_note}", stacklevel=_outside_rrcc())


def load(name_or_path: str | Path, *, content: bytes | None = None) -> TaskSpec:
    """Read, check and resolve a task file (a bundled task name or a path); with ``content``, those
    bytes as the file at the path (a run's copy of a task file since gone; models found beside it)."""
    path = resources.task_path(name_or_path) if content is None else Path(name_or_path)
    data = _read_toml(path, content)
    task = Table(path, "task", data.get("task"))
    model_name, scene_name, max_decisions, (servo_kp, servo_kv), description = _task_table(task)

    model_path = _model_path(path, model_name, task)
    mj_spec = _read_model(model_path, path)
    if scene_name is not None:
        _add_scene(mj_spec, _model_path(path, scene_name, task, "scene"), path)
    spec_joints = [j.name for j in mj_spec.joints if j.name]  # an unnamed joint cannot be named

    state_t = Table(path, "state", data.get("state"))
    action_t = Table(path, "action", data.get("action"))
    motion_t = Table(path, "motion", data.get("motion"))
    state_names = state_t.joint_names("joints", spec_joints)
    action_names = action_t.joint_names("joints", spec_joints)

    added = servo_lib.add_servos(mj_spec, action_names, servo_kp or 1.0, servo_kv or 0.0)
    held = constraints.add_holds(motion_t, mj_spec, spec_joints, action_names)
    gravcomp = constraints.compensate_gravity(motion_t, mj_spec, action_names)
    model = _compile(mj_spec, model_path, path)
    _check_timestep(model, model_path, path)
    disabled = constraints.disable_equality(motion_t, model)
    state = _grid_box(state_t, state_names, model, "grid")
    action = _grid_box(action_t, action_names, model, "cells")
    state_t.finish()
    action_t.finish()

    point_kind, point_name, point_id, goal_low, goal_high = _goal(Table(path, "goal", data.get("goal")), model)
    initial_qpos, jitter = _initial(Table(path, "initial", data.get("initial"), required=False), model, state)
    constraints.set_holds(model, held, initial_qpos)
    robot, obstacles, pairs = _collisions(Table(path, "obstacles", data.get("obstacles")), model, action_names)
    motion = _motion(motion_t, len(action_names))
    _check_span(motion, action, model, path)
    agent = _agent(Table(path, "agent", data.get("agent"), required=False))

    servos, other_servos, other_servo_qpos = _servo_ids(model, action_names)
    state_qpos, state_dof = _addresses(model, state_names)
    action_qpos, action_dof = _addresses(model, action_names)
    joints = [action_names[i] for i in added]
    note = _servo_gains(model, servos[added], action_dof[added], initial_qpos, (servo_kp, servo_kv), joints, path)
    # The fields of a TaskSpec in its order: a table reads better than a column.
    # fmt: off
    spec = TaskSpec(
        name=path.stem, path=path, model_path=model_path, model=model, state=state, action=action,
        state_qpos=state_qpos, state_dof=state_dof, action_qpos=action_qpos, action_dof=action_dof,
        servos=servos, other_servos=other_servos, other_servo_qpos=other_servo_qpos,
        point_kind=point_kind, point_name=point_name, point_id=point_id,
        goal_low=goal_low, goal_high=goal_high, initial_qpos=initial_qpos, jitter=jitter,
        robot_geoms=robot, obstacle_geoms=obstacles, collision_pairs=pairs, motion=motion,
        max_decisions=max_decisions, agent=agent,
        added_servos=tuple(action_names[i] for i in added), description=description,
        disabled_equality=disabled, held_joints=tuple(held), gravcomp=gravcomp, servo_note=note, settings=data,
    )
    # fmt: on
    spec.note_servos()
    return spec


def _task_table(task: Table) -> tuple[str, str | None, int, tuple[float | None, float | None], str]:
    """[task]: the model, the optional scene, max_decisions, the servo gains given and the description."""
    model_name = task.take("model", str)
    description = task.take("description", str, "")
    scene_name = task.take("scene", str, None)
    max_decisions = task.take("max_decisions", int, 0)
    if max_decisions < 0:
        raise task.error("max_decisions", "an integer >= 0 (0: no limit)", max_decisions)
    gains = _given_gains(task)
    task.finish()
    return model_name, scene_name, max_decisions, gains, description.strip()


def _joint_id(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)


def _addresses(model: mujoco.MjModel, joints: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The qpos and dof addresses of the named (scalar) joints, in their order."""
    ids = [_joint_id(model, n) for n in joints]
    return np.array([model.jnt_qposadr[j] for j in ids]), np.array([model.jnt_dofadr[j] for j in ids])


def _given_gains(task: Table) -> tuple[float | None, float | None]:
    """[task] servo_kp and servo_kv: both, or neither (None, None: derive them from the model)."""
    servo_kp = (
        task.number("servo_kp", check=lambda v: v > 0, expected="a positive number")
        if "servo_kp" in task.data
        else None
    )
    servo_kv = (
        task.number("servo_kv", check=lambda v: v >= 0, expected="a number >= 0") if "servo_kv" in task.data else None
    )
    if (servo_kp is None) != (servo_kv is None):
        raise task.error("servo_kp/servo_kv", "both or neither (neither: derived from the model)", [servo_kp, servo_kv])
    return servo_kp, servo_kv


def _read_toml(path: Path, content: bytes | None = None) -> dict[str, Any]:
    """The task file's tables (of ``content`` if given), every one of them known."""
    data = read_toml(path, content)
    known = {"task", "state", "action", "goal", "initial", "obstacles", "motion", "agent"}
    for key in data:
        if key not in known:
            near = nearest(key, known)
            raise TaskFileError(
                f"{path}: unknown table or key {key!r} (value {data[key]!r}); "
                + (f"did you mean [{near}]? " if near else "")
                + f"expected the tables {', '.join(sorted(known))}"
            )
    return data


def _outside_rrcc() -> int:
    """The warnings stack level of the first caller outside the rrcc package."""
    package = str(Path(__file__).resolve().parents[1])  # rrcc/, not rrcc/env/: runs/ and cli/ are rrcc too
    frame, level = sys._getframe(1), 1
    while frame is not None and frame.f_code.co_filename.startswith(package):
        frame, level = frame.f_back, level + 1
    return level


def _agent(table: Table) -> config_lib.AgentConfig:
    values = dict(table.data)
    preset = values.pop("preset", None)
    if preset is not None and preset not in config_lib.PRESETS:
        raise TaskFileError(
            f"{table.path}: [agent]: preset {preset!r} is not one of {sorted(config_lib.PRESETS)} "
            "(a preset is a named set of agent settings that the table's other keys override)"
        )
    for key, value in values.items():
        if key not in config_lib.FIELD_NAMES:
            near = nearest(key, config_lib.FIELD_NAMES)
            hint = f"did you mean {near!r}? " if near else ""
            raise TaskFileError(
                f"{table.path}: [agent]: unknown key {key!r} (value {value!r}); {hint}the agent's "
                f"settings are preset, {', '.join(config_lib.FIELD_NAMES)}"
            )
    if preset is not None:
        values = {**config_lib.PRESETS[preset], **values}
    try:
        return config_lib.from_mapping(values, source=f"{table.path}: [agent]")
    except ValueError as err:  # it names the file, the key and the value already
        raise TaskFileError(str(err)) from None


def _model_path(path: Path, model_name: str, table: Table, key: str = "model") -> Path:
    """An MJCF file: relative to the task file, a bundled model, or ``PACKAGE:PATH`` inside an
    installed Python package (loaded where it is: its includes and meshes resolve there)."""
    if ":" in model_name and not Path(model_name).is_absolute() and not (path.parent / model_name).exists():
        try:
            return resources.package_file(model_name)
        except FileNotFoundError as err:
            raise TaskFileError(
                f"{path}: [task] {key}: expected an MJCF file inside an installed package "
                f"('PACKAGE:PATH'), found {model_name!r}: {err}"
            ) from None
    for candidate in (path.parent / model_name, resources.bundled_dir("models") / model_name):
        if candidate.is_file():
            return candidate.resolve()
    raise table.error(
        key,
        "an MJCF file, relative to the task file, one of the bundled models or "
        "'PACKAGE:PATH' inside an installed package",
        model_name,
    )


SCENE_PREFIX = "scene/"
"""What the names of a task's ``scene`` begin with once it is added to the model."""


def _add_scene(mj_spec: mujoco.MjSpec, scene_path: Path, path: Path) -> None:
    """Add the world of the MJCF at ``scene_path`` (obstacles, floor, lights) to the model's world,
    at the origin; its names get the prefix SCENE_PREFIX, so they cannot clash with the robot's."""
    scene = _read_model(scene_path, path)
    mj_spec.attach(scene, prefix=SCENE_PREFIX, frame=mj_spec.worldbody.add_frame())


def _read_model(model_path: Path, path: Path) -> mujoco.MjSpec:
    try:
        return mujoco.MjSpec.from_file(str(model_path))
    except Exception as err:  # MuJoCo raises a bare ValueError with its parser's message
        raise TaskFileError(f"{path}: [task] model {str(model_path)!r} does not load: {err}") from None


def _compile(mj_spec: mujoco.MjSpec, model_path: Path, path: Path) -> mujoco.MjModel:
    try:
        return mj_spec.compile()
    except Exception as err:
        raise TaskFileError(f"{path}: [task] model {str(model_path)!r} does not compile: {err}") from None


def _check_timestep(model: mujoco.MjModel, model_path: Path, path: Path) -> None:
    timestep = float(model.opt.timestep)
    if not 0 < timestep < math.inf:
        raise TaskFileError(
            f"{path}: [task] model {str(model_path)!r}: <option timestep>: expected a positive "
            f"number of seconds, found {timestep!r}"
        )


def _check_span(motion: config_lib.Motion, action: GridBox, model: mujoco.MjModel, path: Path) -> None:
    """Refuse speeds so low that crossing an action joint's range takes more than
    ``MAX_STEPS`` physics steps (a motion's reference path is held in memory)."""
    speed = np.broadcast_to(np.asarray(motion.speed), (action.ndim,))
    least = (action.high - action.low) / (config_lib.MAX_STEPS * model.opt.timestep)
    slow = np.flatnonzero(speed < least)
    if slow.size:
        i = int(slow[0])
        raise TaskFileError(
            f"{path}: [motion] speed: expected speeds at which a motion across each action joint's "
            f"range takes at most {config_lib.MAX_STEPS:,} physics steps of {model.opt.timestep:g} s "
            f"(at least {least[i]:.6g} for {action.names[i]!r}), found {list(motion.speed)}"
        )


def _grid_box(table: Table, names: list[str], model: mujoco.MjModel, cells_key: str) -> GridBox:
    """The box of the named joints (default: their limits) and its grid, checked against the limits."""
    n = len(names)
    low = table.numbers("low", n, None)
    high = table.numbers("high", n, None)
    cells = table.numbers(
        cells_key,
        n,
        check=lambda c: (c >= 1) & (c == np.round(c)) & (c <= MAX_CELLS),
        expected=f"integers from 1 to {MAX_CELLS:,} (cells per dimension)",
    )
    lo_out, hi_out = np.empty(n), np.empty(n)
    for i, name in enumerate(names):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if int(model.jnt_type[jid]) not in _SCALAR_JOINTS:
            raise table.error("joints", "hinge or slide joints (one number each)", name)
        limited = bool(model.jnt_limited[jid])
        jlo, jhi = model.jnt_range[jid] if limited else (-np.inf, np.inf)
        lo_out[i] = low[i] if low is not None else jlo
        hi_out[i] = high[i] if high is not None else jhi
        for key, value in (("low", lo_out[i]), ("high", hi_out[i])):
            if not np.isfinite(value):
                raise table.error(key, f"a finite bound for {name!r}, a joint without limits", None)
        slack = 1e-9 * max(1.0, abs(jlo) if limited else 1.0, abs(jhi) if limited else 1.0)
        if lo_out[i] < jlo - slack:
            raise table.error("low", f"a bound inside {name!r}'s limits [{jlo:.6g}, {jhi:.6g}]", float(lo_out[i]))
        if hi_out[i] > jhi + slack:
            raise table.error("high", f"a bound inside {name!r}'s limits [{jlo:.6g}, {jhi:.6g}]", float(hi_out[i]))
        if lo_out[i] >= hi_out[i]:
            raise table.error("low/high", f"low < high for {name!r}", [float(lo_out[i]), float(hi_out[i])])
    return GridBox(tuple(names), lo_out, hi_out, cells.astype(np.int64))


def _goal(table: Table, model: mujoco.MjModel) -> tuple[str, str, int, np.ndarray, np.ndarray]:
    given = [k for k in POINT_KINDS if k in table.data]
    if len(given) != 1:
        raise TaskFileError(
            f"{table.path}: [goal] needs exactly one of {', '.join(POINT_KINDS)} "
            f"(the point that must reach the goal), found {given or 'none'}"
        )
    kind = given[0]
    name = table.take(kind, str)
    obj = {"site": mujoco.mjtObj.mjOBJ_SITE, "body": mujoco.mjtObj.mjOBJ_BODY, "geom": mujoco.mjtObj.mjOBJ_GEOM}[kind]
    pid = mujoco.mj_name2id(model, obj, name)
    if pid < 0:
        raise table.error(kind, f"the name of a {kind} of the model", name)
    low = table.numbers("low", None)
    high = table.numbers("high", None)
    if low.size not in (2, 3) or high.size != low.size or np.any(low >= high):
        raise table.error(
            "low/high", "two corners of a 2-D (x, y) or 3-D (x, y, z) box, low < high", [low.tolist(), high.tolist()]
        )
    table.finish()
    return kind, name, pid, low, high


def _initial(table: Table, model: mujoco.MjModel, state: GridBox) -> tuple[np.ndarray, float]:
    qpos = model.qpos0.copy()
    keyframe = table.take("keyframe", (str, int), None, expected="a keyframe's name or index")
    if keyframe is not None:
        qpos = model.key_qpos[_keyframe(table, model, keyframe)].copy()
    values = table.take("qpos", dict, {})
    for name, value in values.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise table.error(f"qpos.{name}", "the name of a joint of the model", name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not finite(value):
            raise table.error(f"qpos.{name}", "a finite number", value)
        if int(model.jnt_type[jid]) not in _SCALAR_JOINTS:
            raise table.error(f"qpos.{name}", "a hinge or slide joint", name)
        lo, hi = model.jnt_range[jid]
        if model.jnt_limited[jid] and not lo - 1e-9 <= value <= hi + 1e-9:
            raise table.error(f"qpos.{name}", f"a value inside the joint's limits [{lo:.6g}, {hi:.6g}]", value)
        qpos[model.jnt_qposadr[jid]] = value
    for i, name in enumerate(state.names):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        q = qpos[model.jnt_qposadr[jid]]
        if not state.low[i] - 1e-9 <= q <= state.high[i] + 1e-9:
            raise table.error(
                f"qpos.{name}", f"a value inside the state range [{state.low[i]:.6g}, {state.high[i]:.6g}]", float(q)
            )
    jitter = table.number("jitter", 0.0, check=lambda v: v >= 0, expected="a number >= 0 (rad or m)")
    table.finish()
    return qpos, jitter


def _keyframe(table: Table, model: mujoco.MjModel, keyframe: str | int) -> int:
    """The id of a keyframe given by name, or by index (an integer, or its digits when no keyframe
    has that name: an unnamed keyframe has only its index)."""
    kid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe) if isinstance(keyframe, str) else -1
    if kid < 0 and (isinstance(keyframe, int) or keyframe.isdigit()):
        kid = int(keyframe) if int(keyframe) < model.nkey else -1
    if kid < 0:
        known = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_KEY, k) or f"#{k} unnamed" for k in range(model.nkey)]
        raise table.error(
            "keyframe",
            f"the name or index (0 to {model.nkey - 1}) of a keyframe of the model (it has {', '.join(known)})"
            if model.nkey
            else "a keyframe of the model (it has none)",
            keyframe,
        )
    return kid


def _collisions(table: Table, model: mujoco.MjModel, action_names: list[str]):
    """Robot geoms, obstacle geoms and the pairs whose contact ends a motion."""
    obstacle = _obstacles(table, model)
    self_collision = table.take("self_collision", bool, True)
    table.finish()
    moving = constraints.moved_by(model, [model.joint(name).id for name in action_names]).any(axis=1)
    robot = moving[model.geom_bodyid]
    obstacle &= ~robot
    if not obstacle.any() and not self_collision:
        raise TaskFileError(
            f"{table.path}: [obstacles] names no obstacle geom and turns self_collision off: nothing could ever collide"
        )
    pairs = np.zeros((model.ngeom, model.ngeom), dtype=bool)
    pairs[np.ix_(robot, obstacle)] = True
    if self_collision:
        body = model.geom_bodyid
        parent = model.body_parentid
        for a in np.flatnonzero(robot):
            for b in np.flatnonzero(robot):
                ba, bb = body[a], body[b]
                if ba != bb and parent[ba] != bb and parent[bb] != ba:
                    pairs[a, b] = True
    pairs |= pairs.T
    return np.flatnonzero(robot), np.flatnonzero(obstacle), pairs


def _obstacles(table: Table, model: mujoco.MjModel) -> np.ndarray:
    """[obstacles] geoms, bodies and groups: a bool per geom (robot geoms not yet taken out)."""
    obstacle = np.zeros(model.ngeom, dtype=bool)
    labels = geom_labels(model)
    for pattern in _patterns(table, "geoms", "geom names, body/geom#k labels or patterns"):
        hits = matching(labels, pattern)
        if not hits.size:
            raise table.error(
                "geoms", f"names, body/geom#k labels or patterns of geoms of the model (e.g. {labels[0]!r})", pattern
            )
        obstacle[hits] = True
    bodies = [body_label(model, b) for b in range(model.nbody)]
    carried = np.zeros(model.nbody, dtype=bool)
    for pattern in _patterns(table, "bodies", "body names or name patterns"):
        hits = matching(bodies, pattern)
        if not hits.size:
            raise table.error("bodies", f"names or patterns of bodies of the model (it has {listing(bodies)})", pattern)
        carried[hits] = True
    for b in range(1, model.nbody):  # a body's geoms and those of the bodies it carries
        carried[b] |= carried[model.body_parentid[b]]
    obstacle |= carried[model.geom_bodyid]
    groups = table.take("groups", (int, list), [], expected="a geom group or a list of them")
    for group in [groups] if isinstance(groups, int) else groups:
        if isinstance(group, bool) or not isinstance(group, int) or not 0 <= group <= 5:
            raise table.error("groups", "geom groups, integers 0 to 5", group)
        obstacle |= model.geom_group == group
    return obstacle


def _patterns(table: Table, key: str, what: str) -> list[str]:
    """A key holding a string or a list of strings, as a list."""
    value = table.take(key, (str, list), [])
    patterns = [value] if isinstance(value, str) else value
    for pattern in patterns:
        if not isinstance(pattern, str):
            raise table.error(key, f"{what} (strings)", pattern)
    return patterns


def _motion(table: Table, n: int) -> config_lib.Motion:
    """The [motion] table; the defaults are ``rrcc.config.Motion``'s."""
    default = {f.name: f.default for f in dataclasses.fields(config_lib.Motion)}
    modes, rules = (schema.choices(config_lib.Motion, k) for k in ("mode", "collision"))
    mode = table.take("mode", str, default["mode"])
    if mode not in modes:
        raise table.error("mode", f"one of {list(modes)}", mode)
    speed = table.numbers("speed", n, check=lambda v: v > 0, expected="positive speeds (rad/s or m/s)")
    positive = {"check": lambda v: v > 0, "expected": "a positive number"}
    tolerance = table.number("tolerance", default["tolerance"], **positive)
    settle = table.number("settle_velocity", default["settle_velocity"], **positive)
    max_steps = table.take("max_steps", int, default["max_steps"])
    collision = table.take("collision", str, default["collision"])
    backoff = table.number("backoff", default["backoff"], check=lambda v: v >= 0, expected="a number >= 0 (rad or m)")
    table.finish()
    if not 1 <= max_steps <= config_lib.MAX_STEPS:
        raise table.error("max_steps", f"an integer from 1 to {config_lib.MAX_STEPS:,}", max_steps)
    if collision not in rules:
        raise table.error("collision", f"one of {list(rules)}", collision)
    return config_lib.Motion(
        speed=tuple(speed.tolist()),
        mode=mode,
        tolerance=tolerance,
        settle_velocity=settle,
        max_steps=max_steps,
        collision=collision,
        backoff=backoff,
    )


def _servo_ids(model: mujoco.MjModel, action_names: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The servo of each action joint; the model's position servos on other joints, and their
    joints' qpos addresses."""
    servos = np.array([servo_lib.servo_of(model, _joint_id(model, n)) for n in action_names], dtype=np.int64)
    others = {j: a for j, a in servo_lib.position_servos(model).items() if a not in servos}
    qpos = np.array([model.jnt_qposadr[j] for j in others], dtype=np.int64)
    return servos, np.array(list(others.values()), dtype=np.int64), qpos


def _servo_gains(model, actuators, dofs, qpos, given, joints, path: Path) -> str:
    """``rrcc.env.servos.set_added_gains``, its refusal of unstable gains named as this file's error
    ("" when rrcc added no servo)."""
    if not joints:
        return ""
    try:
        return servo_lib.set_added_gains(model, actuators, dofs, qpos, given, joints)
    except servo_lib.UnstableGains as err:
        raise TaskFileError(f"{path}: [task] servo_kp/servo_kv: {err}") from None
