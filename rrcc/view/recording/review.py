"""``rrcc review``: runs' recordings in a viewer of rrcc's own, with the learning curves of all
their seeds as one more recording.

Four ways (``mode``):

- ``native``: rerun's viewer window on the files, its gRPC server on a port of its own;
- ``web``: rerun's web viewer served from this machine (``rerun --serve-web``) and the files
  over HTTP (:class:`~rrcc.view.recording.serve.FileServer`), until Ctrl-C: the page to open,
  one page per recording, and the ``ssh -L`` line that brings both ports to another machine;
- ``serve``: the files over HTTP alone, for a viewer elsewhere, with its ``?url=`` link;
- ``screenshot``: the web route in headless Chromium, one picture per recording once loaded,
  side by side in one PNG.

Every server binds to 127.0.0.1 unless ``bind`` says otherwise; every process is stopped and
reaped before this returns.
"""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import rerun as rr

from rrcc.view.recording.curves import seed_curves, write_curves
from rrcc.view.recording.screenshot import Capture, Page, capture, side_by_side
from rrcc.view.recording.serve import HOSTED_VIEWER, FileServer, serve_names, viewer_link
from rrcc.view.recording.viewer import LOOPBACK, ViewerError, open_native, ssh_line, start_web_viewer

MODES = ("native", "web", "serve", "screenshot")
CURVES = "learning_curves.rrd"
"""The name the curves recording is served under."""
Say = Callable[[str], None]
_INTERRUPTED = (0, -signal.SIGINT, 128 + signal.SIGINT)  # rerun's exits on the terminal's Ctrl-C, which it gets too


@dataclasses.dataclass(frozen=True)
class Run:
    """What one ``rrcc review`` argument holds: a label and its recordings, each recording's
    files in order (a resumed seed's segments, NAME.rrd, NAME.1.rrd, ...)."""

    label: str
    recordings: list[list[Path]]

    @property
    def files(self) -> list[Path]:
        return [f for recording in self.recordings for f in recording]


def review(
    runs: Sequence[Run],
    *,
    mode: str,
    bind: str = LOOPBACK,
    port: int | None = None,
    web_port: int | None = None,
    screenshot: Path | None = None,
    say: Say = print,
) -> list[Capture]:
    """Open ``runs`` the ``mode`` way (see the module); returns once the viewer is closed, on
    Ctrl-C, or (``screenshot``) once the picture is written, with the pictures taken.
    ``port``: the files' HTTP port (the native viewer's gRPC port); ``web_port``: the web
    viewer's page. ViewerError with rerun's reason when a viewer cannot start."""
    if mode not in MODES:
        raise ValueError(f"review: expected a mode in {MODES}, found {mode!r}")
    with _stopped_by_signals(), tempfile.TemporaryDirectory(prefix="rrcc-review-") as folder:
        curves = _curves(runs, Path(folder) / CURVES)
        if mode == "native":
            files = [f for run in runs for f in run.files]
            _native(files + ([curves] if curves else []), bind=bind, port=port, say=say)
            return []
        names = serve_names([f for run in runs for f in run.files])
        if curves is not None:
            names[CURVES] = curves
        with FileServer(names, bind=bind, port=port) as server:
            if mode == "serve":
                _serve(server, say)
                return []
            viewer = start_web_viewer(bind=bind, web_port=web_port)
            try:
                if mode == "web":
                    _web(runs, server, viewer, say)
                    return []
                return _screenshot(runs, server, viewer, screenshot, say)
            finally:
                viewer.stop()


