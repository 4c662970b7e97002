"""The agent's one-call decision kernel against a dense computation of eqs. 6-8:
given the same uniforms, the same random actions, width, Gibbs conditionals and
draws, so the same chosen and best cells, on small spaces."""

import copy
import itertools
import types

import numpy as np
import pytest

from rrcc.agent import qfunction
from rrcc.agent.actor import Agent
from rrcc.config import AgentConfig


def small_agent(make_box, action_cells, **settings):
    """An agent on small grids whose weights are eq. 6's dense W (returned too), made compact."""
    config = AgentConfig(
        **{**dict(state_features=15, action_features=12, sensitivity=0.5, sweeps=3, width_samples=6), **settings}
    )
    spec = types.SimpleNamespace(state=make_box([5, 4]), action=make_box(action_cells), agent=config)
    agent = Agent(types.SimpleNamespace(task_spec=spec), seed=1)
    w = np.random.default_rng(2).normal(size=(30, 24))
    agent.weights[:] = qfunction.from_dense(w, True)
    return agent, w


def dense_q(agent, w, state_cell, dense_features):
    """Q(s, a) of every action cell by eq. 6, F(s)ᵀ W G(a) / (T_s T_a), shaped as the action grid."""
    f = dense_features(agent.state_coding, state_cell)
    cells = agent.action_space.cells
    q = (
        np.array(
            [f @ w @ dense_features(agent.action_coding, np.array(a)) for a in itertools.product(*map(range, cells))]
        )
        / agent.norm
    )
    return q.reshape(tuple(cells))


def dense_choice(q, u, n_random, sweeps, temperature):
    """Eqs. 7-8 by brute force: (chosen cell, best cell met)."""
    cells = np.array(q.shape)
    ndim = cells.size
    randoms = [
        tuple(np.minimum((u[m * ndim : (m + 1) * ndim] * cells).astype(int), cells - 1)) for m in range(n_random)
    ]
    values = np.array([q[c] for c in randoms])
    best = randoms[int(np.argmax(values))]  # first of equal maxima, as the kernel
    cell, width = list(best), values.std()
    met = [best]
    for sweep in range(sweeps):
        for n in range(ndim):
            line = q[tuple(slice(None) if m == n else cell[m] for m in range(ndim))]
            p = np.exp((line - line.max()) / (temperature * width))
            cdf = np.cumsum(p)
            cell[n] = min(int((cdf <= u[n_random * ndim + sweep * ndim + n] * cdf[-1]).sum()), cells[n] - 1)
            met.append(tuple(cell[:n]) + (int(np.argmax(line)),) + tuple(cell[n + 1 :]))
    best_met = max(met, key=lambda c: q[c])
    return tuple(cell), best_met


@pytest.mark.parametrize("action_cells", [(4, 3, 5), (6, 6)])
def test_kernel_chooses_as_the_dense_computation(make_box, dense_features, action_cells):
    agent, w = small_agent(make_box, action_cells)
    cfg = agent.config
    rng = np.random.default_rng(3)
    for _ in range(40):
        x = rng.uniform(-1, 1, 2)
        u = copy.deepcopy(agent.rng).random(agent._uniforms.size)  # what act() will draw
        choice = agent.act(x)
        q = dense_q(agent, w, agent.state_space.cell_of(x), dense_features)
        chosen, best = dense_choice(q, u, cfg.width_samples, cfg.sweeps, cfg.temperature)
        assert tuple(choice.cell) == chosen
        assert choice.q == pytest.approx(q[chosen], abs=1e-12)
        assert choice.best_q == pytest.approx(q[best], abs=1e-12)


def test_kernel_update_matches_learn(make_box):
    """observe's fused select+update leaves the same weights and TD error as select,
    then learn, done separately."""
    import dm_env

    (a, _), (b, _) = small_agent(make_box, (4, 3, 5)), small_agent(make_box, (4, 3, 5))
    rng = np.random.default_rng(4)
    x = rng.uniform(-1, 1, 2)
    for agent in (a, b):
        agent.observe_first(dm_env.restart({"position": x}))
    action_a, action_b = (
        a.select_action(dm_env.restart({"position": x})),
        b.select_action(dm_env.restart({"position": x})),
    )
    np.testing.assert_array_equal(action_a, action_b)
    for _ in range(20):
        x_next, r = rng.uniform(-1, 1, 2), float(rng.random() < 0.3)
        f, cell = b._pending[0], b._pending[1].cell
        a.observe(action_a, dm_env.transition(r, {"position": x_next}))
        chosen = b.select(b.features(x_next), temperature=b.config.temperature_at(b.decisions + 1))
        b.learn(f, cell, r, b.config.gamma, chosen.best_q)
        b._pending = (b.features(x_next), chosen)
        np.testing.assert_array_equal(a.weights, b.weights)
        assert a.last_td == b.last_td and a.last_q == b.last_q
        action_a = a.select_action(dm_env.transition(r, {"position": x_next}))
        np.testing.assert_array_equal(action_a, chosen.action)


def test_ratio_draw_equals_the_exp_draw():
    """Weights as products of ratios (one exp per feature) give the draw of one exp per cell."""
    from rrcc.agent import selection

    rng = np.random.default_rng(5)
    for _ in range(2000):
        size, scale = int(rng.integers(1, 12)), float(rng.uniform(0.0, 3.0))
        out = np.cumsum(rng.normal(size=size))
        ratio = np.exp(scale * np.diff(out, prepend=0.0))
        u = float(rng.random())
        assert selection.draw_ratio(ratio, size, u, np.empty(size)) == selection.draw(
            out, size, scale, u, out.max(), np.empty(size)
        )
