"""The experiments' statistics: every finding as an estimate with its 95% interval.

One module for all six experiments, so that every finding in every
``findings.json`` is computed the same way and says how:

- a mean of replicates: :func:`mean_finding` (bias-corrected and accelerated
  bootstrap, ``scipy.stats.bootstrap``, :data:`RESAMPLES` resamples, seeded);
  when every replicate has the same value the bootstrap is degenerate, and a
  yield that sits at 0 or at 1 in every replicate gets the Wilson interval of
  the fraction of replicates at that bound, which bounds the mean;
- a median (completion times): :func:`median_finding` (percentile bootstrap);
- a proportion of replicates: :func:`proportion_finding` (Wilson score);
- a difference of two independent groups' means (planned minus stochastic,
  optimum minus default): :func:`difference_finding` (two-sample BCa
  bootstrap, each group resampled on its own);
- where a difference between two strategies along a fault axis first reaches
  zero: :func:`crossover_finding` (bootstrap of the linearly interpolated
  zero crossing), or, when it never does, the interval that excludes it.

A finding is a plain dict (JSON-ready) with ``text``, ``estimate``,
``ci_low``, ``ci_high``, ``n``, ``method`` and ``status``. ``status`` is
``"ok"`` for a result; anything else (a smoke run, no completions, too few
replicates for an interval) says why the numbers are not a result, and
``text`` then says so too and states no number as a finding. Every
resampling draws from a generator seeded from the finding's label, so the
same data give the same bytes.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections.abc import Sequence

import numpy as np
from scipy import stats as _stats

RESAMPLES = 9999
"""Bootstrap resamples of every interval."""
CONFIDENCE = 0.95
MIN_REPLICATES = 10
"""Fewest replicates behind a finding that is stated as a result."""
Z = float(_stats.norm.ppf(0.5 + CONFIDENCE / 2))

OK = "ok"
SMOKE = "smoke run"


def seed_for(label: str, seed: int = 0) -> np.random.Generator:
    """A generator seeded from a finding's label (stable across runs and machines)."""
    digest = hashlib.sha256(f"{seed}:{label}".encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def fmt(value: float | None, digits: int = 3) -> str:
    """A number to ``digits`` significant figures, or ``'n/a'``."""
    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{value:.{digits}g}"


def wilson(successes: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval of a proportion ``successes / n`` (``n >= 1``)."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    z = float(_stats.norm.ppf(0.5 + confidence / 2))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _values(values: Sequence[float]) -> np.ndarray:
    x = np.asarray(values, dtype=float)
    return x[np.isfinite(x)]


def _bootstrap(samples: tuple[np.ndarray, ...], statistic, rng: np.random.Generator,
               method: str = "BCa") -> tuple[float, float]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = _stats.bootstrap(samples, statistic, n_resamples=RESAMPLES,
                               confidence_level=CONFIDENCE, method=method, vectorized=True,
                               rng=rng)
    low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if not (math.isfinite(low) and math.isfinite(high)) and method == "BCa":
        return _bootstrap(samples, statistic, rng, "percentile")
    return low, high


def _mean(x, axis=-1):
    return np.mean(x, axis=axis)


def _median(x, axis=-1):
    return np.median(x, axis=axis)


def finding(text: str, estimate: float | None, ci_low: float | None, ci_high: float | None,
            n: int, method: str, status: str = OK, **extra) -> dict:
    """A finding object (``extra`` keys are kept: ``quantity``, ``group``, ...)."""
    def num(v):
        return None if v is None or not math.isfinite(float(v)) else float(v)

    return {"text": text, "estimate": num(estimate), "ci_low": num(ci_low),
            "ci_high": num(ci_high), "n": int(n), "method": method, "status": status, **extra}


def _not_a_result(claim: str, n: int, why: str, smoke: bool, method: str, **extra) -> dict:
    status = f"{why}: smoke run" if smoke else why
    tail = "smoke run, not a result" if smoke else "not a result"
    return finding(f"{claim}: {why} (n={n}); {tail}.", None, None, None, n, method,
                   status, **extra)


def _stated(claim: str, est: float, lo: float, hi: float, n: int, method: str, smoke: bool,
            unit: str = "", **extra) -> dict:
    u = f" {unit}" if unit else ""
    text = f"{claim}: {fmt(est)}{u} (95% CI {fmt(lo)} to {fmt(hi)}{u}; n={n})"
    if smoke:
        return finding(f"{text}; smoke run, not a result.", est, lo, hi, n, method, SMOKE,
                       **extra)
    return finding(f"{text}.", est, lo, hi, n, method, OK, **extra)


def interval_finding(claim: str, est: float, lo: float, hi: float, n: int, method: str, *,
                     smoke: bool = False, why_undefined: str = "undefined", n_of: str = "",
                     **extra) -> dict:
    """A figure whose 95% interval was computed elsewhere (a bootstrap over ``n``).

    Stated with its interval; not a result where the figure is not finite
    (``why_undefined``), in a smoke run, or from fewer than MIN_REPLICATES.
    ``n_of`` names what ``n`` counts where it is not replicates (``"runs"``).
    """
    count = f"n={n} {n_of}" if n_of else f"n={n}"
    if est is None or not math.isfinite(est):
        return _not_a_result(claim, n, why_undefined, smoke, method, **extra)
    if smoke or n < MIN_REPLICATES:
        why = SMOKE if smoke else "too few replicates for an interval"
        return finding(f"{claim}: {fmt(est)} ({count}); {why}, not a result.", est, lo, hi, n,
                       method, why, **extra)
    return finding(f"{claim}: {fmt(est)} (95% CI {fmt(lo)} to {fmt(hi)}; {count}).", est, lo,
                   hi, n, method, OK, **extra)


def mean_finding(claim: str, values: Sequence[float], *, bounded: tuple[float, float] | None
                 = None, smoke: bool = False, completions: bool = True, unit: str = "",
                 **extra) -> dict:
    """The mean of replicate values with its 95% BCa bootstrap interval.

    Args:
        claim: What is estimated, e.g. ``"mean final yield, 8 robots, planned"``.
        values: One value per replicate (NaN dropped).
        bounded: The range of a value (``(0, 1)`` for a yield): when every
            replicate sits at one end, the interval is the Wilson interval of
            the fraction of replicates there, which bounds the mean.
        smoke: Values from a smoke run (small settings): never a result.
        completions: The values measure completions (yields), so all zeros
            means nothing completed.
    """
    x = _values(values)
    n = int(x.size)
    method = f"bootstrap BCa of the mean, scipy.stats.bootstrap, {RESAMPLES} resamples, seeded"
    if completions and n and not np.any(x > 0):
        if smoke or n < MIN_REPLICATES:
            return _not_a_result(claim, n, "no completions", smoke, method, **extra)
        _lo, hi = wilson(0, n)
        text = (f"{claim}: 0 — no replicate completed a product (n={n}; 95% Wilson upper bound "
                f"on the fraction of replicates with a completion {fmt(hi)}, which bounds the "
                "mean).")
        return finding(text, 0.0, 0.0, hi, n, "Wilson score interval of the fraction of "
                       "replicates with a completion (bounds the mean)", "no completions",
                       **extra)
    if n < MIN_REPLICATES:
        return _not_a_result(claim, n, f"too few replicates for an interval (< "
                             f"{MIN_REPLICATES})", smoke, method, **extra)
    est = float(x.mean())
    if np.all(x == x[0]):
        if bounded is not None and x[0] in bounded:
            at = int(n)
            lo, hi = wilson(at, n)
            if x[0] == bounded[1]:
                lo, hi = bounded[0] + (bounded[1] - bounded[0]) * lo, bounded[1]
            else:
                lo, hi = bounded[0], bounded[0] + (bounded[1] - bounded[0]) * (1 - lo)
            return _stated(claim, est, lo, hi, n, f"every replicate at {fmt(x[0])}: Wilson score "
                           "interval of the fraction of replicates there (bounds the mean)",
                           smoke, unit, **extra)
        return _stated(claim, est, est, est, n, "every replicate equal: degenerate interval",
                       smoke, unit, **extra)
    lo, hi = _bootstrap((x,), _mean, seed_for(claim))
    return _stated(claim, est, lo, hi, n, method, smoke, unit, **extra)


def median_finding(claim: str, values: Sequence[float], *, smoke: bool = False,
                   unit: str = "s", **extra) -> dict:
    """The median of replicate values (NaN dropped) with a 95% percentile bootstrap interval."""
    x = _values(values)
    n = int(x.size)
    method = (f"percentile bootstrap of the median, scipy.stats.bootstrap, {RESAMPLES} "
              "resamples, seeded")
    if n < MIN_REPLICATES or (smoke and n < 2):
        why = "no completions" if n == 0 else (f"too few replicates for an interval (< "
                                               f"{MIN_REPLICATES})")
        return _not_a_result(claim, n, why, smoke, method, **extra)
    est = float(np.median(x))
    if np.all(x == x[0]):
        return _stated(claim, est, est, est, n, "every replicate equal: degenerate interval",
                       smoke, unit, **extra)
    lo, hi = _bootstrap((x,), _median, seed_for(claim), "percentile")
    return _stated(claim, est, lo, hi, n, method, smoke, unit, **extra)


def proportion_finding(claim: str, successes: int, n: int, *, smoke: bool = False,
                       **extra) -> dict:
    """A proportion of replicates with its 95% Wilson score interval."""
    method = "Wilson score interval"
    if n < MIN_REPLICATES or (smoke and successes == 0):
        why = "no completions" if successes == 0 else (f"too few replicates for an interval "
                                                       f"(< {MIN_REPLICATES})")
        return _not_a_result(claim, n, why, smoke, method, **extra)
    lo, hi = wilson(int(successes), int(n))
    out = _stated(claim, successes / n, lo, hi, n, method, smoke, **extra)
    out["text"] = out["text"].replace(f"{claim}: ", f"{claim}: {successes} of {n}, ", 1)
    return out


def _diff(a, b, axis=-1):
    return np.mean(a, axis=axis) - np.mean(b, axis=axis)


def difference_finding(claim: str, a: Sequence[float], b: Sequence[float], *,
                       smoke: bool = False, completions: bool = True, unit: str = "",
                       **extra) -> dict:
    """Mean of ``a`` minus mean of ``b`` (independent replicates), two-sample BCa bootstrap."""
    x, y = _values(a), _values(b)
    n = int(min(x.size, y.size))
    method = (f"two-sample bootstrap BCa of the difference of means (each group resampled on "
              f"its own), scipy.stats.bootstrap, {RESAMPLES} resamples, seeded")
    extra = {"n_a": int(x.size), "n_b": int(y.size), **extra}
    if completions and not (np.any(x > 0) or np.any(y > 0)):
        return _not_a_result(claim, n, "no completions in either group", smoke, method, **extra)
    if n < MIN_REPLICATES or n < 2:
        return _not_a_result(claim, n, f"too few replicates for an interval (< "
                             f"{MIN_REPLICATES})", smoke, method, **extra)
    est = float(x.mean() - y.mean())
    if np.all(x == x[0]) and np.all(y == y[0]):
        return _stated(claim, est, est, est, n, "every replicate of each group equal: "
                       "degenerate interval", smoke, unit, **extra)
    lo, hi = _bootstrap((x, y), _diff, seed_for(claim))
    return _stated(claim, est, lo, hi, n, method, smoke, unit, **extra)


def zero_crossing(levels: np.ndarray, diffs: np.ndarray) -> float:
    """First level where ``diffs`` reaches 0 (linear interpolation); ``inf`` if never.

    A difference already ``<= 0`` at the first level crosses there.
    """
    for i, d in enumerate(diffs):
        if d <= 0:
            if i == 0:
                return float(levels[0])
            d0 = diffs[i - 1]
            return float(levels[i - 1] + d0 / (d0 - d) * (levels[i] - levels[i - 1]))
    return math.inf


def crossover_finding(claim: str, levels: Sequence[float], a: Sequence[Sequence[float]],
                      b: Sequence[Sequence[float]], *, smoke: bool = False,
                      **extra) -> dict:
    """Where mean(a) - mean(b) first reaches zero along ``levels``, with a 95% interval.

    Args:
        claim: E.g. ``"crossover of planned and stochastic along packet loss"``.
        levels: The fault levels, increasing.
        a, b: Per level, the replicate values of each strategy (``a`` the
            one ahead at the first level, e.g. planned).

    Each bootstrap resample draws every (level, strategy) group's replicates
    with replacement and locates the interpolated zero crossing of the
    difference of means; the interval is the 2.5-97.5% range of those
    crossings, a resample without crossing counting as beyond the last level.
    When the observed difference never reaches zero, the crossover is
    declared excluded over the range tried if at every level the difference's
    own 95% interval lies above zero; the finding's interval is then that of
    the level where the difference comes closest to zero.
    """
    xs = np.asarray(levels, dtype=float)
    groups_a = [_values(v) for v in a]
    groups_b = [_values(v) for v in b]
    n = int(min(min(g.size for g in groups_a), min(g.size for g in groups_b)))
    method = (f"bootstrap of the linearly interpolated zero crossing of the difference of "
              f"means, every (level, strategy) group resampled on its own, {RESAMPLES} "
              "resamples, seeded; percentile interval")
    span = f"{fmt(xs[0])} to {fmt(xs[-1])}"
    extra = {"levels": xs.tolist(), **extra}
    if not any(np.any(g > 0) for g in [*groups_a, *groups_b]):
        return _not_a_result(claim, n, "no completions", smoke, method, **extra)
    if n < MIN_REPLICATES:
        return _not_a_result(claim, n, f"too few replicates for an interval (< "
                             f"{MIN_REPLICATES})", smoke, method, **extra)
    diffs = np.array([ga.mean() - gb.mean() for ga, gb in zip(groups_a, groups_b, strict=True)])
    point = zero_crossing(xs, diffs)
    rng = seed_for(claim)
    boot_d = np.empty((RESAMPLES, xs.size))
    for j, (ga, gb) in enumerate(zip(groups_a, groups_b, strict=True)):
        ia = rng.integers(0, ga.size, (RESAMPLES, ga.size))
        ib = rng.integers(0, gb.size, (RESAMPLES, gb.size))
        boot_d[:, j] = ga[ia].mean(axis=1) - gb[ib].mean(axis=1)
    crossings = np.array([zero_crossing(xs, row) for row in boot_d])
    share = float(np.isfinite(crossings).mean())
    extra = {**extra, "bootstrap_share_crossing": share}
    if math.isfinite(point):
        lo, hi = np.quantile(crossings, [0.025, 0.975])
        hi_text = fmt(hi) if math.isfinite(hi) else f"beyond {fmt(xs[-1])}"
        text = (f"{claim}: the difference reaches 0 at {fmt(point)} (95% CI {fmt(lo)} to "
                f"{hi_text}; n={n} per point; {share:.0%} of resamples cross within "
                f"{span})")
        status = SMOKE if smoke else OK
        text += "; smoke run, not a result." if smoke else "."
        return finding(text, point, lo, hi if math.isfinite(hi) else None, n, method, status,
                       **extra)
    lows = np.quantile(boot_d, 0.025, axis=0)
    highs = np.quantile(boot_d, 0.975, axis=0)
    k = int(np.argmin(lows))
    excluded = bool(np.all(lows > 0))
    verdict = (f"excluded over {span}: at every level the difference's 95% interval lies above "
               f"0, closest at {fmt(xs[k])} ({fmt(diffs[k])}, 95% CI {fmt(lows[k])} to "
               f"{fmt(highs[k])})" if excluded else
               f"not reached over {span}, but not excluded: at {fmt(xs[k])} the difference is "
               f"{fmt(diffs[k])} (95% CI {fmt(lows[k])} to {fmt(highs[k])}), and {share:.0%} "
               "of resamples cross")
    text = f"{claim}: {verdict} (n={n} per point)"
    status = SMOKE if smoke else OK
    text += "; smoke run, not a result." if smoke else "."
    return finding(text, diffs[k], lows[k], highs[k], n, method
                   + "; excluded when every level's percentile interval of the difference "
                   "lies above 0", status, crossover="excluded" if excluded else "not reached",
                   at_level=float(xs[k]), **extra)


def is_result(item: dict) -> bool:
    """Whether a finding is stated as a result (``status == "ok"``)."""
    return item.get("status") == OK
