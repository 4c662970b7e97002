"""The compact Q against eq. 6 computed densely, the update against eq. 11, and
the TD rules."""

import itertools

import numpy as np
import pytest

from rrcc.agent import coding, qfunction
from rrcc.agent.td import q_learning_td, sarsa_td


def small_codings(make_box, kind, seed=0):
    rng = np.random.default_rng(seed)
    state, action = make_box([6, 5, 4]), make_box([4, 3])
    if kind == "random":
        return (coding.random_coding(state, 12, 0.5, rng), coding.random_coding(action, 9, 0.5, rng), state, action)
    return (coding.grid_coding(state, np.array([2, 3, 2])), coding.grid_coding(action, np.array([2, 2])), state, action)


def pairs(state, action, count, seed):
    rng = np.random.default_rng(seed)
    return [(rng.integers(0, state.cells), rng.integers(0, action.cells)) for _ in range(count)]


def dense_q(w, big_f, big_g, norm):
    """Eq. 6: Q = (1 / (T_s T_a)) Σ_j Σ_k F_j G_k w_jk (norm = 1 for the grid)."""
    return big_f @ w @ big_g / norm


@pytest.mark.parametrize("kind", ["random", "grid"])
def test_q_and_updates_equal_dense_eq6_and_eq11(make_box, dense_features, kind):
    sc, ac, state, action = small_codings(make_box, kind)
    complement, norm = sc.complement, float(sc.norm * ac.norm)
    rows, cols = (2 * sc.n_features, 2 * ac.n_features) if complement else (sc.n_features, ac.n_features)
    w = np.random.default_rng(1).normal(size=(rows, cols))
    m = qfunction.from_dense(w, complement)

    def assert_same_q(cells):
        for s, a in cells:
            expected = dense_q(w, dense_features(sc, s), dense_features(ac, a), norm)
            assert qfunction.value(m, sc.active(s), ac.active(a), norm) == pytest.approx(expected, abs=1e-12)

    every = list(
        itertools.product(itertools.product(*map(range, state.cells)), itertools.product(*map(range, action.cells)))
    )
    assert_same_q(every)
    for step, (s, a) in enumerate(pairs(state, action, 25, seed=3)):
        eta = 0.3 * np.sin(step + 1.0)
        w += eta * np.outer(dense_features(sc, s), dense_features(ac, a))  # eq. 11, dense
        qfunction.update(m, sc.active(s), ac.active(a), eta, complement)  # compact
        assert_same_q(pairs(state, action, 40, seed=step))
    assert_same_q(every)


def test_action_weights_sum_to_q(make_box):
    sc, ac, state, action = small_codings(make_box, "random")
    m = np.random.default_rng(4).normal(size=(sc.n_features + 2, ac.n_features + 2))
    for s, a in pairs(state, action, 30, seed=5):
        v = qfunction.action_weights(m, sc.active(s))
        norm = float(sc.norm * ac.norm)
        assert (v[-1] + v[ac.active(a)].sum()) / norm == pytest.approx(
            qfunction.value(m, sc.active(s), ac.active(a), norm)
        )


@pytest.mark.parametrize("kind", ["random", "grid"])
def test_one_update_moves_q_by_alpha_td_times_shared_pairs(make_box, dense_features, kind):
    sc, ac, state, action = small_codings(make_box, kind, seed=6)
    norm = float(sc.norm * ac.norm)
    shape = dense_features(sc, np.zeros(3, int)).size, dense_features(ac, np.zeros(2, int)).size
    m = qfunction.from_dense(np.random.default_rng(7).normal(size=shape), sc.complement)
    (s, a), *others = pairs(state, action, 40, seed=8)
    alpha, td = 0.2, 0.7
    before = [qfunction.value(m, sc.active(s2), ac.active(a2), norm) for s2, a2 in [(s, a)] + others]
    eta = qfunction.step_size(alpha, td, norm, "normalised")
    qfunction.update(m, sc.active(s), ac.active(a), eta, sc.complement)
    after = [qfunction.value(m, sc.active(s2), ac.active(a2), norm) for s2, a2 in [(s, a)] + others]
    assert after[0] - before[0] == pytest.approx(alpha * td, abs=1e-12)
    big_f, big_g = dense_features(sc, s), dense_features(ac, a)
    for (s2, a2), q0, q1 in zip(others, before[1:], after[1:]):
        # Fraction of the active (j, k) pairs of (s, a) that (s2, a2) shares.
        shared = (big_f @ dense_features(sc, s2)) * (big_g @ dense_features(ac, a2)) / norm
        assert q1 - q0 == pytest.approx(alpha * td * shared, abs=1e-12)


def test_literal_update_moves_q_by_alpha_td_over_ts_ta(make_box):
    sc, ac, state, action = small_codings(make_box, "random", seed=9)
    m = qfunction.zeros(sc.n_features, ac.n_features)
    norm = float(sc.norm * ac.norm)
    s, a = pairs(state, action, 1, seed=10)[0]
    f, g = sc.active(s), ac.active(a)
    qfunction.update(m, f, g, qfunction.step_size(0.2, 0.5, norm, "literal"), True)
    assert qfunction.value(m, f, g, norm) == pytest.approx(0.2 * 0.5 / (12 * 9), abs=1e-15)


def test_too_many_weights_are_refused():
    with pytest.raises(ValueError, match="1679616 state features x 1679616 action features"):
        qfunction.zeros(6**8, 6**8)


def test_td_rules_bootstrap_through_the_discount():
    assert q_learning_td(1.0, 0.5, 0.9, 2.0) == pytest.approx(0.5 + 0.9 * 2.0 - 1.0)
    assert sarsa_td(1.0, 0.5, 0.9, -2.0) == pytest.approx(0.5 - 0.9 * 2.0 - 1.0)
    assert q_learning_td(1.0, 1.0, 0.0, 123.0) == 0.0  # goal: discount 0, nothing bootstrapped


@pytest.mark.parametrize("kind", ["random", "grid"])
def test_constant_weights_give_that_q_at_every_pair_and_update_as_usual(make_box, dense_features, kind):
    """Optimistic initial Q: the same Q at every (s, a) of the grids, by brute force, and
    an update from there moves Q(s, a) by alpha·td with td read against that Q."""
    sc, ac, state, action = small_codings(make_box, kind, seed=9)
    norm = float(sc.norm * ac.norm)
    m = qfunction.constant(sc.n_features, ac.n_features, 0.75, norm)
    every = itertools.product(itertools.product(*map(range, state.cells)), itertools.product(*map(range, action.cells)))
    q = [qfunction.value(m, sc.active(s), ac.active(a), norm) for s, a in every]
    np.testing.assert_allclose(q, 0.75, rtol=0, atol=1e-12)
    ((s, a),) = pairs(state, action, 1, seed=10)
    td = q_learning_td(0.75, 0.0, 0.9, 0.75)
    assert td == pytest.approx(-0.075)
    qfunction.update(m, sc.active(s), ac.active(a), qfunction.step_size(0.2, td, norm, "normalised"), sc.complement)
    assert qfunction.value(m, sc.active(s), ac.active(a), norm) == pytest.approx(0.75 - 0.2 * 0.075, abs=1e-12)
