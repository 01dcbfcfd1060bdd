"""``python -m experiments`` is the ``swarm-assembly`` command."""

import sys

from experiments.cli import main

sys.exit(main())
