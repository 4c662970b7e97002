"""rrcc.agent.pcg64: the action stream's uniforms drawn in compiled code are numpy's own."""

from __future__ import annotations

import copy

import dm_env
import numpy as np
import pytest

from rrcc import Agent
from rrcc.agent import pcg64
from rrcc.config import AgentConfig
from rrcc.spaces import GridBox


@pytest.mark.parametrize("seed", [0, 1, 12345, 2**63 + 5])
def test_fill_draws_what_generator_random_draws_and_leaves_its_state(seed):
    rng = np.random.default_rng(seed)
    twin = copy.deepcopy(rng)
    stream = pcg64.address(rng)
    assert stream != 0
    for size in [0, 1, 2, 3, 4, 5, 17, 1920, 1921, 64]:
        drawn, expected = np.empty(size), np.empty(size)
        pcg64.fill(stream, drawn)
        twin.random(out=expected)
        assert drawn.tobytes() == expected.tobytes(), size
        assert rng.bit_generator.state == twin.bit_generator.state, size
        # numpy's own draws in between (32-bit integers keep a half word in the state)
        assert rng.integers(0, 2**31, 3, dtype=np.int32).tolist() == twin.integers(0, 2**31, 3, dtype=np.int32).tolist()
        assert rng.random() == twin.random()


@pytest.mark.parametrize("bits", [np.random.MT19937, np.random.PCG64DXSM, np.random.Philox, np.random.SFC64])
def test_no_address_for_other_bit_generators(bits):
    assert pcg64.address(np.random.Generator(bits(0))) == 0


def _agent(seed: int) -> Agent:
    box = GridBox(names=("a", "b", "c"), low=np.full(3, -1.0), high=np.full(3, 1.0), cells=np.full(3, 10))
    config = AgentConfig(state_features=40, action_features=40, sweeps=5, width_samples=20)
    return Agent.from_spaces(box, box, config, seed)


def test_the_agent_decides_the_same_with_numpy_drawing_its_uniforms():
    fast, slow = _agent(3), _agent(3)
    slow._stream = 0  # numpy's rng.random(out=...) before each call, as where pcg64 cannot
    assert fast._stream != 0
    rng = np.random.default_rng(0)
    timestep = dm_env.restart({"position": rng.uniform(-1, 1, 3)})
    actions = []
    for agent in (fast, slow):
        agent.observe_first(timestep)
        actions.append(agent.select_action(timestep))
    for _ in range(200):
        step = dm_env.transition(float(rng.random() < 0.1), {"position": rng.uniform(-1, 1, 3)})
        for i, agent in enumerate((fast, slow)):
            agent.observe(actions[i], step)
            actions[i] = agent.select_action(step)
        assert np.array_equal(actions[0], actions[1])
    assert fast.rng.bit_generator.state == slow.rng.bit_generator.state
    assert fast.weights.tobytes() == slow.weights.tobytes()


def test_a_copied_agent_draws_from_its_own_stream():
    agent = _agent(5)
    twin = copy.deepcopy(agent)
    assert twin._stream not in (0, agent._stream)
    before = agent.rng.bit_generator.state
    chosen = twin.act(np.zeros(3))
    assert agent.rng.bit_generator.state == before  # the copy did not advance the original
    assert agent.act(np.zeros(3)).cell.tolist() == chosen.cell.tolist()  # the same draws from the same state
    assert agent.rng.bit_generator.state == twin.rng.bit_generator.state


def test_fill_follows_a_state_set_through_numpy():
    rng = np.random.default_rng(7)
    stream = pcg64.address(rng)
    saved = rng.bit_generator.state
    first = rng.random(10)
    rng.bit_generator.state = saved  # as benchmarks/peers.py rewinds the agent's stream
    drawn = np.empty(10)
    pcg64.fill(stream, drawn)
    assert drawn.tobytes() == first.tobytes()
    rng.bit_generator.state = np.random.default_rng(99).bit_generator.state
    pcg64.fill(stream, drawn)
    assert drawn.tobytes() == np.random.default_rng(99).random(10).tobytes()
