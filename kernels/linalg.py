"""Kernels of the linear solvers: tensor-product 5-point operators, CG vector updates, reductions,
red-black Gauss-Seidel, multigrid transfers.

All operators act on *compact* 2D arrays of unknowns (no ghost layers). An operator is described
per axis by a stencil struct (see ``rcfdem_warp/stencil.py``) and applied as::

    y = ab[1] * wx[i] wy[j] x  +  ab[0] * ( wy[j] (dgx[i] x - cmx[i] x[imx[i]] - cpx[i] x[ipx[i]])
                                         + wx[i] (dgy[j] x - cmy[j] x[imy[j]] - cpy[j] x[ipy[j]]) )

which is the volume-weighted (hence symmetric) form of ``beta x - alpha Laplacian(x)``, evaluated in
the difference form ``cm (x - x[im]) + cp (x - x[ip]) + ex x`` with ``ex = dg - cm - cp`` (row_apply). The
coefficients ``ab = [alpha, beta]`` live in a device array so that a captured graph stays valid when
they change with the time step. Boundary
conditions are folded into ``dg``/``cm``/``cp`` and periodicity into the neighbour indices, so the
kernels have no branches on boundary kinds.

Precision: the operator kernels compute in the precision of the unknowns (the stencil struct comes
in both, :class:`Stencil1D` and :class:`Stencil1D32`), and every reduction accumulates in float64.
Measured on an H200 (bench_cg_kernels.py, docs/benchmarks.md): float64 arithmetic on float32 data
made the stencil kernels compute-bound (float64 conversions and coefficient loads), at a third of the
bandwidth of a copy.

Launch layout ("rows"): a 1D launch of ``ni * nb`` threads; thread ``tid`` handles row
``i = tid // nb`` and the columns ``tid % nb + k nb`` (see row_range). On the CPU ``nb = 1`` (one
thread per row: Warp's CPU backend pays several ns per thread); on CUDA each thread takes a few
columns (rcfdem_warp/launch.py). The hot kernels take two columns per loop step and issue both
columns' loads before any store: the compiler cannot move a step's loads above the previous step's
stores (the arrays might alias), so a one-column loop keeps only one column's loads in flight.
Reductions combine per block with tiles, then one atomic add per block.
"""

from typing import Any

import warp as wp

# forward-only kernels: half the compile time. CUDA: at most 64 registers per thread, measured on an H100
# (bench_fluid --max-registers, docs/benchmarks.md): 4 % faster steps at 2048² and 4096² than no cap;
# 48, 40 and 32 spill and are slower.
wp.set_module_options({"enable_backward": False, "cuda_max_registers": 64})


@wp.struct
class Stencil1D:
    w: wp.array(dtype=wp.float64)  # extent of the control volume along this axis
    cm: wp.array(dtype=wp.float64)  # coefficient towards the lower neighbour (0 if not an unknown)
    cp: wp.array(dtype=wp.float64)  # coefficient towards the upper neighbour
    dg: wp.array(dtype=wp.float64)  # diagonal contribution (includes Dirichlet boundary terms)
    ex: wp.array(dtype=wp.float64)  # dg - cm - cp: the boundary terms alone (0 inside and at Neumann ends)
    im: wp.array(dtype=wp.int32)  # index of the lower neighbour (wrapped when periodic)
    ip: wp.array(dtype=wp.int32)  # index of the upper neighbour


@wp.struct
class Stencil1D32:
    """Stencil1D for float32 unknowns (the same coefficients, rounded)."""

    w: wp.array(dtype=wp.float32)
    cm: wp.array(dtype=wp.float32)
    cp: wp.array(dtype=wp.float32)
    dg: wp.array(dtype=wp.float32)
    ex: wp.array(dtype=wp.float32)
    im: wp.array(dtype=wp.int32)
    ip: wp.array(dtype=wp.int32)


STENCIL_TYPES = {wp.float32: Stencil1D32, wp.float64: Stencil1D}


@wp.func
def block_barrier(t: Any):
    """A barrier across the thread block: a masked scatter into the shared tile ``t`` that writes nothing;
    on CUDA a __syncthreads, which also orders the block's global memory accesses."""
    wp.tile_scatter_masked(t, 0, wp.float64(0.0), False)


@wp.func
def row_range(tid: int, nb: int, nj: int):
    """Row i of thread tid and its columns range(j0, nj, step): the nb threads of a row interleave (thread
    jb takes columns jb, jb + nb, ...), so that neighbouring threads read neighbouring addresses however
    many columns each takes (the launcher sets nb = ceil(nj / columns per thread)). CPU: nb = 1."""
    i = tid // nb
    return i, tid - i * nb, nj, nb


@wp.func
def partner_column(j: int, js: int, nj: int):
    """The second column of a two-column loop step, and 1 if it exists (else j again, so that its loads
    stay in bounds; its stores are skipped)."""
    jb = j + js
    if jb < nj:
        return jb, 1
    return j, 0


@wp.func
def neighbours_y(sy: Any, j: int, nj: int):
    # direct j -/+ 1 inside the row (no indirect load), the stencil's wrap/clamp at the ends
    jm = j - 1
    jp = j + 1
    if j == 0:
        jm = sy.im[j]
    if j == nj - 1:
        jp = sy.ip[j]
    return jm, jp


@wp.func
def row_constants(sx: Any, ab: wp.array(dtype=wp.float64), i: int):
    """The row-i constants of the operator in the stencil's precision, loaded once per row (see row_apply)."""
    alpha = sx.w.dtype(ab[0])
    return (alpha, sx.w.dtype(ab[1]) * sx.w[i], alpha * sx.w[i], sx.dg[i], sx.ex[i], sx.cm[i], sx.cp[i], sx.im[i],
            sx.ip[i])


@wp.func
def operator_value(xc: Any, xm: Any, xp: Any, xjm: Any, xjp: Any, wyj: Any, cmy: Any, cpy: Any, exy: Any,
                   alpha: Any, bw: Any, aw: Any, exx: Any, cmx: Any, cpx: Any):
    """(A x) at a cell from its value, its four neighbours' (x: m/p, y: jm/jp) and the coefficients
    (row_apply's difference form)."""
    lap_x = cmx * (xc - xm) + cpx * (xc - xp) + exx * xc
    lap_y = cmy * (xc - xjm) + cpy * (xc - xjp) + exy * xc
    return bw * wyj * xc + alpha * wyj * lap_x + aw * lap_y


@wp.func
def row_apply(x: wp.array2d(dtype=Any), sy: Any, alpha: Any, bw: Any, aw: Any, exx: Any, cmx: Any, cpx: Any,
              im: int, ip: int, i: int, j: int):
    """(A x)[i, j] with the row's constants hoisted (the compiler cannot hoist them itself: the output
    array might alias the stencil arrays). bw = beta wx[i], aw = alpha wx[i].

    Difference form, cm (x - x_m) + cp (x - x_p) + ex x: in float32 arithmetic the operator still
    annihilates constants exactly where ex = 0, which the all-Neumann pressure solve needs (the
    form dg x - cm x_m - cp x_p leaves rounding noise proportional to the constant, and the
    multigrid-preconditioned CG stalled at 128² and up)."""
    jm, jp = neighbours_y(sy, j, x.shape[1])
    return operator_value(x[i, j], x[im, j], x[ip, j], x[i, jm], x[i, jp], sy.w[j], sy.cm[j], sy.cp[j], sy.ex[j],
                          alpha, bw, aw, exx, cmx, cpx)


