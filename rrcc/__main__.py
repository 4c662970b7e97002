"""The ``rrcc`` command's entry point: ``python -m rrcc`` or the console script.

Importing the command line loads MuJoCo, dm-control and numba, which takes a
moment; a Ctrl-C (or SIGTERM) in that moment ends the command quietly (exit 130)
instead of with tracebacks from inside those libraries.
"""

import os
import signal
import sys


def _interrupted(signum, frame):
    raise KeyboardInterrupt


def _caused_by_interrupt(err: BaseException | None) -> bool:
    """Whether an import failed because of a KeyboardInterrupt, itself or as the cause
    or context of what it became ("ImportError: initialization failed" from MuJoCo,
    "RuntimeError: Error calling __set_name__" from a class body in numba)."""
    while err is not None:
        if isinstance(err, KeyboardInterrupt):
            return True
        err = err.__cause__ or err.__context__
    return False


def main() -> int:
    previous = signal.signal(signal.SIGTERM, _interrupted)
    try:
        cli = __import__("rrcc.cli", fromlist=["main"])
    except BaseException as err:  # only an interrupt's: anything else is re-raised
        # The interrupt may come wrapped: MuJoCo's initialisation turns it into an
        # ImportError, a class body's __set_name__ into a RuntimeError (seen in numba).
        if not _caused_by_interrupt(err):
            raise
        print("rrcc: interrupted while starting", file=sys.stderr, flush=True)
        # Half-imported libraries may run exit handlers that trip over their own state
        # (seen: a second KeyboardInterrupt at shutdown): leave without them.
        os._exit(130)
    finally:
        signal.signal(signal.SIGTERM, previous)
    return cli.main()


if __name__ == "__main__":
    sys.exit(main())
