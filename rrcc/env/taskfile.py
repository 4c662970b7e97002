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
import difflib
import fnmatch
import math
import sys
import tomllib
import warnings
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from rrcc import config as config_lib
from rrcc import resources, schema
from rrcc.env import servos as servo_lib
from rrcc.spaces import GridBox

POINT_KINDS = ("site", "body", "geom")
_SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
MAX_CELLS = config_lib.MAX_CELLS


class TaskFileError(ValueError):
    """A task file that cannot be used; the message names file, key and value."""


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
    settings: dict  # the task file as read, for the record of a run

    @property
    def joint_step(self) -> np.ndarray:
        """The largest displacement of each action joint in one physics step (rad or m):
        its speed times the model's timestep."""
        return np.asarray(self.motion.speed) * self.model.opt.timestep

    def with_motion(self, **changes) -> TaskSpec:
        """This task with motion settings changed (e.g. ``mode="dynamic"``)."""
        return dataclasses.replace(self, motion=self.motion.replace(**changes))


class _Table:
    """One TOML table whose keys are taken one by one; leftovers are errors."""

    def __init__(self, path: Path, name: str, data: Any, *, required: bool = True):
        if data is None and not required:
            data = {}
        if not isinstance(data, dict):
            raise TaskFileError(
                f"{path}: [{name}]: expected a table, found {data!r}"
                if data is not None
                else f"{path}: missing table [{name}]"
            )
        self.path, self.name, self.data = path, name, dict(data)
        self.asked: list[str] = []  # every key looked for: the valid keys, for "did you mean"

    def error(self, key: str, expected: str, found: Any) -> TaskFileError:
        return TaskFileError(f"{self.path}: [{self.name}] {key}: expected {expected}, found {found!r}")

    def take(self, key: str, kind: type | tuple[type, ...], default: Any = ..., *, expected: str = "") -> Any:
        self.asked.append(key)
        if key not in self.data:
            if default is ...:
                self._refuse_typo([key])  # `grids = 10` is a typo of `grid`, not a missing `grid`
                raise TaskFileError(f"{self.path}: [{self.name}] is missing the key {key!r}")
            return default
        value = self.data.pop(key)
        if isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
            raise self.error(key, expected or _kind_name(kind), value)
        if not isinstance(value, kind):
            raise self.error(key, expected or _kind_name(kind), value)
        return value

    def numbers(
        self, key: str, n: int | None, default: Any = ..., *, check=None, expected: str = ""
    ) -> np.ndarray | None:
        """A number (for every dimension) or a list of ``n`` numbers; ``check`` (on the
        array) says which values are allowed, ``expected`` what it allows."""
        value = self.take(key, (int, float, list), default, expected="a number or a list of numbers")
        if value is None:
            return None
        values = value if isinstance(value, list) else [value] * (n or 1)
        if (
            any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values)
            or (n is not None and len(values) != n)
            or not all(_finite(v) for v in values)
        ):
            what = f"{n} finite numbers" if n is not None else "finite numbers"
            raise self.error(key, f"a number or a list of {what}", value)
        array = np.asarray(values, dtype=np.float64)
        if check is not None and not np.all(check(array)):
            raise self.error(key, expected, value)
        return array

    def number(self, key: str, default: Any = ..., *, check=None, expected: str = "a number") -> float:
        """One finite number (an integer is one too); ``check`` says which are allowed."""
        value = self.take(key, (int, float), default, expected=expected)
        if not _finite(value) or (check is not None and not check(value)):
            raise self.error(key, expected, value)
        return float(value)

    def finish(self) -> None:
        """Refuse the keys no one asked for, naming the nearest valid key."""
        self._refuse_typo(self.asked)
        if self.data:
            key = next(iter(self.data))
            raise TaskFileError(f"{self.path}: [{self.name}]: unknown key {key!r} (value {self.data[key]!r})")

    def _refuse_typo(self, valid: list[str]) -> None:
        for key, value in self.data.items():
            near = _nearest(key, valid)
            if near is not None and key not in valid:
                raise TaskFileError(
                    f"{self.path}: [{self.name}]: unknown key {key!r} (value {value!r}); did you mean {near!r}?"
                )


def _nearest(word: str, valid) -> str | None:
    """The valid word closest to a typo'd one, if any is close."""
    found = difflib.get_close_matches(word, list(valid), n=1, cutoff=0.6)
    return found[0] if found else None


