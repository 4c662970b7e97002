"""``rrcc review`` on this machine's own ports: the recordings over HTTP, rerun's web viewer loaded
in headless Chromium and checked by its pixels, a viewer that cannot start, and a listener on
rerun's default port that never hears from rrcc."""

from __future__ import annotations

import contextlib
import errno
import os
import re
import select
import signal
import socket
import subprocess
import sys
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np
import psutil
import pytest

import rrcc
from rrcc.cli import figures
from rrcc.view import geometry, recording
from rrcc.view.recording import curves, screenshot

DEFAULT_PORT = 9876  # rerun's default viewer port


def _headless() -> dict[str, str]:
    """The environment of a machine without a display (review then serves the web viewer)."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return env


def _record_run(folder: Path, seeds=(0, 1), decisions: int = 6) -> Path:
    """A run folder as training leaves it with --rerun (seed_<n>/path.rrd), written by the
    Recorder from random decisions, with learning curves; quick, unlike training."""
    env = rrcc.load("arm4")
    rng = np.random.default_rng(4)
    spec = env.action_spec()
    for seed in seeds:
        path = folder / f"seed_{seed}" / "path.rrd"
        with recording.Recorder(env.task_spec, path, recording_name=f"arm4 seed {seed}") as rec:
            env.reset()
            for k in range(decisions):
                env.step(rng.uniform(spec.minimum, spec.maximum))
                record = env.last_decision
                rec.log_decision(seed=seed, episode=0, decision=k, step_in_episode=k, record=record, q=0.0, td=0.0)
                rec.log_curve(seed=seed, decision=k + 1, reward_100=float(seed + k))
    return folder


class _Review:
    """``rrcc review ARGS`` running in a process of its own until it has printed its addresses."""

    def __init__(self, *args: str, env: dict[str, str] | None = None, sigint_ignored: bool = False):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "rrcc", "review", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env or _headless(),
            # As a shell starts a background job (`rrcc review --serve &`): SIGINT ignored, inherited.
            preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if sigint_ignored else None,
        )
        self.lines: list[str] = []
        for line in self.process.stdout:
            self.lines.append(line.rstrip("\n"))
            if "Ctrl-C to stop" in line:
                break
        else:
            self.process.wait(timeout=60)
            raise AssertionError(f"review ended before serving: {self.lines} {self.process.stderr.read()}")
        self.children = [c.pid for c in psutil.Process(self.process.pid).children(recursive=True)]

    def links(self) -> dict[str, str]:
        """Each ``NAME alone: URL`` line's name and URL."""
        found = (re.match(r"\s+(\S+) alone: (\S+)$", line) for line in self.lines)
        return {m.group(1): m.group(2) for m in found if m}

    def stop(self, signum: int = signal.SIGINT) -> int:
        """Ctrl-C (or ``signum``); the exit status, once every process it started has ended and
        been reaped."""
        self.process.send_signal(signum)
        code = self.process.wait(timeout=30)
        for pid in self.children:  # reaped by the review itself, so gone, not defunct
            assert not psutil.pid_exists(pid) or psutil.Process(pid).status() != psutil.STATUS_ZOMBIE, pid
            assert not psutil.pid_exists(pid), f"review left process {pid} behind"
        return code


# --- finding recordings ---------------------------------------------------------------


def test_review_finds_each_recording_with_its_segments(tmp_path):
    run = _record_run(tmp_path / "arm4")
    (run / "seed_0" / "path.1.rrd").write_bytes((run / "seed_0" / "path.rrd").read_bytes())
    (run / "seed_0" / "path.2.rrd").write_bytes((run / "seed_0" / "path.rrd").read_bytes())
    found = figures._review_run(run)
    assert found.label == "arm4"
    assert found.recordings == [
        [run / "seed_0" / "path.rrd", run / "seed_0" / "path.1.rrd", run / "seed_0" / "path.2.rrd"],
        [run / "seed_1" / "path.rrd"],
    ]
    assert figures._review_run(run / "seed_1" / "path.rrd").recordings == [[run / "seed_1" / "path.rrd"]]
    twice = figures._labelled([found, figures._review_run(run)])
    assert [r.label for r in twice] == ["arm4", "arm4 (2)"]
    with pytest.raises(FileNotFoundError, match="no rerun recording"):
        figures._review_run(tmp_path / "nothing")


