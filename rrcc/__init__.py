"""rrcc: random rectangular coarse coding + Gibbs sampling (Kimura 2007) on MuJoCo robots.

The package's names are resolved on first use, so that ``import rrcc`` (and the
``rrcc`` command, before it knows what to do) loads neither MuJoCo nor numba:
``rrcc.load``, ``rrcc.Agent``, ``rrcc.TaskFileError``, ...
"""

import importlib as _importlib
import os as _os

from rrcc import versions as _versions

# rrcc never renders; without this dm_control probes for an OpenGL backend at import.
_os.environ.setdefault("MUJOCO_GL", "disable")

_HOMES = {
    "Decision": "rrcc.env.environment",
    "DecisionEnvironment": "rrcc.env.environment",
    "load": "rrcc.env.environment",
    "TaskFileError": "rrcc.env.taskfile",
    "TaskSpec": "rrcc.env.taskfile",
    "Agent": "rrcc.agent.actor",
}
__all__ = sorted(_HOMES)
__version__ = "0.1.0"


def __getattr__(name):
    if name in _HOMES:
        try:
            module = _importlib.import_module(_HOMES[name])
        except OSError as err:  # MuJoCo's library did not load: say which package to mend
            broken = _versions.mujoco_failure(err)
            if broken is None:
                raise
            raise ImportError(broken) from err
        value = getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rrcc' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_HOMES])