@wp.func
def row_diag(sy: Any, alpha: Any, bw: Any, aw: Any, dgx: Any, j: int):
    return bw * sy.w[j] + alpha * sy.w[j] * dgx + aw * sy.dg[j]


@wp.func
def jacobi_z(sy: Any, alpha: Any, bw: Any, aw: Any, dgx: Any, j: int, r: Any):
    """r / diag(A) at column j (0 where the diagonal vanishes: no unknown)."""
    d = row_diag(sy, alpha, bw, aw, dgx, j)
    z = type(d)(0.0)
    if d > type(d)(0.0):
        z = r / d
    return z


@wp.func
def apply_rows(
    x: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    y: wp.array2d(dtype=Any),
    tid: int,
):
    """apply_operator's work of thread tid (the row layout); returns its share of x . y."""
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    s = wp.float64(0.0)
    if i < x.shape[0]:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        for j in range(j0, j1, 2 * js):
            jb, has_b = partner_column(j, js, j1)
            va = row_apply(x, sy, alpha, bw, aw, exx, cmx, cpx, im, ip, i, j)
            vb = row_apply(x, sy, alpha, bw, aw, exx, cmx, cpx, im, ip, i, jb)
            xa = x[i, j]
            xb = x[i, jb]
            y[i, j] = va
            s += wp.float64(va * xa)
            if has_b != 0:
                y[i, jb] = vb
                s += wp.float64(vb * xb)
    return s


@wp.kernel
def apply_operator(
    x: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    y: wp.array2d(dtype=Any),
    acc: wp.array(dtype=wp.float64),
    slot: int,
):
    """y = A x, and acc[slot] += x . y (the p.Ap of CG)."""
    s = apply_rows(x, sx, sy, ab, nb, y, wp.tid())
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.kernel
def apply_operator_pair(
    x0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    nb0: int,
    y0: wp.array2d(dtype=Any),
    x1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    nb1: int,
    y1: wp.array2d(dtype=Any),
    n0: int,
    acc: wp.array(dtype=wp.float64),
    slot: int,
):
    """apply_operator on two systems sharing one inner product (the u and v blocks of the momentum solve)
    in one launch: threads [0, n0) take block 0, the others block 1 (Launcher.pair)."""
    tid = wp.tid()
    s = wp.float64(0.0)
    if tid < n0:
        s = apply_rows(x0, sx0, sy0, ab0, nb0, y0, tid)
    else:
        s = apply_rows(x1, sx1, sy1, ab1, nb1, y1, tid - n0)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.func
def residual_rows(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    r: wp.array2d(dtype=Any),
    tid: int,
):
    """residual's work of thread tid; returns its share of r . r."""
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    s = wp.float64(0.0)
    if i < x.shape[0]:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        for j in range(j0, j1, 2 * js):
            jb, has_b = partner_column(j, js, j1)
            va = b[i, j] - row_apply(x, sy, alpha, bw, aw, exx, cmx, cpx, im, ip, i, j)
            vb = b[i, jb] - row_apply(x, sy, alpha, bw, aw, exx, cmx, cpx, im, ip, i, jb)
            r[i, j] = va
            s += wp.float64(va * va)
            if has_b != 0:
                r[i, jb] = vb
                s += wp.float64(vb * vb)
    return s


@wp.kernel
def residual(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    r: wp.array2d(dtype=Any),
    acc: wp.array(dtype=wp.float64),
    slot: int,
    reduce: int,
):
    """r = b - A x, and acc[slot] += r . r when ``reduce`` is non-zero."""
    s = residual_rows(x, b, sx, sy, ab, nb, r, wp.tid())
    if reduce != 0:
        wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.kernel
def initial_residual(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    r: wp.array2d(dtype=Any),
    acc: wp.array(dtype=wp.float64),
):
    """A solve's start: r = b - A x, acc[RR] += r . r and acc[BB] += b . b (residual and dot in one pass)."""
    tid = wp.tid()
    srr = residual_rows(x, b, sx, sy, ab, nb, r, tid)
    sbb = dot_rows(b, b, nb, tid)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srr)), offset=2)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(sbb)), offset=3)


@wp.kernel
def initial_residual_pair(
    x0: wp.array2d(dtype=Any),
    b0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    nb0: int,
    r0: wp.array2d(dtype=Any),
    x1: wp.array2d(dtype=Any),
    b1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    nb1: int,
    r1: wp.array2d(dtype=Any),
    n0: int,
    acc: wp.array(dtype=wp.float64),
):
    """initial_residual of two blocks in one launch (see apply_operator_pair)."""
    tid = wp.tid()
    srr = wp.float64(0.0)
    sbb = wp.float64(0.0)
    if tid < n0:
        srr = residual_rows(x0, b0, sx0, sy0, ab0, nb0, r0, tid)
        sbb = dot_rows(b0, b0, nb0, tid)
    else:
        srr = residual_rows(x1, b1, sx1, sy1, ab1, nb1, r1, tid - n0)
        sbb = dot_rows(b1, b1, nb1, tid - n0)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srr)), offset=2)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(sbb)), offset=3)


@wp.kernel
def jacobi_sweep(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    weight: wp.float64,
    nb: int,
    x_out: wp.array2d(dtype=Any),
    acc: wp.array(dtype=wp.float64),
    reduce: int,
):
    """x_out = x + weight (b - A x) / diag(A); acc[RR] += |b - A x|^2 when ``reduce`` is non-zero."""
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    s = wp.float64(0.0)
    if i < x.shape[0]:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        w = x.dtype(weight)
        for j in range(j0, j1, js):
            res = b[i, j] - row_apply(x, sy, alpha, bw, aw, exx, cmx, cpx, im, ip, i, j)
            x_out[i, j] = x[i, j] + w * jacobi_z(sy, alpha, bw, aw, dgx, j, res)
            s += wp.float64(res * res)
    if reduce != 0:
        wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=2)


@wp.func
def dot_rows(a: wp.array2d(dtype=Any), b: wp.array2d(dtype=Any), nb: int, tid: int):
    i, j0, j1, js = row_range(tid, nb, a.shape[1])
    s = wp.float64(0.0)
    if i < a.shape[0]:
        for j in range(j0, j1, js):
            s += wp.float64(a[i, j]) * wp.float64(b[i, j])
    return s


@wp.kernel
def dot(a: wp.array2d(dtype=Any), b: wp.array2d(dtype=Any), nb: int, acc: wp.array(dtype=wp.float64), slot: int):
    s = dot_rows(a, b, nb, wp.tid())
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.func
def add_dot_and_sums(acc: wp.array(dtype=wp.float64), s: wp.float64, sz: wp.float64, sr: wp.float64, sums: int):
    """The block sums of a thread's shares into acc[4] (r . z) and, when ``sums`` is non-zero, acc[10]
    (sum z) and acc[11] (sum r): one atomic add per block and slot."""
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=4)
    if sums != 0:
        wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(sz)), offset=10)
        wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(sr)), offset=11)


@wp.kernel
def dot_and_sums(r: wp.array2d(dtype=Any), z: wp.array2d(dtype=Any), nb: int, acc: wp.array(dtype=wp.float64)):
    """acc[4] += r.z, acc[10] += sum z, acc[11] += sum r: what ``cg_direction_mean_free`` needs to use
    z minus its mean without another pass."""
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, r.shape[1])
    s = wp.float64(0.0)
    sz = wp.float64(0.0)
    sr = wp.float64(0.0)
    if i < r.shape[0]:
        for j in range(j0, j1, js):
            rv = wp.float64(r[i, j])
            zv = wp.float64(z[i, j])
            s += rv * zv
            sz += zv
            sr += rv
    add_dot_and_sums(acc, s, sz, sr, 1)


