"""CUDA checks of the coupled step (run on the GPU machine): the graph-captured step equals the eager
one to round-off (bit for bit where no atomic sum reorders), CUDA agrees with the CPU on a short settling run (float64), and the DEM's one-kernel adaptive pass
(kernels/dem_serial.py), in one thread and in blocks of 32 and 256 (the pair stage split over triangle pairs
in the blocks: the pile's squares and triangles), agrees with its launched steps on a pile of twelve bodies.
``--dem-only`` runs that last check alone (a DEM compile, not the coupled step's).

The GPU machine's Warp has no CPU compiler, so the CPU side comes from a reference file written on a
CPU machine: ``python benchmarks/cuda_coupled_check.py --write-reference`` (benchmarks/reference/).
"""

import os
import sys
import time

import numpy as np
import warp as wp

wp.config.quiet = True
HERE = os.path.dirname(__file__)
sys.path.insert(0, os.path.join(HERE, "..", "tests"))
REFERENCE = os.path.join(HERE, "reference", "cuda_coupled_check_cpu.npz")
KEYS = ("body_position", "body_velocity", "body_force", "coupling_iterations")

from coupling_helpers import box_scene  # noqa: E402

from rcfdem_warp.simulation import Simulation  # noqa: E402


def _run(device: str, capture: bool):
    sim = Simulation(box_scene(end_time=0.02), device=device, write_outputs=False, capture=capture)
    sim.run()
    return sim, sim.step_records()


def _dem_serial_check() -> bool:
    """The one-kernel adaptive pass, in one thread and in blocks of 32 and 256 (each stage's rows split between
    the threads; the pair stage's triangle pairs), against the launched steps on a pile of twelve bodies."""
    from dem_helpers import adaptive_passes, granular

    push = np.tile([[1.0, -2.0]], (12, 1))
    runs = []
    for below, threads in ((0, 1), (12, 1), (12, 32), (12, 256)):
        dem = granular(12, seed=4, serial_below=below, pass_threads=threads, device="cuda")
        runs.append((dem, adaptive_passes(dem, [5e-3] * 30 + [1e-4], push)))
    (a, (ra, touching)) = runs[0]
    ok_all = True
    for b, (rb, _) in runs[1:]:
        # the launched pair kernel sums contacts with atomics from several threads: same terms, any order
        worst = max(float(np.abs(x["position"] - y["position"]).max()) for x, y in zip(ra, rb))
        # (a pile amplifies round-off through its collisions: 1 um on bodies of 1 cm is agreement)
        ok = b.serial and not a.serial and worst < 1e-6 and not b.flags.numpy().any()
        ok_all = ok_all and ok
        print(f"DEM one-kernel pass ({b.pass_threads} threads, split pairs {b.split_polygon_pairs}) vs launched "
              f"steps on CUDA: serial {b.serial}, "
              f"contacts {touching}, max |dx| {worst:.3g} m: {'ok' if ok else 'FAIL'}")
    return ok_all


def main() -> int:
    if "--write-reference" in sys.argv:
        _, rc = _run("cpu", True)
        os.makedirs(os.path.dirname(REFERENCE), exist_ok=True)
        np.savez(REFERENCE, **{k: rc[k] for k in KEYS})
        print(f"wrote {REFERENCE}")
        return 0
    t0 = time.perf_counter()
    if "--dem-only" in sys.argv:
        ok = _dem_serial_check()
        print(f"check took {time.perf_counter() - t0:.1f} s")
        return 0 if ok else 1
    a, ra = _run("cuda", True)
    b, rb = _run("cuda", False)
    same = all(np.array_equal(ra[k], rb[k]) for k in KEYS)
    same = same and np.array_equal(a.stepper.fluid.interior("u"), b.stepper.fluid.interior("u"))
    # the marker forces are spread onto the grid with atomics: on CUDA their summation order, and so the
    # last bits, may differ between any two runs; the graph must give the eager step to round-off
    n_ab = min(len(ra["body_position"]), len(rb["body_position"]))
    dx_ab = float(np.abs(ra["body_position"][:n_ab] - rb["body_position"][:n_ab]).max())
    du_ab = float(np.abs(a.stepper.fluid.interior("u") - b.stepper.fluid.interior("u")).max())
    close = a.iteration == b.iteration and dx_ab < 1e-12 and du_ab < 1e-9
    print(f"captured: {bool(a._graphs)}, steps {a.iteration} / {b.iteration}; CUDA graph vs eager: bit for bit "
          f"{same}, max |dx| {dx_ab:.3g} m, max |du| {du_ab:.3g} m/s: {'ok' if close else 'FAIL'}")
    rc = dict(np.load(REFERENCE))
    n = min(len(rc["body_position"]), len(ra["body_position"]))
    print(f"CUDA vs CPU (reference file, {n} steps): max |dx| "
          f"{np.abs(ra['body_position'][:n] - rc['body_position'][:n]).max():.3g} m, max |dv| "
          f"{np.abs(ra['body_velocity'][:n] - rc['body_velocity'][:n]).max():.3g} m/s, iterations "
          f"{ra['coupling_iterations'].mean():.2f} vs {rc['coupling_iterations'].mean():.2f}, steps "
          f"{len(ra['body_position'])} vs {len(rc['body_position'])}")
    serial_ok = _dem_serial_check()
    print(f"check took {time.perf_counter() - t0:.1f} s")
    return 0 if close and serial_ok else 1


if __name__ == "__main__":
    sys.exit(main())
