"""Boltzmann action selection over the D^N action cells (Kimura 2007, eqs. 7-8).

P(a) ∝ exp((Q(s, a) - offset(s)) / (T · width(s))), offset and width the mean and
standard deviation of Q over M uniformly random actions (eq. 7). The offset
cancels in every normalised distribution, so only the width is used. When the
width is 0 (all M sampled Q equal, e.g. before any reward) Q is taken to be flat
and the distribution uniform, the T·width → ∞ limit that is exact for a flat Q;
T = 0 means greedy: argmax instead of sampling.

Flat selection enumerates every cell (the baseline). Gibbs selection (eq. 8)
resamples one dimension at a time from its conditional over that dimension's D
cells, the others fixed, in a fixed order, K sweeps. It works on
v = Σ_j F_j(s) w_j· (rrcc.agent.qfunction.action_weights), fixed for the decision:
norm·Q(a) = v[T_a] + Σ_{k ∈ g(a)} v[k]. Along dimension n, only the action
features sensitive to n and active on every other dimension change with the
cell; their v[k] go into a difference array over the D cells, so a conditional
costs O(#features sensitive to n + D), not O(T_a · D).

The Boltzmann weights of a conditional are products of per-feature factors
exp(v[k] / (T · width)), computed once per decision (``factors``), so a
conditional multiplies instead of calling exp per cell; when a product could
leave float range the exp per cell is used instead. Both give the same
distribution; the draws agree except when a uniform falls within rounding of a
CDF entry.

Kernels take pre-drawn uniforms in [0, 1) (numpy's Generator), so the same
draws give the same actions bit for bit, the action coding as a ``coding.ActionTable``, the
search's settings as a ``Settings`` derived once per agent, and work in arrays allocated
once (``rrcc.agent.workspace``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros

from rrcc.agent.coding import ActionTable, active_words
from rrcc.agent.workspace import Work
from rrcc.config import AgentConfig
from rrcc.spaces import GridBox

BEST_RANDOM, PREVIOUS, RANDOM = 0, 1, 2
"""The kernels' codes of the chain starts (agent setting ``chain_start``)."""
START_CODES = {"best_random": BEST_RANDOM, "previous": PREVIOUS, "random": RANDOM}
_FLAT_WIDTH = 1e-12
"""A width at or below this fraction of |offset| is float noise on a flat Q."""


_RATIO_RANGE = 600.0
"""Products of Boltzmann factors stay in float range (e^±709) while the sum of
|v[k]| / (T · width) is at most this."""


class Choice(NamedTuple):
    """One selected action."""

    action: np.ndarray
    """Joint targets, the centre of the chosen cell (float64, shape (N,))."""
    cell: np.ndarray
    """Chosen cell index per action dimension (int64)."""
    q: float
    """Q(s, a) of the chosen action."""
    best_q: float
    """The largest Q met while selecting (all cells for flat; random actions and
    every conditional's D cells for Gibbs): the max of Q-learning's target."""


class Settings(NamedTuple):
    """How a selection searches, derived once from the agent settings (``settings_for``)."""

    flat: bool
    """Flat enumeration of every cell (agent setting ``selection`` = "flat"), else Gibbs sampling."""
    n_random: int
    """M, the random actions that set the width (``width_samples``)."""
    sweeps: int
    """K, the Gibbs sweeps (``sweeps``)."""
    floor: float
    """The least width of eq. 7 in norm·Q units (``width_floor`` times ``norm``)."""
    norm: float
    """‖F‖₁‖G‖₁: norm·Q is the sum of the active weights, Q that over norm."""
    start: int
    """Where the Gibbs chain starts (agent setting ``chain_start``, its START_CODES code)."""


def settings_for(config: AgentConfig, norm: float, ndim: int) -> Settings:
    """The selection settings of ``config`` for codings of norm ‖F‖₁‖G‖₁ = ``norm`` and an action of ``ndim``
    components."""
    norm = float(norm)
    return Settings(
        flat=config.selection == "flat",
        n_random=int(config.width_samples),
        sweeps=int(config.sweeps_for(ndim)),
        floor=float(config.width_floor * norm),
        norm=norm,
        start=START_CODES[config.chain_start],
    )


def draws(method: str, n_random: int, sweeps: int, ndim: int) -> int:
    """Number of uniforms one selection consumes: M·N for the random actions, then
    K·N for the Gibbs conditionals or 1 for the flat draw."""
    return n_random * ndim + (sweeps * ndim if method == "gibbs" else 1)


def check_flat(box: GridBox, flat_limit: int) -> None:
    """Raise ValueError if flat selection would enumerate more than ``flat_limit`` cells."""
    if box.size > flat_limit:
        shape = "x".join(str(c) for c in box.cells.tolist())
        raise ValueError(
            f"flat selection: D^N = {shape} = {box.size:,} action cells exceeds "
            f"agent setting 'flat_limit' = {flat_limit:,}; use selection = 'gibbs'"
        )


