"""A whole small CG solve in one launch (host side: rcfdem_warp/linsolve.py CGSolver).

Why: a small grid's solve is launch-bound on a GPU (~4 launches per Jacobi-PCG iteration of ~3-5 us
each, on grids whose arithmetic takes less). One thread block runs the solve's launches as phases,
in their order, with a block barrier between them: the same row functions (kernels/linalg.py), the
block sums of the reductions, and the one-thread control kernels as work of the block's first thread.
The loop runs on the device until the control flag drops, as the captured solve's conditional node
does. On the CPU, where the block is one thread, the solve is the launch-by-launch one bit for bit.

A system is a ``SYSTEM_TYPES[dtype]`` struct (one per precision of the unknowns): its arrays, stencils, and
threads per row ``nb`` of the block's row layout.
"""

from typing import Any

import warp as wp

from .linalg import (
    STENCIL_TYPES,
    apply_rows,
    block_barrier,
    cg_begin_control,
    cg_direction_mean_free_rows,
    cg_direction_rows,
    cg_end_control,
    cg_finish_control,
    cg_first_direction_mean_free_rows,
    cg_step_jacobi_rows,
    cg_step_rows,
    clear_acc,
    copy_rows,
    dot_rows,
    jacobi_precondition_rows,
    residual_rows,
    subtract_mean_rows,
    total_rows,
)
from .vcycle_tail import TAIL_TYPES, vcycle_levels

wp.set_module_options({"enable_backward": False})

SOLVE_BLOCK = wp.constant(1024)  # threads of the block on CUDA (the CPU runs one)


def _system_struct(dtype, stencil):
    """The CGSystem struct for unknowns of ``dtype`` (the stencils in that precision: STENCIL_TYPES)."""

    class CGSystem:
        x: wp.array2d(dtype=dtype)
        b: wp.array2d(dtype=dtype)
        r: wp.array2d(dtype=dtype)
        z: wp.array2d(dtype=dtype)
        p: wp.array2d(dtype=dtype)
        q: wp.array2d(dtype=dtype)
        sx: stencil
        sy: stencil
        ab: wp.array(dtype=wp.float64)
        nb: int

    return wp.struct(CGSystem)


SYSTEM_TYPES = {dtype: _system_struct(dtype, stencil) for dtype, stencil in STENCIL_TYPES.items()}


@wp.func
def _add(acc: wp.array(dtype=wp.float64), slot: int, s: wp.float64):
    """acc[slot] += the block's sum of the threads' shares s (one atomic add)."""
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.func
def _rows(s0: Any, s1: Any):
    """The row-layout work items of the two systems, as one pair launch numbers them: [0, n0) for s0."""
    return s0.x.shape[0] * s0.nb, s0.x.shape[0] * s0.nb + s1.x.shape[0] * s1.nb


