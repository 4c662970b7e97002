"""The anneal of T follows the run's budget: the span is ``--decisions`` unless a task file, a
preset or a flag sets ``anneal_decisions``; a run resumed with a larger budget keeps the
schedule it started with. Checked against runs whose span is given explicitly."""

import json
from pathlib import Path

import pytest

from rrcc import cli, config, resources
from rrcc.runs import sweep
from rrcc.runs.checkpoint import open_checkpoint

SMALL = ["--window", "50", "--eval-episodes", "1", "--eval-cap", "5", "--workers", "1"]
SMALL += ["--sweeps", "5", "--width-samples", "20", "--checkpoint-every", "100"]


def _train(out: Path, *args: str, task: str = "rod_maze") -> dict:
    """Train seed 0 of ``task`` into ``out``; its settings.json record."""
    assert cli.main(["train", task, "--out", str(out), *SMALL, *args]) == 0
    return json.loads((out / "settings.json").read_text())


def _result(out: Path) -> dict:
    return json.loads((out / "seed_0" / "result.json").read_text())


def test_an_unset_span_is_the_budget_and_a_set_one_stays():
    unset = config.AgentConfig()
    assert unset.anneal_decisions is None
    assert unset.for_budget(15_000).anneal_decisions == 15_000
    assert config.AgentConfig(anneal_decisions=40_000).for_budget(15_000).anneal_decisions == 40_000
    paper = config.from_mapping(config.PRESETS["paper"])
    assert paper.for_budget(15_000) == paper  # anneal_decisions = 0: T constant, whatever the budget


def test_temperature_is_linear_over_the_budget_then_constant():
    """T(d) = T0 + min(d / D, 1) (T1 - T0), D the budget; D = 40,000 where no budget is known."""
    t0, t1 = 0.4, 0.1
    run = config.AgentConfig(temperature=t0, temperature_end=t1).for_budget(15_000)
    for d in (0, 1, 7_500, 14_999, 15_000, 15_001, 10**6):
        assert run.temperature_at(d) == pytest.approx(t0 + min(d / 15_000, 1.0) * (t1 - t0), abs=1e-15)
    unbudgeted = config.AgentConfig(temperature=t0, temperature_end=t1)
    assert unbudgeted.anneal_span == config.UNBUDGETED_ANNEAL_DECISIONS == 40_000
    assert unbudgeted.temperature_at(20_000) == pytest.approx(0.25)
    assert config.AgentConfig(temperature_end=None).temperature_at(10**6) == 0.4


def test_the_anneal_spans_the_budget_and_learns_as_the_same_span_set_explicitly(tmp_path):
    """`rrcc train --decisions 300` anneals over 300: the same curve and greedy path as
    `--anneal-decisions 300`, and another curve than the old 40,000 span."""
    record = _train(tmp_path / "budget", "--decisions", "300")
    assert record["agent"]["anneal_decisions"] == 300
    explicit = _train(tmp_path / "explicit", "--decisions", "300", "--anneal-decisions", "300")
    assert explicit["agent"] == record["agent"]
    assert _result(tmp_path / "budget")["curve"] == _result(tmp_path / "explicit")["curve"]
    _, agent, _ = open_checkpoint(tmp_path / "budget" / "seed_0" / "checkpoint.npz")
    assert agent.config.anneal_decisions == 300
    assert agent.config.temperature_at(300) == pytest.approx(agent.config.temperature_end, abs=1e-15)
    assert _result(tmp_path / "budget")["goals"] > 0  # goals met: from there T decides what is chosen
    _train(tmp_path / "old", "--decisions", "300", "--anneal-decisions", "40000")
    assert _result(tmp_path / "old")["curve"] != _result(tmp_path / "budget")["curve"]


def test_a_flag_wins_over_the_budget(tmp_path):
    record = _train(tmp_path / "run", "--decisions", "200", "--anneal-decisions", "1000")
    assert record["agent"]["anneal_decisions"] == 1000


def test_a_task_file_and_a_preset_win_over_the_budget_and_a_flag_over_them(tmp_path):
    text = (resources.bundled_dir("tasks") / "rod_maze.toml").read_text()
    assert "\n[agent]" not in text  # the bundled task takes the defaults
    own = tmp_path / "own.toml"
    own.write_text(text + "\n[agent]\nanneal_decisions = 1000\n")
    assert _train(tmp_path / "own", "--decisions", "200", task=str(own))["agent"]["anneal_decisions"] == 1000
    flagged = _train(tmp_path / "flag", "--decisions", "200", "--anneal-decisions", "500", task=str(own))
    assert flagged["agent"]["anneal_decisions"] == 500
    paper = tmp_path / "paper.toml"
    paper.write_text(text + '\n[agent]\npreset = "paper"\n')
    record = _train(tmp_path / "paper", "--decisions", "200", task=str(paper))
    assert record["agent"]["anneal_decisions"] == 0 and record["agent"]["temperature_end"] is None


