"""Grid Bayes filter: priors, the sensor update against a hand computation, prediction, pooling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavsearch.game import belief as bf
from uavsearch.game import sensors


# -- priors ---------------------------------------------------------------------------------------------------------
def test_gaussian_prior_sums_to_one_and_peaks_at_the_datum():
    p = bf.gaussian_prior(40, 30, 1.0, (12.3, 20.7), 3.0, 0.01)
    assert p.shape == (40, 30)
    assert p.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.unravel_index(np.argmax(p), p.shape) == (12, 20)
    assert (p > 0).all()


def test_gaussian_prior_with_coarse_cells_peaks_at_the_datum_cell():
    p = bf.gaussian_prior(20, 10, 2.5, (31.0, 8.0), 5.0)
    assert np.unravel_index(np.argmax(p), p.shape) == (12, 3)  # 31 / 2.5 = 12.4, 8 / 2.5 = 3.2


def test_gaussian_prior_uniform_weight_is_a_floor():
    w = 0.05
    p = bf.gaussian_prior(30, 30, 1.0, (3.0, 3.0), 1.0, w)
    floor = w / p.size
    assert p.min() >= floor * (1 - 1e-9)
    # the far corner is many sigmas away: its mass is the floor and nothing more
    assert p[-1, -1] == pytest.approx(floor, rel=1e-6)
    no_floor = bf.gaussian_prior(30, 30, 1.0, (3.0, 3.0), 1.0, 0.0)
    assert no_floor[-1, -1] < 1e-50


def test_gaussian_prior_matches_the_formula():
    nx, ny, c, d, s = 6, 5, 1.0, (2.0, 3.0), 1.5
    p = bf.gaussian_prior(nx, ny, c, d, s)
    q = np.array([[math.exp(-((i + 0.5 - d[0]) ** 2 + (j + 0.5 - d[1]) ** 2) / (2 * s * s)) for j in range(ny)]
                  for i in range(nx)])
    np.testing.assert_allclose(p, q / q.sum(), rtol=1e-12)


def test_furthest_on_circle_prior_is_flat_inside_the_circle():
    datum, radius = (20.0, 15.0), 6.0
    p = bf.furthest_on_circle_prior(40, 30, 1.0, datum, radius, 2.0, 1e-3)
    assert p.sum() == pytest.approx(1.0, abs=1e-12)
    x, y = bf.cell_centres(40, 30, 1.0)
    r = np.hypot(x - datum[0], y - datum[1])
    inside = p[r <= radius]
    assert inside.size > 50
    np.testing.assert_allclose(inside, inside[0], rtol=1e-12)
    # outside, it falls off with the distance from the circle
    assert p[r > radius].max() < inside[0]
    assert p[r > radius + 6.0].max() < 0.05 * inside[0]


def test_cell_centres():
    x, y = bf.cell_centres(3, 2, 2.0)
    assert x.shape == (3, 1) and y.shape == (1, 2)
    np.testing.assert_allclose(x.ravel(), [1.0, 3.0, 5.0])
    np.testing.assert_allclose(y.ravel(), [1.0, 3.0])


# -- the Bayes update, by hand ---------------------------------------------------------------------------------------
def _hand_posterior(prior, mask, corner, pd, pfa, report):
    """Plain loops: likelihood of the report for every cell, times the prior, normalized over the whole grid."""
    nx, ny = len(prior), len(prior[0])
    h, w = len(mask), len(mask[0])
    post = [[0.0] * ny for _ in range(nx)]
    for i in range(nx):
        for j in range(ny):
            a, b = i - corner[0], j - corner[1]
            inside = 0 <= a < h and 0 <= b < w and bool(mask[a][b])
            if report:
                like = 1.0 - (1.0 - pd) * (1.0 - pfa) if inside else pfa
            else:
                like = (1.0 - pd) * (1.0 - pfa) if inside else (1.0 - pfa)
            post[i][j] = prior[i][j] * like
    total = sum(sum(row) for row in post)
    return np.array([[v / total for v in row] for row in post])


@pytest.fixture
def prior5():
    rng = np.random.default_rng(3)
    p = rng.random((5, 5)) + 0.1
    return p / p.sum()


@pytest.mark.parametrize("radius", [1.0, 1.5])  # plus-shaped (5 cells) and full 3 x 3 footprints
@pytest.mark.parametrize("corner", [(1, 1), (0, 2), (2, 0)])
def test_miss_update_matches_hand_computation(prior5, radius, corner):
    pd, pfa = 0.6, 0.01
    mask = sensors.disk_mask(radius, 1.0)
    assert mask.shape == (3, 3)
    b = prior5.copy()
    bf.apply_miss(b, corner[0], corner[1], np.where(mask, 1.0 - pd, 1.0))  # the relative likelihood of no report
    evidence = bf.normalize(b)
    expected = _hand_posterior(prior5.tolist(), mask.tolist(), corner, pd, pfa, report=False)
    np.testing.assert_allclose(b, expected, rtol=1e-6)
    # the evidence is P(no report) up to the common (1 - pfa) factor
    inside = prior5[corner[0]:corner[0] + 3, corner[1]:corner[1] + 3][mask].sum()
    assert evidence == pytest.approx(1.0 - pd * inside, rel=1e-6)
    # a miss moves mass out of the searched cells into the rest of the map
    searched = np.zeros_like(mask, shape=(5, 5))
    searched[corner[0]:corner[0] + 3, corner[1]:corner[1] + 3] = mask
    assert b[searched].sum() < prior5[searched].sum()
    assert (b[~searched] > prior5[~searched]).all()


@pytest.mark.parametrize("radius", [1.0, 1.5])
@pytest.mark.parametrize("corner", [(1, 1), (2, 2), (0, 1)])
def test_hit_update_matches_hand_computation(prior5, radius, corner):
    pd, pfa = 0.4, 0.02
    mask = sensors.disk_mask(radius, 1.0)
    b = prior5.copy()
    box = (slice(corner[0], corner[0] + 3), slice(corner[1], corner[1] + 3))
    bf.apply_hit(b, corner[0], corner[1], mask, pd, pfa)
    bf.normalize(b)
    expected = _hand_posterior(prior5.tolist(), mask.tolist(), corner, pd, pfa, report=True)
    np.testing.assert_allclose(b, expected, rtol=1e-6)
    searched = np.zeros((5, 5), dtype=bool)
    searched[box] = mask
    assert b[searched].sum() > prior5[searched].sum()
    assert (b[searched] > prior5[searched]).all()
    assert (b[~searched] < prior5[~searched]).all()


def test_footprint_miss_kernel_is_one_minus_pd_inside():
    fp = sensors.make_footprint(2.0, 1.0, 0.7, 0.01)
    np.testing.assert_allclose(fp.miss, np.where(fp.mask, 0.3, 1.0))


def test_covered_mass_is_belief_times_pd_over_the_footprint(prior5):
    fp = sensors.make_footprint(1.0, 1.0, 0.5, 0.0)
    box = prior5[1:4, 1:4]
    expected = 0.5 * sum(box[i, j] for i in range(3) for j in range(3) if abs(i - 1) + abs(j - 1) <= 1)
    assert bf.covered_mass(prior5, 1, 1, fp.detect) == pytest.approx(expected, rel=1e-12)


def test_belief_stays_a_distribution_after_many_random_updates():
    rng = np.random.default_rng(0)
    nx, ny, pad = 12, 9, 3
    buf = np.zeros((nx + 2 * pad, ny + 2 * pad), dtype=np.float32)
    buf[pad:pad + nx, pad:pad + ny] = bf.gaussian_prior(nx, ny, 1.0, (6.0, 4.0), 2.0, 1e-3)
    spare = np.zeros_like(buf)
    stencils = [bf.motion_stencil(20.0, 0.5, 1.0, None), bf.motion_stencil(30.0, 1.0, 1.0, 45.0)]
    for step in range(600):
        bf.predict(buf, stencils[step % 2], spare, pad)
        buf, spare = spare, buf
        fp = sensors.make_footprint(float(rng.choice([1.0, 1.5, 2.0])), 1.0, float(rng.uniform(0.1, 0.9)),
                                    float(rng.uniform(1e-4, 0.02)))
        i, j = int(rng.integers(nx)) + pad, int(rng.integers(ny)) + pad
        sl = (slice(i - fp.half, i + fp.half + 1), slice(j - fp.half, j + fp.half + 1))
        if rng.random() < 0.3:
            bf.apply_hit(buf, sl[0].start, sl[1].start, fp.mask, fp.pd, fp.pfa)
        else:
            bf.apply_miss(buf, sl[0].start, sl[1].start, fp.miss)
        bf.normalize(buf)
        assert np.isfinite(buf).all()
        assert (buf >= 0).all()
    assert float(buf.sum(dtype=np.float64)) == pytest.approx(1.0, abs=1e-5)
    # the padding ring around the sea area never holds mass after a prediction
    inner = np.zeros(buf.shape, dtype=bool)
    inner[pad:pad + nx, pad:pad + ny] = True
    bf.predict(buf, stencils[0], spare, pad)
    ring = np.zeros(buf.shape, dtype=bool)
    ring[pad - 1:pad + nx + 1, pad - 1:pad + ny + 1] = True
    assert (spare[ring & ~inner] == 0).all()


# -- prediction ------------------------------------------------------------------------------------------------------
def _padded_prior(nx, ny, pad, datum, sigma):
    buf = np.zeros((nx + 2 * pad, ny + 2 * pad), dtype=np.float64)
    buf[pad:pad + nx, pad:pad + ny] = bf.gaussian_prior(nx, ny, 1.0, datum, sigma)
    return buf


def _moments(buf, pad):
    inner = buf[pad:-pad, pad:-pad]
    x, y = bf.cell_centres(*inner.shape, 1.0)
    tot = inner.sum()
    mx, my = (inner * x).sum() / tot, (inner * y).sum() / tot
    vx, vy = (inner * (x - mx) ** 2).sum() / tot, (inner * (y - my) ** 2).sum() / tot
    return tot, mx, my, vx, vy


def _run_predict(buf, stencil, pad, steps):
    buf, spare = buf.copy(), np.zeros_like(buf)
    for _ in range(steps):
        bf.predict(buf, stencil, spare, pad)
        buf, spare = spare, buf
    return buf


def test_predict_conserves_mass_away_from_the_edges():
    pad = 2
    buf = _padded_prior(60, 50, pad, (30.0, 25.0), 2.0)
    for course in (None, 30.0, 200.0):
        out = _run_predict(buf, bf.motion_stencil(18.5, 0.5, 1.0, course), pad, 40)
        assert out.sum() == pytest.approx(1.0, abs=1e-10)


def test_predict_drops_mass_at_the_edge():
    pad = 2
    buf = _padded_prior(20, 20, pad, (19.5, 10.0), 1.0)  # the mass sits on the east edge
    out = _run_predict(buf, bf.motion_stencil(30.0, 1.0, 1.0, 0.0), pad, 5)  # and drifts east
    assert out.sum() < 0.95


@pytest.mark.parametrize("course_deg", [0.0, 90.0, 180.0, 225.0])
@pytest.mark.parametrize("speed_kmh", [9.26, 18.5, 27.8])
def test_predict_moves_the_mean_along_the_reported_course(course_deg, speed_kmh):
    pad, steps, dt = 2, 30, 0.5
    buf = _padded_prior(80, 80, pad, (40.0, 40.0), 3.0)
    _, mx0, my0, _, _ = _moments(buf, pad)
    out = _run_predict(buf, bf.motion_stencil(speed_kmh, dt, 1.0, course_deg), pad, steps)
    tot, mx, my, _, _ = _moments(out, pad)
    assert tot == pytest.approx(1.0, abs=1e-9)
    dist = speed_kmh * dt / 60.0 * steps  # km, = cells here
    th = math.radians(course_deg)
    assert mx - mx0 == pytest.approx(dist * math.cos(th), abs=0.1 * dist)
    assert my - my0 == pytest.approx(dist * math.sin(th), abs=0.1 * dist)


def test_predict_without_a_course_spreads_the_variance_and_keeps_the_mean():
    pad, steps, dt, v = 2, 50, 0.5, 18.5
    buf = _padded_prior(60, 60, pad, (30.0, 30.0), 2.0)
    _, mx0, my0, vx0, vy0 = _moments(buf, pad)
    out = _run_predict(buf, bf.motion_stencil(v, dt, 1.0, None), pad, steps)
    _, mx, my, vx, vy = _moments(out, pad)
    assert mx == pytest.approx(mx0, abs=1e-9) and my == pytest.approx(my0, abs=1e-9)
    step = v * dt / 60.0
    # a uniform heading spreads each axis by (v dt)^2 / 2 per step
    assert vx - vx0 == pytest.approx(steps * 0.5 * step**2, rel=0.02)
    assert vy - vy0 == pytest.approx(steps * 0.5 * step**2, rel=0.02)
    assert vx > vx0 and vy > vy0


@pytest.mark.parametrize("course_deg", [None, 60.0])
def test_predict_with_elapsed_steps_spreads_ballistically(course_deg):
    """With the stencil of each elapsed step, the spread after k steps is that of k steps in one unknown direction:
    per-axis variance (v dt k)^2 / 2 without a course, (v dt k / 4)^2 with one; the drift stays v dt per step."""
    pad, steps, dt, v = 2, 15, 0.5, 18.5  # 0.154 cells a step: below the half-cell cap for all 15 steps
    buf = _padded_prior(60, 60, pad, (30.0, 30.0), 2.0)
    _, mx0, my0, vx0, vy0 = _moments(buf, pad)
    spare = np.zeros_like(buf)
    for k in range(steps):
        bf.predict(buf, bf.motion_stencil(v, dt, 1.0, course_deg, k), spare, pad)
        buf, spare = spare, buf
    _, mx, my, vx, vy = _moments(buf, pad)
    dist = v * dt / 60.0 * steps
    if course_deg is None:
        assert mx == pytest.approx(mx0, abs=1e-9) and my == pytest.approx(my0, abs=1e-9)
        assert vx - vx0 == pytest.approx(0.5 * dist**2, rel=0.02)
        assert vy - vy0 == pytest.approx(0.5 * dist**2, rel=0.02)
    else:
        th = math.radians(course_deg)
        assert mx - mx0 == pytest.approx(dist * math.cos(th), rel=0.02)
        assert my - my0 == pytest.approx(dist * math.sin(th), rel=0.02)
        assert vx > vx0 + (0.25 * dist) ** 2 * 0.9  # at least the stated spread (clipping only widens it)


@pytest.mark.parametrize("speed_kmh", [0.5, 9.26, 18.5, 60.0, 150.0, 600.0])
@pytest.mark.parametrize("course_deg", [None, 0.0, 37.0, 90.0, 180.0, 270.0, 333.0])
def test_motion_stencil_is_a_probability_vector(speed_kmh, course_deg):
    w = bf.motion_stencil(speed_kmh, 0.5, 1.0, course_deg)
    assert len(w) == 5
    assert all(x >= -1e-12 for x in w)  # the stay weight can round to -6e-17 when both axes are capped
    assert sum(w) == pytest.approx(1.0, abs=1e-12)


def test_motion_stencil_without_course_is_symmetric():
    stay, e, w, n, s = bf.motion_stencil(18.5, 0.5, 1.0, None)
    assert e == pytest.approx(w) and n == pytest.approx(s) and e == pytest.approx(n)
    assert e > 0 and stay < 1


def test_motion_stencil_east_course_drifts_east():
    stay, e, w, n, s = bf.motion_stencil(18.5, 0.5, 1.0, 0.0)
    assert e > w and n == pytest.approx(s)


# -- helpers ---------------------------------------------------------------------------------------------------------
def test_normalize_scales_and_returns_the_total():
    b = np.array([[1.0, 2.0], [3.0, 4.0]])
    assert bf.normalize(b) == pytest.approx(10.0)
    np.testing.assert_allclose(b, [[0.1, 0.2], [0.3, 0.4]])


@pytest.mark.parametrize("bad", [np.zeros((4, 3)), np.full((2, 2), np.nan)])
def test_normalize_raises_on_a_map_with_no_mass(bad):
    with pytest.raises(FloatingPointError):
        bf.normalize(bad)


def test_pooled_sums_blocks():
    b = np.arange(35, dtype=np.float64).reshape(7, 5)
    p = bf.pooled(b, 3)
    assert p.shape == (3, 2)
    for bi in range(3):
        for bj in range(2):
            expected = sum(b[i, j] for i in range(3 * bi, min(3 * bi + 3, 7)) for j in range(3 * bj, min(3 * bj + 3, 5)))
            assert p[bi, bj] == pytest.approx(expected)
    assert p.sum() == pytest.approx(b.sum())
    np.testing.assert_allclose(bf.pooled(b, 1), b)


@pytest.mark.parametrize("block", [1, 2, 3, 5, 7])
def test_block_sums_is_bit_identical_to_numpys_reduction(block):
    rng = np.random.default_rng(block)
    for _ in range(50):
        a = (rng.random((4 * block + 5, 3 * block + 4)) ** rng.uniform(1, 30) * rng.uniform(1e-8, 1)).astype(np.float32)
        top, left = rng.integers(0, 6), rng.integers(0, 5)
        region = a[top:top + 4 * block, left:left + 3 * block]
        ref = region.reshape(4, block, 3, block).sum(axis=(1, 3))
        into = np.full((6, 5), -1.0, dtype=np.float32)  # a strided ``out`` inside a larger buffer
        bf.block_sums(a, top, left, 4, 3, block, into[1:5, 1:4])
        assert np.array_equal(into[1:5, 1:4].view(np.uint32), ref.view(np.uint32))
        assert (into[0] == -1.0).all() and (into[:, 0] == -1.0).all()


@pytest.mark.parametrize("shape", [(3, 2), (7, 9), (40, 31), (112, 62), (300, 200)])
def test_sums_are_bit_identical_to_numpys_pairwise_reduction(shape):
    """The kernels add in numpy's order, so the game is the same as the numpy code it replaced: the evidence is
    ``np.add.reduce`` of the whole buffer, a box's mass that of the (copied) box."""
    rng = np.random.default_rng(shape[0])
    for _ in range(20):
        a = (rng.random(shape) ** rng.uniform(1, 30)).astype(np.float32)
        want = np.add.reduce(a, axis=None)
        assert np.float32(bf.evidence(a)) == want
        assert bf.pairwise_sum(a.reshape(-1), 0, a.size) == want
        kr, kc = int(rng.integers(1, min(shape[0], 90) + 1)), int(rng.integers(1, min(shape[1], 90) + 1))  # up to
        top, left = int(rng.integers(0, shape[0] - kr + 1)), int(rng.integers(0, shape[1] - kc + 1))  # 8192 cells
        assert bf.box_sum(a, top, left, kr, kc) == np.add.reduce(a[top:top + kr, left:left + kc], axis=None)


