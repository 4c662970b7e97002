"""Headless training through the CLI, in-process: outputs, determinism, resume, errors."""

import csv
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from rrcc import cli, resources
from rrcc.agent.actor import Agent
from rrcc.env.environment import DecisionEnvironment
from rrcc.runs import train
from rrcc.runs.checkpoint import open_checkpoint
from rrcc.runs.folder import agent_config, load_spec, write_settings
from rrcc.runs.loop import DecisionCollector, EnvironmentLoop, Evaluation
from rrcc.runs.options import RunOptions
from rrcc.view import plots

TINY = [
    "--decisions",
    "300",
    "--window",
    "50",
    "--eval-episodes",
    "2",
    "--eval-cap",
    "10",
    "--checkpoint-every",
    "100",
    "--workers",
    "1",
    "--sweeps",
    "5",
    "--width-samples",
    "20",
]


def _train(tmp_path: Path, name: str, *extra: str) -> Path:
    out = tmp_path / name
    assert cli.main(["train", "arm3", "--out", str(out), *TINY, *extra]) == 0
    return out


def _csv(path: Path) -> list[list[str]]:
    with open(path) as fh:
        return list(csv.reader(fh))


def test_tiny_run_writes_consistent_outputs(tmp_path, capsys):
    out = _train(tmp_path, "run", "--seeds", "2")
    summary = json.loads((out / "summary.json").read_text())
    settings = json.loads((out / "settings.json").read_text())
    assert settings["options"]["seeds"] == [0, 1]
    assert settings["agent"]["sweeps"] == 5  # the override, resolved over the task file's 15
    assert (out / "task.toml").read_bytes() == Path(settings["task_path"]).read_bytes()
    assert (out / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [s["seed"] for s in summary["seeds"]] == [0, 1]
    curves = []
    for record in summary["seeds"]:
        seed_dir = out / f"seed_{record['seed']}"
        rows = _csv(seed_dir / "curve.csv")
        assert rows[0] == ["decisions", "reward"]
        assert [int(r[0]) for r in rows[1:]] == [50, 100, 150, 200, 250, 300]
        curve = [float(r[1]) for r in rows[1:]]
        assert curve == record["curve"]
        assert sum(curve) == record["goals"]
        episodes = _csv(seed_dir / "episodes.csv")[1:]
        assert sum(1 for e in episodes if e[2] == "goal") == record["goals"]
        assert all(int(e[1]) >= 1 for e in episodes)
        assert (seed_dir / "checkpoint.npz").is_file() and not list(seed_dir.glob("*.tmp"))
        assert record["decisions_per_second"] > 0 and 0 < record["agent_share"] < 1
        curves.append(curve)
    assert np.allclose(summary["mean_curve"], np.mean(curves, axis=0))
    assert np.allclose(summary["std_curve"], np.std(curves, axis=0))
    printed = capsys.readouterr().out
    assert "seed 0:" in printed and "seed 1:" in printed
    description = tomllib.loads(Path(settings["task_path"]).read_text())["task"]["description"]
    assert summary["description"] == description and printed.startswith(f"{description} (random coding)")


def test_same_seed_same_result(tmp_path):
    a = json.loads((_train(tmp_path, "a") / "seed_0" / "result.json").read_text())
    b = json.loads((_train(tmp_path, "b") / "seed_0" / "result.json").read_text())
    for key in ("curve", "first_goal", "goals", "episodes", "greedy_path_length", "greedy_path"):
        assert a[key] == b[key]
    with (
        np.load(tmp_path / "a" / "seed_0" / "checkpoint.npz") as wa,
        np.load(tmp_path / "b" / "seed_0" / "checkpoint.npz") as wb,
    ):
        assert wa.files == wb.files
        for name in wa.files:
            if name == "loop_state":  # the same but for the time it took
                a, b = (json.loads(str(w[name])) for w in (wa, wb))
                for timing in ("seconds", "agent_seconds"):
                    del a[timing], b[timing]
                assert a == b
            else:
                assert np.array_equal(wa[name], wb[name]), name


def test_resume_equals_uninterrupted(tmp_path):
    """Ctrl-C (a real SIGINT, sent at the first checkpoint) stops the run after the
    decision in progress; --resume then gives the uninterrupted result."""
    whole = json.loads((_train(tmp_path, "whole") / "seed_0" / "result.json").read_text())
    part = tmp_path / "part"
    args = ["train", "arm3", "--out", str(part), *TINY]
    options = RunOptions(
        task="arm3",
        out=str(part),
        decisions=300,
        window=50,
        eval_episodes=2,
        eval_cap=10,
        checkpoint_every=100,
        agent={"sweeps": 5, "width_samples": 20},
    )
    spec = train._check(options, resume=False)
    part.mkdir()
    write_settings(options, spec)

    def interrupt(report):
        if report["done"] == 100:
            os.kill(os.getpid(), signal.SIGINT)

    assert train.train_seed(options, 0, progress=interrupt) == {"seed": 0, "interrupted": True, "decisions": 100}
    assert not (part / "seed_0" / "result.json").exists()
    assert cli.main([*args, "--resume"]) == 0
    resumed = json.loads((part / "seed_0" / "result.json").read_text())
    assert resumed["decisions"] == 300
    for key in ("curve", "first_goal", "goals", "episodes", "greedy_path"):
        assert resumed[key] == whole[key], key


def test_resume_adds_and_leaves_out_seeds(tmp_path, capsys):
    """--resume --seeds: a new seed trains as it would alone; a seed left out keeps its folder,
    stays the run's and continues when named again."""
    alone = json.loads((_train(tmp_path, "alone", "--seeds", "1,") / "seed_1" / "result.json").read_text())
    run = _train(tmp_path, "run", "--seeds", "0,")
    first = (run / "seed_0" / "result.json").read_bytes()
    assert cli.main(["train", "arm3", "--out", str(run), *TINY, "--seeds", "0,1", "--resume"]) == 0
    assert "seeds [1] are new to the run" in capsys.readouterr().err
    added = json.loads((run / "seed_1" / "result.json").read_text())
    for key in ("curve", "first_goal", "goals", "episodes", "greedy_path"):
        assert added[key] == alone[key], key
    assert (run / "seed_0" / "result.json").read_bytes() == first
    assert [s["seed"] for s in json.loads((run / "summary.json").read_text())["seeds"]] == [0, 1]

    assert cli.main(["train", "arm3", "--out", str(run), *TINY, "--seeds", "1,", "--resume"]) == 0
    assert "seeds [0] of the run" in capsys.readouterr().err
    assert [s["seed"] for s in json.loads((run / "summary.json").read_text())["seeds"]] == [1]
    assert (run / "seed_0" / "result.json").read_bytes() == first
    assert cli.main(["train", "arm3", "--out", str(run), *TINY, "--resume"]) == 0  # the last seeds named: [1]
    assert cli.main(["train", "arm3", "--out", str(run), *TINY, "--seeds", "0,1", "--resume"]) == 0
    assert [s["seed"] for s in json.loads((run / "summary.json").read_text())["seeds"]] == [0, 1]


@pytest.mark.slow
def test_ctrl_c_checkpoints_and_resume_matches(tmp_path):
    """A real SIGINT to a real `rrcc train` process, then --resume."""
    common = [
        "--decisions",
        "20000",
        "--window",
        "100",
        "--eval-episodes",
        "1",
        "--workers",
        "1",
        "--checkpoint-every",
        "1000000",
    ]
    whole = tmp_path / "whole"
    assert cli.main(["train", "arm3", "--out", str(whole), *common]) == 0
    part = tmp_path / "part"
    env = {**os.environ, "PYTHONPATH": str(Path(cli.__file__).parents[1])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "rrcc.cli", "train", "arm3", "--out", str(part), *common],
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    first = proc.stderr.readline()  # the first progress line: training is under way
    assert first.startswith("seed 0: "), first
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "--resume" in err
    with np.load(part / "seed_0" / "checkpoint.npz") as data:
        done = json.loads(str(data["loop_meta"]))["done"]
    assert 0 < done < 20000
    assert cli.main(["train", "arm3", "--out", str(part), *common, "--resume"]) == 0
    a = json.loads((whole / "seed_0" / "result.json").read_text())
    b = json.loads((part / "seed_0" / "result.json").read_text())
    for key in ("curve", "goals", "episodes", "greedy_path"):
        assert a[key] == b[key], key


def test_parallel_workers_match_serial(tmp_path):
    serial = _train(tmp_path, "serial", "--seeds", "0,1")
    args = ["train", "arm3", "--out", str(tmp_path / "parallel"), *TINY, "--seeds", "0,1"]
    args[args.index("--workers") + 1] = "2"
    assert cli.main(args) == 0
    a = json.loads((serial / "summary.json").read_text())
    b = json.loads((tmp_path / "parallel" / "summary.json").read_text())
    assert [s["curve"] for s in a["seeds"]] == [s["curve"] for s in b["seeds"]]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--seeds", "abc"], "--seeds"),
        (["--seeds", "0"], "--seeds"),
        (["--alpha", "-1"], "alpha"),
        (["--coding", "hexagons"], "hexagons"),
        (["--sweeps", "2.5"], "sweeps"),
        (["--decisions", "0"], "--decisions"),
        (["--workers", "0"], "--workers"),
        (["--selection", "flat", "--flat-limit", "10"], "flat_limit"),
    ],
)
def test_bad_option_values_are_named(tmp_path, capsys, args, message):
    assert cli.main(["train", "arm3", "--out", str(tmp_path / "x"), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "error" in err
    assert not (tmp_path / "x").exists()  # nothing written: a corrected run can use the folder


def test_unknown_task_and_occupied_folder(tmp_path, capsys):
    assert cli.main(["train", "no_such_task", "--out", str(tmp_path / "y")]) == 2
    assert "no_such_task" in capsys.readouterr().err
    out = _train(tmp_path, "done")
    before = (out / "summary.json").read_bytes()
    assert cli.main(["train", "arm3", "--out", str(out), *TINY]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (out / "summary.json").read_bytes() == before  # nothing already written is lost
    assert cli.main(["train", "arm3", "--out", str(out), *TINY, "--resume", "--alpha", "0.5"]) == 2
    assert "--agent" in capsys.readouterr().err


def test_eval_plot_q_and_compare(tmp_path, capsys):
    out = _train(tmp_path, "run")
    assert cli.main(["eval", str(out), "--cap", "5"]) == 0
    printed = capsys.readouterr().out
    assert "path length:" in printed and "joint_1=" in printed
    assert cli.main(["plot-q", str(out), "--dims", "1", "3", "--out", str(tmp_path / "q.png")]) == 0
    assert (tmp_path / "q.png").read_bytes()[:4] == b"\x89PNG"
    assert cli.main(["plot-q", str(out), "--dims", "1", "9"]) == 2
    assert cli.main(["compare", str(out), str(out), "--out", str(tmp_path / "c.png")]) == 0
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"


def test_q_grid_matches_q_value(tmp_path):
    """plot-q's grid is Q itself, component by component (checked pointwise)."""
    out = _train(tmp_path, "run")
    spec, agent, _ = open_checkpoint(str(out))
    state = spec.initial_qpos[spec.state_qpos]
    greedy = agent.act(state, temperature=0.0).action
    values, (ci, cj) = plots.q_grid(agent, spec, state, (0, 2), base=greedy)
    assert values.shape == (spec.action.cells[0], spec.action.cells[2])
    cells = np.zeros((spec.action.cells[0], spec.action.ndim), int)
    cells[:, 0] = np.arange(spec.action.cells[0])
    np.testing.assert_allclose(ci, spec.action.centre_of(cells)[:, 0], rtol=0, atol=1e-15)
    for a, b in ((0, 0), (3, 7), (9, 1)):
        action = greedy.copy()
        action[0], action[2] = ci[a], cj[b]
        assert values[a, b] == agent.q_value(state, action)


def test_what_loading_the_task_says_is_said_once_whatever_the_workers(tmp_path):
    # The Jaco has no position actuators: dynamic motion adds servos and loading says so.
    for workers in ("1", "2"):
        out = tmp_path / workers
        args = ["jaco", "--motion", "dynamic", "--decisions", "20", "--window", "10", "--seeds", "2"]
        ran = subprocess.run(
            [sys.executable, "-m", "rrcc", "train", *args, "--workers", workers, "--eval-episodes", "1", "--out", out],
            capture_output=True,
            text=True,
        )
        assert ran.returncode == 0, ran.stderr
        assert ran.stderr.count("added position servos") == 1, ran.stderr
        for seed in (0, 1):  # the end-of-training evaluation says how far it is
            assert f"seed {seed}: evaluated 1/2 rollouts" in ran.stderr
            assert f"seed {seed}: evaluated 2/2 rollouts" in ran.stderr


def test_run_options_validate():
    with pytest.raises(ValueError, match="--window"):
        RunOptions(task="arm3", out="x", window=0)
    with pytest.raises(ValueError, match="--motion"):
        RunOptions(task="arm3", out="x", motion="teleport")


def test_resume_takes_the_run_settings(tmp_path, capsys):
    """`--resume` alone continues with the options the run was started with; a larger
    --decisions extends it (T constant here: an annealed run keeps its schedule) to the
    result of a run that long from the start."""
    constant = ["--temperature-end", "none"]
    whole = json.loads((_train(tmp_path, "whole", *constant) / "seed_0" / "result.json").read_text())
    part = tmp_path / "part"
    args = ["train", "arm3", "--out", str(part), *TINY, *constant]
    args[args.index("--decisions") + 1] = "150"
    assert cli.main(args) == 0
    assert cli.main(["train", "arm3", "--out", str(part), "--resume", "--decisions", "300", "--workers", "1"]) == 0
    resumed = json.loads((part / "seed_0" / "result.json").read_text())
    assert resumed["curve"] == whole["curve"] and resumed["greedy_path"] == whole["greedy_path"]
    assert cli.main(["train", "arm4", "--out", str(part), "--resume"]) == 2
    assert "arm3" in capsys.readouterr().err


def test_resume_refuses_a_changed_task_file(tmp_path, capsys):
    from rrcc import resources

    task = tmp_path / "mine.toml"
    text = (resources.bundled_dir("tasks") / "arm3.toml").read_text()
    task.write_text(text)
    out = tmp_path / "run"
    assert cli.main(["train", str(task), "--out", str(out), *TINY]) == 0
    changed = text.replace("backoff = 0.1", "backoff = 0.2")
    assert changed != text
    task.write_text(changed)
    assert cli.main(["train", str(task), "--out", str(out), "--resume", "--decisions", "600"]) == 2
    assert "has changed" in capsys.readouterr().err


def test_a_task_file_given_by_relative_path_is_found_from_elsewhere(tmp_path, monkeypatch, capsys):
    from rrcc import resources

    (tmp_path / "mine.toml").write_text((resources.bundled_dir("tasks") / "arm3.toml").read_text())
    monkeypatch.chdir(tmp_path)
    assert cli.main(["train", "mine.toml", "--out", "run", *TINY]) == 0
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert cli.main(["eval", str(tmp_path / "run"), "--cap", "3"]) == 0
    assert "path length:" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, message",
    [
        (["--seeds", "99999999999"], "option --seeds: option 'seeds': expected a count from 1 to 10,000"),
        (["--seeds=-1,2"], "option --seeds: expected integers from 0 to 2^32 - 1, found -1"),
        (["--seeds", "4294967296,"], "option --seeds: expected integers from 0 to 2^32 - 1, found 4294967296"),
        (["--window", "500"], "option --window: expected at most --decisions (300)"),
        (["--alpha", "inf"], "agent setting 'alpha': expected a number in (0, 2]"),
        (["--temperature", "inf"], "agent setting 'temperature': expected a finite number >= 0, found inf"),
        (["--eval-temperature", "inf"], "option --eval-temperature: expected a finite number >= 0, found inf"),
        (["--width-floor", "inf"], "agent setting 'width_floor': expected a finite number >= 0, found inf"),
    ],
)
def test_hostile_option_values_are_named(tmp_path, capsys, args, message):
    assert cli.main(["train", "arm3", "--out", str(tmp_path / "x"), *TINY, *args]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not (tmp_path / "x").exists()


def test_an_out_that_is_a_file_is_named(tmp_path, capsys):
    file = tmp_path / "notes.txt"
    file.write_text("mine")
    assert cli.main(["train", "arm3", "--out", str(file), *TINY]) == 2
    assert f"option --out: {file} is a file" in capsys.readouterr().err
    assert cli.main(["train", "arm3", "--out", str(file / "run"), *TINY]) == 2
    assert f"option --out: {file} is a file" in capsys.readouterr().err
    assert file.read_text() == "mine"


@pytest.mark.parametrize(
    "argv, message",
    [
        (["demo", "arm3", "--decisions", "-1"], "option --decisions: expected an integer >= 1, found -1"),
        (["eval", "RUN", "--cap", "0"], "option --cap: expected an integer >= 1, found 0"),
        (["eval", "RUN", "--temperature", "inf"], "option --temperature: expected a finite number >= 0"),
        (["plot-path", "RUN", "--cap", "0"], "option --cap: expected an integer >= 1, found 0"),
    ],
)
def test_bad_flags_of_other_commands_are_named(tmp_path, capsys, argv, message):
    argv = [str(tmp_path) if a == "RUN" else a for a in argv]
    assert cli.main(argv) == 2
    assert message in capsys.readouterr().err


def test_eval_of_a_checkpoint_outside_a_run_folder_says_so(tmp_path, capsys):
    out = _train(tmp_path, "run")
    loose = tmp_path / "loose" / "checkpoint.npz"
    loose.parent.mkdir()
    loose.write_bytes((out / "seed_0" / "checkpoint.npz").read_bytes())
    assert cli.main(["eval", str(loose)]) == 2
    err = capsys.readouterr().err
    assert f"{loose}: no settings.json in {tmp_path}: expected a checkpoint inside a run folder" in err
    assert "--resume" not in err


def test_a_run_folder_named_like_a_bundled_task_does_not_shadow_it(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["train", "arm3", "--out", "arm3", *TINY]) == 0
    assert cli.main(["train", "arm3", "--out", "arm3", *TINY, "--resume", "--decisions", "400"]) == 0
    assert json.loads((tmp_path / "arm3" / "seed_0" / "result.json").read_text())["decisions"] == 400
    assert cli.main(["eval", "arm3", "--cap", "2"]) == 0


def test_resume_writes_the_folder_given_and_never_shrinks_a_run(tmp_path, capsys):
    a = _train(tmp_path, "a")
    b = tmp_path / "b"
    shutil.copytree(a, b)
    before = {p: p.read_bytes() for p in a.rglob("*") if p.is_file()}
    assert cli.main(["train", "arm3", "--out", str(b), "--resume", "--decisions", "400", "--workers", "1"]) == 0
    assert f"written to {b}/" in capsys.readouterr().out
    assert {p: p.read_bytes() for p in a.rglob("*") if p.is_file()} == before  # the copied-from run untouched
    assert json.loads((b / "seed_0" / "result.json").read_text())["decisions"] == 400
    assert json.loads((b / "settings.json").read_text())["options"]["out"] == str(b)
    assert cli.main(["train", "arm3", "--out", str(b), "--resume", "--decisions", "200", "--workers", "1"]) == 2
    assert "option --decisions 200 is less than the run's 400" in capsys.readouterr().err
    assert json.loads((b / "summary.json").read_text())["decisions"] == 400


def test_a_diverging_q_is_an_error_naming_the_decision_and_never_a_checkpoint(tmp_path, capsys):
    """A goal box over all of y >= 0.2 gives rewards at once; a literal update
    with alpha 1e300 then overflows Q within a few decisions."""
    task = tmp_path / "easy.toml"
    text = (resources.bundled_dir("tasks") / "arm3.toml").read_text()
    task.write_text(text.replace("low = [0.3, 0.8]\nhigh = [0.5, 0.9]", "low = [-2.0, 0.2]\nhigh = [2.0, 2.0]"))
    out = tmp_path / "run"
    code = cli.main(["train", str(task), "--out", str(out), *TINY, "--update", "literal", "--alpha", "1e300"])
    err = capsys.readouterr().err
    assert code == 1, err
    match = re.search(r"seed 0: Q is not finite at decision (\d+)", err)
    assert match and "Traceback" not in err, err
    assert int(match.group(1)) < 100  # before the first checkpoint
    assert not (out / "seed_0" / "checkpoint.npz").exists()


def _rollout_in_a_new_environment(agent, spec, *, temperature: float, cap: int, seed: int) -> dict:
    """An evaluation rollout computed without the loop: a new environment of ``seed``, and
    ``agent.act`` and ``env.step`` by hand, to the goal, the time limit, a greedy revisit or the cap."""
    env = DecisionEnvironment(spec, seed=seed)
    timestep = env.reset()
    path, seen = [], {env.physics.data.qpos.tobytes()}
    for i in range(cap):
        choice = agent.act(timestep.observation["position"], temperature=temperature)
        timestep = env.step(choice.action)
        outcome = env.last_decision.outcome
        path.append(
            {
                "targets": choice.action.tolist(),
                "outcome": outcome,
                "tip": timestep.observation["tip"].tolist(),
                "q": float(choice.q),
            }
        )
        if outcome == "goal":
            return {"reached": True, "length": i + 1, "path": path}
        if timestep.last():
            break
        key = env.physics.data.qpos.tobytes()
        if temperature == 0.0 and key in seen:
            break
        seen.add(key)
    return {"reached": False, "length": None, "path": path}


def test_evaluation_on_one_environment_gives_the_rollouts_of_new_environments(tmp_path):
    """A jittered start, a goal some rollouts reach and a time limit (4 decisions) below the cap:
    the loop's rollouts, one environment reset between them, are those of a new environment
    each, and consume the agent's random stream alike."""
    text = (resources.bundled_dir("tasks") / "arm3.toml").read_text()
    for old, new in (
        ("low = [0.3, 0.8]\nhigh = [0.5, 0.9]", "low = [-1.5, 0.45]\nhigh = [1.5, 2.0]"),
        ("max_decisions = 500", "max_decisions = 4"),
        ("qpos = { joint_1 = -2.356194490192345 }", "qpos = { joint_1 = -2.356194490192345 }\njitter = 0.05"),
        ('model = "arm3.xml"', f'model = "{resources.bundled_dir("models") / "arm3.xml"}"'),
    ):
        assert old in text
        text = text.replace(old, new)
    (tmp_path / "jittered.toml").write_text(text)
    options = RunOptions(task=str(tmp_path / "jittered.toml"), agent={"sweeps": 5, "width_samples": 20})
    spec = load_spec(options)
    agent = Agent.from_spaces(spec.state, spec.action, agent_config(spec, options), 0)
    EnvironmentLoop(DecisionEnvironment(spec, seed=3), agent, seed=3).run(300)
    agent.save(tmp_path / "agent.npz")
    mine, theirs = Agent.load(tmp_path / "agent.npz"), Agent.load(tmp_path / "agent.npz")
    evaluation = Evaluation(mine, spec, seed=3)
    asked = [(t, 6) for t in (0.0, 0.0, 0.5, 0.5, 2.0, 2.0, 2.0, 2.0)] + [(2.0, 2)] * 3
    collector = DecisionCollector()
    got = [
        evaluation.rollout(temperature=t, cap=c, logger=collector if i == 0 else None) for i, (t, c) in enumerate(asked)
    ]
    expected = [_rollout_in_a_new_environment(theirs, spec, temperature=t, cap=c, seed=3) for t, c in asked]
    assert got == expected
    assert {r["reached"] for r in got} == {True, False} and any(len(r["path"]) == 4 and not r["reached"] for r in got)
    assert [d.outcome for d in collector.decisions] == [step["outcome"] for step in got[0]["path"]]
