"""Dry pour: a few hundred disks and squares poured into a box, settling under gravity (DEM only).

Physics: rigid grains (2500 kg/m^3; disks of radius 4-6 mm, squares of side 8-10 mm) in a
0.25 m x 0.5 m box; contacts by the DEM of the seed paper's section 2.2 (Munjiza's potential for
polygons, a linear spring-dashpot for disks, the incremental tangential law with Coulomb friction,
friction angle 30 degrees, restitution 0.3, stiffness 1e5 Pa), velocity Verlet. No fluid solver is
built. At rest the walls carry the grains' weight (the ``wall_force`` diagnostic), and the kinetic
energy decays by orders of magnitude.

Run:   python examples/dry_pour.py [--device cpu|cuda] [--out runs/dry-pour] [--end-time 1.5]
       python examples/dry_pour.py --smoke      (a few steps, for the test suite)
Same:  rcfdem run dry-pour
Outputs: bodies_*.vtp (outlines, velocity, contact force), series.pvd, timeseries.h5, summary.json.
"""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="dry pour of disks and squares (DEM only)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--out", default=None, help="output directory (default runs/dry-pour)")
    p.add_argument("--end-time", type=float, default=1.5)
    p.add_argument("--smoke", action="store_true", help="a few steps of a smaller pour")
    args = p.parse_args(argv)

    from rcfdem_warp.scenes.dry_pour import dry_pour
    from rcfdem_warp.simulation import Simulation

    if args.smoke:
        scene = dry_pour(n_disks=20, n_squares=10, end_time=0.004, vtk_interval=0.002, substeps=10)
    else:
        scene = dry_pour(end_time=args.end_time)
    sim = Simulation(scene, device=args.device, out_dir=args.out, progress=None if args.smoke else "auto",
                     overwrite=True)
    summary = sim.run()
    d = summary.final
    print(f"{scene.name}: {summary.message} after {summary.iterations} steps in {summary.wall_time:.1f} s; "
          f"kinetic energy {d['kinetic_energy']:.3g} J/m, {d['contacts']} contacts, wall force "
          f"{d['wall_force'][1]:.4g} N/m (weight {sum(b.mass for b in scene.bodies) * 9.81:.4g} N/m); "
          f"outputs in {summary.output_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
