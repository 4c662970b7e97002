"""Fault injection: real processes killed by PID or by themselves (``RRCC_FAULT``), real
files corrupted, a real full filesystem. Each fault ends either in a run bit-identical
to the uninterrupted one or in a named refusal, never in a silent divergence.

docs/reliability.md lists the faults and what rrcc does about each."""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from rrcc import cli, resources, storage
from rrcc.cli import figures
from rrcc.runs import train
from rrcc.runs.names import SETTINGS
from rrcc.runs.options import RunOptions
from rrcc.view import recording

TINY = [
    "--decisions",
    "300",
    "--window",
    "50",
    "--eval-episodes",
    "1",
    "--eval-cap",
    "5",
    "--checkpoint-every",
    "100",
    "--sweeps",
    "5",
    "--width-samples",
    "20",
]
TIMING = ("decisions_per_second", "agent_share", "wall_seconds")
FORK = multiprocessing.get_context("fork")
ROOT = Path(cli.__file__).resolve().parents[1]


TASK: list[str] = []  # arm3 with episodes of at most 30 decisions (so that episodes.csv grows)


@pytest.fixture(scope="module", autouse=True)
def short_episodes(tmp_path_factory):
    path = tmp_path_factory.mktemp("task") / "arm3_short.toml"
    text = (resources.bundled_dir("tasks") / "arm3.toml").read_text()
    assert "max_decisions = 500" in text
    path.write_text(text.replace("max_decisions = 500", "max_decisions = 30"))
    TASK[:] = [str(path)]
    yield
    TASK.clear()


def _argv(out: Path, *extra: str, workers: int = 1) -> list[str]:
    return ["train", TASK[0], "--out", str(out), *TINY, "--workers", str(workers), *extra]


def _options(out: Path, **changes) -> RunOptions:
    return RunOptions(
        **{
            "task": TASK[0],
            "out": str(out),
            "decisions": 300,
            "window": 50,
            "eval_episodes": 1,
            "eval_cap": 5,
            "checkpoint_every": 100,
            "agent": {"sweeps": 5, "width_samples": 20},
            **changes,
        }
    )


def _child(argv: list[str], fault: str | None, log_to: str | None) -> None:
    """A forked training process with RRCC_FAULT set (and its file operations logged to
    ``log_to``); its exit status that of ``rrcc``."""
    if fault:
        os.environ[storage.FAULT_ENV] = fault
    operations = []
    if log_to:
        counted = storage.fault_point

        def logged(path):
            operations.append(str(path))
            counted(path)

        storage.fault_point = logged
    code = cli.main(argv)
    if log_to:
        Path(log_to).write_text(json.dumps(operations))
    os._exit(code)


def _fork(argv: list[str], fault: str | None = None, log_to: str | None = None) -> int:
    """Run ``rrcc`` in a forked process (no start-up cost); its exit code (-9: SIGKILL)."""
    process = FORK.Process(target=_child, args=(argv, fault, log_to))
    process.start()
    process.join(timeout=300)
    return process.exitcode


def _outcome(out: Path, seed: int = 0) -> dict:
    """What a finished seed must reproduce bit for bit: its files and its agent."""
    folder = out / f"seed_{seed}"
    result = json.loads((folder / "result.json").read_text())
    with np.load(folder / "checkpoint.npz") as data:
        weights, rng = data["weights"].copy(), str(data["rng"])
    return {
        "curve.csv": (folder / "curve.csv").read_bytes(),
        "episodes.csv": (folder / "episodes.csv").read_bytes(),
        "result": {k: v for k, v in result.items() if k not in TIMING},
        "weights": weights.tobytes(),
        "rng": rng,
    }


