"""Lid-driven cavity: the unit square with its lid moving at U; steady vortex, compared with
Ghia, Ghia & Shin (1982).

Physics: Re = U L / nu (100, 400 or 1000; rho = 1); no-slip walls, the top wall moving along +x.
The run stops at steady state (or at the end time) and prints the max deviation of u along x = 0.5
and of v along y = 0.5 from Ghia's tables, in units of the lid speed.

Run:   python examples/lid_driven_cavity.py [--re 100] [--n 128] [--device cpu|cuda] [--out DIR]
       python examples/lid_driven_cavity.py --smoke      (a coarse, short run, for the test suite)
Same:  rcfdem run cavity -p re=100 -p n=128;  rcfdem validate cavity --re 100
Outputs: fields_*.vtr (velocity, p, vorticity, divergence), series.pvd, timeseries.h5, summary.json.
"""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="lid-driven cavity against Ghia et al. (1982)")
    p.add_argument("--re", type=int, default=100, choices=[100, 400, 1000])
    p.add_argument("--n", type=int, default=128, help="cells per side (even)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--out", default=None)
    p.add_argument("--smoke", action="store_true")
    args = p.parse_args(argv)

    from rcfdem_warp.scenes.fluid import lid_driven_cavity
    from rcfdem_warp.simulation import Simulation
    from rcfdem_warp.validation.fluid import cavity_profiles
    from rcfdem_warp.validation.references import GHIA_U, GHIA_V

    n, end = (16, 1.0) if args.smoke else (args.n, None)
    scene = lid_driven_cavity(re=args.re, n=n, end_time=end, vtk_interval=None if args.smoke else 5.0)
    sim = Simulation(scene, device=args.device, out_dir=args.out, progress=None if args.smoke else "auto",
                     overwrite=args.out is not None)
    summary = sim.run()
    u, v = cavity_profiles(sim)
    import numpy as np

    eu = float(np.nanmax(np.abs(u - np.array(GHIA_U[args.re]))))
    ev = float(np.nanmax(np.abs(v - np.array(GHIA_V[args.re]))))
    print(f"Re {args.re}, {n}^2: {summary.message} after {summary.iterations} steps, {summary.wall_time:.1f} s; "
          f"max deviation from Ghia: u {eu:.4f}, v {ev:.4f}; outputs in {summary.output_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
