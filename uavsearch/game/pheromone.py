"""Pheromone map for the exploration reward: a visit deposits on the sensed cells (capped at 1), the map evaporates
by a factor (1 - rho) per minute.

Evaporating the whole map every step would cost a full-map pass; instead the map is stored divided by the global decay
g(t) = (1 - rho)^t, so evaporation is one scalar update and a deposit touches only the footprint. True level = stored x g.
"""

from __future__ import annotations

import numpy as np


def decay_factor(rho_per_min: float, dt_min: float) -> float:
    return (1.0 - rho_per_min) ** dt_min


def novelty(stored_box: np.ndarray, mask: np.ndarray, g: float) -> float:
    """Mean of (1 - pheromone) over the footprint cells: 1 for unvisited ground, 0 for just-searched ground."""
    return 1.0 - float(stored_box[mask].mean()) * g


def deposit(stored_box: np.ndarray, mask: np.ndarray, g: float, amount: float) -> None:
    """Add ``amount`` to the true level on the footprint cells, capped at 1 (in place, in stored units)."""
    level = np.minimum(stored_box * g + amount, 1.0)
    stored_box[mask] = level[mask] / g


def level(stored: np.ndarray, g: float) -> np.ndarray:
    """The true pheromone map."""
    return stored * g
