"""The decision-level environment: one step is one macro-motion (the paper's semi-MDP,
docs/paper.md).

``step(joint_targets)`` moves the robot from where it is toward the targets
along a straight line in joint space, no joint moving more than its ``speed``
allows per physics step, and ends the decision at the first of: a contact that
counts as a collision, the reaching point entering the goal box, arrival at the
targets, or the step cap. MuJoCo decides collisions (its contacts, filtered by
``Physics.collisions``) in both motion modes; what an outcome means for the
episode (reward, termination, truncation) is the task's to say
(``Reach.timestep_after``):

- ``dynamic``: the position servos track the moving reference under MuJoCo's
  dynamics. Each physics step is split into ``mj_step1`` (kinematics and
  contacts of the current state) and ``mj_step2`` (integration), so that
  outcomes are decided from the state's own kinematics, not the previous one.
- ``kinematic``: the paper's own motion model. qpos is set along the line in
  the same steps, with ``mj_kinematics`` + ``mj_collision`` at each.

After a collision the robot is put back at the last contact-free state on
its path and, by default, backed off ``backoff`` further along the motion's
line (measured on the joint that moved most; past the motion's start when the
motion was shorter; not if that state is in contact), at rest: stopping right
at the contact pins an 8-link arm against whatever it touched.

Both motions run compiled where ``rrcc.env.kernels`` can (one call per decision,
the same MuJoCo calls in the same order, so the very same decisions; on a real
scene a kinematic motion scans its states on the task's scan model first,
``rrcc.env.scan``, which computes only what the task counts); the Python loops
here are the reference they are tested against and the fallback. A
dynamic motion that diverges (MuJoCo's bad-state warnings, a non-finite state or
joints far beyond their limits: ``Physics.divergence``) raises ``UnstablePhysics``.
"""

from __future__ import annotations

import dataclasses
import math
import operator

import dm_env
import mujoco
import numpy as np
from dm_env import specs

from rrcc import inputs
from rrcc.env import check, kernels, taskfile
from rrcc.env import scan as scan_model
from rrcc.env.kernels import Ending
from rrcc.env.physics import Physics, point_view
from rrcc.env.task import OUTCOMES, EpisodeEnd, Outcome, Reach
from rrcc.env.taskfile import TaskSpec
from rrcc.spaces import as_slice

__all__ = ["OUTCOMES", "Decision", "DecisionEnvironment", "EpisodeEnd", "Outcome", "UnstablePhysics", "load"]
_NO_CONTACTS = np.zeros((0, 2), dtype=np.int64)
_NO_CONTACTS.setflags(write=False)
_OUTCOME: dict[Ending, Outcome] = {
    Ending.GOAL: "goal",
    Ending.COLLIDED: "collision",
    Ending.ARRIVED: "arrived",
    Ending.RAN_OUT: "timeout",
}
_STATE_FIELDS = ("qpos", "qvel", "act", "ctrl", "qacc_warmstart", "time")  # time last: a scalar


class UnstablePhysics(ValueError):
    """A dynamic motion diverged: the model's numbers (its timestep, its servos' gains)
    do not simulate stably. A ValueError, like any other unfit input: no decision is
    returned, so nothing learns from the broken state, and ``rrcc`` reports it as an
    error naming the task file."""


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

    @property
    def reached(self) -> bool:
        """Whether the decision reached the goal (the task's test, ``Reach.reached``)."""
        return Reach.reached(self.outcome)


def _decision(outcome: Outcome, steps: int, qpos: np.ndarray, targets: np.ndarray, contacts: np.ndarray) -> Decision:
    """``Decision(...)``, built as the decision loop needs it once per decision: a frozen
    dataclass's ``__init__`` pays an ``object.__setattr__`` per field, and filling the
    new instance's ``__dict__`` gives the same object at half the cost."""
    decision = object.__new__(Decision)
    decision.__dict__.update(outcome=outcome, steps=steps, qpos=qpos, targets=targets, contacts=contacts)
    return decision