@wp.func
def total_rows(a: wp.array2d(dtype=Any), nb: int, tid: int):
    """total's work of thread tid: its share of sum a."""
    i, j0, j1, js = row_range(tid, nb, a.shape[1])
    s = wp.float64(0.0)
    if i < a.shape[0]:
        for j in range(j0, j1, js):
            s += wp.float64(a[i, j])
    return s


@wp.kernel
def total(a: wp.array2d(dtype=Any), nb: int, acc: wp.array(dtype=wp.float64), slot: int):
    s = total_rows(a, nb, wp.tid())
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.func
def subtract_mean_rows(a: wp.array2d(dtype=Any), acc: wp.array(dtype=wp.float64), slot: int, count: wp.float64,
                       nb: int, tid: int):
    """subtract_mean's work of thread tid."""
    i, j0, j1, js = row_range(tid, nb, a.shape[1])
    if i < a.shape[0]:
        m = a.dtype(acc[slot] / count)
        for j in range(j0, j1, js):
            a[i, j] = a[i, j] - m


@wp.kernel
def subtract_mean(a: wp.array2d(dtype=Any), acc: wp.array(dtype=wp.float64), slot: int, count: wp.float64, nb: int):
    """a -= acc[slot] / count (removes the constant null-space component)."""
    subtract_mean_rows(a, acc, slot, count, nb, wp.tid())


@wp.func
def step_length(acc: wp.array(dtype=wp.float64)):
    """CG's alpha = rz / pq (acc[0] / acc[1]; 0 if pq vanishes), in float64."""
    a = wp.float64(0.0)
    if acc[1] != wp.float64(0.0):
        a = acc[0] / acc[1]
    return a


@wp.func
def cg_updates(x: wp.array2d(dtype=Any), r: wp.array2d(dtype=Any), p: wp.array2d(dtype=Any),
               q: wp.array2d(dtype=Any), a: Any, i: int, j: int, jb: int):
    """x + a p and r - a q at columns j and jb of row i (all loads of a two-column step, before its stores)."""
    return x[i, j] + a * p[i, j], x[i, jb] + a * p[i, jb], r[i, j] - a * q[i, j], r[i, jb] - a * q[i, jb]


@wp.func
def cg_step_rows(
    x: wp.array2d(dtype=Any),
    r: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    q: wp.array2d(dtype=Any),
    acc: wp.array(dtype=wp.float64),
    nb: int,
    tid: int,
):
    """cg_step's work of thread tid; returns its share of r . r."""
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    s = wp.float64(0.0)
    if i < x.shape[0]:
        a = x.dtype(step_length(acc))
        for j in range(j0, j1, 2 * js):
            jb, has_b = partner_column(j, js, j1)
            xa, xb, ra, rb = cg_updates(x, r, p, q, a, i, j, jb)
            x[i, j] = xa
            r[i, j] = ra
            s += wp.float64(ra * ra)
            if has_b != 0:
                x[i, jb] = xb
                r[i, jb] = rb
                s += wp.float64(rb * rb)
    return s


@wp.kernel
def cg_step(
    x: wp.array2d(dtype=Any),
    r: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    q: wp.array2d(dtype=Any),
    nb: int,
    acc: wp.array(dtype=wp.float64),
):
    """alpha = rz / pq;  x += alpha p;  r -= alpha q;  acc[RR] += r.r"""
    s = cg_step_rows(x, r, p, q, acc, nb, wp.tid())
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=2)


@wp.kernel
def cg_step_pair(
    x0: wp.array2d(dtype=Any),
    r0: wp.array2d(dtype=Any),
    p0: wp.array2d(dtype=Any),
    q0: wp.array2d(dtype=Any),
    nb0: int,
    x1: wp.array2d(dtype=Any),
    r1: wp.array2d(dtype=Any),
    p1: wp.array2d(dtype=Any),
    q1: wp.array2d(dtype=Any),
    nb1: int,
    n0: int,
    acc: wp.array(dtype=wp.float64),
):
    """cg_step of two blocks in one launch (see apply_operator_pair)."""
    tid = wp.tid()
    s = wp.float64(0.0)
    if tid < n0:
        s = cg_step_rows(x0, r0, p0, q0, acc, nb0, tid)
    else:
        s = cg_step_rows(x1, r1, p1, q1, acc, nb1, tid - n0)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=2)


@wp.func
def cg_step_jacobi_rows(
    x: wp.array2d(dtype=Any),
    r: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    q: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    acc: wp.array(dtype=wp.float64),
    nb: int,
    z: wp.array2d(dtype=Any),
    tid: int,
):
    """cg_step_jacobi's work of thread tid; returns its shares of r . r and r . z."""
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    srr = wp.float64(0.0)
    srz = wp.float64(0.0)
    if i < x.shape[0]:
        a = x.dtype(step_length(acc))
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        for j in range(j0, j1, 2 * js):
            jb, has_b = partner_column(j, js, j1)
            xa, xb, ra, rb = cg_updates(x, r, p, q, a, i, j, jb)
            za = jacobi_z(sy, alpha, bw, aw, dgx, j, ra)
            zb = jacobi_z(sy, alpha, bw, aw, dgx, jb, rb)
            x[i, j] = xa
            r[i, j] = ra
            z[i, j] = za
            srr += wp.float64(ra * ra)
            srz += wp.float64(ra * za)
            if has_b != 0:
                x[i, jb] = xb
                r[i, jb] = rb
                z[i, jb] = zb
                srr += wp.float64(rb * rb)
                srz += wp.float64(rb * zb)
    return srr, srz


@wp.kernel
def cg_step_jacobi(
    x: wp.array2d(dtype=Any),
    r: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    q: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    z: wp.array2d(dtype=Any),
    acc: wp.array(dtype=wp.float64),
):
    """cg_step fused with the Jacobi preconditioner: x += a p; r -= a q; z = r / diag;
    acc[RR] += r.r; acc[RZ_NEW] += r.z (one pass instead of two)."""
    srr, srz = cg_step_jacobi_rows(x, r, p, q, sx, sy, ab, acc, nb, z, wp.tid())
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srr)), offset=2)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srz)), offset=4)


@wp.kernel
def cg_step_jacobi_pair(
    x0: wp.array2d(dtype=Any),
    r0: wp.array2d(dtype=Any),
    p0: wp.array2d(dtype=Any),
    q0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    nb0: int,
    z0: wp.array2d(dtype=Any),
    x1: wp.array2d(dtype=Any),
    r1: wp.array2d(dtype=Any),
    p1: wp.array2d(dtype=Any),
    q1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    nb1: int,
    z1: wp.array2d(dtype=Any),
    n0: int,
    acc: wp.array(dtype=wp.float64),
):
    """cg_step_jacobi of two blocks in one launch (see apply_operator_pair)."""
    tid = wp.tid()
    srr = wp.float64(0.0)
    srz = wp.float64(0.0)
    if tid < n0:
        srr, srz = cg_step_jacobi_rows(x0, r0, p0, q0, sx0, sy0, ab0, acc, nb0, z0, tid)
    else:
        srr, srz = cg_step_jacobi_rows(x1, r1, p1, q1, sx1, sy1, ab1, acc, nb1, z1, tid - n0)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srr)), offset=2)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srz)), offset=4)


