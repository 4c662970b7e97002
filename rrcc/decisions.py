"""The decision-level environment: one step is one macro-motion (READING.md's semi-MDP).

``step(joint_targets)`` moves the robot from where it is toward the targets
along a straight line in joint space, no joint moving more than its ``speed``
allows per physics step, and ends the decision at the first of: a contact that
counts as a collision, the reaching point entering the goal box, arrival at the
targets, or the step cap. MuJoCo decides collisions (its contacts) in both
motion modes:

- ``dynamic``: the position servos track the moving reference under MuJoCo's
  dynamics. Each physics step is split into ``mj_step1`` (kinematics and
  contacts of the current state) and ``mj_step2`` (integration), so that
  outcomes are decided from the state's own kinematics, not the previous one.
- ``kinematic``: the paper's own motion model. qpos is set along the line in
  the same steps, with ``mj_kinematics`` + ``mj_collision`` at each.

After a collision the robot is put back at the last contact-free state on
its path and, by default, backed off ``backoff`` further along the path
(measured on the joint that moved most), at rest: stopping right at the contact
pins an 8-link arm against whatever it touched.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import dm_env
import mujoco
import numpy as np
from dm_env import specs

from rrcc.physics import Physics
from rrcc.task import Reach
from rrcc.taskfile import TaskSpec

Outcome = Literal["goal", "collision", "arrived", "timeout"]
OUTCOMES: tuple[Outcome, ...] = ("goal", "collision", "arrived", "timeout")
_STATE_FIELDS = ("qpos", "qvel", "act", "ctrl", "qacc_warmstart", "time")  # time last: a scalar


@dataclasses.dataclass(frozen=True)
class Decision:
    """What one macro-motion did."""

    outcome: Outcome
    steps: int
    """Physics steps simulated (kinematic steps in kinematic mode)."""
    qpos: np.ndarray
    """Full qpos at the start and after each physics step, shape (steps + 1, nq); after
    a collision one more row, where the robot was put back (the state it rests in)."""
    targets: np.ndarray
    contacts: np.ndarray
    """Geom id pairs of the contacts that ended the motion (empty unless a collision)."""

    @property
    def final_qpos(self) -> np.ndarray:
        return self.qpos[-1]


class DecisionEnvironment(dm_env.Environment):
    """A dm_env environment whose actions are joint targets and whose steps are decisions."""

    def __init__(self, spec: TaskSpec, *, seed=None):
        self._spec = spec
        self._physics = Physics.for_task(spec)
        self._task = Reach(spec, random=seed)
        self._model = self._physics.model.ptr
        self._data = self._physics.data.ptr
        adr = spec.action_qpos
        contiguous = adr.size and np.array_equal(adr, np.arange(adr[0], adr[0] + adr.size))
        self._adr = slice(int(adr[0]), int(adr[0]) + adr.size) if contiguous else adr
        self._dof = spec.action_dof
        self._point = {"site": lambda d: d.site_xpos, "geom": lambda d: d.geom_xpos,
                       "body": lambda d: d.xpos}[spec.point_kind]
        self._goal_box = list(zip(spec.goal_low.tolist(), spec.goal_high.tolist()))
        self._decisions = 0
        self._reset_next = True
        self.last_decision: Decision | None = None

    # --- dm_env interface -------------------------------------------------
    def reset(self) -> dm_env.TimeStep:
        self._task.initialize_episode(self._physics)
        self._decisions = 0
        self._reset_next = False
        self.last_decision = None
        return dm_env.restart(self._task.get_observation(self._physics))

    def step(self, action) -> dm_env.TimeStep:
        if self._reset_next:
            return self.reset()
        targets = self._check_action(action)
        if self._spec.motion.mode == "kinematic":
            decision = self._move_kinematic(targets)
        else:
            decision = self._move_dynamic(targets)
        self.last_decision = decision
        self._decisions += 1
        observation = self._task.get_observation(self._physics)
        if decision.outcome == "goal":
            self._reset_next = True
            return dm_env.termination(reward=1.0, observation=observation)
        if self._spec.max_decisions and self._decisions >= self._spec.max_decisions:
            self._reset_next = True
            return dm_env.truncation(reward=0.0, observation=observation)
        return dm_env.transition(reward=0.0, observation=observation)

    def observation_spec(self):
        n = self._spec.state.ndim
        return {"position": specs.Array((n,), np.float64, name="position"),
                "velocity": specs.Array((n,), np.float64, name="velocity"),
                "tip": specs.Array((3,), np.float64, name="tip")}

    def action_spec(self) -> specs.BoundedArray:
        return self._task.action_spec(self._physics)

    # --- what callers may read --------------------------------------------
    @property
    def physics(self) -> Physics:
        """The dm-control Physics (its state is the robot's state between decisions)."""
        return self._physics

    @property
    def task(self) -> Reach:
        return self._task

    @property
    def task_spec(self) -> TaskSpec:
        return self._spec

    @property
    def decisions(self) -> int:
        """Decisions taken in the current episode."""
        return self._decisions

    def snapshot(self) -> dict[str, np.ndarray]:
        """Everything needed to continue this environment exactly: the physics state,
        the decision count of the episode and the task's random state (for checkpoints)."""
        data = self._data
        state = {name: np.array(getattr(data, name), dtype=np.float64) for name in _STATE_FIELDS}
        state["decisions"] = np.array([self._decisions, int(self._reset_next)], dtype=np.int64)
        kind, keys, pos, has_gauss, cached = self._task.random.get_state()
        state["task_random"] = keys
        state["task_random_meta"] = np.array([pos, has_gauss], dtype=np.int64)
        state["task_random_gauss"] = np.array([cached], dtype=np.float64)
        return state

    def restore(self, state: dict[str, np.ndarray]) -> None:
        """Continue from a ``snapshot``."""
        data = self._data
        for name in _STATE_FIELDS[:-1]:
            getattr(data, name)[...] = state[name]
        data.time = float(state["time"])
        self._decisions, reset_next = (int(v) for v in state["decisions"])
        self._reset_next = bool(reset_next)
        pos, has_gauss = (int(v) for v in state["task_random_meta"])
        self._task.random.set_state(("MT19937", state["task_random"], pos, has_gauss,
                                     float(state["task_random_gauss"][0])))
        mujoco.mj_forward(self._model, data)

    # --- the macro-motion ------------------------------------------------
    def _check_action(self, action) -> np.ndarray:
        action_box = self._spec.action
        targets = np.asarray(action, dtype=np.float64)
        if targets.shape != (action_box.ndim,):
            raise ValueError(f"{self._spec.name}: expected joint targets of shape ({action_box.ndim},) for "
                             f"{', '.join(action_box.names)}, found shape {targets.shape}")
        if not np.all(np.isfinite(targets)):
            bad = action_box.names[int(np.flatnonzero(~np.isfinite(targets))[0])]
            raise ValueError(f"{self._spec.name}: joint target for {bad!r} is not finite: {targets.tolist()}")
        slack = 1e-9 * (action_box.high - action_box.low)
        outside = (targets < action_box.low - slack) | (targets > action_box.high + slack)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise ValueError(f"{self._spec.name}: joint target {targets[i]!r} for {action_box.names[i]!r} is "
                             f"outside its range [{action_box.low[i]!r}, {action_box.high[i]!r}]")
        return np.clip(targets, action_box.low, action_box.high)

    def _steps_for(self, delta: np.ndarray) -> int:
        return int(math.ceil(float(np.max(np.abs(delta) / self._spec.motion.step)) - 1e-9))

    def _in_goal(self) -> bool:
        p = self._point(self._data)[self._spec.point_id]
        for (lo, hi), x in zip(self._goal_box, p):
            if not lo <= x <= hi:
                return False
        return True

    def _collision_pairs(self) -> np.ndarray | None:
        ncon = self._data.ncon
        if ncon == 0:
            return None
        geom = self._data.contact.geom[:ncon]
        hits = geom[self._spec.collision_pairs[geom[:, 0], geom[:, 1]]]
        return hits if len(hits) else None

    def _contact_free(self, qpos: np.ndarray) -> bool:
        self._data.qpos[:] = qpos
        mujoco.mj_kinematics(self._model, self._data)
        mujoco.mj_collision(self._model, self._data)
        return self._collision_pairs() is None

    def _move_kinematic(self, targets: np.ndarray) -> Decision:
        model, data, adr, motion = self._model, self._data, self._adr, self._spec.motion
        start = data.qpos.copy()
        delta = targets - start[adr]
        n = self._steps_for(delta)
        steps = min(n, motion.max_steps)
        traj = np.repeat(start[None], steps + 1, axis=0)
        traj[1:, adr] = start[adr] + (np.arange(1, steps + 1)[:, None] / max(n, 1)) * delta
        outcome: Outcome = "arrived" if steps == n else "timeout"
        for k in range(1, steps + 1):
            data.qpos[adr] = traj[k, adr]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            hits = self._collision_pairs()
            if hits is not None:
                return self._collided(traj[:k + 1], k, delta, targets, hits)
            if self._in_goal():
                outcome, traj = "goal", traj[:k + 1]
                break
        data.qvel[:] = 0.0
        data.ctrl[self._spec.servos] = data.qpos[adr]
        return Decision(outcome, len(traj) - 1, traj, targets, np.zeros((0, 2), np.int64))

    def _move_dynamic(self, targets: np.ndarray) -> Decision:
        model, data, adr, motion = self._model, self._data, self._adr, self._spec.motion
        servos = self._spec.servos
        start = data.qpos[adr].copy()
        delta = targets - start
        n = max(self._steps_for(delta), 1)
        traj = [data.qpos.copy()]
        for k in range(motion.max_steps + 1):
            mujoco.mj_step1(model, data)  # kinematics and contacts of the state reached by step k
            if k > 0:
                hits = self._collision_pairs()
                if hits is not None:
                    return self._collided(np.array(traj), k, delta, targets, hits)
                if self._in_goal():
                    return Decision("goal", k, np.array(traj), targets, np.zeros((0, 2), np.int64))
                if (k >= n and np.max(np.abs(data.qpos[adr] - targets)) <= motion.tolerance
                        and np.max(np.abs(data.qvel[self._dof])) <= motion.settle_velocity):
                    return Decision("arrived", k, np.array(traj), targets, np.zeros((0, 2), np.int64))
            if k == motion.max_steps:
                break
            data.ctrl[servos] = start + delta * min((k + 1) / n, 1.0)
            mujoco.mj_step2(model, data)
            traj.append(data.qpos.copy())
        return Decision("timeout", motion.max_steps, np.array(traj), targets, np.zeros((0, 2), np.int64))

    def _collided(self, traj: np.ndarray, k: int, delta: np.ndarray, targets: np.ndarray,
                  hits: np.ndarray) -> Decision:
        """Put the robot back after the collision found at step k; the Decision that says so."""
        adr, motion = self._adr, self._spec.motion
        free = traj[k - 1].copy()
        rest = free
        if motion.collision == "backoff" and motion.backoff > 0:
            unit = delta / np.max(np.abs(delta))  # 1 on the joint that moves most
            travelled = float(np.max(np.abs(free[adr] - traj[0][adr])))
            rest = free.copy()
            rest[adr] = free[adr] - min(motion.backoff, travelled) * unit
        for candidate in (rest, free, traj[0]):
            if self._contact_free(candidate):
                rest = candidate
                break
        data = self._data
        data.qpos[:] = rest
        data.qvel[:] = 0.0
        data.act[:] = 0.0
        data.ctrl[self._spec.servos] = rest[adr]
        mujoco.mj_forward(self._model, data)
        return Decision("collision", k, np.vstack([traj, rest[None]]), targets, hits.copy())


def load(name_or_path, *, seed=None) -> DecisionEnvironment:
    """The decision-level environment of a bundled task name or a task file path."""
    from rrcc import taskfile

    return DecisionEnvironment(taskfile.load(name_or_path), seed=seed)
