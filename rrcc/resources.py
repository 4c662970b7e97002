"""Where the bundled models and task files are, installed or in a checkout."""

from __future__ import annotations

import importlib.util
from pathlib import Path

_HERE = Path(__file__).resolve().parent


def bundled_dir(kind: str) -> Path:
    """The folder of bundled ``models`` or ``tasks``.

    A wheel carries them inside the package (``rrcc/_bundled``); a source
    checkout or an editable install has them beside the package.
    """
    for candidate in (_HERE / "_bundled" / kind, _HERE.parent / kind):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"rrcc: the bundled {kind!r} folder is missing from this installation")


def bundled_tasks() -> list[str]:
    """Names of the bundled task files (``arm8``, ``rod_maze``, ...), sorted."""
    return sorted(p.stem for p in bundled_dir("tasks").glob("*.toml"))


def is_task_file(name_or_path: str | Path) -> bool:
    """Whether a task argument names a file (a ``.toml`` path, or any existing file) rather
    than a bundled task. A folder is never a task file: a run folder named like a bundled
    task (``rrcc train arm8 --out arm8``) must not shadow it."""
    path = Path(name_or_path)
    return path.suffix == ".toml" or path.is_file()


def task_path(name_or_path: str | Path) -> Path:
    """Resolve a bundled task name or a path to a task file."""
    path = Path(name_or_path)
    if is_task_file(path):
        if not path.is_file():
            raise FileNotFoundError(f"task file {str(path)!r} does not exist")
        return path.resolve()
    bundled = bundled_dir("tasks") / f"{name_or_path}.toml"
    if bundled.is_file():
        return bundled
    raise FileNotFoundError(
        f"unknown task {str(name_or_path)!r}: not a file, and not one of the bundled tasks {', '.join(bundled_tasks())}"
    )


def package_file(reference: str) -> Path:
    """The file that ``"PACKAGE:PATH"`` names: PATH inside the installed Python package
    PACKAGE (``"dm_control:third_party/kinova/jaco_arm.xml"``), used where it is installed.
    ``FileNotFoundError`` (saying which part is missing) if the package or the file is not there."""
    package, _, inner = reference.partition(":")
    try:
        found = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        found = None
    if found is None or not found.submodule_search_locations:
        raise FileNotFoundError(f"{reference!r}: no Python package {package!r} is installed")
    for folder in found.submodule_search_locations:
        candidate = Path(folder) / inner
        if candidate.is_file():
            return candidate.resolve()
    raise FileNotFoundError(
        f"{reference!r}: the installed package {package!r} ({found.submodule_search_locations[0]})"
        f" has no file {inner!r}"
    )