@wp.func
def jacobi_precondition_rows(
    r: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    z: wp.array2d(dtype=Any),
    tid: int,
):
    """jacobi_precondition's work of thread tid; returns its share of r . z."""
    i, j0, j1, js = row_range(tid, nb, r.shape[1])
    s = wp.float64(0.0)
    if i < r.shape[0]:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        for j in range(j0, j1, js):
            rv = r[i, j]
            zv = jacobi_z(sy, alpha, bw, aw, dgx, j, rv)
            z[i, j] = zv
            s += wp.float64(zv * rv)
    return s


@wp.kernel
def jacobi_precondition(
    r: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    z: wp.array2d(dtype=Any),
    acc: wp.array(dtype=wp.float64),
):
    """z = r / diag(A);  acc[RZ_NEW] += r.z"""
    s = jacobi_precondition_rows(r, sx, sy, ab, nb, z, wp.tid())
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=4)


@wp.kernel
def jacobi_precondition_pair(
    r0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    nb0: int,
    z0: wp.array2d(dtype=Any),
    r1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    nb1: int,
    z1: wp.array2d(dtype=Any),
    n0: int,
    acc: wp.array(dtype=wp.float64),
):
    """jacobi_precondition of two blocks in one launch (see apply_operator_pair)."""
    tid = wp.tid()
    s = wp.float64(0.0)
    if tid < n0:
        s = jacobi_precondition_rows(r0, sx0, sy0, ab0, nb0, z0, tid)
    else:
        s = jacobi_precondition_rows(r1, sx1, sy1, ab1, nb1, z1, tid - n0)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=4)


@wp.func
def cg_direction_rows(
    p: wp.array2d(dtype=Any),
    z: wp.array2d(dtype=Any),
    acc: wp.array(dtype=wp.float64),
    nb: int,
    tid: int,
):
    i, j0, j1, js = row_range(tid, nb, p.shape[1])
    if i < p.shape[0]:
        b64 = wp.float64(0.0)
        if acc[0] != wp.float64(0.0):
            b64 = acc[4] / acc[0]
        b = p.dtype(b64)
        for j in range(j0, j1, 2 * js):
            jb, has_b = partner_column(j, js, j1)
            va = z[i, j] + b * p[i, j]
            vb = z[i, jb] + b * p[i, jb]
            p[i, j] = va
            if has_b != 0:
                p[i, jb] = vb


@wp.kernel
def cg_direction(p: wp.array2d(dtype=Any), z: wp.array2d(dtype=Any), nb: int, acc: wp.array(dtype=wp.float64)):
    """p = z + beta p with beta = rz_new / rz (acc[4] / acc[0])."""
    cg_direction_rows(p, z, acc, nb, wp.tid())


@wp.kernel
def cg_direction_pair(
    p0: wp.array2d(dtype=Any),
    z0: wp.array2d(dtype=Any),
    nb0: int,
    p1: wp.array2d(dtype=Any),
    z1: wp.array2d(dtype=Any),
    nb1: int,
    n0: int,
    acc: wp.array(dtype=wp.float64),
):
    """cg_direction of two blocks in one launch (see apply_operator_pair)."""
    tid = wp.tid()
    if tid < n0:
        cg_direction_rows(p0, z0, acc, nb0, tid)
    else:
        cg_direction_rows(p1, z1, acc, nb1, tid - n0)


@wp.func
def cg_direction_mean_free_rows(p: wp.array2d(dtype=Any), z: wp.array2d(dtype=Any), acc: wp.array(dtype=wp.float64),
                                count: wp.float64, nb: int, tid: int):
    """cg_direction_mean_free's work of thread tid."""
    i, j0, j1, js = row_range(tid, nb, p.shape[1])
    if i < p.shape[0]:
        b64 = wp.float64(0.0)
        if acc[0] != wp.float64(0.0):
            b64 = mean_free_rz(acc, count) / acc[0]
        b = p.dtype(b64)
        zbar = p.dtype(acc[10] / count)
        for j in range(j0, j1, 2 * js):
            jb, has_b = partner_column(j, js, j1)
            va = (z[i, j] - zbar) + b * p[i, j]
            vb = (z[i, jb] - zbar) + b * p[i, jb]
            p[i, j] = va
            if has_b != 0:
                p[i, jb] = vb


@wp.kernel
def cg_direction_mean_free(p: wp.array2d(dtype=Any), z: wp.array2d(dtype=Any), acc: wp.array(dtype=wp.float64),
                           count: wp.float64, nb: int):
    """p = (z - mean z) + beta p with beta = (r.z - sum z sum r / count) / rz: the preconditioned residual
    without its constant (null-space) part, from the sums of ``dot_and_sums``."""
    cg_direction_mean_free_rows(p, z, acc, count, nb, wp.tid())


@wp.func
def copy_rows(src: wp.array2d(dtype=Any), dst: wp.array2d(dtype=Any), nb: int, tid: int):
    i, j0, j1, js = row_range(tid, nb, src.shape[1])
    if i < src.shape[0]:
        for j in range(j0, j1, js):
            dst[i, j] = src[i, j]


@wp.func
def cg_first_direction_mean_free_rows(p: wp.array2d(dtype=Any), z: wp.array2d(dtype=Any),
                                      acc: wp.array(dtype=wp.float64), count: wp.float64, nb: int, tid: int):
    """cg_first_direction_mean_free's work of thread tid."""
    i, j0, j1, js = row_range(tid, nb, p.shape[1])
    if i < p.shape[0]:
        zbar = p.dtype(acc[10] / count)
        for j in range(j0, j1, js):
            p[i, j] = z[i, j] - zbar


@wp.kernel
def cg_first_direction_mean_free(
    p: wp.array2d(dtype=Any),
    z: wp.array2d(dtype=Any),
    acc: wp.array(dtype=wp.float64),
    count: wp.float64,
    nb: int,
):
    """p = z - mean z, the mean from the sum of z that the V-cycle's last sweep accumulated (acc[10])."""
    cg_first_direction_mean_free_rows(p, z, acc, count, nb, wp.tid())


@wp.kernel
def copy2d(src: wp.array2d(dtype=Any), dst: wp.array2d(dtype=Any), nb: int):
    copy_rows(src, dst, nb, wp.tid())


@wp.kernel
def copy2d_pair(
    src0: wp.array2d(dtype=Any),
    dst0: wp.array2d(dtype=Any),
    nb0: int,
    src1: wp.array2d(dtype=Any),
    dst1: wp.array2d(dtype=Any),
    nb1: int,
    n0: int,
):
    """copy2d of two blocks in one launch (see apply_operator_pair)."""
    tid = wp.tid()
    if tid < n0:
        copy_rows(src0, dst0, nb0, tid)
    else:
        copy_rows(src1, dst1, nb1, tid - n0)


@wp.kernel
def fill2d(a: wp.array2d(dtype=Any), value: wp.float64, nb: int):
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, a.shape[1])
    if i < a.shape[0]:
        for j in range(j0, j1, js):
            a[i, j] = a.dtype(value)


# ---- scalar control kernels (one thread) -------------------------------------------------------
# acc slots: 0 rz, 1 pq, 2 rr, 3 bb, 4 rz_new, 5 scratch sum, 6 last rr, 7 scratch,
#            8 relative residual of the last failed solve, 9 largest bb of any solve so far,
#            10 sum of z, 11 sum of r (null-space CG with multigrid)
RHS_FLOOR = wp.constant(wp.float64(1e-8))
"""The tolerance is relative to max(|b|^2, RHS_FLOOR x the largest |b|^2 of the run): once a flow comes
to rest its right-hand sides fall to round-off, where a relative tolerance cannot be met (seen: a
float32 pressure solve of 64 settled bodies, |b| ~1e-6 of its peak, stopping at residual 1e3)."""


