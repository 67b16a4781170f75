from __future__ import annotations

import math

import numpy as np
import pytest

from uavsearch.stats import t_halfwidth, wilson_halfwidth


def test_wilson_halfwidth_known_value():
    # 50 of 100: Wilson interval [0.4038, 0.5962]
    assert wilson_halfwidth(50, 100) == pytest.approx((0.5962 - 0.4038) / 2, abs=2e-4)


def test_wilson_is_positive_at_the_edges_and_shrinks_with_n():
    assert wilson_halfwidth(0, 20) > 0 and wilson_halfwidth(20, 20) > 0
    assert wilson_halfwidth(10, 20) > wilson_halfwidth(100, 200) > wilson_halfwidth(1000, 2000)
    assert math.isnan(wilson_halfwidth(0, 0))


def test_t_halfwidth_matches_the_t_quantile():
    v = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    # t_{0.975, 4} = 2.7764; sd = 1.5811; n = 5
    assert t_halfwidth(v) == pytest.approx(2.7764 * 1.5811 / math.sqrt(5), rel=2e-3)
    assert math.isnan(t_halfwidth([1.0]))
