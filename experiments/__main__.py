"""``python -m experiments``: the ``aifgraph`` command line (`experiments.cli`)."""

import sys

from experiments.cli import main

if __name__ == "__main__":  # a spawned worker process imports this module again: it must not run the CLI
    sys.exit(main())
