"""95% confidence intervals: over the episodes of one evaluation (`ci95`) and over seeds (`mean_ci`, `interval`).
A rate's bounds are clipped to [0, 1]: with 2 seeds Student's t factor is 12.7, and "18.8 ± 238.2 %" is no interval."""

from __future__ import annotations

import math

LEVEL = 0.95


def ci95(x) -> list[float]:
    """95% interval of the mean of per-episode values (a tensor or a sequence): Wilson's score interval when every
    value is 0 or 1, else the normal approximation, clipped to [0, 1] when every value lies in it."""
    from scipy.stats import binomtest, norm

    xs = [float(v) for v in (x.double().tolist() if hasattr(x, "double") else x)]
    n = len(xs)
    if n < 2:
        return [float("nan"), float("nan")]
    if all(v in (0.0, 1.0) for v in xs):
        ci = binomtest(int(sum(xs)), n).proportion_ci(LEVEL, method="wilson")
        return [float(ci.low), float(ci.high)]
    m = sum(xs) / n
    sd = math.sqrt(sum((v - m) ** 2 for v in xs) / (n - 1))
    half = float(norm.ppf(0.5 + LEVEL / 2)) * sd / math.sqrt(n)
    return list(bounds(m, half, rate=all(0.0 <= v <= 1.0 for v in xs)))


def mean_ci(xs: list[float]) -> tuple[float, float]:
    """Mean and the 95% half-width of the mean over seeds (Student's t); NaN half-width for one seed."""
    n = len(xs)
    m = sum(xs) / n
    if n < 2:
        return m, float("nan")
    from scipy.stats import t

    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1))
    return m, float(t.ppf(0.5 + LEVEL / 2, n - 1)) * sd / math.sqrt(n)


def bounds(m: float, h: float, rate: bool = False) -> tuple[float, float]:
    """``m ± h`` as (low, high); a rate's are clipped to [0, 1] (NaN stays NaN)."""
    lo, hi = m - h, m + h
    if rate and not math.isnan(h):
        lo, hi = max(lo, 0.0), min(hi, 1.0)
    return lo, hi


def interval(xs: list[float], rate: bool = False) -> tuple[float, float, float]:
    """(mean, low, high) over seeds; a rate's bounds are clipped to [0, 1] (NaN bounds for one seed)."""
    m, h = mean_ci(xs)
    return (m, *bounds(m, h, rate))
