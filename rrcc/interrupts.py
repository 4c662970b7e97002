"""Interrupts while the command line loads its libraries: a quiet exit, not tracebacks.

Loading MuJoCo, dm-control and numba takes a moment; a Ctrl-C (or SIGTERM) in that
moment ends the command with exit 130 and one line, instead of with tracebacks from
inside those libraries.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Iterator


def _interrupted(signum, frame):
    raise KeyboardInterrupt


def caused_by_interrupt(err: BaseException | None) -> bool:
    """Whether an import failed because of a KeyboardInterrupt, itself or as the cause
    or context of what it became ("ImportError: initialization failed" from MuJoCo,
    "RuntimeError: Error calling __set_name__" from a class body in numba)."""
    while err is not None:
        if isinstance(err, KeyboardInterrupt):
            return True
        err = err.__cause__ or err.__context__
    return False


@contextlib.contextmanager
def quiet_while_loading() -> Iterator[None]:
    """Inside this block SIGTERM is a KeyboardInterrupt, as Ctrl-C is; an interrupt that
    escapes the block (one that stopped an import) ends the process at once with exit 130
    and one line; any other failure is re-raised."""
    previous = signal.signal(signal.SIGTERM, _interrupted)
    try:
        yield
    except BaseException as err:  # only an interrupt's: anything else is re-raised
        if not caused_by_interrupt(err):
            raise
        print("rrcc: interrupted while starting", file=sys.stderr, flush=True)
        # Half-imported libraries may run exit handlers that trip over their own state
        # (seen: a second KeyboardInterrupt at shutdown): leave without them.
        os._exit(130)
    finally:
        signal.signal(signal.SIGTERM, previous)