@numba.njit(cache=True)
def bit_sum(v: np.ndarray, words: np.ndarray) -> float:
    """Σ v[k] over the set bits k of ``words``."""
    # Two accumulators halve the chain of dependent float additions.
    even, odd = 0.0, 0.0
    for w in range(words.size):
        word = words[w]
        while word:
            even += v[64 * w + np.int64(trailing_zeros(word))]
            word &= word - np.uint64(1)
            if not word:
                break
            odd += v[64 * w + np.int64(trailing_zeros(word))]
            word &= word - np.uint64(1)
    return even + odd


@numba.njit(cache=True)
def raw_value_in(v: np.ndarray, masks: np.ndarray, cell: np.ndarray, words: np.ndarray) -> float:
    """norm·Q(s, a) at the action ``cell``, v[T_a] plus v over the active features,
    with ``words`` (n_words uint64) as work space."""
    active_words(masks, cell, words)
    return v[v.size - 1] + bit_sum(v, words)


# The helpers of gibbs_in's loop take arrays, not records, and are inlined into it
# (inline="always"): called once per conditional, a call or a record's field read there
# costs several percent of a decision (benchmarks/bench_agent.py).


@numba.njit(cache=True, inline="always")
def differences(
    v: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    n: int,
    size: int,
    others: np.ndarray,
    up: np.ndarray,
    down: np.ndarray,
    diff: np.ndarray,
    ratio: np.ndarray,
) -> None:
    """The part of norm·Q(a) that changes with a[n], from the features in ``others``
    (sensitive to n, active on every other dimension; ``lo``, ``hi`` are (N, T_a)), as a
    difference array over the ``size`` cells of n (``diff``, summed by ``prefix``), and
    its Boltzmann weights as a ratio array of the factors ``up``, ``down`` (``factors``)."""
    for d in range(size + 1):
        diff[d] = 0.0
        ratio[d] = 1.0
    for w in range(others.size):
        word = others[w]
        while word:
            k = 64 * w + np.int64(trailing_zeros(word))
            word &= word - np.uint64(1)
            diff[lo[n, k]] += v[k]
            diff[hi[n, k] + 1] -= v[k]
            ratio[lo[n, k]] *= up[k]
            ratio[hi[n, k] + 1] *= down[k]


@numba.njit(cache=True, inline="always")
def prefix(diff: np.ndarray, size: int, out: np.ndarray) -> int:
    """out[d] = diff[0] + ... + diff[d] for d < size; returns the first argmax d."""
    acc, top, top_value = 0.0, 0, -np.inf
    for d in range(size):
        acc += diff[d]
        out[d] = acc
        better = acc > top_value  # selects, not branches: the argmax is unpredictable
        top = d if better else top
        top_value = acc if better else top_value
    return top


@numba.njit(cache=True)
def draw(out: np.ndarray, size: int, scale: float, u: float, top: float, scratch: np.ndarray) -> int:
    """Index d < size drawn with P(d) ∝ exp(scale·out[d]) by inverting the CDF at
    ``u``; ``top`` is max(out[:size]), subtracted to keep exp in range."""
    acc = 0.0
    for d in range(size):
        acc += math.exp(scale * (out[d] - top))
        scratch[d] = acc
    return _invert(scratch, size, u * acc)


@numba.njit(cache=True)
def draw_ratio(ratio: np.ndarray, size: int, u: float, scratch: np.ndarray) -> int:
    """Index d < size drawn with P(d) ∝ ratio[0]·…·ratio[d] by inverting the CDF at ``u``."""
    acc, p = 0.0, 1.0
    for d in range(size):
        p *= ratio[d]
        acc += p
        scratch[d] = acc
    return _invert(scratch, size, u * acc)


@numba.njit(cache=True)
def _invert(cdf: np.ndarray, size: int, target: float) -> int:
    # Count the CDF entries at or below the target rather than searching: a loop
    # without a data-dependent exit avoids a mispredicted branch per draw.
    count = 0
    for d in range(size):
        count += cdf[d] <= target
    return min(count, size - 1)


@numba.njit(cache=True)
def factors(v: np.ndarray, scale: float, up: np.ndarray, down: np.ndarray) -> bool:
    """up[k] = exp(scale·v[k]), down[k] = 1 / up[k] for the T_a features, so that a
    conditional's Boltzmann weights are products of factors, one exp per feature and
    decision instead of one per cell and conditional. Returns False (and sets them
    to 1) when a product could leave float range: the caller then uses ``draw``."""
    t_a = up.size
    spread = 0.0
    for k in range(t_a):
        spread += abs(v[k])
    usable = scale * spread <= _RATIO_RANGE
    for k in range(t_a):
        up[k] = math.exp(scale * v[k]) if usable else 1.0
        down[k] = 1.0 / up[k]
    return usable


