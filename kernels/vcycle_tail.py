"""The coarse end of a multigrid V-cycle in one launch (host side: rcfdem_warp/linsolve.py Multigrid).

Why: below a few thousand cells a level's sweeps, residual and transfers are each a launch whose
arithmetic costs less than the launch (~3-5 us of a CUDA graph). One thread block runs every level
from the first of its levels down to the coarsest solve and back up, with a block barrier between the phases, the
same row functions in the same order as the level-by-level cycle (kernels/linalg.py): on the CPU,
where the block is one thread, the result is the level-by-level cycle's bit for bit.

A level is a ``TAIL_TYPES[dtype]`` struct (one per precision of the unknowns): its arrays, stencils,
threads per row ``nb`` of the block's row layout, whether it fuses the residual with the restriction
(``fused``, as Multigrid._fused), and its transfers to the next coarser level; the tail takes an array
of them, the last one the coarsest (solved by its dense inverse or by Gauss-Seidel sweeps in one thread).
"""

from typing import Any

import warp as wp

from .linalg import (
    STENCIL_TYPES,
    add_dot_and_sums,
    block_barrier,
    coarse_solve_cells,
    prolong_add_rows,
    prolong_sweep_rows,
    rbgs_first_sweep_rows,
    rbgs_first_two_sweeps_rows,
    rbgs_sweep_dot_rows,
    rbgs_sweep_rows,
    residual_restrict_rows,
    residual_rows,
    restrict_residual_rows,
)

wp.set_module_options({"enable_backward": False})

TAIL_BLOCK = wp.constant(1024)  # threads of the block on CUDA (the CPU runs one)


def _tail_level_struct(dtype, stencil):
    """The TailLevel struct for unknowns of ``dtype`` (the stencils in that precision: STENCIL_TYPES)."""

    class TailLevel:
        x: wp.array2d(dtype=dtype)
        b: wp.array2d(dtype=dtype)
        r: wp.array2d(dtype=dtype)  # the residual of an unfused level
        sx: stencil
        sy: stencil
        ab: wp.array(dtype=wp.float64)
        nb: int
        fused: int
        kx: wp.array2d(dtype=wp.int32)  # restriction to the next level
        wx: wp.array2d(dtype=dtype)
        ky: wp.array2d(dtype=wp.int32)
        wy: wp.array2d(dtype=dtype)
        pxa: wp.array(dtype=wp.int32)  # prolongation from the next level
        pxb: wp.array(dtype=wp.int32)
        pxw: wp.array(dtype=dtype)
        pya: wp.array(dtype=wp.int32)
        pyb: wp.array(dtype=wp.int32)
        pyw: wp.array(dtype=dtype)

    return wp.struct(TailLevel)


TAIL_TYPES = {dtype: _tail_level_struct(dtype, stencil) for dtype, stencil in STENCIL_TYPES.items()}


@wp.func
def _sweep(lv: Any, color: int, lane: int, nt: int, bar: Any):
    for tid in range(lane, lv.x.shape[0] * lv.nb, nt):
        rbgs_sweep_rows(lv.x, lv.b, lv.sx, lv.sy, lv.ab, color, lv.nb, tid)
    block_barrier(bar)


@wp.func
def _down(fine: Any, coarse: Any, smoothing: int, zero_coarse: int, lane: int, nt: int, bar: Any):
    """Multigrid.pre_smooth on ``fine`` from x = 0, then its residual restricted to ``coarse``."""
    n = fine.x.shape[0] * fine.nb
    if fine.fused != 0:
        for tid in range(lane, n, nt):
            rbgs_first_two_sweeps_rows(fine.x, fine.b, fine.sx, fine.sy, fine.ab, fine.nb, tid)
        block_barrier(bar)
    else:
        for tid in range(lane, n, nt):
            rbgs_first_sweep_rows(fine.x, fine.b, fine.sx, fine.sy, fine.ab, fine.nb, tid)
        block_barrier(bar)
        _sweep(fine, 1, lane, nt, bar)
    for _s in range(smoothing - 1):
        _sweep(fine, 0, lane, nt, bar)
        _sweep(fine, 1, lane, nt, bar)
    nc = coarse.x.shape[0] * coarse.nb
    if fine.fused != 0:
        for tid in range(lane, nc, nt):
            residual_restrict_rows(fine.x, fine.b, fine.sx, fine.sy, fine.ab, fine.kx, fine.wx, fine.ky, fine.wy,
                                   coarse.nb, coarse.b, coarse.x, zero_coarse, tid)
    else:
        for tid in range(lane, n, nt):
            residual_rows(fine.x, fine.b, fine.sx, fine.sy, fine.ab, fine.nb, fine.r, tid)
        block_barrier(bar)
        for tid in range(lane, nc, nt):
            restrict_residual_rows(fine.r, fine.kx, fine.wx, fine.ky, fine.wy, coarse.nb, coarse.b, coarse.x,
                                   zero_coarse, tid)
    block_barrier(bar)


@wp.func
def _up(fine: Any, coarse: Any, smoothing: int, lane: int, nt: int, bar: Any):
    """Multigrid.correct_and_smooth on ``fine`` from the solution on ``coarse``."""
    _correct(fine, coarse, lane, nt, bar)
    for s in range(smoothing):
        if s > 0:
            _sweep(fine, 1, lane, nt, bar)
        _sweep(fine, 0, lane, nt, bar)


