"""Runs recorded before the redesign: the same command must give the same run, bit for bit.

``data/reference_curves.json`` holds, per run, the options, the learning curve,
the episode ends, the goals and the first goal of short runs made by the code
as it stood before the modules were rebuilt (commit 0824568). A refactor that
changes any decision, any random draw or any floating-point sum shows up here.
"""

import csv
import json
from pathlib import Path

import pytest

from rrcc import cli

REFERENCE = json.loads((Path(__file__).parent / "data" / "reference_curves.json").read_text())
# The bundled task files' [agent] tables when the runs were recorded (they take rrcc's defaults now;
# docs/experiments/paper.toml states the same settings).
TASK_AGENT = {
    "arm3": {"sensitivity": 0.6, "sweeps": 15, "width_floor": 0.01, "grid_state_cells": 6, "grid_action_cells": 6},
    "arm8": {"sensitivity": 0.3, "sweeps": 40, "width_floor": 0.01, "grid_state_cells": 2, "grid_action_cells": 2},
    "rod_maze": {"sensitivity": 0.6, "sweeps": 15, "width_floor": 0.0, "grid_state_cells": 6, "grid_action_cells": 6},
}


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_run_equals_the_reference_made_before_the_redesign(tmp_path, name):
    ref = REFERENCE[name]
    opts = ref["options"]
    out = tmp_path / "run"
    argv = [
        "train",
        opts["task"],
        "--out",
        str(out),
        "--seeds",
        str(opts["seed"]),
        "--workers",
        "1",
        "--decisions",
        str(opts["decisions"]),
        "--window",
        str(opts["window"]),
        "--eval-episodes",
        str(opts["eval_episodes"]),
        "--checkpoint-every",
        str(opts["checkpoint_every"]),
        # the runs annealed T over their whole budget
        "--anneal-decisions",
        str(opts["decisions"]),
    ]
    argv[argv.index("--seeds") + 1] = f"{opts['seed']},"  # the seed itself, not a count
    common = {"state_features": 200, "action_features": 200, "width_samples": 200, "alpha": 0.2, "gamma": 0.9}
    common |= {"temperature": 0.4, "temperature_end": 0.1}
    for key, value in (common | TASK_AGENT[opts["task"]] | opts["agent"]).items():
        argv += [f"--{key.replace('_', '-')}", str(value)]
    if opts["motion"]:
        argv += ["--motion", opts["motion"]]
    assert cli.main(argv) == 0
    seed_dir = out / f"seed_{opts['seed']}"
    with open(seed_dir / "curve.csv") as fh:
        curve = [float(row[1]) for row in list(csv.reader(fh))[1:]]
    with open(seed_dir / "episodes.csv") as fh:
        ends = [int(row[0]) for row in list(csv.reader(fh))[1:]]
    result = json.loads((seed_dir / "result.json").read_text())
    assert curve == ref["curve"]
    assert ends == ref["episode_ends"]
    assert (result["goals"], result["first_goal"]) == (ref["goals"], ref["first_goal"])
