"""Hostile values handed straight to the calls that reach a compiled kernel or MuJoCo:
NaN, inf, 1e300, indices out of range, wrong dtypes and shapes. Each is an InputError
naming the argument, what was expected and what was found, never a signal. The calls
run in a child process, so that a segfault is a negative exit status, not a dead pytest."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from rrcc import inputs
from rrcc.agent import coding
from rrcc.spaces import GridBox

# The child: arm3 (3 state joints on a 10-cell grid, 3 action joints of 10 cells, 200
# state features), an agent with replay and a trace (never cut) that has taken a few decisions, and
# each case's call; one JSON line per case with the error it raised.
CHILD = """
import json, sys
import dm_env, numpy as np, rrcc
from rrcc.env.environment import load

env = load("arm3", seed=0)
agent = rrcc.Agent(env, seed=0, replay=2, trace_decay=0.9, trace_cut=False)
ts = env.reset()
agent.observe_first(ts)
for _ in range(4):
    a = agent.select_action(ts)
    ts = env.step(a)
    agent.observe(a, ts)
    if ts.last():
        ts = env.reset()
        agent.observe_first(ts)
agent.select_action(ts)
agent.save("agent.npz")
saved = dict(np.load("agent.npz"))
assert saved["trace_counts"].size and saved["replay_cells"].size and saved["pending_cell"].size
nan, inf = float("nan"), float("inf")
zero, cell = np.zeros(3), np.zeros(3, dtype=np.int64)
f = agent.features(zero)


def step(observation=zero, reward=0.0, discount=1.0):
    return dm_env.transition(reward, {"position": np.asarray(observation)}, discount)


def restored(**changed):
    state = env.snapshot()
    state.update(changed)
    env.restore(state)
    env.step(zero)


def reloaded(name, value):
    np.savez("changed.npz", **{**saved, name: value})
    other = rrcc.Agent.load("changed.npz")
    a = other.select_action(ts)
    other.observe(a, env.step(a))


CASES = {
    "act NaN": lambda: agent.act(np.array([nan, 0, 0])),
    "act inf": lambda: agent.act(np.array([0, -inf, 0])),
    "act strings": lambda: agent.act(np.array(["a", "b", "c"])),
    "act complex": lambda: agent.act(np.array([1j, 0, 0])),
    "act shape": lambda: agent.act(np.zeros((1, 3))),
    "act temperature NaN": lambda: agent.act(zero, temperature=nan),
    "act temperature < 0": lambda: agent.act(zero, temperature=-1.0),
    "features NaN": lambda: agent.features(np.array([0, nan, 0])),
    "q_value action inf": lambda: agent.q_value(zero, np.array([inf, 0, 0])),
    "select features 1e9": lambda: agent.select(np.array([10**9])),
    "select features < 0": lambda: agent.select(np.array([-1])),
    "select features float": lambda: agent.select(np.array([0.5])),
    "select_action NaN": lambda: agent.select_action(step(np.array([nan, 0, 0]))),
    "observe reward NaN": lambda: agent.observe(agent.select_action(ts), step(reward=nan)),
    "observe discount inf": lambda: agent.observe(agent.select_action(ts), step(discount=inf)),
    "observe observation NaN": lambda: agent.observe(agent.select_action(ts), step([0, 0, nan])),
    "observe action NaN": lambda: agent.observe(np.array([nan, 0, 0]), step()),
    "learn features 1e9": lambda: agent.learn(np.array([10**9]), cell, 0.0, 0.9, 0.0),
    "learn cell 10": lambda: agent.learn(f, np.array([0, 10, 0]), 0.0, 0.9, 0.0),
    "learn cell -1": lambda: agent.learn(f, np.array([-1, 0, 0]), 0.0, 0.9, 0.0),
    "learn cell float": lambda: agent.learn(f, np.zeros(3), 0.0, 0.9, 0.0),
    "learn reward 1e300 then NaN q_t": lambda: agent.learn(f, cell, 1e300, 0.9, nan),
    "replay picks 1e9": lambda: agent.replay(np.array([10**9])),
    "replay picks float": lambda: agent.replay(np.array([0.0])),
    "step NaN": lambda: env.step(np.array([nan, 0, 0])),
    "step 1e300": lambda: env.step(np.array([1e300, 0, 0])),
    "step strings": lambda: env.step(["a", "b", "c"]),
    "step shape": lambda: env.step(np.zeros(4)),
    "restore qpos NaN": lambda: restored(qpos=np.full(3, nan)),
    "restore qvel 1e300": lambda: restored(qvel=np.full(3, 1e300)),
    "restore qpos shape": lambda: restored(qpos=np.zeros(2)),
    "restore decisions -1": lambda: restored(decisions=np.array([-1, 0])),
    "restore task_random_meta 10^6": lambda: restored(task_random_meta=np.array([10**6, 0])),
    "restore without qpos": lambda: env.restore({}),
    "contact_free NaN": lambda: env.physics.contact_free(np.full(env.physics.model.nq, nan)),
    "contact_free inf": lambda: env.physics.contact_free(np.full(env.physics.model.nq, inf)),
    "divergence shape": lambda: env.physics.divergence(np.zeros((1, 1))),
    "load weights NaN": lambda: reloaded("weights", saved["weights"] * nan),
    "load weights strings": lambda: reloaded("weights", np.array(["x"])),
    "load pending features 1e9": lambda: reloaded("pending_features", saved["pending_features"] + 10**9),
    "load pending cell -1": lambda: reloaded("pending_cell", saved["pending_cell"] - 10),
    "load previous cell 10": lambda: reloaded("previous_cell", saved["previous_cell"] + 10),
    "load replay cells 10": lambda: reloaded("replay_cells", saved["replay_cells"] + 10),
    "load replay states inf": lambda: reloaded("replay_states", saved["replay_states"] + inf),
    "load trace features 200": lambda: reloaded("trace_features", saved["trace_features"] + 200),
    "load trace counts 201": lambda: reloaded("trace_counts", saved["trace_counts"] + 201),
    "load state cells": lambda: reloaded("state_cells", saved["state_cells"] * 2),
    "load rng": lambda: reloaded("rng", np.array('{"bit_generator": "seed"}')),
    "load decisions -1": lambda: reloaded("decisions", np.array(-1)),
}
for name in sys.argv[1:]:
    try:
        CASES[name]()
        found = {"case": name, "error": None}
    except Exception as err:
        found = {"case": name, "error": type(err).__name__, "message": str(err)}
    print(json.dumps(found), flush=True)