@wp.func
def target_bb(acc: wp.array(dtype=wp.float64)) -> wp.float64:
    return wp.max(acc[3], RHS_FLOOR * acc[9])
# ctl slots: 0 continue flag, 1 iterations of this solve, 2 converged (this solve),
#            3 failed solves (sticky count), 4 largest iteration count since reset, 5 total iterations,
#            6 iterations of the last failed solve


@wp.func
def mean_free_rz(acc: wp.array(dtype=wp.float64), count: wp.float64) -> wp.float64:
    """r.(z - mean z) from r.z and the sums of z and r (acc[4], acc[10], acc[11]) over ``count`` cells."""
    return acc[4] - acc[10] * acc[11] / count


@wp.func
def take_rz(acc: wp.array(dtype=wp.float64), count: wp.float64, mean_free: int):
    """rz <- rz_new (mean-free: of z minus its mean), and clear the accumulators it came from."""
    if mean_free != 0:
        acc[0] = mean_free_rz(acc, count)
        acc[10] = wp.float64(0.0)
        acc[11] = wp.float64(0.0)
    else:
        acc[0] = acc[4]
    acc[4] = wp.float64(0.0)


@wp.func
def cg_begin_control(acc: wp.array(dtype=wp.float64), ctl: wp.array(dtype=wp.int32), tol: wp.float64,
                     max_iter: int, count: wp.float64, mean_free: int):
    """cg_begin's work (one thread)."""
    take_rz(acc, count, mean_free)
    acc[6] = acc[2]
    acc[9] = wp.max(acc[9], acc[3])
    ctl[1] = 0
    tol2 = tol * tol
    done = acc[2] <= tol2 * target_bb(acc)
    if not wp.isfinite(acc[2]):
        ctl[0] = 0
        ctl[2] = 0
    elif done:
        ctl[0] = 0
        ctl[2] = 1
    else:
        ctl[2] = 0
        ctl[0] = 1
        if max_iter <= 0:
            ctl[0] = 0
    acc[1] = wp.float64(0.0)
    acc[2] = wp.float64(0.0)


@wp.kernel
def cg_begin(acc: wp.array(dtype=wp.float64), ctl: wp.array(dtype=wp.int32), tol: wp.float64, max_iter: int,
             count: wp.float64, mean_free: int):
    """After r, z, rz, rr, bb of the initial guess are accumulated: decide whether to iterate (mean-free: rz of
    z minus its mean, as in cg_end_iteration)."""
    cg_begin_control(acc, ctl, tol, max_iter, count, mean_free)


@wp.func
def cg_end_control(acc: wp.array(dtype=wp.float64), ctl: wp.array(dtype=wp.int32), tol: wp.float64,
                   max_iter: int, count: wp.float64, mean_free: int):
    """cg_end_iteration's work (one thread)."""
    ctl[1] = ctl[1] + 1
    ctl[5] = ctl[5] + 1
    acc[6] = acc[2]
    tol2 = tol * tol
    if not wp.isfinite(acc[2]):
        ctl[2] = 0
        ctl[0] = 0
    elif acc[2] <= tol2 * target_bb(acc):
        ctl[2] = 1
        ctl[0] = 0
    elif ctl[1] >= max_iter:
        ctl[0] = 0
    take_rz(acc, count, mean_free)
    acc[1] = wp.float64(0.0)
    acc[2] = wp.float64(0.0)


@wp.kernel
def cg_end_iteration(acc: wp.array(dtype=wp.float64), ctl: wp.array(dtype=wp.int32), tol: wp.float64, max_iter: int,
                     count: wp.float64, mean_free: int):
    """The one control kernel of a CG iteration, after x, r, p are updated and rr, rz_new accumulated:
    count the iteration, test convergence on rr, rz <- rz_new (mean-free: r.(z - mean z), from the sums
    of the preconditioner's last pass, ``count`` cells) and clear the next iteration's accumulators."""
    cg_end_control(acc, ctl, tol, max_iter, count, mean_free)


@wp.kernel
def jacobi_check(
    acc: wp.array(dtype=wp.float64),
    ctl: wp.array(dtype=wp.int32),
    tol: wp.float64,
    max_iter: int,
    sweeps: int,
):
    """After a round of ``sweeps`` Jacobi sweeps (acc[RR] holds the residual before the last one)."""
    ctl[1] = ctl[1] + sweeps
    ctl[5] = ctl[5] + sweeps
    acc[6] = acc[2]
    acc[9] = wp.max(acc[9], acc[3])
    if acc[2] <= tol * tol * target_bb(acc):
        ctl[2] = 1
        ctl[0] = 0
    elif ctl[1] >= max_iter:
        ctl[0] = 0
    acc[2] = wp.float64(0.0)


@wp.func
def cg_finish_control(acc: wp.array(dtype=wp.float64), ctl: wp.array(dtype=wp.int32)):
    """cg_finish's work (one thread)."""
    if ctl[2] == 0:  # keep what the failed solve reached: a later solve of the step may converge
        ctl[3] = ctl[3] + 1
        ctl[6] = ctl[1]
        if acc[3] > wp.float64(0.0):
            acc[8] = wp.sqrt(acc[6] / acc[3])
        else:
            acc[8] = wp.sqrt(acc[6])
    if ctl[1] > ctl[4]:
        ctl[4] = ctl[1]


@wp.kernel
def cg_finish(acc: wp.array(dtype=wp.float64), ctl: wp.array(dtype=wp.int32)):
    cg_finish_control(acc, ctl)


@wp.func
def clear_acc(acc: wp.array(dtype=wp.float64), first: int, count: int):
    """clear_slots's work (one thread)."""
    for k in range(first, first + count):
        acc[k] = wp.float64(0.0)


@wp.kernel
def clear_slots(acc: wp.array(dtype=wp.float64), first: int, count: int):
    clear_acc(acc, first, count)


# ---- multigrid ---------------------------------------------------------------------------------


@wp.func
def gauss_seidel_value(x: wp.array2d(dtype=Any), b: wp.array2d(dtype=Any), sy: Any, alpha: Any, aw: Any, cmx: Any,
                       cpx: Any, d: Any, im: int, ip: int, i: int, j: int, nj: int):
    """The Gauss-Seidel value of cell (i, j) from its neighbours (d: its diagonal, > 0)."""
    jm, jp = neighbours_y(sy, j, nj)
    return gauss_seidel_from(b[i, j], x[im, j], x[ip, j], x[i, jm], x[i, jp], sy, alpha, aw, cmx, cpx, d, j)


@wp.func
def gauss_seidel_from(bv: Any, xm: Any, xp: Any, xjm: Any, xjp: Any, sy: Any, alpha: Any, aw: Any, cmx: Any,
                      cpx: Any, d: Any, j: int):
    """The Gauss-Seidel value of a cell in column j from its neighbours' values (x: m/p, y: jm/jp)."""
    off = alpha * sy.w[j] * (cmx * xm + cpx * xp) + aw * (sy.cm[j] * xjm + sy.cp[j] * xjp)
    return (bv + off) / d


