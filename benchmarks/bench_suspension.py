"""Cost of the coupled step with many resolved bodies: disks at a solid fraction of 0.3 (squares: 0.25,
as random placement by bounding circles jams before a box of 1,000 squares reaches 0.3), D/16, in a
closed box sized to hold them, settling from rest.

    python benchmarks/bench_suspension.py --device cpu --bodies 64
    python benchmarks/bench_suspension.py --device cuda --bodies 64 1000 10000 --shape disk --markdown out.md
    python benchmarks/bench_suspension.py --device cuda --bodies 1000 --shape square
    python benchmarks/bench_suspension.py --device cuda --bodies --seed64   # the seed's 64 disks at 480 x 480
    python benchmarks/bench_suspension.py --device cuda --bodies --seed64 --settle 5 --dem-pass 64 64   # in contact

``--solvers auto iterative`` runs each case with the default solves (in these boxes the exact FFT ones,
docs/fluid.md) and with MGPCG and CG.

Each row: bodies, shape, solves, cells, device, ms per coupled step (after ``--warmup`` steps, which include the
kernel compilation and the graph capture), coupling iterations per step, body-steps per second, and
the split of one more (eager) step's kernel time (``profile_step.run_traced``) between the fluid, the
IBM, the DEM and the coupling (by the kernels' modules: ``kernels/fluid``, ``line_smooth``, ``linalg``, ``boundary`` are the fluid;
``ibm_*`` the IBM; ``dem_*`` the DEM; ``coupling`` the coupling's body updates and controls). On CUDA the
split is Warp's kernel timing, on the CPU each launch's wall time; the graph-replayed step is shorter
than the eager kernel sum by what the graph saves, so the split is a share, not a sum of the ms/step.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import time

import warp as wp

wp.config.log_level = logging.WARNING


def scene_for(n: int, shape: str, fraction: float, resolution: int, steps: int):
    from dataclasses import replace

    from rcfdem_warp.scenes.suspension import settling_box

    size = 0.01
    area = n * (size * size if shape == "square" else math.pi * size * size / 4) / fraction
    side = math.sqrt(area) * 1.05  # room for the wall gaps
    h = size / resolution
    from rcfdem_warp.trig_transform import fft_cells

    side = fft_cells(math.ceil(side / h)) * h  # both axes with the exact FFT solves (docs/fluid.md)
    sc = settling_box(n_bodies=n, shape=shape, size=size, width=side, height=side, fill_from=0.0,
                      resolution=resolution, vtk_interval=None, end_time=1.0)
    # fixed step count: a time step from the CFL at the bodies' gravitational speed
    dt = 0.5 * h / math.sqrt(9.81 * size * 1.6)
    return sc.with_changes(time=replace(sc.time, end_time=steps * dt, dt=dt))


PARTS = ("fluid", "IBM", "DEM", "coupling")


def _part(module: str) -> str:
    name = module.rsplit(".", 1)[-1]
    if name.startswith("ibm"):
        return "IBM"
    if name.startswith("dem"):
        return "DEM"
    return "coupling" if name == "coupling" else "fluid"


def split(sim) -> dict:
    """Kernel time (ms) of one eager coupled step by part (see the module docstring)."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # (the GPU machine runs with PYTHONSAFEPATH)
    from profile_step import kernel_of, run_traced

    st, dev = sim.stepper, sim.device
    times = {k: 0.0 for k in PARTS}
    kernels = {}

    def on_launch(kernel, seconds):
        kernels[kernel.key] = kernel
        if not dev.is_cuda:
            times[_part(kernel.module.name)] += 1e3 * seconds

    st.prepare(sim.t, sim.dt, sim.dt_prev)
    results = run_traced(st.step, dev, on_launch)
    by_kernel = {}
    for r, kernel in zip(results, kernel_of(results, kernels)):
        times[_part(kernel.module.name) if kernel is not None else "fluid"] += r.elapsed
        if dev.is_cuda:
            name = kernel.key if kernel is not None else "(other)"
            t, c = by_kernel.get(name, (0.0, 0))
            by_kernel[name] = (t + r.elapsed, c + 1)
    if by_kernel:  # the heaviest kernels of the eager step (CUDA)
        top = sorted(by_kernel.items(), key=lambda kv: -kv[1][0])[:12]
        print("  heaviest kernels: " + "; ".join(f"{k} {t:.2f} ms / {c}" for k, (t, c) in top), flush=True)
    return times


