"""Selection against brute force over small action grids: every Gibbs
conditional, the flat values, the sampled distribution, greedy and flat Q."""

import itertools

import numpy as np
import pytest

from rrcc.agent import coding, qfunction, selection, workspace
from rrcc.config import AgentConfig


def problem(make_box, dense_features, cells, t_a=40, seed=0, scale=1.0):
    """Action coding, action weights v of one state, norm, and Q of every cell by eq. 6."""
    rng = np.random.default_rng(seed)
    state, action = make_box([5, 5]), make_box(cells)
    sc, ac = coding.random_coding(state, 10, 0.5, rng), coding.random_coding(action, t_a, 0.5, rng)
    w = scale * rng.normal(size=(20, 2 * t_a))
    s = np.array([2, 3])
    v = qfunction.action_weights(qfunction.from_dense(w, True), sc.active(s))
    norm = float(sc.norm * ac.norm)
    big_f = dense_features(sc, s)
    grid = list(itertools.product(*map(range, cells)))
    q = np.array([big_f @ w @ dense_features(ac, np.array(a)) / norm for a in grid]).reshape(cells)
    return ac, action, v, norm, q


# The selection kernels called as a test calls them: each allocates its own work arrays.


def work(table, n_random=1):
    return workspace.work_views(workspace.work_buffers(table, n_random), table, n_random)


def raw_value(v, masks, cell):
    """norm·Q(s, a) at the action ``cell``."""
    return selection.raw_value_in(v, masks, np.asarray(cell, dtype=np.int64), np.empty(masks.shape[2], np.uint64))


def conditional(v, table, cell, n):
    """norm·Q at ``cell`` with cell[n] set to each d < cells[n], by the Gibbs kernel's
    route (``selection.differences``, ``selection.prefix``)."""
    others = table.sensitive[n].copy()
    for m in range(cell.size):
        if m != n:
            others &= table.masks[m, cell[m]]
    room, size = work(table), table.cells[n]
    selection.differences(v, table.lo, table.hi, n, size, others, room.up, room.down, room.diff, room.ratio)
    out = np.empty(size)
    selection.prefix(room.diff, size, out)
    # Features not sensitive to n add the same to every cell: recover them from
    # the value at cell itself instead of visiting them.
    return out + (raw_value(v, table.masks, cell) - out[cell[n]])


def gibbs(v, table, cell, uniforms, sweeps, scale, greedy, best_cell):
    """K Gibbs sweeps from ``cell`` (``selection.gibbs_in``)."""
    return selection.gibbs_in(v, table, cell, uniforms, sweeps, scale, greedy, best_cell, work(table))


def choose(v, table, settings, uniforms, temperature, previous, cell, best_cell):
    """``selection.choose``: ``cell`` ends as the chosen cell, ``best_cell`` as the best met."""
    room = work(table, settings.n_random)
    return selection.choose(v, table, settings, uniforms, temperature, previous, cell, best_cell, room)


def settings(method, n_random, sweeps, width_floor, norm, start="best_random"):
    config = AgentConfig(
        selection=method, width_samples=n_random, sweeps=sweeps, width_floor=width_floor, chain_start=start
    )
    return selection.settings_for(config, norm, ndim=1)  # sweeps is set: the rule for ndim is not read


NONE = np.zeros(0, dtype=np.int64)
"""No previous cell."""


def select(
    code,
    box,
    v,
    norm,
    uniforms,
    *,
    method,
    n_random,
    sweeps,
    temperature,
    width_floor=0.0,
    start="best_random",
    previous=None,
):
    """A Choice for the action weights ``v`` of one state, as the agent makes it."""
    cell, best = np.empty(box.ndim, dtype=np.int64), np.zeros(box.ndim, dtype=np.int64)
    table = coding.action_table(code, box)
    chosen = settings(method, n_random, sweeps, width_floor, norm, start)
    q, best_q = choose(v, table, chosen, uniforms, temperature, NONE if previous is None else previous, cell, best)
    return selection.Choice(box.centre_of(cell), cell, q, best_q)


def axis_line(q, cell, n):
    """Q along dimension n through ``cell``, the other components fixed."""
    return q[tuple(slice(None) if m == n else c for m, c in enumerate(cell))]


def test_each_conditional_equals_brute_force(make_box, dense_features):
    cells = (5, 4, 6)
    ac, box, v, norm, q = problem(make_box, dense_features, cells)
    table = coding.action_table(ac, box)
    temperature, width, grid = 0.4, q.std(), 4000
    for cell in np.random.default_rng(1).integers(0, cells, size=(20, 3)):
        for n in range(3):
            raw = conditional(v, table, cell, n)
            line = axis_line(q, cell, n)
            np.testing.assert_allclose(raw / norm, line, rtol=0, atol=1e-12)
            # Eq. 8 by brute force, against the kernel's draw over a grid of uniforms.
            p = np.exp((line - q.mean()) / (temperature * width))
            scale = 1.0 / (temperature * width * norm)
            picks = [
                selection.draw(raw, cells[n], scale, (i + 0.5) / grid, raw.max(), np.empty(6)) for i in range(grid)
            ]
            np.testing.assert_allclose(np.bincount(picks, minlength=cells[n]) / grid, p / p.sum(), atol=2 / grid)


