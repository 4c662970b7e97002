"""rrcc's decision environment as a gymnasium ``Env``, for deep-RL libraries.

One ``step`` is one decision (a macro-motion, ``rrcc.env.environment``), as for rrcc's
own agent. Observation: the state joints' positions scaled onto [-1, 1] by the
state box (float32). Action: a point of [-1, 1]^N mapped affinely onto the action
box, the joint targets (continuous: not snapped to the action grid, which rrcc's
environment does not need). Reward as rrcc gives it (1 on reaching the goal, else
0); ``terminated`` at the goal, ``truncated`` at the task's ``max_decisions``;
``info`` holds the decision's ``outcome`` and the episode's ``decisions``.

gymnasium is an optional extra (``pip install 'rrcc[gym]'``). ``rrcc.env.gym.make(task)``
builds the environment; ``register_envs`` registers every bundled task with gymnasium as
``rrcc/<task>-v0`` and any task file as ``rrcc/Task-v0`` (``task="path.toml"``), so a
deep-RL script that takes an environment id trains on them unchanged. It runs when this
module is imported, and from the ``gymnasium.envs`` entry point of rrcc's pyproject.toml
where gymnasium loads those (0.26-0.29; gymnasium 1.x has no plugin loader). With
gymnasium 1.x an id names this module, which gymnasium then imports:
``gymnasium.make("rrcc.env.gym:rrcc/arm8-v0")``.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as err:  # rrcc itself imports without it
    raise ImportError(
        "rrcc.env.gym needs gymnasium, rrcc's optional extra [gym]: "
        "pip install 'rrcc[gym]' (or pip install 'gymnasium>=1.0')"
    ) from err

from rrcc import resources
from rrcc.env.environment import DecisionEnvironment, load
from rrcc.env.taskfile import TaskSpec
from rrcc.spaces import GridBox

__all__ = ["TASK_ID", "DecisionEnv", "env_id", "make", "make_registered", "register_envs"]

NAMESPACE = "rrcc"
"""The gymnasium namespace of rrcc's tasks (``rrcc/arm8-v0``)."""
TASK_ID = f"{NAMESPACE}/Task-v0"
"""The gymnasium id of a task file's environment: ``gymnasium.make(TASK_ID, task="path.toml")``."""


class DecisionEnv(gymnasium.Env):
    """A ``DecisionEnvironment`` behind gymnasium's ``reset``/``step``."""

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, env: DecisionEnvironment):
        self._env = env
        spec = env.task_spec
        self._state, self._action = spec.state, spec.action
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(spec.state.ndim,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(spec.action.ndim,), dtype=np.float32)
        self._needs_reset = True

    @property
    def decision_env(self) -> DecisionEnvironment:
        """The rrcc environment underneath (``last_decision``, ``physics``, ``task_spec``)."""
        return self._env

    def observation_of(self, position: np.ndarray) -> np.ndarray:
        """The observation (float32, in [-1, 1]) of the state joints at ``position`` (rad or m);
        a position outside the state box is clipped onto its edge, as rrcc's coding does."""
        return _to_unit(self._state, position).astype(np.float32)

    def targets_of(self, action: np.ndarray) -> np.ndarray:
        """The joint targets (float64, rad or m) of an action in [-1, 1]^N; components
        outside [-1, 1] are clipped (a Gaussian policy's samples can fall outside)."""
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"{self._env.task_spec.name}: expected an action of shape "
                f"{self.action_space.shape} for {', '.join(self._action.names)}, "
                f"found shape {action.shape}"
            )
        return _from_unit(self._action, action)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new episode from the task's initial state: ``(observation, {"decisions": 0})``.
        ``seed`` reseeds the task's random (which draws the initial state's ``jitter``)."""
        super().reset(seed=seed)
        if seed is not None:
            # Any non-negative int, as gymnasium allows; RandomState.seed takes 32-bit words.
            self._env.task.random.seed(np.random.SeedSequence(seed).generate_state(4))
        timestep = self._env.reset()
        self._needs_reset = False
        return self.observation_of(timestep.observation["position"]), {"decisions": 0}

    def step(self, action):
        """One decision: ``(observation, reward, terminated, truncated, info)``."""
        if self._needs_reset:
            raise RuntimeError(
                f"{self._env.task_spec.name}: step() after the episode ended "
                "(or before the first reset): call reset() first"
            )
        timestep = self._env.step(self.targets_of(action))
        terminated = self._env.episode_end == "goal"
        truncated = timestep.last() and not terminated
        self._needs_reset = timestep.last()
        info = {"outcome": self._env.last_decision.outcome, "decisions": self._env.decisions}
        return (
            self.observation_of(timestep.observation["position"]),
            float(timestep.reward),
            bool(terminated),
            bool(truncated),
            info,
        )


def make(task: str | Path | TaskSpec, *, seed: int | None = None) -> DecisionEnv:
    """The gymnasium environment of a bundled task name, a task file path or a loaded
    ``TaskSpec``; ``seed`` seeds the task's random until ``reset(seed=...)`` reseeds it."""
    if isinstance(task, TaskSpec):
        return DecisionEnv(DecisionEnvironment(task, seed=seed))
    return DecisionEnv(load(task, seed=seed))


def env_id(task: str) -> str:
    """The gymnasium id of a bundled task: ``rrcc/<task>-v0``."""
    return f"{NAMESPACE}/{task}-v0"


def register_envs() -> None:
    """Register every bundled task with gymnasium as ``env_id(task)`` and ``TASK_ID`` for a task
    file given as ``task=``; the entry point of rrcc's ``gymnasium.envs`` plugin (calling it again
    changes nothing). ``seed=`` passes on to ``make``."""
    for task in resources.bundled_tasks():
        if env_id(task) not in gymnasium.registry:
            gymnasium.register(id=env_id(task), entry_point=f"{__name__}:make_registered", kwargs={"task": task})
    if TASK_ID not in gymnasium.registry:
        gymnasium.register(id=TASK_ID, entry_point=f"{__name__}:make_registered")


def make_registered(task: str | Path | None = None, seed: int | None = None) -> DecisionEnv:
    """The environment that ``gymnasium.make`` builds for rrcc's ids (``register_envs``): ``make(task, seed=seed)``."""
    if task is None:
        raise ValueError(
            f"gymnasium.make({TASK_ID!r}): expected task= a task file path or a bundled task name "
            f"(one of {', '.join(resources.bundled_tasks())}), found none"
        )
    return make(task, seed=seed)


def _to_unit(box: GridBox, x: np.ndarray) -> np.ndarray:
    """``x`` in the box's units mapped affinely onto [-1, 1] (low to -1, high to 1), clipped."""
    u = 2.0 * (np.asarray(x, dtype=np.float64) - box.low) / (box.high - box.low) - 1.0
    return np.clip(u, -1.0, 1.0)


def _from_unit(box: GridBox, u: np.ndarray) -> np.ndarray:
    """``u`` in [-1, 1] (clipped) mapped affinely onto the box: -1 to low, 1 to high."""
    t = 0.5 * (np.clip(u, -1.0, 1.0) + 1.0)
    # low + t * (high - low) can round past high; this form gives low and high exactly.
    return np.clip((1.0 - t) * box.low + t * box.high, box.low, box.high)


register_envs()  # importing the module registers the ids, as ``gymnasium.make("rrcc.env.gym:<id>")`` expects