"""

# Each case, the error's message (a regular expression): the argument, what was
# expected and what was found.
EXPECTED = {
    "act NaN": r"agent state \(joint_1, joint_2, joint_3\): expected finite numbers, found nan at \(0,\)",
    "act inf": r"agent state .*: expected finite numbers, found -inf at \(1,\)",
    "act strings": r"agent state .*: expected real numbers, found dtype <U1",
    "act complex": r"agent state .*: expected real numbers, found dtype complex128",
    "act shape": r"agent state .*: expected real numbers of shape \(3,\), found shape \(1, 3\)",
    "act temperature NaN": r"Agent.act: temperature: expected a finite number, found nan",
    "act temperature < 0": r"Agent.act: temperature: expected a temperature >= 0, found -1.0",
    "features NaN": r"agent state .*: expected finite numbers, found nan at \(1,\)",
    "q_value action inf": r"Agent.q_value: action: expected finite numbers, found inf at \(0,\)",
    "select features 1e9": r"Agent.select: features: expected integers in \[0, 200\), found 1000000000 at \(0,\)",
    "select features < 0": r"Agent.select: features: expected integers in \[0, 200\), found -1 at \(0,\)",
    "select features float": r"Agent.select: features: expected integers, found dtype float64",
    "select_action NaN": r"agent state .*: expected finite numbers, found nan at \(0,\)",
    "observe reward NaN": r"Agent.observe: reward: expected a finite number, found nan",
    "observe discount inf": r"Agent.observe: discount: expected a finite number, found inf",
    "observe observation NaN": r"agent state .*: expected finite numbers, found nan at \(2,\)",
    "observe action NaN": r"Agent.observe: action: expected finite numbers, found nan at \(0,\)",
    "learn features 1e9": r"Agent.learn: features: expected integers in \[0, 200\), found 1000000000",
    "learn cell 10": r"Agent.learn: cell: expected integers in \[0, 10\), found 10 at \(1,\)",
    "learn cell -1": r"Agent.learn: cell: expected integers in \[0, 10\), found -1 at \(0,\)",
    "learn cell float": r"Agent.learn: cell: expected integers, found dtype float64",
    "learn reward 1e300 then NaN q_t": r"Agent.learn: q_t: expected a finite number, found nan",
    "replay picks 1e9": r"Agent.replay: picks: expected integers in \[0, \d\), found 1000000000 at \(0,\)",
    "replay picks float": r"Agent.replay: picks: expected integers, found dtype float64",
    "step NaN": r"arm3: joint target for 'joint_1' is not finite",
    "step 1e300": r"arm3: joint target 1e\+300 for 'joint_1' is outside its range",
    "step strings": r"arm3: expected joint targets \(numbers\), found \['a', 'b', 'c'\]",
    "step shape": r"arm3: expected joint targets of shape \(3,\) .* found shape \(4,\)",
    "restore qpos NaN": r"DecisionEnvironment.restore: qpos: expected finite numbers, found nan at \(0,\)",
    "restore qvel 1e300": r"restore: qvel: expected numbers of at most 1e\+10 in size, found 1e\+300 at \(0,\)",
    "restore qpos shape": r"restore: qpos: expected real numbers of shape \(3,\), found shape \(2,\)",
    "restore decisions -1": r"restore: decisions: expected integers in \[0, \d+\), found -1 at \(0,\)",
    "restore task_random_meta 10^6": r"restore: task_random_meta: expected integers in \[0, 625\), found 1000000",
    "restore without qpos": r"DecisionEnvironment.restore: expected a snapshot, found no 'act'",
    "contact_free NaN": r"Physics.contact_free: qpos: expected finite numbers, found nan at \(0,\)",
    "contact_free inf": r"Physics.contact_free: qpos: expected finite numbers, found inf at \(0,\)",
    "divergence shape": r"Physics.divergence: expected float64 qpos rows of shape \(k, 3\), found float64 of shape",
    "load weights NaN": r"changed.npz: weights: expected finite numbers, found nan at \(0, 0\)",
    "load weights strings": r"changed.npz: weights: expected real numbers, found dtype <U1",
    "load pending features 1e9": r"changed.npz: pending_features: expected integers in \[0, 200\), found 100000",
    "load pending cell -1": r"changed.npz: pending_cell: expected integers in \[0, 10\), found -",
    "load previous cell 10": r"changed.npz: previous_cell: expected integers in \[0, 10\), found 1\d",
    "load replay cells 10": r"changed.npz: replay_cells: expected integers in \[0, 10\), found 1\d at \(0, 0\)",
    "load replay states inf": r"changed.npz: replay_states: expected finite numbers, found inf at \(0, 0\)",
    "load trace features 200": r"changed.npz: trace_features: expected integers in \[0, 200\), found 2\d\d at",
    "load trace counts 201": r"changed.npz: trace_counts: expected integers in \[0, 201\), found 2\d\d at \(0,\)",
    "load state cells": r"changed.npz: state_cells: expected the state grid's \[10, 10, 10\], found \[20, 20, 20\]",
    "load rng": r"changed.npz: rng: expected a PCG64 state, found '\{\"bit_generator\": \"seed\"\}'",
    "load decisions -1": r"changed.npz: decisions: expected integers in \[0, \d+\), found -1 at \(\)",
}


def test_hostile_values_at_each_kernel_entry_are_named_never_a_signal(tmp_path):
    run = subprocess.run(
        [sys.executable, "-c", CHILD, *EXPECTED], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    found = {line["case"]: line for line in map(json.loads, run.stdout.splitlines())}
    last = list(found)[-1] if found else "setting up"
    assert run.returncode == 0, f"the child died (exit {run.returncode}) after {last!r}: {run.stderr[-2000:]}"
    assert list(found) == list(EXPECTED)
    wrong = {
        case: line
        for case, line in found.items()
        if line["error"] != "InputError" or not re.search(EXPECTED[case], line["message"])
    }
    assert wrong == {}


def test_a_point_far_outside_the_box_is_its_edge_cell():
    """1e300 is the last cell and -1e300 the first (the cast after the clip, not before:
    int64 of 1e300 wraps), in GridBox.cell_of and in the compiled coding.cell_of alike."""
    box = GridBox(("a", "b", "c"), np.full(3, -1.0), np.full(3, 1.0), np.array([10, 7, 3]))
    x = np.array([1e300, -1e300, 1e18])
    expected = [9, 0, 2]  # the top, the bottom and the top cell of each dimension
    assert box.cell_of(x).tolist() == expected
    assert coding.cell_of(x, box.low, box.high, box.cells).tolist() == expected


finite = st.floats(allow_nan=False, allow_infinity=False)


@given(hnp.arrays(np.float64, st.integers(0, 12), elements=st.floats() | finite))
def test_numbers_refuses_exactly_the_arrays_with_a_non_finite_entry(x):
    """Against numpy's own test, entry by entry: the fast path's finite sum (which can
    overflow) never lets a NaN through nor refuses finite numbers."""
    bad = [i for i, v in enumerate(x.tolist()) if not math.isfinite(v)]
    if bad:
        with pytest.raises(inputs.InputError, match=rf"found {x.tolist()[bad[0]]!r} at \({bad[0]},\)"):
            inputs.numbers("x", x, x.shape)
    else:
        assert inputs.numbers("x", x, x.shape) is x


@given(
    hnp.arrays(np.int64, st.integers(0, 8), elements=st.integers(-(2**63), 2**63 - 1)),
    st.integers(1, 2**62),
)
def test_indices_refuses_exactly_the_entries_out_of_range(x, below):
    bad = [i for i, v in enumerate(x.tolist()) if not 0 <= v < below]
    if bad:
        with pytest.raises(inputs.InputError, match=rf"in \[0, {below}\), found {x.tolist()[bad[0]]} at \({bad[0]},\)"):
            inputs.indices("x", x, below, x.shape)
    else:
        assert inputs.indices("x", x, below, x.shape).tolist() == x.tolist()
