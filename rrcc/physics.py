"""The dm-control Physics of a loaded task, with every query the task and its
decisions need: the reaching point, the goal test and the collision filter.

Each rule has its home here, once: ``in_goal`` is the goal test of both the
control-step task and the macro-motions, ``collisions`` the filter that says
which contacts end a motion. ``for_task`` prepares what they read (views into
MjData, the goal bounds as floats), so the hot loops of ``rrcc.decisions`` call
them without looking anything up.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper

from rrcc.taskfile import TaskSpec

_NO_CONTACTS = np.zeros((0, 2), dtype=np.int64)
_NO_CONTACTS.setflags(write=False)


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
        self._point = {"site": data.site_xpos, "geom": data.geom_xpos, "body": data.xpos}[spec.point_kind][
            spec.point_id]
        low = [*spec.goal_low.tolist(), -math.inf][:3]  # a 2-D goal box leaves z free
        high = [*spec.goal_high.tolist(), math.inf][:3]
        self._goal = (low[0], high[0], low[1], high[1], low[2], high[2])
        self._pairs = spec.collision_pairs

    def point_position(self) -> np.ndarray:
        """World position (x, y, z) of the task's reaching point, in metres (a copy)."""
        return self._point.copy()

    def in_goal(self) -> bool:
        """Whether the reaching point lies inside the goal box (2-D or 3-D), as of the
        last kinematics computed."""
        x, y, z = self._point.tolist()
        x0, x1, y0, y1, z0, z1 = self._goal
        return x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1

    def collisions(self) -> np.ndarray:
        """Geom id pairs (k x 2) of the current contacts that end a motion: the robot
        against an obstacle, or two robot bodies that are not parent and child
        (as the task file's ``[obstacles]`` says). Empty when there are none."""
        data = self.data.ptr
        if data.ncon == 0:
            return _NO_CONTACTS
        geom = data.contact.geom[: data.ncon]
        return geom[self._pairs[geom[:, 0], geom[:, 1]]]

    def contact_free(self, qpos: np.ndarray) -> bool:
        """Put the robot at ``qpos`` (kinematics and contacts only); whether no contact
        there ends a motion."""
        model, data = self.model.ptr, self.data.ptr
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        return len(self.collisions()) == 0

    def state_position(self) -> np.ndarray:
        """Positions of the state joints (rad or m), in the task's order."""
        return self.data.qpos[self._spec.state_qpos].copy()

    def state_velocity(self) -> np.ndarray:
        """Velocities of the state joints (rad/s or m/s)."""
        return self.data.qvel[self._spec.state_dof].copy()
