"""The one generic dm-control task: drive joint targets until a point reaches a box.

Both of the paper's tasks, and a user's own robot, are this task with another
task file. At the control-step level (``control_environment``) an action is a
vector of servo targets held for one physics step; the decision level
(``rrcc.decisions``) builds its macro-motions on the same Physics and Task.
"""

from __future__ import annotations

import collections

import mujoco
import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from rrcc.physics import Physics
from rrcc.taskfile import TaskSpec


class Reach(base.Task):
    """Observation, reward and termination of a reaching task.

    Observations (dm_control's ordered dict): ``position`` and ``velocity`` of the
    state joints, and ``tip``, the world position of the reaching point.
    Reward 1 while the point is inside the goal box, which also terminates
    the episode (discount 0).
    """

    def __init__(self, spec: TaskSpec, random=None):
        super().__init__(random=random)
        self._spec = spec

    @property
    def spec(self) -> TaskSpec:
        return self._spec

    def initialize_episode(self, physics: Physics) -> None:
        """Put the robot at the task's initial state, at rest, servos holding it."""
        spec = self._spec
        with physics.reset_context():
            physics.data.qpos[:] = self.initial_qpos(physics)
            physics.data.qvel[:] = 0.0
            physics.data.ctrl[:] = 0.0
            physics.data.ctrl[spec.servos] = physics.data.qpos[spec.action_qpos]
        super().initialize_episode(physics)

    def initial_qpos(self, physics: Physics) -> np.ndarray:
        """The initial qpos; with ``jitter``, a contact-free random draw around it."""
        spec = self._spec
        if spec.jitter == 0.0:
            return spec.initial_qpos.copy()
        model, data = physics.model.ptr, physics.data.ptr
        for _ in range(1000):
            qpos = spec.initial_qpos.copy()
            noise = self.random.uniform(-spec.jitter, spec.jitter, size=spec.state.ndim)
            qpos[spec.state_qpos] = np.clip(qpos[spec.state_qpos] + noise, spec.state.low, spec.state.high)
            data.qpos[:] = qpos
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            if len(physics.collisions()) == 0:
                return qpos
        raise RuntimeError(f"{spec.path}: [initial] jitter={spec.jitter}: found no contact-free initial "
                           "state in 1000 draws")

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """Servo targets of the action joints, within the action box."""
        spec = self._spec
        return specs.BoundedArray(shape=(spec.action.ndim,), dtype=np.float64,
                                  minimum=spec.action.low, maximum=spec.action.high, name="joint_targets")

    def before_step(self, action, physics: Physics) -> None:
        physics.data.ctrl[self._spec.servos] = action

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        return collections.OrderedDict(
            position=physics.state_position(),
            velocity=physics.state_velocity(),
            tip=physics.point_position(),
        )

    def get_reward(self, physics: Physics) -> float:
        return 1.0 if physics.in_goal() else 0.0

    def get_termination(self, physics: Physics) -> float | None:
        return 0.0 if physics.in_goal() else None


def control_environment(spec: TaskSpec, *, seed=None, time_limit: float = 20.0) -> control.Environment:
    """The task at the control-step level, a ``dm_control.rl.control.Environment``."""
    physics = Physics.for_task(spec)
    return control.Environment(physics, Reach(spec, random=seed), time_limit=time_limit)