@numba.njit(cache=True, inline="always")
def _masks_after(masks: np.ndarray, cell: np.ndarray, after: np.ndarray) -> None:
    """after[n] = AND of the masks of ``cell``'s dimensions after n - 1 (after[N]: all ones)."""
    ndim, n_words = cell.size, masks.shape[2]
    after[ndim] = ~np.uint64(0)
    for n in range(ndim - 1, 0, -1):
        for w in range(n_words):
            after[n, w] = after[n + 1, w] & masks[n, cell[n], w]


@numba.njit(cache=True)
def gibbs_in(
    v: np.ndarray,
    table: ActionTable,
    cell: np.ndarray,
    uniforms: np.ndarray,
    sweeps: int,
    scale: float,
    greedy: bool,
    best_cell: np.ndarray,
    work: Work,
) -> tuple[float, float]:
    """K Gibbs sweeps from ``cell``, which ends as the sample; ``best_cell`` ends as
    the best cell met. Greedy takes each conditional's argmax (keeping the current
    cell on ties). Returns (norm·Q of the sample, norm·Q of the best met)."""
    masks, sensitive, lo, hi, cells = table.masks, table.sensitive, table.lo, table.hi, table.cells
    ndim, n_words = cells.size, masks.shape[2]
    # Arrays taken out of the records once: a record's field read in the loop would
    # count a reference up and down each time.
    out, diff, ratio, scratch, up, down = work.out, work.diff, work.ratio, work.scratch, work.up, work.down
    # others = AND of the masks of the dimensions before n (already resampled this
    # sweep, kept in `before`) and after n (`after`, from the previous sweep).
    after, before, others = work.after, work.before, work.others
    ratios = False if greedy else factors(v, scale, up, down)
    total = raw_value_in(v, masks, cell, work.words)
    best = total
    best_cell[:] = cell
    for sweep in range(sweeps):
        _masks_after(masks, cell, after)
        before[:] = ~np.uint64(0)
        for n in range(ndim):
            size = cells[n]
            for w in range(n_words):
                others[w] = before[w] & after[n + 1, w] & sensitive[n, w]
            differences(v, lo, hi, n, size, others, up, down, diff, ratio)
            top = prefix(diff, size, out)
            base = total - out[cell[n]]
            if out[top] + base > best:
                best = out[top] + base
                best_cell[:] = cell
                best_cell[n] = top
            u = uniforms[sweep * ndim + n]
            if greedy:
                new = cell[n] if out[cell[n]] >= out[top] else top
            elif ratios:
                new = draw_ratio(ratio, size, u, scratch)
            else:
                new = draw(out, size, scale, u, out[top], scratch)
            total = out[new] + base
            cell[n] = new
            for w in range(n_words):
                before[w] &= masks[n, new, w]
    return total, best


@numba.njit(cache=True)
def uniform_cell(u: float, cells: int) -> int:
    """The cell floor(u · cells) of a uniform u in [0, 1), uniform over the cells."""
    return min(np.int64(u * cells), cells - 1)


@numba.njit(cache=True)
def random_stage(
    v: np.ndarray,
    masks: np.ndarray,
    cells: np.ndarray,
    uniforms: np.ndarray,
    n_random: int,
    best_cell: np.ndarray,
    work: Work,
) -> tuple[float, float, float]:
    """Q over M uniformly random cells (from uniforms[:M·N]): returns norm·Q of the
    best, and the mean and standard deviation (ddof 0) of norm·Q; ``best_cell``
    ends as the best."""
    ndim, n_words = cells.size, masks.shape[2]
    values, cell, words = work.values, work.cell, work.words
    best, total = -np.inf, 0.0
    for m in range(n_random):
        for n in range(ndim):
            cell[n] = uniform_cell(uniforms[m * ndim + n], cells[n])
        # All words first, then the sums: the bit loops' mispredicted exits do
        # not hold up the next word's masks.
        for w in range(n_words):
            words[w] = masks[0, cell[0], w]
        for n in range(1, ndim):
            for w in range(n_words):
                words[w] &= masks[n, cell[n], w]
        value = v[v.size - 1] + bit_sum(v, words)
        values[m] = value
        total += value
        if value > best:
            best = value
            best_cell[:] = cell
    mean = total / n_random
    spread = 0.0
    for m in range(n_random):
        spread += (values[m] - mean) ** 2
    return best, mean, np.sqrt(spread / n_random)


@numba.njit(cache=True)
def inverse_width(mean: float, std: float, temperature: float, floor: float) -> float:
    """1 / (T · width) in norm·Q units, width = max(std, floor); 0 (uniform) when the
    width is float noise."""
    width = max(std, floor)
    if temperature == 0.0 or width <= _FLAT_WIDTH * abs(mean):
        return 0.0
    return 1.0 / (temperature * width)