@wp.kernel(launch_bounds=SOLVE_BLOCK)  # caps the registers so that a block of SOLVE_BLOCK threads can launch
def pcg_jacobi_pair(
    s0: Any,
    s1: Any,
    acc: wp.array(dtype=wp.float64),
    ctl: wp.array(dtype=wp.int32),
    tol: wp.float64,
    max_iter: int,
    count: wp.float64,
):
    """CGSolver.solve of two systems with one inner product and the Jacobi preconditioner (the u and v
    blocks of the momentum solve): the pair kernels' work, phase by phase, in one thread block."""
    _blk, lane = wp.tid()
    nt = wp.block_dim()
    bar = wp.tile_zeros(shape=1, dtype=wp.float64, storage="shared")
    n0, n = _rows(s0, s1)
    if lane == 0:
        clear_acc(acc, 0, 5)
    block_barrier(bar)
    # initial_residual_pair: r = b - A x, acc[RR] += r . r, acc[BB] += b . b
    srr = wp.float64(0.0)
    sbb = wp.float64(0.0)
    for tid in range(lane, n, nt):
        if tid < n0:
            srr += residual_rows(s0.x, s0.b, s0.sx, s0.sy, s0.ab, s0.nb, s0.r, tid)
            sbb += dot_rows(s0.b, s0.b, s0.nb, tid)
        else:
            srr += residual_rows(s1.x, s1.b, s1.sx, s1.sy, s1.ab, s1.nb, s1.r, tid - n0)
            sbb += dot_rows(s1.b, s1.b, s1.nb, tid - n0)
    _add(acc, 2, srr)
    _add(acc, 3, sbb)
    block_barrier(bar)
    # jacobi_precondition_pair: z = r / diag, acc[RZ_NEW] += r . z
    srz = wp.float64(0.0)
    for tid in range(lane, n, nt):
        if tid < n0:
            srz += jacobi_precondition_rows(s0.r, s0.sx, s0.sy, s0.ab, s0.nb, s0.z, tid)
        else:
            srz += jacobi_precondition_rows(s1.r, s1.sx, s1.sy, s1.ab, s1.nb, s1.z, tid - n0)
    _add(acc, 4, srz)
    block_barrier(bar)
    # copy2d_pair: p = z
    for tid in range(lane, n, nt):
        if tid < n0:
            copy_rows(s0.z, s0.p, s0.nb, tid)
        else:
            copy_rows(s1.z, s1.p, s1.nb, tid - n0)
    block_barrier(bar)
    if lane == 0:
        cg_begin_control(acc, ctl, tol, max_iter, count, 0)
    block_barrier(bar)
    while ctl[0] != 0:
        # apply_operator_pair: q = A p, acc[PQ] += p . q
        spq = wp.float64(0.0)
        for tid in range(lane, n, nt):
            if tid < n0:
                spq += apply_rows(s0.p, s0.sx, s0.sy, s0.ab, s0.nb, s0.q, tid)
            else:
                spq += apply_rows(s1.p, s1.sx, s1.sy, s1.ab, s1.nb, s1.q, tid - n0)
        _add(acc, 1, spq)
        block_barrier(bar)
        # cg_step_jacobi_pair: x += a p, r -= a q, z = r / diag; acc[RR] += r . r, acc[RZ_NEW] += r . z
        srr = wp.float64(0.0)
        srz = wp.float64(0.0)
        for tid in range(lane, n, nt):
            a = wp.float64(0.0)
            c = wp.float64(0.0)
            if tid < n0:
                a, c = cg_step_jacobi_rows(s0.x, s0.r, s0.p, s0.q, s0.sx, s0.sy, s0.ab, acc, s0.nb, s0.z, tid)
            else:
                a, c = cg_step_jacobi_rows(s1.x, s1.r, s1.p, s1.q, s1.sx, s1.sy, s1.ab, acc, s1.nb, s1.z, tid - n0)
            srr += a
            srz += c
        _add(acc, 2, srr)
        _add(acc, 4, srz)
        block_barrier(bar)
        # cg_direction_pair: p = z + beta p
        for tid in range(lane, n, nt):
            if tid < n0:
                cg_direction_rows(s0.p, s0.z, acc, s0.nb, tid)
            else:
                cg_direction_rows(s1.p, s1.z, acc, s1.nb, tid - n0)
        block_barrier(bar)
        if lane == 0:
            cg_end_control(acc, ctl, tol, max_iter, count, 0)
        block_barrier(bar)
    if lane == 0:
        cg_finish_control(acc, ctl)


@wp.func
def _remove_mean(a: wp.array2d(dtype=Any), nb: int, acc: wp.array(dtype=wp.float64), count: wp.float64, lane: int,
                 nt: int, bar: Any):
    """IterativeSolver._subtract_mean: a -= mean(a), with acc[SUM] (5) for the sum."""
    if lane == 0:
        acc[5] = wp.float64(0.0)
    block_barrier(bar)
    s = wp.float64(0.0)
    for tid in range(lane, a.shape[0] * nb, nt):
        s += total_rows(a, nb, tid)
    _add(acc, 5, s)
    block_barrier(bar)
    for tid in range(lane, a.shape[0] * nb, nt):
        subtract_mean_rows(a, acc, 5, count, nb, tid)
    block_barrier(bar)


