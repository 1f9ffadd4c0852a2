"""Fast trigonometric transforms along one axis of a 2D array, and tridiagonal solves along the other (host
side: rcfdem_warp/trig_transform.py, rcfdem_warp/fast_diagonalization.py).

A transform computes, along axis ``axis`` of a real n x m (or m x n) array,
``out_k = Re or Im of post_k * sum_l pre_l in_l exp(2 pi i k l / P)`` for k < n: the sums
``sum_l f(theta (k + a)(l + b)) in_l`` (f = cos or sin, theta = 2 pi / P) that apply the sine and cosine
eigenvectors of a uniform axis, with the phases and the normalisation in the complex factors ``pre`` and
``post``. The sum is a length-P complex FFT of the zero-padded input: ``trig_pre``, one Stockham
``fft_stage`` per radix (P's factors: 4, 2, 3, 5, 7), ``trig_post``. Complex values are vec2d and every sum
is float64 whatever the precision of the unknowns. Neighbouring threads differ in the array's last index, so
the accesses of an axis-0 transform are coalesced on a GPU.
"""

from typing import Any

import warp as wp

from ._generic import register_float_overloads
from .linalg import Stencil1D

wp.set_module_options({"enable_backward": False})


@wp.func
def _cmul(a: wp.vec2d, b: wp.vec2d):
    return wp.vec2d(a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


@wp.func
def _times_i(a: wp.vec2d):
    return wp.vec2d(-a[1], a[0])


@wp.func
def _pre(x: Any, pre: wp.array(dtype=wp.vec2d), buf: wp.array2d(dtype=wp.vec2d), axis: int, a: int, b: int):
    m = a
    if axis == 1:
        m = b
    z = wp.vec2d()
    if m < pre.shape[0]:
        z = pre[m] * wp.float64(x[a, b])
    buf[a, b] = z


@wp.kernel
def trig_pre(x: wp.array2d(dtype=Any), axis: int, pre: wp.array(dtype=wp.vec2d), buf: wp.array2d(dtype=wp.vec2d)):
    """buf = pre * x along ``axis``, zero beyond x's n entries (launched on buf's shape; P >= n): the forward
    transform's first pass, from the unknowns' precision."""
    a, b = wp.tid()
    _pre(x, pre, buf, axis, a, b)


@wp.kernel
def trig_pre64(x: wp.array2d(dtype=wp.float64), axis: int, pre: wp.array(dtype=wp.vec2d),
               buf: wp.array2d(dtype=wp.vec2d)):
    """trig_pre from float64 (the back transform's first pass). A kernel of its own: a CPU graph (Warp 1.20.1)
    replayed trig_pre's float32 overload wrong when its float64 one was launched in the same capture."""
    a, b = wp.tid()
    _pre(x, pre, buf, axis, a, b)


@wp.func
def _load(src: wp.array2d(dtype=wp.vec2d), axis: int, idx: int, o: int):
    if axis == 0:
        return src[idx, o]
    return src[o, idx]


@wp.func
def _store(dst: wp.array2d(dtype=wp.vec2d), axis: int, idx: int, o: int, v: wp.vec2d):
    if axis == 0:
        dst[idx, o] = v
    else:
        dst[o, idx] = v


@wp.kernel
def fft_stage(src: wp.array2d(dtype=wp.vec2d), dst: wp.array2d(dtype=wp.vec2d), axis: int, radix: int, ns: int,
              tw: wp.array(dtype=wp.vec2d)):
    """One Stockham stage of the length-P transform along ``axis`` (``tw[t] = exp(2 pi i t / P)``): the
    sub-transforms of length ``ns`` (the product of the earlier radices) combine ``radix`` at a time.
    Launched on (P / radix, m) for axis 0, (m, P / radix) for axis 1."""
    a, b = wp.tid()
    jj = a
    o = b
    if axis == 1:
        jj = b
        o = a
    p = tw.shape[0]
    stride = p // radix
    k = jj % ns
    step = stride // ns  # P / (ns radix): tw[r k step] = exp(2 pi i r k / (ns radix))
    base = (jj // ns) * ns * radix + k
    if radix == 4:
        v0 = _load(src, axis, jj, o)
        v1 = _cmul(_load(src, axis, jj + stride, o), tw[k * step])
        v2 = _cmul(_load(src, axis, jj + 2 * stride, o), tw[2 * k * step])
        v3 = _cmul(_load(src, axis, jj + 3 * stride, o), tw[3 * k * step])
        s02 = v0 + v2
        d02 = v0 - v2
        s13 = v1 + v3
        d13 = _times_i(v1 - v3)
        _store(dst, axis, base, o, s02 + s13)
        _store(dst, axis, base + ns, o, d02 + d13)
        _store(dst, axis, base + 2 * ns, o, s02 - s13)
        _store(dst, axis, base + 3 * ns, o, d02 - d13)
    elif radix == 2:
        v0 = _load(src, axis, jj, o)
        v1 = _cmul(_load(src, axis, jj + stride, o), tw[k * step])
        _store(dst, axis, base, o, v0 + v1)
        _store(dst, axis, base + ns, o, v0 - v1)
    else:  # 3, 5, 7: the radix-point DFT as a sum (tw[(r s mod radix) stride] = exp(2 pi i r s / radix))
        for s in range(radix):
            acc = wp.vec2d()
            for r in range(radix):
                v = _cmul(_load(src, axis, jj + r * stride, o), tw[r * k * step])
                acc = acc + _cmul(v, tw[((r * s) % radix) * stride])
            _store(dst, axis, base + s * ns, o, acc)


@wp.func
def _post(buf: wp.array2d(dtype=wp.vec2d), axis: int, post: wp.array(dtype=wp.vec2d), part: int, a: int, b: int):
    m = a
    if axis == 1:
        m = b
    return _cmul(post[m], buf[a, b])[part]


@wp.kernel
def trig_post(buf: wp.array2d(dtype=wp.vec2d), axis: int, post: wp.array(dtype=wp.vec2d), part: int,
              out: wp.array2d(dtype=Any)):
    """out = part (0: real, 1: imaginary) of post * buf along ``axis`` (launched on out's shape): the back
    transform's last pass, into the unknowns' precision."""
    a, b = wp.tid()
    out[a, b] = out.dtype(_post(buf, axis, post, part, a, b))


@wp.kernel
def trig_post64(buf: wp.array2d(dtype=wp.vec2d), axis: int, post: wp.array(dtype=wp.vec2d), part: int,
                out: wp.array2d(dtype=wp.float64)):
    """trig_post into float64 (the forward transform's last pass; a kernel of its own, as trig_pre64)."""
    a, b = wp.tid()
    out[a, b] = _post(buf, axis, post, part, a, b)


@wp.kernel
def tridiagonal_modes(
    rhs: wp.array2d(dtype=wp.float64),
    axis: int,
    st: Stencil1D,
    lam: wp.array(dtype=wp.float64),
    ab: wp.array(dtype=wp.float64),
    null_mode: int,
    cprime: wp.array2d(dtype=wp.float64),
    out: wp.array2d(dtype=wp.float64),
):
    """For each mode p of the transformed axis (a thread each), the line along ``axis``:
    ``((beta + alpha lam_p) w_j + alpha dg_j) x_j - alpha (cm_j x_{j-1} + cp_j x_{j+1}) = rhs_j`` (the
    operator in the transformed axis's eigenbasis; (alpha, beta) = ab), by the Thomas algorithm. The line of
    ``null_mode`` (an all-Neumann Poisson operator's constant mode; -1: none) is singular: its right-hand side
    is made mean-free, its last value pinned to 0 and its solution made mean-free, as CG's projections do."""
    p = wp.tid()
    n = st.w.shape[0]
    alpha = ab[0]
    shift = ab[1] + alpha * lam[p]
    null = p == null_mode
    mean = wp.float64(0.0)
    if null:
        for j in range(n):
            if axis == 0:
                mean += rhs[j, p]
            else:
                mean += rhs[p, j]
        mean = mean / wp.float64(n)
    prev_c = wp.float64(0.0)
    prev_d = wp.float64(0.0)
    last = n - 1
    if null:
        last = n - 2  # the pinned value
    for j in range(last + 1):
        r = wp.float64(0.0)
        if axis == 0:
            r = rhs[j, p] - mean
        else:
            r = rhs[p, j] - mean
        lo = -alpha * st.cm[j]
        piv = shift * st.w[j] + alpha * st.dg[j] - lo * prev_c
        prev_c = -alpha * st.cp[j] / piv
        prev_d = (r - lo * prev_d) / piv
        if axis == 0:
            cprime[j, p] = prev_c
            out[j, p] = prev_d
        else:
            cprime[p, j] = prev_c
            out[p, j] = prev_d
    x = wp.float64(0.0)  # the pinned value of the null line
    if not null:
        x = prev_d
    total = x
    for jb in range(n - 1):  # rows n-2 .. 0, from x_{n-1}
        j = n - 2 - jb
        if axis == 0:
            x = out[j, p] - cprime[j, p] * x
            out[j, p] = x
        else:
            x = out[p, j] - cprime[p, j] * x
            out[p, j] = x
        total += x
    if null:
        if axis == 0:
            out[n - 1, p] = wp.float64(0.0)
        else:
            out[p, n - 1] = wp.float64(0.0)
        shift_mean = total / wp.float64(n)
        for j in range(n):
            if axis == 0:
                out[j, p] = out[j, p] - shift_mean
            else:
                out[p, j] = out[p, j] - shift_mean


register_float_overloads(globals())
