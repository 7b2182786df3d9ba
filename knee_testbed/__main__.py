"""``python -m knee_testbed``: the ``knee-testbed`` command line."""

import sys

from knee_testbed.cli import main

if __name__ == "__main__":
    sys.exit(main())
