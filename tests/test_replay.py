"""Experience replay (rrcc.agent.replay): a replayed update is the online update of the same
transition, the buffer holds what happened, and a replaying agent saves and loads
bit for bit."""

import copy
import itertools

import dm_env
import numpy as np
import pytest
from test_agent import fake_env, obs, run

from rrcc.agent.actor import Agent
from rrcc.agent.replay import Buffer


def _filled(make_box, **settings):
    """An agent with replay that has learnt from a made-up stream of 60 decisions."""
    agent = Agent(fake_env(make_box, replay=3, replay_capacity=1000, **settings), seed=4)
    run(agent, 60, seed=2)
    return agent


@pytest.mark.parametrize("rule", ["q", "sarsa"])
def test_a_replayed_update_equals_the_same_update_applied_online(make_box, rule):
    agent = _filled(make_box, rule=rule)
    twin = Agent(fake_env(make_box, rule=rule), seed=4)  # same features, no replay
    twin.weights[:] = agent.weights
    buf = agent.buffer
    picks = [5, 0, 5, 17, 6]  # 6 ends an episode (discount 0)
    assert buf.discounts[6] == 0.0 and buf.discounts[5] > 0.0
    agent.replay(picks)
    for i in picks:
        s, cell = buf.states[i], buf.cells[i]
        q_t = 0.0
        if buf.discounts[i]:
            q_t = twin.q_value(buf.next_states[i], twin.action_space.centre_of(buf.next_cells[i]))
        before = twin.q_value(s, twin.action_space.centre_of(cell))
        td = twin.learn(twin.features(s), cell, buf.rewards[i], buf.discounts[i], q_t)
        assert td == pytest.approx(buf.rewards[i] + buf.discounts[i] * q_t - before, abs=1e-12)
        # normalised eq. 11: Q(s, a) moves by exactly alpha·td
        after = twin.q_value(s, twin.action_space.centre_of(cell))
        assert after - before == pytest.approx(twin.config.alpha * td, abs=1e-12)
    np.testing.assert_array_equal(agent.weights, twin.weights)


def test_the_buffer_holds_the_stream_and_the_best_cell_met_in_s_next(make_box):
    """With flat greedy selection the best cell met in s' is the argmax over every
    cell, which a brute force over the 6^3 cells finds on the weights before the update."""
    agent = Agent(fake_env(make_box, replay=1, selection="flat", temperature=0.0, width_samples=2), seed=1)
    rng = np.random.default_rng(0)
    timestep = dm_env.restart(obs(rng.uniform(-1, 1, 3)))
    agent.observe_first(timestep)
    cells = [np.array(c) for c in itertools.product(range(6), repeat=3)]
    for i in range(12):
        action = agent.select_action(timestep)
        state = timestep.observation["position"]
        nxt, r = obs(rng.uniform(-1, 1, 3)), float(i % 4 == 3)
        timestep = dm_env.transition(r, nxt)
        # pretend-learnt weights, so that the argmax is unique
        agent.weights[:] = rng.normal(size=agent.weights.shape)
        weights = agent.weights.copy()
        agent.observe(action, timestep)
        q = [Agent.q_value(_with(agent, weights), nxt["position"], agent.action_space.centre_of(c)) for c in cells]
        buf = agent.buffer
        np.testing.assert_array_equal(buf.next_cells[i], cells[int(np.argmax(q))])
        np.testing.assert_array_equal(buf.states[i], state)
        np.testing.assert_array_equal(buf.next_states[i], nxt["position"])
        assert buf.rewards[i] == r and buf.discounts[i] == 0.9
    assert agent.buffer.size == 12 and agent.buffer.added == 12


def _with(agent, weights):
    """A shallow copy of ``agent`` with other weights, for reading Q."""
    view = copy.copy(agent)
    view.weights = weights
    return view


