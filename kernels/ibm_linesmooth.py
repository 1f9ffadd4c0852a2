"""Zebra line Gauss-Seidel for the tensor-product operators of kernels/linalg.py (host side:
rcfdem_warp/ibm/pressure.py).

Why: the stretched grids around immersed bodies have cells of aspect ratio 30-80 where a uniform
core meets the stretched far field; the point red-black Gauss-Seidel smoother of the project's
multigrid cannot smooth errors along the weakly coupled direction there, and MGPCG needs 75-120
iterations instead of 6 (measured on the cylinder grids). Solving whole grid lines exactly
(tridiagonal, Thomas algorithm) in both directions in turn makes the smoother robust to any
anisotropy (Trottenberg, Oosterlee & Schueller, Multigrid, 2001, section 5.1).

Operator (kernels/linalg.py): ``A x = beta wx wy x + alpha [wy (dgx x - cmx x_im - cpx x_ip)
+ wx (dgy x - cmy x_jm - cpy x_jp)]``. An x-line (fixed j) solves the tridiagonal part in i exactly,
with the values of the neighbouring lines j +- 1 taken from x (lines of one colour are independent);
a periodic wrap link along the line is lagged (taken from x) instead of solved. Each thread solves
one line; the forward-elimination coefficients go to float64 scratch arrays.
"""

from typing import Any

import warp as wp

from .linalg import Stencil1D, neighbours_y


@wp.kernel
def line_gs_x(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Stencil1D,
    sy: Stencil1D,
    ab: wp.array(dtype=wp.float64),
    color: int,
    cs: wp.array2d(dtype=wp.float64),
    ds: wp.array2d(dtype=wp.float64),
):
    """Exact solve of the x-lines j = color, color + 2, ... (thread t: line j = 2 t + color)."""
    t = wp.tid()
    j = 2 * t + color
    ni = x.shape[0]
    nj = x.shape[1]
    if j < nj:
        alpha = ab[0]
        beta = ab[1]
        wy = sy.w[j]
        dgy = sy.dg[j]
        cmy = sy.cm[j]
        cpy = sy.cp[j]
        jm, jp = neighbours_y(sy, j, nj)
        cprev = wp.float64(0.0)
        dprev = wp.float64(0.0)
        for i in range(ni):
            wx = sx.w[i]
            d = alpha * (wy * sx.dg[i] + wx * dgy) + beta * wx * wy
            lo = -alpha * wy * sx.cm[i]
            up = -alpha * wy * sx.cp[i]
            r = wp.float64(b[i, j]) + alpha * wx * (cmy * wp.float64(x[i, jm]) + cpy * wp.float64(x[i, jp]))
            if i == 0:
                r = r - lo * wp.float64(x[sx.im[i], j])  # wrap link (zero coefficient when not periodic)
                lo = wp.float64(0.0)
            if i == ni - 1:
                r = r - up * wp.float64(x[sx.ip[i], j])
                up = wp.float64(0.0)
            den = d - lo * cprev
            cnew = wp.float64(0.0)
            dnew = wp.float64(0.0)
            if den != wp.float64(0.0):
                cnew = up / den
                dnew = (r - lo * dprev) / den
            cs[i, j] = cnew
            ds[i, j] = dnew
            cprev = cnew  # carried in registers: the elimination chain does not wait on memory
            dprev = dnew
        val = dprev
        x[ni - 1, j] = x.dtype(val)
        for k in range(ni - 1):
            i = ni - 2 - k
            val = ds[i, j] - cs[i, j] * val
            x[i, j] = x.dtype(val)


@wp.kernel
def line_gs_y(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Stencil1D,
    sy: Stencil1D,
    ab: wp.array(dtype=wp.float64),
    color: int,
    cs: wp.array2d(dtype=wp.float64),
    ds: wp.array2d(dtype=wp.float64),
):
    """Exact solve of the y-lines i = color, color + 2, ... (thread t: line i = 2 t + color)."""
    t = wp.tid()
    i = 2 * t + color
    ni = x.shape[0]
    nj = x.shape[1]
    if i < ni:
        alpha = ab[0]
        beta = ab[1]
        wx = sx.w[i]
        dgx = sx.dg[i]
        cmx = sx.cm[i]
        cpx = sx.cp[i]
        im = sx.im[i]
        ip = sx.ip[i]
        cprev = wp.float64(0.0)
        dprev = wp.float64(0.0)
        for j in range(nj):
            wy = sy.w[j]
            d = alpha * (wy * dgx + wx * sy.dg[j]) + beta * wx * wy
            lo = -alpha * wx * sy.cm[j]
            up = -alpha * wx * sy.cp[j]
            r = wp.float64(b[i, j]) + alpha * wy * (cmx * wp.float64(x[im, j]) + cpx * wp.float64(x[ip, j]))
            if j == 0:
                r = r - lo * wp.float64(x[i, sy.im[j]])
                lo = wp.float64(0.0)
            if j == nj - 1:
                r = r - up * wp.float64(x[i, sy.ip[j]])
                up = wp.float64(0.0)
            den = d - lo * cprev
            cnew = wp.float64(0.0)
            dnew = wp.float64(0.0)
            if den != wp.float64(0.0):
                cnew = up / den
                dnew = (r - lo * dprev) / den
            cs[i, j] = cnew
            ds[i, j] = dnew
            cprev = cnew  # carried in registers: the elimination chain does not wait on memory
            dprev = dnew
        val = dprev
        x[i, nj - 1] = x.dtype(val)
        for k in range(nj - 1):
            j = nj - 2 - k
            val = ds[i, j] - cs[i, j] * val
            x[i, j] = x.dtype(val)


from ._generic import register_float_overloads  # noqa: E402

register_float_overloads(globals())