def test_values_of_all_cells_equal_brute_force(make_box, dense_features):
    ac, _, v, norm, q = problem(make_box, dense_features, (3, 5, 4))
    np.testing.assert_allclose(selection.all_values(v, ac.masks, ac.cells) / norm, q.ravel(), atol=1e-12)
    for cell in itertools.product(range(3), range(5), range(4)):
        assert raw_value(v, ac.masks, np.array(cell)) / norm == pytest.approx(q[cell], abs=1e-12)


def test_draw_inverts_the_boltzmann_cdf():
    out = np.array([0.3, -1.0, 2.0, 2.0, 0.0])
    scale, n = 0.7, 20000
    p = np.exp(scale * out) / np.exp(scale * out).sum()
    picks = [selection.draw(out, 5, scale, (i + 0.5) / n, out.max(), np.empty(5)) for i in range(n)]
    np.testing.assert_allclose(np.bincount(picks, minlength=5) / n, p, atol=2 / n)


def total_variation(samples, p):
    return 0.5 * np.abs(np.bincount(samples, minlength=p.size) / len(samples) - p).sum()


@pytest.mark.parametrize("cells", [(4, 4), (3, 3, 3)])
def test_gibbs_samples_follow_the_flat_distribution(make_box, dense_features, cells):
    ac, box, v, norm, q = problem(make_box, dense_features, cells, seed=2)
    table = coding.action_table(ac, box)
    flat = q.ravel() * norm
    scale = 1.0 / (0.5 * flat.std())  # T = 0.5, width = std of Q
    p = np.exp(scale * (flat - flat.max()))
    p /= p.sum()
    rng, chains, bound = np.random.default_rng(3), 20000, 0.04
    start = np.unravel_index(flat.argmin(), cells)  # far from the mode
    tv = {}
    for sweeps in (0, 4):
        samples = []
        for _ in range(chains):
            cell = np.array(start, dtype=np.int64)
            gibbs(v, table, cell, rng.random(sweeps * len(cells)), sweeps, scale, False, np.empty_like(cell))
            samples.append(np.ravel_multi_index(tuple(cell), cells))
        tv[sweeps] = total_variation(np.array(samples), p)
    assert p.max() < 0.5, "the test distribution should not be nearly a point mass"
    assert tv[4] < bound < tv[0], tv


def test_greedy_gibbs_ends_at_a_coordinatewise_maximum(make_box, dense_features):
    cells = (6, 5, 4)
    ac, box, v, norm, q = problem(make_box, dense_features, cells, seed=4)
    u = np.random.default_rng(5).random(selection.draws("gibbs", 30, 10, 3))
    cell, best = np.zeros(3, np.int64), np.zeros(3, np.int64)
    gibbs_30_10 = settings("gibbs", 30, 10, 0.0, norm)
    chosen, best_q = choose(v, coding.action_table(ac, box), gibbs_30_10, u, 0.0, NONE, cell, best)
    for n in range(3):
        assert axis_line(q, cell, n).max() == pytest.approx(q[tuple(cell)], abs=1e-12)
    assert chosen == pytest.approx(q[tuple(cell)], abs=1e-12)
    assert best_q == pytest.approx(q[tuple(best)], abs=1e-12) and best_q >= chosen - 1e-12


def test_flat_selection_greedy_is_the_argmax(make_box, dense_features):
    cells = (4, 3, 5)
    ac, box, v, norm, q = problem(make_box, dense_features, cells, seed=6)
    u = np.random.default_rng(7).random(selection.draws("flat", 20, 0, 3))
    cell, best = np.zeros(3, np.int64), np.zeros(3, np.int64)
    flat_20 = settings("flat", 20, 0, 0.0, norm)
    chosen, best_q = choose(v, coding.action_table(ac, box), flat_20, u, 0.0, NONE, cell, best)
    assert tuple(cell) == np.unravel_index(q.argmax(), cells) == tuple(best)
    assert chosen == pytest.approx(q.max(), abs=1e-12) and best_q == pytest.approx(q.max(), abs=1e-12)


