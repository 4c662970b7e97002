"""rrcc: random rectangular coarse coding + Gibbs sampling (Kimura 2007) on MuJoCo robots."""

import os as _os

# rrcc never renders; without this dm_control probes for an OpenGL backend at import.
_os.environ.setdefault("MUJOCO_GL", "disable")

from rrcc.decisions import Decision, DecisionEnvironment, load  # noqa: E402
from rrcc.taskfile import TaskFileError, TaskSpec  # noqa: E402

__all__ = ["Decision", "DecisionEnvironment", "TaskFileError", "TaskSpec", "load"]
__version__ = "0.1.0"


def __getattr__(name):
    # The agent pulls in numba; import it only when asked for.
    if name == "Agent":
        from rrcc.agent import Agent

        return Agent
    raise AttributeError(f"module 'rrcc' has no attribute {name!r}")
