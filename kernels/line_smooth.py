"""Zebra line Gauss-Seidel for the tensor-product operators of kernels/linalg.py (host side:
rcfdem_warp/line_multigrid.py).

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
one line (Thomas, the CPU) or one cell (PCR, GPUs); elimination coefficients go to float64 scratch.
"""

from typing import Any

import warp as wp

from .linalg import Stencil1D, block_barrier, neighbours_y


# The Thomas kernels below repeat the row coefficients of _line_row_x / _line_row_y with the line's
# constants hoisted out of the loop: calling the row functions per row made the pressure solve on
# the D/20 cylinder grid 17 % slower on the CPU (0.122 vs 0.104 s per solve), where they run.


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


# ---------------------------------------------------------------------------------------------
# Parallel cyclic reduction (Hockney 1965) of the same line systems, for the GPU: a Thomas solve is a
# chain of n dependent steps per thread (latency-bound on a GPU, with only a few hundred lines per
# sweep); PCR takes ceil(log2 n) fully parallel steps over all cells of the lines of one colour.
# Rows beyond a line's ends act as identity rows (a = c = 0, b = 1, d = 0): the elimination skips them.


@wp.func
def _line_cell(k: int, line: int, direction: int):
    """Cell (i, j) of row k of a line: direction 0 is the x-line j = line, 1 the y-line i = line."""
    i = k
    j = line
    if direction == 1:
        i = line
        j = k
    return i, j


@wp.func
def _line_row_x(x: wp.array2d(dtype=Any), b: wp.array2d(dtype=Any), sx: Stencil1D, sy: Stencil1D,
                ab: wp.array(dtype=wp.float64), i: int, j: int):
    """(lower, diagonal, upper, rhs) of row i of x-line j (neighbouring lines from x, wrap links lagged)."""
    ni = x.shape[0]
    nj = x.shape[1]
    alpha = ab[0]
    beta = ab[1]
    wy = sy.w[j]
    wx = sx.w[i]
    jm, jp = neighbours_y(sy, j, nj)
    d = alpha * (wy * sx.dg[i] + wx * sy.dg[j]) + beta * wx * wy
    lo = -alpha * wy * sx.cm[i]
    up = -alpha * wy * sx.cp[i]
    r = wp.float64(b[i, j]) + alpha * wx * (sy.cm[j] * wp.float64(x[i, jm]) + sy.cp[j] * wp.float64(x[i, jp]))
    if i == 0:
        r = r - lo * wp.float64(x[sx.im[i], j])
        lo = wp.float64(0.0)
    if i == ni - 1:
        r = r - up * wp.float64(x[sx.ip[i], j])
        up = wp.float64(0.0)
    return lo, d, up, r


@wp.func
def _line_row_y(x: wp.array2d(dtype=Any), b: wp.array2d(dtype=Any), sx: Stencil1D, sy: Stencil1D,
                ab: wp.array(dtype=wp.float64), i: int, j: int):
    """(lower, diagonal, upper, rhs) of row j of y-line i."""
    nj = x.shape[1]
    alpha = ab[0]
    beta = ab[1]
    wx = sx.w[i]
    wy = sy.w[j]
    d = alpha * (wy * sx.dg[i] + wx * sy.dg[j]) + beta * wx * wy
    lo = -alpha * wx * sy.cm[j]
    up = -alpha * wx * sy.cp[j]
    r = wp.float64(b[i, j]) + alpha * wy * (sx.cm[i] * wp.float64(x[sx.im[i], j]) + sx.cp[i] * wp.float64(x[sx.ip[i], j]))
    if j == 0:
        r = r - lo * wp.float64(x[i, sy.im[j]])
        lo = wp.float64(0.0)
    if j == nj - 1:
        r = r - up * wp.float64(x[i, sy.ip[j]])
        up = wp.float64(0.0)
    return lo, d, up, r


@wp.func
def _line_row(x: wp.array2d(dtype=Any), b: wp.array2d(dtype=Any), sx: Stencil1D, sy: Stencil1D,
              ab: wp.array(dtype=wp.float64), i: int, j: int, direction: int):
    if direction == 0:
        return _line_row_x(x, b, sx, sy, ab, i, j)
    return _line_row_y(x, b, sx, sy, ab, i, j)


