"""Test-wide setup: ``tests/`` on the import path, for the sweep fixtures' job targets.

Sweeps import their ``kind = "python"`` targets by name (``sweep_fixtures.toy_jobs:
birth_curve``) in the test process, in its worker processes and in the
subprocesses some tests start, so the folder goes on ``sys.path`` and on
``PYTHONPATH``.
"""

import os
import sys
from pathlib import Path

TESTS = str(Path(__file__).resolve().parent)
if TESTS not in sys.path:
    sys.path.insert(0, TESTS)
os.environ["PYTHONPATH"] = os.pathsep.join(
    [TESTS, *([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])]
)
