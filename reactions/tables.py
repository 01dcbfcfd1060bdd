"""Solver results as tidy pandas tables: one row per (time, species).

Every result's ``.to_pandas()`` goes through :func:`moments_frame`, so the
ODE, SSA, LNA and CME tables share one layout, the layout of the ``crn``
command's ``moments.csv``:

* ``time_s`` (float64): the grid time, s;
* ``species`` (strings; pandas' default string dtype, ``object`` in pandas 2):
  the species name;
* ``mean`` (float64): the mean count (the ODE's deterministic count);
* ``sd`` (float64): the standard deviation of the count, only where the
  method has one (SSA: sample sd; LNA: the LNA's; CME: exact);
* further float64 columns a method adds (SSA quantiles ``q0.05`` ...).

Rows are time-major (all species at the first time, then the next), in the
network's species order.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def moments_frame(
    times: np.ndarray,
    species: tuple[str, ...],
    mean: np.ndarray,
    sd: np.ndarray | None = None,
    extra: Mapping[str, np.ndarray] | None = None,
):
    """A tidy DataFrame of per-time, per-species statistics.

    Args:
        times: Grid times (s), shape (K,).
        species: Species names, n of them.
        mean: Mean counts, (K, n).
        sd: Standard deviations, (K, n), or None for no ``sd`` column.
        extra: More (K, n) arrays, one column each, in the given order.

    Returns:
        A :class:`pandas.DataFrame` with ``K * n`` rows.
    """
    import pandas as pd

    times = np.asarray(times, dtype=float)
    k, n = times.size, len(species)
    columns: dict[str, object] = {
        "time_s": np.repeat(times, n),
        "species": np.tile(np.array(species, dtype=object), k),
        "mean": np.asarray(mean, dtype=float).reshape(k * n),
    }
    if sd is not None:
        columns["sd"] = np.asarray(sd, dtype=float).reshape(k * n)
    for name, values in (extra or {}).items():
        columns[name] = np.asarray(values, dtype=float).reshape(k * n)
    return pd.DataFrame(columns)
