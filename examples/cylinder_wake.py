"""Flow past a fixed cylinder (immersed boundary): the seed paper's section 3.1 benchmark.

Physics: a disk of diameter D = 1 in a uniform stream U = 1 at Reynolds number U D / nu (default
100: periodic vortex shedding); the paper's domain 60D x 40D, cylinder 15D from the inlet, free-slip
top and bottom, convective outflow, a stretched grid with a uniform core of D/resolution cells around
the body. The no-slip condition on the body is imposed by direct forcing at boundary markers (Roma
3-point delta, multi-direct forcing in an outer pressure loop). The per-step force on the body is
read from the stepper's device ring buffer (no per-step host read-back) and turned into drag and
lift coefficients, the Strouhal number and the wake statistics at the end.

Run:   python examples/cylinder_wake.py [--re 100] [--resolution 20] [--device cpu|cuda] [--out DIR]
       python examples/cylinder_wake.py --smoke      (a few steps on a coarse grid, for the test suite)
Same:  rcfdem run cylinder -p re=100 -p resolution=20;  checked: rcfdem validate cylinder --re 100
Outputs: fields_*.vtr, bodies_*.vtp, markers_*.vtp in series.pvd, timeseries.h5 (body_force,
body_torque), summary.json. D/20 on the CPU takes ~15 minutes; D/40 ~1.5 hours (a GPU: minutes).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="flow past a fixed cylinder (IBM)")
    p.add_argument("--re", type=float, default=100.0)
    p.add_argument("--resolution", type=int, default=20, help="cells per diameter in the uniform core")
    p.add_argument("--end-time", type=float, default=None, help="in D/U (default: long enough for 10 cycles)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--out", default=None, help="output directory (default runs/<scene>)")
    p.add_argument("--smoke", action="store_true", help="a few steps on a coarse grid")
    args = p.parse_args(argv)

    from rcfdem_warp.ibm.diagnostics import force_coefficients, wake_statistics
    from rcfdem_warp.schedule import Schedule
    from rcfdem_warp.scenes.cylinder import cylinder
    from rcfdem_warp.simulation import Simulation

    if args.smoke:
        scene = cylinder(re=args.re, resolution=8, end_time=0.5, length=16.0, width=8.0, upstream=4.0,
                         core=(-1.0, 2.0, 1.0), vtk_interval=0.25)
    else:
        scene = cylinder(re=args.re, resolution=args.resolution, end_time=args.end_time, vtk_interval=5.0)
    sim = Simulation(scene, device=args.device, out_dir=args.out, progress=None if args.smoke else "auto",
                     overwrite=True)
    history = []  # (t, Fx, Fy, torque) per step, drained from the device every few hundred steps
    drain = lambda s: history.append(s.stepper.drain_force_history())  # noqa: E731
    sim.add_callback("forces", drain, Schedule.every_iterations(sim.stepper.history_capacity // 2))
    summary = sim.run()
    drain(sim)
    h = np.concatenate([x for x in history if len(x)])
    coeff = force_coefficients(h[:, 1:3], 1.0, 1.0, 1.0)  # rho = U = D = 1
    w = wake_statistics(h[:, 0], coeff[:, 0], coeff[:, 1])
    print(f"{scene.name}: {summary.message} after {summary.iterations} steps in {summary.wall_time:.1f} s")
    if w.periodic:
        print(f"periodic shedding over {w.n_cycles} cycles: St = {w.st:.4f}, cd = {w.cd_mean:.4f} "
              f"+- {w.cd_amplitude:.4f}, cl amplitude = {w.cl_amplitude:.4f} (Table 1 of the seed paper: "
              "St 0.166, cd 1.35-1.45, cl 0.34 at Re 100)")
    else:
        print(f"no periodic state yet ({w.reason}); last cd = {coeff[-1, 0]:.4f}, cl = {coeff[-1, 1]:.4f}")
    print(f"outputs in {summary.output_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
