"""Sweeps: the sweep file and its errors, units as ordinary run folders, resume, results,
and the same bytes from the local pool and from a real Ray cluster (started here, on this
machine, once for the module), a Ray worker killed by PID included."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rrcc import cli, resources
from rrcc.runs import executors
from rrcc.runs import sweep as sweeps

TINY = """
[sweep]
description = "two codings of the rod, two seeds"
task = "rod_maze"
seeds = 2
decisions = 1000
window = 100
checkpoint_every = 200
eval_episodes = 2
eval_cap = 10
sweeps = 5
width_samples = 20
state_features = 50
action_features = 50

[axes]
coding = ["random", "grid"]
"""
TIMING = ("decisions_per_second", "agent_share", "wall_seconds")


def _file(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _unit_files(out: Path) -> dict[str, object]:
    """Everything a sweep's units computed, timing aside: per unit its curve and episodes
    (bytes), its result record and its agent's arrays."""
    found: dict[str, object] = {}
    for result in sorted(out.glob("*/seed_*/seed_*/result.json")):
        seed_dir = result.parent
        key = str(seed_dir.relative_to(out))
        record = json.loads(result.read_text())
        found[key + "/result"] = {k: v for k, v in record.items() if k not in TIMING}
        found[key + "/curve.csv"] = (seed_dir / "curve.csv").read_bytes()
        found[key + "/episodes.csv"] = (seed_dir / "episodes.csv").read_bytes()
        with np.load(seed_dir / "checkpoint.npz") as weights:
            found[key + "/checkpoint"] = {
                name: weights[name].tobytes() for name in weights.files if name != "loop_state"
            }
            loop_state = json.loads(str(weights["loop_state"]))  # the loop's counters, and its timing
            found[key + "/loop_state"] = {k: v for k, v in loop_state.items() if k not in ("seconds", "agent_seconds")}
    return found


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The tiny sweep run once on the local pool (2 workers): (its folder, its outcome, the reports)."""
    tmp = tmp_path_factory.mktemp("local")
    reports = []
    sweep = sweeps.load(_file(tmp, TINY))
    outcome = sweeps.run(sweep, tmp / "out", executors.LocalPool(2), progress=lambda r, s: reports.append(r))
    return tmp / "out", outcome, reports


# --- the sweep file -----------------------------------------------------------------


def test_cells_are_each_variant_crossed_with_the_axes(tmp_path):
    path = _file(
        tmp_path,
        """
