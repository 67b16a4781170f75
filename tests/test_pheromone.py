"""Pheromone map: novelty, capped deposits, and the lazy global decay against explicit evaporation."""

from __future__ import annotations

import numpy as np
import pytest

from uavsearch.game import pheromone as ph
from uavsearch.game import sensors


@pytest.fixture
def fp():
    return sensors.make_footprint(2.0, 1.0, 0.5, 0.01)  # 5 x 5 box, 13 cells


def test_decay_factor():
    assert ph.decay_factor(0.02, 1.0) == pytest.approx(0.98)
    assert ph.decay_factor(0.02, 0.5) ** 2 == pytest.approx(0.98)
    assert ph.decay_factor(0.0, 3.0) == 1.0
    assert ph.decay_factor(0.1, 10.0) == pytest.approx(0.9**10)


def test_novelty_is_one_on_fresh_ground(fp):
    box = np.zeros((5, 5))
    assert ph.novelty(box, 0, 0, fp.mask, fp.n_cells, 1.0) == pytest.approx(1.0)
    assert ph.novelty(box, 0, 0, fp.mask, fp.n_cells, 0.3) == pytest.approx(1.0)


@pytest.mark.parametrize("g", [1.0, 0.5, 1e-3])
def test_novelty_is_zero_just_after_a_full_deposit(fp, g):
    box = np.zeros((5, 5))
    ph.deposit(box, 0, 0, fp.mask, g, 1.0)
    assert ph.novelty(box, 0, 0, fp.mask, fp.n_cells, g) == pytest.approx(0.0, abs=1e-12)
    lv = ph.level(box, g)
    np.testing.assert_allclose(lv[fp.mask], 1.0)
    np.testing.assert_allclose(lv[~fp.mask], 0.0)  # only the footprint cells are marked


def test_partial_deposits_add_up_and_cap_at_one(fp):
    box = np.zeros((5, 5))
    ph.deposit(box, 0, 0, fp.mask, 1.0, 0.3)
    assert ph.novelty(box, 0, 0, fp.mask, fp.n_cells, 1.0) == pytest.approx(0.7)
    ph.deposit(box, 0, 0, fp.mask, 1.0, 0.3)
    assert ph.novelty(box, 0, 0, fp.mask, fp.n_cells, 1.0) == pytest.approx(0.4)
    ph.deposit(box, 0, 0, fp.mask, 1.0, 0.6)
    np.testing.assert_allclose(ph.level(box, 1.0)[fp.mask], 1.0)  # capped
    assert ph.novelty(box, 0, 0, fp.mask, fp.n_cells, 1.0) == pytest.approx(0.0, abs=1e-12)


def test_novelty_averages_over_the_footprint_only(fp):
    box = np.zeros((5, 5))
    box[0, 0] = 1.0  # a corner outside the disk
    assert ph.novelty(box, 0, 0, fp.mask, fp.n_cells, 1.0) == pytest.approx(1.0)
    box[2, 2] = 1.0  # the centre
    assert ph.novelty(box, 0, 0, fp.mask, fp.n_cells, 1.0) == pytest.approx(1.0 - 1.0 / 13.0)


def test_evaporation_raises_novelty_over_time(fp):
    rho, dt = 0.02, 0.5
    stored = np.zeros((5, 5))
    g = 1.0
    ph.deposit(stored, 0, 0, fp.mask, g, 1.0)
    for _ in range(20):  # 10 minutes
        g *= ph.decay_factor(rho, dt)
    assert ph.novelty(stored, 0, 0, fp.mask, fp.n_cells, g) == pytest.approx(1.0 - 0.98**10)


@pytest.mark.parametrize("amount", [1.0, 0.35])
def test_lazy_decay_matches_explicit_per_step_evaporation(amount):
    rng = np.random.default_rng(7)
    nx, ny, pad = 15, 12, 3
    rho, dt = 0.05, 0.5
    decay = ph.decay_factor(rho, dt)
    stored = np.zeros((nx + 2 * pad, ny + 2 * pad))
    explicit = np.zeros_like(stored)
    g = 1.0
    fps = [sensors.make_footprint(r, 1.0, 0.5, 0.0) for r in (1.0, 1.5, 2.0)]
    for _ in range(300):
        g *= decay
        explicit *= decay
        for _ in range(2):
            fp = fps[int(rng.integers(len(fps)))]
            i, j = int(rng.integers(nx)) + pad, int(rng.integers(ny)) + pad
            sl = (slice(i - fp.half, i + fp.half + 1), slice(j - fp.half, j + fp.half + 1))
            nov_explicit = float(np.mean(1.0 - explicit[sl][fp.mask]))
            nov_lazy = ph.novelty(stored, sl[0].start, sl[1].start, fp.mask, fp.n_cells, g)
            assert nov_lazy == pytest.approx(nov_explicit, abs=1e-9)
            ph.deposit(stored, sl[0].start, sl[1].start, fp.mask, g, amount)
            box = explicit[sl]
            box[fp.mask] = np.minimum(box[fp.mask] + amount, 1.0)
        np.testing.assert_allclose(ph.level(stored, g), explicit, atol=1e-9)
    assert ph.level(stored, g).max() <= 1.0 + 1e-12
    assert g < 1e-3  # the decay really was exercised
