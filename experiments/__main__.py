"""``python -m aifgraph.experiments``: the ``aifgraph`` command line (`aifgraph.experiments.cli`)."""

import sys

from aifgraph.experiments.cli import main

if __name__ == "__main__":  # a spawned worker process imports this module again: it must not run the CLI
    sys.exit(main())
