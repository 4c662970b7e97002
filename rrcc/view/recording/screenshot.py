"""Pictures of the web viewer once every chunk has loaded: rerun's web viewer in headless
Chromium, driven by playwright (the optional extra ``review``; the system's Chromium, software
WebGL, no network but this machine's servers).

A page counts as loaded when three things hold at once: every recording file has reached the
browser whole (its HTTP response as long as the file), the viewer's own list of sources still
loading is empty (its Viewer Control state, read from the page), and two pictures taken a
moment apart are identical (the views have drawn what arrived). The blueprint follows the
data to its end, so the last pictures do not move.
"""

from __future__ import annotations

import dataclasses
import io
import shutil
import time
import urllib.parse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rrcc.view.recording.viewer import ViewerError

CHROMIUM_ARGS = (
    "--no-sandbox",
    "--use-gl=angle",
    "--use-angle=swiftshader",  # software WebGL: no GPU needed
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-default-apps",
    "--disable-sync",
    "--no-first-run",
    "--no-default-browser-check",
)
VIEWPORT = (1280, 800)
"""The browser window of one page, in CSS pixels."""


@dataclasses.dataclass(frozen=True)
class Page:
    """One web viewer page to picture: its URL and the recording files it loads (URL -> bytes)."""

    url: str
    files: dict[str, int]


@dataclasses.dataclass(frozen=True)
class Capture:
    """A page once loaded: its picture (height, width, 3 uint8), the views the viewer showed
    (name -> the reports they gave: empty when healthy), the recordings it held and the seconds
    it took."""

    image: np.ndarray
    views: dict[str, list[str]]
    recordings: int
    seconds: float


def chromium() -> str:
    """The system's Chromium; ViewerError saying how to install it when there is none."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    if Path("/usr/bin/chromium").is_file():
        return "/usr/bin/chromium"
    raise ViewerError("screenshots need Chromium: install the system's (Debian: apt-get install chromium)")


def capture(pages: Sequence[Page], *, viewport: tuple[int, int] = VIEWPORT, timeout: float = 600.0) -> list[Capture]:
    """Each page loaded in headless Chromium (one after the other, in one browser that may reach
    only the servers the pages name) and pictured once loaded; ViewerError if one has not loaded
    after ``timeout`` seconds or the viewer crashed."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise ViewerError("screenshots need playwright: pip install 'rrcc[review]'") from None
    executable = chromium()
    allowed = {_origin(u) for page in pages for u in (page.url, *page.files)}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable, args=list(CHROMIUM_ARGS), headless=True)
        try:
            context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]}, device_scale_factor=1)
            context.route("**/*", lambda r: r.continue_() if _origin(r.request.url) in allowed else r.abort())
            return [_capture(context, page, timeout) for page in pages]
        finally:
            browser.close()


def _capture(context, page: Page, timeout: float) -> Capture:
    """One page in a tab of its own (the viewer's code compiled once for all, in one context)."""
    received: dict[str, int] = {}

    def finished(request) -> None:
        if request.url in page.files:
            received[request.url] = request.sizes()["responseBodySize"]

    start = time.monotonic()
    tab = context.new_page()
    try:
        tab.on("requestfinished", finished)
        tab.goto(page.url)
        tab.wait_for_function("window._handle !== undefined", timeout=timeout * 1000)
        state, image = _wait_loaded(tab, page, received, start + timeout)
        return Capture(image, state["views"], state["recordings"], time.monotonic() - start)
    finally:
        tab.close()


def _wait_loaded(tab, page: Page, received: dict[str, int], deadline: float) -> tuple[dict, np.ndarray]:
    """Poll the page until its files are in, the viewer loads nothing more and the picture holds
    still; the viewer's state and the picture then."""
    previous = None
    while True:
        if tab.evaluate("window._handle.has_panicked()"):
            raise ViewerError(f"{page.url}: the web viewer crashed ({tab.evaluate('window._handle.panic_message()')})")
        state = viewer_state(bytes(tab.evaluate("Array.from(window._handle.viewer_state())")))
        whole = all(received.get(url) == size for url, size in page.files.items())
        if whole and not state["loading"] and state["recordings"] >= 1:
            picture = tab.screenshot(type="png")
            if picture == previous:
                return state, _decode_png(picture)
            previous = picture
        else:
            previous = None
        if time.monotonic() > deadline:
            missing = {u: (received.get(u, 0), s) for u, s in page.files.items() if received.get(u) != s}
            raise ViewerError(
                f"{page.url}: not loaded in time (files short of their size: {missing or 'none'}; "
                f"the viewer still loading: {state['loading'] or 'nothing'})"
            )
        time.sleep(0.5)


def viewer_state(encoded: bytes) -> dict:
    """What the web viewer reports of itself (``WebHandle.viewer_state``, an encoded Viewer Control
    ``GetStateResponse``): the sources still loading, the recordings open, the views and their reports.

    rerun-sdk 0.41's Python client reads this state as JSON over gRPC, which a page does not
    serve; the page hands it over as protobuf bytes, decoded here by field number (3 recordings,
    5 views: 3 name, 6 reports; 7 sources loading: 1 name), as rerun 0.41 numbers them.
    """
    fields = _fields(encoded)
    views = {}
    for view in fields.get(5, []):
        inner = _fields(view)
        name = _text(inner.get(3, [b""])[0])
        views[name] = [_text(b) for r in inner.get(6, []) for b in _fields(r).get(2, [])]
    return {
        "recordings": len(fields.get(3, [])),
        "views": views,
        "loading": [_text(_fields(s).get(1, [b""])[0]) for s in fields.get(7, [])],
    }


def _fields(data: bytes) -> dict[int, list]:
    """A protobuf message's fields by number: varints as ints, length-delimited fields as bytes."""
    out: dict[int, list] = {}
    i = 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(data, i)
        elif wire == 2:
            length, i = _varint(data, i)
            value, i = data[i : i + length], i + length
        elif wire in (1, 5):
            width = 8 if wire == 1 else 4
            value, i = data[i : i + width], i + width
        else:
            raise ViewerError(f"the web viewer's state: unexpected protobuf wire type {wire}")
        out.setdefault(number, []).append(value)
    return out


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def _text(value) -> str:
    return value.decode(errors="replace") if isinstance(value, bytes) else str(value)


def _origin(url: str) -> str:
    parts = urllib.parse.urlsplit(url)
    return f"{parts.scheme}://{parts.netloc}"


def _decode_png(data: bytes) -> np.ndarray:
    import matplotlib.image

    return (matplotlib.image.imread(io.BytesIO(data), format="png")[..., :3] * 255).round().astype(np.uint8)


def side_by_side(images: Sequence[np.ndarray], path: Path, *, gap: int = 8) -> Path:
    """The pictures in a row (white between them), written as a PNG at ``path``."""
    import matplotlib.image

    height = max(i.shape[0] for i in images)
    padded = [np.pad(i, ((0, height - i.shape[0]), (0, 0), (0, 0)), constant_values=255) for i in images]
    spacer = np.full((height, gap, 3), 255, np.uint8)
    row = np.hstack([x for image in padded for x in (image, spacer)][:-1])
    path.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(path, row)
    return path
