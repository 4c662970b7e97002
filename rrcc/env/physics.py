"""The dm-control Physics of a loaded task, with every query the task and its
decisions need: the reaching point, the goal test and the collision filter.

Each rule has its home here, once: ``in_box`` is the goal test of the control-step
task, the macro-motions and their compiled kernels (``Physics.in_goal`` asks it),
``collisions`` the filter that says which contacts end a motion (the kernels read
its table, ``Queries.pairs``). ``for_task`` prepares what they read (views into
MjData, the goal bounds), so the hot loops of ``rrcc.env.environment`` call them
without looking anything up.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numba
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper

from rrcc import inputs
from rrcc.env.taskfile import TaskSpec
from rrcc.spaces import as_slice

_NO_CONTACTS = np.zeros((0, 2), dtype=np.int64)
_NO_CONTACTS.setflags(write=False)
# MuJoCo's warnings that mean the state went bad (mj_checkPos/Vel/Acc; after a bad qacc
# MuJoCo resets the state to qpos0 and goes on, so the warning is the only trace).
_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)
_LIMIT_SLACK = 0.5
"""A limited joint of the task this far beyond a limit, in widths of its range, has diverged: a
stable simulation's limit constraint lets it in by a fraction of a degree."""


@numba.njit(cache=True)
def in_box(point: np.ndarray, box: np.ndarray) -> bool:
    """Whether ``point`` (x, y, z) lies in ``box`` = (x0, x1, y0, y1, z0, z1), bounds
    included: the goal test (a 2-D goal box has z0, z1 = -inf, inf)."""
    return box[0] <= point[0] <= box[1] and box[2] <= point[1] <= box[3] and box[4] <= point[2] <= box[5]


def point_view(spec: TaskSpec, data: mujoco.MjData) -> np.ndarray:
    """The reaching point's (x, y, z) as a view into ``data`` (an MjData of the task's model)."""
    return {"site": data.site_xpos, "geom": data.geom_xpos, "body": data.xpos}[spec.point_kind][spec.point_id]


class Queries(NamedTuple):
    """``in_goal`` and ``collisions`` as arrays, for code that cannot call them (the compiled
    motions of ``rrcc.env.kernels``): the same rules, read from the same tables."""

    point: np.ndarray
    """The reaching point (x, y, z), a view into MjData."""
    goal: np.ndarray
    """The goal box (x0, x1, y0, y1, z0, z1), for ``in_box``."""
    pairs: np.ndarray
    """(ngeom, ngeom) bool: whether a contact of geoms i and j ends a motion."""