@numba.njit(cache=True)
def chain_start(start: int, previous: np.ndarray, cell: np.ndarray) -> int:
    """This decision's chain start for the configured ``start`` (START_CODES): PREVIOUS
    starts at ``previous`` (copied into ``cell``), or at RANDOM when ``previous`` is empty
    (no decision before); the others as configured."""
    if start != PREVIOUS:
        return start
    if previous.size == 0:
        return RANDOM
    cell[:] = previous
    return PREVIOUS


@numba.njit(cache=True)
def choose(
    v: np.ndarray,
    table: ActionTable,
    settings: Settings,
    uniforms: np.ndarray,
    temperature: float,
    previous: np.ndarray,
    cell: np.ndarray,
    best_cell: np.ndarray,
    work: Work,
) -> tuple[float, float]:
    """One selection (eqs. 7-8) for the action weights ``v`` of one state, over the
    action ``table``'s cells, in the work arrays ``work``. ``uniforms`` holds ``draws``
    numbers in [0, 1). Gibbs: the random stage, then K sweeps from the chain start
    (``chain_start``; ``previous`` is the last decision's cell, empty if none); flat:
    eq. 7 over every cell, the width from the M random actions. The width is at least
    ``settings.floor``; T = 0 is greedy. ``cell`` ends as the chosen cell, ``best_cell``
    as the best met. Returns (Q of the chosen cell, Q of the best met)."""
    if settings.flat:
        return _flat(v, table, settings, uniforms, temperature, cell, best_cell, work)
    masks, cells, n_random = table.masks, table.cells, settings.n_random
    ndim = cells.size
    start = chain_start(settings.start, previous, cell)
    best, mean, std = random_stage(v, masks, cells, uniforms, n_random, best_cell, work)
    if start == BEST_RANDOM:
        cell[:] = best_cell
    elif start == RANDOM:
        for n in range(ndim):
            cell[n] = uniform_cell(uniforms[n], cells[n])
    chain_best = work.chain_best
    scale = inverse_width(mean, std, temperature, settings.floor)
    _, met = gibbs_in(
        v, table, cell, uniforms[n_random * ndim :], settings.sweeps, scale, temperature == 0.0, chain_best, work
    )
    if met > best:
        best_cell[:] = chain_best
    # Exact sums for the two reported values (the chain's totals are running sums).
    norm = settings.norm
    return (raw_value_in(v, masks, cell, work.words) / norm, raw_value_in(v, masks, best_cell, work.words) / norm)


@numba.njit(cache=True)
def all_values(v: np.ndarray, masks: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """norm·Q of every cell, C order (last dimension fastest)."""
    ndim, n_words = cells.size, masks.shape[2]
    size = 1
    for c in cells:
        size *= c
    out = np.empty(size)
    cell = np.zeros(ndim, dtype=np.int64)
    prefix = np.empty((ndim, n_words), dtype=np.uint64)
    changed = 0
    for i in range(size):
        for n in range(changed, ndim):
            for w in range(n_words):
                word = masks[n, cell[n], w]
                prefix[n, w] = word & prefix[n - 1, w] if n > 0 else word
        out[i] = v[v.size - 1] + bit_sum(v, prefix[ndim - 1])
        changed = ndim - 1
        while changed > 0 and cell[changed] == cells[changed] - 1:
            cell[changed] = 0
            changed -= 1
        cell[changed] += 1
    return out


@numba.njit(cache=True)
def _flat(
    v: np.ndarray,
    table: ActionTable,
    settings: Settings,
    uniforms: np.ndarray,
    temperature: float,
    cell: np.ndarray,
    best_cell: np.ndarray,
    work: Work,
) -> tuple[float, float]:
    """Eq. 7 over all cells, the width from the M random actions, drawn with
    uniforms[M·N]: ``choose`` for flat selection (``best_cell`` ends as the argmax)."""
    masks, cells, n_random = table.masks, table.cells, settings.n_random
    _, mean, std = random_stage(v, masks, cells, uniforms, n_random, best_cell, work)
    values = all_values(v, masks, cells)
    top = values.argmax()
    chosen = top
    if temperature != 0.0:
        chosen = draw(
            values,
            values.size,
            inverse_width(mean, std, temperature, settings.floor),
            uniforms[n_random * cells.size],
            values[top],
            np.empty(values.size),
        )
    for n in range(cells.size - 1, -1, -1):
        cell[n], chosen = chosen % cells[n], chosen // cells[n]
        best_cell[n], top = top % cells[n], top // cells[n]
    norm = settings.norm
    return (raw_value_in(v, masks, cell, work.words) / norm, raw_value_in(v, masks, best_cell, work.words) / norm)
