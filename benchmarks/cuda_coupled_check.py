"""CUDA checks of the coupled step (run on the GPU machine): the graph-captured step equals the eager
one, and CUDA agrees with the CPU on a short settling run (float64).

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


def main() -> int:
    if "--write-reference" in sys.argv:
        _, rc = _run("cpu", True)
        os.makedirs(os.path.dirname(REFERENCE), exist_ok=True)
        np.savez(REFERENCE, **{k: rc[k] for k in KEYS})
        print(f"wrote {REFERENCE}")
        return 0
    t0 = time.perf_counter()
    a, ra = _run("cuda", True)
    b, rb = _run("cuda", False)
    same = all(np.array_equal(ra[k], rb[k]) for k in KEYS)
    same = same and np.array_equal(a.stepper.fluid.interior("u"), b.stepper.fluid.interior("u"))
    print(f"captured: {a._graph is not None}, steps {a.iteration}; CUDA graph == eager bit for bit: {same}")
    rc = dict(np.load(REFERENCE))
    n = min(len(rc["body_position"]), len(ra["body_position"]))
    print(f"CUDA vs CPU (reference file, {n} steps): max |dx| "
          f"{np.abs(ra['body_position'][:n] - rc['body_position'][:n]).max():.3g} m, max |dv| "
          f"{np.abs(ra['body_velocity'][:n] - rc['body_velocity'][:n]).max():.3g} m/s, iterations "
          f"{ra['coupling_iterations'].mean():.2f} vs {rc['coupling_iterations'].mean():.2f}, steps "
          f"{len(ra['body_position'])} vs {len(rc['body_position'])}")
    print(f"check took {time.perf_counter() - t0:.1f} s")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