def test_resume_with_a_larger_budget_keeps_the_schedule_it_started_with(tmp_path, capsys):
    """150 decisions, resumed to 300: the anneal still spans 150 (T at its end from there on),
    exactly as a 300-decision run with `--anneal-decisions 150` from the start; the resume says so."""
    part = tmp_path / "part"
    assert _train(part, "--decisions", "150")["agent"]["anneal_decisions"] == 150
    capsys.readouterr()
    assert cli.main(["train", "rod_maze", "--out", str(part), "--resume", "--decisions", "300", "--workers", "1"]) == 0
    said = capsys.readouterr().err
    assert (
        "rrcc: note: --resume from 150 to 300 decisions: the anneal keeps its span of 150 decisions, so T stays "
        "at its end value 0.1 over the 150 added decisions (a run started with --decisions 300 anneals over all "
        "of them)" in said
    )
    record = json.loads((part / "settings.json").read_text())
    assert record["options"]["decisions"] == 300 and record["agent"]["anneal_decisions"] == 150
    _train(tmp_path / "whole", "--decisions", "300", "--anneal-decisions", "150")
    resumed, whole = _result(part), _result(tmp_path / "whole")
    assert resumed["decisions"] == 300
    for key in ("curve", "first_goal", "goals", "episodes", "greedy_path"):
        assert resumed[key] == whole[key], key


@pytest.mark.parametrize(
    ("span", "before", "after", "said"),
    [
        # T(d) = 0.4 - 0.3 min(d / span, 1): T(150) = 0.2875 and T(300) = 0.175 over 400, 0.25 at 150 over 300
        (400, 150, 300, "span of 400 decisions, so T goes on from 0.2875 to 0.175\n"),
        (200, 150, 300, "span of 200 decisions, so T goes on from 0.175 to 0.1 at decision 200 and stays there\n"),
        (100, 150, 300, "span of 100 decisions, so T stays at its end value 0.1 over the 150 added decisions\n"),
    ],
)
def test_resume_says_where_an_explicit_span_takes_t(tmp_path, capsys, span, before, after, said):
    """A span set by a flag: the note says where T goes over the added decisions (closed form above), and
    does not speak of the budget's rule; resumed to the same budget, it says nothing."""
    out = tmp_path / "run"
    _train(out, "--decisions", str(before), "--anneal-decisions", str(span))
    resume = ["train", "rod_maze", "--out", str(out), "--resume", "--workers", "1"]
    capsys.readouterr()
    assert cli.main([*resume, "--decisions", str(after)]) == 0
    note = [line for line in capsys.readouterr().err.splitlines() if line.startswith("rrcc: note: --resume")]
    assert note == [f"rrcc: note: --resume from {before} to {after} decisions: the anneal keeps its " + said.strip()]
    assert cli.main([*resume, "--decisions", str(after)]) == 0
    assert "rrcc: note: --resume" not in capsys.readouterr().err


def test_a_sweep_cell_anneals_over_its_own_budget(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        "[sweep]\ntask = 'rod_maze'\nseeds = 1\ndecisions = 300\n"
        "[[cells]]\nname = 'short'\n[[cells]]\nname = 'long'\ndecisions = 600\n"
        "[[cells]]\nname = 'set'\nanneal_decisions = 1000\n"
    )
    units = sweep.prepare(sweep.load(path), tmp_path / "out")
    spans = {Path(u.out).parent.name: json.loads((Path(u.out) / "settings.json").read_text()) for u in units}
    assert {name: r["agent"]["anneal_decisions"] for name, r in spans.items()} == {
        "short": 300,
        "long": 600,
        "set": 1000,
    }


def test_a_run_records_the_features_sweeps_and_traces_its_joints_give(tmp_path):
    """settings.json writes out what the rules of N give: the rod (3 joints) the paper's T = 200 and no traces,
    arm16 T = 566 and Watkins's Q(0.9); a flag still wins (SMALL sets K = 5 for both)."""
    rod = _train(tmp_path / "rod", "--decisions", "60")["agent"]
    assert (rod["state_features"], rod["action_features"], rod["sweeps"], rod["trace_decay"]) == (200, 200, 5, 0.0)
    arm = _train(tmp_path / "arm16", "--decisions", "60", task="arm16")["agent"]
    assert (arm["state_features"], arm["action_features"], arm["sweeps"], arm["trace_decay"]) == (566, 566, 5, 0.9)
    _, agent, _ = open_checkpoint(tmp_path / "arm16" / "seed_0" / "checkpoint.npz")
    assert agent.state_coding.n_features == 566 and agent.trace is not None


def test_a_resumed_run_keeps_the_features_it_started_with_under_other_defaults(tmp_path, monkeypatch):
    """A run started when T's rule gave 200 and resumed after it changed (here: to 50) goes on with 200,
    learning exactly as an unbroken run, where a fresh run takes the new rule."""
    part = tmp_path / "part"
    _train(part, "--decisions", "150")
    monkeypatch.setattr(config, "BASE_FEATURES", 50)
    assert cli.main(["train", "rod_maze", "--out", str(part), "--resume", "--decisions", "300", "--workers", "1"]) == 0
    assert json.loads((part / "settings.json").read_text())["agent"]["state_features"] == 200
    assert _train(tmp_path / "fresh", "--decisions", "60")["agent"]["state_features"] == 50
    monkeypatch.setattr(config, "BASE_FEATURES", 200)
    _train(tmp_path / "whole", "--decisions", "300", "--anneal-decisions", "150")
    for key in ("curve", "first_goal", "goals", "greedy_path"):
        assert _result(part)[key] == _result(tmp_path / "whole")[key], key
