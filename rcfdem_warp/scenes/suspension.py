"""Many bodies settling through a fluid in a closed box (the seed paper's section 3.5, and larger).

* ``sedimentation-64``: the closed 10 m x 10 m box with no-slip walls, 64 bodies of two sizes
  (``shape = "disk"``: diameters 0.550 and 0.275 m; ``"square"``: sides), rho_f = 1000 kg/m^3,
  density ratio 2.6, normal and shear stiffness 4.8e8 Pa, 480 x 480 cells by default. The seed gives
  the layout only as a figure: here 8 interleaved rows of 8 bodies in the upper half (rows of large
  and small bodies alternating, y = 5.6 to 9.4 m, every other row shifted by half a pitch), each
  position jittered by up to 0.05 m and each square turned by a random angle (``seed``). The seed's
  viscosity is garbled ("0.01 kg/(m s) / 1000 s", VALIDATION.md section 5): mu = 0.01 Pa s would give
  a particle Reynolds number near 1e5, which 480 x 480 cells cannot resolve, while nu = 0.01 m^2/s
  (``viscosity = 10`` Pa s, the default) gives Re ~ 100 at settling speeds near the 2.2 m/s of the
  seed's colour bar; it is a parameter. Contacts: friction angle 20 degrees and restitution 0.1 (the
  seed gives neither).
* ``settling-box``: the generator for larger scenes: ``n_bodies`` or ``solid_fraction`` of disks,
  squares or a mix, with a size distribution, placed at random (``rcfdem_warp.packing``) in the
  upper part of a closed box of ``width`` x ``height``, at ``resolution`` cells per smallest size.
"""

from __future__ import annotations

import math

import numpy as np

from ..bodies import Body
from ..boundary import Boundaries, wall
from ..dem.config import DEMSettings
from ..dem.materials import ContactParams
from ..errors import require
from ..fluid import FluidProperties, FluidSettings
from ..grid import GridSpec, UniformAxis
from ..ibm.settings import IBMSettings
from ..linsolve import SolverSettings
from ..packing import random_bodies
from ..scene import OutputSettings, Scene, TimeSettings
from ..schedule import Schedule
from ..shapes import Disk, square
from ..trig_transform import fft_cells
from . import register
from .coupled import COUPLED_FORCING, GRAVITY, RETRACTION, _coupling, unresolved_mode

__all__ = ["sedimentation_64", "settling_box", "SEED_64"]

SEED_64 = {"box": 10.0, "sizes": (0.550, 0.275), "fluid_density": 1000.0, "density_ratio": 2.6, "stiffness": 4.8e8,
           "cells": 480, "unresolved_cells": 144, "end_time": 15.0}
"""The seed's section 3.5 (VALIDATION.md section 5; SI units)."""


def layout_64(shape: str, seed: int = 0, h: float = 10.0 / 480) -> list[Body]:
    """The 64 bodies of ``sedimentation-64`` (see the module docstring); the rows keep the bodies
    clear of the DEM's walls, which stand 1.75 cells of ``h`` inside the box (squares: 2 cm more, the
    corner allowance of ``coupling.stepper.corner_sink``)."""
    require(shape in ("disk", "square"), "shape", shape, "'disk' or 'square'")
    rng = np.random.default_rng(seed)
    L, (big, small) = SEED_64["box"], SEED_64["sizes"]
    density = SEED_64["density_ratio"] * SEED_64["fluid_density"]
    margin = big / math.sqrt(2) + 2.0 * h + 0.05  # the largest bounding radius, the wall gap, the jitter
    pitch = (L - 2 * margin) / 8
    bodies = []
    for row in range(8):
        size = big if row % 2 == 0 else small
        y = 5.6 + row * (3.8 / 7)
        for col in range(8):  # rows shifted by half a pitch against each other
            x = margin + (col + 0.5 + (0.25 if row % 2 else -0.25)) * pitch + rng.uniform(-0.05, 0.05)
            pos = (float(x), float(y + rng.uniform(-0.05, 0.05)))
            shp = Disk(size / 2) if shape == "disk" else square(size)
            angle = float(rng.uniform(0, math.pi / 2)) if shape == "square" else 0.0
            bodies.append(Body(shape=shp, density=density, position=pos, angle=angle,
                               name=f"{'large' if size == big else 'small'}{len(bodies)}"))
    return bodies


