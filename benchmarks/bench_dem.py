"""DEM throughput: body-steps per second for disks and squares in a box, CPU or CUDA.

For each size, a dense bed (a square lattice of bodies each touching its 4 neighbours, small random
velocities, gravity, walls) is built and warmed up, then timed: the full DEM step (replayed from a captured graph, and/or launched from
Python) and each phase alone, with ``wp.synchronize_device`` around every timed loop:

  broad      spatial hash (cells_clear, cells_bin) + candidate pairs with history merge (dem_find_pairs)
  narrow     contact laws of every candidate pair (dem_pair_forces, + zeroing the accumulators)
  integrate  velocity-Verlet drift and kick (dem_drift, dem_kick: walls, body forces)

The split is each phase's share of their sum (each phase replayed from its own graph, or launched
from Python in eager mode); "us/step" is the full step.

Usage::

    python benchmarks/bench_dem.py --device cpu --disks 1000,10000,100000 --squares 1000,10000
    python benchmarks/bench_dem.py --device cuda --markdown dem_cuda.md

It never imports pyvista (the GPU machine has none).
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
import warp as wp

from rcfdem_warp.dem import BodyGroup, BroadPhase, ContactParams, DemSolver, box_walls
from rcfdem_warp.shapes import Disk, square

def build(kind: str, n: int, device, mode: str, seed: int = 0) -> DemSolver:
    """n bodies (disks of radius 1 mm, or squares of side 2 mm) on a lattice 0.5 % closer than
    touching, as in a settled bed: disks on a square lattice (4 contacts each), squares in a brick
    pattern (rows shifted by half a side: 2 full-face and 4 half-face contacts each); small random
    velocities (1 cm/s), gravity, walls around."""
    rng = np.random.default_rng(seed)
    r = 1e-3
    shape = Disk(r) if kind == "disks" else square(2 * r)
    side = math.ceil(math.sqrt(n))
    h = 0.995 * 2 * r
    length = (side + 0.5) * h
    k = np.arange(n)
    ij = np.stack([k % side, k // side], axis=1).astype(np.float64)
    if kind == "squares":
        ij[:, 0] += 0.5 * (ij[:, 1] % 2)
    pos = (ij + 0.5) * h + 0.004 * r
    group = BodyGroup(shape=shape, density=2500.0, positions=pos, velocities=rng.normal(0, 0.01, (n, 2)), name=kind)
    cp = ContactParams(kn=1e6, restitution=0.5, friction_angle=30.0)
    bp = BroadPhase(skin=0.1 * r, rebuild_interval=10) if mode == "graph-k10" else BroadPhase()
    return DemSolver([group], contact=cp, walls=box_walls((0, 0), (length + 0.01 * r, length + 0.01 * r)),
                     device=device, use_graph=(mode != "eager"), broad_phase=bp, max_initial_overlap=0.05)


def _timed(fn, device, repeats: int) -> float:
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    wp.synchronize_device(device)
    return (time.perf_counter() - t0) / repeats


def _captured(fn, device):
    with wp.ScopedCapture(device=device) as cap:
        fn()
    return lambda: wp.capture_launch(cap.graph)


def measure(kind: str, n: int, device, mode: str, steps: int, warmup: int) -> dict:
    t_build = time.perf_counter()
    s = build(kind, n, device, mode)
    t_build = time.perf_counter() - t_build
    for _ in range(warmup):
        s.step()
    wp.synchronize_device(device)
    t_step = _timed(s.step, device, steps)
    snap = s.new_snapshot()
    s.save(snap)
    reps = max(1, steps // 2)

    def narrow():
        s.state.contact_force.zero_()
        s.state.contact_torque.zero_()
        s._pair_forces(from_scratch=True)

    def integrate():
        s._drift(-1.0)
        s._kick(0.5, 1)

    phases = [s._broad_phase, narrow, integrate]
    if mode != "eager":  # time each phase from its own captured graph, like the step
        phases = [_captured(fn, device) for fn in phases]
    t_broad, t_narrow, t_int = (_timed(fn, device, reps) for fn in phases)
    s.restore(snap)
    s.check()
    cnt = s.state.pair_count.numpy()[:n]
    contacts = len(s.active_contacts())
    total = t_broad + t_narrow + t_int
    return {
        "shape": kind, "bodies": n, "device": str(device), "mode": mode, "us_per_step": 1e6 * t_step,
        "body_steps_per_s": n / t_step, "broad": t_broad / total, "narrow": t_narrow / total,
        "integrate": t_int / total, "candidates_per_body": float(cnt.mean()), "contacts_per_body": contacts / n,
        "setup_s": t_build, "dt": s.dt_max,
    }


HEADER = ("| shape | bodies | device | mode | us/step | body-steps/s | broad | narrow | integrate | "
          "candidates/body | contacts/body |")
RULE = "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|"


def row_md(r: dict) -> str:
    return (f"| {r['shape']} | {r['bodies']:,} | {r['device']} | {r['mode']} | {r['us_per_step']:.1f} | "
            f"{r['body_steps_per_s']:.3g} | {100 * r['broad']:.0f} % | {100 * r['narrow']:.0f} % | "
            f"{100 * r['integrate']:.0f} % | {r['candidates_per_body']:.2f} | {r['contacts_per_body']:.2f} |")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--device", default=None, help="cpu or cuda (default: cuda if available)")
    p.add_argument("--disks", default=None, help="comma-separated disk counts")
    p.add_argument("--squares", default=None, help="comma-separated square counts")
    p.add_argument("--modes", default="graph,eager,graph-k10",
                   help="graph (captured step replay), eager (launches from Python), graph-k10 (pair list "
                        "rebuilt every 10 steps with a skin of 0.1 radius)")
    p.add_argument("--steps", type=int, default=40, help="timed steps per size (fewer for the largest sizes)")
    p.add_argument("--warmup", type=int, default=10)
    p.add_argument("--markdown", default=None, help="also write the table as markdown to this file")
    args = p.parse_args(argv)
    wp.config.quiet = True
    wp.init()
    device = wp.get_device(args.device or ("cuda" if wp.get_cuda_device_count() else "cpu"))
    big = device.is_cuda
    disks = args.disks or ("1000,10000,100000,1000000" if big else "1000,10000,100000")
    squares = args.squares or ("1000,10000,100000" if big else "1000,10000")
    cases = [("disks", int(x)) for x in disks.split(",") if x] + [("squares", int(x)) for x in squares.split(",") if x]
    rows = []
    print(HEADER)
    print(RULE)
    for kind, n in cases:
        for mode in args.modes.split(","):
            # keep the CPU's largest cases to a few seconds each
            steps = args.steps if big else max(3, min(args.steps, int(4e6 / n)))
            r = measure(kind, n, device, mode, steps, min(args.warmup, steps))
            rows.append(r)
            print(row_md(r))
            sys.stdout.flush()
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(f"Warp {wp.__version__}, device {device} ({getattr(device, 'name', '')})\n\n")
            f.write(HEADER + "\n" + RULE + "\n")
            for r in rows:
                f.write(row_md(r) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