def test_the_curves_recording_holds_each_seed_and_their_mean_and_sd(tmp_path):
    """Seeds of different lengths (a run still training): mean and sample sd over the seeds that
    have a point, computed here by numpy on the aligned table."""
    given = {
        0: (np.array([100, 200, 300]), np.array([0.0, 2.0, 5.0])),
        3: (np.array([100, 200]), np.array([1.0, 4.0])),
        7: (np.array([100, 200, 300]), np.array([2.0, 3.0, 9.0])),
    }
    path = curves.write_curves({"arm3": given}, tmp_path / "curves.rrd")
    read = recording.read_recording(path)
    assert read.application_id != "rrcc" and read.blueprints >= 1
    for seed, (d, v) in given.items():
        column = read.column(f"/runs/0/seed_{seed}", "Scalars:scalars", timeline="decision")
        np.testing.assert_array_equal(column.times["decision"], d)
        np.testing.assert_array_equal(column.array()[:, 0], v)
    mean = read.column("/runs/0/mean", "Scalars:scalars", timeline="decision").array()[:, 0]
    np.testing.assert_allclose(mean, [np.mean([0, 1, 2]), np.mean([2, 4, 3]), np.mean([5, 9])])
    upper = read.column("/runs/0/mean_plus_sd", "Scalars:scalars", timeline="decision").array()[:, 0]
    lower = read.column("/runs/0/mean_minus_sd", "Scalars:scalars", timeline="decision").array()[:, 0]
    sd = [np.std([0, 1, 2], ddof=1), np.std([2, 4, 3], ddof=1), np.std([5, 9], ddof=1)]
    np.testing.assert_allclose(upper - mean, sd)
    np.testing.assert_allclose(mean - lower, sd)
    assert read.static["/runs/0/mean"]["SeriesLines:names"] == ["mean of 3 seeds"]
    # from recordings: a resumed segment's points replace the first segment's at the same decisions
    run = _record_run(tmp_path / "run", seeds=(0,))
    first = run / "seed_0" / "path.rrd"
    np.testing.assert_array_equal(curves.seed_curves([first])[0][1], np.arange(6.0))


# --- over HTTP ------------------------------------------------------------------------


def test_serve_gives_exactly_the_recordings_with_the_cors_header(tmp_path):
    run = _record_run(tmp_path / "arm4")
    (run / "settings.json").write_text("{}")
    review = _Review(str(run), "--serve")
    try:
        urls = [line.strip() for line in review.lines if line.strip().startswith("http://127.0.0.1:")]
        assert {u.rsplit("/", 2)[-2] for u in urls if u.endswith("path.rrd")} == {"seed_0", "seed_1"}
        for url in urls:
            with urllib.request.urlopen(url) as response:
                assert response.headers["Access-Control-Allow-Origin"] == "*"
                body = response.read()
            name = urllib.parse.unquote(urllib.parse.urlsplit(url).path).lstrip("/")
            if name == "learning_curves.rrd":  # made for the review: both seeds' curves together
                (tmp_path / name).write_bytes(body)
                assert {"/runs/0/seed_0", "/runs/0/seed_1", "/runs/0/mean"} <= recording.read_recording(
                    tmp_path / name
                ).entities
            else:
                assert body == (run / name).read_bytes()
        base = urls[0].rsplit("/", 2)[0]
        with pytest.raises(urllib.error.HTTPError, match="404"):
            urllib.request.urlopen(f"{base}/settings.json")  # only the recordings, never the folder
        preflight = urllib.request.Request(urls[0], method="OPTIONS")
        with urllib.request.urlopen(preflight) as response:
            assert response.status == 204 and response.headers["Access-Control-Allow-Private-Network"] == "true"
        link = next(line for line in review.lines if "in a web viewer:" in line).split(": ", 1)[1]
        assert link.startswith("https://app.rerun.io/version/0.41.0/?")
        assert urllib.parse.parse_qs(urllib.parse.urlsplit(link).query)["url"] == urls
        assert any(line.strip().startswith("from another machine: ssh -N -L ") for line in review.lines)
    finally:
        assert review.stop() == 0


