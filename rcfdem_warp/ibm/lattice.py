"""The uniform part of the grid as seen by the delta kernels: one :class:`Lattice` per velocity component.

Markers and their delta supports must lie where the grid is uniform (square cells of size h): the
kernels locate a marker's stencil by ``i = floor((x - ox)/h - w) + 1`` with ``ox`` the coordinate
array index 0 would have on the uniform spacing. The admissible index ranges exclude the ghost
layers and the boundary faces, so a stencil never touches boundary values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rcfdem_warp.kernels import ibm_delta as KD

from ..errors import ConfigError
from ..grid import GHOST, AxisGeometry, Grid


def uniform_run(ax: AxisGeometry, rtol: float = 1e-6) -> tuple[int, int, float]:
    """(first cell, one past the last cell, h) of the longest run of cells of the smallest width."""
    w = ax.widths
    h = float(w.min())
    ok = np.abs(w - h) <= rtol * h
    best, start, best_run = 0, None, (0, 0)
    for k, flag in enumerate(np.append(ok, False)):
        if flag and start is None:
            start = k
        elif not flag and start is not None:
            if k - start > best:
                best, best_run = k - start, (start, k)
            start = None
    return best_run[0], best_run[1], h


@dataclass(frozen=True)
class LatticeInfo:
    """Host copy of a component's lattice (array indices include the ghosts)."""

    ox: float
    oy: float
    h: float
    i_lo: int
    i_hi: int
    j_lo: int
    j_hi: int

    def to_device(self) -> KD.Lattice:
        s = KD.Lattice()
        s.ox, s.oy, s.inv_h = float(self.ox), float(self.oy), 1.0 / self.h
        s.i_lo, s.i_hi, s.j_lo, s.j_hi = self.i_lo, self.i_hi, self.j_lo, self.j_hi
        return s

    def stencil_fits(self, pts: np.ndarray, half_width: float) -> np.ndarray:
        """Per point: whether its delta stencil lies inside the admissible index range (as the kernels)."""
        p = np.atleast_2d(pts)
        n = int(round(2 * half_width))
        i0 = np.floor((p[:, 0] - self.ox) / self.h - half_width).astype(np.int64) + 1
        j0 = np.floor((p[:, 1] - self.oy) / self.h - half_width).astype(np.int64) + 1
        return (i0 >= self.i_lo) & (i0 + n - 1 <= self.i_hi) & (j0 >= self.j_lo) & (j0 + n - 1 <= self.j_hi)

    def box(self) -> tuple[float, float, float, float]:
        """Coordinates (x_lo, x_hi, y_lo, y_hi) of the admissible lattice points."""
        return (self.ox + self.i_lo * self.h, self.ox + self.i_hi * self.h,
                self.oy + self.j_lo * self.h, self.oy + self.j_hi * self.h)


@dataclass(frozen=True)
class UniformRegion:
    """The uniform core of the grid: spacing h, its extent, and the lattices of u and v."""

    h: float
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    lat_u: LatticeInfo
    lat_v: LatticeInfo

    def fits(self, pts: np.ndarray, half_width: float) -> np.ndarray:
        return self.lat_u.stencil_fits(pts, half_width) & self.lat_v.stencil_fits(pts, half_width)


def uniform_region(grid: Grid) -> UniformRegion:
    ax, ay = grid.ax, grid.ay
    ax0, ax1, hx = uniform_run(ax)
    ay0, ay1, hy = uniform_run(ay)
    if abs(hx - hy) > 1e-6 * max(hx, hy):
        raise ConfigError(
            f"grid: the uniform core has cells {hx:.6g} m x {hy:.6g} m: the immersed boundary method needs "
            "square cells (equal x and y spacing) where the bodies are")
    h = math.sqrt(hx * hy) if abs(hx - hy) > 0 else hx
    G = GHOST
    nx, ny = grid.nx, grid.ny
    # coordinates of array index 0 on the uniform spacing
    ox_face = ax.faces[ax0] - (ax0 + G) * h
    oy_face = ay.faces[ay0] - (ay0 + G) * h
    ox_cell = ax.centres[ax0] - (ax0 + G) * h
    oy_cell = ay.centres[ay0] - (ay0 + G) * h
    lat_u = LatticeInfo(ox=ox_face, oy=oy_cell, h=h,
                        i_lo=max(ax0, 1) + G, i_hi=min(ax1, nx - 1) + G, j_lo=ay0 + G, j_hi=ay1 - 1 + G)
    lat_v = LatticeInfo(ox=ox_cell, oy=oy_face, h=h,
                        i_lo=ax0 + G, i_hi=ax1 - 1 + G, j_lo=max(ay0, 1) + G, j_hi=min(ay1, ny - 1) + G)
    return UniformRegion(h=h, x_range=(float(ax.faces[ax0]), float(ax.faces[ax1])),
                         y_range=(float(ay.faces[ay0]), float(ay.faces[ay1])), lat_u=lat_u, lat_v=lat_v)