def _finite(value: int | float) -> bool:
    """Whether a number is finite as a float (a TOML integer may be too large for one)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _kind_name(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if set(kinds) == {int, float}:
        return "a number"
    names = {
        int: "an integer",
        float: "a number",
        str: "a string",
        list: "a list",
        dict: "a table",
        bool: "true or false",
    }
    return " or ".join(names.get(k, k.__name__) for k in kinds)


def load(name_or_path: str | Path, *, content: bytes | None = None) -> TaskSpec:
    """Read, check and resolve a task file (a bundled task name or a path). With ``content``,
    those bytes are read as the file at the path (a run's own copy of a task file that has
    since gone): its model is still looked up beside that path."""
    path = resources.task_path(name_or_path) if content is None else Path(name_or_path)
    data = _read_toml(path, content)
    task = _Table(path, "task", data.get("task"))
    model_name, scene_name, max_decisions, (servo_kp, servo_kv) = _task_table(task)

    model_path = _model_path(path, model_name, task)
    mj_spec = _read_model(model_path, path)
    if scene_name is not None:
        _add_scene(mj_spec, _model_path(path, scene_name, task, "scene"), path)
    spec_joints = [j.name for j in mj_spec.joints if j.name]  # an unnamed joint cannot be named

    state_t = _Table(path, "state", data.get("state"))
    action_t = _Table(path, "action", data.get("action"))
    state_names = _joint_names(state_t, "joints", spec_joints)
    action_names = _joint_names(action_t, "joints", spec_joints)

    added = servo_lib.add_servos(mj_spec, action_names, servo_kp or 1.0, servo_kv or 0.0)
    model = _compile(mj_spec, model_path, path)
    _check_timestep(model, model_path, path)
    state = _grid_box(state_t, state_names, model, "grid")
    action = _grid_box(action_t, action_names, model, "cells")
    state_t.finish()
    action_t.finish()

    point_kind, point_name, point_id, goal_low, goal_high = _goal(_Table(path, "goal", data.get("goal")), model)
    initial_qpos, jitter = _initial(_Table(path, "initial", data.get("initial"), required=False), model, state)
    robot, obstacles, pairs = _collisions(_Table(path, "obstacles", data.get("obstacles")), model, action_names)
    motion = _motion(_Table(path, "motion", data.get("motion")), len(action_names))
    _check_span(motion, action, model, path)
    agent = _agent(_Table(path, "agent", data.get("agent"), required=False))

    servos = np.array([servo_lib.servo_of(model, _joint_id(model, n)) for n in action_names], dtype=np.int64)
    state_qpos, state_dof = _addresses(model, state_names)
    action_qpos, action_dof = _addresses(model, action_names)
    if added:
        joints = [action_names[i] for i in added]
        note = _servo_gains(model, servos[added], action_dof[added], initial_qpos, (servo_kp, servo_kv), joints, path)
        if motion.mode == "dynamic":  # kinematic motions never run the servos
            warnings.warn(f"{path}: {note}", stacklevel=_outside_rrcc())
    # The fields of a TaskSpec in its order: a table reads better than a column.
    # fmt: off
    return TaskSpec(
        name=path.stem, path=path, model_path=model_path, model=model, state=state, action=action,
        state_qpos=state_qpos, state_dof=state_dof, action_qpos=action_qpos, action_dof=action_dof,
        servos=servos, point_kind=point_kind, point_name=point_name, point_id=point_id,
        goal_low=goal_low, goal_high=goal_high, initial_qpos=initial_qpos, jitter=jitter,
        robot_geoms=robot, obstacle_geoms=obstacles, collision_pairs=pairs, motion=motion,
        max_decisions=max_decisions, agent=agent,
        added_servos=tuple(action_names[i] for i in added), settings=data,
    )
    # fmt: on


def _task_table(task: _Table) -> tuple[str, str | None, int, tuple[float | None, float | None]]:
    """[task]: the model, the optional scene, max_decisions and the servo gains given."""
    model_name = task.take("model", str)
    task.take("description", str, "")  # for people: read so that it is not an unknown key
    scene_name = task.take("scene", str, None)
    max_decisions = task.take("max_decisions", int, 0)
    if max_decisions < 0:
        raise task.error("max_decisions", "an integer >= 0 (0: no limit)", max_decisions)
    gains = _given_gains(task)
    task.finish()
    return model_name, scene_name, max_decisions, gains


def _joint_id(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)


def _addresses(model: mujoco.MjModel, joints: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The qpos and dof addresses of the named (scalar) joints, in their order."""
    ids = [_joint_id(model, n) for n in joints]
    return np.array([model.jnt_qposadr[j] for j in ids]), np.array([model.jnt_dofadr[j] for j in ids])


def _given_gains(task: _Table) -> tuple[float | None, float | None]:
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
    try:
        if content is None:
            with open(path, "rb") as fh:
                content = fh.read()
        data = tomllib.loads(content.decode())
    except tomllib.TOMLDecodeError as err:
        raise TaskFileError(f"{path}: not valid TOML: {err}") from None
    except UnicodeDecodeError as err:
        raise TaskFileError(f"{path}: not UTF-8 text, as a TOML file must be ({err})") from None
    except ValueError as err:  # Python's own limit: an integer of more than 4300 digits
        raise TaskFileError(f"{path}: a number beyond what Python reads ({err})") from None
    known = {"task", "state", "action", "goal", "initial", "obstacles", "motion", "agent"}
    for key in data:
        if key not in known:
            near = _nearest(key, known)
            raise TaskFileError(
                f"{path}: unknown table or key {key!r} (value {data[key]!r}); "
                + (f"did you mean [{near}]? " if near else "")
                + f"expected the tables {', '.join(sorted(known))}"
            )
    return data


