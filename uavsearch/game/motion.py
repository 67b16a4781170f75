"""Red unit motion: heading choice, constant-speed moves, the edge of the area, collision avoidance, fuel."""

from __future__ import annotations

import math

import numpy as np


def heading_vectors(n_headings: int) -> np.ndarray:
    """Unit vectors of the N_h headings, shape (N_h, 2); heading k points 360 k / N_h degrees counter-clockwise from
    east (k = 0 east, N_h / 4 north). The step functions below take ``heading_vectors(n).tolist()``."""
    th = 2.0 * np.pi * np.arange(n_headings) / n_headings
    return np.stack([np.cos(th), np.sin(th)], axis=1)


def heading_towards(dx: float, dy: float, n_headings: int) -> int:
    """The heading index closest to the direction (dx, dy); 0 (east) for a zero vector."""
    if dx == 0.0 and dy == 0.0:
        return 0
    return int(round(math.atan2(dy, dx) / (2.0 * math.pi / n_headings))) % n_headings


def move(pos: list, headings: list, step_km: list, vectors: list, width: float, height: float) -> list:
    """New positions [[x, y], ...] km after flying ``step_km[i]`` along heading ``headings[i]``, clamped to the
    sea area. Plain lists: for a handful of units Python floats beat numpy's per-call cost."""
    out = []
    for (x, y), h, d in zip(pos, headings, step_km):
        vx, vy = vectors[h]
        x, y = x + vx * d, y + vy * d
        # min(max(v, 0), w) without the builtins' call cost (the same value for every non-NaN v, -0.0 included)
        out.append([x if 0.0 <= x <= width else (0.0 if x < 0.0 else width),
                    y if 0.0 <= y <= height else (0.0 if y < 0.0 else height)])
    return out


def any_too_close(new: list, d_col_km: float) -> bool:
    """Whether any two of the positions lie within ``d_col_km``."""
    d2_min = d_col_km * d_col_km
    far = 2.0 * d_col_km  # a pair this far apart along an axis is not close (cheap: skips the squares)
    n = len(new)
    for i in range(n):
        xi, yi = new[i]
        for j in range(i + 1, n):
            xj, yj = new[j]
            dx, dy = xi - xj, yi - yj
            if -far < dx < far and -far < dy < far and dx ** 2 + dy ** 2 < d2_min:
                return True
    return False


def avoid_collisions(pos: list, headings: list, step_km: list, vectors: list, width: float, height: float,
                     d_col_km: float) -> tuple[list, int]:
    """Algorithm 2's collision avoidance: units move in index order; a unit whose move would end within ``d_col_km``
    of a unit already placed turns to the nearest heading (alternating left and right) that keeps the separation.
    A unit with no safe heading keeps its own. Returns (headings, number of overrides)."""
    d2 = d_col_km * d_col_km
    n_h = len(vectors)
    turns = [0] + [s * k for k in range(1, n_h // 2 + 1) for s in (1, -1)]
    out = list(headings)
    placed: list = []
    overrides = 0
    for i, (x0, y0) in enumerate(pos):
        h = headings[i]
        if step_km[i] > 0.0 and placed:
            for turn in turns:
                cand = (headings[i] + turn) % n_h
                vx, vy = vectors[cand]
                x = min(max(x0 + vx * step_km[i], 0.0), width)
                y = min(max(y0 + vy * step_km[i], 0.0), height)
                if all((x - px) ** 2 + (y - py) ** 2 >= d2 for px, py in placed):
                    h = cand
                    break
            if h != headings[i]:
                out[i] = h
                overrides += 1
        vx, vy = vectors[out[i]]
        placed.append((min(max(x0 + vx * step_km[i], 0.0), width), min(max(y0 + vy * step_km[i], 0.0), height)))
    return out, overrides


def collisions(pos: list, d_col_km: float) -> list:
    """How many other units lie within ``d_col_km`` of each unit."""
    d2 = d_col_km * d_col_km
    far = 2.0 * d_col_km  # a pair this far apart along an axis is not close (cheap: skips the squares)
    n = len(pos)
    out = [0] * n
    for i in range(n):
        xi, yi = pos[i]
        for j in range(i + 1, n):
            dx, dy = xi - pos[j][0], yi - pos[j][1]
            if -far < dx < far and -far < dy < far and dx ** 2 + dy ** 2 < d2:
                out[i] += 1
                out[j] += 1
    return out


def fuel_burn(step_min: float, endurance_min: np.ndarray, extra_burn: np.ndarray) -> np.ndarray:
    """Fraction of a full tank burnt in one step: step / endurance at cruise, times (1 + extra) for sensors on."""
    return step_min / endurance_min * (1.0 + extra_burn)
