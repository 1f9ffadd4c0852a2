"""Fast trigonometric transforms along one axis of a 2D array, and tridiagonal solves along the other (host
side: rcfdem_warp/trig_transform.py, rcfdem_warp/fast_diagonalization.py).

A transform computes, along axis ``axis`` of a real n x m (or m x n) array,
``out_k = Re or Im of post_k * F(k)``, ``F(k) = sum_l pre_l in_l exp(2 pi i k l / P)`` for k < n: the sums
``sum_l f(theta (k + a)(l + b)) in_l`` (f = cos or sin, theta = 2 pi / P) that apply the sine and cosine
eigenvectors of a uniform axis, with the phases and the normalisation in the complex factors ``pre`` and
``post``. Two real lines go through one complex FFT (``Z = F_a + i F_b``): with pre_l = s_l exp(i theta alpha
(l + beta)), s real, a real line's F has the symmetry ``F(k) = exp(2 i theta alpha beta) conj(F(-k - 2 alpha
mod P))``, from which the last stage separates the two. The FFT is of the zero-padded input, length P, one
Stockham stage per radix of P (8, 4, 2, 3, 5, 7, each a butterfly): ``fft_first`` (the phases ``pre`` and the
first stage), ``fft_stage``, ``fft_last`` (the last stage, the separation and ``post``); a one-stage
transform ends with ``trig_post`` instead (the same separation as a pass of its own). Complex values are vec2d and every sum is float64 whatever the precision of the unknowns. Neighbouring
threads differ in the array's last index, so the accesses of an axis-0 transform are coalesced on a GPU.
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
def _phased(x: Any, pre: wp.array(dtype=wp.vec2d), axis: int, idx: int, o: int):
    """pre[idx] (x_{2o} + i x_{2o+1}) at entry idx of the lines 2o and 2o + 1 (zero beyond x's n entries and
    beyond its last line): two real lines make one complex one."""
    z = wp.vec2d()
    if idx < pre.shape[0]:
        xa = wp.float64(0.0)
        xb = wp.float64(0.0)
        if axis == 0:
            xa = wp.float64(x[idx, 2 * o])
            if 2 * o + 1 < x.shape[1]:
                xb = wp.float64(x[idx, 2 * o + 1])
        else:
            xa = wp.float64(x[2 * o, idx])
            if 2 * o + 1 < x.shape[0]:
                xb = wp.float64(x[2 * o + 1, idx])
        z = _cmul(pre[idx], wp.vec2d(xa, xb))
    return z


@wp.func
def _load(src: wp.array2d(dtype=Any), axis: int, idx: int, o: int):
    """Entry idx of line o along ``axis`` (the FFT's complex lines, tridiagonal_modes' real ones)."""
    if axis == 0:
        return src[idx, o]
    return src[o, idx]


@wp.func
def _store(dst: wp.array2d(dtype=Any), axis: int, idx: int, o: int, v: Any):
    if axis == 0:
        dst[idx, o] = v
    else:
        dst[o, idx] = v


@wp.func
def _dft4(v0: wp.vec2d, v1: wp.vec2d, v2: wp.vec2d, v3: wp.vec2d):
    """u_s = sum_r v_r exp(2 pi i r s / 4)."""
    s02 = v0 + v2
    d02 = v0 - v2
    s13 = v1 + v3
    d13 = _times_i(v1 - v3)
    return s02 + s13, d02 + d13, s02 - s13, d02 - d13


@wp.func
def _dft8(v0: wp.vec2d, v1: wp.vec2d, v2: wp.vec2d, v3: wp.vec2d, v4: wp.vec2d, v5: wp.vec2d, v6: wp.vec2d,
          v7: wp.vec2d):
    """u_s = sum_r v_r exp(2 pi i r s / 8): the even and odd halves' 4-point DFTs."""
    e0, e1, e2, e3 = _dft4(v0, v2, v4, v6)
    o0, o1, o2, o3 = _dft4(v1, v3, v5, v7)
    c = wp.float64(0.70710678118654752440)
    o1 = wp.vec2d(c * (o1[0] - o1[1]), c * (o1[0] + o1[1]))  # exp(i pi / 4) o1
    o2 = _times_i(o2)
    o3 = wp.vec2d(-c * (o3[0] + o3[1]), c * (o3[0] - o3[1]))  # exp(3 i pi / 4) o3
    return e0 + o0, e1 + o1, e2 + o2, e3 + o3, e0 - o0, e1 - o1, e2 - o2, e3 - o3


