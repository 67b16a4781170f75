"""Red unit motion: heading choice, constant-speed moves, the edge of the area, collision avoidance, fuel.

The step functions are compiled kernels (numba) over small arrays: positions ``pos`` (n, >= 2) float64 km (x, y in
the first two columns; the game's ``units`` rows also carry the fuel), ``headings`` (n,) int64 heading indices,
``step_km`` (n,) float64 and ``vectors`` the (N_h, 2) float64 table of :func:`heading_vectors`. Every comparison and
product is the one the earlier plain-Python code made, in the same order, so the tracks are the same bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def heading_vectors(n_headings: int) -> np.ndarray:
    """Unit vectors of the N_h headings, shape (N_h, 2); heading k points 360 k / N_h degrees counter-clockwise from
    east (k = 0 east, N_h / 4 north)."""
    th = 2.0 * np.pi * np.arange(n_headings) / n_headings
    return np.stack([np.cos(th), np.sin(th)], axis=1)


def heading_towards(dx: float, dy: float, n_headings: int) -> int:
    """The heading index closest to the direction (dx, dy); 0 (east) for a zero vector."""
    if dx == 0.0 and dy == 0.0:
        return 0
    return int(round(math.atan2(dy, dx) / (2.0 * math.pi / n_headings))) % n_headings


@njit(cache=True)
def clamp(v: float, hi: float) -> float:
    """``min(max(v, 0.0), hi)`` as Python computes it (-0.0 stays -0.0), for a non-NaN ``v``."""
    v = 0.0 if 0.0 > v else v
    return hi if hi < v else v


@njit(cache=True)
def move(pos, headings, step_km, vectors, width: float, height: float, out) -> None:
    """``out`` (n, >= 2): the positions after flying ``step_km[k]`` along heading ``headings[k]`` from ``pos``,
    clamped to the sea area (columns past the second are left alone)."""
    for k in range(pos.shape[0]):
        h, d = headings[k], step_km[k]
        out[k, 0] = clamp(pos[k, 0] + vectors[h, 0] * d, width)
        out[k, 1] = clamp(pos[k, 1] + vectors[h, 1] * d, height)


@njit(cache=True)
def collisions(pos, d_col_km: float, out) -> bool:
    """``out`` (n,) int64: how many other units lie within ``d_col_km`` of each unit; returns whether any does."""
    d2 = d_col_km * d_col_km
    n = pos.shape[0]
    out[:] = 0
    close = False
    for i in range(n):
        for j in range(i + 1, n):
            dx, dy = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1]
            if dx * dx + dy * dy < d2:
                out[i] += 1
                out[j] += 1
                close = True
    return close


@njit(cache=True)
def avoid_collisions(pos, headings, step_km, vectors, width: float, height: float, d_col_km: float) -> int:
    """Algorithm 2's collision avoidance, in place on ``headings``: units move in index order; a unit whose move
    would end within ``d_col_km`` of a unit already placed turns to the nearest heading (alternating left and right:
    +1, -1, +2, -2, ...) that keeps the separation. A unit with no safe heading keeps its own. Returns the number of
    overrides."""
    d2 = d_col_km * d_col_km
    n, n_h = pos.shape[0], vectors.shape[0]
    placed = np.empty((n, 2))
    overrides = 0
    for i in range(n):
        x0, y0, s, h = pos[i, 0], pos[i, 1], step_km[i], headings[i]
        if s > 0.0 and i > 0:
            for t in range(2 * (n_h // 2) + 1):
                cand = (headings[i] + (t + 1) // 2 * (1 if t % 2 == 1 else -1)) % n_h
                x = clamp(x0 + vectors[cand, 0] * s, width)
                y = clamp(y0 + vectors[cand, 1] * s, height)
                safe = True
                for q in range(i):
                    dx, dy = x - placed[q, 0], y - placed[q, 1]
                    if not dx * dx + dy * dy >= d2:
                        safe = False
                        break
                if safe:
                    h = cand
                    break
            if h != headings[i]:
                headings[i] = h
                overrides += 1
        placed[i, 0] = clamp(x0 + vectors[headings[i], 0] * s, width)
        placed[i, 1] = clamp(y0 + vectors[headings[i], 1] * s, height)
    return overrides


def fuel_burn(step_min: float, endurance_min: np.ndarray, extra_burn: np.ndarray) -> np.ndarray:
    """Fraction of a full tank burnt in one step: step / endurance at cruise, times (1 + extra) for sensors on."""
    return step_min / endurance_min * (1.0 + extra_burn)