def _outside_rrcc() -> int:
    """The warnings stack level of the first caller outside the rrcc package."""
    package = str(Path(__file__).resolve().parent)
    frame, level = sys._getframe(1), 1
    while frame is not None and frame.f_code.co_filename.startswith(package):
        frame, level = frame.f_back, level + 1
    return level


def _agent(table: _Table) -> config_lib.AgentConfig:
    values = dict(table.data)
    preset = values.pop("preset", None)
    if preset is not None and preset not in config_lib.PRESETS:
        raise TaskFileError(
            f"{table.path}: [agent]: preset {preset!r} is not one of {sorted(config_lib.PRESETS)} "
            "(a preset is a named set of agent settings that the table's other keys override)"
        )
    for key, value in values.items():
        if key not in config_lib.FIELD_NAMES:
            near = _nearest(key, config_lib.FIELD_NAMES)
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


def _model_path(path: Path, model_name: str, table: _Table, key: str = "model") -> Path:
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


def _joint_names(table: _Table, key: str, known: list[str]) -> list[str]:
    """Joint names from names or fnmatch patterns, each pattern in model order."""
    raw = table.take(key, (str, list))
    patterns = [raw] if isinstance(raw, str) else raw
    if not patterns:
        raise table.error(key, "at least one joint name or name pattern", raw)
    names: list[str] = []
    for pattern in patterns:
        if not isinstance(pattern, str):
            raise table.error(key, "joint names or name patterns (strings)", raw)
        matched = [n for n in known if fnmatch.fnmatchcase(n, pattern)]
        if not matched:
            raise table.error(key, f"joints of the model (it has {', '.join(known) or 'none'})", pattern)
        names.extend(n for n in matched if n not in names)
    return names


def _grid_box(table: _Table, names: list[str], model: mujoco.MjModel, cells_key: str) -> GridBox:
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


def _goal(table: _Table, model: mujoco.MjModel) -> tuple[str, str, int, np.ndarray, np.ndarray]:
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


def _initial(table: _Table, model: mujoco.MjModel, state: GridBox) -> tuple[np.ndarray, float]:
    qpos = model.qpos0.copy()
    keyframe = table.take("keyframe", str, None)
    if keyframe is not None:
        kid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe)
        if kid < 0:
            raise table.error("keyframe", "the name of a keyframe of the model", keyframe)
        qpos = model.key_qpos[kid].copy()
    values = table.take("qpos", dict, {})
    for name, value in values.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise table.error(f"qpos.{name}", "the name of a joint of the model", name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not _finite(value):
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


def _collisions(table: _Table, model: mujoco.MjModel, action_names: list[str]):
    """Robot geoms, obstacle geoms and the pairs whose contact ends a motion."""
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(model.ngeom)]
    patterns = table.take("geoms", (str, list), [])
    patterns = [patterns] if isinstance(patterns, str) else patterns
    groups = table.take("groups", (int, list), [], expected="a geom group or a list of them")
    groups = [groups] if isinstance(groups, int) else groups
    self_collision = table.take("self_collision", bool, True)
    table.finish()
    obstacle = np.zeros(model.ngeom, dtype=bool)
    for pattern in patterns:
        if not isinstance(pattern, str):
            raise table.error("geoms", "geom names or name patterns (strings)", pattern)
        hits = [g for g, n in enumerate(names) if n and fnmatch.fnmatchcase(n, pattern)]
        if not hits:
            raise table.error("geoms", "names or patterns matching geoms of the model", pattern)
        obstacle[hits] = True
    for group in groups:
        if isinstance(group, bool) or not isinstance(group, int) or not 0 <= group <= 5:
            raise table.error("groups", "geom groups, integers 0 to 5", group)
        obstacle |= model.geom_group == group
    moving = _moving_bodies(model, action_names)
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


def _moving_bodies(model: mujoco.MjModel, joint_names: list[str]) -> np.ndarray:
    """Bodies moved by the named joints: their bodies and everything below them."""
    moving = np.zeros(model.nbody, dtype=bool)
    for name in joint_names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        moving[model.jnt_bodyid[jid]] = True
    for b in range(1, model.nbody):  # parents precede children in MuJoCo's body order
        moving[b] |= moving[model.body_parentid[b]]
    return moving


def _motion(table: _Table, n: int) -> config_lib.Motion:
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


def _servo_gains(model, actuators, dofs, qpos, given, joints, path: Path) -> str:
    """``rrcc.env.servos.set_added_gains``, its refusal of unstable gains named as this file's error."""
    try:
        return servo_lib.set_added_gains(model, actuators, dofs, qpos, given, joints)
    except servo_lib.UnstableGains as err:
        raise TaskFileError(f"{path}: [task] servo_kp/servo_kv: {err}") from None