class Physics(dm_mujoco.Physics):
    """MuJoCo physics of one task, built by ``for_task`` with the task's resolved names."""

    _spec: TaskSpec

    @classmethod
    def for_task(cls, spec: TaskSpec) -> Physics:
        physics = cls.from_model(wrapper.MjModel(spec.model))
        physics._prepare(spec)
        return physics

    def _prepare(self, spec: TaskSpec) -> None:
        self._spec = spec
        data = self.data.ptr  # MuJoCo never reallocates MjData's arrays: views stay valid
        self._point = point_view(spec, data)
        low = [*spec.goal_low.tolist(), -math.inf][:3]  # a 2-D goal box leaves z free
        high = [*spec.goal_high.tolist(), math.inf][:3]
        self._goal = np.array([low[0], high[0], low[1], high[1], low[2], high[2]])
        self._pairs = spec.collision_pairs
        # The state joints' views (slices when consecutive: a copy of one is one numpy call).
        qpos, dof = as_slice(spec.state_qpos), as_slice(spec.state_dof)
        self._state = (data.qpos[qpos], data.qvel[dof]) if isinstance(qpos, slice) and isinstance(dof, slice) else None
        model = self.model.ptr
        # The joints the task observes or moves: a passive joint outside them (a light fingertip against
        # dm_control's soft limits) may swing past its range and come back; it diverges only as NaN or in
        # MuJoCo's warnings.
        task = np.zeros(model.njnt, dtype=bool)
        task[model.dof_jntid[np.concatenate([spec.state_dof, spec.action_dof])]] = True
        scalar = model.jnt_type >= int(mujoco.mjtJoint.mjJNT_SLIDE)
        limited = np.flatnonzero(model.jnt_limited.astype(bool) & scalar & task)
        ranges = model.jnt_range[limited]
        slack = _LIMIT_SLACK * (ranges[:, 1] - ranges[:, 0])
        self._limited = (model.jnt_qposadr[limited], ranges, limited)
        # What ``divergence`` reads, for its compiled check: the warning counters (a view
        # into MjData), the bad-state kinds, and the limits with their slack.
        self._divergence_args = (
            data.warning.number,
            np.array([int(kind) for kind in _BAD_STATE], dtype=np.int64),
            data.qvel,
            np.array(model.jnt_qposadr[limited], dtype=np.int64),
            ranges[:, 0] - slack,
            ranges[:, 1] + slack,
        )

    def point_position(self) -> np.ndarray:
        """World position (x, y, z) of the task's reaching point, in metres (a copy)."""
        return self._point.copy()

    def in_goal(self) -> bool:
        """Whether the reaching point lies inside the goal box (2-D or 3-D), as of the
        last kinematics computed."""
        return in_box(self._point, self._goal)

    def collisions(self) -> np.ndarray:
        """Geom id pairs (k x 2) of the current contacts that end a motion: the robot
        against an obstacle, or two robot bodies that are not parent and child
        (as the task file's ``[obstacles]`` says). Empty when there are none."""
        data = self.data.ptr
        if data.ncon == 0:
            return _NO_CONTACTS
        geom = data.contact.geom[: data.ncon]
        return geom[self._pairs[geom[:, 0], geom[:, 1]]]

    def compiled_queries(self) -> Queries:
        """``in_goal`` and ``collisions`` as arrays, for the compiled motions of ``rrcc.env.kernels``."""
        # Writeable copies: numba dispatches read-only arrays slowly.
        return Queries(self._point, self._goal.copy(), np.array(self._pairs, dtype=np.bool_))

    def divergence(self, qpos_rows: np.ndarray) -> str | None:
        """Why the simulation has diverged, or None if it has not: MuJoCo warned of a
        bad qpos, qvel or qacc since the last reset, or a row of ``qpos_rows`` (full
        qpos) or the current qvel is not finite, or a row puts a limited hinge or
        slide joint of the task (a state or action joint) more than half its range's width
        beyond a limit."""
        nq = self.model.ptr.nq
        if qpos_rows.dtype != np.float64 or qpos_rows.ndim != 2 or qpos_rows.shape[1] != nq:
            raise inputs.InputError(
                f"Physics.divergence: expected float64 qpos rows of shape (k, {nq}), "
                f"found {qpos_rows.dtype} of shape {qpos_rows.shape}"
            )
        what, a, b = _diverged(qpos_rows, *self._divergence_args)  # once per dynamic decision: compiled
        if what == _FINE:
            return None
        data = self.data.ptr
        if what == _WARNED:
            kind = _BAD_STATE[a]
            return (
                f"MuJoCo found a bad {kind.name[10:].lower()} (NaN, infinite or huge) "
                f"{data.warning[kind].number} time(s) and put the robot back at qpos0"
            )
        if what == _NOT_FINITE:
            return "qpos or qvel is not finite"
        adr, ranges, joints = self._limited
        name = self.model.ptr.joint(int(joints[b])).name
        return (
            f"joint {name!r} at {float(qpos_rows[a, adr[b]]):.6g}, outside its range "
            f"[{float(ranges[b, 0]):.6g}, {float(ranges[b, 1]):.6g}]"
        )

    def contact_free(self, qpos: np.ndarray) -> bool:
        """Put the robot at ``qpos`` (kinematics and contacts only); whether no contact
        there ends a motion. ``qpos`` must be finite within MuJoCo's bound (its collision
        code crashes on NaN)."""
        model, data = self.model.ptr, self.data.ptr
        data.qpos[:] = inputs.numbers("Physics.contact_free: qpos", qpos, (model.nq,), mujoco.mjMAXVAL)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        return len(self.collisions()) == 0

    def state_position(self) -> np.ndarray:
        """Positions of the state joints (rad or m), in the task's order."""
        if self._state is not None:
            return self._state[0].copy()
        return self.data.qpos[self._spec.state_qpos].copy()

    def state_velocity(self) -> np.ndarray:
        """Velocities of the state joints (rad/s or m/s)."""
        if self._state is not None:
            return self._state[1].copy()
        return self.data.qvel[self._spec.state_dof].copy()


_FINE, _WARNED, _NOT_FINITE, _BEYOND = range(4)


@numba.njit(cache=True)
def _diverged(
    qpos_rows: np.ndarray,
    warnings: np.ndarray,
    bad: np.ndarray,
    qvel: np.ndarray,
    adr: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
) -> tuple[int, int, int]:
    """The tests of ``Physics.divergence`` in its order: (_WARNED, i, 0) for the first
    kind ``bad[i]`` MuJoCo warned of, (_NOT_FINITE, 0, 0), (_BEYOND, row, i) for the
    first row (then joint i) of ``qpos_rows`` outside [low[i], high[i]] at qpos address
    ``adr[i]``, or (_FINE, 0, 0)."""
    for i in range(bad.size):
        if warnings[bad[i]]:
            return _WARNED, i, 0
    if not (np.isfinite(qpos_rows).all() and np.isfinite(qvel).all()):
        return _NOT_FINITE, 0, 0
    for row in range(qpos_rows.shape[0]):
        for i in range(adr.size):
            q = qpos_rows[row, adr[i]]
            if q < low[i] or q > high[i]:
                return _BEYOND, row, i
    return _FINE, 0, 0
