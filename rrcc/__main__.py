"""The ``rrcc`` command's entry point: ``python -m rrcc`` or the console script."""

import sys

from rrcc.interrupts import quiet_while_loading


def main() -> int:
    # The whole command inside: SIGTERM is a Ctrl-C throughout (training puts its own stop
    # in place while it trains), and there is no moment between loading and running when
    # a signal would end the process with a traceback or without a word.
    with quiet_while_loading():
        cli = __import__("rrcc.cli", fromlist=["main"])
        return cli.main()


if __name__ == "__main__":
    sys.exit(main())