@wp.func
def _dft5(v0: wp.vec2d, v1: wp.vec2d, v2: wp.vec2d, v3: wp.vec2d, v4: wp.vec2d):
    """u_s = sum_r v_r exp(2 pi i r s / 5) from the pairs a_r = v_r + v_(5-r), b_r = v_r - v_(5-r):
    u_s, u_(5-s) = v0 + sum_r a_r cos(2 pi r s / 5) +- i sum_r b_r sin(2 pi r s / 5)."""
    c1 = wp.float64(0.30901699437494745)
    c2 = wp.float64(-0.8090169943749473)
    s1 = wp.float64(0.9510565162951535)
    s2 = wp.float64(0.5877852522924732)
    a1 = v1 + v4
    b1 = v1 - v4
    a2 = v2 + v3
    b2 = v2 - v3
    m1 = v0 + c1 * a1 + c2 * a2
    d1 = _times_i(s1 * b1 + s2 * b2)
    m2 = v0 + c2 * a1 + c1 * a2
    d2 = _times_i(s2 * b1 - s1 * b2)
    return v0 + a1 + a2, m1 + d1, m2 + d2, m2 - d2, m1 - d1


@wp.func
def _dft7(v0: wp.vec2d, v1: wp.vec2d, v2: wp.vec2d, v3: wp.vec2d, v4: wp.vec2d, v5: wp.vec2d, v6: wp.vec2d):
    """u_s = sum_r v_r exp(2 pi i r s / 7), as _dft5 with three pairs (cos and sin of 2 pi k / 7 for k = r s
    mod 7 folded onto k = 1, 2, 3)."""
    c1 = wp.float64(0.6234898018587336)
    c2 = wp.float64(-0.22252093395631434)
    c3 = wp.float64(-0.900968867902419)
    s1 = wp.float64(0.7818314824680298)
    s2 = wp.float64(0.9749279121818236)
    s3 = wp.float64(0.43388373911755823)
    a1 = v1 + v6
    b1 = v1 - v6
    a2 = v2 + v5
    b2 = v2 - v5
    a3 = v3 + v4
    b3 = v3 - v4
    m1 = v0 + c1 * a1 + c2 * a2 + c3 * a3
    d1 = _times_i(s1 * b1 + s2 * b2 + s3 * b3)
    m2 = v0 + c2 * a1 + c3 * a2 + c1 * a3
    d2 = _times_i(s2 * b1 - s3 * b2 - s1 * b3)
    m3 = v0 + c3 * a1 + c1 * a2 + c2 * a3
    d3 = _times_i(s3 * b1 - s1 * b2 + s2 * b3)
    return v0 + a1 + a2 + a3, m1 + d1, m2 + d2, m3 + d3, m3 - d3, m2 - d2, m1 - d1


@wp.func
def _twiddled(src: wp.array2d(dtype=wp.vec2d), axis: int, idx: int, o: int, tw: wp.array(dtype=wp.vec2d), t: int):
    return _cmul(_load(src, axis, idx, o), tw[t])


@wp.func
def _dft3(v0: wp.vec2d, v1: wp.vec2d, v2: wp.vec2d):
    """u_s = sum_r v_r w^(r s), w = exp(2 pi i / 3) = -1/2 + i sqrt(3)/2."""
    m = v0 - wp.float64(0.5) * (v1 + v2)
    d = wp.float64(0.86602540378443864676) * _times_i(v1 - v2)
    return v0 + v1 + v2, m + d, m - d


@wp.func
def _dft(radix: int, v0: wp.vec2d, v1: wp.vec2d, v2: wp.vec2d, v3: wp.vec2d, v4: wp.vec2d, v5: wp.vec2d,
         v6: wp.vec2d, v7: wp.vec2d):
    """The radix-point DFT of v0 .. v(radix - 1), padded with zeros to eight values."""
    z = wp.vec2d()
    if radix == 8:
        return _dft8(v0, v1, v2, v3, v4, v5, v6, v7)
    if radix == 4:
        u0, u1, u2, u3 = _dft4(v0, v1, v2, v3)
        return u0, u1, u2, u3, z, z, z, z
    if radix == 2:
        return v0 + v1, v0 - v1, z, z, z, z, z, z
    if radix == 3:
        u0, u1, u2 = _dft3(v0, v1, v2)
        return u0, u1, u2, z, z, z, z, z
    if radix == 5:
        u0, u1, u2, u3, u4 = _dft5(v0, v1, v2, v3, v4)
        return u0, u1, u2, u3, u4, z, z, z
    u0, u1, u2, u3, u4, u5, u6 = _dft7(v0, v1, v2, v3, v4, v5, v6)
    return u0, u1, u2, u3, u4, u5, u6, z


