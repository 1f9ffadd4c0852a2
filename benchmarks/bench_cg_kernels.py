"""The solver row kernels against their session-4 forms (diagnostic for the fluid step's bandwidth on
GPUs, docs/benchmarks.md), each timed alone on an N x N float32 array in the "rows" layout.

The session-4 forms, kept here as the reference, computed in float64 on float32 data and took one
column per loop step. The current kernels (kernels/linalg.py) compute in the unknowns' precision and
issue the loads of two columns before any store (the compiler cannot move a step's loads above the
previous step's stores, since the arrays might alias).

The last rows time an experiment, `apply_operator_walk`. Each thread walks down one column, so that
rows i - 1 and i + 1 are not fetched again from L2 for every row. It is checked against
`apply_operator` (the max difference is printed), and it is not used by the solvers.

    python benchmarks/bench_cg_kernels.py --device cuda --n 2048
"""

from __future__ import annotations

import argparse
import time

import warp as wp

from rcfdem_warp.kernels import linalg as K
from rcfdem_warp.kernels.linalg import Stencil1D, Stencil1D32, neighbours_y, row_range

wp.set_module_options({"enable_backward": False, "cuda_max_registers": 64})
F = wp.float32
F64 = wp.float64


# ---- the session-4 forms: float64 arithmetic, one column per loop step -----------------------------
@wp.func
def row_apply_f64(x: wp.array2d(dtype=F), sy: Stencil1D, alpha: F64, bw: F64, aw: F64, dgx: F64, cmx: F64,
                  cpx: F64, im: int, ip: int, i: int, j: int):
    jm, jp = neighbours_y(sy, j, x.shape[1])
    xc = F64(x[i, j])
    wyj = sy.w[j]
    lap_x = dgx * xc - cmx * F64(x[im, j]) - cpx * F64(x[ip, j])
    lap_y = sy.dg[j] * xc - sy.cm[j] * F64(x[i, jm]) - sy.cp[j] * F64(x[i, jp])
    return bw * wyj * xc + alpha * wyj * lap_x + aw * lap_y


@wp.func
def row_diag_f64(sy: Stencil1D, alpha: F64, bw: F64, aw: F64, dgx: F64, j: int):
    return bw * sy.w[j] + alpha * sy.w[j] * dgx + aw * sy.dg[j]


@wp.kernel
def apply_operator_f64(x: wp.array2d(dtype=F), sx: Stencil1D, sy: Stencil1D, ab: wp.array(dtype=F64), nb: int,
                       y: wp.array2d(dtype=F), acc: wp.array(dtype=F64), slot: int):
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    s = F64(0.0)
    if i < x.shape[0]:
        alpha = ab[0]
        for j in range(j0, j1, js):
            val = row_apply_f64(x, sy, alpha, ab[1] * sx.w[i], alpha * sx.w[i], sx.dg[i], sx.cm[i], sx.cp[i],
                                sx.im[i], sx.ip[i], i, j)
            y[i, j] = F(val)
            s += val * F64(x[i, j])
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.kernel
def cg_step_jacobi_f64(x: wp.array2d(dtype=F), r: wp.array2d(dtype=F), p: wp.array2d(dtype=F),
                       q: wp.array2d(dtype=F), sx: Stencil1D, sy: Stencil1D, ab: wp.array(dtype=F64),
                       acc: wp.array(dtype=F64), nb: int, z: wp.array2d(dtype=F)):
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    srr = F64(0.0)
    srz = F64(0.0)
    if i < x.shape[0]:
        a = F(acc[0] / acc[1])
        alpha = ab[0]
        bw = ab[1] * sx.w[i]
        aw = alpha * sx.w[i]
        dgx = sx.dg[i]
        for j in range(j0, j1, js):
            x[i, j] = x[i, j] + a * p[i, j]
            rn = r[i, j] - a * q[i, j]
            r[i, j] = rn
            r64 = F64(rn)
            d = row_diag_f64(sy, alpha, bw, aw, dgx, j)
            zv = F64(0.0)
            if d > F64(0.0):
                zv = r64 / d
            z[i, j] = F(zv)
            srr += r64 * r64
            srz += r64 * zv
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srr)), offset=2)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srz)), offset=4)


@wp.kernel
def cg_direction_one(p: wp.array2d(dtype=F), z: wp.array2d(dtype=F), acc: wp.array(dtype=F64), nb: int):
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, p.shape[1])
    if i < p.shape[0]:
        b = F(acc[4] / acc[0])
        for j in range(j0, j1, js):
            p[i, j] = z[i, j] + b * p[i, j]


