"""Memory-level parallelism of the momentum solve's CG kernels (diagnostic for the fluid step's
bandwidth on GPUs, docs/benchmarks.md): the current row kernels of kernels/linalg.py against variants
that issue the loads of two or four columns before any store, with and without their reductions.

In the current kernels each loop iteration's loads wait for the previous iteration's stores (the
compiler cannot reorder them: the arrays might alias), so a thread has only one column's loads in
flight. The variants keep the same layout and traffic.

    python benchmarks/bench_cg_kernels.py --device cuda --n 2048
"""

from __future__ import annotations

import argparse

import warp as wp

from rcfdem_warp.kernels import linalg as K
from rcfdem_warp.kernels.linalg import Stencil1D, neighbours_y, row_apply, row_constants, row_diag, row_range

wp.set_module_options({"enable_backward": False, "cuda_max_registers": 64})
F = wp.float32
F64 = wp.float64


@wp.func
def inv_diag(sy: Stencil1D, alpha: F64, bw: F64, aw: F64, dgx: F64, j: int):
    d = row_diag(sy, alpha, bw, aw, dgx, j)
    v = F64(0.0)
    if d > F64(0.0):
        v = F64(1.0) / d
    return v


@wp.func
def step_alpha(acc: wp.array(dtype=F64)):
    a64 = F64(0.0)
    if acc[1] != F64(0.0):
        a64 = acc[0] / acc[1]
    return F(a64)


@wp.kernel
def cg_step_jacobi_pair(x: wp.array2d(dtype=F), r: wp.array2d(dtype=F), p: wp.array2d(dtype=F),
                        q: wp.array2d(dtype=F), sx: Stencil1D, sy: Stencil1D, ab: wp.array(dtype=F64),
                        acc: wp.array(dtype=F64), nb: int, z: wp.array2d(dtype=F), reduce: int):
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    srr = F64(0.0)
    srz = F64(0.0)
    if i < x.shape[0]:
        a = step_alpha(acc)
        alpha = ab[0]
        bw = ab[1] * sx.w[i]
        aw = alpha * sx.w[i]
        dgx = sx.dg[i]
        for j in range(j0, j1, 2 * js):
            jb = j + js
            ok = jb < j1
            jc = j
            if ok:
                jc = jb
            xa = x[i, j]
            xb = x[i, jc]
            pa = p[i, j]
            pb = p[i, jc]
            ra = r[i, j] - a * q[i, j]
            rb = r[i, jc] - a * q[i, jc]
            za = F64(ra) * inv_diag(sy, alpha, bw, aw, dgx, j)
            zb = F64(rb) * inv_diag(sy, alpha, bw, aw, dgx, jc)
            x[i, j] = xa + a * pa
            r[i, j] = ra
            z[i, j] = F(za)
            srr += F64(ra) * F64(ra)
            srz += F64(ra) * za
            if ok:
                x[i, jb] = xb + a * pb
                r[i, jb] = rb
                z[i, jb] = F(zb)
                srr += F64(rb) * F64(rb)
                srz += F64(rb) * zb
    if reduce != 0:
        wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srr)), offset=2)
        wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srz)), offset=4)


@wp.kernel
def cg_step_jacobi_quad(x: wp.array2d(dtype=F), r: wp.array2d(dtype=F), p: wp.array2d(dtype=F),
                        q: wp.array2d(dtype=F), sx: Stencil1D, sy: Stencil1D, ab: wp.array(dtype=F64),
                        acc: wp.array(dtype=F64), nb: int, z: wp.array2d(dtype=F), reduce: int):
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    srr = F64(0.0)
    srz = F64(0.0)
    if i < x.shape[0]:
        a = step_alpha(acc)
        alpha = ab[0]
        bw = ab[1] * sx.w[i]
        aw = alpha * sx.w[i]
        dgx = sx.dg[i]
        for j in range(j0, j1, 4 * js):
            jj = wp.vec4i(j, j + js, j + 2 * js, j + 3 * js)
            jc = wp.vec4i(j, j, j, j)
            xv = wp.vec4f()
            pv = wp.vec4f()
            rv = wp.vec4f()
            for k in range(4):
                if jj[k] < j1:
                    jc[k] = jj[k]
            for k in range(4):
                xv[k] = x[i, jc[k]]
                pv[k] = p[i, jc[k]]
                rv[k] = r[i, jc[k]] - a * q[i, jc[k]]
            for k in range(4):
                if jj[k] < j1:
                    zk = F64(rv[k]) * inv_diag(sy, alpha, bw, aw, dgx, jj[k])
                    x[i, jj[k]] = xv[k] + a * pv[k]
                    r[i, jj[k]] = rv[k]
                    z[i, jj[k]] = F(zk)
                    srr += F64(rv[k]) * F64(rv[k])
                    srz += F64(rv[k]) * zk
    if reduce != 0:
        wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srr)), offset=2)
        wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(srz)), offset=4)


@wp.kernel
def cg_step_jacobi_noreduce(x: wp.array2d(dtype=F), r: wp.array2d(dtype=F), p: wp.array2d(dtype=F),
                            q: wp.array2d(dtype=F), sx: Stencil1D, sy: Stencil1D, ab: wp.array(dtype=F64),
                            acc: wp.array(dtype=F64), nb: int, z: wp.array2d(dtype=F)):
    """The current kernel's loop without its two reductions."""
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    if i < x.shape[0]:
        a = step_alpha(acc)
        alpha = ab[0]
        bw = ab[1] * sx.w[i]
        aw = alpha * sx.w[i]
        dgx = sx.dg[i]
        for j in range(j0, j1, js):
            x[i, j] = x[i, j] + a * p[i, j]
            rn = r[i, j] - a * q[i, j]
            r[i, j] = rn
            z[i, j] = F(F64(rn) * inv_diag(sy, alpha, bw, aw, dgx, j))