[sweep]
task = "arm3"
seeds = [3, 7]
decisions = 500
alpha = 0.1
[axes]
coding = ["random", "grid"]
temperature_end = [0.1, 0.2]
[[cells]]
name = "short"
decisions = 300
[[cells]]
name = "rod"
task = "rod_maze"
seeds = 1
motion = "dynamic"
""",
    )
    sweep = sweeps.load(path)
    expected = [(v, c, t) for v in ("short", "rod") for c in ("random", "grid") for t in (0.1, 0.2)]
    assert [c.name for c in sweep.cells] == [f"{v},coding={c},temperature_end={t:g}" for v, c, t in expected]
    assert sweep.varied == ("coding", "temperature_end", "decisions", "task", "seeds", "motion")
    short, rod = sweep.cells[0], sweep.cells[-1]
    assert short.seeds == (3, 7) and rod.seeds == (0,)
    units = short.units(tmp_path / "out")
    assert [u.seeds for u in units] == [(3,), (7,)]
    assert units[1].folder == tmp_path / "out" / short.name / "seed_7"
    assert units[0].decisions == 300 and units[0].agent == {"alpha": 0.1, "coding": "random", "temperature_end": 0.1}
    assert rod.options(tmp_path).task == "rod_maze" and rod.options(tmp_path).motion == "dynamic"
    assert rod.options(tmp_path).decisions == 500  # [sweep]'s, not overridden by this cell
    values = sweeps.cell_values(sweep, rod)
    assert values["task"] == "rod_maze" and values["motion"] == "dynamic" and values["decisions"] == 500
    assert sweeps.cell_values(sweep, short)["task"] == "arm3"


def test_a_task_file_is_found_beside_the_sweep_file(tmp_path):
    (tmp_path / "tasks").mkdir()
    (tmp_path / "tasks" / "mine.toml").write_bytes(resources.task_path("arm3").read_bytes())
    sweep = sweeps.load(_file(tmp_path, '[sweep]\ntask = "tasks/mine.toml"\n'))
    assert sweep.cells[0].settings["task"] == str((tmp_path / "tasks" / "mine.toml").resolve())
    assert [c.name for c in sweep.cells] == ["base"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("[sweeps]\ntask = 'arm3'\n", "unknown table or key 'sweeps'"),
        ("[sweep]\ntask = 'arm3'\nalpah = 0.1\n", "[sweep]: unknown key 'alpah' (value 0.1)"),
        ("[sweep]\ntask = 'arm3'\nalpha = 'big'\n", "[sweep]: agent setting 'alpha': expected a number, found 'big'"),
        (
            "[sweep]\ntask = 'arm3'\n[axes]\nalpha = 0.1\n",
            "[axes] alpha: expected a non-empty list of values, found 0.1",
        ),
        ("[sweep]\ntask = 'arm3'\n[axes]\nalpha = [0.1, 0.1]\n", "[axes] alpha: expected distinct values"),
        ("[sweep]\ntask = 'arm3'\n[axes]\nseeds = [1, 2]\n", "seeds is not an axis"),
        (
            "[sweep]\ntask = 'arm3'\n[axes]\nwindow = [50, 'x']\n",
            "[axes] window: run option 'window': expected an integer",
        ),
        ("[sweep]\ntask = 'arm3'\nseeds = 0\n", "seeds: expected a count >= 1 or a list of distinct seeds"),
        ("[sweep]\ntask = 'arm3'\ncoding = 'grid'\n[axes]\ncoding = ['random']\n", "'coding' is both in [sweep] and"),
        ("[[cells]]\nname = 'a'\ntask = 'arm3'\n[[cells]]\nname = 'a'\ntask = 'arm4'\n", "name 'a': two cells"),
        ("[[cells]]\nname = 'a/b'\ntask = 'arm3'\n", "[[cells]] number 1: name: expected a folder name"),
        (
            "[[cells]]\nname = 'a'\ncoding = 'grid'\ntask = 'arm3'\n[axes]\ncoding = ['random']\n",
            "cell 'a' sets 'coding', which is also an axis",
        ),
        ("[sweep]\nalpha = 0.1\n", "cell 'base': no task"),
        ("[sweep]\ntask = 'arm99'\n", "task: unknown task 'arm99'; bundled: arm16, arm3"),
        ("[sweep]\ntask = 'nowhere/mine.toml'\n", "task: no task file 'nowhere/mine.toml'"),
        (
            "[sweep]\ntask = 'arm3'\n[axes]\ntemperature_end = [0.1]\nanneal_decisions = [0, 100]\n",
            "cell 'temperature_end=0.1,anneal_decisions=0': agent setting 'temperature_end' (0.1) "
            "needs a positive 'anneal_decisions'",
        ),
        ("[sweep]\ntask = 'arm3'\ndecisions = 0\n", "cell 'base': option --decisions: expected an integer >= 1"),
        ("[sweep]\ntask = 'arm3'\nout = 'x'\n", "unknown key 'out'"),
        ("[sweep\n", "not valid TOML"),
        ("[sweep]\ntask = 'arm3'\ndecisions = " + "9" * 5000 + "\n", "a number beyond what Python reads"),
    ],
)
def test_bad_sweep_files_are_named_errors(tmp_path, text, message):
    path = _file(tmp_path, text)
    with pytest.raises(sweeps.SweepFileError) as err:
        sweeps.load(path)
    assert str(err.value).startswith(str(path)) and message in str(err.value)


def test_a_sweep_file_not_in_utf8_is_named_as_a_task_file_is(tmp_path, capsys):
    path = tmp_path / "sweep.toml"
    path.write_bytes(b"[sweep]\ntask = '\xff\xfe'\n")
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{path}: not UTF-8 text, as a TOML file must be ('utf-8' codec can't decode byte 0xff" in err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_cli_reports_a_bad_sweep_file_without_a_traceback(tmp_path, capsys):
    path = _file(tmp_path, "[sweep]\ntask = 'arm3'\n[axes]\nrule = ['q', 'td']\n")
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "rrcc sweep: error:" in err and "agent setting 'rule': expected one of ['q', 'sarsa'], found 'td'" in err
    assert not (tmp_path / "out").exists()


# --- a sweep on the local pool -------------------------------------------------------


def test_units_are_ordinary_run_folders_and_results_are_their_figures(local_sweep, capsys):
    out, outcome, reports = local_sweep
    assert outcome["ran"] == 4 and outcome["skipped"] == 0 and outcome["interrupted"] == []
    assert sorted(r["unit"] for r in reports if r["event"] == "end") == sorted(
        str(out / c / f"seed_{s}") for c in ("coding=random", "coding=grid") for s in (0, 1)
    )
    with open(out / sweeps.RESULTS_CSV) as fh:
        rows = list(csv.DictReader(fh))
    assert [r["cell"] for r in rows] == ["coding=random", "coding=grid"]
    for r in rows:
        finals, lengths = [], []
        for seed in (0, 1):
            unit = out / r["cell"] / f"seed_{seed}"
            settings = json.loads((unit / "settings.json").read_text())
            assert settings["options"]["seeds"] == [seed] and settings["agent"]["coding"] == r["coding"]
            with open(unit / f"seed_{seed}" / "curve.csv") as fh:
                finals.append(float(list(csv.reader(fh))[-1][1]))
            lengths.append(json.loads((unit / f"seed_{seed}" / "result.json").read_text())["greedy_path_length"])
        assert float(r["reward_100_mean"]) == pytest.approx(np.mean(finals))
        assert float(r["reward_100_sd"]) == pytest.approx(np.std(finals))
        assert int(r["greedy_reached"]) == sum(v is not None for v in lengths) and r["seeds"] == "2"
        assert float(r["decisions_per_second"]) > 0
    assert "| coding=grid | rod_maze | grid |" in (out / sweeps.RESULTS_MD).read_text()
    # The ordinary commands read a unit and a cell as they read any run.
    assert cli.main(["eval", str(out / "coding=random" / "seed_1"), "--cap", "5"]) == 0
    png = out.parent / "compare.png"
    assert (
        cli.main(["compare", str(out / "coding=random"), str(out / "coding=grid" / "seed_0"), "--out", str(png)]) == 0
    )
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert json.loads((out / "coding=grid" / "summary.json").read_text())["coding"] == "grid"
    capsys.readouterr()


def test_running_a_finished_sweep_again_does_no_work(local_sweep, tmp_path):
    out, _, _ = local_sweep
    before = {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.rglob("*") if p.is_file()}
    reports = []
    outcome = sweeps.run(
        sweeps.load(out.parent / "sweep.toml"), out, _Refuse(), progress=lambda r, s: reports.append(r)
    )
    assert outcome["ran"] == 0 and outcome["skipped"] == 4 and reports == []
    after = {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.rglob("*") if p.is_file()}
    changed = {p.name for p in after if after[p] != before.get(p)}
    assert changed <= {"sweep.json", "sweep.toml", "results.csv", "results.md"}  # rewritten, the same bytes
    assert all(after[p][1] == before[p][1] for p in after)


class _Refuse:
    """An executor that fails if it is asked to run anything."""

    def run(self, units, report):
        raise AssertionError(f"asked to run {len(units)} units")


def test_a_changed_unit_is_refused_by_name(local_sweep, tmp_path):
    out, _, _ = local_sweep
    changed = _file(tmp_path, TINY.replace("window = 100", "window = 50"))
    with pytest.raises(ValueError, match=r"option --window was 100 in .*coding=random/seed_0/settings.json, found 50"):
        sweeps.run(sweeps.load(changed), out, _Refuse())


def test_sweep_plot_draws_a_metric_over_an_axis(local_sweep, tmp_path, capsys):
    out, _, _ = local_sweep
    png = tmp_path / "plot.png"
    assert cli.main(["sweep-plot", str(out), "--x", "coding", "--y", "first_goal", "--out", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert cli.main(["sweep-plot", str(out), "--x", "alpha"]) == 2
    assert "--x: expected one of the sweep's varied settings ['coding'], found 'alpha'" in capsys.readouterr().err


@pytest.mark.parametrize("content", [b"{}", b"[1]", b"\xff", b'{"decisions": 1e300}'])
def test_a_units_broken_result_is_named_by_sweep_and_sweep_plot(local_sweep, tmp_path, capsys, content):
    out, _, _ = local_sweep
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    result = copy / "coding=grid" / "seed_1" / "seed_1" / "result.json"
    result.write_bytes(content)
    assert cli.main(["sweep", str(out.parent / "sweep.toml"), "--out", str(copy)]) == 2
    err = capsys.readouterr().err
    assert f"rrcc sweep: error: {result}: " in err and "Traceback" not in err
    assert cli.main(["sweep-plot", str(copy), "--x", "coding", "--out", str(tmp_path / "plot.png")]) == 2
    assert f"{result}: " in capsys.readouterr().err


@pytest.mark.slow
def test_sigterm_stops_the_sweep_cleanly_and_running_it_again_finishes_it(local_sweep, tmp_path):
    """A real SIGTERM to `rrcc sweep` once a unit has checkpointed: exit 130 with every unit at a
    checkpoint or not started; the same command again gives the uninterrupted sweep's bytes."""
    path = _file(tmp_path, TINY)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "rrcc.cli", "sweep", str(path), "--out", str(out), "--workers", "2"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not list(out.glob("*/seed_*/seed_*/checkpoint.npz")) and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err.decode()
    assert b"Continue with the same command" in err
    stopped = [
        d for d in out.glob("*/seed_*/seed_*") if (d / "checkpoint.npz").exists() and not (d / "result.json").exists()
    ]
    assert stopped, "no unit was stopped at a checkpoint"
    again = subprocess.run(command, capture_output=True, timeout=300)
    assert again.returncode == 0, again.stderr.decode()
    assert _unit_files(out) == _unit_files(local_sweep[0])


