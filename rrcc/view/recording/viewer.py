"""Rerun's viewer: started for a Recorder to stream to, or opened on recordings (``rrcc review``)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import rerun as rr


def no_display() -> bool:
    """Whether this is a Linux machine without a display (X or Wayland): no viewer window can open."""
    return sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def spawn_viewer(rec: rr.RecordingStream) -> bool:
    """Start a rerun viewer for ``rec`` to stream to; a warning and False when there is none."""
    if no_display():
        warnings.warn("Recorder: spawn=True but there is no display: not starting a viewer", stacklevel=4)
        return False
    try:
        rec.spawn(connect=False)
    except Exception as err:  # rerun raises RuntimeError or OSError, depending on what is missing
        warnings.warn(f"Recorder: could not start a rerun viewer ({err}); recording without one", stacklevel=4)
        return False
    return True


def viewer_command(paths: Sequence[str | Path]) -> list[str]:
    """The command that opens ``paths`` (``.rrd`` files, or folders searched for them) in rerun's
    viewer, the ``rerun`` executable that ships with rerun-sdk."""
    files: list[Path] = []
    for p in map(Path, paths):
        found = sorted(p.rglob("*.rrd")) if p.is_dir() else [p]
        missing = [f for f in found if not f.is_file()]
        if not found or missing:
            raise FileNotFoundError(f"{p}: no rerun recording (.rrd) there")
        files.extend(found)
    exe = shutil.which("rerun", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    if exe is None:
        import rerun_cli

        bundled = Path(rerun_cli.__file__).parent / "rerun"
        if not bundled.is_file():
            raise FileNotFoundError("no rerun viewer: neither a `rerun` executable on PATH nor rerun_cli's own")
        exe = str(bundled)
    return [exe, *map(str, files)]


def review(paths: Sequence[str | Path], *, spawn: bool = True) -> None:
    """Open recordings in rerun's viewer: in a process of its own when ``spawn`` (returns at once),
    otherwise in the foreground until the viewer is closed."""
    command = viewer_command(paths)
    if no_display():
        warnings.warn(
            "review: no display here; run `rerun --web-viewer FILE.rrd` and open the printed address, "
            "or copy the .rrd files to a machine with a display",
            stacklevel=2,
        )
    if spawn:
        subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    else:
        subprocess.run(command, check=False)