@wp.kernel
def apply_operator_pair(x: wp.array2d(dtype=F), sx: Stencil1D, sy: Stencil1D, ab: wp.array(dtype=F64), nb: int,
                        y: wp.array2d(dtype=F), acc: wp.array(dtype=F64), slot: int, reduce: int):
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    s = F64(0.0)
    if i < x.shape[0]:
        alpha, bw, aw, dgx, cmx, cpx, im, ip = row_constants(sx, ab, i)
        for j in range(j0, j1, 2 * js):
            jb = j + js
            ok = jb < j1
            jc = j
            if ok:
                jc = jb
            va = row_apply(x, sy, alpha, bw, aw, dgx, cmx, cpx, im, ip, i, j)
            vb = row_apply(x, sy, alpha, bw, aw, dgx, cmx, cpx, im, ip, i, jc)
            xa = F64(x[i, j])
            xb = F64(x[i, jc])
            y[i, j] = F(va)
            s += va * xa
            if ok:
                y[i, jb] = F(vb)
                s += vb * xb
    if reduce != 0:
        wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.kernel
def cg_direction_pair(p: wp.array2d(dtype=F), z: wp.array2d(dtype=F), acc: wp.array(dtype=F64), nb: int):
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, p.shape[1])
    if i < p.shape[0]:
        b64 = F64(0.0)
        if acc[0] != F64(0.0):
            b64 = acc[4] / acc[0]
        b = F(b64)
        for j in range(j0, j1, 2 * js):
            jb = j + js
            ok = jb < j1
            jc = j
            if ok:
                jc = jb
            va = z[i, j] + b * p[i, j]
            vb = z[i, jc] + b * p[i, jc]
            p[i, j] = va
            if ok:
                p[i, jb] = vb


@wp.kernel
def copy_flat(x: wp.array2d(dtype=F), y: wp.array2d(dtype=F)):
    i, j = wp.tid()
    y[i, j] = x[i, j]


def main():
    from rcfdem_warp.launch import Launcher
    from rcfdem_warp.scenes.fluid import lid_driven_cavity
    from rcfdem_warp.steppers import FluidStepper

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--n", type=int, default=2048)
    ap.add_argument("--reps", type=int, default=40)
    ap.add_argument("--chunks", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--blocks", type=int, nargs="+", default=[256], help="threads per block")
    a = ap.parse_args()
    dev = wp.get_device(a.device)
    st = FluidStepper(lid_driven_cavity(re=100, n=a.n), dev)
    op = st.fluid.op_u
    op.ab.assign(wp.array([0.5 * 0.01 * 0.5 / a.n, 1.0], dtype=F64, device=dev))
    shape = op.shape
    arrs = {k: wp.full(shape, v, dtype=F, device=dev) for k, v in
            (("x", 0.5), ("r", 1.0), ("p", 0.25), ("q", 0.125), ("z", 0.0))}
    acc = wp.zeros(8, dtype=F64, device=dev)
    acc.assign(wp.array([1e-3, 1.0, 0, 0, 0, 0, 0, 0], dtype=F64, device=dev))  # small alpha: values stay bounded
    x, r, p, q, z = (arrs[k] for k in "xrpqz")
    sx, sy, ab = op.sx, op.sy, op.ab
    mb = shape[0] * shape[1] * 4 / 1e6
    cases = [  # name, kernel, inputs (NB for the threads per row), arrays moved
        ("copy (row layout)", K.copy2d, [x, z, "NB"], 2),
        ("cg_step_jacobi", K.cg_step_jacobi, [x, r, p, q, sx, sy, ab, acc, "NB", z], 7),
        ("cg_step_jacobi, no reductions", cg_step_jacobi_noreduce, [x, r, p, q, sx, sy, ab, acc, "NB", z], 7),
        ("cg_step_jacobi pair", cg_step_jacobi_pair, [x, r, p, q, sx, sy, ab, acc, "NB", z, 1], 7),
        ("cg_step_jacobi pair, no reductions", cg_step_jacobi_pair, [x, r, p, q, sx, sy, ab, acc, "NB", z, 0], 7),
        ("cg_step_jacobi quad", cg_step_jacobi_quad, [x, r, p, q, sx, sy, ab, acc, "NB", z, 1], 7),
        ("apply_operator", K.apply_operator, [p, sx, sy, ab, "NB", q, acc, 1], 2),
        ("apply_operator pair", apply_operator_pair, [p, sx, sy, ab, "NB", q, acc, 1, 1], 2),
        ("apply_operator pair, no reduction", apply_operator_pair, [p, sx, sy, ab, "NB", q, acc, 1, 0], 2),
        ("cg_direction", K.cg_direction, [p, z, acc, "NB"], 3),
        ("cg_direction pair", cg_direction_pair, [p, z, acc, "NB"], 3),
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
            args = [nb if v == "NB" else v for v in inputs]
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


def time_graph(graph, dev, reps: int) -> float:
    """Microseconds per launch of a graph of ``reps`` launches (best of three replays)."""
    import time

    best = float("inf")
    for _ in range(3):
        wp.synchronize_device(dev)
        t0 = time.perf_counter()
        wp.capture_launch(graph)
        wp.synchronize_device(dev)
        best = min(best, time.perf_counter() - t0)
    return best / reps * 1e6


if __name__ == "__main__":
    main()