def test_the_ring_keeps_the_last_capacity_transitions():
    buf = Buffer(3, 2, 1)
    for i in range(5):
        buf.add(
            np.array([i, -i]),
            np.array([i]),
            float(i),
            0.9 if i % 2 else 0.0,
            np.array([i + 1, 0]),
            np.array([7]) if i % 2 else None,
        )
    assert (buf.size, buf.added) == (3, 5)
    np.testing.assert_array_equal(buf.rewards, [3.0, 4.0, 2.0])  # rows 0, 1 overwritten by 3, 4
    np.testing.assert_array_equal(buf.states[:, 0], [3, 4, 2])
    np.testing.assert_array_equal(buf.next_cells[:, 0], [7, 0, 0])
    other = Buffer(3, 2, 1)
    other.load_arrays(buf.to_arrays())
    for name in ("states", "next_states", "cells", "next_cells", "rewards", "discounts"):
        np.testing.assert_array_equal(getattr(other, name), getattr(buf, name))
    assert (other.size, other.added) == (3, 5)
    with pytest.raises(ValueError, match="replay_capacity"):
        Buffer(2, 2, 1).load_arrays(buf.to_arrays())


def test_a_replaying_agent_saves_and_loads_bit_exactly(make_box, tmp_path):
    agent = _filled(make_box)
    agent.save(tmp_path / "a.npz")
    loaded = Agent.load(tmp_path / "a.npz")
    assert loaded.buffer.size == agent.buffer.size == 60
    a, b = run(agent, 40, seed=9), run(loaded, 40, seed=9)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(agent.weights, loaded.weights)


def test_replay_changes_learning_and_zero_is_the_agent_without_it(make_box):
    plain = Agent(fake_env(make_box), seed=4)
    zero = Agent(fake_env(make_box, replay=0, replay_capacity=5), seed=4)
    assert zero.buffer is None
    np.testing.assert_array_equal(run(plain, 50), run(zero, 50))
    np.testing.assert_array_equal(plain.weights, zero.weights)
    replaying = _filled(make_box)
    again = Agent(fake_env(make_box), seed=4)
    run(again, 60, seed=2)
    assert not np.array_equal(replaying.weights, again.weights)


def test_episode_rows_are_the_episode_newest_first_across_the_ring():
    buf = Buffer(4, 1, 1)
    for i in range(6):
        buf.add(np.array([i]), np.array([0]), 0.0, 0.9, np.array([i]), np.array([0]))
    np.testing.assert_array_equal(buf.states[buf.episode_rows(3), 0], [5, 4, 3])
    np.testing.assert_array_equal(buf.states[buf.episode_rows(0), 0], [5, 4, 3, 2])  # 0, 1 overwritten


def test_a_goal_episode_is_replayed_backwards_as_its_online_updates_in_reverse(make_box):
    """Three decisions, the third into the goal: backward replay twice is, update for
    update, ``learn`` on (3, 2, 1, 3, 2, 1) with q_t read at the stored best cell of s'."""
    agent = Agent(fake_env(make_box, replay_backward=2), seed=3)
    twin = Agent(fake_env(make_box), seed=3)
    rng = np.random.default_rng(5)
    timestep = dm_env.restart(obs(rng.uniform(-1, 1, 3)))
    agent.observe_first(timestep)
    for i in range(3):
        action = agent.select_action(timestep)
        x = obs(rng.uniform(-1, 1, 3))
        timestep = dm_env.termination(1.0, x) if i == 2 else dm_env.transition(0.0, x)
        if i == 2:
            twin.weights[:] = agent.weights  # as they are before the last decision's updates
        agent.observe(action, timestep)
    buf = agent.buffer
    assert buf.size == 3 and buf.discounts[2] == 0.0 and buf.rewards[2] == 1.0
    twin.learn(twin.features(buf.states[2]), buf.cells[2], 1.0, 0.0, 0.0)  # the online update
    for i in [2, 1, 0, 2, 1, 0]:
        q_t = 0.0
        if buf.discounts[i]:
            q_t = twin.q_value(buf.next_states[i], twin.action_space.centre_of(buf.next_cells[i]))
        twin.learn(twin.features(buf.states[i]), buf.cells[i], buf.rewards[i], buf.discounts[i], q_t)
    np.testing.assert_array_equal(agent.weights, twin.weights)
