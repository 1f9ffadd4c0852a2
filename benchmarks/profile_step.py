"""Where a step's time goes: graph-replayed ms/step and, for one eager step, the GPU time and launch
count of every kernel (Warp's CUDA activity timing; on the CPU only the ms/step).

    python benchmarks/profile_step.py --device cuda cavity:2048 cylinder:20 cylinder:20:point cylinder:20:thomas

Launches per step are counted on any device (they do not depend on it, except the line smoother's
tridiagonal solver); the per-kernel GPU times need CUDA.

A case is ``cavity:N[:VARIANTS]`` (lid-driven cavity, N² cells) or ``cylinder:RES[:VARIANTS]`` (the Re = 100
cylinder scene at D/RES). VARIANTS, joined by ``+``: ``point`` (point-smoother multigrid), ``thomas``, ``pcr``
or ``block`` (line smoother with that tridiagonal solver; by default the smoother is chosen by the cell
aspect ratio, and the line solver is Thomas on the CPU and block on CUDA), ``deep`` (multigrid coarsened
to a few cells, no dense coarsest solve; the CPU default), ``direct`` (dense coarsest level of <= 1024
cells; the CUDA default), ``fused`` or ``unfused`` (multigrid levels of up to FUSE_CELLS_CUDA cells fuse
the residual with the restriction and the prolongation with the next sweep: the CUDA default; unfused: the
CPU default), ``mgmom`` (the multigrid-preconditioned momentum CG), ``fdmmom`` or ``cgmom`` (the momentum solve by fast
diagonalization or CG; auto: fdm where it has the FFT form), ``fdmrows1`` (the fast diagonalization's products with a
thread per entry instead of four rows per thread), ``fdmdense`` or ``fdmfft`` (its form for every system:
the dense products; the FFT and tridiagonal lines wherever an axis allows, else the dense products; by
default linsolve.lines_form: the FFT form, else y's dense basis with lines along x), ``fdm`` or ``mgpcg`` (the pressure solver; by default
``auto``: fdm where linsolve.fdm_pays: wherever the grid has the FFT form, and in y's dense basis with
lines up to linsolve.FDM_LINES_WORK_CPU / FDM_LINES_WORK_CUDA multiply-adds per solve; mgpcg otherwise), ``warmN`` (N eager steps before the profile: a
cylinder's first ~100 steps from the impulsive start take two outer forcing passes, its developed wake one), ``chunkN`` (N columns per thread in the row kernels; by default
``Launcher.auto_chunk``), ``blockN`` (N threads per block in the row kernels; 256 by default), ``linesblockN`` (N threads per block
in the exact solves' tridiagonal lines; FastDiagonalizationSolver.lines_block by default).
"""

from __future__ import annotations

import argparse
import collections
import sys
import time


