"""The exact solve of a tensor-product operator by fast diagonalization (host side:
rcfdem_warp/fast_diagonalization.py).

The operator ``beta Wx (x) Wy + alpha (Ax (x) Wy + Wx (x) Ay)`` is diagonal in the basis of the 1D
generalized eigenvectors (``Ax s = lambda Wx s``, ``S^T Wx S = I``), so for the unknowns as an
nx x ny array ``B``:  ``X = Sx [ (Sx^T B Sy) / (beta + alpha (lx_p + ly_q)) ] Sy^T``. Four dense products,
each one kernel with four rows of its result per thread (``*4``; or a thread per entry, for comparison);
the sums run in float64 whatever the precision of the unknowns. Neighbouring threads differ in the last
index: each loop reads an entry that the warp shares and a row whose entries neighbouring threads read side
by side (hence Sy in the forward product and Sy^T in the back one).
"""

from typing import Any

import warp as wp

from ._generic import register_float_overloads

wp.set_module_options({"enable_backward": False})


@wp.kernel
def forward_x(b: wp.array2d(dtype=Any), sxt: wp.array2d(dtype=wp.float64), t: wp.array2d(dtype=wp.float64)):
    """t = Sx^T b."""
    p, j = wp.tid()
    s = wp.float64(0.0)
    for i in range(b.shape[0]):
        s += sxt[p, i] * wp.float64(b[i, j])
    t[p, j] = s


@wp.func
def _scaled(s: wp.float64, p: int, q: int, lam_x: wp.array(dtype=wp.float64), lam_y: wp.array(dtype=wp.float64),
            ab: wp.array(dtype=wp.float64), null_p: int, null_q: int):
    """Mode (p, q) of the forward transform divided by its eigenvalue; 0 for the null mode."""
    if p == null_p and q == null_q:
        return wp.float64(0.0)
    return s / (ab[1] + ab[0] * (lam_x[p] + lam_y[q]))


@wp.kernel
def forward_y_scale(
    t: wp.array2d(dtype=wp.float64),
    sy: wp.array2d(dtype=wp.float64),
    lam_x: wp.array(dtype=wp.float64),
    lam_y: wp.array(dtype=wp.float64),
    ab: wp.array(dtype=wp.float64),
    null_p: int,
    null_q: int,
    c: wp.array2d(dtype=wp.float64),
):
    """c = (t Sy) / (beta + alpha (lam_x[p] + lam_y[q])) with (alpha, beta) = ab (a device array, as the
    operator's: a Helmholtz operator whose coefficients follow dt keeps its captured graph); the null mode
    (null_p, null_q) of an all-Neumann Poisson operator gets 0 (null_p = -1: none)."""
    p, q = wp.tid()
    s = wp.float64(0.0)
    for j in range(t.shape[1]):
        s += t[p, j] * sy[j, q]
    c[p, q] = _scaled(s, p, q, lam_x, lam_y, ab, null_p, null_q)


@wp.kernel
def back_x(c: wp.array2d(dtype=wp.float64), sx: wp.array2d(dtype=wp.float64), t: wp.array2d(dtype=wp.float64)):
    """t = Sx c."""
    i, q = wp.tid()
    s = wp.float64(0.0)
    for p in range(c.shape[0]):
        s += sx[i, p] * c[p, q]
    t[i, q] = s


@wp.kernel
def back_y(t: wp.array2d(dtype=wp.float64), syt: wp.array2d(dtype=wp.float64), x: wp.array2d(dtype=Any)):
    """x = t Sy^T."""
    i, j = wp.tid()
    s = wp.float64(0.0)
    for q in range(t.shape[1]):
        s += t[i, q] * syt[q, j]
    x[i, j] = x.dtype(s)


# The same products with four rows of the result per thread: the entry that neighbouring threads read side
# by side is loaded once for the four (a quarter of the traffic from L2 on a GPU), the four shared entries
# come from the rows that the warp shares. The last block of rows repeats the last row (computed, not stored).


@wp.func
def _rows4(left: Any, right: Any, a0: int, k: int):
    m = left.shape[0] - 1
    a1 = wp.min(a0 + 1, m)
    a2 = wp.min(a0 + 2, m)
    a3 = wp.min(a0 + 3, m)
    s = wp.vec4d()
    for l in range(right.shape[0]):
        r = wp.float64(right[l, k])
        s = s + wp.vec4d(wp.float64(left[a0, l]) * r, wp.float64(left[a1, l]) * r, wp.float64(left[a2, l]) * r,
                         wp.float64(left[a3, l]) * r)
    return s