def _box_scene(name, bodies, width, height, cells_x, viscosity, fluid_density, stiffness, friction_angle,
               restitution, end_time, cfl, precision, inner_iterations, outer_iterations, retraction, max_iterations,
               repulsion, vtk_interval, metadata, unresolved=None, dem_safety: float = 0.1) -> Scene:
    h = width / cells_x
    ny = int(round(height / h))
    require(abs(ny * h - height) < 1e-9 * height, "height", height, f"a whole number of cells of {h:g} m")
    contact = ContactParams(kn=float(stiffness), kt=float(stiffness), friction_angle=float(friction_angle),
                            restitution=float(restitution))
    return Scene(
        name=name,
        grid=GridSpec(x=UniformAxis(lo=0.0, hi=width, cells=int(cells_x)), y=UniformAxis(lo=0.0, hi=height, cells=ny)),
        fluid=FluidProperties(density=float(fluid_density), viscosity=float(viscosity)),
        boundaries=Boundaries(left=wall(), right=wall(), bottom=wall(), top=wall()),
        gravity=GRAVITY,
        numerics=FluidSettings(pressure=SolverSettings(kind="auto", tol=1e-6, max_iter=200)),
        time=TimeSettings(end_time=float(end_time), cfl=cfl),
        precision=precision, bodies=tuple(bodies),
        ibm=IBMSettings(inner_iterations=int(inner_iterations), outer_iterations=int(outer_iterations),
                        retraction=float(retraction)),
        dem=DEMSettings(contact=contact, safety=float(dem_safety)),
        coupling=_coupling("strong", "aitken", None, max_iterations, None, None, None, repulsion, 2.0, None,
                           method="resolved" if unresolved is None else "unresolved", unresolved=unresolved),
        outputs=OutputSettings(vtk=Schedule.every_time(vtk_interval) if vtk_interval else None,
                               diagnostics=Schedule.every_iterations(20)),
        metadata=metadata,
    )


DEM_SAFETY_64 = {"disk": 0.1, "square": 0.2}
"""The DEM step of sedimentation-64 as a fraction of its stable limit. Squares take twice the general 0.1
(~16 steps per contact oscillation instead of ~31): their step is 3.5x the disks' shorter (Munjiza's
penalty), and the DEM steps are most of their cost. With 0.2 both layout seeds pass at 480² with
statistics within the seeds' spread of the 0.1 runs (docs/validation.md); in the bed it moves the contact
forces by 0.4 % over 50 fluid steps (docs/benchmarks.md). The disks' bed is more sensitive and keeps 0.1."""


def sedimentation_64(shape: str = "disk", cells: int = SEED_64["cells"], end_time: float = SEED_64["end_time"],
                     viscosity: float = 10.0, friction_angle: float = 20.0, restitution: float = 0.1,
                     seed: int = 0, cfl: float = 0.5, precision: str | None = None,
                     inner_iterations: int = COUPLED_FORCING[0],
                     outer_iterations: int = COUPLED_FORCING[1], retraction: float = RETRACTION,
                     max_iterations: int = 10, repulsion: bool = False, vtk_interval: float | None = 0.1,
                     coupling: str = "resolved", unresolved_cells: int = SEED_64["unresolved_cells"],
                     smoothing: float = 2.0, dem_safety: float | None = None) -> Scene:
    """The seed's 64 settling bodies (see the module docstring); ``coupling = "unresolved"``: the seed's
    unresolved run on ``unresolved_cells`` (144) cells per side, kernel radius ``smoothing`` D (squares
    by their equal-area diameter). ``precision`` None: float32 resolved, float64 unresolved. ``dem_safety``: the DEM
    step as a fraction of its stable limit (``DEMSettings.safety``; None: ``DEM_SAFETY_64`` for the shape)."""
    L = SEED_64["box"]
    um = unresolved_mode(coupling, ((0.0, 0.0), (L, L)), unresolved_cells, smoothing)
    # float32 for the resolved grid; float64 for the unresolved one (small, so it costs nothing, and
    # its volume and momentum balances are checked to round-off); float32 gives the same bed
    # (docs/unresolved.md)
    precision = precision or ("float32" if um is None else "float64")
    require(isinstance(cells, int) and cells >= 120, "cells", cells,
            "at least 120 cells per side (3.3 across a small body: coarser grids lose the pressure solve)")
    require(viscosity > 0, "viscosity", viscosity, "a positive dynamic viscosity in Pa s")
    md = {"case": "sedimentation-64", "coupling": coupling, "shape": shape, "cells": cells, "viscosity": viscosity,
          "kinematic_viscosity": viscosity / SEED_64["fluid_density"], "seed": seed, "sizes": SEED_64["sizes"],
          "density_ratio": SEED_64["density_ratio"],
          "reference": "seed paper section 3.5; VALIDATION.md section 5"}
    name = f"sedimentation-64-{shape}-n{cells}" if um is None else f"sedimentation-64-{shape}-unresolved-n{unresolved_cells}"
    return _box_scene(name, layout_64(shape, seed, L / cells), L, L, cells, viscosity,
                      SEED_64["fluid_density"], SEED_64["stiffness"], friction_angle, restitution, end_time, cfl,
                      precision, inner_iterations, outer_iterations, retraction, max_iterations, repulsion,
                      vtk_interval, md, unresolved=um,
                      dem_safety=DEM_SAFETY_64.get(shape, 0.1) if dem_safety is None else dem_safety)