def _no_temporaries(out: Path) -> None:
    assert sorted(p.name for p in out.rglob("*.tmp")) == []


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run, and the file operations it makes (the path of each)."""
    out = tmp_path_factory.mktemp("reference") / "run"
    log = out.parent / "operations.json"
    assert _fork(_argv(out), fault="kill-at:1000000", log_to=str(log)) == 0
    return {"out": out, "outcome": _outcome(out), "operations": json.loads(log.read_text())}


def _checkpoint_operations(reference: dict, n: int) -> list[int]:
    """The operations (1-based) of the n-th checkpoint: its append to episodes.csv and the
    append's flush, if any, then the write of its temporary, the flush, the replace and the
    folder's flush."""
    ops = reference["operations"]
    starts = [i for i, p in enumerate(ops) if p.endswith("checkpoint.npz.tmp") and not ops[i - 1].endswith(".tmp")]
    start = starts[n - 1]
    appended = all(p.endswith("episodes.csv") for p in ops[start - 2 : start])
    return list(range(start + 1 - 2 * appended, start + 5))


def _kill_and_resume(tmp_path: Path, reference: dict, at: int, kind: str = "kill-at") -> None:
    out = tmp_path / f"{kind}-{at}"
    code = _fork(_argv(out), fault=f"{kind}:{at}")  # its stderr: the test's captured fd 2
    assert code == (-signal.SIGKILL if kind == "kill-at" else 1)
    resumed = cli.main(_argv(out, "--resume"))
    if resumed == 2 and not (out / SETTINGS).exists():  # killed before the run existed: a named refusal
        assert cli.main(_argv(out)) == 0  # ... and the folder is free for a fresh start
    else:
        assert resumed == 0
    assert _outcome(out) == reference["outcome"]
    _no_temporaries(out)


def test_the_reference_run_writes_whole_files_and_appends_episodes(reference):
    ops = reference["operations"]
    assert sum(p.endswith("checkpoint.npz") for p in ops) == 4  # at 100, 200, 300 and the end
    assert sum(p.endswith("episodes.csv") for p in ops) == 1 + 2 * 3  # its header replaced; appended 3 times
    assert {Path(p).name for p in ops} >= {"settings.json", "task.toml", "result.json", "summary.json", "curve.png"}
    assert len(_checkpoint_operations(reference, 2)) == 6


@pytest.mark.parametrize("index", range(6))
def test_a_kill_at_each_operation_of_a_checkpoint_resumes_exactly(tmp_path, reference, index):
    """The second checkpoint (decision 200): its append, the append's flush, the write of
    the temporary, its flush, the replace and the folder's flush, each killed in turn."""
    _kill_and_resume(tmp_path, reference, _checkpoint_operations(reference, 2)[index])


@pytest.mark.slow
def test_a_kill_at_every_file_operation_resumes_exactly(tmp_path, reference):
    for at in range(1, len(reference["operations"]) + 1):
        _kill_and_resume(tmp_path, reference, at)


@pytest.mark.parametrize("index", [0, 2, 4])
def test_a_full_disk_at_a_checkpoint_is_named_and_resumes_exactly(tmp_path, reference, index, capfd):
    _kill_and_resume(tmp_path, reference, _checkpoint_operations(reference, 2)[index], kind="enospc-at")
    err = capfd.readouterr().err
    assert "no space left on the device writing" in err and "--resume" in err and "Traceback" not in err


@pytest.fixture
def small_disk(tmp_path):
    """A real 2 MB filesystem (tmpfs), or a skip saying why there is none."""
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mount)], capture_output=True, text=True
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small filesystem here: {done.stderr.strip() or done.returncode}")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_really_full_disk_keeps_the_last_checkpoint(tmp_path, small_disk, reference, capsys):
    """The disk fills between two checkpoints: the error names the file, no temporary
    is left, the checkpoint before it survives, and with room again --resume matches."""
    out = small_disk / "run"
    size = (reference["out"] / "seed_0" / "checkpoint.npz").stat().st_size
    filler = small_disk / "filler"
    free = shutil.disk_usage(small_disk).free
    # room for the start and one checkpoint, not for a second beside it
    filler.write_bytes(b"\0" * max(free - int(1.6 * size) - 64 * 1024, 0))
    assert cli.main(_argv(out)) == 1
    err = capsys.readouterr().err
    assert "no space left on the device writing" in err and "Traceback" not in err
    _no_temporaries(out)
    with np.load(out / "seed_0" / "checkpoint.npz") as data:
        assert json.loads(str(data["loop_meta"]))["done"] >= 100
    filler.unlink()
    assert cli.main(_argv(out, "--resume")) == 0
    assert _outcome(out) == reference["outcome"]


