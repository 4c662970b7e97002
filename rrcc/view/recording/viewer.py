"""Rerun's viewers, always on ports of rrcc's own: the native viewer (a window) and the web viewer
(``rerun --serve-web``, for a machine without a display).

rrcc never sends a recording to a viewer it did not start or was not given: rerun's own
``spawn`` streams to whatever listens on its default port (9876), which on a shared machine
may be another user's viewer. Every process started here runs the ``rerun`` binary that ships
with rerun-sdk (not the ``rerun`` script, which would leave the binary behind when stopped)
and is waited for when it ends, so that no defunct ``rerun`` is left; a viewer that cannot
start is a :class:`ViewerError` carrying rerun's own reason.
"""

from __future__ import annotations

import contextlib
import getpass
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import psutil

DEFAULT_PORT = 9876
"""rerun's default port for its viewer's gRPC server: rrcc never uses it unless told to."""
LOOPBACK = "127.0.0.1"
_START_SECONDS = 30.0  # how long a viewer may take to listen before it counts as failed
_WINDOW_SECONDS = 1.0  # how long a native viewer that listens must live to count as started


class ViewerError(OSError):
    """A rerun viewer that could not start or stopped with an error: rerun's reason in the message."""


def rerun_executable() -> str:
    """The ``rerun`` binary of the installed rerun-sdk (rerun_cli's), else a ``rerun`` on PATH."""
    try:
        import rerun_cli

        bundled = Path(rerun_cli.__file__).parent / ("rerun.exe" if sys.platform.startswith("win") else "rerun")
        if bundled.is_file():
            return str(bundled)
    except ImportError:
        pass
    exe = shutil.which("rerun", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    if exe is None:
        raise FileNotFoundError("no rerun viewer: neither rerun_cli's `rerun` binary nor a `rerun` on PATH")
    return exe


def grpc_url(address: str, *, what: str = "viewer address") -> str:
    """A viewer's address (``PORT``, ``HOST:PORT`` or ``rerun+http://HOST:PORT/proxy``) as the
    gRPC URL the SDK connects to; ValueError naming ``what``, expected and found otherwise."""
    text = str(address).strip()
    match = re.fullmatch(r"(?:(rerun(?:\+https?)?)://)?(?:([\w.\-]+|\[[0-9a-fA-F:]+\]):)?(\d{1,5})(/proxy)?", text)
    if match is None or not 0 < int(match.group(3)) < 65536:
        raise ValueError(f"{what}: expected PORT, HOST:PORT or rerun+http://HOST:PORT/proxy, found {text!r}")
    scheme, host, port, _ = match.groups()
    return f"{scheme or 'rerun+http'}://{host or LOOPBACK}:{port}/proxy"


def free_port(bind: str = LOOPBACK) -> int:
    """A TCP port free on ``bind`` now (the system's choice; never rerun's default)."""
    while True:
        with socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET) as probe:
            probe.bind((bind, 0))
            port = probe.getsockname()[1]
        if port != DEFAULT_PORT:
            return port


def no_display() -> bool:
    """Whether this is a Linux machine without a display (X or Wayland): no viewer window can open."""
    return sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def connect_host(bind: str) -> str:
    """The host a browser or an SDK on this machine reaches a server bound to ``bind`` at."""
    return LOOPBACK if bind in ("0.0.0.0", "::", "") else bind


def link_host(bind: str) -> str:
    """The host the addresses rrcc prints name for a server bound to ``bind``: this machine's
    name when it listens on every interface (so that others can open them), else ``bind``."""
    return socket.gethostname() if bind in ("0.0.0.0", "::", "") else bind


class ViewerProcess:
    """One ``rerun`` process started by rrcc, its output kept for the reason it may fail with."""

    def __init__(self, args: list[str], *, detach: bool = False):
        self.args = args
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 (open while the process runs; closed by stop)
        self.process = subprocess.Popen(
            [rerun_executable(), *args],
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=detach,  # a detached viewer outlives rrcc and its Ctrl-C
        )

    def wait_listening(self, ports: list[int], *, timeout: float = _START_SECONDS) -> None:
        """Return once this process itself listens on every port (not merely someone: a port
        taken by another program must not pass for rerun's); ViewerError with rerun's reason if
        the process ends first, or if it is still not listening after ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while not set(ports) <= self._listening():
            if self.process.poll() is not None:
                raise ViewerError(f"rerun could not start ({self.reason()})")
            if time.monotonic() > deadline:
                why = self.reason()
                self.stop()
                raise ViewerError(f"rerun was not listening on ports {ports} after {timeout:.0f} s ({why})")
            time.sleep(0.05)

    def _listening(self) -> set[int]:
        """The TCP ports the process listens on (psutil comes with rerun-sdk, which needs it)."""
        try:
            sockets = psutil.Process(self.process.pid).net_connections(kind="inet")
        except (psutil.NoSuchProcess, psutil.ZombieProcess):
            return set()
        return {c.laddr.port for c in sockets if c.status == psutil.CONN_LISTEN}

    def reason(self) -> str:
        """What rerun said last: its error line if it printed one, else its exit status."""
        self._log.seek(0)
        lines = [_plain(line) for line in self._log.read().decode(errors="replace").splitlines()]
        lines = [line for line in lines if line.strip()]
        errors = [line for line in lines if re.search(r"\bError\b|panicked|error:", line)]
        code = self.process.poll()
        status = "still running" if code is None else f"exit status {code}"
        return f"{errors[-1].strip() if errors else (lines[-1].strip() if lines else 'no output')}; {status}"

    def wait(self) -> int:
        """Wait for the process to end by itself; its exit status."""
        return self.process.wait()

    def stop(self) -> None:
        """End the process (SIGTERM, then SIGKILL after 5 s) and reap it."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._log.close()