def main(argv=None) -> int:
    from rcfdem_warp.simulation import Simulation

    p = argparse.ArgumentParser()
    p.add_argument("--device", default="cpu")
    p.add_argument("--bodies", type=int, nargs="*", default=[64])
    p.add_argument("--shape", default="disk", choices=["disk", "square"])
    p.add_argument("--fraction", type=float, help="solid fraction (default 0.3 for disks, 0.25 for squares)")
    p.add_argument("--resolution", type=int, default=16)
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--seed64", action="store_true",
                   help="also the seed's sedimentation-64 scene (480 x 480, --shape), early in its settling")
    p.add_argument("--settle", type=float, default=0.0,
                   help="--seed64: time it from this simulated time on (s; the bed in contact from ~3 s)")
    p.add_argument("--dem-pass", nargs=2, type=int, metavar=("BODIES", "THREADS"),
                   help="CUDA: the DEM's one-kernel adaptive pass up to BODIES bodies in a block of THREADS")
    p.add_argument("--solvers", nargs="+", default=["auto"], choices=["auto", "iterative"],
                   help="the default solves (auto: the exact FFT ones in these boxes) and/or MGPCG with CG, case by case")
    p.add_argument("--markdown")
    args = p.parse_args(argv)
    if args.fraction is None:
        args.fraction = 0.25 if args.shape == "square" else 0.3
    if args.dem_pass:
        from rcfdem_warp.dem import solver

        solver.SERIAL_BODIES_CUDA, solver.PASS_THREADS_CUDA = args.dem_pass
    rows = []
    cases = [("box", n, sv) for n in args.bodies for sv in args.solvers]
    cases += [("seed64", None, sv) for sv in args.solvers] * args.seed64
    for kind, n, solvers in cases:
        if kind == "seed64":
            from rcfdem_warp.scenes import make_builtin

            sc = make_builtin("sedimentation-64", shape=args.shape, vtk_interval=None)
            n = len(sc.bodies)
        else:
            sc = scene_for(n, args.shape, args.fraction, args.resolution, args.warmup + args.steps)
        if solvers == "iterative":
            from dataclasses import replace

            num = sc.numerics
            sc = sc.with_changes(numerics=replace(num, pressure=replace(num.pressure, kind="mgpcg"), momentum_solver="cg"))
        sim = Simulation(sc, device=args.device, write_outputs=False)
        while kind == "seed64" and sim.t < args.settle:
            sim.dt = sim._choose_dt()
            sim._advance()
        t0 = None
        for k in range(args.warmup + args.steps):
            if k == args.warmup:
                wp.synchronize_device(sim.device)
                t0 = time.perf_counter()
            sim.dt = sim._choose_dt()
            sim._advance()
        wp.synchronize_device(sim.device)
        wall = time.perf_counter() - t0
        its = sim.stepper.drain_records()["coupling_iterations"][-args.steps:].mean()
        ms = 1e3 * wall / args.steps
        parts = split(sim)
        total = max(sum(parts.values()), 1e-30)
        label = n if kind == "box" else f"{n} (seed 3.5, t = {sim.t:.3g} s)"
        rows.append([label, args.shape, solvers, sim.stepper.grid.cells, str(sim.device), round(ms, 2), round(float(its), 2),
                     f"{n * args.steps / wall:.3g}"]
                    + [f"{parts[k]:.2f} ({100 * parts[k] / total:.0f} %)" for k in PARTS])
        print(rows[-1], flush=True)
    head = ("| bodies | shape | solves | cells | device | ms/step | coupling its/step | body-steps/s | "
            + " | ".join(f"{k} ms (share)" for k in PARTS) + " |\n" + "|---" * (8 + len(PARTS)) + "|\n")
    table = head + "".join("| " + " | ".join(str(x) for x in r) + " |\n" for r in rows)
    print(table)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
