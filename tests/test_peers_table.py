"""docs/experiments/peers_table.py, the statistics of docs/results.md's peers: the censoring at the
horizon, the horizon's refusal of a run too short to say, the labels against the defaults a record's
joints give, the side-by-side speed ratios, and (with rliable, the [peers] extra) the IQM against a
brute-force interquartile mean and the bootstrap's repeatability."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from rrcc.config import AgentConfig

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("peers_table", ROOT / "docs" / "experiments" / "peers_table.py")
peers_table = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(peers_table)


def _run(algo="sac", task="arm8", seed=0, decisions=15_000, first=None, speed=50.0, **more) -> dict:
    run = {"algo": algo, "task": task, "seed": seed, "decisions": decisions, "first_path_within_threshold": first}
    run.update(final_path=None, decisions_per_second=speed, wall_seconds=1.0, **more)
    return run


def _files(tmp_path: Path, *groups: list[dict]) -> list[str]:
    paths = []
    for i, runs in enumerate(groups):
        path = tmp_path / f"record_{i}.json"
        path.write_text(json.dumps({"runs": runs}))
        paths.append(str(path))
    return paths


def test_a_run_counts_its_first_path_within_the_horizon_and_the_horizon_otherwise():
    assert peers_table.censored(_run(first=12_000), 15_000) == 12_000
    assert peers_table.censored(_run(first=15_000), 15_000) == 15_000
    assert peers_table.censored(_run(first=20_000), 15_000) == 15_000  # got there, but past H
    assert peers_table.censored(_run(first=None), 15_000) == 15_000
    assert peers_table.score(_run(first=3_000), 15_000) == pytest.approx(0.8)
    assert peers_table.score(_run(first=None), 15_000) == -1.0  # below every tau of the profile


def test_the_horizon_is_the_smallest_budget_and_refuses_a_run_too_short_to_say(tmp_path):
    runs = [_run(decisions=30_000, first=None), _run(algo="rrcc", decisions=15_000, first=9_000, seed=1)]
    tasks = peers_table.groups(_files(tmp_path, runs))
    assert peers_table.horizons(tasks, {}) == {"arm8": 15_000}
    assert peers_table.horizons(tasks, {"arm8": 30_000}) == {"arm8": 30_000}  # the short run got there
    short = peers_table.groups(_files(tmp_path, [_run(decisions=10_000, first=None)]))
    with pytest.raises(ValueError, match=r"expected at most the budget of every run.*SAC seed 0 with 10,000"):
        peers_table.horizons(short, {"arm8": 15_000})


def test_an_rrcc_row_is_labelled_by_what_differs_from_the_defaults_of_its_joints_and_budget():
    def rrcc(agent: AgentConfig, components=(16, 16), decisions=30_000) -> dict:
        return _run(algo="rrcc", decisions=decisions, agent=agent.to_dict(), components=list(components))

    ruled = AgentConfig().for_components(16, 16).for_budget(30_000)
    assert ruled.state_features == 566 and ruled.sweeps == 60 and ruled.trace_decay == 0.9
    assert peers_table._label(rrcc(ruled)) == "rrcc, defaults"
    pinned = AgentConfig(state_features=200, action_features=200, sweeps=40, trace_decay=0.0)
    label = peers_table._label(rrcc(pinned.for_components(16, 16).for_budget(30_000)))
    assert label == "rrcc, state_features 200, action_features 200, sweeps 40, trace_decay 0.0"
    explicit_span = AgentConfig(anneal_decisions=40_000).for_components(8, 8).for_budget(15_000)
    assert peers_table._label(rrcc(explicit_span, (8, 8), 15_000)) == "rrcc, anneal_decisions 40000"
    old = rrcc(AgentConfig().for_components(8, 8).for_budget(15_000), decisions=15_000)
    del old["components"]  # a record from before 24 December: the paper's T, K and no λ for every N
    assert peers_table._label(old) == "rrcc, defaults"
    assert peers_table._label(_run(algo="ppo")) == "PPO"


def test_the_speed_table_gives_each_peer_rrccs_median_over_its_own(tmp_path):
    rrcc = [_run(algo="rrcc", seed=s, speed=v) for s, v in enumerate([900.0, 1_000.0, 1_300.0])]
    sac = [_run(algo="sac", seed=9, speed=40.0)]
    ppo = [_run(algo="ppo", seed=s, speed=v) for s, v in enumerate([300.0, 500.0])]
    lines = peers_table.speed_table(_files(tmp_path, rrcc + sac, ppo))
    assert lines[2:] == [
        "| arm8 | rrcc | 3 | 1,000 (900-1,300) |  |",
        "| arm8 | SAC | 1 | 40 | 25.0x |",  # 1,000 / 40
        "| arm8 | PPO | 2 | 400 (300-500) | 2.5x |",  # 1,000 / median(300, 500)
    ]


def test_the_iqm_is_the_mean_of_the_middle_half_and_its_interval_repeats(tmp_path):
    pytest.importorskip("rliable")
    rng = np.random.default_rng(7)
    firsts = [int(v) for v in rng.integers(2_000, 15_000, size=16)] + [None] * 4
    rrcc = [_run(algo="rrcc", seed=s, first=f) for s, f in enumerate(firsts)]
    sac = [_run(seed=s, first=None) for s in range(5)]
    paths = _files(tmp_path, rrcc, sac)
    tasks = peers_table.groups(paths)
    table = peers_table.interval_table(tasks, peers_table.horizons(tasks, {}), reps=2_000)
    row = next(line for line in table if "| rrcc" in line).split(" | ")
    scores = np.sort([15_000.0 if f is None else float(f) for f in firsts])
    brute = scores[5:15].mean()  # 20 runs: drop the 5 lowest and the 5 highest
    point, bounds = row[4].split(" [")
    assert float(point.replace(",", "")) == pytest.approx(brute, abs=0.5)
    lo, hi = (float(b.replace(",", "")) for b in bounds.rstrip("]").split(", "))
    assert scores[0] <= lo <= brute <= hi <= scores[-1]
    assert row[5] == "16/20"
    assert next(line for line in table if "| SAC" in line).split(" | ")[4] == "15,000 [15,000, 15,000]"
    again = peers_table.interval_table(tasks, peers_table.horizons(tasks, {}), reps=2_000)
    assert again == table  # seeded: the same records give the same bounds
