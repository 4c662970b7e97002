"""The MuJoCo that rrcc runs on, and what to say when it cannot load.

rrcc needs the MuJoCo its dm_control was built for (pyproject.toml pins the pair).
Installing a package that pins another MuJoCo into the same environment (metaworld
pins ``mujoco==3.3.0``) replaces part of it: afterwards ``import mujoco`` fails with
``OSError: libmujoco.so.4.1.0: cannot open shared object file``. ``mujoco_failure``
turns that into one line naming the broken package and the command that mends it.
Light: ``import rrcc`` imports it before anything else, so it imports ``importlib.metadata``
``re`` and ``traceback`` only when asked (a Ctrl-C at start-up finds nothing of it running).
"""

from __future__ import annotations

_LIBRARY = r"libmujoco\.so\.(\d+(?:\.\d+)*)|mujoco(?:\.|-)(\d+\.\d+\.\d+)\.(?:dll|dylib)"
"""The library's file name in the loader's message, and the version in it."""


def mujoco_failure(err: BaseException) -> str | None:
    """A one-line diagnosis when ``err`` (raised while importing) is MuJoCo failing to load:
    ``rrcc: MuJoCo cannot load (WHY): reinstall mujoco X (pip install ...)``; None for any
    other error."""
    import re
    import traceback

    if not isinstance(err, (OSError, ImportError)):
        return None
    text = str(err).strip()
    frames = traceback.extract_tb(err.__traceback__)
    if "libmujoco" not in text and not any("/mujoco/" in frame.filename.replace("\\", "/") for frame in frames):
        return None
    found = re.search(_LIBRARY, text)
    version = next((v for v in found.groups() if v), None) if found else None
    version = version or _version("mujoco-core") or _version("mujoco") or "of dm-control's release"
    installed = ", ".join(f"{name} {v}" for name in ("mujoco", "mujoco-core", "dm-control") if (v := _version(name)))
    needs = _requirement("dm-control", "mujoco")
    context = "; ".join(part for part in (f"installed: {installed}" if installed else "", needs) if part)
    return (
        f"rrcc: MuJoCo cannot load ({text}{'; ' + context if context else ''}): reinstall mujoco {version} "
        f"({reinstall(version)})"
    )


def reinstall(version: str) -> str:
    """The pip command that puts MuJoCo ``version`` back whole. From 4.0 MuJoCo is three
    distributions sharing the ``mujoco`` package folder, and an older monolithic ``mujoco``
    installed over them lists their files as its own: reinstalling over it loses files again
    (seen with 3.3.0 over 4.1.0), so it is uninstalled first, then the three are put back
    without their dependencies."""
    if not version[:1].isdigit() or int(version.split(".")[0]) < 4:
        return f'pip install --force-reinstall "mujoco=={version}"'
    names = " ".join(f'"{name}=={version}"' for name in ("mujoco-core", "mujoco-studio", "mujoco"))
    return f"pip uninstall -y mujoco && pip install --force-reinstall --no-deps {names}"


def _version(distribution: str) -> str | None:
    """The installed version of a distribution, or None."""
    import importlib.metadata

    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def _requirement(distribution: str, on: str) -> str:
    """``"dm-control 1.0.53 needs mujoco>=4.1.0"``: what an installed distribution requires of
    another, from its metadata ("" when it is not installed or requires nothing of it)."""
    import importlib.metadata
    import re

    try:
        requires = importlib.metadata.requires(distribution) or []
    except importlib.metadata.PackageNotFoundError:
        return ""
    wanted = [r.split(";")[0].replace(" ", "") for r in requires if re.match(rf"{on}\b(?![-_.\w])", r)]
    return f"{distribution} {_version(distribution)} needs {', '.join(wanted)}" if wanted else ""
