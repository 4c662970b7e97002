"""``python -m rrcc.cli``: the command line without the entry point's start-up handling."""

import sys

from rrcc.cli import main

sys.exit(main())
