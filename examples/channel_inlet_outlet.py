"""Channel with a velocity inlet and a convective outlet: the flow develops into plane Poiseuille flow.

Physics: a uniform inflow U enters a channel of height h and length 8 h between no-slip walls;
the boundary layers grow until the profile is the parabola u = 1.5 U 4 y (h - y) / h^2 (same flux),
with the pressure gradient dp/dx = -12 mu U / h^2. Re = U h / nu = 20. The outlet is convective
(du/dt + U_c du/dx = 0) with p = 0.

Run:   python examples/channel_inlet_outlet.py [--n 32] [--device cpu|cuda] [--out DIR]
       python examples/channel_inlet_outlet.py --smoke
Outputs: fields_*.vtr, series.pvd, timeseries.h5, summary.json.
"""

from __future__ import annotations

import argparse
import sys


def make_scene(n: int = 32, end_time: float = 20.0):
    from rcfdem_warp.boundary import Boundaries, inlet, outflow, wall
    from rcfdem_warp.fluid import FluidProperties
    from rcfdem_warp.grid import GridSpec
    from rcfdem_warp.scene import OutputSettings, Scene, TimeSettings
    from rcfdem_warp.schedule import Schedule

    h, U, re = 1.0, 1.0, 20.0
    return Scene(name="channel", grid=GridSpec.uniform(8 * n, n, 8 * h, h),
                 fluid=FluidProperties(density=1.0, viscosity=U * h / re),
                 boundaries=Boundaries(left=inlet(U), right=outflow("convective"), bottom=wall(), top=wall()),
                 time=TimeSettings(end_time=end_time, cfl=0.5),
                 outputs=OutputSettings(vtk=Schedule.every_time(end_time / 4)))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="developing channel flow")
    p.add_argument("--n", type=int, default=32, help="cells across the channel")
    p.add_argument("--end-time", type=float, default=20.0)
    p.add_argument("--device", default="cpu")
    p.add_argument("--out", default=None)
    p.add_argument("--smoke", action="store_true")
    args = p.parse_args(argv)

    import numpy as np

    from rcfdem_warp.simulation import Simulation

    scene = make_scene(8, 0.5) if args.smoke else make_scene(args.n, args.end_time)
    sim = Simulation(scene, device=args.device, out_dir=args.out, progress=None if args.smoke else "auto",
                     overwrite=args.out is not None)
    summary = sim.run()
    f, g = sim.stepper.fluid, sim.stepper.grid
    y = g.ay.centres
    u_out = f.interior("u")[-1]
    parabola = 1.5 * 4 * y * (1 - y)
    print(f"{summary.message} after {summary.iterations} steps; outlet profile vs Poiseuille: "
          f"max |u - u_P| = {np.abs(u_out - parabola).max():.4f}; outputs in {summary.output_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