def test_sigterm_checkpoints_and_resume_matches(tmp_path, reference):
    """A real SIGTERM (what `timeout` and schedulers send) at the first checkpoint."""
    out = tmp_path / "run"
    options = _options(out)

    def terminate(report):
        if report["done"] == 100:
            os.kill(os.getpid(), signal.SIGTERM)

    assert train.run(options, workers=1, progress=terminate) == {"interrupted": [0], "out": str(out)}
    assert cli.main(_argv(out, "--resume")) == 0
    assert _outcome(out) == reference["outcome"]


# --- corrupted checkpoints ------------------------------------------------------


def _corrupt_zero(path: Path) -> None:
    path.write_bytes(b"")


def _corrupt_truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _corrupt_flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("weights.npy")
    data[info.header_offset + 200] ^= 0xFF  # inside the stored weights: a CRC mismatch
    path.write_bytes(bytes(data))


def _corrupt_agent_only(path: Path) -> None:
    """The checkpoint without the loop state: an agent's file alone, as ``rrcc.Agent.save`` writes one."""
    with zipfile.ZipFile(path) as old, zipfile.ZipFile(path.with_suffix(".new"), "w") as new:
        for info in old.infolist():
            if not info.filename.startswith("loop_"):
                new.writestr(info, old.read(info))
    path.with_suffix(".new").replace(path)


CORRUPTIONS = {
    "zero bytes": _corrupt_zero,
    "truncated": _corrupt_truncate,
    "a flipped byte": _corrupt_flip,
    "no loop state": _corrupt_agent_only,
}


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """Two seeds interrupted by Ctrl-C after their first checkpoint (in two workers)."""
    out = tmp_path_factory.mktemp("interrupted") / "run"

    def interrupt(report):
        if report["done"] == 100:
            os.kill(os.getpid(), signal.SIGINT)

    result = train.run(_options(out, seeds=(0, 1)), workers=2, progress=interrupt)
    assert result == {"interrupted": [0, 1], "out": str(out)}
    return out


def _copy(run: Path, tmp_path: Path) -> Path:
    out = tmp_path / "copy"
    shutil.copytree(run, out)
    return out


def _refused(out: Path, capsys, *expected: str) -> None:
    before = (out / "seed_0" / "checkpoint.npz").read_bytes()
    assert cli.main(_argv(out, "--resume", "--seeds", "0,1")) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for text in expected:
        assert text in err, err
    assert (out / "seed_0" / "checkpoint.npz").read_bytes() == before  # nothing overwritten


@pytest.mark.parametrize("name", CORRUPTIONS)
def test_a_corrupted_checkpoint_is_refused_by_name(tmp_path, interrupted, capsys, name):
    out = _copy(interrupted, tmp_path)
    path = out / "seed_0" / "checkpoint.npz"
    CORRUPTIONS[name](path)
    _refused(out, capsys, str(path), "checkpoint")
    if name == "no loop state":  # still an agent: eval and plot-q read it
        assert cli.main(["eval", str(path), "--cap", "2"]) == 0
    else:
        assert cli.main(["eval", str(path)]) == 2
        assert str(path) in capsys.readouterr().err


def test_a_checkpoint_of_another_seed_is_refused(tmp_path, interrupted, capsys):
    out = _copy(interrupted, tmp_path)
    shutil.copy(out / "seed_1" / "checkpoint.npz", out / "seed_0" / "checkpoint.npz")
    _refused(out, capsys, "seed is 1, expected 0")