# --- a viewer that cannot start ---------------------------------------------------------


@pytest.mark.slow
def test_a_review_started_with_sigint_ignored_still_stops_on_sigint(tmp_path):
    review = _Review(str(_record_run(tmp_path / "arm4")), "--serve", sigint_ignored=True)
    assert review.stop(signal.SIGINT) == 0


def test_a_viewer_that_cannot_start_exits_non_zero_with_reruns_reason(tmp_path):
    run = _record_run(tmp_path / "arm4", seeds=(0,))
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = subprocess.run(
            [sys.executable, "-m", "rrcc", "review", str(run), "--web", "--web-port", str(port)],
            capture_output=True,
            text=True,
            env=_headless(),
            timeout=120,
        )
    assert done.returncode == 1, done.stderr
    assert "rrcc review: error: rerun could not start" in done.stderr and "Address already in use" in done.stderr
    # a display that is set but cannot be reached: the native viewer's own reason
    unreachable = {**_headless(), "DISPLAY": ":97"}
    done = subprocess.run(
        [sys.executable, "-m", "rrcc", "review", str(run)], capture_output=True, text=True, env=unreachable, timeout=120
    )
    assert done.returncode == 1, done.stderr
    assert "rrcc review: error:" in done.stderr and re.search(r"X server|winit|DISPLAY", done.stderr), done.stderr


# --- never into someone else's viewer -------------------------------------------------


@pytest.fixture
def default_port_listener():
    """A listener on rerun's default port, as another user's viewer would be."""
    listener = socket.socket()
    try:
        listener.bind(("127.0.0.1", DEFAULT_PORT))
    except OSError as err:
        listener.close()
        if err.errno == errno.EADDRINUSE:
            pytest.skip(f"port {DEFAULT_PORT} is already taken on this machine: cannot stand in for its viewer")
        raise
    listener.listen(16)
    listener.setblocking(False)
    yield listener
    listener.close()


def _connections(listener: socket.socket) -> int:
    count = 0
    while select.select([listener], [], [], 0)[0]:
        with contextlib.suppress(BlockingIOError):
            listener.accept()[0].close()
            count += 1
    return count