# --- Ray ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ray_cluster():
    """A real Ray cluster on this machine, started in this process with 2 CPUs, once per module."""
    ray = pytest.importorskip("ray")
    ray.init(
        address="local", num_cpus=2, include_dashboard=False, object_store_memory=100 * 1024**2, log_to_driver=False
    )
    yield ray
    ray.shutdown()


def test_ray_gives_the_same_bytes_as_the_local_pool(ray_cluster, local_sweep, tmp_path):
    out = tmp_path / "out"
    outcome = sweeps.run(sweeps.load(_file(tmp_path, TINY)), out, executors.RayCluster("local"))
    assert outcome["ran"] == 4 and outcome["interrupted"] == []
    assert len(_unit_files(out)) == 20  # 4 units x (result, curve, episodes, checkpoint, loop counters)
    assert _unit_files(out) == _unit_files(local_sweep[0])


def test_a_ray_worker_killed_mid_unit_is_retried_from_its_checkpoint(ray_cluster, local_sweep, tmp_path):
    out = tmp_path / "out"
    victim: dict = {}
    starts: list[dict] = []
    reports: list[dict] = []

    def kill_first_checkpointed(report: dict, status) -> None:
        reports.append(report)
        if report["event"] == "start":
            starts.append(report)
        elif (
            report["event"] == "progress" and not victim and report["done"] >= 200 and report["done"] < report["total"]
        ):
            victim.update(report)
            os.kill(report["pid"], signal.SIGKILL)

    one = TINY.replace("seeds = 2", "seeds = 1").replace('coding = ["random", "grid"]', 'coding = ["random"]')
    outcome = sweeps.run(
        sweeps.load(_file(tmp_path, one)),
        out,
        executors.RayCluster("local", retries=2),
        progress=kill_first_checkpointed,
    )
    assert victim, "no unit was caught between its first checkpoint and its end"
    again = [s for s in starts if s["unit"] == victim["unit"]]
    assert len(again) == 2 and again[1]["pid"] != victim["pid"]  # run again, by another worker process
    # ... from its checkpoint: a run from scratch would report its first checkpoint (200) again.
    assert all(
        r["done"] > 200
        for r in reports
        if r["unit"] == victim["unit"] and r.get("pid") == again[1]["pid"] and r["event"] == "progress"
    )
    assert outcome["ran"] == 1 and outcome["interrupted"] == []
    local = {k: v for k, v in _unit_files(local_sweep[0]).items() if k.startswith("coding=random/seed_0/")}
    assert len(local) == 5 and _unit_files(out) == local


