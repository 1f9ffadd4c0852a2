"""Fluid-only built-in scenes: cavity, Taylor-Green, Poiseuille, Couette."""

from __future__ import annotations

import math

import numpy as np

from ..boundary import Boundaries, periodic, wall
from ..errors import require
from ..fluid import FluidProperties, FluidSettings
from ..grid import GridSpec
from ..linsolve import SolverSettings
from ..scene import OutputSettings, Scene, TimeSettings
from ..schedule import Schedule


MIN_CELLS = {"cavity": 8, "taylor-green": 8, "poiseuille": 4, "couette": 4}
"""The coarsest grid (cells per side) each scene accepts."""


def _positive(**values) -> None:
    for name, v in values.items():
        require(v > 0, name, v, "a positive number")


def _cells(n: int, minimum: int, why: str) -> None:
    require(n >= minimum, "n", n, f"at least {minimum} cells per side ({why})")


def _end(end_time) -> None:
    require(end_time is None or end_time > 0, "end_time", end_time, "a positive time")


def lid_driven_cavity(re: float = 100.0, n: int = 64, end_time: float | None = None, lid_speed: float = 1.0,
                      precision: str = "float32", cfl: float = 0.5, pressure: str = "auto",
                      steady_tolerance: float | None = 1e-4, vtk_interval: float | None = None,
                      diffusion: str = "crank_nicolson", momentum_solver: str = "auto") -> Scene:
    """Unit square, lid moving at ``lid_speed`` along +x on top; Re = U L / nu (rho = 1)."""
    _positive(re=re, lid_speed=lid_speed, cfl=cfl)
    _cells(n, MIN_CELLS["cavity"], "the primary vortex needs 8 cells per side")
    _end(end_time)
    if end_time is None:
        end_time = 15.0 if re <= 100 else (30.0 if re <= 400 else 60.0)
    if vtk_interval is None:  # enough frames to animate (the run may stop earlier, at steady state)
        vtk_interval = max(end_time / 30.0, 0.1)  # 0.5 for the default 15 (in units of L / U)
    return Scene(
        name=f"cavity-re{re:g}",
        grid=GridSpec.uniform(n, n),
        fluid=FluidProperties(density=1.0, viscosity=lid_speed * 1.0 / re),
        boundaries=Boundaries.closed_box(lid_speed=lid_speed),
        numerics=FluidSettings(pressure=SolverSettings(kind=pressure, tol=1e-5), diffusion=diffusion,
                               momentum_solver=momentum_solver),
        time=TimeSettings(end_time=end_time, cfl=cfl, steady_tolerance=steady_tolerance),
        precision=precision,
        outputs=OutputSettings(vtk=Schedule.every_time(vtk_interval) if vtk_interval else None,
                               diagnostics=Schedule.every_iterations(20)),
        metadata={"case": "cavity", "re": re, "reference": "Ghia, Ghia & Shin (1982)"},
    )


def taylor_green(n: int = 64, nu: float = 0.1, end_time: float = 1.0, precision: str = "float64",
                 dt: float | None = None, cfl: float = 0.5) -> Scene:
    """Periodic [0, 2pi]^2: u = -cos x sin y F, v = sin x cos y F, p = -(cos 2x + cos 2y) F^2 / 4, F = exp(-2 nu t)."""
    _positive(nu=nu, cfl=cfl)
    _cells(n, MIN_CELLS["taylor-green"], "one wavelength of the vortex needs 8 cells")
    _end(end_time)
    require(dt is None or dt > 0, "dt", dt, "a positive time step, or none for the CFL-limited step")
    L = 2 * math.pi

    def velocity(x, y):
        return -np.cos(x) * np.sin(y), np.sin(x) * np.cos(y)

    velocity.__name__ = "taylor_green_velocity"
    return Scene(
        name="taylor-green",
        grid=GridSpec.uniform(n, n, L, L),
        fluid=FluidProperties(density=1.0, viscosity=nu),
        boundaries=Boundaries.all_periodic(),
        numerics=FluidSettings(pressure=SolverSettings(kind="auto", tol=1e-10), momentum_tol=1e-12),
        time=TimeSettings(end_time=end_time, dt=dt, cfl=cfl, dt_max=0.05),
        precision=precision,
        initial_velocity=velocity,
        metadata={"case": "taylor-green", "nu": nu},
    )


def poiseuille(n: int = 16, length: float = 1.0, height: float = 1.0, nu: float = 0.1, dpdx: float = -1.0,
               end_time: float | None = None, precision: str = "float64") -> Scene:
    """Periodic in x, no-slip walls at y = 0, h, driven by -dp/dx: u = (-dpdx/(2 mu)) y (h - y)."""
    _positive(length=length, height=height, nu=nu)
    _cells(n, MIN_CELLS["poiseuille"], "the parabola needs 4 cells across the channel")
    _end(end_time)
    tau = height**2 / nu
    return Scene(
        name="poiseuille",
        grid=GridSpec.uniform(max(4, n // 4), n, length, height),
        fluid=FluidProperties(density=1.0, viscosity=nu),
        boundaries=Boundaries(left=periodic(), right=periodic(), bottom=wall(), top=wall()),
        body_force=(-dpdx, 0.0),
        numerics=FluidSettings(pressure=SolverSettings(kind="auto", tol=1e-10), momentum_tol=1e-12),
        time=TimeSettings(end_time=end_time or 2.0 * tau, cfl=0.5, dt_max=0.05 * tau),
        precision=precision,
        outputs=OutputSettings(diagnostics=Schedule.every_iterations(50)),
        metadata={"case": "poiseuille", "dpdx": dpdx, "height": height},
    )


def couette(n: int = 16, height: float = 1.0, nu: float = 0.1, wall_speed: float = 1.0,
            end_time: float | None = None, precision: str = "float64") -> Scene:
    """Periodic in x, fixed wall at y = 0, wall moving at ``wall_speed`` at y = h: u = U y / h."""
    _positive(height=height, nu=nu)
    _cells(n, MIN_CELLS["couette"], "the linear profile needs 4 cells across the gap")
    _end(end_time)
    tau = height**2 / nu
    return Scene(
        name="couette",
        grid=GridSpec.uniform(max(4, n // 4), n, 1.0, height),
        fluid=FluidProperties(density=1.0, viscosity=nu),
        boundaries=Boundaries(left=periodic(), right=periodic(), bottom=wall(), top=wall(wall_speed)),
        numerics=FluidSettings(pressure=SolverSettings(kind="auto", tol=1e-10), momentum_tol=1e-12),
        time=TimeSettings(end_time=end_time or 2.0 * tau, cfl=0.5, dt_max=0.05 * tau),
        precision=precision,
        outputs=OutputSettings(diagnostics=Schedule.every_iterations(50)),
        metadata={"case": "couette", "wall_speed": wall_speed, "height": height},
    )