@wp.func
def _up_finest(fine: Any, coarse: Any, smoothing: int, acc: wp.array(dtype=wp.float64), sums: int, lane: int,
               nt: int, bar: Any):
    """_up on the finest level, whose last sweep adds r . z (and with ``sums`` the sums of z and r) to acc,
    as rbgs_sweep_dot: each thread's shares over its rows, then one block sum."""
    _correct(fine, coarse, lane, nt, bar)
    for s in range(smoothing - 1):
        if s > 0:
            _sweep(fine, 1, lane, nt, bar)
        _sweep(fine, 0, lane, nt, bar)
    if smoothing > 1:
        _sweep(fine, 1, lane, nt, bar)
    rz = wp.float64(0.0)
    sz = wp.float64(0.0)
    sr = wp.float64(0.0)
    for tid in range(lane, fine.x.shape[0] * fine.nb, nt):
        a, c, d = rbgs_sweep_dot_rows(fine.x, fine.b, fine.sx, fine.sy, fine.ab, 0, fine.nb, tid)
        rz += a
        sz += c
        sr += d
    add_dot_and_sums(acc, rz, sz, sr, sums)


@wp.func
def _correct(fine: Any, coarse: Any, lane: int, nt: int, bar: Any):
    """x += P xc on ``fine`` and its first (black) sweep: fused in one pass or one after the other."""
    n = fine.x.shape[0] * fine.nb
    if fine.fused != 0:
        for tid in range(lane, n, nt):
            prolong_sweep_rows(fine.x, fine.b, fine.sx, fine.sy, fine.ab, 1, coarse.x, fine.pxa, fine.pxb, fine.pxw,
                               fine.pya, fine.pyb, fine.pyw, fine.nb, tid)
        block_barrier(bar)
    else:
        for tid in range(lane, n, nt):
            prolong_add_rows(coarse.x, fine.pxa, fine.pxb, fine.pxw, fine.pya, fine.pyb, fine.pyw, fine.nb, fine.x, tid)
        block_barrier(bar)
        _sweep(fine, 1, lane, nt, bar)


@wp.func
def _coarsest(lv: Any, inverse: wp.array2d(dtype=Any), direct: int, sweeps: int, lane: int, nt: int, bar: Any):
    """The coarsest level: x = inverse b (a thread per row, float64 sums in the cells' row-major order, as
    dense_coarse_solve on one thread) or, without an inverse, Gauss-Seidel sweeps in one thread."""
    nj = lv.x.shape[1]
    n = lv.x.shape[0] * nj
    if direct != 0:
        for k in range(lane, n, nt):
            s = wp.float64(0.0)
            for m in range(n):
                mi = m // nj
                s += wp.float64(inverse[k, m]) * wp.float64(lv.b[mi, m - mi * nj])
            ki = k // nj
            lv.x[ki, k - ki * nj] = lv.x.dtype(s)
    elif lane == 0:
        coarse_solve_cells(lv.x, lv.b, lv.sx, lv.sy, lv.ab, sweeps)
    block_barrier(bar)


@wp.func
def vcycle_levels(
    levels: wp.array(dtype=Any),
    smoothing: int,
    zero_coarse: int,
    inverse: wp.array2d(dtype=Any),
    direct: int,
    coarse_sweeps: int,
    acc: wp.array(dtype=wp.float64),
    finest: int,
    sums: int,
    lane: int,
    nt: int,
    bar: Any,
):
    """vcycle_tail's work by the calling thread block, ending on a barrier (kernels/block_cg.py runs it
    inside a whole solve)."""
    smoothed = levels.shape[0] - 1
    for k in range(smoothed):
        _down(levels[k], levels[k + 1], smoothing, zero_coarse, lane, nt, bar)
    _coarsest(levels[smoothed], inverse, direct, coarse_sweeps, lane, nt, bar)
    for m in range(smoothed):
        k = smoothed - 1 - m
        if k == 0 and finest != 0:
            _up_finest(levels[0], levels[1], smoothing, acc, sums, lane, nt, bar)
        else:
            _up(levels[k], levels[k + 1], smoothing, lane, nt, bar)
    block_barrier(bar)


@wp.kernel(launch_bounds=TAIL_BLOCK)  # caps the registers so that a block of TAIL_BLOCK threads can launch
def vcycle_tail(
    levels: wp.array(dtype=Any),
    smoothing: int,
    zero_coarse: int,
    inverse: wp.array2d(dtype=Any),
    direct: int,
    coarse_sweeps: int,
    acc: wp.array(dtype=wp.float64),
    finest: int,
    sums: int,
):
    """z on ``levels[0]`` = the V-cycle of its b over all ``levels`` (the last one the coarsest), in one
    thread block. ``direct``: solve the coarsest level by its dense ``inverse`` (else ``coarse_sweeps``
    sweeps). ``finest``: levels[0] is the finest level, z and r of the cycle, and its last sweep adds
    r . z (and with ``sums`` the sums of z and r) to acc, as Multigrid.post_smooth."""
    _blk, lane = wp.tid()
    bar = wp.tile_zeros(shape=1, dtype=wp.float64, storage="shared")
    vcycle_levels(levels, smoothing, zero_coarse, inverse, direct, coarse_sweeps, acc, finest, sums, lane,
                  wp.block_dim(), bar)


from ._generic import FLOAT_TYPES  # noqa: E402

for _dtype in FLOAT_TYPES:  # both precisions at import: the module compiles once (kernels/_generic.py)
    wp.overload(vcycle_tail, {"levels": wp.array(dtype=TAIL_TYPES[_dtype]), "inverse": wp.array2d(dtype=_dtype)})
