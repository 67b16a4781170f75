"""Footprint sensors and the weapon's kill probability."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavsearch.game import sensors


@pytest.mark.parametrize(
    "radius_km, shape, n_cells",
    [(0.4, (1, 1), 1), (1.0, (3, 3), 5), (1.5, (3, 3), 9), (2.0, (5, 5), 13), (2.5, (5, 5), 21), (3.0, (7, 7), 29)],
)
def test_disk_mask_shapes_and_cell_counts(radius_km, shape, n_cells):
    mask = sensors.disk_mask(radius_km, 1.0)
    assert mask.dtype == bool
    assert mask.shape == shape
    assert int(mask.sum()) == n_cells
    h = shape[0] // 2
    assert mask[h, h]
    np.testing.assert_array_equal(mask, mask.T)
    np.testing.assert_array_equal(mask, mask[::-1, :])


def test_disk_mask_radius_1_is_a_plus():
    np.testing.assert_array_equal(sensors.disk_mask(1.0, 1.0), [[0, 1, 0], [1, 1, 1], [0, 1, 0]])


def test_disk_mask_scales_with_the_cell_size():
    np.testing.assert_array_equal(sensors.disk_mask(2.0, 2.0), sensors.disk_mask(1.0, 1.0))
    np.testing.assert_array_equal(sensors.disk_mask(3.0, 2.0), sensors.disk_mask(1.5, 1.0))


@pytest.mark.parametrize("radius_km", [1.0, 1.5, 2.0, 2.5])
def test_in_footprint_is_consistent_with_the_mask(radius_km):
    fp = sensors.make_footprint(radius_km, 1.0, 0.5, 0.01)
    h = fp.half
    centre = (10, 7)
    for di, dj in itertools.product(range(-h - 2, h + 3), repeat=2):
        inside = sensors.in_footprint(centre, (centre[0] + di, centre[1] + dj), fp.r2_cells)
        in_box = abs(di) <= h and abs(dj) <= h
        assert inside == (in_box and bool(fp.mask[di + h, dj + h])), (di, dj)


def test_make_footprint_kernels():
    fp = sensors.make_footprint(1.5, 1.0, 0.3, 0.002)
    assert fp.half == 1 and fp.n_cells == 9
    np.testing.assert_allclose(fp.miss, np.full((3, 3), 0.7), rtol=1e-6)
    np.testing.assert_allclose(fp.detect, np.full((3, 3), 0.3), rtol=1e-6)
    fp = sensors.make_footprint(1.0, 1.0, 0.8, 0.001)
    np.testing.assert_allclose(fp.miss, np.where(fp.mask, 0.2, 1.0), rtol=1e-6)
    np.testing.assert_allclose(fp.detect, np.where(fp.mask, 0.8, 0.0), rtol=1e-6)
    assert fp.pd == 0.8 and fp.pfa == 0.001


def test_cell_of():
    assert sensors.cell_of(0.0, 0.0, 1.0, 100, 50) == (0, 0)
    assert sensors.cell_of(12.7, 3.2, 1.0, 100, 50) == (12, 3)
    assert sensors.cell_of(12.7, 3.2, 2.0, 50, 25) == (6, 1)
    assert sensors.cell_of(100.0, 50.0, 1.0, 100, 50) == (99, 49)  # the far edge belongs to the last cell


def test_look_outside_the_footprint_reports_only_false_alarms():
    pd, pfa = 0.8, 0.1
    assert sensors.look(False, pd, pfa, 0.0, 0.5) == (False, False)  # u_detect < pd but the UUV is not there
    assert sensors.look(False, pd, pfa, 0.0, 0.05) == (True, False)  # a false alarm


def test_look_inside_the_footprint():
    pd, pfa = 0.8, 0.1
    assert sensors.look(True, pd, pfa, 0.5, 0.9) == (True, True)
    assert sensors.look(True, pd, pfa, 0.5, 0.05) == (True, True)
    assert sensors.look(True, pd, pfa, 0.85, 0.9) == (False, False)  # missed
    assert sensors.look(True, pd, pfa, 0.85, 0.05) == (True, False)  # missed, but a false alarm reports


def test_look_frequencies_match_pd_and_pfa():
    rng = np.random.default_rng(1)
    pd, pfa, n = 0.3, 0.05, 20000
    u = rng.random((n, 2))
    inside = [sensors.look(True, pd, pfa, a, b) for a, b in u]
    outside = [sensors.look(False, pd, pfa, a, b) for a, b in u]
    assert np.mean([r for r, _ in inside]) == pytest.approx(1 - (1 - pd) * (1 - pfa), abs=0.015)
    assert np.mean([d for _, d in inside]) == pytest.approx(pd, abs=0.015)
    assert np.mean([r for r, _ in outside]) == pytest.approx(pfa, abs=0.006)
    assert not any(d for _, d in outside)


def test_combine_miss_is_the_product():
    cam = sensors.make_footprint(1.5, 1.0, 0.3, 0.002)
    mad = sensors.make_footprint(1.0, 1.0, 0.8, 0.001)
    both = sensors.combine(cam, mad)
    assert both.half == 1
    expected = cam.miss * np.where(mad.mask, 0.2, 1.0)
    np.testing.assert_allclose(both.miss, expected, rtol=1e-6)
    np.testing.assert_allclose(both.detect, 1.0 - expected, rtol=1e-6)
    np.testing.assert_array_equal(both.mask, cam.mask | mad.mask)
    assert both.miss[1, 1] == pytest.approx(0.7 * 0.2)
    assert both.miss[0, 0] == pytest.approx(0.7)


def test_combine_grows_the_smaller_box():
    small = sensors.make_footprint(1.0, 1.0, 0.5, 0.0)
    big = sensors.make_footprint(2.0, 1.0, 0.4, 0.0)
    both = sensors.combine(small, big)
    assert both.half == 2 and both.miss.shape == (5, 5)
    grown = np.ones((5, 5))
    grown[1:4, 1:4] = small.miss
    np.testing.assert_allclose(both.miss, grown * big.miss, rtol=1e-6)
    np.testing.assert_allclose(sensors.combine(big, small).miss, both.miss, rtol=1e-6)
    assert both.r2_cells == pytest.approx(big.r2_cells)


def test_kill_probability():
    pk, sigma = 0.9, 0.7
    assert sensors.kill_probability(0.0, pk, sigma) == pytest.approx(pk)
    d = np.linspace(0.0, 5.0, 51)
    p = [sensors.kill_probability(float(x), pk, sigma) for x in d]
    assert all(a > b for a, b in zip(p, p[1:]))
    assert sensors.kill_probability(sigma, pk, sigma) == pytest.approx(pk * np.exp(-0.5))
    assert sensors.kill_probability(5.0, pk, sigma) < 1e-10
    assert 0.0 <= min(p) and max(p) <= pk
