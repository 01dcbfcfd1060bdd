"""What the acceptance-check commands share: the every-fault level and their output.

``python -m experiments.liveness_checks`` and ``python -m
experiments.stochastic_fault_checks`` measure the claims the documentation
makes about robots that keep moving and about the stochastic strategy under
faults. Both run with every fault on at the same levels and print one JSON
object a line (also appended to ``--out``), so their rows can be collected
and compared.
"""

from __future__ import annotations

import json

from abm.scenario import Faults

ALL_FAULTS = Faults(
    packet_loss=0.1,
    direction_noise=0.05,
    ir_noise=True,
    magnet_failure_rate=1e-3,
    breakdown_rate=5e-5,
)
"""Every fault on, at levels that leave most robots working for a simulated hour."""


def emit(row: dict, out: str | None) -> None:
    """Print ``row`` as one JSON line and append it to ``out`` (when given)."""
    line = json.dumps(row, sort_keys=True)
    print(line, flush=True)
    if out:
        with open(out, "a", encoding="utf-8") as fh:
            fh.write(line + "\n")