def build(case: str, device: str):
    from dataclasses import replace

    from rcfdem_warp.steppers import build_stepper

    kind, *rest = case.split(":")
    variants = rest[1].split("+") if len(rest) > 1 else []
    if kind == "cavity":
        from rcfdem_warp.scenes.fluid import lid_driven_cavity

        n = int(rest[0])
        sc = lid_driven_cavity(re=100, n=n)
        dt = 0.5 / n
    elif kind == "cylinder":
        from rcfdem_warp.scenes.cylinder import cylinder

        res = int(rest[0])
        sc = cylinder(re=100.0, resolution=res, end_time=1.0)
        dt = 0.3 / res
    else:
        raise SystemExit(f"unknown case {case!r}: cavity:N[:VARIANTS] or cylinder:RES[:VARIANTS]")
    change, chunk, block, warm, rows, forms, lines_block = {}, None, None, 0, 4, "auto", None  # the pressure solver's settings (linsolve.SolverSettings) to change
    num_change = {}  # and the fluid solver's (fluid.FluidSettings)
    momentum = None
    for v in variants:
        if v == "point":
            change["smoother"] = "point"
        elif v in ("thomas", "pcr", "block"):
            change.update(smoother="line", line_solver=v)
        elif v in ("deep", "direct"):
            change["direct_coarse_cells"] = 0 if v == "deep" else 1024
        elif v in ("fused", "unfused"):  # (imported here: an older tree, profiled for comparison, lacks it)
            from rcfdem_warp.linsolve import FUSE_CELLS_CUDA

            change["fuse_cells"] = FUSE_CELLS_CUDA if v == "fused" else 0
        elif v in ("tail", "notail") or (v.startswith("tail") and v[4:].isdigit()):  # (imported here, as above)
            from rcfdem_warp.linsolve import TAIL_CELLS_CPU

            change["tail_cells"] = 0 if v == "notail" else int(v[4:] or TAIL_CELLS_CPU)
        elif v in ("onecg", "noonecg"):  # small solves in one launch, or launch by launch
            num_change["momentum_one_launch_cells"] = change["one_launch_cells"] = (1 << 16) if v == "onecg" else 0
        elif v in ("fdm", "mgpcg"):  # the pressure solver (auto: linsolve.fdm_pays, else mgpcg)
            change["kind"] = v
        elif v == "fdmrows1":  # the exact solves' products with a thread per entry instead of four rows
            rows = 1
        elif v in ("fdmdense", "fdmfft"):  # the exact solves' form (by default linsolve.lines_form)
            forms = v[3:]
        elif v in ("fdmmom", "cgmom"):  # the momentum solve (auto: fdm where linsolve.fdm_pays, else cg)
            num_change["momentum_solver"] = v[:-3]
        elif v == "mgmom":  # CG with the multigrid preconditioner
            momentum = "multigrid"
            num_change["momentum_solver"] = "cg"
        elif v.startswith("warm") and v[4:].isdigit():
            warm = int(v[4:])
        elif v.startswith("chunk"):
            chunk = int(v[5:])
        elif v.startswith("linesblock"):
            lines_block = int(v[10:])
        elif v.startswith("block"):
            block = int(v[5:])
        else:
            raise SystemExit(f"unknown variant {v!r} of {case!r}")
    if change:
        num = sc.numerics
        sc = sc.with_changes(numerics=replace(num, pressure=replace(num.pressure, **change)))
    if momentum:
        sc = sc.with_changes(numerics=replace(sc.numerics, momentum_preconditioner=momentum))
    if num_change:
        sc = sc.with_changes(numerics=replace(sc.numerics, **num_change))
    try:  # (an older tree, profiled for comparison, lacks it)
        from rcfdem_warp.fast_diagonalization import FastDiagonalizationSolver

        FastDiagonalizationSolver.rows_per_thread = rows
        FastDiagonalizationSolver.forms = forms
        if lines_block is not None:
            FastDiagonalizationSolver.lines_block = lines_block
    except ImportError:
        pass
    st = build_stepper(sc, device)
    for lau in {id(o): o for o in _launchers(st)}.values():
        lau.chunk = chunk or lau.chunk
        lau.block_dim = block or lau.block_dim
    return st, dt, warm


def _launchers(obj, depth=0):
    """The Launchers reachable from a stepper (its fluid solver's, the IBM's)."""
    from rcfdem_warp.launch import Launcher

    if isinstance(obj, Launcher):
        yield obj
    elif depth < 3 and hasattr(obj, "__dict__"):
        for v in vars(obj).values():
            yield from _launchers(v, depth + 1)


def run_traced(step, device, on_launch, on_copy=None) -> list:
    """Run ``step()`` eagerly with every ``wp.launch`` / ``wp.launch_tiled`` reported to
    ``on_launch(kernel, seconds)`` (seconds: the launch's host wall time, which on the CPU is the
    kernel's own) and every ``wp.copy`` to ``on_copy()``; on CUDA return Warp's kernel timings of the
    step (``wp.timing_end``), on the CPU []."""
    import warp as wp

    real_launch, real_tiled, real_copy = wp.launch, wp.launch_tiled, wp.copy

    def wrap(real):
        def launch(kernel, *a, **kw):
            t0 = time.perf_counter()
            out = real(kernel, *a, **kw)
            on_launch(kernel, time.perf_counter() - t0)
            return out
        return launch

    def copy(*a, **kw):
        if on_copy is not None:
            on_copy()
        return real_copy(*a, **kw)

    wp.launch, wp.launch_tiled, wp.copy = wrap(real_launch), wrap(real_tiled), copy
    try:
        if device.is_cuda:
            wp.timing_begin(cuda_filter=wp.TIMING_KERNEL)
        step()
        return wp.timing_end() if device.is_cuda else []
    finally:
        wp.launch, wp.launch_tiled, wp.copy = real_launch, real_tiled, real_copy