def test_a_unit_is_the_seed_rrcc_train_trains(local_sweep, tmp_path, capsys):
    """`rrcc train` with the cell's settings gives each seed the unit's curve and weights."""
    out = tmp_path / "train"
    flags = [
        "--decisions",
        "1000",
        "--window",
        "100",
        "--checkpoint-every",
        "200",
        "--eval-episodes",
        "2",
        "--eval-cap",
        "10",
        "--sweeps",
        "5",
        "--width-samples",
        "20",
        "--state-features",
        "50",
        "--action-features",
        "50",
        "--coding",
        "random",
        "--seeds",
        "2",
        "--workers",
        "1",
    ]
    assert cli.main(["train", "rod_maze", "--out", str(out), *flags]) == 0
    capsys.readouterr()
    units = _unit_files(local_sweep[0])
    for seed in (0, 1):
        record = json.loads((out / f"seed_{seed}" / "result.json").read_text())
        unit = f"coding=random/seed_{seed}/seed_{seed}"
        assert {k: v for k, v in record.items() if k not in TIMING} == units[unit + "/result"]
        assert (out / f"seed_{seed}" / "curve.csv").read_bytes() == units[unit + "/curve.csv"]


def test_the_docs_sweep_files_load_and_the_readme_shows_one(tmp_path):
    root = Path(__file__).resolve().parents[1]
    loaded = {
        p.stem: sweeps.load(p) for p in sorted((root / "docs" / "experiments").glob("*.toml")) if p.stem != "arm8_paper"
    }
    assert len(loaded["paper"].units(tmp_path)) == 80 and len(loaded["ablations"].cells) == 8
    readme = (root / "README.md").read_text()
    shown = readme.split("`docs/experiments/temperature.toml`:\n\n```toml\n", 1)[1].split("```", 1)[0]
    file = (root / "docs" / "experiments" / "temperature.toml").read_text()
    assert shown in file


@pytest.mark.slow
def test_sigterm_under_ray_cancels_to_checkpoints_and_the_rerun_matches(ray_cluster, local_sweep, tmp_path):
    """A real SIGTERM to this process once a unit has checkpointed: the Ray tasks are cancelled
    (each running one checkpoints and returns); running the sweep again finishes it, same bytes."""
    out = tmp_path / "out"
    sweep = sweeps.load(_file(tmp_path, TINY))

    def stop_at_first_checkpoint(report: dict, status) -> None:
        if report["event"] == "progress" and report["done"] >= 200 and report["done"] < report["total"]:
            signal.raise_signal(signal.SIGTERM)

    first = sweeps.run(sweep, out, executors.RayCluster("local"), progress=stop_at_first_checkpoint)
    assert first["interrupted"] and first["ran"] < 4
    second = sweeps.run(sweep, out, executors.RayCluster("local"))
    assert second["interrupted"] == [] and second["ran"] + second["skipped"] == 4
    assert _unit_files(out) == _unit_files(local_sweep[0])
