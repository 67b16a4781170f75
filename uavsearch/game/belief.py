"""Grid Bayes filter over the UUV's position (paper sections 3.3-3.4).

The belief is a probability map of shape (nx, ny), index [i, j] the cell x in [i c, (i+1) c) km, y in [j c, (j+1) c) km
for cell size c. In the game it lives inside a zero-padded buffer (see ``world.py``) so that sensor footprints and
observation patches near the edge need no clipping; these functions take any 2-D array.

Unlike the paper's equation 2, which normalizes over the sensing UAV's neighbourhood N only, we normalize over the
whole grid: a miss must move probability mass *out of* the searched cells into the rest of the map, which a
neighbourhood-only normalization cannot do (it leaves the searched cells' total unchanged, so it is not a posterior).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

# np.vdot's C function without its __array_function__ dispatch, which costs about as much as the product of a sensor
# box (nothing here is an array-like that overrides it); the same function, so the same result
vdot = getattr(np.vdot, "_implementation", np.vdot)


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


class PredictViews(NamedTuple):
    """Views of one (source, output, scratch) triple of padded buffers that :func:`predict` works on; building
    them costs about as much as the step's arithmetic, so a game keeps one per direction of its buffer swap."""

    src: np.ndarray  # the source's sea-area rows, flat
    res: np.ndarray  # the output's sea-area rows, flat
    src_wide: np.ndarray  # the source's sea-area rows and one more row either side, flat
    tmp_wide: np.ndarray  # the same rows of the scratch buffer
    neighbours: tuple  # 4 views of the scratch: at each output cell, its east, west, north and south neighbour
    edges: tuple  # the output's two ring columns beside the sea area, (sea rows,) each (1-D: cheaper to fill)


def predict_views(padded: np.ndarray, out: np.ndarray, pad: int, scratch: np.ndarray) -> PredictViews:
    """The views :func:`predict` needs, for C-contiguous buffers of one shape (nx + 2 pad, ny + 2 pad)."""
    rows, row = padded.shape  # +1 in x is +row in the flat index
    lo, hi = pad * row, (rows - pad) * row  # the sea area's rows, flat
    flat, tmp, item = padded.reshape(-1), scratch.reshape(-1), out.itemsize
    # mass moving east from flat cell k lands at k + row; west at k - row; north at k + 1; south at k - 1
    neighbours = tuple(tmp[lo - shift:hi - shift] for shift in (row, -row, 1, -1))
    # the ring's two columns beside the sea area, one strided view each
    edges = tuple(np.ndarray((rows - 2 * pad,), out.dtype, out, (lo + col) * item, (row * item,))
                  for col in (pad - 1, row - pad))
    return PredictViews(flat[lo:hi], out.reshape(-1)[lo:hi], flat[lo - row:hi + row], tmp[lo - row:hi + row],
                        neighbours, edges)


def predict(padded: np.ndarray, stencil: tuple[float, ...], out: np.ndarray, pad: int,
            scratch: np.ndarray | None = None, views: PredictViews | None = None) -> None:
    """Prediction step on a zero-padded belief buffer of shape (nx + 2 pad, ny + 2 pad), written into ``out``
    (same shape, not ``padded``). Mass pushed across the sea area's edge is dropped here and returned to the map by
    the normalization that follows the sensor update. ``scratch`` (same shape) saves an allocation; ``views``,
    ``predict_views(padded, out, pad, scratch)`` kept from an earlier call, save building them. Equal weights share
    one scaled copy (without a course all four are equal).

    Both buffers hold zeros outside the sea area (as every output of this function and the sensor updates keep
    them), so only the sea area's rows are computed, flat (their side padding included: long contiguous loops),
    and then only the two columns of the ring beside the sea area need zeroing; the rows above and below it are
    never written."""
    if views is None:
        views = predict_views(padded, out, pad, np.empty_like(padded) if scratch is None else scratch)
    res = views.res
    np.multiply(views.src, stencil[0], out=res)
    scaled_by = None
    for weight, neighbour in zip(stencil[1:], views.neighbours):
        if weight == 0.0:
            continue
        if weight != scaled_by:  # only the rows next to the sea area's are read
            np.multiply(views.src_wide, weight, out=views.tmp_wide)
            scaled_by = weight
        np.add(res, neighbour, out=res)
    for edge in views.edges:
        edge.fill(0.0)


def evidence(belief: np.ndarray) -> float:
    """The total mass of an unnormalized belief (the evidence of the step's observations); an error if none is left."""
    total = float(np.add.reduce(belief, axis=None))  # belief.sum() without its Python-level wrapper
    if not total > 0.0:
        raise FloatingPointError("belief has no mass left: every cell is ruled out (check pd/pfa of the sensors)")
    return total


def normalize(belief: np.ndarray) -> float:
    """Scale ``belief`` in place to sum to 1; returns the total before scaling (the evidence of the step)."""
    total = evidence(belief)
    belief *= 1.0 / total
    return total


def apply_miss(belief_box: np.ndarray, kernel: np.ndarray) -> None:
    """Bayes update for a miss, in place on the footprint box (normalize the whole map afterwards)."""
    belief_box *= kernel


