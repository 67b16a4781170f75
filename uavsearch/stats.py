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


# Two-sided 95% Student t quantiles t_{0.975, df} for df = 1..30; beyond, a Cornish-Fisher expansion (error < 1e-4).
_T975 = (12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281, 2.2010, 2.1788, 2.1604,
         2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860, 2.0796, 2.0739, 2.0687, 2.0639, 2.0595, 2.0555,
         2.0518, 2.0484, 2.0452, 2.0423)


def t_quantile_975(df: int) -> float:
    if df <= len(_T975):
        return _T975[df - 1]
    z = Z95
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def t_halfwidth(values) -> float:
    """Half-width of the Student-t 95% interval of the mean; NaN for fewer than 2 values."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return math.nan
    return t_quantile_975(len(v) - 1) * float(v.std(ddof=1)) / math.sqrt(len(v))
