"""Scenes that check the unresolved mode against its drag law (docs/unresolved.md):

* ``unresolved-particle``: one disk settling in a large closed box on a grid much coarser than the
  disk (``cells_per_diameter`` < 1), so that the void fraction at the disk tends to 1: its slip speed
  must reach the Di Felice terminal speed of eps = 1.
* ``hindered-settling``: a homogeneous suspension of ``solid_fraction`` disks in a fully periodic box,
  on a jittered lattice (``placement = "random"``: random sequential addition); the mean pressure gradient that carries the suspension's weight acts on fluid
  and particles (``UnresolvedStepper``). Its superficial slip eps <u_f - v> is the hindered settling
  speed of Richardson & Zaki (1954), U_t eps^n.

Defaults: disks of d = 1 mm, rho_s / rho_f = 2, mu = 0.01 Pa s: terminal speed 4.2 cm/s at Re 4.2
(Richardson & Zaki's n = 3.83), response time m / beta ~ 9 ms, below the fluid step (the drag is
integrated over the step in closed form). SI units.
"""

from __future__ import annotations

from ..bodies import Body
from ..boundary import Boundaries, periodic, wall
from ..coupling.settings import CouplingSettings
from ..dem.config import DEMSettings
from ..dem.materials import ContactParams
from ..errors import require
from ..fluid import FluidProperties, FluidSettings
from ..grid import GridSpec, UniformAxis
from ..linsolve import SolverSettings
from ..packing import jittered_lattice_disks, random_bodies
from ..scene import OutputSettings, Scene, TimeSettings
from ..schedule import Schedule
from ..shapes import Disk
from ..unresolved.settings import UnresolvedSettings
from . import register
from .coupled import GRAVITY

__all__ = ["unresolved_particle", "hindered_settling", "CHECK"]

CHECK = {"diameter": 1e-3, "density": 2000.0, "fluid_density": 1000.0, "viscosity": 0.01}


def _scene(name, bodies, width, height, cells_x, sides, end_time, smoothing, viscosity, cfl, metadata,
           void_fraction_estimate: str = "exclude_self") -> Scene:
    h = width / cells_x
    ny = int(round(height / h))
    require(abs(ny * h - height) < 1e-9 * height, "height", height, f"a whole number of cells of {h:g} m")
    return Scene(
        name=name,
        grid=GridSpec(x=UniformAxis(lo=0.0, hi=width, cells=int(cells_x)), y=UniformAxis(lo=0.0, hi=height, cells=ny)),
        fluid=FluidProperties(density=CHECK["fluid_density"], viscosity=float(viscosity)),
        boundaries=Boundaries(left=sides, right=sides, bottom=sides, top=sides),
        gravity=GRAVITY,
        numerics=FluidSettings(pressure=SolverSettings(kind="mgpcg", tol=1e-8, max_iter=200)),
        time=TimeSettings(end_time=float(end_time), cfl=cfl),
        precision="float64", bodies=tuple(bodies),
        # soft Hertz contacts (overlap ~2 % of d under a particle's weight): they only keep the disks apart,
        # and a stiffer spring makes the DEM sub-steps, not the fluid, the cost
        dem=DEMSettings(contact=ContactParams(kn=1e5, restitution=0.5, friction_angle=30.0)),
        coupling=CouplingSettings(method="unresolved", unresolved=UnresolvedSettings(
            smoothing=float(smoothing), void_fraction_estimate=void_fraction_estimate)),
        outputs=OutputSettings(vtk=None, diagnostics=Schedule.every_iterations(10)),
        metadata=metadata,
    )


def unresolved_particle(cells_per_diameter: float = 0.125, width: float = 256.0, height: float = 768.0,
                        end_time: float = 3.0, density: float = CHECK["density"], viscosity: float = CHECK["viscosity"],
                        smoothing: float = 2.0, cfl: float = 0.5) -> Scene:
    """One disk of 1 mm from rest near the top of a closed box of ``width`` x ``height`` diameters, on
    cells of 1 / ``cells_per_diameter`` diameters (default 8: the kernel radius is 12 d, eps at the disk
    0.995)."""
    require(0 < cells_per_diameter <= 1, "cells_per_diameter", cells_per_diameter,
            "a cell count per diameter in (0, 1] (cells at least as large as the disk)")
    d = CHECK["diameter"]
    W, H = width * d, height * d
    body = Body(shape=Disk(0.5 * d), density=float(density), position=(0.5 * W, H - 0.1 * W), name="particle")
    md = {"case": "unresolved-particle", "diameter": d, "density": density, "fluid_density": CHECK["fluid_density"],
          "viscosity": viscosity, "reference": "Di Felice (1994) terminal speed at eps = 1"}
    return _scene("unresolved-particle", [body], W, H, int(round(width * cells_per_diameter)), wall(), end_time,
                  smoothing, viscosity, cfl, md)


def hindered_settling(solid_fraction: float = 0.1, box: float = 40.0, cells: int = 40, end_time: float = 1.0,
                      density: float = CHECK["density"], viscosity: float = CHECK["viscosity"], smoothing: float = 16.0,
                      seed: int = 0, cfl: float = 0.5, placement: str = "lattice", jitter: float = 0.5,
                      void_fraction_estimate: str = "exclude_self") -> Scene:
    """Disks of 1 mm at ``solid_fraction`` in a periodic square box of ``box`` diameters, ``cells``
    cells per side. ``smoothing`` 16 (diameters): the drag law is a mean-field law, and a kernel that
    holds few particles lets each one entrain the fluid its own reaction spreads (docs/unresolved.md).
    ``placement``: "lattice" (m x m disks, each moved by up to ``jitter`` of its free play: homogeneous
    above the spacing, which is what Richardson & Zaki measure; the fraction made is the nearest m^2)
    or "random" (random sequential addition, whose Poisson clusters seed a convection in which the
    particle-rich regions fall faster: docs/unresolved.md). ``void_fraction_estimate``: the eps the drag
    sees (coupling.unresolved.void_fraction_estimate)."""
    require(isinstance(solid_fraction, float) and 0 < solid_fraction <= 0.4, "solid_fraction", solid_fraction,
            "a fraction in (0, 0.4]")
    require(placement in ("lattice", "random"), "placement", placement, "'lattice' or 'random'")
    d = CHECK["diameter"]
    L = box * d
    if placement == "lattice":
        bodies = jittered_lattice_disks(((0.0, 0.0), (L, L)), d, solid_fraction, density=float(density),
                                        jitter=float(jitter), gap=0.05 * d, seed=seed)
    else:
        bodies = random_bodies(((0.0, 0.0), (L, L)), d, solid_fraction=solid_fraction, density=float(density),
                               gap=0.05 * d, seed=seed)
    md = {"case": "hindered-settling", "placement": placement, "solid_fraction": sum(b.shape.area for b in bodies) / (L * L),
          "diameter": d, "density": density, "fluid_density": CHECK["fluid_density"], "viscosity": viscosity,
          "reference": "Richardson & Zaki (1954): U = U_t eps^n"}
    return _scene(f"hindered-settling-{solid_fraction:g}", bodies, L, L, cells, periodic(), end_time, smoothing,
                  viscosity, cfl, md, void_fraction_estimate)


register("unresolved-particle", "rcfdem_warp.scenes.unresolved", "unresolved_particle",
         "one disk settling on a grid coarser than it, unresolved mode (Di Felice terminal speed)")
register("hindered-settling", "rcfdem_warp.scenes.unresolved", "hindered_settling",
         "homogeneous suspension in a periodic box, unresolved mode (Richardson-Zaki): -p solid_fraction=0.1")
