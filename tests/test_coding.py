"""Codings against brute force: which features are active, complementary pairs,
the grid's single active cell, and drawing from the seed."""

import itertools

import numpy as np
import pytest

from rrcc.agent import coding
from rrcc.config import AgentConfig


def random_cells(cells, count, seed=0):
    return np.random.default_rng(seed).integers(0, cells, size=(count, len(cells)))


def test_random_features_match_brute_force(make_box, dense_features):
    box = make_box([7, 3, 100, 1])
    code = coding.random_coding(box, 150, 0.5, np.random.default_rng(1))
    for cell in random_cells(box.cells, 300):
        f = dense_features(code, cell)[:150]
        np.testing.assert_array_equal(code.active(cell), np.flatnonzero(f))


def test_random_features_are_well_formed(make_box):
    box = make_box([5, 9, 2])
    code = coding.random_coding(box, 500, 0.2, np.random.default_rng(2))
    assert code.sensitive.any(axis=1).all(), "a feature with no sensitive component was kept"
    full_lo, full_hi = np.zeros(3), box.cells - 1
    assert np.all(np.where(code.sensitive, True, (code.lo == full_lo) & (code.hi == full_hi)))
    assert np.all((code.lo >= 0) & (code.lo <= code.hi) & (code.hi < box.cells))
    # p = 0.2 on 3 components, redrawn when none: P(sensitive) = 0.2 / (1 - 0.8^3).
    assert abs(code.sensitive.mean() - 0.2 / (1 - 0.8**3)) < 0.04


def test_complementary_pairs_have_exactly_t_ones(make_box):
    box = make_box([10] * 8)
    code = coding.random_coding(box, 200, 0.3, np.random.default_rng(3))
    for cell in random_cells(box.cells, 200):
        big_f = code.vector(cell)
        assert big_f.shape == (400,) and big_f.sum() == 200
        np.testing.assert_array_equal(big_f[:200] + big_f[200:], 1.0)


def test_grid_coding_has_exactly_one_active_cell(make_box):
    fine, coarse = [7, 10, 4, 3], [3, 2, 4, 5]
    code = coding.grid_coding(make_box(fine), np.array(coarse))
    assert code.n_features == np.prod(coarse) and code.norm == 1
    for cell in itertools.product(*map(range, fine)):
        # The coarse cell holding the fine cell's centre, by floating point.
        owner = [int((c + 0.5) / f * g) for c, f, g in zip(cell, fine, coarse)]
        np.testing.assert_array_equal(code.active(np.array(cell)), [np.ravel_multi_index(owner, coarse)])
        assert code.vector(np.array(cell)).sum() == 1


def test_point_features_use_the_box_cell(make_box):
    box = make_box([10, 6, 100], low=-2.0, high=3.0)
    code = coding.random_coding(box, 100, 0.4, np.random.default_rng(4))
    points = np.random.default_rng(5).uniform(-2.5, 3.5, size=(500, 3))
    points[:3] = [box.low, box.high, (box.low + box.high) / 2]
    for x in points:
        np.testing.assert_array_equal(
            coding.cell_of(x, box.low.copy(), box.high.copy(), box.cells.copy()), box.cell_of(x)
        )
        np.testing.assert_array_equal(
            coding.active_at_point(code.masks, x, box.low.copy(), box.high.copy(), code.cells),
            code.active(box.cell_of(x)),
        )


def test_features_come_from_the_generator(make_box):
    box = make_box([10] * 4)
    a, b, c = (coding.random_coding(box, 50, 0.3, np.random.default_rng(s)) for s in (7, 7, 8))
    assert np.array_equal(a.lo, b.lo) and np.array_equal(a.sensitive, b.sensitive)
    assert not np.array_equal(a.lo, c.lo)


def test_arrays_round_trip(make_box):
    code = coding.random_coding(make_box([4, 5]), 30, 0.5, np.random.default_rng(9))
    back = coding.Coding.from_arrays(code.to_arrays("x_"), "x_")
    for name in ("cells", "lo", "hi", "sensitive", "masks"):
        np.testing.assert_array_equal(getattr(back, name), getattr(code, name))
    assert back.kind == "random"


