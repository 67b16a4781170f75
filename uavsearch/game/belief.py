"""Grid Bayes filter over the UUV's position (paper sections 3.3-3.4).

The belief is a probability map of shape (nx, ny), index [i, j] the cell x in [i c, (i+1) c) km, y in [j c, (j+1) c) km
for cell size c. In the game it lives inside a zero-padded buffer (see ``world.py``) so that sensor footprints and
observation patches near the edge need no clipping; these functions take any 2-D array.

Unlike the paper's equation 2, which normalizes over the sensing UAV's neighbourhood N only, we normalize over the
whole grid: a miss must move probability mass *out of* the searched cells into the rest of the map, which a
neighbourhood-only normalization cannot do (it leaves the searched cells' total unchanged, so it is not a posterior).
"""

from __future__ import annotations

import numpy as np
from numba import njit

def cell_centres(nx: int, ny: int, cell_km: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell-centre coordinates in km: x of shape (nx, 1), y of shape (1, ny)."""
    x = (np.arange(nx) + 0.5) * cell_km
    y = (np.arange(ny) + 0.5) * cell_km
    return x[:, None], y[None, :]


def gaussian_prior(nx: int, ny: int, cell_km: float, datum_km, sigma_km: float, uniform_weight: float = 0.0) -> np.ndarray:
    """Equation 1: an isotropic Gaussian at the datum, normalized over the grid, mixed with ``uniform_weight`` of a
    uniform map so that an intelligence error never leaves the true cell at exactly zero. Shape (nx, ny), sums to 1."""
    return furthest_on_circle_prior(nx, ny, cell_km, datum_km, 0.0, sigma_km, uniform_weight)


def furthest_on_circle_prior(
    nx: int, ny: int, cell_km: float, datum_km, radius_km: float, sigma_km: float, uniform_weight: float = 0.0
) -> np.ndarray:
    """Prior for an old cue: uniform inside the furthest-on circle (radius = UUV speed x cue age) around the datum,
    falling off as a Gaussian of ``sigma_km`` outside it. ``radius_km=0`` is the plain Gaussian. Shape (nx, ny)."""
    x, y = cell_centres(nx, ny, cell_km)
    r = np.hypot(x - datum_km[0], y - datum_km[1])
    outside = np.maximum(r - radius_km, 0.0)
    p = np.exp(-0.5 * (outside / sigma_km) ** 2)
    p /= p.sum()
    p = (1.0 - uniform_weight) * p + uniform_weight / p.size
    return p / p.sum()


def _step_moments(speed_kmh: float, step_min: float, cell_km: float, course_deg: float | None,
                  elapsed_steps: int) -> tuple[float, float, float]:
    """(mu_x, mu_y, var) per axis of the UUV's motion in one step, in cells (see :func:`motion_stencil`)."""
    step_cells = speed_kmh * step_min / 60.0 / cell_km
    growth = 2 * elapsed_steps + 1
    if course_deg is None:
        return 0.0, 0.0, 0.5 * step_cells**2 * growth
    th = np.deg2rad(course_deg)
    return step_cells * float(np.cos(th)), step_cells * float(np.sin(th)), (0.25 * step_cells) ** 2 * growth


def _stencil(mu_x: float, mu_y: float, var: float) -> tuple[float, ...]:
    weights = []
    for mu in (mu_x, mu_y):
        m2 = var + mu * mu
        plus, minus = (m2 + mu) / 2.0, (m2 - mu) / 2.0
        if minus < 0.0 or plus < 0.0:  # drift beats spread: keep the mean, widen the spread to |mu|
            plus, minus = max(mu, 0.0), max(-mu, 0.0)
        s = plus + minus
        if s > 0.5:  # cap so the stay weight stays non-negative (prediction_substeps avoids reaching it)
            plus, minus = plus * 0.5 / s, minus * 0.5 / s
        weights.append((plus, minus))
    (pe, pw), (pn, ps) = weights
    return (max(0.0, 1.0 - pe - pw - pn - ps), pe, pw, pn, ps)


def motion_stencil(speed_kmh: float, step_min: float, cell_km: float, course_deg: float | None,
                   elapsed_steps: int = 0) -> tuple[float, ...]:
    """Weights (stay, east, west, north, south) of the prediction step from ``elapsed_steps`` to the next.

    A UUV holds its course for long legs, so its displacement grows with time (ballistically), not with its square
    root as a random walk's would: after t steps of v dt cells each in an unknown direction the per-axis variance is
    (v dt t)^2 / 2, so step k adds (v dt)^2 (2 k + 1) / 2 with no drift: the furthest-on circle growing at the UUV's
    speed. With a reported course the mass drifts v dt per step along it and spreads a quarter of that sideways and
    along, growing the same way. A 5-point stencil with weights p_e, p_w on the x axis has mean p_e - p_w and second
    moment p_e + p_w, so p_e = (m2 + mu) / 2, p_w = (m2 - mu) / 2; where the drift is larger than the spread
    (p_w < 0) it is set to 0 and p_e to mu, which keeps the drift and gives a slightly wider spread, erring on the
    safe side for a search. One stencil moves at most half a cell; :func:`prediction_substeps` splits larger steps.
    """
    return _stencil(*_step_moments(speed_kmh, step_min, cell_km, course_deg, elapsed_steps))


def prediction_substeps(speed_kmh: float, step_min: float, cell_km: float, course_deg: float | None,
                        elapsed_steps: int = 0) -> tuple[tuple[float, ...], int]:
    """(stencil, repeats): the step's motion split into ``repeats`` equal sub-steps of at most 0.4 cell^2 of second
    moment each, so that the stencil's half-cell cap never cuts the spread (means add, variances add)."""
    mu_x, mu_y, var = _step_moments(speed_kmh, step_min, cell_km, course_deg, elapsed_steps)
    m2 = var + max(abs(mu_x), abs(mu_y)) ** 2 + max(abs(mu_x), abs(mu_y))
    repeats = max(1, int(np.ceil(m2 / 0.4)))
    return _stencil(mu_x / repeats, mu_y / repeats, var / repeats), repeats


# -- compiled kernels -------------------------------------------------------------------------------------------
# They take arrays and scalars only. Each reproduces numpy's own order of float operations on these arrays (the
# order of the numpy code they replaced), so a game is bit for bit the same with and without them, and with
# NUMBA_DISABLE_JIT=1 (which runs them as plain Python). A scalar is first cast to the array's dtype, as numpy does
# with a Python float (NEP 50); numba would otherwise compute float32 x float64 in float64. A float32 item is
# widened with np.float64(), never float(), which numba leaves a float32.


@njit(cache=True)
def _block_sum(a, start: int, n: int):
    """numpy's pairwise sum of a run of at most 128 items: 8 running sums, then the rest in order."""
    b = a[start:start + n]  # a view from 0: non-negative indices need no wraparound test
    if n < 8:
        res = a.dtype.type(0.0)
        for i in range(n):
            res += b[i]
        return res
    r0, r1, r2, r3 = b[0], b[1], b[2], b[3]
    r4, r5, r6, r7 = b[4], b[5], b[6], b[7]
    i = 8
    stop = n - n % 8
    while i < stop:
        r0 += b[i]
        r1 += b[i + 1]
        r2 += b[i + 2]
        r3 += b[i + 3]
        r4 += b[i + 4]
        r5 += b[i + 5]
        r6 += b[i + 6]
        r7 += b[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += b[i]
        i += 1
    return res


@njit(cache=True)
def pairwise_sum(a, start: int, n: int):
    """Sum of ``a[start:start + n]`` (flat, contiguous) in ``a``'s dtype, in numpy's pairwise order: what
    ``np.add.reduce`` gives for a contiguous run (runs of at most 128 by :func:`_block_sum`; a longer run is split
    into halves, the first a multiple of 8 long, and the halves' sums added). Written with an explicit stack, as
    numba cannot cache a recursive function."""
    if n <= 128:
        return _block_sum(a, start, n)
    # post-order walk of the halving tree: (start, length, halves done?) nodes, finished sums on their own stack
    nodes = np.empty((3, 128), np.int64)  # one allocation for the three node arrays
    node_s, node_n, node_done = nodes[0], nodes[1], nodes[2]
    sums = np.empty(128, a.dtype)
    top, filled = 0, 0
    node_s[0], node_n[0], node_done[0] = start, n, False
    top = 1
    while top:
        top -= 1
        s0, n0, done = node_s[top], node_n[top], node_done[top]
        if n0 <= 128:
            sums[filled] = _block_sum(a, s0, n0)
            filled += 1
        elif done:
            filled -= 1
            sums[filled - 1] = sums[filled - 1] + sums[filled]
        else:
            n2 = n0 // 2
            n2 -= n2 % 8
            node_s[top], node_n[top], node_done[top] = s0, n0, True  # combine after both halves
            node_s[top + 1], node_n[top + 1], node_done[top + 1] = s0 + n2, n0 - n2, False
            node_s[top + 2], node_n[top + 2], node_done[top + 2] = s0, n2, False  # the first half first
            top += 3
    return sums[0]


@njit(cache=True)
def box_sum(a, top: int, left: int, rows: int, cols: int):
    """Sum of the rows x cols box of the 2-D array ``a`` at (top, left), in ``a``'s dtype, in the order of
    ``np.add.reduce(box, axis=None)`` for a box narrower than its rows and of at most 8192 cells (numpy's buffer):
    numpy copies the box into its buffer and sums it pairwise. (Larger boxes are summed a buffer at a time, which
    may round differently from numpy.)"""
    flat = np.empty(rows * cols, a.dtype)
    for i in range(rows):
        for j in range(cols):
            flat[i * cols + j] = a[top + i, left + j]
    total = a.dtype.type(0.0)
    for s in range(0, rows * cols, 8192):
        total += pairwise_sum(flat, s, min(8192, rows * cols - s))
    return total


@njit(cache=True)
def scaled_window(buf, top: int, left: int, rows: int, cols: int, scale: float):
    """``buf[top:top + rows, left:left + cols] * scale`` as a new C-contiguous array in ``buf``'s dtype, as numpy
    computes it for a Python float ``scale`` (cast to the dtype first, NEP 50): the padded belief's map, in one pass
    (numpy's loop over a strided window is slower)."""
    out = np.empty((rows, cols), buf.dtype)
    s = buf.dtype.type(scale)
    for i in range(rows):
        src, dst = buf[top + i, left:left + cols], out[i]
        for j in range(cols):
            dst[j] = src[j] * s
    return out


@njit(cache=True)
def predict(padded, stencil, out, pad: int) -> None:
    """Prediction step on a zero-padded, C-contiguous belief buffer of shape (nx + 2 pad, ny + 2 pad), written into
    ``out`` (same shape, not ``padded``); ``stencil`` = (stay, east, west, north, south) weights. Mass pushed across
    the sea area's edge is dropped here and returned to the map by the normalization that follows the sensor update.

    Both buffers hold zeros outside the sea area (as every output of this function and the sensor updates keep
    them), so only the sea area's rows are computed, flat (their side padding included), and then the two ring
    columns beside the sea area are zeroed; the rows above and below it are never written. Per cell:
    ((((p w_stay + p_w w_e) + p_e w_w) + p_s w_n) + p_n w_s), in the buffer's dtype, a zero weight's term left out."""
    rows, row = padded.shape
    src, res = padded.reshape(-1), out.reshape(-1)
    w0, we, ww = padded.dtype.type(stencil[0]), padded.dtype.type(stencil[1]), padded.dtype.type(stencil[2])
    wn, ws = padded.dtype.type(stencil[3]), padded.dtype.type(stencil[4])
    zero = padded.dtype.type(0.0)
    lo, hi = pad * row, (rows - pad) * row
    # views from 0 (non-negative indices need no wraparound test, so the loops vectorize): at output cell k its
    # stay, and the cells whose mass moves east (k - row), west (k + row), north (k - 1) and south (k + 1) into it
    r, s0 = res[lo:hi], src[lo:hi]
    se, sw, sn, ss = src[lo - row:hi - row], src[lo + row:hi + row], src[lo - 1:hi - 1], src[lo + 1:hi + 1]
    for k in range(hi - lo):
        r[k] = s0[k] * w0
    if we != zero:
        for k in range(hi - lo):
            r[k] += se[k] * we
    if ww != zero:
        for k in range(hi - lo):
            r[k] += sw[k] * ww
    if wn != zero:
        for k in range(hi - lo):
            r[k] += sn[k] * wn
    if ws != zero:
        for k in range(hi - lo):
            r[k] += ss[k] * ws
    for i in range(pad, rows - pad):
        out[i, pad - 1] = zero
        out[i, row - pad] = zero


@njit(cache=True)
def evidence(belief) -> float:
    """The total mass of an unnormalized, C-contiguous belief (the evidence of the step's observations), summed in
    its dtype in numpy's pairwise order; an error if none is left."""
    total = np.float64(pairwise_sum(belief.reshape(-1), 0, belief.size))
    if not total > 0.0:
        raise FloatingPointError("belief has no mass left: every cell is ruled out (check pd/pfa of the sensors)")
    return total


@njit(cache=True)
def normalize(belief) -> float:
    """Scale a C-contiguous ``belief`` in place to sum to 1; returns the total before scaling (the evidence)."""
    total = evidence(belief)
    flat = belief.reshape(-1)
    f = belief.dtype.type(1.0 / total)
    for k in range(flat.size):
        flat[k] *= f
    return total


@njit(cache=True)
def apply_miss(belief, top: int, left: int, kernel) -> None:
    """Bayes update for a miss, in place on the footprint box at (top, left): times the miss kernel (a box, 1 - pd
    inside, 1.0 outside; 1.0 leaves a cell bit for bit). Normalize the whole map afterwards."""
    for i in range(kernel.shape[0]):
        for j in range(kernel.shape[1]):
            belief[top + i, left + j] *= kernel[i, j]


@njit(cache=True)
def apply_hit(belief, top: int, left: int, mask, pd: float, pfa: float) -> None:
    """Bayes update for a report from the footprint box at (top, left): cells inside the footprint (``mask``, k x k
    bool) get likelihood 1 - (1 - pd)(1 - pfa), every other cell pfa (the report is a false alarm there). In place
    on the whole map; normalize afterwards. The box's products are taken in float64 and rounded once."""
    inside = 1.0 - (1.0 - pd) * (1.0 - pfa)
    k = mask.shape[0]
    saved = np.empty((k, k), np.float64)
    for i in range(k):
        for j in range(k):
            saved[i, j] = np.float64(belief[top + i, left + j]) * (inside if mask[i, j] else pfa)
    f = belief.dtype.type(pfa)
    rows, cols = belief.shape
    for i in range(rows):
        for j in range(cols):
            belief[i, j] *= f
    for i in range(k):
        for j in range(k):
            belief[top + i, left + j] = saved[i, j]


@njit(cache=True)
def covered_mass(belief, top: int, left: int, detect) -> float:
    """Probability that a look detects the UUV: the sum of belief x P(detect) over the footprint box at (top, left)
    (``detect`` k x k), in float64 in row order (reproducible on every machine, unlike a BLAS dot)."""
    k = detect.shape[0]
    total = 0.0
    for i in range(k):
        for j in range(k):
            total += np.float64(belief[top + i, left + j]) * np.float64(detect[i, j])
    return total


def pooled(belief: np.ndarray, pool: int) -> np.ndarray:
    """Sum of belief over pool x pool blocks (edge blocks may be partial). Shape (ceil(nx/pool), ceil(ny/pool))."""
    nx, ny = belief.shape
    px, py = -(-nx // pool), -(-ny // pool)
    buf = np.zeros((px * pool, py * pool), dtype=np.float64)
    buf[:nx, :ny] = belief
    return buf.reshape(px, pool, py, pool).sum(axis=(1, 3))


@njit(cache=True)
def block_sums(a, top: int, left: int, nr: int, nc: int, block: int, out) -> None:
    """Sums of the 2-D array ``a`` over the block x block tiles of ``a[top:top + nr block, left:left + nc block]``
    (which must lie inside ``a``), written into ``out`` (nr, nc), in ``a``'s dtype.

    Bit-identical to ``region.reshape(nr, block, nc, block).sum(axis=(1, 3))``, which adds the ``block`` cells of
    each tile row in order, then the tile's row sums in order."""
    s = np.empty(nc, a.dtype)  # the in-row sums of one row of tiles
    for ti in range(nr):
        o = out[ti]
        for r in range(block):
            cells = a[top + ti * block + r, left:left + nc * block]  # a view from 0: no wraparound tests
            # cell q of every tile at once (the loops over tiles vectorize), each tile's cells in order
            for tj in range(nc):
                s[tj] = cells[tj * block]
            for q in range(1, block):
                for tj in range(nc):
                    s[tj] += cells[tj * block + q]
            if r == 0:
                for tj in range(nc):
                    o[tj] = s[tj]
            else:
                for tj in range(nc):
                    o[tj] += s[tj]
