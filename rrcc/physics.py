"""The dm-control Physics of a loaded task, with the named queries the task needs."""

from __future__ import annotations

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper

from rrcc.taskfile import TaskSpec


class Physics(dm_mujoco.Physics):
    """MuJoCo physics of one task, built by ``for_task`` with the task's resolved names."""

    _spec: TaskSpec

    @classmethod
    def for_task(cls, spec: TaskSpec) -> "Physics":
        physics = cls.from_model(wrapper.MjModel(spec.model))
        physics._spec = spec
        return physics

    def point_position(self) -> np.ndarray:
        """World position (x, y, z) of the task's reaching point, in metres."""
        spec, data = self._spec, self.data
        if spec.point_kind == "site":
            return data.site_xpos[spec.point_id].copy()
        if spec.point_kind == "geom":
            return data.geom_xpos[spec.point_id].copy()
        return data.xpos[spec.point_id].copy()

    def in_goal(self) -> bool:
        """Whether the reaching point lies inside the goal box (2-D or 3-D)."""
        spec = self._spec
        p = self.point_position()[: spec.goal_low.size]
        return bool(np.all(p >= spec.goal_low) and np.all(p <= spec.goal_high))

    def collisions(self) -> np.ndarray:
        """Geom id pairs (k x 2) of the current contacts that end a motion: the robot
        against an obstacle, or two robot bodies that are not parent and child."""
        ncon = self.data.ncon
        if ncon == 0:
            return np.zeros((0, 2), dtype=np.int64)
        geom = self.data.contact.geom[:ncon]
        return geom[self._spec.collision_pairs[geom[:, 0], geom[:, 1]]]

    def state_position(self) -> np.ndarray:
        """Positions of the state joints (rad or m), in the task's order."""
        return self.data.qpos[self._spec.state_qpos].copy()

    def state_velocity(self) -> np.ndarray:
        """Velocities of the state joints (rad/s or m/s)."""
        return self.data.qvel[self._spec.state_dof].copy()