def test_config_picks_the_coding(make_box):
    box = make_box([10, 10, 10])
    grid = coding.from_config(box, AgentConfig(coding="grid", grid_state_cells=(2, 3, 4)), "state", None)
    assert grid.kind == "grid" and grid.n_features == 24
    one = coding.from_config(box, AgentConfig(coding="grid", grid_action_cells=(6,)), "action", None)
    assert one.n_features == 216
    with pytest.raises(ValueError, match=r"grid_state_cells.*expected 1 or 3 values"):
        coding.from_config(box, AgentConfig(coding="grid", grid_state_cells=(2, 3)), "state", None)
    rand = coding.from_config(box, AgentConfig(action_features=17), "action", np.random.default_rng(0))
    assert rand.kind == "random" and rand.n_features == 17 and rand.norm == 17


@pytest.mark.parametrize(
    "ndim, expected_p, expected_cells",
    [(2, 0.6, 16), (3, 0.6, 6), (4, 0.6, 4), (6, 0.4, 2), (8, 0.3, 2), (16, 0.15, 2), (32, 0.075, 2)],
)
def test_default_sensitivity_and_grid_follow_the_number_of_components(make_box, ndim, expected_p, expected_cells):
    box = make_box([10] * ndim)
    config = AgentConfig()
    assert config.sensitivity_for(ndim) == pytest.approx(expected_p)
    # the largest c with c^n <= 256, by brute force: the paper's 6^3, 4^4, 2^8
    brute = max(c for c in range(2, 300) if c**ndim <= 256 or c == 2)
    assert coding.grid_cells(box, config, "state").tolist() == [brute] * ndim == [expected_cells] * ndim
    code = coding.from_config(box, config, "state", np.random.default_rng(0))
    # a random rectangle is sensitive to p * n components on average (those sensitive to none are redrawn)
    mean = code.sensitive.sum(axis=1).mean()
    q = 1 - (1 - expected_p) ** ndim
    assert mean == pytest.approx(expected_p * ndim / q, rel=0.2)


@pytest.mark.parametrize(
    "ndim, features, sweeps",
    [(1, 200, 40), (3, 200, 40), (8, 200, 40), (9, 239, 42), (16, 566, 60), (24, 1039, 80), (32, 1600, 100)],
)
def test_default_features_and_sweeps_grow_with_the_components_above_eight(make_box, ndim, features, sweeps):
    """The paper's T = 200 and K = 40 up to 8 components; above, T = 200 (n / 8)^1.5 and K = 40 + 2.5 (n - 8),
    both rounded (hand-computed: 200 * 2^1.5 = 565.7, 200 * 3^1.5 = 1039.2, 200 * 4^1.5 = 1600)."""
    box = make_box([10] * ndim)
    config = AgentConfig()
    assert config.features_for("state", ndim) == config.features_for("action", ndim) == features
    assert config.sweeps_for(ndim) == sweeps
    assert coding.from_config(box, config, "state", np.random.default_rng(0)).n_features == features
    assert coding.feature_count(box, config, "action") == features
    given = AgentConfig(state_features=50, action_features=70, sweeps=7)
    assert (given.features_for("state", ndim), given.features_for("action", ndim), given.sweeps_for(ndim)) == (
        50,
        70,
        7,
    )


@pytest.mark.parametrize(
    "settings, ndim, lam",
    [
        ({}, 8, 0.0),
        ({}, 9, 0.9),
        ({}, 32, 0.9),
        ({"rule": "sarsa"}, 16, 0.0),  # SARSA(λ) and naive Q(λ) hurt the arms: no default traces
        ({"trace_cut": False}, 16, 0.0),
        ({"trace_decay": 0.5}, 16, 0.5),
        ({"trace_decay": 0.0}, 32, 0.0),
        ({"trace_decay": 0.8}, 3, 0.8),
    ],
)
def test_default_trace_decay_is_watkins_09_above_eight_components(settings, ndim, lam):
    assert AgentConfig(**settings).trace_decay_for(ndim) == lam


def test_a_given_sensitivity_overrides_the_default(make_box):
    assert AgentConfig(sensitivity=0.25).sensitivity_for(16) == 0.25
