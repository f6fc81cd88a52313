"""``python -m omnid``: the same command line as the ``omnid`` console script."""

import sys

from omnid.cli import main

if __name__ == "__main__":
    sys.exit(main())
