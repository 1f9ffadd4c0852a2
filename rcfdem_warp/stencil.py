"""Host construction of the per-axis stencils (kernels/linalg.py Stencil1D) and multigrid transfers.

Two kinds of axis, for compact arrays of unknowns:

* a *cell* axis: unknowns at the cell centres of the axis (pressure in both directions; the
  tangential velocity component). Ends are ``neumann``, ``dirichlet`` (value 0 on the boundary face,
  ghost = -first) or ``periodic``.
* a *face* axis: unknowns on the interior faces (the normal velocity component); the boundary faces
  carry known values (Dirichlet), or the axis is periodic and faces 0..n-1 are unknowns.

Coefficients are 1 / (distance between the two unknowns), so that with the extents ``w`` the 2D
operator is the volume-weighted (symmetric) finite-volume Laplacian.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from rcfdem_warp.kernels import linalg as K

from .grid import GHOST, AxisGeometry

END_KINDS = ("neumann", "dirichlet", "periodic")


@dataclass
class AxisStencil:
    """Host copy of a Stencil1D plus where its unknowns sit in the ghosted field arrays."""

    w: np.ndarray
    cm: np.ndarray
    cp: np.ndarray
    dg: np.ndarray
    im: np.ndarray
    ip: np.ndarray
    offset: int  # ghosted array index of unknown 0

    @property
    def n(self) -> int:
        return len(self.w)

    @property
    def uniform(self) -> bool:
        """All extents equal (to round-off): the axis's modes are orthogonal in the plain inner product too."""
        return bool(np.allclose(self.w, self.w[0], rtol=1e-12, atol=0.0))

    @property
    def periodic(self) -> bool:
        """The ends wrap around (cell_axis or face_axis of a periodic axis)."""
        return self.n > 1 and (self.im[0] != 0 or self.ip[-1] != self.n - 1)

    def to_device(self, device, dtype=wp.float64):
        """The device stencil struct in ``dtype`` (kernels/linalg.py STENCIL_TYPES)."""
        s = K.STENCIL_TYPES[dtype]()
        s.w = wp.array(self.w, dtype=dtype, device=device)
        s.cm = wp.array(self.cm, dtype=dtype, device=device)
        s.cp = wp.array(self.cp, dtype=dtype, device=device)
        s.dg = wp.array(self.dg, dtype=dtype, device=device)
        s.ex = wp.array(self.boundary_terms(), dtype=dtype, device=device)
        s.im = wp.array(self.im.astype(np.int32), dtype=wp.int32, device=device)
        s.ip = wp.array(self.ip.astype(np.int32), dtype=wp.int32, device=device)
        return s

    def boundary_terms(self) -> np.ndarray:
        """dg - cm - cp: the diagonal's boundary (Dirichlet, known-face) terms, exactly 0 elsewhere (the
        kernels' difference form of the operator relies on it; kernels/linalg.py row_apply)."""
        ex = self.dg - self.cm - self.cp
        ex[np.abs(ex) <= 1e-12 * np.abs(self.dg)] = 0.0  # rounding of dg = cm + cp
        return ex

    def matrix(self) -> np.ndarray:
        """Dense 1D operator (for tests): (dg x - cm x[im] - cp x[ip])."""
        n = self.n
        a = np.zeros((n, n))
        for k in range(n):
            a[k, k] += self.dg[k]
            a[k, self.im[k]] -= self.cm[k]
            a[k, self.ip[k]] -= self.cp[k]
        return a


def cell_axis(ax: AxisGeometry, lo: str, hi: str, quadratic_walls: bool = False) -> AxisStencil:
    """Unknowns at the n cell centres; ``lo``/``hi`` in END_KINDS (both periodic or neither).

    ``quadratic_walls``: the operator of the velocity component tangential to a Dirichlet wall whose
    ghost value is the quadratic extrapolation ``(8 u_w - 6 u_0 + u_1) / 3`` (kernels/boundary.py).
    That closure's wall row, multiplied by 3/4, is the mirror closure's row (dg += 2/w) with the
    extent ``w[0]`` scaled by 3/4; scaling ``w`` keeps the operator symmetric and makes the implicit
    (Crank-Nicolson) operator consistent with the explicit one.
    """
    assert lo in END_KINDS and hi in END_KINDS
    assert (lo == "periodic") == (hi == "periodic")
    w = ax.widths.copy()
    c = ax.centres
    n = len(w)
    cm = np.zeros(n)
    cp = np.zeros(n)
    dg = np.zeros(n)
    im = np.arange(n)
    ip = np.arange(n)
    if n > 1:
        d = np.diff(c)  # distances between neighbouring centres
        cm[1:] = 1.0 / d
        cp[:-1] = 1.0 / d
        im[1:] = np.arange(n - 1)
        ip[:-1] = np.arange(1, n)
    if lo == "periodic":
        dwrap = 0.5 * (w[0] + w[-1])
        cm[0] = cp[-1] = 1.0 / dwrap
        im[0], ip[-1] = n - 1, 0
    dg += cm + cp
    if lo == "dirichlet":
        dg[0] += 2.0 / w[0]
    if hi == "dirichlet":
        dg[-1] += 2.0 / w[-1]
    if quadratic_walls:
        if lo == "dirichlet":
            w[0] *= 0.75
        if hi == "dirichlet":
            w[-1] *= 0.75
    return AxisStencil(w=w, cm=cm, cp=cp, dg=dg, im=im, ip=ip, offset=GHOST)


