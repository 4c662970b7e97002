"""The agent through its dm_env interface: what it learns from one transition,
caching of the choice made in s', determinism, save/load."""

import copy
import types

import dm_env
import numpy as np
import pytest

from rrcc.agent import actor
from rrcc.agent.actor import Agent
from rrcc.config import AgentConfig

SMALL = dict(state_features=30, action_features=30, sensitivity=0.5, sweeps=5, width_samples=20)


def fake_env(make_box, state_cells=(10, 10, 10), action_cells=(6, 6, 6), **settings):
    spec = types.SimpleNamespace(
        state=make_box(state_cells), action=make_box(action_cells), agent=AgentConfig(**{**SMALL, **settings})
    )
    return types.SimpleNamespace(task_spec=spec)


def obs(x):
    return {"position": np.asarray(x, dtype=np.float64)}


def run(agent, steps, seed=0):
    """A made-up episode stream: returns the actions chosen."""
    rng = np.random.default_rng(seed)
    ndim = agent.state_space.ndim
    timestep = dm_env.restart(obs(rng.uniform(-1, 1, ndim)))
    agent.observe_first(timestep)
    actions = []
    for i in range(steps):
        action = agent.select_action(timestep)
        actions.append(action)
        x, r = obs(rng.uniform(-1, 1, ndim)), float(rng.random() < 0.2)
        timestep = (
            dm_env.termination(r, x)
            if i % 7 == 6
            else dm_env.truncation(r, x)
            if i % 11 == 10
            else dm_env.transition(r, x)
        )
        agent.observe(action, timestep)
        if timestep.last():
            timestep = dm_env.restart(obs(rng.uniform(-1, 1, ndim)))
            agent.observe_first(timestep)
    return np.array(actions)


def test_env_constructor_takes_task_defaults_and_overrides(make_box):
    env = fake_env(make_box, alpha=0.1)
    agent = Agent(env, seed=3, sweeps=7)
    assert agent.config.alpha == 0.1 and agent.config.sweeps == 7
    twin = Agent.from_spaces(env.task_spec.state, env.task_spec.action, agent.config, seed=3)
    np.testing.assert_array_equal(agent.state_coding.lo, twin.state_coding.lo)
    np.testing.assert_array_equal(agent.action_coding.hi, twin.action_coding.hi)
    with pytest.raises(ValueError, match="unknown agent setting 'sweep'"):
        Agent(env, sweep=3)


def test_an_agent_is_made_from_an_env_or_from_its_parts(make_box):
    env = fake_env(make_box)
    spec = env.task_spec
    made = Agent(parts=actor.drawn(spec.state, spec.action, spec.agent, 7))
    np.testing.assert_array_equal(run(made, 30), run(Agent(env, seed=7), 30))
    with pytest.raises(TypeError, match="found neither"):
        Agent()
    with pytest.raises(TypeError, match="found both"):
        Agent(env, parts=actor.drawn(spec.state, spec.action, spec.agent, 7))


def test_same_seed_same_actions_and_weights(make_box):
    env = fake_env(make_box)
    a, b, c = Agent(env, seed=5), Agent(env, seed=5), Agent(env, seed=6)
    actions_a, actions_b, actions_c = run(a, 60), run(b, 60), run(c, 60)
    np.testing.assert_array_equal(actions_a, actions_b)
    np.testing.assert_array_equal(a.weights, b.weights)
    assert a.decisions == 60 and not np.array_equal(actions_a, actions_c)


