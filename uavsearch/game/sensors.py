"""Footprint sensors (camera, magnetic anomaly detector, sonar buoys) and the weapon's kill probability.

A sensor at a position looks at the cells whose centres lie within its radius of the centre of the cell it is in.
The true UUV is detectable exactly when its cell is one of those cells, so the Bayes filter's likelihood and the
simulated reports come from the same model.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit


@dataclass(frozen=True)
class Footprint:
    """A sensor's footprint, precomputed once per scenario.

    :param half: box half-width in cells; the box is (2 half + 1) x (2 half + 1)
    :param mask: bool (2 half + 1, 2 half + 1), True on the cells the sensor sees
    :param miss: float32 box, the relative likelihood of no report (1 - pd inside, 1 outside)
    :param detect: float32 box, P(true detection) per cell (pd inside, 0 outside)
    :param r2_cells: squared radius in cells, for the truth test
    """

    half: int
    mask: np.ndarray
    miss: np.ndarray
    detect: np.ndarray
    r2_cells: float
    pd: float
    pfa: float

    @cached_property
    def n_cells(self) -> int:
        return int(self.mask.sum())

    @cached_property
    def stack(self) -> np.ndarray:
        """float32 (3, k, k): ``miss``, ``detect`` and ``mask`` as 0/1, the form the compiled kernels take."""
        return np.ascontiguousarray(np.stack([self.miss, self.detect, self.mask]).astype(np.float32))

    @cached_property
    def full(self) -> bool:
        """Whether the footprint covers its whole box."""
        return bool(self.mask.all())



def disk_mask(radius_km: float, cell_km: float) -> np.ndarray:
    """Bool box of the cells whose centres are within ``radius_km`` of the centre cell's centre (always >= 1 cell)."""
    r_cells = radius_km / cell_km
    half = int(np.floor(r_cells + 1e-9))
    d = np.arange(-half, half + 1)
    return (d[:, None] ** 2 + d[None, :] ** 2) <= r_cells**2 + 1e-9


def make_footprint(radius_km: float, cell_km: float, pd: float, pfa: float) -> Footprint:
    mask = disk_mask(radius_km, cell_km)
    return Footprint(
        half=mask.shape[0] // 2,
        mask=mask,
        miss=np.where(mask, 1.0 - pd, 1.0).astype(np.float32),
        detect=np.where(mask, pd, 0.0).astype(np.float32),
        r2_cells=(radius_km / cell_km) ** 2 + 1e-9,
        pd=pd,
        pfa=pfa,
    )


def combine(a: Footprint, b: Footprint) -> Footprint:
    """Two independent sensors on one platform (camera and MAD): their miss likelihoods multiply.
    The combined ``detect`` is 1 - P(both miss); pd/pfa are not meaningful for the combination."""
    half = max(a.half, b.half)

    def grow(arr: np.ndarray, fill: float) -> np.ndarray:
        k = half - arr.shape[0] // 2
        return np.pad(arr, k, constant_values=fill)

    miss = grow(a.miss, 1.0) * grow(b.miss, 1.0)
    mask = grow(a.mask, False) | grow(b.mask, False)
    return Footprint(half, mask, miss.astype(np.float32), (1.0 - miss).astype(np.float32), max(a.r2_cells, b.r2_cells),
                     float("nan"), float("nan"))


@njit(cache=True)
def cell_of(x_km: float, y_km: float, cell_km: float, nx: int, ny: int) -> tuple[int, int]:
    """Grid cell (i, j) holding a position; positions on the far edge belong to the last cell."""
    i, j = int(x_km / cell_km), int(y_km / cell_km)
    return (i if i < nx else nx - 1), (j if j < ny else ny - 1)  # min() without the builtin's call cost


def in_footprint(sensor_cell: tuple[int, int], target_cell: tuple[int, int], r2_cells: float) -> bool:
    di, dj = target_cell[0] - sensor_cell[0], target_cell[1] - sensor_cell[1]
    return di * di + dj * dj <= r2_cells


@njit(cache=True)
def look(in_fp: bool, pd: float, pfa: float, u_detect: float, u_false: float) -> tuple[bool, bool]:
    """One look: returns (report, true_detection) from two uniform draws.
    A report is a true detection (UUV in footprint, with pd) or a false alarm (pfa), independently."""
    true_detection = in_fp and u_detect < pd
    return true_detection or u_false < pfa, true_detection


def kill_probability(distance_km: float, pk_max: float, sigma_km: float) -> float:
    """P(neutralize) for a release at ``distance_km`` from the UUV: pk_max exp(-d^2 / (2 sigma^2))."""
    return pk_max * float(np.exp(-0.5 * (distance_km / sigma_km) ** 2))
