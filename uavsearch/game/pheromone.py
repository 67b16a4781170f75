"""Pheromone map for the exploration reward: a visit deposits on the sensed cells (capped at 1), the map evaporates
by a factor (1 - rho) per minute.

Evaporating the whole map every step would cost a full-map pass; instead the map is stored divided by the global decay
g(t) = (1 - rho)^t, so evaporation is one scalar update and a deposit touches only the footprint. True level = stored x g.
"""

from __future__ import annotations

import numpy as np

from uavsearch.game.belief import vdot


def decay_factor(rho_per_min: float, dt_min: float) -> float:
    return (1.0 - rho_per_min) ** dt_min


def novelty(stored_box: np.ndarray, mask_f: np.ndarray, n_cells: int, g: float) -> float:
    """Mean of (1 - pheromone) over the footprint cells (``mask_f`` 0/1 over the box, ``n_cells`` its sum):
    1 for unvisited ground, 0 for just-searched ground."""
    return 1.0 - float(vdot(stored_box, mask_f)) * g / n_cells


def deposit(stored_box: np.ndarray, mask_f: np.ndarray, g: float, amount: float, mask: np.ndarray | None = None,
            full: bool = False) -> None:
    """Add ``amount`` to the true level on the footprint cells, capped at 1 (in place, in stored units).
    Cells outside the footprint are unchanged: their stored value is at most 1 / g already. ``mask`` (bool, the
    footprint, ``mask_f > 0``) saves building it; ``full`` says that it covers the whole box (a plain fill)."""
    if amount >= 1.0:  # the common case: a visit saturates the cell
        if full:
            stored_box.fill(1.0 / g)
        else:
            np.copyto(stored_box, 1.0 / g, where=mask_f > 0.0 if mask is None else mask)
        return
    stored_box += mask_f * (amount / g)
    np.minimum(stored_box, 1.0 / g, out=stored_box)


def level(stored: np.ndarray, g: float) -> np.ndarray:
    """The true pheromone map."""
    return stored * g
