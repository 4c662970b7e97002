"""The one generic dm-control task: drive joint targets until a point reaches a box.

Both of the paper's tasks, and a user's own robot, are this task with another
task file. The task owns the episode's rules: the observation, the reward of each
outcome, termination and truncation. At the control-step level
(``control_environment``) an action is a vector of servo targets held for one
physics step; at the decision level (``rrcc.env.environment``) an action is a
macro-motion whose outcome the task turns into a TimeStep (``timestep_after``).
"""

from __future__ import annotations

import collections
from typing import Literal

import dm_env
import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from rrcc.env.physics import Physics
from rrcc.env.taskfile import TaskFileError, TaskSpec

Outcome = Literal["goal", "collision", "arrived", "timeout"]
"""How a macro-motion ended: the reaching point entered the goal box, a contact that
counts ended it, the robot arrived at its targets, or the step cap ran out."""
OUTCOMES: tuple[Outcome, ...] = ("goal", "collision", "arrived", "timeout")
EpisodeEnd = Literal["goal", "truncated"]
"""How an episode ended: the goal reached (termination), or its time limit (truncation)."""
_MID, _LAST = dm_env.StepType.MID, dm_env.StepType.LAST


class Reach(base.Task):
    """Observation, reward and termination of a reaching task.

    Observations (dm_control's ordered dict): ``position`` and ``velocity`` of the
    state joints, and ``tip``, the world position of the reaching point.
    Reward 1 when the point is inside the goal box, which also terminates the
    episode (discount 0); every other outcome gives 0. At the decision level an
    episode is truncated (discount 1: a time limit is not termination) after the
    task file's ``max_decisions``.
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
            # The model's own servos on other joints hold them where they start (a length of gear·q).
            gear = physics.model.actuator_gear[spec.other_servos, 0]
            physics.data.ctrl[spec.other_servos] = gear * physics.data.qpos[spec.other_servo_qpos]
        super().initialize_episode(physics)

    def initial_qpos(self, physics: Physics) -> np.ndarray:
        """The initial qpos; with ``jitter``, a contact-free random draw around it."""
        spec = self._spec
        if spec.jitter == 0.0:
            return spec.initial_qpos.copy()
        for _ in range(1000):
            qpos = spec.initial_qpos.copy()
            noise = self.random.uniform(-spec.jitter, spec.jitter, size=spec.state.ndim)
            qpos[spec.state_qpos] = np.clip(qpos[spec.state_qpos] + noise, spec.state.low, spec.state.high)
            if physics.contact_free(qpos):
                return qpos
        raise TaskFileError(
            f"{spec.path}: [initial] jitter={spec.jitter}: found no contact-free initial state in 1000 draws"
        )

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """Servo targets of the action joints, within the action box."""
        spec = self._spec
        return specs.BoundedArray(
            shape=(spec.action.ndim,),
            dtype=np.float64,
            minimum=spec.action.low,
            maximum=spec.action.high,
            name="joint_targets",
        )

    def before_step(self, action, physics: Physics) -> None:
        physics.data.ctrl[self._spec.servos] = action

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        # Filled key by key: quicker than keyword arguments, once per decision.
        observation = collections.OrderedDict()
        observation["position"] = physics.state_position()
        observation["velocity"] = physics.state_velocity()
        observation["tip"] = physics.point_position()
        return observation

    def observation_spec(self, physics: Physics) -> collections.OrderedDict:
        """Specs of ``get_observation``: positions within the joints' limits (unbounded
        for a joint without), velocities and the reaching point unbounded."""
        spec, model = self._spec, physics.model
        n = spec.state.ndim
        joints = model.dof_jntid[spec.state_dof]
        limited = model.jnt_limited[joints].astype(bool)
        low = np.where(limited, model.jnt_range[joints, 0], -np.inf)
        high = np.where(limited, model.jnt_range[joints, 1], np.inf)
        return collections.OrderedDict(
            position=specs.BoundedArray((n,), np.float64, low, high, name="position"),
            velocity=specs.Array((n,), np.float64, name="velocity"),
            tip=specs.Array((3,), np.float64, name="tip"),
        )

    # --- the rules of an episode: one home each --------------------------------

    @staticmethod
    def reached(outcome: Outcome | None) -> bool:
        """Whether a decision that ended in ``outcome`` reached the goal (None: a state on
        the way): the goal test of a decision, which the reward, the termination, the
        training loop's count of goals and the evaluation ask."""
        return outcome == "goal"

    @staticmethod
    def reward_of(outcome: Outcome | None) -> float:
        """The reward of a decision's outcome (None: a state on the way, no outcome yet)."""
        return 1.0 if Reach.reached(outcome) else 0.0

    @staticmethod
    def terminates(outcome: Outcome | None) -> bool:
        """Whether the outcome ends the episode for good (nothing to bootstrap from)."""
        return Reach.reached(outcome)

    def truncates(self, decisions: int) -> bool:
        """Whether an episode of ``decisions`` decisions has reached its time limit."""
        return bool(self._spec.max_decisions) and decisions >= self._spec.max_decisions

    def episode_end(self, outcome: Outcome, decisions: int) -> EpisodeEnd | None:
        """How the episode ends with its ``decisions``-th decision, ended in ``outcome``:
        "goal" (terminated), "truncated" (its time limit), or None (it goes on)."""
        if self.terminates(outcome):
            return "goal"
        return "truncated" if self.truncates(decisions) else None

    def timestep_after(self, outcome: Outcome, decisions: int, physics: Physics) -> dm_env.TimeStep:
        """The TimeStep after the episode's ``decisions``-th decision ended in ``outcome``."""
        observation = self.get_observation(physics)
        reward = self.reward_of(outcome)
        end = self.episode_end(outcome, decisions)
        # dm_env.termination / truncation / transition, built directly (once per decision).
        if end == "goal":
            return dm_env.TimeStep(_LAST, reward, 0.0, observation)
        if end == "truncated":  # a time limit is not termination: discount 1
            return dm_env.TimeStep(_LAST, reward, 1.0, observation)
        return dm_env.TimeStep(_MID, reward, 1.0, observation)

    def get_reward(self, physics: Physics) -> float:
        return self.reward_of("goal" if physics.in_goal() else None)

    def get_termination(self, physics: Physics) -> float | None:
        return 0.0 if self.terminates("goal" if physics.in_goal() else None) else None


def control_environment(spec: TaskSpec, *, seed=None, time_limit: float = 20.0) -> control.Environment:
    """The task at the control-step level, a ``dm_control.rl.control.Environment``."""
    physics = Physics.for_task(spec)
    return control.Environment(physics, Reach(spec, random=seed), time_limit=time_limit)