@pytest.mark.parametrize("rule, coding", [("q", "random"), ("sarsa", "random"), ("q", "grid")])
def test_one_transition(make_box, rule, coding):
    agent = Agent(fake_env(make_box, rule=rule, coding=coding, grid_state_cells=(3,), grid_action_cells=(2,)))
    run(agent, 25)
    s, s_next = np.array([0.1, -0.5, 0.7]), np.array([-0.2, 0.3, 0.0])
    agent.observe_first(dm_env.restart(obs(s)))
    action = agent.select_action(dm_env.restart(obs(s)))
    q_before = agent.q_value(s, action)
    twin = copy.deepcopy(agent)
    expected = twin.act(s_next, temperature=agent.config.temperature_at(agent.decisions + 1))
    agent.observe(action, dm_env.transition(0.5, obs(s_next)))
    q_t = expected.best_q if rule == "q" else expected.q
    assert agent.last_q == q_before
    assert agent.last_td == pytest.approx(0.5 + agent.config.gamma * q_t - q_before, abs=1e-12)
    assert agent.q_value(s, action) == pytest.approx(q_before + agent.config.alpha * agent.last_td, abs=1e-12)
    # The choice made in s' is what select_action returns there, without drawing again.
    np.testing.assert_array_equal(agent.select_action(dm_env.transition(0.5, obs(s_next))), expected.action)
    assert agent.rng.bit_generator.state == twin.rng.bit_generator.state


def test_goal_ends_without_bootstrap_and_truncation_bootstraps(make_box):
    agent = Agent(fake_env(make_box))
    run(agent, 30)
    s, s_next = np.array([0.4, 0.4, -0.4]), np.array([0.0, 0.9, 0.2])
    for last, discount in ((dm_env.termination, 0.0), (dm_env.truncation, 1.0)):
        agent.observe_first(dm_env.restart(obs(s)))
        action = agent.select_action(dm_env.restart(obs(s)))
        q_before = agent.q_value(s, action)
        twin = copy.deepcopy(agent)
        best = twin.act(s_next, temperature=agent.config.temperature_at(agent.decisions + 1)).best_q
        agent.observe(action, last(1.0, obs(s_next)))
        bootstrap = agent.config.gamma * discount * best
        assert agent.last_td == pytest.approx(1.0 + bootstrap - q_before, abs=1e-12)
        # Nothing is kept after LAST: selecting in s' again draws afresh.
        drawn = agent.rng.bit_generator.state
        agent.select_action(dm_env.restart(obs(s_next)))
        assert agent.rng.bit_generator.state != drawn


def test_greedy_act_finds_the_argmax_with_flat_selection(make_box):
    agent = Agent(fake_env(make_box, action_cells=(4, 5, 3), selection="flat"), seed=2)
    run(agent, 40)
    s = np.array([0.3, -0.3, 0.8])
    box = agent.action_space
    cells = np.array(np.meshgrid(*map(np.arange, box.cells), indexing="ij")).reshape(3, -1).T
    values = [agent.q_value(s, box.centre_of(c)) for c in cells]
    choice = agent.act(s, temperature=0.0)
    assert choice.q == pytest.approx(max(values), abs=1e-12) == choice.best_q
    np.testing.assert_array_equal(choice.action, box.centre_of(cells[int(np.argmax(values))]))


def test_save_load_round_trips_bit_exactly(make_box, tmp_path):
    env = fake_env(make_box, chain_start="previous", temperature=0.3, temperature_end=0.1, anneal_decisions=50)
    agent = Agent(env, seed=4)
    run(agent, 33)
    x = np.array([0.2, 0.1, -0.9])
    action = agent.select_action(dm_env.restart(obs(x)))
    agent.observe(action, dm_env.transition(1.0, obs(-x)))  # a choice is now cached for -x
    path = tmp_path / "agent.ckpt"
    agent.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["agent.ckpt"]
    loaded = Agent.load(path, env)
    assert loaded.config == agent.config and loaded.decisions == agent.decisions
    np.testing.assert_array_equal(loaded.weights, agent.weights)
    np.testing.assert_array_equal(loaded.state_coding.masks, agent.state_coding.masks)
    assert loaded.rng.bit_generator.state == agent.rng.bit_generator.state

    def resume(twin):
        """Continue mid-episode: the cached choice, its outcome, then more episodes."""
        first = twin.select_action(dm_env.transition(1.0, obs(-x)))
        twin.observe(first, dm_env.transition(0.0, obs(x)))
        return np.vstack([first, run(twin, 20, seed=9)])

    np.testing.assert_array_equal(resume(agent), resume(loaded))
    np.testing.assert_array_equal(agent.weights, loaded.weights)