def kernel_of(results, kernels: dict) -> list:
    """For each CUDA timing result (named like ``forward kernel KEY_HASH``), the launched kernel of that key
    (None if none): ``kernels`` maps key -> kernel."""
    import re

    return [kernels.get(re.sub(r"_[0-9a-f]{8}$", "", r.name.rsplit(" ", 1)[-1].split("_cuda_kernel")[0]))
            for r in results]


def profile(case: str, device: str, steps: int) -> None:
    import warp as wp

    st, dt, warm = build(case, device)
    t = 0.0
    for k in range(3 + warm):
        st.prepare(t, dt, dt if k else 0.0)
        st.step()
        t += dt
    st.prepare(t, dt, dt)
    with wp.ScopedCapture(device=st.device) as cap:
        st.step()
    wp.synchronize_device(st.device)
    t0 = time.perf_counter()
    for _ in range(steps):
        st.prepare(t, dt, dt)
        wp.capture_launch(cap.graph)
        t += dt
    wp.synchronize_device(st.device)
    ms = 1e3 * (time.perf_counter() - t0) / steps
    cells = st.grid.nx * st.grid.ny if hasattr(st, "grid") else st.fluid.grid.nx * st.fluid.grid.ny
    print(f"\n## {case} on {st.device}: {ms:.3f} ms/step (graph), {cells} cells, {cells / ms * 1e3:.3e} cell-steps/s")
    # one eager step, counting the launches (the loops run on the host here, so every executed launch
    # is counted once; a captured graph holds the same kernels plus its conditional nodes)
    counts = collections.Counter()

    def count(kernel, seconds):
        counts[kernel.key] += 1

    st.prepare(t, dt, dt)
    results = run_traced(st.step, st.device, count, on_copy=lambda: counts.update(["(wp.copy)"]))
    n = sum(counts.values())
    print(f"eager step: {n} launches and copies ({ms / max(n, 1) * 1e3:.2f} us of graph step per launch); most frequent:")
    print(", ".join(f"{k} {c}" for k, c in counts.most_common(12)))
    if not st.device.is_cuda:
        return
    agg = collections.defaultdict(lambda: [0, 0.0])
    for r in results:
        name = r.name.split("_cuda_kernel")[0]
        agg[name][0] += 1
        agg[name][1] += r.elapsed
    total = sum(v[1] for v in agg.values())
    launches = sum(v[0] for v in agg.values())
    print(f"eager step: {launches} kernel launches, {total:.3f} ms of kernel time "
          f"(graph step {ms:.3f} ms: {ms / max(launches, 1) * 1e3:.2f} us per launch)")
    print("| kernel | launches | ms | share |")
    print("|---|---:|---:|---:|")
    for name, (cnt, el) in sorted(agg.items(), key=lambda kv: -kv[1][1])[:14]:
        print(f"| {name} | {cnt} | {el:.3f} | {100 * el / max(total, 1e-30):.0f} % |")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("cases", nargs="+")
    p.add_argument("--device", default="cpu")
    p.add_argument("--steps", type=int, default=30)
    a = p.parse_args()
    import warp as wp

    wp.config.quiet = True
    wp.init()
    for case in a.cases:
        try:
            profile(case, a.device, a.steps)
        except Exception as e:  # keep going: one failing case must not cost the others
            print(f"\n## {case}: ERROR {type(e).__name__}: {e}")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