def miss_band(kernel: np.ndarray, row: int) -> np.ndarray:
    """A footprint's miss kernel (k x k, k = 2 half + 1) laid out for whole rows of a flat buffer whose rows are
    ``row`` cells long: ``band[row - left:row - left + k row]`` matches the k whole rows from the box's top row for a
    box whose left column is ``left`` (the box inside its rows), the kernel on the box's cells and 1.0 on every other
    cell. ``apply_miss`` of those rows with it is the box's update, bit for bit (x * 1.0 is x), in one contiguous
    loop instead of a strided 2-D one. Shape ((k + 1) row,), the kernel's dtype."""
    k = kernel.shape[0]
    band = np.ones((k + 1) * row, dtype=kernel.dtype)
    for r in range(k):
        band[(r + 1) * row:(r + 1) * row + k] = kernel[r]
    return band


def apply_hit(belief: np.ndarray, box: tuple[slice, slice], mask: np.ndarray, pd: float, pfa: float) -> None:
    """Bayes update for a report: cells inside the footprint get likelihood 1 - (1 - pd)(1 - pfa), every other cell
    pfa (the report is a false alarm there). In place on the whole map; normalize afterwards."""
    inside = 1.0 - (1.0 - pd) * (1.0 - pfa)
    saved = belief[box] * np.where(mask, inside, pfa)
    belief *= pfa
    belief[box] = saved


def covered_mass(belief_box: np.ndarray, detect_kernel: np.ndarray) -> float:
    """Probability that a look detects the UUV: sum of belief x P(detect) over the footprint box."""
    return float(vdot(belief_box, detect_kernel))


def pooled(belief: np.ndarray, pool: int) -> np.ndarray:
    """Sum of belief over pool x pool blocks (edge blocks may be partial). Shape (ceil(nx/pool), ceil(ny/pool))."""
    nx, ny = belief.shape
    px, py = -(-nx // pool), -(-ny // pool)
    buf = np.zeros((px * pool, py * pool), dtype=np.float64)
    buf[:nx, :ny] = belief
    return buf.reshape(px, pool, py, pool).sum(axis=(1, 3))


def block_sums(a: np.ndarray, top: int, left: int, tiles: tuple[int, int], block: int,
               out: np.ndarray | None = None, work: np.ndarray | None = None) -> np.ndarray:
    """Sums of the 2-D array ``a`` (best C-contiguous: else it is copied) over the block x block tiles of
    ``a[top:top + tiles[0] block, left:left + tiles[1] block]`` (which must lie inside ``a``), shape ``tiles``, in
    ``a``'s dtype; written into ``out`` (shape ``tiles``, ``a``'s dtype, any strides) when given, and returned.
    ``work`` (flat, ``a``'s dtype, at least about ``a.size`` long, not ``a``'s memory) saves allocating the
    in-row sums.

    Bit-identical to ``region.reshape(r, block, c, block).sum(axis=(1, 3))``, which adds the ``block`` cells of each
    tile row in order, then the tile's row sums in order. Two reductions over the first axis of stacked views, which
    numpy runs as ``out = v[0]; out += v[1]; ...`` (the same order) with the long second axis inside: first the
    in-row sum at every flat position of the region (``block`` overlapping views of the flat buffer, one long
    contiguous loop each), then, at the tiles' first cells only, the sum of ``block`` in-row sums down the tile
    (gathered by one ``take``). Long contiguous loops and few calls cost far fewer instructions than numpy's buffered
    4-D reduction or strided adds over small tiles."""
    nr, nc = tiles
    if block == 1:
        region = a[top:top + nr, left:left + nc]
        if out is None:
            return region.copy()
        out[...] = region
        return out
    row, item = a.shape[1], a.itemsize
    # positions whose in-row sums the tiles need: up to the last tile row's first cell of the last tile
    n_row = (nr * block - 1) * row + (nc - 1) * block + 1
    try:  # [k, p] = flat[p + k]: a view needs a C-contiguous buffer
        shifted = np.ndarray((block, n_row), a.dtype, a, (top * row + left) * item, (item, item))
    except (TypeError, ValueError, BufferError):
        a = np.ascontiguousarray(a)
        shifted = np.ndarray((block, n_row), a.dtype, a, (top * row + left) * item, (item, item))
    # s[p] = f[p] + f[p + 1] + ... + f[p + block - 1], in that order
    s = np.add.reduce(shifted, axis=0, out=None if work is None else work[:n_row])
    down = s.take(_tile_rows(row, nr, nc, block))  # [k, tile] = s[tile's first cell + k row]
    return np.add.reduce(down, axis=0, out=out)


@functools.lru_cache(maxsize=64)
def _tile_rows(row: int, nr: int, nc: int, block: int) -> np.ndarray:
    """Flat offsets (block, nr, nc) of the k-th row's first cell of each tile from the region's first cell, in a
    buffer of rows ``row``."""
    k = np.arange(block)[:, None, None] * row
    out = k + np.arange(nr)[None, :, None] * (block * row) + np.arange(nc)[None, None, :] * block
    out.flags.writeable = False
    return out