def test_select_reports_centres_and_values(make_box, dense_features):
    cells = (5, 5)
    ac, box, v, norm, q = problem(make_box, dense_features, cells, seed=8)
    rng = np.random.default_rng(9)
    for method in ("gibbs", "flat"):
        for _ in range(20):
            u = rng.random(selection.draws(method, 10, 3, 2))
            got = select(ac, box, v, norm, u, method=method, n_random=10, sweeps=3, temperature=0.4)
            np.testing.assert_array_equal(got.action, box.centre_of(got.cell))
            assert got.q == pytest.approx(q[tuple(got.cell)], abs=1e-12)
            assert q[tuple(got.cell)] - 1e-12 <= got.best_q <= q.max() + 1e-12
            if method == "flat":
                assert got.best_q == pytest.approx(q.max(), abs=1e-12)


def test_chain_starts(make_box, dense_features):
    ac, box, v, norm, _ = problem(make_box, dense_features, (6, 6), seed=10)
    u = np.random.default_rng(11).random(selection.draws("gibbs", 8, 0, 2))
    common = dict(method="gibbs", n_random=8, sweeps=0, temperature=0.4)
    assert select(ac, box, v, norm, u, start="previous", previous=np.array([4, 1]), **common).cell.tolist() == [4, 1]
    first = [selection.uniform_cell(u[0], 6), selection.uniform_cell(u[1], 6)]
    assert select(ac, box, v, norm, u, start="random", **common).cell.tolist() == first
    assert select(ac, box, v, norm, u, start="previous", **common).cell.tolist() == first
    randoms = [np.array([selection.uniform_cell(x, 6) for x in pair]) for pair in u[:16].reshape(8, 2)]
    best = max(randoms, key=lambda c: raw_value(v, ac.masks, c))
    assert select(ac, box, v, norm, u, start="best_random", **common).cell.tolist() == best.tolist()


def test_zero_width_selects_uniformly(make_box):
    box = make_box([4, 4])
    ac = coding.random_coding(box, 20, 0.5, np.random.default_rng(12))
    v, rng = np.zeros(21), np.random.default_rng(13)
    assert selection.inverse_width(0.0, 0.0, 0.4, 0.0) == 0.0
    picks = [
        np.ravel_multi_index(
            tuple(
                select(
                    ac,
                    box,
                    v,
                    400.0,
                    rng.random(selection.draws("gibbs", 5, 2, 2)),
                    method="gibbs",
                    n_random=5,
                    sweeps=2,
                    temperature=0.4,
                ).cell
            ),
            (4, 4),
        )
        for _ in range(8000)
    ]
    assert total_variation(np.array(picks), np.full(16, 1 / 16)) < 0.04


def test_flat_refuses_too_many_cells(make_box):
    selection.check_flat(make_box([10] * 6), 2_000_000)
    with pytest.raises(ValueError, match=r"D\^N = 10x10x10x10x10x10x10 = 10,000,000 .*'flat_limit' = 2,000,000"):
        selection.check_flat(make_box([10] * 7), 2_000_000)


def test_width_floor_bounds_the_width():
    # Below the floor the floor is the width; above it the spread of Q is, as in eq. 7.
    assert selection.inverse_width(1.0, 0.002, 0.5, 0.01) == pytest.approx(1 / (0.5 * 0.01))
    assert selection.inverse_width(1.0, 0.2, 0.5, 0.01) == pytest.approx(1 / (0.5 * 0.2))
    assert selection.inverse_width(1.0, 0.2, 0.0, 0.01) == 0.0  # T = 0 stays greedy


def test_width_floor_flattens_a_shrunken_q(make_box, dense_features):
    """The same Q landscape scaled down 1000x: eq. 7 alone picks the same actions (it
    divides by the spread), a floor far above that spread spreads them nearly uniformly."""
    cells = (5, 5)
    ac, box, v, norm, q = problem(make_box, dense_features, cells, seed=14)
    tiny = v * 1e-3
    spread = (q * 1e-3).std()

    def distribution(weights, floor):
        rng = np.random.default_rng(15)
        picks = [
            np.ravel_multi_index(
                tuple(
                    select(
                        ac,
                        box,
                        weights,
                        norm,
                        rng.random(selection.draws("flat", 20, 0, 2)),
                        method="flat",
                        n_random=20,
                        sweeps=0,
                        temperature=0.4,
                        width_floor=floor,
                    ).cell
                ),
                cells,
            )
            for _ in range(4000)
        ]
        return np.bincount(picks, minlength=25) / 4000

    unfloored, shrunk = distribution(v, 0.0), distribution(tiny, 0.0)
    assert total_variation_of(unfloored, shrunk) < 0.05
    floored = distribution(tiny, 1000 * spread)
    assert total_variation_of(floored, np.full(25, 1 / 25)) < 0.06 < total_variation_of(shrunk, np.full(25, 1 / 25))


def total_variation_of(p, r):
    return 0.5 * np.abs(np.asarray(p) - np.asarray(r)).sum()