@wp.func
def _butterfly(src: wp.array2d(dtype=wp.vec2d), axis: int, radix: int, jj: int, o: int, stride: int,
               tw: wp.array(dtype=wp.vec2d), t: int):
    """The radix-point DFT of src[jj + r stride] tw[r t], r < radix (a stage's gather: twiddle t = k step),
    padded with zeros to eight values."""
    z = wp.vec2d()
    v1, v2, v3, v4, v5, v6, v7 = z, z, z, z, z, z, z
    v0 = _load(src, axis, jj, o)
    v1 = _twiddled(src, axis, jj + stride, o, tw, t)
    if radix > 2:
        v2 = _twiddled(src, axis, jj + 2 * stride, o, tw, 2 * t)
    if radix > 3:
        v3 = _twiddled(src, axis, jj + 3 * stride, o, tw, 3 * t)
    if radix > 4:
        v4 = _twiddled(src, axis, jj + 4 * stride, o, tw, 4 * t)
    if radix > 5:
        v5 = _twiddled(src, axis, jj + 5 * stride, o, tw, 5 * t)
        v6 = _twiddled(src, axis, jj + 6 * stride, o, tw, 6 * t)
    if radix > 7:
        v7 = _twiddled(src, axis, jj + 7 * stride, o, tw, 7 * t)
    return _dft(radix, v0, v1, v2, v3, v4, v5, v6, v7)


@wp.func
def _store_run(dst: wp.array2d(dtype=wp.vec2d), axis: int, base: int, ns: int, o: int, radix: int, u0: wp.vec2d,
               u1: wp.vec2d, u2: wp.vec2d, u3: wp.vec2d, u4: wp.vec2d, u5: wp.vec2d, u6: wp.vec2d, u7: wp.vec2d):
    """dst[base + s ns] = u_s along ``axis`` for s < radix."""
    _store(dst, axis, base, o, u0)
    _store(dst, axis, base + ns, o, u1)
    if radix > 2:
        _store(dst, axis, base + 2 * ns, o, u2)
    if radix > 3:
        _store(dst, axis, base + 3 * ns, o, u3)
    if radix > 4:
        _store(dst, axis, base + 4 * ns, o, u4)
    if radix > 5:
        _store(dst, axis, base + 5 * ns, o, u5)
        _store(dst, axis, base + 6 * ns, o, u6)
    if radix > 7:
        _store(dst, axis, base + 7 * ns, o, u7)


@wp.kernel
def fft_stage(src: wp.array2d(dtype=wp.vec2d), dst: wp.array2d(dtype=wp.vec2d), axis: int, radix: int, ns: int,
              stride: int, step: int, tw: wp.array(dtype=wp.vec2d)):
    """One Stockham stage of the length-P transform along ``axis`` (``tw[t] = exp(2 pi i t / P)``): the
    sub-transforms of length ``ns`` (the product of the earlier radices) combine ``radix`` at a time;
    ``stride = P / radix``, ``step = P / (ns radix)`` (from the host: one integer division per thread, the
    CPU's costliest operation here). Launched on (P / radix, m) for axis 0, (m, P / radix) for axis 1."""
    a, b = wp.tid()
    jj = a
    o = b
    if axis == 1:
        jj = b
        o = a
    q = jj // ns
    k = jj - q * ns  # tw[r k step] = exp(2 pi i r k / (ns radix))
    u0, u1, u2, u3, u4, u5, u6, u7 = _butterfly(src, axis, radix, jj, o, stride, tw, k * step)
    _store_run(dst, axis, q * ns * radix + k, ns, o, radix, u0, u1, u2, u3, u4, u5, u6, u7)


# The first and the last stage fused with the phases (two passes over the grid fewer). The first stage (ns = 1:
# no twiddles) reads the n real values of two lines, pre * (x_a + i x_b), and the zeros beyond them without
# loading; the last (ns = P / radix: k = jj, step 1) writes only the n outputs wanted.