@wp.func
def rbgs_sweep_rows(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    color: int,
    nb: int,
    tid: int,
):
    """rbgs_sweep's work of thread tid (the row layout)."""
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    if i < x.shape[0]:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        nj = x.shape[1]
        zero = x.dtype(0.0)
        # the cells of this colour are j = (i + color) % 2 + 2 m; the row's threads interleave over m, two
        # cells per loop step (same-colour cells only read the other colour, so the two are independent)
        for j in range((i + color) % 2 + 2 * j0, j1, 4 * js):
            jb, has_b = partner_column(j, 2 * js, j1)
            da = row_diag(sy, alpha, bw, aw, dgx, j)
            db = row_diag(sy, alpha, bw, aw, dgx, jb)
            va = gauss_seidel_value(x, b, sy, alpha, aw, cmx, cpx, da, im, ip, i, j, nj)
            vb = gauss_seidel_value(x, b, sy, alpha, aw, cmx, cpx, db, im, ip, i, jb, nj)
            if da > zero:
                x[i, j] = va
            if has_b != 0 and db > zero:
                x[i, jb] = vb


@wp.kernel
def rbgs_sweep(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    color: int,
    nb: int,
):
    """Gauss-Seidel update of the cells with (i + j) % 2 == color."""
    rbgs_sweep_rows(x, b, sx, sy, ab, color, nb, wp.tid())


@wp.kernel
def rbgs_sweep_pair(
    x0: wp.array2d(dtype=Any),
    b0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    nb0: int,
    x1: wp.array2d(dtype=Any),
    b1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    nb1: int,
    n0: int,
    color: int,
):
    """rbgs_sweep of two systems in one launch (the u and v V-cycles of the momentum solve; see
    apply_operator_pair)."""
    tid = wp.tid()
    if tid < n0:
        rbgs_sweep_rows(x0, b0, sx0, sy0, ab0, color, nb0, tid)
    else:
        rbgs_sweep_rows(x1, b1, sx1, sy1, ab1, color, nb1, tid - n0)


@wp.func
def rbgs_first_sweep_rows(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    tid: int,
):
    """rbgs_first_sweep's work of thread tid (the row layout)."""
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    if i < x.shape[0]:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        for j in range(j0, j1, js):
            val = x.dtype(0.0)
            if (i + j) % 2 == 0:
                val = jacobi_z(sy, alpha, bw, aw, dgx, j, b[i, j])
            x[i, j] = val


@wp.kernel
def rbgs_first_sweep(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
):
    """The red sweep of Gauss-Seidel from a zero initial guess: x = b / diag on red cells, 0 on black
    (replaces zero-filling x and a red sweep: one pass instead of two)."""
    rbgs_first_sweep_rows(x, b, sx, sy, ab, nb, wp.tid())


@wp.kernel
def rbgs_first_sweep_pair(
    x0: wp.array2d(dtype=Any),
    b0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    nb0: int,
    x1: wp.array2d(dtype=Any),
    b1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    nb1: int,
    n0: int,
):
    """rbgs_first_sweep of two systems in one launch (see rbgs_sweep_pair)."""
    tid = wp.tid()
    if tid < n0:
        rbgs_first_sweep_rows(x0, b0, sx0, sy0, ab0, nb0, tid)
    else:
        rbgs_first_sweep_rows(x1, b1, sx1, sy1, ab1, nb1, tid - n0)


@wp.func
def first_sweep_value(b: wp.array2d(dtype=Any), sx: Any, sy: Any, ab: wp.array(dtype=wp.float64), i: int, j: int):
    """x[i, j] after rbgs_first_sweep: b / diag on red cells, 0 on black ones."""
    val = b.dtype(0.0)
    if (i + j) % 2 == 0:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        val = jacobi_z(sy, alpha, bw, aw, dgx, j, b[i, j])
    return val


@wp.func
def rbgs_first_two_sweeps_rows(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
    tid: int,
):
    """rbgs_first_two_sweeps' work of thread tid (the row layout)."""
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    if i < x.shape[0]:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        nj = x.shape[1]
        zero = x.dtype(0.0)
        for j in range(j0, j1, js):
            val = zero
            if (i + j) % 2 == 0:
                val = jacobi_z(sy, alpha, bw, aw, dgx, j, b[i, j])
            else:
                d = row_diag(sy, alpha, bw, aw, dgx, j)
                if d > zero:
                    jm, jp = neighbours_y(sy, j, nj)
                    val = gauss_seidel_from(b[i, j], first_sweep_value(b, sx, sy, ab, im, j),
                                            first_sweep_value(b, sx, sy, ab, ip, j),
                                            first_sweep_value(b, sx, sy, ab, i, jm),
                                            first_sweep_value(b, sx, sy, ab, i, jp), sy, alpha, aw, cmx, cpx, d, j)
            x[i, j] = val


@wp.kernel
def rbgs_first_two_sweeps(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    nb: int,
):
    """rbgs_first_sweep and the black sweep after it in one pass: a black cell takes its Gauss-Seidel
    value from the red values b / diag, computed here from b instead of read from x (the same numbers)."""
    rbgs_first_two_sweeps_rows(x, b, sx, sy, ab, nb, wp.tid())


@wp.kernel
def rbgs_first_two_sweeps_pair(
    x0: wp.array2d(dtype=Any),
    b0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    nb0: int,
    x1: wp.array2d(dtype=Any),
    b1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    nb1: int,
    n0: int,
):
    """rbgs_first_two_sweeps of two systems in one launch (see rbgs_sweep_pair)."""
    tid = wp.tid()
    if tid < n0:
        rbgs_first_two_sweeps_rows(x0, b0, sx0, sy0, ab0, nb0, tid)
    else:
        rbgs_first_two_sweeps_rows(x1, b1, sx1, sy1, ab1, nb1, tid - n0)


@wp.func
def rbgs_sweep_dot_rows(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    color: int,
    nb: int,
    tid: int,
):
    """rbgs_sweep_dot's work of thread tid (the row layout); returns its shares of b . x, sum x, sum b."""
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    s = wp.float64(0.0)
    sz = wp.float64(0.0)
    sr = wp.float64(0.0)
    if i < x.shape[0]:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        nj = x.shape[1]
        zero = x.dtype(0.0)
        for j in range((i + color) % 2 + 2 * j0, j1, 2 * js):
            d = row_diag(sy, alpha, bw, aw, dgx, j)
            v = x[i, j]
            if d > zero:
                v = gauss_seidel_value(x, b, sy, alpha, aw, cmx, cpx, d, im, ip, i, j, nj)
                x[i, j] = v
            bv = wp.float64(b[i, j])
            s += bv * wp.float64(v)
            sz += wp.float64(v)
            sr += bv
        for j in range((i + color + 1) % 2 + 2 * j0, j1, 2 * js):
            bo = wp.float64(b[i, j])
            xo = wp.float64(x[i, j])
            s += bo * xo
            sz += xo
            sr += bo
    return s, sz, sr


@wp.kernel
def rbgs_sweep_dot(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    color: int,
    nb: int,
    acc: wp.array(dtype=wp.float64),
    sums: int,
):
    """rbgs_sweep, the last sweep of a V-cycle, with CG's next reduction: acc[4] += b . x and, when ``sums``
    is non-zero, acc[10] += sum x, acc[11] += sum b (dot_and_sums; x is z and b is r on the finest level).
    The other colour's cells are final here: their values are read, not written."""
    s, sz, sr = rbgs_sweep_dot_rows(x, b, sx, sy, ab, color, nb, wp.tid())
    add_dot_and_sums(acc, s, sz, sr, sums)