@pytest.mark.slow
def test_a_listener_on_reruns_default_port_hears_nothing(tmp_path, default_port_listener):
    """``rrcc review`` in each of its ways and ``rrcc train --rerun-spawn`` (its own web viewer here,
    without a display) start and use viewers on ports of their own; the default port stays silent."""
    run = _record_run(tmp_path / "arm4")
    for how in (["--web"], ["--serve"], []):
        review = _Review(str(run), *how)
        if how == ["--web"]:
            with urllib.request.urlopen(review.links()["seed_0/path.rrd"]) as page:
                assert b"re_viewer" in page.read()
        # SIGTERM (a kill, a closed terminal's SIGHUP alike) stops it as Ctrl-C does: rerun too
        assert review.stop(signal.SIGTERM if how == ["--web"] else signal.SIGINT) == 0
    # A display that is set but cannot be reached: the native viewer starts and fails. (Before
    # issue 20, rerun's spawn found the listener here and streamed to it.)
    unreachable = {**_headless(), "DISPLAY": ":97"}
    native = [sys.executable, "-m", "rrcc", "review", str(run)]
    assert subprocess.run(native, env=unreachable, capture_output=True, timeout=120).returncode == 1
    spawned = subprocess.run(
        [sys.executable, "-m", "rrcc", "train", "arm3", "--decisions", "20", "--window", "10", "--rerun-spawn"]
        + ["--out", str(tmp_path / "unreachable")],
        capture_output=True,
        text=True,
        env=unreachable,
        timeout=300,
    )
    assert spawned.returncode == 1 and "rerun could not start" in spawned.stderr, spawned.stderr
    out = tmp_path / "trained"
    train = subprocess.run(
        [sys.executable, "-m", "rrcc", "train", "arm3", "--seeds", "2", "--decisions", "60", "--window", "20"]
        + ["--eval-episodes", "1", "--rerun", "path.rrd", "--rerun-spawn", "--workers", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        env=_headless(),
        timeout=600,
    )
    assert train.returncode == 0, train.stderr
    assert "shows this run live at http://127.0.0.1:" in train.stderr
    assert "9876" not in train.stderr.split("live at", 1)[1].split()[0]
    assert _connections(default_port_listener) == 0


# --- the web viewer in headless Chromium -------------------------------------------------


def _browser_missing() -> str | None:
    """Why the browser test cannot run here, or None."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install 'rrcc[review]')"
    try:
        screenshot.chromium()
    except recording.ViewerError:
        return "no Chromium on this machine (Debian: apt-get install chromium)"
    return None


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    """A small trained run recorded to rerun: 2 seeds, 300 decisions of arm3."""
    out = tmp_path_factory.mktemp("review") / "arm3"
    subprocess.run(
        [sys.executable, "-m", "rrcc", "train", "arm3", "--seeds", "2", "--decisions", "300", "--eval-episodes", "1"]
        + ["--rerun", "path.rrd", "--rerun-stride", "20", "--workers", "2", "--out", str(out)],
        check=True,
        capture_output=True,
        env=_headless(),
        timeout=600,
    )
    return out


def _near(image: np.ndarray, rgb, tolerance: int) -> np.ndarray:
    return np.abs(image.astype(int) - np.asarray(rgb, int)).max(axis=-1) <= tolerance


@pytest.mark.slow
@pytest.mark.skipif(_browser_missing() is not None, reason=_browser_missing() or "")
def test_the_web_review_shows_both_seeds_in_headless_chromium(trained_run):
    """Each seed's page, loaded whole in headless Chromium (software WebGL): its own views, no view
    reporting an error, the arm in its model's colour in the 3-D scene and the Q / TD lines in their
    recorded colours in the plots."""
    spec = rrcc.load("arm3").task_spec
    kin = geometry.Kinematics.of_robot(spec)
    arm = np.round(spec.model.geom_rgba[kin.geoms[0], :3] * 255)  # the MJCF's colour of the arm's links
    review = _Review(str(trained_run), "--web")
    try:
        links = review.links()
        assert set(links) >= {"seed_0/path.rrd", "seed_1/path.rrd"}
        for seed in (0, 1):
            file = trained_run / f"seed_{seed}" / "path.rrd"
            url = links[f"seed_{seed}/path.rrd"]
            files = {u: file.stat().st_size for u in urllib.parse.parse_qs(urllib.parse.urlsplit(url).query)["url"]}
            (shot,) = screenshot.capture([screenshot.Page(url, files)], viewport=(1024, 640))
            assert shot.recordings == 1
            assert {f"seed {seed}", "Q and TD error of each decision", "decisions"} <= set(shot.views)
            assert not any(f"seed {1 - seed}" in name for name in shot.views)  # a blueprint of its own
            assert all(reports == [] for reports in shot.views.values()), shot.views
            image = shot.image
            width = image.shape[1]
            scene, plots = image[40:-40, int(0.15 * width) : int(0.62 * width)], image[40:-40, int(0.66 * width) :]
            assert len(np.unique(scene.reshape(-1, 3), axis=0)) > 200  # not blank
            assert _near(scene, arm, 24).sum() >= 20, f"seed {seed}: no pixel of the arm's colour {arm}"
            read = recording.read_recording(file).static
            lines = [read[f"/seed_{seed}/train/scalars/{k}"]["SeriesLines:colors"][0] for k in ("q", "td")]
            rgbs = [((c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255) for c in lines]
            assert sum(_near(plots, rgb, 30).sum() for rgb in rgbs) >= 30, f"seed {seed}: no Q or TD line drawn"
    finally:
        assert review.stop() == 0