@wp.func
def _first_stage(x: Any, axis: int, pre: wp.array(dtype=wp.vec2d), radix: int, stride: int,
                 dst: wp.array2d(dtype=wp.vec2d), a: int, b: int):
    jj = a
    o = b
    if axis == 1:
        jj = b
        o = a
    z = wp.vec2d()
    v2, v3, v4, v5, v6, v7 = z, z, z, z, z, z
    v0 = _phased(x, pre, axis, jj, o)
    v1 = _phased(x, pre, axis, jj + stride, o)
    if radix > 2:
        v2 = _phased(x, pre, axis, jj + 2 * stride, o)
    if radix > 3:
        v3 = _phased(x, pre, axis, jj + 3 * stride, o)
    if radix > 4:
        v4 = _phased(x, pre, axis, jj + 4 * stride, o)
    if radix > 5:
        v5 = _phased(x, pre, axis, jj + 5 * stride, o)
        v6 = _phased(x, pre, axis, jj + 6 * stride, o)
    if radix > 7:
        v7 = _phased(x, pre, axis, jj + 7 * stride, o)
    u0, u1, u2, u3, u4, u5, u6, u7 = _dft(radix, v0, v1, v2, v3, v4, v5, v6, v7)
    _store_run(dst, axis, jj * radix, 1, o, radix, u0, u1, u2, u3, u4, u5, u6, u7)


@wp.kernel
def fft_first(x: wp.array2d(dtype=Any), axis: int, pre: wp.array(dtype=wp.vec2d), radix: int, stride: int,
              dst: wp.array2d(dtype=wp.vec2d)):
    """The phases ``pre`` and the first fft_stage (any radix) in one pass, from the unknowns' precision (the
    forward transform). Launched as fft_stage."""
    a, b = wp.tid()
    _first_stage(x, axis, pre, radix, stride, dst, a, b)


@wp.kernel
def fft_first64(x: wp.array2d(dtype=wp.float64), axis: int, pre: wp.array(dtype=wp.vec2d), radix: int, stride: int,
                dst: wp.array2d(dtype=wp.vec2d)):
    """fft_first from float64 (the back transform). A kernel of its own: a CPU graph (Warp 1.20.1) replayed a
    generic kernel's float32 overload wrong when its float64 one was launched in the same capture."""
    a, b = wp.tid()
    _first_stage(x, axis, pre, radix, stride, dst, a, b)


@wp.func
def _put_pair(out: Any, axis: int, pa: wp.array(dtype=wp.vec2d), pb: wp.array(dtype=wp.vec2d), part: int, k: int,
              o: int, z: wp.vec2d, zm: wp.vec2d):
    """Entry k (< n) of the real lines 2o and 2o + 1 from Z(k) = z and Z(k') = zm of their complex line:
    post_k F_a = pa_k z + pb_k conj(zm), post_k F_b = -i (pa_k z - pb_k conj(zm)) (the module docstring)."""
    if k < pa.shape[0]:
        p = _cmul(pa[k], z)
        q = _cmul(pb[k], wp.vec2d(zm[0], -zm[1]))
        fa = p + q
        d = p - q
        fb = wp.vec2d(d[1], -d[0])
        if axis == 0:
            out[k, 2 * o] = out.dtype(fa[part])
            if 2 * o + 1 < out.shape[1]:
                out[k, 2 * o + 1] = out.dtype(fb[part])
        else:
            out[2 * o, k] = out.dtype(fa[part])
            if 2 * o + 1 < out.shape[0]:
                out[2 * o + 1, k] = out.dtype(fb[part])


@wp.func
def _pick(s: int, u0: wp.vec2d, u1: wp.vec2d, u2: wp.vec2d, u3: wp.vec2d, u4: wp.vec2d, u5: wp.vec2d, u6: wp.vec2d,
          u7: wp.vec2d):
    if s < 4:
        if s == 0:
            return u0
        if s == 1:
            return u1
        if s == 2:
            return u2
        return u3
    if s == 4:
        return u4
    if s == 5:
        return u5
    if s == 6:
        return u6
    return u7