class DecisionEnvironment(dm_env.Environment):
    """A dm_env environment whose actions are joint targets and whose steps are decisions."""

    def __init__(self, spec: TaskSpec, *, seed=None, compiled: bool = True, scan: bool = True):
        """``compiled=False`` runs the motions' Python loops (the reference) even where
        ``rrcc.env.kernels`` is available; ``scan=False`` runs compiled kinematic motions
        on the task's own model only, without its scan model (to measure what it saves)."""
        self._spec = spec
        self._physics = Physics.for_task(spec)
        self._task = Reach(spec, random=seed)
        self._model = self._physics.model.ptr
        self._data = self._physics.data.ptr
        self._adr = as_slice(spec.action_qpos)
        # The action box and the joints' step as Python floats: per-element loops over a
        # handful of joints are cheaper than numpy calls on them.
        self._low, self._high = spec.action.low.tolist(), spec.action.high.tolist()
        self._slack = (1e-9 * (spec.action.high - spec.action.low)).tolist()
        self._step = spec.joint_step.tolist()
        self._dof = as_slice(spec.action_dof)
        self._servos = as_slice(spec.servos)
        self._qpos = self._data.qpos  # a view: MuJoCo never reallocates MjData's arrays
        self._kinematic = spec.motion.mode == "kinematic"
        # The scan model of kinematic motions and its MjData (the kernels hold their addresses).
        scanning = scan and self._kinematic and compiled and kernels.available()
        self._scan = scan_model.for_task(spec) if scanning else None
        self._scan_data = scan_model.new_data(self._scan) if self._scan is not None else None
        self._motion = self._compiled_motion() if compiled and kernels.available() else None
        self._decisions = 0
        self._reset_next = True
        self._episode_end: EpisodeEnd | None = None
        self.last_decision: Decision | None = None

    def _compiled_motion(self) -> kernels.Motion:
        """What the kernels read and write."""
        spec, queries, found, data = self._spec, self._physics.compiled_queries(), self._scan, self._scan_data
        mj = kernels.handles(self._model, self._data, queries.point)
        if found is None:
            return kernels.motion(spec, mj, queries)
        return kernels.motion(spec, mj, queries, found, kernels.handles(found.model, data, point_view(spec, data)))

    # --- dm_env interface -------------------------------------------------
    def reset(self) -> dm_env.TimeStep:
        self._task.initialize_episode(self._physics)
        self._decisions = 0
        self._reset_next = False
        self._episode_end = None
        self.last_decision = None
        return dm_env.restart(self._task.get_observation(self._physics))

    def step(self, action) -> dm_env.TimeStep:
        if self._reset_next:
            return self.reset()
        targets = self._check_action(action)
        decision = self._move_kinematic(targets) if self._kinematic else self._move_dynamic(targets)
        self.last_decision = decision
        self._decisions += 1
        self._episode_end = self._task.episode_end(decision.outcome, self._decisions)
        timestep = self._task.timestep_after(decision.outcome, self._decisions, self._physics)
        self._reset_next = timestep.step_type is dm_env.StepType.LAST
        return timestep

    def observation_spec(self):
        return self._task.observation_spec(self._physics)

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
    def compiled(self) -> bool:
        """Whether the motions run as compiled kernels (else the Python reference)."""
        return self._motion is not None

    @property
    def scans(self) -> bool:
        """Whether kinematic motions scan their states on a scan model (``rrcc.env.scan``)."""
        return self._scan is not None

    @property
    def episode_end(self) -> EpisodeEnd | None:
        """How the episode ended with the last decision, as the task says (``Reach.episode_end``):
        "goal", "truncated", or None while it goes on (and after a reset)."""
        return self._episode_end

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
        _, keys, pos, has_gauss, cached = self._task.random.get_state()
        state["task_random"] = keys
        state["task_random_meta"] = np.array([pos, has_gauss], dtype=np.int64)
        state["task_random_gauss"] = np.array([cached], dtype=np.float64)
        return state

    def restore(self, state: dict[str, np.ndarray]) -> None:
        """Continue from a ``snapshot`` (each of its arrays checked first: ``InputError``
        naming the one that is missing, of another shape, not finite or out of range)."""
        state = self._checked_snapshot(state)
        data = self._data
        for name in _STATE_FIELDS[:-1]:
            getattr(data, name)[...] = state[name]
        data.time = float(state["time"])
        self._decisions, reset_next = (int(v) for v in state["decisions"])
        self._reset_next = bool(reset_next)
        self._episode_end = None
        pos, has_gauss = (int(v) for v in state["task_random_meta"])
        self._task.random.set_state(
            ("MT19937", state["task_random"], pos, has_gauss, float(state["task_random_gauss"][0]))
        )
        mujoco.mj_forward(self._model, data)

    def _checked_snapshot(self, state: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``state`` with every array as ``snapshot`` lays it out: the physics finite within
        MuJoCo's bound, the decision count and the random state's position in range."""
        layout = self.snapshot()
        missing = sorted(set(layout) - set(state))
        if missing:
            raise inputs.InputError(f"DecisionEnvironment.restore: expected a snapshot, found no {missing[0]!r}")
        out = {}
        for name, like in layout.items():
            what = f"DecisionEnvironment.restore: {name}"
            if like.dtype == np.float64:
                out[name] = inputs.numbers(what, state[name], like.shape, mujoco.mjMAXVAL)
            else:  # counters and the Mersenne Twister's keys: integers, bounded per array
                top = {"decisions": [np.iinfo(np.int64).max, 2], "task_random_meta": [625, 2]}
                out[name] = inputs.indices(what, state[name], top.get(name, 2**32), like.shape).astype(like.dtype)
        return out

    # --- the macro-motion ------------------------------------------------
    def _check_action(self, action) -> np.ndarray:
        """The targets as a new float array, clipped into the action box; an error for
        any target outside it (beyond a rounding slack) or not finite."""
        try:
            targets = np.array(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise inputs.InputError(f"{self._spec.name}: expected joint targets (numbers), found {action!r}") from None
        if targets.shape != (len(self._low),):
            box = self._spec.action
            raise inputs.InputError(
                f"{self._spec.name}: expected joint targets of shape ({box.ndim},) for "
                f"{', '.join(box.names)}, found shape {targets.shape}"
            )
        values = targets.tolist()
        if all(map(operator.le, self._low, values)) and all(map(operator.le, values, self._high)):
            return targets  # the usual case, decided in C; nan and the rest below
        clip = False
        for x, lo, hi, slack in zip(values, self._low, self._high, self._slack):
            if not lo <= x <= hi:  # also catches nan
                if not lo - slack <= x <= hi + slack:
                    raise self._action_error(targets)
                clip = True
        return np.clip(targets, self._spec.action.low, self._spec.action.high) if clip else targets

    def _action_error(self, targets: np.ndarray) -> inputs.InputError:
        box, name = self._spec.action, self._spec.name
        if not np.all(np.isfinite(targets)):
            bad = box.names[int(np.flatnonzero(~np.isfinite(targets))[0])]
            return inputs.InputError(f"{name}: joint target for {bad!r} is not finite: {targets.tolist()}")
        i = int(np.flatnonzero((targets < box.low) | (targets > box.high))[0])
        return inputs.InputError(
            f"{name}: joint target {float(targets[i])!r} for {box.names[i]!r} is outside its "
            f"range [{float(box.low[i])!r}, {float(box.high[i])!r}]"
        )

    def _steps_for(self, delta: np.ndarray) -> int:
        """Physics steps that the motion by ``delta`` takes at the joints' speeds."""
        steps = max(abs(d) / s for d, s in zip(delta.tolist(), self._step))
        return int(math.ceil(steps - 1e-9))

    def _move_kinematic(self, targets: np.ndarray) -> Decision:
        if self._motion is not None:  # the motion, and the robot at rest where it ended, in one call
            k, how, found = kernels.kinematic_motion(self._motion, targets)
            if how == Ending.UNREADABLE:
                self._unreadable(k)
            return self._compiled_decision(k, how, found, targets)
        motion, data = self._spec.motion, self._data
        qpos, adr = self._qpos, self._adr
        delta = targets - qpos[adr]
        n = self._steps_for(delta)
        steps = min(n, motion.max_steps)
        traj, k, how, hits = self._run_kinematic(delta, n, steps)
        if how == Ending.COLLIDED:
            return self._collided(traj, k, delta, targets, hits)
        data.qvel[:] = 0.0
        data.ctrl[self._servos] = qpos[adr]
        return Decision(_OUTCOME[how], k, traj[: k + 1], targets, _NO_CONTACTS)

    def _compiled_decision(self, k: int, how: Ending, found: int, targets: np.ndarray) -> Decision:
        rows = k + 2 if how == Ending.COLLIDED else k + 1
        hits = self._motion.hits[:found].copy() if found else _NO_CONTACTS
        return _decision(_OUTCOME[how], k, self._motion.traj[:rows].copy(), targets, hits)

    def _run_kinematic(self, delta: np.ndarray, n: int, steps: int) -> tuple[np.ndarray, int, Ending, np.ndarray]:
        """The reference of ``kernels.kinematic_motion``: the same motion, in Python,
        returning the trajectory, the last row put, how it ended and the collisions."""
        model, data, qpos, adr, physics = self._model, self._data, self._qpos, self._adr, self._physics
        kinematics, collision = mujoco.mj_kinematics, mujoco.mj_collision
        start = qpos.copy()
        traj = np.repeat(start[None], steps + 1, axis=0)
        traj[1:, adr] = start[adr] + (np.arange(1, steps + 1)[:, None] / max(n, 1)) * delta
        for k in range(1, steps + 1):  # whole rows; contacts looked at only when there are any
            qpos[:] = traj[k]
            kinematics(model, data)
            collision(model, data)
            if data.ncon and len(hits := physics.collisions()):
                return traj, k, Ending.COLLIDED, hits
            if physics.in_goal():
                return traj, k, Ending.GOAL, _NO_CONTACTS
        return traj, steps, Ending.ARRIVED if steps == n else Ending.RAN_OUT, _NO_CONTACTS

    def _move_dynamic(self, targets: np.ndarray) -> Decision:
        if self._motion is not None:
            k, how, found = kernels.dynamic_motion(self._motion, targets)
            if how == Ending.UNREADABLE:
                self._unreadable(k)
            self._check_stable(self._motion.traj[: k + 1], k)
            if how == Ending.COLLIDED:  # after the check: never put back from a diverged state
                kernels.put_back(self._motion, targets, k)
            return self._compiled_decision(k, how, found, targets)
        delta = targets - self._qpos[self._adr]
        traj, k, how, hits = self._run_dynamic(delta, targets, max(self._steps_for(delta), 1))
        self._check_stable(traj[: k + 1], k)
        if how == Ending.COLLIDED:
            return self._collided(traj, k, delta, targets, hits)
        return Decision(_OUTCOME[how], k, traj[: k + 1].copy(), targets, _NO_CONTACTS)

    def _check_stable(self, traj: np.ndarray, k: int) -> None:
        """Raise UnstablePhysics if the dynamic motion's states so far have diverged."""
        reason = self._physics.divergence(traj)
        if reason is not None:
            raise UnstablePhysics(
                f"{self._spec.path}: the dynamic motion of decision {self._decisions + 1} "
                f"diverged by physics step {k}: {reason}; the model's timestep is "
                f"{self._model.opt.timestep:g} s (a smaller timestep or gentler servos keep "
                "it stable)"
            )

    def _run_dynamic(
        self, delta: np.ndarray, targets: np.ndarray, n: int
    ) -> tuple[np.ndarray, int, Ending, np.ndarray]:
        """The reference of ``kernels.dynamic_motion``: physics steps with the servos
        tracking the straight line (n steps), then holding the targets, until a
        collision, the goal, arrival or the step cap; traj[k] is the state after step k."""
        model, data, qpos, adr, dof, servos, physics = (
            self._model,
            self._data,
            self._qpos,
            self._adr,
            self._dof,
            self._servos,
            self._physics,
        )
        motion, qvel, ctrl, step1, step2 = self._spec.motion, data.qvel, data.ctrl, mujoco.mj_step1, mujoco.mj_step2
        start = qpos[adr].copy()
        reference = start + delta * (np.arange(1, n + 1)[:, None] / n)  # the servos' reference per step
        traj = np.empty((motion.max_steps + 1, qpos.size))
        traj[0] = qpos
        for k in range(motion.max_steps + 1):
            step1(model, data)  # kinematics and contacts of the state reached by step k
            if k > 0:
                if data.ncon and len(hits := physics.collisions()):
                    return traj, k, Ending.COLLIDED, hits
                if physics.in_goal():
                    return traj, k, Ending.GOAL, _NO_CONTACTS
                if (
                    k >= n
                    and np.max(np.abs(qvel[dof])) <= motion.settle_velocity
                    and np.max(np.abs(qpos[adr] - targets)) <= motion.tolerance
                ):
                    return traj, k, Ending.ARRIVED, _NO_CONTACTS
            if k == motion.max_steps:
                break
            ctrl[servos] = reference[k] if k < n else targets
            step2(model, data)
            traj[k + 1] = qpos
        return traj, motion.max_steps, Ending.RAN_OUT, _NO_CONTACTS

    def _unreadable(self, k: int) -> None:
        """The error of a kernel that could not read the contacts (kernels.available() checked
        the layout: a bug)."""
        raise RuntimeError(f"{self._spec.name}: rrcc.env.kernels read an ncon beyond MjData's arena at step {k}")

    def _collided(self, traj: np.ndarray, k: int, delta: np.ndarray, targets: np.ndarray, hits: np.ndarray) -> Decision:
        """Put the robot back after the collision found at step k; the Decision that says so."""
        data = self._data
        free = traj[k - 1].copy()
        rest = self._backed_off(free, delta)
        if rest is not free and not self._physics.contact_free(rest):
            rest = free  # contact-free: the step before the contact, or the start
        data.qpos[:] = rest
        data.qvel[:] = 0.0
        data.act[:] = 0.0
        data.ctrl[self._servos] = rest[self._adr]
        mujoco.mj_forward(self._model, data)
        return Decision("collision", k, np.vstack([traj[: k + 1], rest[None]]), targets, hits.copy())

    def _backed_off(self, free: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """``free`` moved ``backoff`` back along the motion's line, measured on the joint
        that moves most, and on past the motion's start when the motion was shorter
        (a motion that collides on its first step would otherwise not move at all and
        leave the robot pinned); less where the action box ends first."""
        motion, adr = self._spec.motion, self._adr
        moves = delta.tolist()
        largest = max(map(abs, moves))
        if motion.collision != "backoff" or motion.backoff == 0.0 or largest == 0.0:
            return free
        distance = motion.backoff  # on the joint that moves most; the others in proportion
        for q, d, lo, hi in zip(free[adr].tolist(), moves, self._low, self._high):
            if d != 0.0:
                distance = min(distance, (q - lo if d > 0 else hi - q) * largest / abs(d))
        rest = free.copy()
        rest[adr] = free[adr] - max(distance, 0.0) / largest * delta
        return rest


def load(name_or_path, *, seed=None) -> DecisionEnvironment:
    """The decision-level environment of a bundled task name or a task file path; a task
    whose initial state is in collision or in the goal is refused (``TaskFileError``)."""
    spec = taskfile.load(name_or_path)
    check.refuse_bad_start(spec)
    return DecisionEnvironment(spec, seed=seed)