def _plain(line: str) -> str:
    return re.sub(r"\x1b\[[0-9;]*m", "", line)


def start_web_viewer(*, bind: str = LOOPBACK, port: int | None = None, web_port: int | None = None) -> WebViewer:
    """rerun's web viewer served from this machine (``rerun --serve-web``: the viewer over HTTP
    on ``web_port``, a gRPC server for SDKs to stream to on ``port``; free ports by default),
    listening once this returns. ViewerError with rerun's reason if it cannot start."""
    port = port or free_port(bind)
    web_port = web_port or free_port(bind)
    args = ["--serve-web", "--bind", bind, "--port", str(port), "--web-viewer-port", str(web_port)]
    process = ViewerProcess([*args, "--hide-welcome-screen"])
    try:
        process.wait_listening([port, web_port])
    except BaseException:
        process.stop()
        raise
    return WebViewer(process, bind, port, web_port)


class WebViewer:
    """A running ``rerun --serve-web``: where a browser opens it and where an SDK streams to."""

    def __init__(self, process: ViewerProcess, bind: str, port: int, web_port: int):
        self.process, self.bind, self.port, self.web_port = process, bind, port, web_port

    @property
    def url(self) -> str:
        """The web viewer's page (``?url=...`` opens recordings; see ``serve.viewer_link``)."""
        return f"http://{link_host(self.bind)}:{self.web_port}/"

    @property
    def address(self) -> str:
        """The gRPC address an SDK on this machine streams to."""
        return grpc_url(f"{connect_host(self.bind)}:{self.port}")

    @property
    def live_url(self) -> str:
        """The web viewer's page showing what is streamed to :attr:`address`."""
        return f"{self.url}?url={urllib.parse.quote(grpc_url(f'{link_host(self.bind)}:{self.port}'), safe='')}"

    def stop(self) -> None:
        self.process.stop()


def open_native(files: list[Path], *, bind: str = LOOPBACK, port: int | None = None) -> ViewerProcess:
    """The native viewer on ``files``, its own gRPC server on ``port`` (a free one by default, so
    that the files are never handed to a viewer already on rerun's default port), listening
    once this returns; ViewerError with rerun's reason if it cannot start."""
    port = port or free_port(bind)
    process = ViewerProcess(["--bind", bind, "--port", str(port), *map(str, files)])
    try:
        process.wait_listening([port])
    except BaseException:
        process.stop()
        raise
    return process


def spawn_viewer() -> str | None:
    """A native viewer of its own for a Recorder to stream to (it outlives this process); its
    address, or a warning and None when there is no display or it cannot start."""
    if no_display():
        warnings.warn(
            "Recorder: no display here: not starting a viewer (review the recording with `rrcc review --web`)",
            stacklevel=4,
        )
        return None
    try:
        return start_native_viewer()
    except (ViewerError, FileNotFoundError) as err:
        warnings.warn(f"Recorder: could not start a rerun viewer ({err}); recording without one", stacklevel=4)
        return None


def start_native_viewer() -> str:
    """A native viewer window, empty, on a free port of its own and outliving this process; the
    address to stream to. ViewerError with rerun's reason if it cannot start."""
    port = free_port()
    process = ViewerProcess(["--bind", LOOPBACK, "--port", str(port), "--expect-data-soon"], detach=True)
    process.wait_listening([port])
    # rerun 0.41 listens before it opens its window, and a window that cannot open (a display
    # that is set but unreachable) ends the process within milliseconds
    deadline = time.monotonic() + _WINDOW_SECONDS
    while process.process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    if process.process.poll() is not None:
        raise ViewerError(f"rerun could not start ({process.reason()})")
    threading.Thread(target=process.wait, daemon=True).start()  # reaped whenever it is closed
    return grpc_url(f"{LOOPBACK}:{port}")


@contextlib.contextmanager
def own_viewer(*, say: Callable[[str], None] | None = None) -> Iterator[str | None]:
    """A viewer of rrcc's own for a whole run to stream to, its address yielded: with a display a
    native viewer (its window stays open after the run); without one rerun's web viewer, served
    from this machine while the run lasts, its page and the ``ssh -L`` line printed.
    ViewerError with rerun's reason if it cannot start."""
    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
    if not no_display():
        address = start_native_viewer()
        say(f"rrcc: rerun's viewer for this run listens on {address}")
        yield address
        return
    viewer = start_web_viewer()
    say(f"rrcc: no display here: rerun's web viewer shows this run live at {viewer.live_url}")
    say(ssh_line([viewer.web_port, viewer.port], LOOPBACK))
    try:
        yield viewer.address
    finally:
        viewer.stop()
        say("rrcc: the live web viewer stopped with the run (`rrcc review RUN --web` opens its recordings)")


def ssh_line(ports: Sequence[int], bind: str) -> str:
    """How a user elsewhere reaches servers bound to this machine's loopback: forward their ports."""
    if bind != LOOPBACK:
        return f"  from another machine: open the addresses above (the servers listen on {bind})"
    forwards = " ".join(f"-L {p}:{LOOPBACK}:{p}" for p in ports)
    return (
        f"  from another machine: ssh -N {forwards} {getpass.getuser()}@{socket.getfqdn()}, "
        "then open the same addresses there"
    )