@wp.kernel
def rbgs_sweep_f64(x: wp.array2d(dtype=F), b: wp.array2d(dtype=F), sx: Stencil1D, sy: Stencil1D,
                   ab: wp.array(dtype=F64), color: int, nb: int):
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    if i < x.shape[0]:
        alpha = ab[0]
        bw = ab[1] * sx.w[i]
        aw = alpha * sx.w[i]
        dgx = sx.dg[i]
        nj = x.shape[1]
        for j in range((i + color) % 2 + 2 * j0, j1, 2 * js):
            d = row_diag_f64(sy, alpha, bw, aw, dgx, j)
            if d > F64(0.0):
                jm, jp = neighbours_y(sy, j, nj)
                off = alpha * sy.w[j] * (sx.cm[i] * F64(x[sx.im[i], j]) + sx.cp[i] * F64(x[sx.ip[i], j])) + aw * (
                    sy.cm[j] * F64(x[i, jm]) + sy.cp[j] * F64(x[i, jp]))
                x[i, j] = F((F64(b[i, j]) + off) / d)


# ---- an experiment: a column walk (one thread takes one column over `rows` consecutive rows) ---------
# The row layout's 256-thread block with 8 columns per thread covers exactly one row of a 2048² array,
# so every block reads rows i - 1 and i + 1 again from L2. Walking down a column keeps x(i - 1), x(i),
# x(i + 1) in registers: each row is read once, and the column's stencil coefficients are loaded once.
@wp.kernel
def apply_operator_walk(x: wp.array2d(dtype=F), sx: Stencil1D32, sy: Stencil1D32, ab: wp.array(dtype=F64),
                        rows: int, width: int, y: wp.array2d(dtype=F), acc: wp.array(dtype=F64), slot: int):
    """y = A x and acc[slot] += x . y, as K.apply_operator; thread (strip, j) walks rows strip * rows + ...
    of column j (width: the column count rounded up to a warp)."""
    tid = wp.tid()
    strip = tid // width
    j = tid - strip * width
    ni = x.shape[0]
    nj = x.shape[1]
    i0 = strip * rows
    s = F64(0.0)
    if j < nj and i0 < ni:
        jm, jp = neighbours_y(sy, j, nj)
        wyj = sy.w[j]
        cmy = sy.cm[j]
        cpy = sy.cp[j]
        exy = sy.ex[j]
        i1 = wp.min(i0 + rows, ni)
        xc = x[i0, j]
        xprev = xc  # x at row i - 1 once i > i0
        for i in range(i0, i1):
            alpha, bw, aw, dgx, exx, cmx, cpx, im, ip = K.row_constants(sx, ab, i)
            xm = xprev
            if i == i0 or im != i - 1:
                xm = x[im, j]
            xp = x[ip, j]
            v = K.operator_value(xc, xm, xp, x[i, jm], x[i, jp], wyj, cmy, cpy, exy, alpha, bw, aw, exx, cmx, cpx)
            y[i, j] = v
            s += F64(v * xc)
            xprev = xc
            if ip == i + 1:
                xc = xp
            elif i + 1 < i1:
                xc = x[i + 1, j]
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


def walk_cases(dev, op, q, acc, mb, reps, block):
    """Time apply_operator_walk for several strip heights, after checking it against apply_operator."""
    from rcfdem_warp.launch import Launcher

    import numpy as np

    shape = op.shape
    p = wp.array(np.random.default_rng(1).uniform(-1.0, 1.0, shape).astype(np.float32), device=dev)
    ref = wp.zeros(shape, dtype=F, device=dev)
    L = Launcher(dev)
    dim, nb = L.rows(*shape)
    wp.launch(K.apply_operator, dim=dim, inputs=[p, op.sx, op.sy, op.ab, nb, ref, acc, 7], device=dev,
              block_dim=L.block_dim)
    width = (shape[1] + 31) // 32 * 32
    for rows in (4, 8, 16, 32):
        strips = (shape[0] + rows - 1) // rows
        dim = (strips * width + block - 1) // block * block
        args = [p, op.sx, op.sy, op.ab, rows, width, q, acc, 7]
        q.zero_()
        wp.launch(apply_operator_walk, dim=dim, inputs=args, device=dev, block_dim=block)
        err = float(abs(q.numpy() - ref.numpy()).max())
        with wp.ScopedCapture(device=dev) as cap:
            for _ in range(reps):
                wp.launch(apply_operator_walk, dim=dim, inputs=args, device=dev, block_dim=block)
        us = time_graph(cap.graph, dev, reps)
        print(f"| apply_operator, column walk of {rows} rows (max diff {err:.1e}) | 1 | {block} | {us:.1f} | "
              f"{2 * mb / us * 1e3:.0f} |", flush=True)


@wp.kernel
def copy_flat(x: wp.array2d(dtype=F), y: wp.array2d(dtype=F)):
    i, j = wp.tid()
    y[i, j] = x[i, j]


