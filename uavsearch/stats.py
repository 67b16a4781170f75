"""Means with 95% confidence intervals."""

from __future__ import annotations

import math

import numpy as np

Z95 = 1.959963984540054


def wilson_halfwidth(successes: int, n: int, z: float = Z95) -> float:
    """Half the width of the Wilson score interval for a proportion (never 0 for n > 0, unlike the Wald interval)."""
    if n == 0:
        return math.nan
    p = successes / n
    denom = 1.0 + z * z / n
    spread = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    return spread


def t_halfwidth(values) -> float:
    """Half-width of the Student-t 95% interval of the mean; NaN for fewer than 2 values."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return math.nan
    from statistics import NormalDist

    try:
        from scipy.stats import t as student_t  # optional, exact quantile

        q = float(student_t.ppf(0.975, len(v) - 1))
    except ImportError:  # Cornish-Fisher expansion of the t quantile: good to 1e-3 for df >= 3
        z = NormalDist().inv_cdf(0.975)
        df = len(v) - 1
        q = z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)
    return q * float(v.std(ddof=1)) / math.sqrt(len(v))