@wp.func
def _store4(out: wp.array2d(dtype=Any), a0: int, k: int, s: wp.vec4d):
    for r in range(4):
        if a0 + r < out.shape[0]:
            out[a0 + r, k] = out.dtype(s[r])


@wp.kernel
def forward_x4(b: wp.array2d(dtype=Any), sxt: wp.array2d(dtype=wp.float64), t: wp.array2d(dtype=wp.float64)):
    """forward_x, four rows p per thread."""
    pb, j = wp.tid()
    _store4(t, 4 * pb, j, _rows4(sxt, b, 4 * pb, j))


@wp.kernel
def forward_y_scale4(
    t: wp.array2d(dtype=wp.float64),
    sy: wp.array2d(dtype=wp.float64),
    lam_x: wp.array(dtype=wp.float64),
    lam_y: wp.array(dtype=wp.float64),
    ab: wp.array(dtype=wp.float64),
    null_p: int,
    null_q: int,
    c: wp.array2d(dtype=wp.float64),
):
    """forward_y_scale, four rows p per thread."""
    pb, q = wp.tid()
    p0 = 4 * pb
    s = _rows4(t, sy, p0, q)
    for r in range(4):
        p = p0 + r
        if p < c.shape[0]:
            c[p, q] = _scaled(s[r], p, q, lam_x, lam_y, ab, null_p, null_q)


@wp.kernel
def back_x4(c: wp.array2d(dtype=wp.float64), sx: wp.array2d(dtype=wp.float64), t: wp.array2d(dtype=wp.float64)):
    """back_x, four rows i per thread."""
    ib, q = wp.tid()
    _store4(t, 4 * ib, q, _rows4(sx, c, 4 * ib, q))


@wp.kernel
def back_y4(t: wp.array2d(dtype=wp.float64), syt: wp.array2d(dtype=wp.float64), x: wp.array2d(dtype=Any)):
    """back_y, four rows i per thread."""
    ib, j = wp.tid()
    _store4(x, 4 * ib, j, _rows4(t, syt, 4 * ib, j))


@wp.func
def _block44(left: Any, right: Any, a0: int, k0: int):
    """(left right)[a0 + r, k0 + c] for r, c < 4 (indices clamped to the last row and column): eight loads
    per sixteen multiply-adds where _rows4 makes five per four."""
    m = left.shape[0] - 1
    n = right.shape[1] - 1
    a1 = wp.min(a0 + 1, m)
    a2 = wp.min(a0 + 2, m)
    a3 = wp.min(a0 + 3, m)
    k1 = wp.min(k0 + 1, n)
    k2 = wp.min(k0 + 2, n)
    k3 = wp.min(k0 + 3, n)
    s = wp.mat44d()
    for l in range(right.shape[0]):
        lv = wp.vec4d(wp.float64(left[a0, l]), wp.float64(left[a1, l]), wp.float64(left[a2, l]), wp.float64(left[a3, l]))
        rv = wp.vec4d(wp.float64(right[l, k0]), wp.float64(right[l, k1]), wp.float64(right[l, k2]),
                      wp.float64(right[l, k3]))
        s = s + wp.outer(lv, rv)
    return s


@wp.func
def _store44(out: wp.array2d(dtype=Any), a0: int, k0: int, s: wp.mat44d):
    for r in range(4):
        for c in range(4):
            if a0 + r < out.shape[0] and k0 + c < out.shape[1]:
                out[a0 + r, k0 + c] = out.dtype(s[r, c])


@wp.kernel
def forward_y44(b: wp.array2d(dtype=Any), sy: wp.array2d(dtype=wp.float64), t: wp.array2d(dtype=wp.float64)):
    """t = b Sy in blocks of four rows by four columns per thread: the dense transform of y alone (the dense
    basis with tridiagonal lines along x, rcfdem_warp/fast_diagonalization.py)."""
    ib, qb = wp.tid()
    _store44(t, 4 * ib, 4 * qb, _block44(b, sy, 4 * ib, 4 * qb))


@wp.kernel
def back_y44(t: wp.array2d(dtype=wp.float64), syt: wp.array2d(dtype=wp.float64), x: wp.array2d(dtype=Any)):
    """x = t Sy^T (back_y) in blocks of four rows by four columns per thread: the lines form's back transform."""
    ib, jb = wp.tid()
    _store44(x, 4 * ib, 4 * jb, _block44(t, syt, 4 * ib, 4 * jb))


register_float_overloads(globals())