def time_graph(graph, dev, reps: int) -> float:
    """Microseconds per launch of a graph of ``reps`` launches (best of three replays)."""
    best = float("inf")
    for _ in range(3):
        wp.synchronize_device(dev)
        t0 = time.perf_counter()
        wp.capture_launch(graph)
        wp.synchronize_device(dev)
        best = min(best, time.perf_counter() - t0)
    return best / reps * 1e6


def main():
    from rcfdem_warp.launch import Launcher
    from rcfdem_warp.linsolve import Operator2D
    from rcfdem_warp.scenes.fluid import lid_driven_cavity
    from rcfdem_warp.steppers import FluidStepper

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--n", type=int, default=2048)
    ap.add_argument("--reps", type=int, default=40)
    ap.add_argument("--chunks", type=int, nargs="+", default=[4, 8, 16])
    ap.add_argument("--blocks", type=int, nargs="+", default=[256], help="threads per block")
    a = ap.parse_args()
    dev = wp.get_device(a.device)
    fl = FluidStepper(lid_driven_cavity(re=100, n=a.n), dev).fluid
    op = Operator2D(fl.su_x, fl.su_y, 0.5 * 0.01 * 0.5 / a.n, 1.0, dev, F)  # the cavity's momentum operator
    shape = op.shape
    arrs = {k: wp.full(shape, v, dtype=F, device=dev) for k, v in
            (("x", 0.5), ("r", 1.0), ("p", 0.25), ("q", 0.125), ("z", 0.0))}
    acc = wp.array([1e-3, 1.0, 0, 0, 1.0, 0, 0, 0], dtype=F64, device=dev)  # small steps: values stay bounded
    x, r, p, q, z = (arrs[k] for k in "xrpqz")
    s32, s64 = (op.sx, op.sy), (op.sx64, op.sy64)
    mb = shape[0] * shape[1] * 4 / 1e6
    cases = [  # name, kernel, inputs ("NB": threads per row), arrays moved
        ("copy (row layout)", K.copy2d, [x, z, "NB"], 2),
        ("cg_step_jacobi", K.cg_step_jacobi, [x, r, p, q, *s32, op.ab, "NB", z, acc], 7),
        ("cg_step_jacobi, session 4", cg_step_jacobi_f64, [x, r, p, q, *s64, op.ab, acc, "NB", z], 7),
        ("apply_operator", K.apply_operator, [p, *s32, op.ab, "NB", q, acc, 1], 2),
        ("apply_operator, session 4", apply_operator_f64, [p, *s64, op.ab, "NB", q, acc, 1], 2),
        ("cg_direction", K.cg_direction, [p, z, "NB", acc], 3),
        ("cg_direction, session 4", cg_direction_one, [p, z, acc, "NB"], 3),
        ("rbgs_sweep (one colour)", K.rbgs_sweep, [x, r, *s32, op.ab, 0, "NB"], 2),
        ("rbgs_sweep, session 4", rbgs_sweep_f64, [x, r, *s64, op.ab, 0, "NB"], 2),
    ]
    print(f"device {dev} ({dev.name}), {shape[0]}x{shape[1]} float32 ({mb:.1f} MB per array)")
    print("| kernel | columns/thread | threads/block | us/launch | GB/s |")
    print("|---|---:|---:|---:|---:|")
    wp.launch(copy_flat, dim=shape, inputs=[x, z], device=dev)
    with wp.ScopedCapture(device=dev) as cap:
        for _ in range(a.reps):
            wp.launch(copy_flat, dim=shape, inputs=[x, z], device=dev)
    us = time_graph(cap.graph, dev, a.reps)
    print(f"| copy (one cell per thread, 2D launch) | 1 | 256 | {us:.1f} | {2 * mb / us * 1e3:.0f} |", flush=True)
    for chunk, block in [(c, b) for b in a.blocks for c in a.chunks]:
        L = Launcher(dev, chunk=chunk, block_dim=block)
        dim, nb = L.rows(*shape)
        for name, kern, inputs, arrays in cases:
            args = [nb if isinstance(v, str) else v for v in inputs]
            try:
                wp.launch(kern, dim=dim, inputs=args, device=dev, block_dim=L.block_dim)
                with wp.ScopedCapture(device=dev) as cap:
                    for _ in range(a.reps):
                        wp.launch(kern, dim=dim, inputs=args, device=dev, block_dim=L.block_dim)
                us = time_graph(cap.graph, dev, a.reps)
            except Exception as e:  # a variant that fails to compile or launch: report, go on
                print(f"| {name} | {chunk} | {block} | ERROR {type(e).__name__}: {e} | |", flush=True)
                continue
            print(f"| {name} | {chunk} | {block} | {us:.1f} | {arrays * mb / us * 1e3:.0f} |", flush=True)
    for block in a.blocks:
        walk_cases(dev, op, arrs["q"], acc, mb, a.reps, block)


if __name__ == "__main__":
    main()
