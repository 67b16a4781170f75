"""Red unit motion: heading choice, constant-speed moves, the edge of the area, collision avoidance, fuel."""

from __future__ import annotations

import math

import numpy as np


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


def move(pos: np.ndarray, headings: np.ndarray, step_km: np.ndarray, vectors: np.ndarray, width: float,
         height: float) -> np.ndarray:
    """New positions (n, 2) after flying ``step_km`` (n,) along ``headings`` (n,), clamped to the sea area."""
    new = pos + vectors[headings] * step_km[:, None]
    np.clip(new[:, 0], 0.0, width, out=new[:, 0])
    np.clip(new[:, 1], 0.0, height, out=new[:, 1])
    return new


def avoid_collisions(pos: np.ndarray, headings: np.ndarray, step_km: np.ndarray, vectors: np.ndarray, width: float,
                     height: float, d_col_km: float) -> tuple[np.ndarray, int]:
    """Algorithm 2's collision avoidance: units move in index order; a unit whose move would end within ``d_col_km``
    of a unit already placed turns to the nearest heading (alternating left and right) that keeps the separation.
    A unit with no safe heading keeps its own. Returns (headings, number of overrides)."""
    n_h = len(vectors)
    out = headings.copy()
    placed = []
    overrides = 0
    for i in range(len(pos)):
        if step_km[i] > 0.0 and placed:
            for turn in [0] + [s * k for k in range(1, n_h // 2 + 1) for s in (1, -1)]:
                h = (int(headings[i]) + turn) % n_h
                x = min(max(pos[i, 0] + vectors[h, 0] * step_km[i], 0.0), width)
                y = min(max(pos[i, 1] + vectors[h, 1] * step_km[i], 0.0), height)
                if all((x - px) ** 2 + (y - py) ** 2 >= d_col_km**2 for px, py in placed):
                    break
            else:
                h = int(headings[i])
            if h != headings[i]:
                out[i] = h
                overrides += 1
        placed.append(tuple(pos[i] + vectors[out[i]] * step_km[i]))
    return out, overrides


def collisions(pos: np.ndarray, d_col_km: float) -> np.ndarray:
    """How many other units lie within ``d_col_km`` of each unit, shape (n,)."""
    d2 = ((pos[:, None, :] - pos[None, :, :]) ** 2).sum(-1)
    return (d2 < d_col_km**2).sum(1) - 1


def fuel_burn(step_min: float, endurance_min: np.ndarray, extra_burn: np.ndarray) -> np.ndarray:
    """Fraction of a full tank burnt in one step: step / endurance at cruise, times (1 + extra) for sensors on."""
    return step_min / endurance_min * (1.0 + extra_burn)