@wp.func
def _last_stage(src: wp.array2d(dtype=wp.vec2d), axis: int, radix: int, ns: int, two_alpha: int,
                tw: wp.array(dtype=wp.vec2d), pa: wp.array(dtype=wp.vec2d), pb: wp.array(dtype=wp.vec2d), part: int,
                out: Any, a: int, b: int):
    jj = a
    o = b
    if axis == 1:
        jj = b
        o = a
    # The mirrors k' = -k - 2 alpha (mod P) of this thread's outputs k = jj + s ns are the outputs of the
    # thread jp = -jj - 2 alpha (mod ns), at s' = -c - s (mod radix) with -jj - 2 alpha = jp - c ns: the
    # thread of the pair with the smaller index computes both butterflies and writes both sets of outputs
    jp = (ns - (jj + two_alpha) % ns) % ns
    if jp >= jj:
        c = (jp + jj + two_alpha) // ns
        u0, u1, u2, u3, u4, u5, u6, u7 = _butterfly(src, axis, radix, jj, o, ns, tw, jj)
        v0, v1, v2, v3, v4, v5, v6, v7 = u0, u1, u2, u3, u4, u5, u6, u7
        if jp != jj:
            v0, v1, v2, v3, v4, v5, v6, v7 = _butterfly(src, axis, radix, jp, o, ns, tw, jp)
        for s in range(radix):
            sp = (radix - (c + s) % radix) % radix
            _put_pair(out, axis, pa, pb, part, jj + s * ns, o, _pick(s, u0, u1, u2, u3, u4, u5, u6, u7),
                      _pick(sp, v0, v1, v2, v3, v4, v5, v6, v7))
            if jp != jj:
                _put_pair(out, axis, pa, pb, part, jp + s * ns, o, _pick(s, v0, v1, v2, v3, v4, v5, v6, v7),
                          _pick(sp, u0, u1, u2, u3, u4, u5, u6, u7))


@wp.kernel
def fft_last(src: wp.array2d(dtype=wp.vec2d), axis: int, radix: int, ns: int, two_alpha: int,
             tw: wp.array(dtype=wp.vec2d), pa: wp.array(dtype=wp.vec2d), pb: wp.array(dtype=wp.vec2d), part: int,
             out: wp.array2d(dtype=Any)):
    """The last fft_stage (any radix; ns = P / radix) and trig_post in one pass, into the unknowns'
    precision (the back transform). Launched as fft_stage; two_alpha = 2 alpha of the mirror."""
    a, b = wp.tid()
    _last_stage(src, axis, radix, ns, two_alpha, tw, pa, pb, part, out, a, b)


@wp.kernel
def fft_last64(src: wp.array2d(dtype=wp.vec2d), axis: int, radix: int, ns: int, two_alpha: int,
               tw: wp.array(dtype=wp.vec2d), pa: wp.array(dtype=wp.vec2d), pb: wp.array(dtype=wp.vec2d), part: int,
               out: wp.array2d(dtype=wp.float64)):
    """fft_last into float64 (the forward transform; a kernel of its own, as fft_first64)."""
    a, b = wp.tid()
    _last_stage(src, axis, radix, ns, two_alpha, tw, pa, pb, part, out, a, b)


@wp.func
def _post(buf: wp.array2d(dtype=wp.vec2d), axis: int, mirror: wp.array(dtype=wp.int32), pa: wp.array(dtype=wp.vec2d),
          pb: wp.array(dtype=wp.vec2d), part: int, out: Any, a: int, b: int):
    k = a
    o = b
    if axis == 1:
        k = b
        o = a
    _put_pair(out, axis, pa, pb, part, k, o, _load(buf, axis, k, o), _load(buf, axis, mirror[k], o))


@wp.kernel
def trig_post(buf: wp.array2d(dtype=wp.vec2d), axis: int, mirror: wp.array(dtype=wp.int32),
              pa: wp.array(dtype=wp.vec2d), pb: wp.array(dtype=wp.vec2d), part: int, out: wp.array2d(dtype=Any)):
    """The two real lines of each complex one, part (0: real, 1: imaginary) of post * F along ``axis``
    (launched on (n, m2) for axis 0, (m2, n) for axis 1; m2 the complex lines): the back transform's last
    pass, into the unknowns' precision."""
    a, b = wp.tid()
    _post(buf, axis, mirror, pa, pb, part, out, a, b)


@wp.kernel
def trig_post64(buf: wp.array2d(dtype=wp.vec2d), axis: int, mirror: wp.array(dtype=wp.int32),
                pa: wp.array(dtype=wp.vec2d), pb: wp.array(dtype=wp.vec2d), part: int,
                out: wp.array2d(dtype=wp.float64)):
    """trig_post into float64 (the forward transform's last pass; a kernel of its own, as fft_first64)."""
    a, b = wp.tid()
    _post(buf, axis, mirror, pa, pb, part, out, a, b)


