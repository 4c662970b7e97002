"""Recordings over HTTP for a viewer elsewhere (or the web viewer here): exactly the files named,
never a folder listing, with the CORS headers a web viewer on another origin needs."""

from __future__ import annotations

import contextlib
import functools
import http.server
import shutil
import socket
import threading
import urllib.parse
from collections.abc import Mapping, Sequence
from pathlib import Path

from rrcc.view.recording.viewer import LOOPBACK, ViewerError, free_port, link_host

HOSTED_VIEWER = "https://app.rerun.io/version/{version}/"
"""rerun's hosted web viewer of one release (the recordings' version must match the viewer's)."""


class _Handler(http.server.BaseHTTPRequestHandler):
    """GET and HEAD of the named files; OPTIONS for a browser's preflight; 404 for anything else."""

    def __init__(self, files: Mapping[str, Path], *args, **kwargs):
        self.files = files
        super().__init__(*args, **kwargs)

    def _headers(self, code: int, length: int = 0) -> None:
        self.send_response(code)
        self.send_header("Access-Control-Allow-Origin", "*")
        self.send_header("Access-Control-Allow-Methods", "GET, HEAD, OPTIONS")
        self.send_header("Access-Control-Allow-Headers", "*")
        # a page on the internet (app.rerun.io) fetching from a private address asks for this
        self.send_header("Access-Control-Allow-Private-Network", "true")
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Content-Length", str(length))
        self.end_headers()

    def _file(self) -> Path | None:
        return self.files.get(urllib.parse.unquote(urllib.parse.urlsplit(self.path).path).lstrip("/"))

    def do_OPTIONS(self) -> None:
        self._headers(204)

    def do_HEAD(self) -> None:
        found = self._file()
        self._headers(200, found.stat().st_size) if found else self._headers(404)

    def do_GET(self) -> None:
        found = self._file()
        if found is None:
            self._headers(404)
            return
        self._headers(200, found.stat().st_size)
        # the browser may go away mid-file
        with found.open("rb") as f, contextlib.suppress(BrokenPipeError, ConnectionResetError):
            shutil.copyfileobj(f, self.wfile, 1 << 20)

    def log_message(self, format, *args) -> None:  # quiet: the review prints what matters
        pass


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, address, handler):
        self.address_family = socket.AF_INET6 if ":" in address[0] else socket.AF_INET
        super().__init__(address, handler)


class FileServer:
    """The files ``files`` (URL path -> file) served over HTTP on ``bind``:``port`` (a free port by
    default) from a thread of this process, until :meth:`close`."""

    def __init__(self, files: Mapping[str, Path], *, bind: str = LOOPBACK, port: int | None = None):
        self.files, self.bind = dict(files), bind
        try:
            self._server = _Server((bind, port or free_port(bind)), functools.partial(_Handler, self.files))
        except OSError as err:
            raise ViewerError(f"cannot serve the recordings on {bind}:{port} ({err.strerror or err})") from None
        self.host, self.port = link_host(bind), self._server.server_address[1]
        self._thread = threading.Thread(target=self._server.serve_forever, name="rrcc review files", daemon=True)
        self._thread.start()

    def url(self, name: str) -> str:
        """Where a browser on this machine fetches the file served as ``name``."""
        return f"http://{self.host}:{self.port}/{urllib.parse.quote(name)}"

    @property
    def urls(self) -> list[str]:
        return [self.url(name) for name in self.files]

    def close(self) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join()

    def __enter__(self) -> FileServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def viewer_link(viewer: str, urls: Sequence[str]) -> str:
    """The web viewer page ``viewer`` opening every recording in ``urls`` (one ``url`` parameter
    each, which rerun's web viewer reads), its state not persisted in the browser."""
    return viewer + "?" + urllib.parse.urlencode([("url", u) for u in urls] + [("persist", "0")])


def serve_names(files: Sequence[Path]) -> dict[str, Path]:
    """A URL path for each file: its path below the files' deepest common folder (the run folder
    for one run, the folder of the runs for several), so that names say run and seed."""
    resolved = [Path(f).resolve() for f in files]
    if len(resolved) == 1:
        return {f"{resolved[0].parent.name}/{resolved[0].name}": resolved[0]}
    common = Path(*Path(resolved[0]).parts[: _common_depth([f.parent.parts for f in resolved])])
    return {f.relative_to(common).as_posix(): f for f in resolved}


def _common_depth(parts: list[tuple[str, ...]]) -> int:
    depth = 0
    while all(len(p) > depth for p in parts) and len({p[depth] for p in parts}) == 1:
        depth += 1
    return depth
