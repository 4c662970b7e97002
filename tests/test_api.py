"""The Python API and the command line run the same experiment from the same task file."""

import csv
import json

import rrcc
from rrcc import cli
from rrcc.runs.loop import EnvironmentLoop

SETTINGS = {"sweeps": 5, "width_samples": 20}


def test_python_loop_equals_rrcc_train(tmp_path):
    """`rrcc train rod_maze` and `rrcc.Agent(rrcc.load("rod_maze"))` in an EnvironmentLoop: the
    same seed gives the same curve, annealing included (its span is the run's budget)."""
    out = tmp_path / "run"
    assert (
        cli.main(
            [
                "train",
                "rod_maze",
                "--out",
                str(out),
                "--seeds",
                "3,",
                "--decisions",
                "1500",
                "--window",
                "50",
                "--eval-episodes",
                "0",
                "--workers",
                "1",
                "--sweeps",
                "5",
                "--width-samples",
                "20",
            ]
        )
        == 0
    )
    with open(out / "seed_3" / "curve.csv") as fh:
        from_cli = [float(row[1]) for row in list(csv.reader(fh))[1:]]

    env = rrcc.load("rod_maze", seed=3)
    # rrcc train anneals over its budget (settings.json records the span); an agent made in Python
    # knows no budget, so it is given the same span.
    span = json.loads((out / "settings.json").read_text())["agent"]["anneal_decisions"]
    assert span == 1500 and env.task_spec.agent.anneal_decisions is None
    agent = rrcc.Agent(env, seed=3, anneal_decisions=span, **SETTINGS)
    state = EnvironmentLoop(env, agent, window=50, seed=3).run(1500)
    assert state.curve == from_cli
    assert sum(from_cli) > 0  # the runs compared did reach the goal