def settling_box(n_bodies: int | None = None, solid_fraction: float | None = None, shape: str = "disk",
                 square_fraction: float | None = None, size: float = 0.02, size_spread: float = 0.0,
                 width: float = 1.0, height: float = 1.0, fill_from: float = 0.5, resolution: int = 16,
                 density: float = 2600.0, fluid_density: float = 1000.0, viscosity: float = 0.01,
                 stiffness: float = 1e7, friction_angle: float = 20.0, restitution: float = 0.1,
                 end_time: float = 2.0, seed: int = 0, cfl: float = 0.5, precision: str = "float32",
                 retraction: float = RETRACTION, vtk_interval: float | None = 0.05) -> Scene:
    """Many bodies placed at random in the box's upper part (y above ``fill_from`` x height) and left to
    settle. ``size``: diameter or side (m); ``size_spread``: sizes uniform in size x (1 +- spread), in
    five classes; ``resolution``: cells per smallest size. Default: 0.1 solid fraction if neither
    ``n_bodies`` nor ``solid_fraction`` is given."""
    require(0 <= size_spread < 1, "size_spread", size_spread, "a fraction in [0, 1)")
    require(0 <= fill_from < 1, "fill_from", fill_from, "a fraction of the height in [0, 1)")
    if n_bodies is None and solid_fraction is None:
        solid_fraction = 0.1
    classes = np.linspace(1 - size_spread, 1 + size_spread, 5 if size_spread > 0 else 1) * size
    sizes = [[float(s), 1.0] for s in classes]
    h = float(classes.min()) / resolution
    cells_x = fft_cells(int(round(width / h)))  # the pressure's exact FFT solve (docs/fluid.md); h <= size / resolution
    h = width / cells_x
    height = round(height / h) * h
    margin = 3 * h  # the markers' support and the DEM walls stand inside the fluid domain
    region = ((margin, fill_from * height + margin), (width - margin, height - margin))
    share = (region[1][0] - region[0][0]) * (region[1][1] - region[0][1]) / (width * height)
    if solid_fraction is not None:
        require(0 < solid_fraction < share, "solid_fraction", solid_fraction,
                f"a fraction of the box below {share:.3g}: the bodies start above fill_from = {fill_from:g} of its height")
    fraction = None if solid_fraction is None else solid_fraction / share
    bodies = random_bodies(region, sizes, n_bodies=n_bodies, solid_fraction=fraction, shape=shape,
                           square_fraction=square_fraction, density=density, gap=0.1 * float(classes.min()), seed=seed)
    md = {"case": "settling-box", "n_bodies": len(bodies), "solid_fraction": sum(b.shape.area for b in bodies) /
          (width * height), "size": size, "size_spread": size_spread, "resolution": resolution, "seed": seed}
    return _box_scene(f"settling-box-{len(bodies)}", bodies, width, height, cells_x, viscosity, fluid_density,
                      stiffness, friction_angle, restitution, end_time, cfl, precision, IBMSettings.inner_iterations,
                      IBMSettings.outer_iterations, retraction, 10, False, vtk_interval, md)


register("sedimentation-64", "rcfdem_warp.scenes.suspension", "sedimentation_64",
         "64 disks or squares of two sizes settling in a closed box (seed 3.5): -p shape=disk|square")
register("settling-box", "rcfdem_warp.scenes.suspension", "settling_box",
         "many random disks/squares settling in a closed box: -p n_bodies=1000 or -p solid_fraction=0.3")