@wp.kernel
def rbgs_sweep_dot_pair(
    x0: wp.array2d(dtype=Any),
    b0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    nb0: int,
    x1: wp.array2d(dtype=Any),
    b1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    nb1: int,
    n0: int,
    color: int,
    acc: wp.array(dtype=wp.float64),
    sums: int,
):
    """rbgs_sweep_dot of two systems in one launch, into one set of sums (see rbgs_sweep_pair)."""
    tid = wp.tid()
    s = wp.float64(0.0)
    sz = wp.float64(0.0)
    sr = wp.float64(0.0)
    if tid < n0:
        s, sz, sr = rbgs_sweep_dot_rows(x0, b0, sx0, sy0, ab0, color, nb0, tid)
    else:
        s, sz, sr = rbgs_sweep_dot_rows(x1, b1, sx1, sy1, ab1, color, nb1, tid - n0)
    add_dot_and_sums(acc, s, sz, sr, sums)


@wp.func
def coarse_solve_cells(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    sweeps: int,
):
    """coarse_solve's work (one thread)."""
    ni = x.shape[0]
    nj = x.shape[1]
    zero = x.dtype(0.0)
    for i in range(ni):
        for j in range(nj):
            x[i, j] = zero
    for s in range(2 * sweeps):
        for k in range(ni * nj):
            kk = k
            if s % 2 == 1:
                kk = ni * nj - 1 - k
            i = kk // nj
            j = kk - i * nj
            alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
            d = row_diag(sy, alpha, bw, aw, dgx, j)
            if d > zero:
                x[i, j] = gauss_seidel_value(x, b, sy, alpha, aw, cmx, cpx, d, im, ip, i, j, nj)


@wp.kernel
def coarse_solve(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    sweeps: int,
):
    """Symmetric Gauss-Seidel sweeps (forward then backward) on the tiny coarsest grid, from zero, in one
    thread: one launch instead of two per sweep."""
    coarse_solve_cells(x, b, sx, sy, ab, sweeps)


@wp.kernel
def dense_coarse_solve(inverse: wp.array2d(dtype=Any), b: wp.array2d(dtype=Any), x: wp.array2d(dtype=Any)):
    """x = inverse b on the coarsest grid, cells in row-major order: thread block k forms row k's dot
    product (its threads read neighbouring entries of the row, then combine; one thread per row on the CPU)."""
    k, lane = wp.tid()
    nj = x.shape[1]
    n = x.shape[0] * nj
    s = wp.float64(0.0)
    for m in range(lane, n, wp.block_dim()):
        mi = m // nj
        s += wp.float64(inverse[k, m]) * wp.float64(b[mi, m - mi * nj])
    total = wp.tile_sum(wp.tile(s))
    if lane == 0:
        ki = k // nj
        x[ki, k - ki * nj] = x.dtype(total[0])


@wp.func
def restrict_residual_rows(
    r: wp.array2d(dtype=Any),
    kx: wp.array2d(dtype=wp.int32),
    wx: wp.array2d(dtype=Any),
    ky: wp.array2d(dtype=wp.int32),
    wy: wp.array2d(dtype=Any),
    nb: int,
    bc: wp.array2d(dtype=Any),
    xc: wp.array2d(dtype=Any),
    zero_xc: int,
    tid: int,
):
    """restrict_residual's work of thread tid (the row layout of the coarse shape)."""
    I, j0, j1, js = row_range(tid, nb, bc.shape[1])
    if I < bc.shape[0]:
        zero = bc.dtype(0.0)
        for J in range(j0, j1, js):
            s = zero
            for a in range(4):
                wa = wx[I, a]
                if wa != zero:
                    ka = kx[I, a]
                    for c in range(4):
                        s += wa * wy[J, c] * r[ka, ky[J, c]]
            bc[I, J] = s
            if zero_xc != 0:
                xc[I, J] = zero


@wp.kernel
def restrict_residual(
    r: wp.array2d(dtype=Any),
    kx: wp.array2d(dtype=wp.int32),
    wx: wp.array2d(dtype=Any),
    ky: wp.array2d(dtype=wp.int32),
    wy: wp.array2d(dtype=Any),
    nb: int,
    bc: wp.array2d(dtype=Any),
    xc: wp.array2d(dtype=Any),
    zero_xc: int,
):
    """bc[I, J] = sum_a sum_b wx[I, a] wy[J, b] r[kx[I, a], ky[J, b]]  (the transpose of prolongation), in the
    precision of the unknowns (a sum of at most 16 terms); with ``zero_xc``, xc = 0 too (the coarse level's
    initial guess, for a smoother that reads it: one launch less than a fill)."""
    restrict_residual_rows(r, kx, wx, ky, wy, nb, bc, xc, zero_xc, wp.tid())


@wp.func
def prolong_value(xc: wp.array2d(dtype=Any), ia: int, ib: int, wa: Any, pya: wp.array(dtype=wp.int32),
                  pyb: wp.array(dtype=wp.int32), pyw: wp.array(dtype=Any), j: int):
    """The bilinear interpolation of the coarse correction at fine column j (rows ia, ib with weights wa, 1 - wa),
    in the precision of the unknowns."""
    ja = pya[j]
    jb = pyb[j]
    va = pyw[j]
    one = xc.dtype(1.0)
    vb = one - va
    return wa * (va * xc[ia, ja] + vb * xc[ia, jb]) + (one - wa) * (va * xc[ib, ja] + vb * xc[ib, jb])


@wp.func
def prolong_add_rows(
    xc: wp.array2d(dtype=Any),
    pxa: wp.array(dtype=wp.int32),
    pxb: wp.array(dtype=wp.int32),
    pxw: wp.array(dtype=Any),
    pya: wp.array(dtype=wp.int32),
    pyb: wp.array(dtype=wp.int32),
    pyw: wp.array(dtype=Any),
    nb: int,
    xf: wp.array2d(dtype=Any),
    tid: int,
):
    """prolong_add's work of thread tid (the row layout)."""
    i, j0, j1, js = row_range(tid, nb, xf.shape[1])
    if i < xf.shape[0]:
        ia = pxa[i]
        ib = pxb[i]
        wa = pxw[i]
        for j in range(j0, j1, 2 * js):
            jb, has_b = partner_column(j, js, j1)
            ea = prolong_value(xc, ia, ib, wa, pya, pyb, pyw, j)
            eb = prolong_value(xc, ia, ib, wa, pya, pyb, pyw, jb)
            xa = xf[i, j]
            xb = xf[i, jb]
            xf[i, j] = xa + ea
            if has_b != 0:
                xf[i, jb] = xb + eb


@wp.kernel
def prolong_add(
    xc: wp.array2d(dtype=Any),
    pxa: wp.array(dtype=wp.int32),
    pxb: wp.array(dtype=wp.int32),
    pxw: wp.array(dtype=Any),
    pya: wp.array(dtype=wp.int32),
    pyb: wp.array(dtype=wp.int32),
    pyw: wp.array(dtype=Any),
    nb: int,
    xf: wp.array2d(dtype=Any),
):
    """xf[i, j] += bilinear interpolation of the coarse correction (weights pxw to pxa, 1-pxw to pxb)."""
    prolong_add_rows(xc, pxa, pxb, pxw, pya, pyb, pyw, nb, xf, wp.tid())


@wp.func
def residual_value(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    i: int,
    j: int,
):
    """(b - A x)[i, j], as residual computes it."""
    alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
    return b[i, j] - row_apply(x, sy, alpha, bw, aw, exx, cmx, cpx, im, ip, i, j)