@wp.kernel
def pcr_setup(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Stencil1D,
    sy: Stencil1D,
    ab: wp.array(dtype=wp.float64),
    direction: int,
    color: int,
    ca: wp.array2d(dtype=wp.float64),
    cb: wp.array2d(dtype=wp.float64),
    cc: wp.array2d(dtype=wp.float64),
    cd: wp.array2d(dtype=wp.float64),
):
    """Line systems of the lines of one colour: thread (k, t) is row k of line 2 t + color."""
    k, t = wp.tid()
    i, j = _line_cell(k, 2 * t + color, direction)
    if i < x.shape[0] and j < x.shape[1]:
        lo, d, up, r = _line_row(x, b, sx, sy, ab, i, j, direction)
        ca[i, j] = lo
        cb[i, j] = d
        cc[i, j] = up
        cd[i, j] = r


@wp.func
def _absent_neighbours():
    """a, b, c, d of two absent neighbour rows (past a line's end): b = 0 makes _reduce_row skip them."""
    z = wp.float64(0.0)
    return z, z, z, z, z, z, z, z


@wp.func
def _reduce_row(a0: wp.float64, b0: wp.float64, c0: wp.float64, d0: wp.float64,
                am: wp.float64, bm: wp.float64, cm: wp.float64, dm: wp.float64,
                ap: wp.float64, bp: wp.float64, cp: wp.float64, dp: wp.float64):
    """One PCR step of row (a0, b0, c0, d0): eliminate its couplings to the rows m (k - stride) and
    p (k + stride). A row with b = 0 is absent (past a line's end) and skipped: no division, and whole
    warps skip the work at the large strides. (Absent rows given as identity rows, b = 1, made the block
    kernel 7 % slower than an earlier inline form on an H100; skipping them leaves it 4 % slower.)"""
    na = wp.float64(0.0)
    nc = wp.float64(0.0)
    nb = b0
    nd = d0
    if bm != wp.float64(0.0):
        al = -a0 / bm
        na = al * am
        nb = nb + al * cm
        nd = nd + al * dm
    if bp != wp.float64(0.0):
        ga = -c0 / bp
        nc = ga * cp
        nb = nb + ga * ap
        nd = nd + ga * dp
    return na, nb, nc, nd


@wp.kernel
def pcr_step(
    direction: int,
    color: int,
    stride: int,
    n_i: int,
    n_j: int,
    ca: wp.array2d(dtype=wp.float64),
    cb: wp.array2d(dtype=wp.float64),
    cc: wp.array2d(dtype=wp.float64),
    cd: wp.array2d(dtype=wp.float64),
    oa: wp.array2d(dtype=wp.float64),
    ob: wp.array2d(dtype=wp.float64),
    oc: wp.array2d(dtype=wp.float64),
    od: wp.array2d(dtype=wp.float64),
):
    """One reduction step: row k eliminates its couplings to rows k - stride and k + stride."""
    k, t = wp.tid()
    i, j = _line_cell(k, 2 * t + color, direction)
    n = n_i
    if direction == 1:
        n = n_j
    if i < n_i and j < n_j:
        di = stride
        dj = 0
        if direction == 1:
            di = 0
            dj = stride
        am, bm, cm, dm, ap, bp, cp, dp = _absent_neighbours()  # rows beyond the line's ends
        if k - stride >= 0:
            am = ca[i - di, j - dj]
            bm = cb[i - di, j - dj]
            cm = cc[i - di, j - dj]
            dm = cd[i - di, j - dj]
        if k + stride < n:
            ap = ca[i + di, j + dj]
            bp = cb[i + di, j + dj]
            cp = cc[i + di, j + dj]
            dp = cd[i + di, j + dj]
        na, nb, nc, nd = _reduce_row(ca[i, j], cb[i, j], cc[i, j], cd[i, j], am, bm, cm, dm, ap, bp, cp, dp)
        oa[i, j] = na
        ob[i, j] = nb
        oc[i, j] = nc
        od[i, j] = nd


