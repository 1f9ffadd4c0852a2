"""Settings of the unresolved CFD-DEM mode (``[coupling.unresolved]``) and the host forms of its drag
law (references for tests and reports). Method: docs/unresolved.md."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..errors import require
from ..tables import dataclass_from

__all__ = ["UnresolvedSettings", "di_felice_force", "terminal_slip", "richardson_zaki_exponent",
           "KERNEL_MIN_CELLS", "MAX_SUPPORT_CELLS", "DRAG_LAWS", "VOID_FRACTION_ESTIMATES"]

DRAG_LAWS = ("di_felice",)
VOID_FRACTION_ESTIMATES = ("hard_disk", "exclude_self")
KERNEL_MIN_CELLS = 1.5
"""The kernel radius is at least this many cells, so that a particle smaller than a cell still spreads
smoothly over its neighbours (eps and the exchange vary smoothly as it crosses cells)."""
MAX_SUPPORT_CELLS = 64
"""Largest kernel diameter in cells (2 R / h): a particle loop visits (2 R / h)^2 grid points, so a
grid much finer than the particles costs (2 R / h)^2 per particle; above this use a coarser grid or
the resolved mode."""


@dataclass(frozen=True, kw_only=True)
class UnresolvedSettings:
    """Unresolved CFD-DEM: bodies seen by the fluid through a void fraction and a drag law."""

    cells: tuple[int, int] | None = None
    """Cells (nx, ny) of the unresolved grid over the scene's domain (uniform); None: the scene's grid,
    which must then be uniform."""
    drag: str = "di_felice"
    """Drag law: di_felice (Di Felice 1994)."""
    smoothing: float = 2.0
    """Kernel radius R in particle diameters (>= 1; at least KERNEL_MIN_CELLS cells): the void fraction,
    the fluid sampled at a particle and the exchanged momentum all use it. One particle alone lowers
    eps by at most 3/4 (d / R)^2 (0.19 at R = 2 d)."""
    min_void_fraction: float = 0.1
    """Floor of eps (a clip, counted and reported: where it acts the solid volume is not conserved)."""
    pressure_force: bool = True
    """The fluid's pressure-gradient force -V grad p on the particles (model A; buoyancy is always on)."""
    void_fraction_estimate: str = "exclude_self"
    """The eps the drag law sees (that of the suspension around a particle). exclude_self: the kernel
    average without the particle's own share, which reads high because no neighbour lies within a
    diameter (the correlation hole); hard_disk: adds back (1 - S(0)) of the own share, S(0) = (1 -
    phi)^3 / (1 + phi) the hard-disk structure factor at zero wavenumber. hard_disk is the better eps
    in a random suspension, but its stronger drag in a dense bed made the explicit drag on the fluid
    diverge (the 64-disk box at t = 6.2 s), so it is not the default (docs/unresolved.md)."""

    def __post_init__(self):
        if self.cells is not None:
            c = tuple(self.cells)
            require(len(c) == 2 and all(isinstance(k, (int, np.integer)) and not isinstance(k, bool) and k >= 2
                                        for k in c), "coupling.unresolved.cells", self.cells,
                    "two integers (nx, ny) >= 2, or None for the scene's grid")
            object.__setattr__(self, "cells", (int(c[0]), int(c[1])))
        require(self.drag in DRAG_LAWS, "coupling.unresolved.drag", self.drag, f"one of {list(DRAG_LAWS)}")
        s = self.smoothing
        require(isinstance(s, (int, float)) and not isinstance(s, bool) and math.isfinite(s) and s >= 1.0,
                "coupling.unresolved.smoothing", s, "a kernel radius >= 1 particle diameter")
        e = self.min_void_fraction
        require(isinstance(e, (int, float)) and 0.01 <= e <= 0.5, "coupling.unresolved.min_void_fraction", e,
                "a void fraction in [0.01, 0.5]")
        require(isinstance(self.pressure_force, bool), "coupling.unresolved.pressure_force", self.pressure_force,
                "true or false")
        require(self.void_fraction_estimate in VOID_FRACTION_ESTIMATES, "coupling.unresolved.void_fraction_estimate",
                self.void_fraction_estimate, f"one of {list(VOID_FRACTION_ESTIMATES)}")

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def unresolved_settings_from_dict(d, where: str = "coupling.unresolved") -> UnresolvedSettings:
    """The ``[coupling.unresolved]`` table; unknown keys are errors."""
    return dataclass_from(UnresolvedSettings, d, where,
                          convert={"cells": lambda c: tuple(c) if isinstance(c, list) else c})


# ---------------------------------------------------------------------------------------------------
# the drag law on the host (the device form is kernels/unresolved.py di_felice_coefficient)
def di_felice_force(slip: float, eps: float, d: float, rho: float, nu: float) -> float:
    """Di Felice drag per unit depth on a disk (N/m) at interstitial slip speed ``slip``."""
    re = max(eps * slip * d / nu, 1e-12)
    chi = 3.7 - 0.65 * math.exp(-(1.5 - math.log10(re)) ** 2 / 2.0)
    cd_w = (0.63 * math.sqrt(slip) + 4.8 * math.sqrt(nu / (eps * d))) ** 2
    return 0.5 * rho * d * cd_w * eps ** (2.0 - chi) * slip


def terminal_slip(weight: float, eps: float, d: float, rho: float, nu: float) -> float:
    """The slip speed at which the drag equals ``weight`` (N/m), by bisection."""
    lo, hi = 0.0, 1.0
    while di_felice_force(hi, eps, d, rho, nu) < weight:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if di_felice_force(mid, eps, d, rho, nu) < weight:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def richardson_zaki_exponent(re_t: float) -> float:
    """Richardson & Zaki (1954) n(Re_t) of U = U_t eps^n (wall effects d/D -> 0)."""
    if re_t < 0.2:
        return 4.65
    if re_t < 1.0:
        return 4.35 * re_t ** -0.03
    if re_t < 500.0:
        return 4.45 * re_t ** -0.1
    return 2.39
