"""Eligibility traces (rrcc.agent.traces): the agent's Q(λ) and SARSA(λ) against the
textbook accumulating-trace update computed densely, the trace's coefficients against
(γλ)^k, and an agent with a trace saving and loading bit for bit."""

import argparse
import itertools
import math

import dm_env
import numpy as np
import pytest
from test_agent import fake_env, obs, run

from rrcc import schema
from rrcc.agent import qfunction, traces
from rrcc.agent.actor import Agent
from rrcc.config import AgentConfig


def _dense_q(agent, w, dense_features, x, cell):
    f = dense_features(agent.state_coding, agent.state_space.cell_of(x))
    return f @ w @ dense_features(agent.action_coding, cell) / agent.norm


@pytest.mark.parametrize(("rule", "cut"), [("q", True), ("q", False), ("sarsa", True)])
def test_traced_updates_equal_the_dense_accumulating_trace(make_box, dense_features, rule, cut):
    """Flat selection enumerates every cell, so the best cell met in s' is the argmax
    of the dense Q, and Watkins's cut (chosen cell != argmax) is computed here, not read."""
    lam = 0.8
    env = fake_env(make_box, action_cells=(4, 4, 4), selection="flat", rule=rule, trace_decay=lam, trace_cut=cut)
    agent = Agent(env, seed=3)
    cfg, space = agent.config, agent.action_space
    cells = [np.array(c) for c in itertools.product(*map(range, space.cells))]
    rng = np.random.default_rng(5)
    # random weights, so that the argmax in s' is unique
    w = rng.normal(size=(2 * agent.state_coding.n_features, 2 * agent.action_coding.n_features))
    agent.weights[:] = qfunction.from_dense(w, True)
    e = np.zeros_like(w)
    x = rng.uniform(-1, 1, 3)
    timestep = dm_env.restart(obs(x))
    agent.observe_first(timestep)
    action = agent.select_action(timestep)
    held, cuts = [], 0
    for i in range(60):
        cell = space.cell_of(action)
        x2, r = rng.uniform(-1, 1, 3), float(rng.random() < 0.3)
        if i % 5 == 4:
            timestep = dm_env.termination(r, obs(x2))
        elif rule == "q" and i % 9 == 8:  # SARSA's q_t at a truncation is a choice made and dropped
            timestep = dm_env.truncation(r, obs(x2))
        else:
            timestep = dm_env.transition(r, obs(x2))
        q_tm1 = _dense_q(agent, w, dense_features, x, cell)
        q_next = [_dense_q(agent, w, dense_features, x2, c) for c in cells]
        agent.observe(action, timestep)
        discount = cfg.gamma * timestep.discount
        last = timestep.last()
        if not last:
            action = agent.select_action(timestep)  # the choice observe made in s'
            chosen = space.cell_of(action)
        if rule == "sarsa":
            q_t = q_next[np.ravel_multi_index(chosen, space.cells)] if not last else 0.0
        else:
            q_t = max(q_next) if discount else 0.0
        delta = r + discount * q_t - q_tm1
        assert agent.last_td == pytest.approx(delta, abs=1e-9)
        e += np.outer(
            dense_features(agent.state_coding, agent.state_space.cell_of(x)), dense_features(agent.action_coding, cell)
        )
        w += cfg.alpha * delta * e
        greedy = rule == "sarsa" or not cut or (not last and np.array_equal(chosen, cells[int(np.argmax(q_next))]))
        if last or not greedy:
            cuts += not last
            held.append(agent.trace.size)
            e[:] = 0.0
        else:
            e *= cfg.gamma * lam
        for _ in range(5):
            xs, a = rng.uniform(-1, 1, 3), cells[rng.integers(len(cells))]
            expected = _dense_q(agent, w, dense_features, xs, a)
            assert agent.q_value(xs, space.centre_of(a)) == pytest.approx(expected, abs=1e-9)
        if last:
            x = rng.uniform(-1, 1, 3)
            timestep = dm_env.restart(obs(x))
            agent.observe_first(timestep)
            action = agent.select_action(timestep)
        else:
            x = x2
    assert (cuts > 0) == (rule == "q" and cut)  # the cut was exercised where it applies
    assert max(held) == 0  # cleared whenever the dense trace was


def test_coefficients_are_powers_of_gamma_lambda_down_to_the_cutoff():
    decay = 0.9 * 0.7
    trace = traces.Trace(decay, 5, 2)
    n = traces.length(decay)
    assert decay ** (n - 1) >= traces.CUTOFF > decay**n  # the closed form of the length
    for k in range(1, 40):
        trace.push(np.arange(k % 5 + 1), np.array([k, -k]))
        held = min(k, n - 1)
        assert trace.size == held
        # oldest first: decision k - j (j = held-1 .. 0) carries (γλ)^(j+1)
        np.testing.assert_allclose(trace.coefficients[:held], decay ** np.arange(held, 0, -1), rtol=1e-12)
        np.testing.assert_array_equal(trace.cells[held - 1], [k, -k])
        np.testing.assert_array_equal(trace.cells[:held, 0], np.arange(k - held + 1, k + 1))
        assert trace.counts[held - 1] == k % 5 + 1
    assert traces.length(0.0) == 1
    assert traces.length(0.5) == math.floor(math.log(1e-3) / math.log(0.5)) + 1


def test_no_trace_at_lambda_zero_and_a_bad_lambda_is_named(make_box):
    assert Agent(fake_env(make_box), seed=0).trace is None
    with pytest.raises(ValueError, match=r"trace_decay.*1\.5"):
        Agent(fake_env(make_box, trace_decay=1.5), seed=0)
    with pytest.raises(ValueError, match=r"trace_decay.*gamma"):
        Agent(fake_env(make_box, trace_decay=1.0, gamma=1.0), seed=0)


@pytest.mark.parametrize("rule", ["q", "sarsa"])
def test_an_agent_with_a_trace_saves_and_loads_bit_exactly(make_box, tmp_path, rule):
    env = fake_env(make_box, rule=rule, trace_decay=0.9, trace_cut=False)
    agent = Agent(env, seed=2)
    run(agent, 30)
    x = np.array([0.3, -0.2, 0.5])
    timestep = dm_env.restart(obs(x))
    agent.observe_first(timestep)
    for step in range(3):  # mid-episode, three decisions in the trace
        action = agent.select_action(timestep)
        timestep = dm_env.transition(0.5 * step, obs(x * (-1) ** step))
        agent.observe(action, timestep)
    assert agent.trace.size == 3
    agent.save(tmp_path / "a.npz")
    loaded = Agent.load(tmp_path / "a.npz", env)
    np.testing.assert_array_equal(loaded.trace.coefficients[:3], agent.trace.coefficients[:3])

    def resume(twin):
        first = twin.select_action(timestep)
        twin.observe(first, dm_env.transition(1.0, obs(-x)))
        return np.vstack([first, run(twin, 20, seed=9)])

    np.testing.assert_array_equal(resume(agent), resume(loaded))
    np.testing.assert_array_equal(agent.weights, loaded.weights)


def test_the_cut_has_a_flag_and_its_negation():
    parser = argparse.ArgumentParser()
    schema.add_flags(parser, AgentConfig, prefix="agent_")

    def given(argv):
        return schema.given_flags(parser.parse_args(argv), AgentConfig, prefix="agent_", what="agent setting")

    assert given(["--no-trace-cut", "--trace-decay", "0.8"]) == {"trace_cut": False, "trace_decay": 0.8}
    assert given(["--trace-cut"]) == {"trace_cut": True}
    assert given([]) == {}
