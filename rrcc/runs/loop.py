"""The loop between a decision environment and an actor, after acme's EnvironmentLoop.

``EnvironmentLoop`` is handed an environment, an actor (``select_action``,
``observe_first``, ``observe``) and optionally a logger; it runs one episode or
decisions up to a count, keeps the learning curve and the episode list in a
``LoopState`` (which a checkpoint saves), and returns it. An evaluation is the
same loop with a non-learning actor (``Policy``): ``Evaluation`` rolls out a
trained agent's policy from the task's initial state, as docs/results.md judges
runs, on one environment reset between rollouts.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any, Protocol

import dm_env
import numpy as np

from rrcc.env.environment import Decision, DecisionEnvironment
from rrcc.env.taskfile import TaskSpec


class Actor(Protocol):
    """What the loop needs of an agent (acme's actor interface)."""

    def observe_first(self, timestep: dm_env.TimeStep) -> None: ...
    def select_action(self, timestep: dm_env.TimeStep) -> np.ndarray: ...
    def observe(self, action: np.ndarray, next_timestep: dm_env.TimeStep) -> None: ...


class Logger(Protocol):
    """Where the loop reports decisions and curve points (``rrcc.view.recording.Recorder`` is one)."""

    def wants_episode(self, episode: int, *, greedy: bool = False) -> bool: ...
    def log_decision(
        self,
        *,
        seed: int,
        episode: int,
        decision: int,
        step_in_episode: int,
        record: Decision,
        q: float | None,
        td: float | None,
        greedy: bool = False,
    ) -> None: ...
    def log_curve(self, *, seed: int, decision: int, reward_100: float, episode_length: int | None = None) -> None: ...


@dataclasses.dataclass
class LoopState:
    """The loop's own state: what a checkpoint must hold besides agent and environment."""

    done: int = 0
    """Decisions taken in all."""
    episode: int = 0
    episode_length: int = 0
    goals: int = 0
    first_goal: int = -1
    """The decision (1-based) that first reached the goal; -1 before it."""
    window_sum: float = 0.0
    curve: list = dataclasses.field(default_factory=list)
    """Reward summed over each window of ``window`` decisions (the paper's y axis)."""
    episodes: list = dataclasses.field(default_factory=list)
    """(end decision, length, "goal" or "truncated") of each finished episode."""
    seconds: float = 0.0
    agent_seconds: float = 0.0

    def record(self, reward: float, window: int, *, goal: bool) -> None:
        """Count one decision: its reward, and whether it reached the goal."""
        self.done += 1
        self.episode_length += 1
        self.window_sum += reward
        if goal:
            self.goals += 1
            if self.first_goal < 0:
                self.first_goal = self.done
        if self.done % window == 0:
            self.curve.append(self.window_sum)
            self.window_sum = 0.0

    def end_episode(self, outcome: str) -> None:
        self.episodes.append((self.done, self.episode_length, outcome))
        self.episode += 1
        self.episode_length = 0

    def reward_last(self, window: int) -> float:
        """The latest curve point, or the window's rate so far before the first."""
        return self.curve[-1] if self.curve else self.window_sum * window / max(self.done, 1)


class EnvironmentLoop:
    """Runs an actor in an environment, one decision at a time, keeping a ``LoopState``.

    ``state`` and ``timestep`` continue a checkpointed loop; by default the loop
    resets the environment and starts from nothing. An ``evaluation`` loop logs its
    decisions as a greedy evaluation's (episode -1) and no curve points."""

    def __init__(
        self,
        env: DecisionEnvironment,
        actor: Actor,
        *,
        window: int = 100,
        logger: Logger | None = None,
        seed: int = 0,
        state: LoopState | None = None,
        timestep: dm_env.TimeStep | None = None,
        evaluation: bool = False,
    ):
        self.env, self.actor, self.window, self.logger, self.seed = env, actor, window, logger, seed
        self.evaluation = evaluation
        self.state = state if state is not None else LoopState()
        self.decision: Decision | None = None
        """What the last decision did (the environment forgets it when it resets)."""
        if timestep is None:
            timestep = env.reset()
            actor.observe_first(timestep)
        self.timestep = timestep

    def step(self) -> dm_env.TimeStep:
        """One decision: select, act, learn, log; a new episode after a LAST step.
        Returns the decision's TimeStep."""
        state, actor, env, logger, clock = self.state, self.actor, self.env, self.logger, time.perf_counter
        t0 = clock()
        action = actor.select_action(self.timestep)
        t1 = clock()
        timestep = env.step(action)
        t2 = clock()
        actor.observe(action, timestep)
        t3 = clock()
        state.agent_seconds += (t1 - t0) + (t3 - t2)
        decision = self.decision = env.last_decision
        if logger is not None:
            self._log_decision(decision)
        state.record(float(timestep.reward), self.window, goal=decision.reached)
        if logger is not None and not self.evaluation and state.done % self.window == 0:
            logger.log_curve(
                seed=self.seed,
                decision=state.done,
                reward_100=state.curve[-1],
                episode_length=state.episodes[-1][1] if state.episodes else None,
            )
        self.timestep = timestep
        end = env.episode_end  # the task's word on how the episode ended, if it did
        if end is not None:
            state.end_episode(end)
            self.timestep = env.reset()
            actor.observe_first(self.timestep)
        state.seconds += clock() - t0
        return timestep

    def _log_decision(self, decision: Decision) -> None:
        state, logger, evaluation = self.state, self.logger, self.evaluation
        if logger is None or not logger.wants_episode(state.episode, greedy=evaluation):
            return
        actor = self.actor
        logger.log_decision(
            seed=self.seed,
            episode=-1 if evaluation else state.episode,
            decision=state.done,
            step_in_episode=state.episode_length,
            record=decision,
            q=getattr(actor, "last_q", float("nan")),
            td=getattr(actor, "last_td", None),
            greedy=evaluation,
        )

    def run(
        self,
        until: int,
        *,
        should_stop: Callable[[], bool] = lambda: False,
        every: int = 0,
        on_every: Callable[[LoopState], None] | None = None,
    ) -> LoopState:
        """Decisions until ``state.done`` reaches ``until`` or ``should_stop()`` says so
        (checked between decisions); ``on_every(state)`` after every ``every``-th decision."""
        state = self.state
        while state.done < until and not should_stop():
            self.step()
            if every and on_every is not None and state.done % every == 0:
                on_every(state)
        return state

    def run_episode(self) -> dict[str, Any]:
        """Decisions until the current episode ends: its length, return and end."""
        state = self.state
        start, episodes, reward = state.done, state.episode, 0.0
        while state.episode == episodes:
            reward += float(self.step().reward)
        return {"episode_length": state.done - start, "episode_return": reward, "end": state.episodes[-1][2]}


class Policy:
    """A non-learning actor: the agent's policy at ``temperature`` (``agent.act``). It
    observes nothing, so the agent is left as it was, but for its random stream."""

    def __init__(self, agent, temperature: float):
        self.agent, self.temperature = agent, temperature
        self.choice = None
        """The last ``agent.act`` choice: its ``action`` and ``q``."""

    @property
    def last_q(self) -> float:
        return float(self.choice.q)

    def observe_first(self, timestep: dm_env.TimeStep) -> None:
        pass

    def select_action(self, timestep: dm_env.TimeStep) -> np.ndarray:
        self.choice = self.agent.act(timestep.observation["position"], temperature=self.temperature)
        return self.choice.action

    def observe(self, action: np.ndarray, next_timestep: dm_env.TimeStep) -> None:
        pass


class Evaluation:
    """Rollouts of an agent's policy without learning, each from the initial state of the
    environment of ``seed``: one environment, reset between rollouts, its task's random
    stream (a jittered start's draw) put back each time, so that every rollout starts as
    that environment's first episode does."""

    def __init__(self, agent, spec: TaskSpec, *, seed: int = 0):
        self.agent, self.seed = agent, seed
        self.env = DecisionEnvironment(spec, seed=seed)
        self._random = self.env.task.random.get_state()

    def rollout(self, *, temperature: float, cap: int, logger: Logger | None = None) -> dict:
        """One episode of the policy at ``temperature``: ``{"reached", "length", "path"}``, the
        path listing each decision's targets, outcome, tip position and Q. A greedy (T = 0)
        rollout that revisits a state stops there: it would loop; every rollout stops at the
        episode's end (the goal, or the time limit ``max_decisions``) or after ``cap`` decisions."""
        env = self.env
        env.task.random.set_state(self._random)
        actor = Policy(self.agent, temperature)
        loop = EnvironmentLoop(env, actor, logger=logger, seed=self.seed, evaluation=True)
        state, path, seen = loop.state, [], {env.physics.data.qpos.tobytes()}
        while state.done < cap:
            timestep = loop.step()
            choice = actor.choice
            path.append(
                {
                    "targets": choice.action.tolist(),
                    "outcome": loop.decision.outcome,
                    "tip": timestep.observation["tip"].tolist(),
                    "q": float(choice.q),
                }
            )
            if state.goals:
                return {"reached": True, "length": state.done, "path": path}
            if timestep.last():  # truncated: the episode's time limit came before the cap
                break
            key = env.physics.data.qpos.tobytes()
            if temperature == 0.0 and key in seen:
                break
            seen.add(key)
        return {"reached": False, "length": None, "path": path}


def evaluate(
    agent, spec: TaskSpec, *, temperature: float, cap: int, seed: int = 0, logger: Logger | None = None
) -> dict:
    """One rollout of the agent's policy (``Evaluation.rollout``) in a new environment of ``seed``."""
    return Evaluation(agent, spec, seed=seed).rollout(temperature=temperature, cap=cap, logger=logger)


class DecisionCollector:
    """A Logger that keeps the ``Decision`` records of the episodes it is shown (to draw them)."""

    def __init__(self):
        self.decisions: list[Decision] = []

    def wants_episode(self, episode: int, *, greedy: bool = False) -> bool:
        return True

    def log_decision(self, *, record: Decision, **_) -> None:
        self.decisions.append(record)

    def log_curve(self, **_) -> None:
        pass