def test_predict_is_bit_identical_to_the_stencil_in_float32():
    """Each cell is (((p w_stay + east) + west) + north) + south, every product and sum rounded to float32."""
    rng = np.random.default_rng(5)
    nx, ny, pad = 17, 11, 3
    for stencil in (bf.motion_stencil(18.5, 0.5, 1.0, None, 40), bf.motion_stencil(18.5, 0.5, 1.0, 30.0, 3),
                    (0.5, 0.5, 0.0, 0.0, 0.0)):
        buf = np.zeros((nx + 2 * pad, ny + 2 * pad), dtype=np.float32)
        buf[pad:pad + nx, pad:pad + ny] = rng.random((nx, ny))
        out = np.full_like(buf, np.nan)
        out[:pad], out[-pad:] = 0.0, 0.0  # rows the step never writes
        bf.predict(buf, stencil, out, pad)
        w = [np.float32(v) for v in stencil]
        p = buf
        want = p[1:-1, 1:-1] * w[0]
        for weight, nb in zip(w[1:], (p[:-2, 1:-1], p[2:, 1:-1], p[1:-1, :-2], p[1:-1, 2:])):
            if weight != 0.0:
                want = want + nb * weight
        inner = np.zeros_like(buf)
        inner[pad:pad + nx, pad:pad + ny] = want[pad - 1:pad - 1 + nx, pad - 1:pad - 1 + ny]
        assert np.array_equal(out.view(np.uint32), inner.view(np.uint32))