def test_load_refuses_a_different_environment(make_box, tmp_path):
    path = tmp_path / "a.npz"
    Agent(fake_env(make_box)).save(path)
    other = fake_env(make_box, action_cells=(6, 9, 6))
    with pytest.raises(
        ValueError,
        match=r"a\.npz.*action\.cells: expected \[6, 9, 6\] \(environment\), "
        r"found \[6, 6, 6\] \(file\)",
    ):
        Agent.load(path, other)
    with pytest.raises(ValueError, match=r"state\.names"):
        Agent.load(path, fake_env(make_box, state_cells=(10, 10)))


def test_flat_selection_refused_for_a_large_action_grid(make_box):
    with pytest.raises(ValueError, match="flat_limit"):
        Agent(fake_env(make_box, action_cells=(10,) * 7, selection="flat"))


def test_codings_act_alike_until_the_first_reward():
    """Before any reward Q is 0 everywhere, so selection is uniform whatever the coding,
    and coarse coding and grid, drawing the same random numbers, take the same decisions."""
    import rrcc

    paths = {}
    for kind in ("random", "grid"):
        env = rrcc.load("arm3", seed=0)
        agent = Agent(env, seed=0, coding=kind, sweeps=5, width_samples=20)
        timestep = env.reset()
        agent.observe_first(timestep)
        path = []
        for _ in range(60):
            action = agent.select_action(timestep)
            timestep = env.step(action)
            agent.observe(action, timestep)
            assert timestep.reward == 0.0 and agent.last_td == 0.0
            path.append(env.last_decision.final_qpos.copy())
        paths[kind] = np.array(path)
    np.testing.assert_array_equal(paths["random"], paths["grid"])
    assert np.unique(paths["random"].round(6), axis=0).shape[0] > 30  # it did wander


@pytest.mark.parametrize("ndim", [3, 8])
def test_default_features_and_sweeps_up_to_eight_components_are_the_papers(make_box, ndim):
    """Up to 8 components the rule gives T = 200, K = 40 and no traces: the same choices and weights as those set
    explicitly."""
    box = make_box([6] * ndim)
    unset = Agent.from_spaces(box, box, AgentConfig(width_samples=20), seed=4)
    assert unset.trace is None
    given = Agent.from_spaces(
        box, box, AgentConfig(width_samples=20, state_features=200, action_features=200, sweeps=40), seed=4
    )
    np.testing.assert_array_equal(run(unset, 40), run(given, 40))
    np.testing.assert_array_equal(unset.weights, given.weights)


def test_sixteen_components_draw_566_features_and_search_60_sweeps(make_box):
    """Above 8 components the agent draws 200 (n / 8)^1.5 features a side and runs 40 + 2.5 (n - 8) sweeps:
    the coding's size, the kernel's K and the uniforms one selection consumes (M n + K n)."""
    box = make_box([4] * 16)
    agent = Agent.from_spaces(box, box, AgentConfig(width_samples=20), seed=0)
    assert agent.state_coding.n_features == agent.action_coding.n_features == 566
    assert agent._kernel.selection.sweeps == 60
    assert agent._uniforms.size == 20 * 16 + 60 * 16
    assert agent.trace is not None and agent.trace.decay == pytest.approx(0.9 * 0.9)  # gamma·λ, Watkins's Q(0.9)
    assert Agent.from_spaces(box, box, AgentConfig(width_samples=20, rule="sarsa"), seed=0).trace is None
    set_ = Agent.from_spaces(box, box, AgentConfig(width_samples=20, state_features=100, sweeps=9), seed=0)
    assert (set_.state_coding.n_features, set_.action_coding.n_features, set_._kernel.selection.sweeps) == (100, 566, 9)