LINE_ROWS = wp.constant(8)
"""Rows of a mode's line that tridiagonal_modes loads at once, a block ahead of the rows the recurrence works
on: on CUDA only ~n threads run, too few to hide the memory's latency, and the recurrence alone waited for it
at every row."""
rows_vec = wp.types.vector(length=LINE_ROWS, dtype=wp.float64)


@wp.func
def _line_rows(a: wp.array2d(dtype=wp.float64), axis: int, j0: int, step: int, end: int, p: int):
    """Entries j0, j0 + step, ... (LINE_ROWS of them) of line p, 0 where the row is not before ``end`` (step 1)
    or not above ``end`` (step -1)."""
    v = rows_vec()
    for i in range(LINE_ROWS):
        j = j0 + step * i
        if (step > 0 and j < end) or (step < 0 and j > end):
            v[i] = _load(a, axis, j, p)
    return v


@wp.func
def _stencil_rows(c: wp.array(dtype=wp.float64), j0: int, end: int):
    v = rows_vec()
    for i in range(LINE_ROWS):
        if j0 + i < end:
            v[i] = c[j0 + i]
    return v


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
    operator in the transformed axis's eigenbasis; (alpha, beta) = ab), by the Thomas algorithm, LINE_ROWS
    rows loaded at a time, a block ahead. The line of ``null_mode`` (an all-Neumann Poisson operator's constant mode; -1:
    none) is singular: its right-hand side is made mean-free, its last value pinned to 0 and its solution made
    mean-free, as CG's projections do. ``out`` may be ``rhs`` (each block of rows is read before it is
    written)."""
    p = wp.tid()
    n = st.w.shape[0]
    alpha = ab[0]
    shift = ab[1] + alpha * lam[p]
    null = p == null_mode
    mean = wp.float64(0.0)
    if null:
        for j0 in range(0, n, LINE_ROWS):
            r = _line_rows(rhs, axis, j0, 1, n, p)
            for i in range(LINE_ROWS):
                if j0 + i < n:
                    mean += r[i]
        mean = mean / wp.float64(n)
    prev_c = wp.float64(0.0)
    prev_d = wp.float64(0.0)
    rows = n
    if null:
        rows = n - 1  # the last value is pinned
    r_next = _line_rows(rhs, axis, 0, 1, rows, p)
    for j0 in range(0, rows, LINE_ROWS):
        r = r_next
        r_next = _line_rows(rhs, axis, j0 + LINE_ROWS, 1, rows, p)  # in flight while this block's rows run
        cm = _stencil_rows(st.cm, j0, rows)
        w = _stencil_rows(st.w, j0, rows)
        dg = _stencil_rows(st.dg, j0, rows)
        cp = _stencil_rows(st.cp, j0, rows)
        for i in range(LINE_ROWS):
            j = j0 + i
            if j < rows:
                lo = -alpha * cm[i]
                piv = shift * w[i] + alpha * dg[i] - lo * prev_c
                prev_c = -alpha * cp[i] / piv
                prev_d = ((r[i] - mean) - lo * prev_d) / piv
                _store(cprime, axis, j, p, prev_c)
                _store(out, axis, j, p, prev_d)
    x = wp.float64(0.0)  # the pinned value of the null line
    if not null:
        x = prev_d
    total = x
    d_next = _line_rows(out, axis, n - 2, -1, -1, p)
    c_next = _line_rows(cprime, axis, n - 2, -1, -1, p)
    for jb in range(0, n - 1, LINE_ROWS):  # rows n-2 .. 0, from x_{n-1}
        j0 = n - 2 - jb
        d = d_next
        c = c_next
        d_next = _line_rows(out, axis, j0 - LINE_ROWS, -1, -1, p)  # rows not written yet
        c_next = _line_rows(cprime, axis, j0 - LINE_ROWS, -1, -1, p)
        for i in range(LINE_ROWS):
            j = j0 - i
            if j >= 0:
                x = d[i] - c[i] * x
                _store(out, axis, j, p, x)
                total += x
    if null:
        _store(out, axis, n - 1, p, wp.float64(0.0))
        x_mean = total / wp.float64(n)
        for j0 in range(0, n, LINE_ROWS):
            v = _line_rows(out, axis, j0, 1, n, p)
            for i in range(LINE_ROWS):
                if j0 + i < n:
                    _store(out, axis, j0 + i, p, v[i] - x_mean)


register_float_overloads(globals())