def test_a_seed_refused_in_a_worker_process_is_bad_input_too(tmp_path, interrupted, capsys):
    """Exit 2 as with one worker in this process (a ValueError there), once the other seed has ended."""
    out = _copy(interrupted, tmp_path)
    shutil.copy(out / "seed_1" / "checkpoint.npz", out / "seed_0" / "checkpoint.npz")
    assert cli.main(_argv(out, "--resume", "--seeds", "0,1", workers=2)) == 2
    err = capsys.readouterr().err
    assert "rrcc train: error: seed 0: " in err and "seed is 1, expected 0" in err and "(seed 1 finished)" in err
    assert "Traceback" not in err


def test_a_checkpoint_of_another_task_is_refused(tmp_path, interrupted, capsys):
    out = _copy(interrupted, tmp_path)
    other = tmp_path / "other"
    options = [
        "--decisions",
        "100",
        "--window",
        "50",
        "--eval-episodes",
        "0",
        "--sweeps",
        "5",
        "--width-samples",
        "20",
        "--workers",
        "1",
    ]
    mine = tmp_path / "arm3b.toml"
    mine.write_text((out / "task.toml").read_text() + "\n# another task file\n")
    assert cli.main(["train", str(mine), "--out", str(other), *options]) == 0
    shutil.copy(other / "seed_0" / "checkpoint.npz", out / "seed_0" / "checkpoint.npz")
    _refused(out, capsys, "task_sha256")


def test_an_episode_list_cut_short_is_refused(tmp_path, interrupted, capsys):
    out = _copy(interrupted, tmp_path)
    episodes = out / "seed_0" / "episodes.csv"
    episodes.write_bytes(episodes.read_bytes()[:-3])
    _refused(out, capsys, str(episodes), "committed")


def test_a_settings_file_without_options_not_json_or_without_checksum_is_named(tmp_path, interrupted, capsys):
    out = _copy(interrupted, tmp_path)
    settings = out / SETTINGS
    settings.write_text(json.dumps({"task": "arm3"}))
    assert cli.main(_argv(out, "--resume")) == 2
    assert f'{settings}: expected a run\'s settings with its "options" table' in capsys.readouterr().err
    settings.write_text("{not json")
    assert cli.main(["eval", str(out)]) == 2
    assert f"{settings}: not valid JSON" in capsys.readouterr().err
    # a run folder of an rrcc from before checksums: its settings as they were, no checksum
    record = json.loads((interrupted / SETTINGS).read_text())
    del record["checksum"]
    settings.write_text(json.dumps(record))
    for argv in (_argv(out, "--resume"), ["eval", str(out / "seed_0")]):
        assert cli.main(argv) == 2
        assert (
            f"{settings}: it has no checksum: it was written by an rrcc from before checksums (or changed by hand), "
            "and this version cannot resume or read such a run: start it again, in a new folder"
        ) in capsys.readouterr().err


# --- processes --------------------------------------------------------------------


