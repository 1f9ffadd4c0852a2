"""Cost of the coupled step with many resolved bodies: disks (or squares) at a solid fraction of ~0.3,
D/16, in a closed box sized to hold them, settling from rest.

    python benchmarks/bench_suspension.py --device cpu --bodies 64
    python benchmarks/bench_suspension.py --device cuda --bodies 64 1000 10000 --shape disk --markdown out.md
    python benchmarks/bench_suspension.py --device cuda --bodies 1000 --shape square

Each row: bodies, cells, device, ms per coupled step (after ``--warmup`` steps, which include the
kernel compilation and the graph capture), coupling iterations per step, body-steps per second.
"""

from __future__ import annotations

import argparse
import logging
import math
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
    side = math.ceil(side / h) * h
    sc = settling_box(n_bodies=n, shape=shape, size=size, width=side, height=side, fill_from=0.0,
                      resolution=resolution, vtk_interval=None, end_time=1.0)
    # fixed step count: a time step from the CFL at the bodies' gravitational speed
    dt = 0.5 * h / math.sqrt(9.81 * size * 1.6)
    return sc.with_changes(time=replace(sc.time, end_time=steps * dt, dt=dt))


def main(argv=None) -> int:
    from rcfdem_warp.simulation import Simulation

    p = argparse.ArgumentParser()
    p.add_argument("--device", default="cpu")
    p.add_argument("--bodies", type=int, nargs="+", default=[64])
    p.add_argument("--shape", default="disk", choices=["disk", "square"])
    p.add_argument("--fraction", type=float, default=0.3)
    p.add_argument("--resolution", type=int, default=16)
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--markdown")
    args = p.parse_args(argv)
    rows = []
    for n in args.bodies:
        sc = scene_for(n, args.shape, args.fraction, args.resolution, args.warmup + args.steps)
        sim = Simulation(sc, device=args.device, write_outputs=False)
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
        rows.append([n, args.shape, sim.stepper.grid.cells, str(sim.device), round(ms, 2), round(float(its), 2),
                     f"{n * args.steps / wall:.3g}"])
        print(rows[-1], flush=True)
    head = "| bodies | shape | cells | device | ms/step | coupling its/step | body-steps/s |\n|---|---|---|---|---|---|---|\n"
    table = head + "".join("| " + " | ".join(str(x) for x in r) + " |\n" for r in rows)
    print(table)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
