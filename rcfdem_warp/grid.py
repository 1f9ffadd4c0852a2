"""The fixed Eulerian grid: 1D axes (uniform or stretched) and the 2D staggered (MAC) layout.

MAC layout of an ``nx x ny`` grid with ``G`` ghost layers (``G = GHOST = 2``)::

        yf[j+1] +-----v[i,j+1]-----+
                |                  |
        yc[j]   u[i,j]   p[i,j]   u[i+1,j]
                |                  |
        yf[j]   +------v[i,j]------+
              xf[i]     xc[i]    xf[i+1]

* ``p`` at cell centres ``(xc[i], yc[j])``: device array of shape ``(nx + 2G, ny + 2G)``;
* ``u`` on x-faces ``(xf[i], yc[j])``, ``i = 0..nx``: shape ``(nx + 1 + 2G, ny + 2G)``;
* ``v`` on y-faces ``(xc[i], yf[j])``, ``j = 0..ny``: shape ``(nx + 2G, ny + 1 + 2G)``.

Index ``i`` of the physical grid is stored at array index ``i + G``; ghost layers hold boundary
conditions so that interior stencils have no branches. Iterative solvers work on *compact* arrays
of their unknowns only (no ghosts).

Spacing: ``dxc[i] = xf[i+1] - xf[i]`` (cell width), ``dxf[i] = xc[i] - xc[i-1]`` (distance between the
centres on either side of face ``i``; at a boundary face the ghost cell mirrors the first cell).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, require

GHOST = 2


@dataclass(frozen=True, kw_only=True)
class UniformAxis:
    """A uniformly spaced axis."""

    lo: float
    """Lower end of the domain [m]."""
    hi: float
    """Upper end of the domain [m]."""
    cells: int
    """Number of cells."""

    def __post_init__(self):
        require(isinstance(self.cells, (int, np.integer)) and self.cells > 0, "cells", self.cells,
                "a positive integer number of cells")
        require(math.isfinite(self.lo) and math.isfinite(self.hi) and self.hi > self.lo, "hi",
                self.hi, f"a finite upper end greater than lo = {self.lo}")

    def faces(self) -> np.ndarray:
        return np.linspace(self.lo, self.hi, self.cells + 1)


@dataclass(frozen=True, kw_only=True)
class StretchedAxis:
    """A uniform core ``[core_lo, core_hi]`` of spacing ``h`` with geometric stretching to both ends.

    The stretched parts grow by a constant ratio no larger than ``max_ratio``, chosen so that they
    end exactly at ``lo`` and ``hi`` (as the paper's 816 x 448 cylinder mesh).
    """

    lo: float
    """Lower end of the domain [m]."""
    hi: float
    """Upper end of the domain [m]."""
    core_lo: float
    """Lower end of the uniform core [m]."""
    core_hi: float
    """Upper end of the uniform core [m]."""
    h: float
    """Cell size in the uniform core [m]."""
    max_ratio: float = 1.05
    """Largest ratio of neighbouring cell sizes in the stretched parts (1 < ratio <= 1.2)."""

    def __post_init__(self):
        require(math.isfinite(self.lo) and math.isfinite(self.hi) and self.hi > self.lo, "hi",
                self.hi, f"a finite upper end greater than lo = {self.lo}")
        require(self.lo <= self.core_lo < self.core_hi <= self.hi, "core_lo/core_hi",
                (self.core_lo, self.core_hi), f"lo <= core_lo < core_hi <= hi with lo={self.lo}, hi={self.hi}")
        require(self.h > 0 and math.isfinite(self.h), "h", self.h, "a positive core cell size")
        require(1.0 < self.max_ratio <= 1.2, "max_ratio", self.max_ratio, "a growth ratio in (1, 1.2]")
        n_core = (self.core_hi - self.core_lo) / self.h
        require(abs(n_core - round(n_core)) < 1e-6 * max(1.0, n_core) and round(n_core) >= 1, "h", self.h,
                f"a spacing that divides the core length {self.core_hi - self.core_lo} into a whole number "
                f"of cells (it gives {n_core:.6g})")
        for name, length in (("core_lo - lo", self.core_lo - self.lo), ("hi - core_hi", self.hi - self.core_hi)):
            require(length == 0 or length >= self.h * (1 - 1e-9), name, length,
                    f"0 or at least one core cell (h = {self.h})")
        self.faces()  # the stretched parts must fit with cells no smaller than h (a clear error now)

    @property
    def cells(self) -> int:
        return len(self.faces()) - 1

    def _stretch(self, length: float, name: str = "stretched length") -> np.ndarray:
        """Widths of the stretched cells covering ``length``, growing away from the core."""
        if length <= 0:
            return np.zeros(0)
        h, rmax = self.h, self.max_ratio
        # fewest cells m such that h*(r + r^2 + ... + r^m) >= length at r = rmax
        m, total = 0, 0.0
        while total < length * (1 - 1e-12):
            m += 1
            total += h * rmax**m
        # ratio r <= rmax with h * sum_{k=1..m} r^k == length (bisection; the sum grows with r)
        lo_r, hi_r = 1.0, rmax
        if h * m > length * (1 + 1e-9):
            # m cells of at least h overfill it and m - 1 growing by at most max_ratio cannot reach it: a
            # last cell below h would follow (finer than the core it should coarsen from); refuse instead
            reach = h * sum(rmax**k for k in range(1, m))
            raise ConfigError(f"{name} = {length:.6g} is not allowed with h = {h:g} and max_ratio = {rmax:g}: "
                              f"cells no smaller than h cover at most {reach:.6g} with {m - 1} cells and at least "
                              f"{h * m:.6g} with {m}; move the core end or the domain end (or raise max_ratio)")
        if h * m >= length:  # exactly m core-sized cells
            return np.full(m, length / m)
        for _ in range(200):
            r = 0.5 * (lo_r + hi_r)
            s = h * sum(r**k for k in range(1, m + 1))
            if s > length:
                hi_r = r
            else:
                lo_r = r
        widths = h * r ** np.arange(1, m + 1)
        widths *= length / widths.sum()
        return widths

    def faces(self) -> np.ndarray:
        n_core = int(round((self.core_hi - self.core_lo) / self.h))
        core = self.core_lo + self.h * np.arange(n_core + 1)
        core[-1] = self.core_hi
        left = self._stretch(self.core_lo - self.lo, "core_lo - lo")
        right = self._stretch(self.hi - self.core_hi, "hi - core_hi")
        left_faces = self.core_lo - np.cumsum(left)[::-1]
        right_faces = self.core_hi + np.cumsum(right)
        f = np.concatenate([left_faces, core, right_faces])
        f[0], f[-1] = self.lo, self.hi
        return f


Axis = UniformAxis | StretchedAxis


def axis_from_dict(d: dict) -> Axis:
    """Build an axis from a TOML/JSON table (keys of UniformAxis or StretchedAxis)."""
    keys = set(d)
    uniform_keys = {"lo", "hi", "cells"}
    stretched_keys = {"lo", "hi", "core_lo", "core_hi", "h", "max_ratio"}
    if keys <= uniform_keys and "cells" in keys:
        return UniformAxis(**d)
    if keys <= stretched_keys and {"core_lo", "core_hi", "h"} <= keys:
        return StretchedAxis(**d)
    raise ConfigError(
        f"grid axis keys {sorted(keys)} are not allowed: give either {sorted(uniform_keys)} (uniform) "
        f"or {sorted(stretched_keys - {'max_ratio'})} plus optional max_ratio (stretched)")


@dataclass(frozen=True)
class AxisGeometry:
    """Host-side geometry of one axis: faces, centres and spacings (no ghosts)."""

    faces: np.ndarray
    periodic: bool = False
    centres: np.ndarray = field(init=False)
    widths: np.ndarray = field(init=False)

    def __post_init__(self):
        f = np.asarray(self.faces, dtype=np.float64)
        object.__setattr__(self, "faces", f)
        object.__setattr__(self, "centres", 0.5 * (f[1:] + f[:-1]))
        object.__setattr__(self, "widths", np.diff(f))
        if np.any(self.widths <= 0):
            raise ConfigError("grid faces must increase strictly")

    @property
    def n(self) -> int:
        return len(self.widths)

    @property
    def length(self) -> float:
        return float(self.faces[-1] - self.faces[0])

    def ghosted_widths(self, g: int = GHOST) -> np.ndarray:
        """Cell widths with ``g`` ghost cells each side (mirrored, or wrapped when periodic)."""
        w = self.widths
        if self.periodic:
            left, right = w[-g:], w[:g]
        else:
            left, right = w[:g][::-1], w[-g:][::-1]
        return np.concatenate([left, w, right])

    def ghosted_centres(self, g: int = GHOST) -> np.ndarray:
        wg = self.ghosted_widths(g)
        fg = np.concatenate([[self.faces[0] - wg[:g].sum()], self.faces[0] - wg[:g].sum() + np.cumsum(wg)])
        return 0.5 * (fg[1:] + fg[:-1])

    def ghosted_faces(self, g: int = GHOST) -> np.ndarray:
        wg = self.ghosted_widths(g)
        start = self.faces[0] - wg[:g].sum()
        return np.concatenate([[start], start + np.cumsum(wg)])

    def face_distances(self, g: int = GHOST) -> np.ndarray:
        """``dxf`` on faces -g..n+g: distance between the centres either side of each face."""
        c = self.ghosted_centres(g + 1)
        return np.diff(c)

    def is_uniform(self, rtol: float = 1e-9) -> bool:
        return bool(np.all(np.abs(self.widths - self.widths[0]) <= rtol * self.widths[0]))

    def uniform_range(self, rtol: float = 1e-6) -> tuple[float, float, float]:
        """The span ``(lo, hi)`` of the widest run of cells of the smallest width, and that width."""
        h = self.widths.min()
        ok = np.abs(self.widths - h) <= rtol * h
        best, start, best_range = 0, None, (0, 0)
        for k, flag in enumerate(np.append(ok, False)):
            if flag and start is None:
                start = k
            elif not flag and start is not None:
                if k - start > best:
                    best, best_range = k - start, (start, k)
                start = None
        a, b = best_range
        return float(self.faces[a]), float(self.faces[b]), float(h)


@dataclass(frozen=True, kw_only=True)
class GridSpec:
    """The grid of a scene: one axis per direction."""

    x: Axis
    """Axis along x (UniformAxis or StretchedAxis)."""
    y: Axis
    """Axis along y (UniformAxis or StretchedAxis)."""

    def __post_init__(self):
        for name, ax in (("grid.x", self.x), ("grid.y", self.y)):
            if not isinstance(ax, (UniformAxis, StretchedAxis)):
                raise ConfigError(f"{name} = {ax!r} is not allowed: a UniformAxis or a StretchedAxis")

    @property
    def nx(self) -> int:
        return self.x.cells

    @property
    def ny(self) -> int:
        return self.y.cells

    @staticmethod
    def uniform(nx: int, ny: int, lx: float = 1.0, ly: float = 1.0, x0: float = 0.0, y0: float = 0.0) -> "GridSpec":
        return GridSpec(x=UniformAxis(lo=x0, hi=x0 + lx, cells=nx), y=UniformAxis(lo=y0, hi=y0 + ly, cells=ny))


class Grid:
    """Host geometry of the MAC grid (both axes), built from a GridSpec and the periodicity."""

    def __init__(self, spec: GridSpec, periodic_x: bool = False, periodic_y: bool = False):
        self.spec = spec
        self.ax = AxisGeometry(spec.x.faces(), periodic=periodic_x)
        self.ay = AxisGeometry(spec.y.faces(), periodic=periodic_y)

    @property
    def nx(self) -> int:
        return self.ax.n

    @property
    def ny(self) -> int:
        return self.ay.n

    @property
    def cells(self) -> int:
        return self.nx * self.ny

    @property
    def shape_p(self) -> tuple[int, int]:
        return (self.nx + 2 * GHOST, self.ny + 2 * GHOST)

    @property
    def shape_u(self) -> tuple[int, int]:
        return (self.nx + 1 + 2 * GHOST, self.ny + 2 * GHOST)

    @property
    def shape_v(self) -> tuple[int, int]:
        return (self.nx + 2 * GHOST, self.ny + 1 + 2 * GHOST)

    @property
    def min_spacing(self) -> float:
        return float(min(self.ax.widths.min(), self.ay.widths.min()))

    def cell_areas(self) -> np.ndarray:
        return np.outer(self.ax.widths, self.ay.widths)