def _popen(argv: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop(storage.FAULT_ENV, None)
    return subprocess.Popen([sys.executable, "-m", "rrcc.cli", *argv], stderr=subprocess.PIPE, text=True, env=env)


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting for its reaper does not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def _wait_progress(proc: subprocess.Popen, seeds: set[int]) -> None:
    seen: set[int] = set()
    while seen != seeds:
        line = proc.stderr.readline()
        assert line, "the run ended before every seed reported progress"
        if line.startswith("seed "):
            seen.add(int(line.split()[1].rstrip(":")))


# Long enough that a signal sent once both seeds have reported progress (the first report comes
# after a second) always lands before either ends, even on an idle machine, where this loop
# (K = 5, M = 20) runs several thousand decisions/s: 48,000 decisions take each seed several seconds.
SLOW_RUN = [
    "--decisions",
    "48000",
    "--window",
    "100",
    "--eval-episodes",
    "1",
    "--eval-cap",
    "5",
    "--checkpoint-every",
    "1000000",
    "--seeds",
    "0,1",
    "--workers",
    "2",
    "--sweeps",
    "5",
    "--width-samples",
    "20",
]


@pytest.fixture(scope="module")
def slow_reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("slow") / "run"
    assert _fork(["train", TASK[0], "--out", str(out), *SLOW_RUN]) == 0
    return {s: _outcome(out, s) for s in (0, 1)}


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_killing_the_main_process_leaves_no_worker_and_resume_matches(tmp_path, slow_reference, capsys):
    out = tmp_path / "run"
    argv = ["train", TASK[0], "--out", str(out), *SLOW_RUN]
    proc = _popen(argv)
    try:
        _wait_progress(proc, {0, 1})
        workers = _children(proc.pid)
        assert len(workers) == 2, workers
        assert cli.main([*argv, "--resume"]) == 1  # a second live writer is refused
        assert "is in use" in capsys.readouterr().err
        proc.kill()
        proc.wait()
        deadline = time.monotonic() + 60
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(w) for w in workers), "a worker outlived its parent"
    finally:
        proc.kill()
    assert not storage.is_locked(out)
    assert cli.main([*argv, "--resume"]) == 0
    for seed in (0, 1):
        assert _outcome(out, seed) == slow_reference[seed]


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_worker_is_named_and_the_other_seed_finishes(tmp_path, slow_reference):
    out = tmp_path / "run"
    argv = ["train", TASK[0], "--out", str(out), *SLOW_RUN]
    proc = _popen(argv)
    _wait_progress(proc, {0, 1})
    workers = _children(proc.pid)
    victim = workers[1]
    os.kill(victim, signal.SIGKILL)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 1, err
    assert f"worker process (pid {victim}) was killed by SIGKILL" in err and "Traceback" not in err
    finished = [s for s in (0, 1) if (out / f"seed_{s}" / "result.json").exists()]
    assert len(finished) == 1
    assert _outcome(out, finished[0]) == slow_reference[finished[0]]
    assert cli.main([*argv, "--resume"]) == 0
    for seed in (0, 1):
        assert _outcome(out, seed) == slow_reference[seed]


@pytest.mark.slow
def test_sigterm_to_the_main_process_stops_its_workers_with_checkpoints(tmp_path, slow_reference):
    out = tmp_path / "run"
    argv = ["train", TASK[0], "--out", str(out), *SLOW_RUN]
    proc = _popen(argv)
    _wait_progress(proc, {0, 1})
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    for seed in (0, 1):
        with np.load(out / f"seed_{seed}" / "checkpoint.npz") as data:
            assert 0 < json.loads(str(data["loop_meta"]))["done"] < 48000
    assert cli.main([*argv, "--resume"]) == 0
    for seed in (0, 1):
        assert _outcome(out, seed) == slow_reference[seed]


# --- recordings -------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # the segment that was killed
def test_a_resumed_recording_keeps_what_was_recorded_before(tmp_path, reference):
    """Killed after its second checkpoint, a run recorded to rerun resumes into path.1.rrd;
    the two segments hold every decision that the uninterrupted recording holds."""
    extra = ["--rerun", "path.rrd", "--rerun-every", "1"]
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert _fork(_argv(whole, *extra)) == 0
    at = _checkpoint_operations(reference, 3)[0]  # just after the second checkpoint
    assert _fork(_argv(part, *extra), fault=f"kill-at:{at}") == -signal.SIGKILL
    assert cli.main(_argv(part, *extra, "--resume")) == 0
    segments = [part / "seed_0" / "path.rrd", part / "seed_0" / "path.1.rrd"]
    assert all(s.is_file() for s in segments) and not (part / "seed_0" / "path.2.rrd").exists()

    def decisions(path: Path) -> set[int]:
        return {d["decision"] for d in recording.read_recording(path).decisions(seed=0)}

    first, second = (decisions(s) for s in segments)
    assert set(range(200)) <= first  # flushed at each checkpoint: nothing before it lost
    assert first | second == decisions(whole / "seed_0" / "path.rrd")
    assert figures._segments(segments[0]) == segments