@contextlib.contextmanager
def _stopped_by_signals() -> Iterator[None]:
    """SIGTERM and SIGHUP (a closed terminal, a dropped ssh) end the review as Ctrl-C does, so
    that the viewer it started is stopped and reaped rather than left running without it. SIGINT
    too, even in a process that inherited it ignored (started in the background by a shell, as
    ``nohup rrcc review --serve &``), as ``rrcc train``'s Stop does."""
    previous = {}
    with contextlib.suppress(ValueError):  # not the main thread: signals stay as they are
        for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            previous[signum] = signal.signal(signum, _interrupt)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _curves(runs: Sequence[Run], path: Path) -> Path | None:
    """The curves recording of the runs that logged learning curves, written at ``path`` (None if none did)."""
    found = {run.label: seed_curves(run.files) for run in runs}
    found = {label: curves for label, curves in found.items() if curves}
    return write_curves(found, path) if found else None


def _names(server: FileServer, recording: list[Path]) -> list[str]:
    by_file = {f: name for name, f in server.files.items()}
    return [by_file[f.resolve()] for f in recording]


def _native(files: list[Path], *, bind: str, port: int | None, say: Say) -> None:
    process = open_native(files, bind=bind, port=port)
    try:
        say(f"rrcc review: rerun's viewer is open on {len(files)} recording files; close its window (or Ctrl-C) to end")
        code = process.wait()
    except KeyboardInterrupt:
        return
    finally:
        reason = process.reason()
        process.stop()
    if code not in _INTERRUPTED:
        raise ViewerError(
            f"rerun's viewer stopped with an error ({reason}); without a display, `rrcc review --web` serves "
            "the web viewer instead"
        )


def _web(runs: Sequence[Run], server: FileServer, viewer, say: Say) -> None:
    """Print where to open the web viewer, then wait for Ctrl-C (or for rerun to stop by itself)."""
    say(f"rrcc review: rerun {rr.__version__}'s web viewer and {len(server.files)} recording files, from this machine")
    say(f"  open {viewer_link(viewer.url, server.urls)}")
    for run in runs:
        for recording in run.recordings:
            names = _names(server, recording)
            say(f"  {names[0]} alone: {viewer_link(viewer.url, [server.url(n) for n in names])}")
    if CURVES in server.files:
        say(f"  the learning curves alone: {viewer_link(viewer.url, [server.url(CURVES)])}")
    say(ssh_line([viewer.web_port, server.port], viewer.bind))
    try:  # from the line that invites a Ctrl-C on: one that comes as it is printed still ends the review cleanly
        say("  Ctrl-C to stop")
        code = viewer.process.wait()
    except KeyboardInterrupt:
        return
    if code not in _INTERRUPTED:
        raise ViewerError(f"rerun's web viewer stopped by itself ({viewer.process.reason()})")


def _serve(server: FileServer, say: Say) -> None:
    """Print the files' addresses and the links that open them elsewhere, then wait for Ctrl-C."""
    say(f"rrcc review: {len(server.files)} recording files over HTTP (CORS allowed), from this machine")
    for url in server.urls:
        say(f"  {url}")
    say(f"  in a web viewer: {viewer_link(HOSTED_VIEWER.format(version=rr.__version__), server.urls)}")
    say(f"  in rerun's native viewer: rerun {' '.join(server.urls)}")
    say(ssh_line([server.port], server.bind))
    try:  # as in _web: a Ctrl-C as the line is printed ends the review cleanly
        say("  Ctrl-C to stop")
        threading.Event().wait()
    except KeyboardInterrupt:
        return


def _screenshot(runs: Sequence[Run], server: FileServer, viewer, out: Path | None, say: Say) -> list[Capture]:
    """One picture per recording (curves left out), side by side in ``out``."""
    if out is None:
        raise ValueError("review: mode 'screenshot' needs the PNG to write")
    pages = []
    for run in runs:
        for recording in run.recordings:
            urls = [server.url(n) for n in _names(server, recording)]
            pages.append(Page(viewer_link(viewer.url, urls), {u: f.stat().st_size for u, f in zip(urls, recording)}))
    captures = capture(pages)
    side_by_side([c.image for c in captures], out)
    say(
        f"wrote {out}: {len(captures)} recording{'s' * (len(captures) != 1)} side by side, each once loaded "
        f"({', '.join(f'{c.seconds:.0f} s' for c in captures)})"
    )
    return captures