@wp.kernel(launch_bounds=SOLVE_BLOCK)
def mgpcg(
    s0: Any,
    levels: wp.array(dtype=Any),
    smoothing: int,
    zero_coarse: int,
    inverse: wp.array2d(dtype=Any),
    direct: int,
    coarse_sweeps: int,
    acc: wp.array(dtype=wp.float64),
    ctl: wp.array(dtype=wp.int32),
    tol: wp.float64,
    max_iter: int,
    count: wp.float64,
    null_space: int,
):
    """CGSolver.solve of one system with a multigrid preconditioner whose whole V-cycle runs in one block
    (``levels``, kernels/vcycle_tail.py), phase by phase in one thread block. ``null_space``: the all-Neumann
    problem (b projected, the directions kept mean-free, the mean of x removed at the end)."""
    _blk, lane = wp.tid()
    nt = wp.block_dim()
    bar = wp.tile_zeros(shape=1, dtype=wp.float64, storage="shared")
    n = s0.x.shape[0] * s0.nb
    if null_space != 0:
        _remove_mean(s0.b, s0.nb, acc, count, lane, nt, bar)
    if lane == 0:
        clear_acc(acc, 0, 5)
    block_barrier(bar)
    # initial_residual: r = b - A x, acc[RR] += r . r, acc[BB] += b . b
    srr = wp.float64(0.0)
    sbb = wp.float64(0.0)
    for tid in range(lane, n, nt):
        srr += residual_rows(s0.x, s0.b, s0.sx, s0.sy, s0.ab, s0.nb, s0.r, tid)
        sbb += dot_rows(s0.b, s0.b, s0.nb, tid)
    _add(acc, 2, srr)
    _add(acc, 3, sbb)
    block_barrier(bar)
    # z = M^-1 r with acc[RZ_NEW] += r . z (mean-free: and the sums), then the first direction
    vcycle_levels(levels, smoothing, zero_coarse, inverse, direct, coarse_sweeps, acc, 1, null_space, lane, nt, bar)
    for tid in range(lane, n, nt):
        if null_space != 0:
            cg_first_direction_mean_free_rows(s0.p, s0.z, acc, count, s0.nb, tid)
        else:
            copy_rows(s0.z, s0.p, s0.nb, tid)
    block_barrier(bar)
    if lane == 0:
        cg_begin_control(acc, ctl, tol, max_iter, count, null_space)
    block_barrier(bar)
    while ctl[0] != 0:
        spq = wp.float64(0.0)
        for tid in range(lane, n, nt):
            spq += apply_rows(s0.p, s0.sx, s0.sy, s0.ab, s0.nb, s0.q, tid)
        _add(acc, 1, spq)
        block_barrier(bar)
        srr = wp.float64(0.0)
        for tid in range(lane, n, nt):
            srr += cg_step_rows(s0.x, s0.r, s0.p, s0.q, acc, s0.nb, tid)
        _add(acc, 2, srr)
        block_barrier(bar)
        vcycle_levels(levels, smoothing, zero_coarse, inverse, direct, coarse_sweeps, acc, 1, null_space, lane, nt,
                      bar)
        for tid in range(lane, n, nt):
            if null_space != 0:
                cg_direction_mean_free_rows(s0.p, s0.z, acc, count, s0.nb, tid)
            else:
                cg_direction_rows(s0.p, s0.z, acc, s0.nb, tid)
        block_barrier(bar)
        if lane == 0:
            cg_end_control(acc, ctl, tol, max_iter, count, null_space)
        block_barrier(bar)
    if lane == 0:
        cg_finish_control(acc, ctl)
    block_barrier(bar)
    if null_space != 0:
        _remove_mean(s0.x, s0.nb, acc, count, lane, nt, bar)


from ._generic import FLOAT_TYPES  # noqa: E402

for _dtype in FLOAT_TYPES:  # both precisions at import: the module compiles once (kernels/_generic.py)
    wp.overload(pcg_jacobi_pair, {"s0": SYSTEM_TYPES[_dtype], "s1": SYSTEM_TYPES[_dtype]})
    wp.overload(mgpcg, {"s0": SYSTEM_TYPES[_dtype], "levels": wp.array(dtype=TAIL_TYPES[_dtype]),
                        "inverse": wp.array2d(dtype=_dtype)})