def face_axis(ax: AxisGeometry) -> AxisStencil:
    """Unknowns on the faces normal to this axis (interior faces, or 0..n-1 when periodic)."""
    wc = ax.widths
    c = ax.centres
    n = len(wc)
    if ax.periodic:
        m = n
        w = np.empty(m)
        w[0] = 0.5 * (wc[0] + wc[-1])
        w[1:] = np.diff(c)
        cm = 1.0 / np.roll(wc, 1)  # face f: lower neighbour face f-1 across cell f-1
        cp = 1.0 / wc  # upper neighbour face f+1 across cell f
        im = (np.arange(m) - 1) % m
        ip = (np.arange(m) + 1) % m
        dg = cm + cp
        return AxisStencil(w=w, cm=cm, cp=cp, dg=dg, im=im, ip=ip, offset=GHOST)
    m = n - 1  # faces 1..n-1
    if m < 1:
        raise ValueError("a non-periodic axis needs at least 2 cells")
    w = np.diff(c)
    cm = 1.0 / wc[:-1]  # towards face f-1 across cell f-1 (f = 1..n-1)
    cp = 1.0 / wc[1:]  # towards face f+1 across cell f
    dg = cm + cp  # the boundary faces 0 and n are known values: their coefficients stay in dg
    im = np.arange(m) - 1
    ip = np.arange(m) + 1
    cm[0] = 0.0
    im[0] = 0
    cp[-1] = 0.0
    ip[-1] = m - 1
    return AxisStencil(w=w, cm=cm, cp=cp, dg=dg, im=im, ip=ip, offset=GHOST + 1)


def face_control_volumes(ax: AxisGeometry) -> AxisGeometry:
    """The control volumes of the face unknowns of ``face_axis(ax)`` as an axis of cells (their edges are
    the cell centres), in the same order: what the momentum multigrid coarsens."""
    c = ax.centres
    if ax.periodic:  # faces 0..n-1: face 0's volume reaches back to the last centre, one period down
        return AxisGeometry(np.concatenate([[c[-1] - ax.length], c]), periodic=True)
    return AxisGeometry(c.copy())


def coarsen_axis(ax: AxisGeometry) -> AxisGeometry | None:
    """Merge pairs of cells (the last cell alone when n is odd); None when the axis cannot coarsen."""
    n = ax.n
    if n <= 2 or (ax.periodic and n % 2):
        return None
    f = ax.faces
    cf = f[0::2]
    if n % 2:
        cf = np.append(cf, f[-1])
    return AxisGeometry(cf, periodic=ax.periodic)


def prolongation_1d(fine: AxisGeometry, coarse: AxisGeometry | None):
    """For each fine cell: (coarse index a, coarse index b, weight of a); linear in the centres.

    With ``coarse is None`` (the axis did not coarsen) the map is the identity.
    """
    nf = fine.n
    if coarse is None:
        idx = np.arange(nf)
        return idx, idx, np.ones(nf)
    cf, cc = fine.centres, coarse.centres
    nc = coarse.n
    L = fine.length
    a = np.zeros(nf, dtype=np.int64)
    b = np.zeros(nf, dtype=np.int64)
    wa = np.ones(nf)
    for k in range(nf):
        p = k // 2
        a[k] = p
        x = cf[k]
        if abs(x - cc[p]) <= 1e-12 * L:
            b[k] = p
            continue
        o = p - 1 if x < cc[p] else p + 1
        if 0 <= o < nc:
            xo = cc[o]
        elif coarse.periodic:
            o %= nc
            xo = cc[o] + (L if p == nc - 1 and o == 0 else -L if p == 0 and o == nc - 1 else 0.0)
        else:  # beyond the last coarse centre: constant extrapolation
            b[k] = p
            continue
        b[k] = o
        wa[k] = 1.0 - abs(x - cc[p]) / abs(xo - cc[p])
    return a, b, wa


def restriction_1d(a: np.ndarray, b: np.ndarray, wa: np.ndarray, nc: int):
    """Transpose of the 1D prolongation, as up to 4 (fine index, weight) pairs per coarse index."""
    rows: list[list[tuple[int, float]]] = [[] for _ in range(nc)]
    for k in range(len(a)):
        if a[k] == b[k]:
            rows[a[k]].append((k, 1.0))
        else:
            rows[a[k]].append((k, wa[k]))
            rows[b[k]].append((k, 1.0 - wa[k]))
    width = max(4, max(len(r) for r in rows))
    idx = np.zeros((nc, width), dtype=np.int32)
    wgt = np.zeros((nc, width))
    for i, r in enumerate(rows):
        for s, (k, w) in enumerate(r):
            idx[i, s], wgt[i, s] = k, w
    if width > 4:
        raise AssertionError("restriction stencil wider than 4")
    return idx, wgt