@wp.kernel
def pcr_finish(
    direction: int,
    color: int,
    cb: wp.array2d(dtype=wp.float64),
    cd: wp.array2d(dtype=wp.float64),
    x: wp.array2d(dtype=Any),
):
    k, t = wp.tid()
    i, j = _line_cell(k, 2 * t + color, direction)
    if i < x.shape[0] and j < x.shape[1]:
        bb = cb[i, j]
        if bb != wp.float64(0.0):
            x[i, j] = x.dtype(cd[i, j] / bb)


# ---------------------------------------------------------------------------------------------
# The same reduction in one launch per sweep: a thread block holds lines of one colour in shared memory
# (short lines packed several to a block, each in a segment of `segment` = 2^k >= n rows) and a thread
# per row runs all ceil(log2 n) steps, with block barriers between them, so a line sweep costs one
# launch instead of log2(n) + 2 (the GPU step is launch-bound at the grid sizes of the IBM scenes).

LINE_BLOCK = wp.constant(1024)  # rows per thread block: the longest line this kernel solves


@wp.kernel(launch_bounds=LINE_BLOCK)  # caps the registers so that a block of LINE_BLOCK threads can launch
def pcr_block_lines(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Stencil1D,
    sy: Stencil1D,
    ab: wp.array(dtype=wp.float64),
    direction: int,
    color: int,
    segment: int,
    steps: int,
    n_lines: int,
):
    """Exact solve of the lines of one colour; block `blk` holds lines blk * (LINE_BLOCK / segment) + ..."""
    blk, lane = wp.tid()
    local = lane // segment
    k = lane - local * segment
    t = blk * (LINE_BLOCK // segment) + local
    n = x.shape[0]
    if direction == 1:
        n = x.shape[1]
    i, j = _line_cell(k, 2 * t + color, direction)
    active = t < n_lines and k < n
    lo = wp.float64(0.0)
    dg = wp.float64(1.0)
    up = wp.float64(0.0)
    rhs = wp.float64(0.0)
    if active:
        lo, dg, up, rhs = _line_row(x, b, sx, sy, ab, i, j, direction)
    ta = wp.tile_zeros(shape=LINE_BLOCK, dtype=wp.float64, storage="shared")
    tb = wp.tile_zeros(shape=LINE_BLOCK, dtype=wp.float64, storage="shared")
    tc = wp.tile_zeros(shape=LINE_BLOCK, dtype=wp.float64, storage="shared")
    td = wp.tile_zeros(shape=LINE_BLOCK, dtype=wp.float64, storage="shared")
    wp.tile_scatter_masked(ta, lane, lo, True)
    wp.tile_scatter_masked(tb, lane, dg, True)
    wp.tile_scatter_masked(tc, lane, up, True)
    wp.tile_scatter_masked(td, lane, rhs, True)
    stride = int(1)
    for _s in range(steps):
        am, bm, cm, dm, ap, bp, cp, dp = _absent_neighbours()  # rows past the segment's ends
        if k - stride >= 0:  # rows of one segment only
            am = ta[lane - stride]
            bm = tb[lane - stride]
            cm = tc[lane - stride]
            dm = td[lane - stride]
        if k + stride < segment:
            ap = ta[lane + stride]
            bp = tb[lane + stride]
            cp = tc[lane + stride]
            dp = td[lane + stride]
        na, nb, nc, nd = _reduce_row(lo, dg, up, rhs, am, bm, cm, dm, ap, bp, cp, dp)
        block_barrier(ta)  # every row has read its neighbours before any is overwritten
        lo = na
        dg = nb
        up = nc
        rhs = nd
        wp.tile_scatter_masked(ta, lane, lo, True)
        wp.tile_scatter_masked(tb, lane, dg, True)
        wp.tile_scatter_masked(tc, lane, up, True)
        wp.tile_scatter_masked(td, lane, rhs, True)
        stride = stride * 2
    if active and dg != wp.float64(0.0):
        x[i, j] = x.dtype(rhs / dg)


from ._generic import register_float_overloads  # noqa: E402

register_float_overloads(globals())
