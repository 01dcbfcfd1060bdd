"""Bounds of what the reaction solvers are asked to compute (one line each when exceeded).

Kept free of heavy imports so that the command line can read them when it
builds its parser.
"""

MAX_T_END_S = 1e9
"""Longest end time of a solve, s (about 32 years)."""
MIN_POINTS = 2
"""Fewest output times: 0 and T."""
MAX_POINTS = 100_000
"""Most output times of a solve."""
MAX_TRAJECTORIES = 1_000_000
"""Most SSA trajectories of one ensemble."""
MAX_INITIAL_COUNT = 10**9
"""Largest initial count of a species: beyond, an exact SSA is hopeless and
propensities lose integer precision."""
MAX_SSA_EVENTS = 100_000_000
"""Most reaction events of one SSA ensemble (all trajectories): about ten seconds
of work; beyond, the solve stops with a one-line error suggesting ode or lna."""