@wp.func
def residual_restrict_rows(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    kx: wp.array2d(dtype=wp.int32),
    wx: wp.array2d(dtype=Any),
    ky: wp.array2d(dtype=wp.int32),
    wy: wp.array2d(dtype=Any),
    nb: int,
    bc: wp.array2d(dtype=Any),
    xc: wp.array2d(dtype=Any),
    zero_xc: int,
    tid: int,
):
    """residual_restrict's work of thread tid (the row layout of the coarse shape)."""
    I, j0, j1, js = row_range(tid, nb, bc.shape[1])
    if I < bc.shape[0]:
        zero = bc.dtype(0.0)
        for J in range(j0, j1, js):
            s = zero
            for a in range(4):
                wa = wx[I, a]
                if wa != zero:
                    ka = kx[I, a]
                    for c in range(4):
                        wc = wy[J, c]
                        if wc != zero:
                            s += wa * wc * residual_value(x, b, sx, sy, ab, ka, ky[J, c])
            bc[I, J] = s
            if zero_xc != 0:
                xc[I, J] = zero


@wp.kernel
def residual_restrict(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    kx: wp.array2d(dtype=wp.int32),
    wx: wp.array2d(dtype=Any),
    ky: wp.array2d(dtype=wp.int32),
    wy: wp.array2d(dtype=Any),
    nb: int,
    bc: wp.array2d(dtype=Any),
    xc: wp.array2d(dtype=Any),
    zero_xc: int,
):
    """residual and restrict_residual in one pass, on the coarse shape: each coarse cell evaluates the
    fine residuals of its support (each up to four times over, for one launch and no fine residual array:
    for levels where a launch costs more than the arithmetic); ``zero_xc`` as in restrict_residual."""
    residual_restrict_rows(x, b, sx, sy, ab, kx, wx, ky, wy, nb, bc, xc, zero_xc, wp.tid())


@wp.kernel
def residual_restrict_pair(
    x0: wp.array2d(dtype=Any),
    b0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    kx0: wp.array2d(dtype=wp.int32),
    wx0: wp.array2d(dtype=Any),
    ky0: wp.array2d(dtype=wp.int32),
    wy0: wp.array2d(dtype=Any),
    nb0: int,
    bc0: wp.array2d(dtype=Any),
    xc0: wp.array2d(dtype=Any),
    x1: wp.array2d(dtype=Any),
    b1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    kx1: wp.array2d(dtype=wp.int32),
    wx1: wp.array2d(dtype=Any),
    ky1: wp.array2d(dtype=wp.int32),
    wy1: wp.array2d(dtype=Any),
    nb1: int,
    bc1: wp.array2d(dtype=Any),
    xc1: wp.array2d(dtype=Any),
    n0: int,
    zero_xc: int,
):
    """residual_restrict of two systems in one launch (see rbgs_sweep_pair)."""
    tid = wp.tid()
    if tid < n0:
        residual_restrict_rows(x0, b0, sx0, sy0, ab0, kx0, wx0, ky0, wy0, nb0, bc0, xc0, zero_xc, tid)
    else:
        residual_restrict_rows(x1, b1, sx1, sy1, ab1, kx1, wx1, ky1, wy1, nb1, bc1, xc1, zero_xc, tid - n0)


@wp.func
def prolong_sweep_rows(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    color: int,
    xc: wp.array2d(dtype=Any),
    pxa: wp.array(dtype=wp.int32),
    pxb: wp.array(dtype=wp.int32),
    pxw: wp.array(dtype=Any),
    pya: wp.array(dtype=wp.int32),
    pyb: wp.array(dtype=wp.int32),
    pyw: wp.array(dtype=Any),
    nb: int,
    tid: int,
):
    """prolong_sweep's work of thread tid (the row layout)."""
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    if i < x.shape[0]:
        alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        nj = x.shape[1]
        zero = x.dtype(0.0)
        ia = pxa[i]
        ib = pxb[i]
        wa = pxw[i]
        for j in range((i + color) % 2 + 2 * j0, j1, 2 * js):
            d = row_diag(sy, alpha, bw, aw, dgx, j)
            if d > zero:
                jm, jp = neighbours_y(sy, j, nj)
                xm = x[im, j] + prolong_value(xc, pxa[im], pxb[im], pxw[im], pya, pyb, pyw, j)
                xp = x[ip, j] + prolong_value(xc, pxa[ip], pxb[ip], pxw[ip], pya, pyb, pyw, j)
                xjm = x[i, jm] + prolong_value(xc, ia, ib, wa, pya, pyb, pyw, jm)
                xjp = x[i, jp] + prolong_value(xc, ia, ib, wa, pya, pyb, pyw, jp)
                x[i, j] = gauss_seidel_from(b[i, j], xm, xp, xjm, xjp, sy, alpha, aw, cmx, cpx, d, j)
            else:
                x[i, j] = x[i, j] + prolong_value(xc, ia, ib, wa, pya, pyb, pyw, j)


@wp.kernel
def prolong_sweep(
    x: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    sx: Any,
    sy: Any,
    ab: wp.array(dtype=wp.float64),
    color: int,
    xc: wp.array2d(dtype=Any),
    pxa: wp.array(dtype=wp.int32),
    pxb: wp.array(dtype=wp.int32),
    pxw: wp.array(dtype=Any),
    pya: wp.array(dtype=wp.int32),
    pyb: wp.array(dtype=wp.int32),
    pyw: wp.array(dtype=Any),
    nb: int,
):
    """prolong_add and the Gauss-Seidel sweep of ``color`` after it in one pass: the cells of that colour
    take their Gauss-Seidel value from the other colour's corrected values x + P xc, computed here and not
    stored (the next sweep overwrites those cells from this colour's values alone; compact arrays have a
    diagonal everywhere). For levels where a launch costs more than the arithmetic."""
    prolong_sweep_rows(x, b, sx, sy, ab, color, xc, pxa, pxb, pxw, pya, pyb, pyw, nb, wp.tid())


@wp.kernel
def prolong_sweep_pair(
    x0: wp.array2d(dtype=Any),
    b0: wp.array2d(dtype=Any),
    sx0: Any,
    sy0: Any,
    ab0: wp.array(dtype=wp.float64),
    xc0: wp.array2d(dtype=Any),
    pxa0: wp.array(dtype=wp.int32),
    pxb0: wp.array(dtype=wp.int32),
    pxw0: wp.array(dtype=Any),
    pya0: wp.array(dtype=wp.int32),
    pyb0: wp.array(dtype=wp.int32),
    pyw0: wp.array(dtype=Any),
    nb0: int,
    x1: wp.array2d(dtype=Any),
    b1: wp.array2d(dtype=Any),
    sx1: Any,
    sy1: Any,
    ab1: wp.array(dtype=wp.float64),
    xc1: wp.array2d(dtype=Any),
    pxa1: wp.array(dtype=wp.int32),
    pxb1: wp.array(dtype=wp.int32),
    pxw1: wp.array(dtype=Any),
    pya1: wp.array(dtype=wp.int32),
    pyb1: wp.array(dtype=wp.int32),
    pyw1: wp.array(dtype=Any),
    nb1: int,
    n0: int,
    color: int,
):
    """prolong_sweep of two systems in one launch (see rbgs_sweep_pair)."""
    tid = wp.tid()
    if tid < n0:
        prolong_sweep_rows(x0, b0, sx0, sy0, ab0, color, xc0, pxa0, pxb0, pxw0, pya0, pyb0, pyw0, nb0, tid)
    else:
        prolong_sweep_rows(x1, b1, sx1, sy1, ab1, color, xc1, pxa1, pxb1, pxw1, pya1, pyb1, pyw1, nb1, tid - n0)


from ._generic import register_float_overloads  # noqa: E402

register_float_overloads(globals(), STENCIL_TYPES)
