"""The ``rrcc`` command's entry point: ``python -m rrcc`` or the console script."""

import sys

from rrcc.interrupts import quiet_while_loading


def main() -> int:
    with quiet_while_loading():
        cli = __import__("rrcc.cli", fromlist=["main"])
    return cli.main()


if __name__ == "__main__":
    sys.exit(main())
