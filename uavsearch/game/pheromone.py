"""Pheromone map for the exploration reward: a visit deposits on the sensed cells (capped at 1), the map evaporates
by a factor (1 - rho) per minute.

Evaporating the whole map every step would cost a full-map pass; instead the map is stored divided by the global decay
g(t) = (1 - rho)^t, so evaporation is one scalar update and a deposit touches only the footprint. True level = stored x g.
The stored map is float64, padded like the belief (see ``world.py``); a footprint is addressed by its box's corner.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def decay_factor(rho_per_min: float, dt_min: float) -> float:
    return (1.0 - rho_per_min) ** dt_min


@njit(cache=True)
def novelty(stored, top: int, left: int, mask, n_cells: int, g: float) -> float:
    """Mean of (1 - pheromone) over the footprint cells (``mask`` k x k bool, ``n_cells`` its count) of the box at
    (top, left): 1 for unvisited ground, 0 for just-searched ground. Summed in row order."""
    k = mask.shape[0]
    total = 0.0
    for i in range(k):
        for j in range(k):
            if mask[i, j]:
                total += stored[top + i, left + j]
    return 1.0 - total * g / n_cells


@njit(cache=True)
def deposit(stored, top: int, left: int, mask, g: float, amount: float) -> None:
    """Add ``amount`` to the true level on the footprint cells of the box at (top, left), capped at 1 (in place, in
    stored units). Cells outside the footprint are unchanged: their stored value is at most 1 / g already."""
    k = mask.shape[0]
    cap = 1.0 / g
    add = amount / g
    for i in range(k):
        for j in range(k):
            if mask[i, j]:
                if amount >= 1.0:  # the common case: a visit saturates the cell
                    stored[top + i, left + j] = cap
                else:
                    v = stored[top + i, left + j] + add
                    stored[top + i, left + j] = v if v < cap else cap


def level(stored: np.ndarray, g: float) -> np.ndarray:
    """The true pheromone map."""
    return stored * g
