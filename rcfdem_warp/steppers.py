"""Steppers: what advances a scene by one step (protocol in docs/notes/stepper-protocol.md), and
``build_stepper``, which assembles only what the scene needs."""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from .boundary import SIDES
from .errors import ConfigError
from .fluid import FluidSolver
from .grid import Grid
from .io.vtk import Snapshot
from .scene import Scene


class FluidStepper:
    """A fluid-only scene: one projection step per step."""

    capturable = True

    def __init__(self, scene: Scene, device):
        self.scene = scene
        self.device = wp.get_device(device)
        b = scene.boundaries
        self.grid = Grid(scene.grid, periodic_x=b.periodic_x, periodic_y=b.periodic_y)
        fx, fy = scene.body_force
        if scene.fluid_gravity:
            fx, fy = fx + scene.gravity[0], fy + scene.gravity[1]
        self.fluid = FluidSolver(self.grid, b, scene.fluid, scene.numerics, body_force=(fx, fy), device=self.device,
                                 dtype=scene.dtype)
        self._set_initial_velocity(scene.initial_velocity)
        self._backup = None
        self._failed_seen = {"pressure": 0, "momentum": 0}

    # -- set-up -----------------------------------------------------------------------------------
    def _set_initial_velocity(self, iv) -> None:
        if iv is None:
            self.fluid.fill_velocity_ghosts()
            return
        (xu, yu), (xv, yv) = self.fluid.face_coordinates()
        if callable(iv):
            Xu, Yu = np.meshgrid(xu, yu, indexing="ij")
            Xv, Yv = np.meshgrid(xv, yv, indexing="ij")
            u = np.asarray(iv(Xu, Yu)[0], float) * np.ones_like(Xu)
            v = np.asarray(iv(Xv, Yv)[1], float) * np.ones_like(Xv)
        else:
            u = np.full((len(xu), len(yu)), iv[0])
            v = np.full((len(xv), len(yv)), iv[1])
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v))):
            raise ConfigError("initial_velocity gives non-finite values")
        self.fluid.set_interior("u", u)
        self.fluid.set_interior("v", v)

    def reference_speed(self) -> float:
        """A velocity scale for the first step of a fluid at rest: the largest boundary speed."""
        speeds = [abs(self.scene.boundaries.side(s).speed) for s in SIDES]
        iv = self.scene.initial_velocity
        if iv is not None and not callable(iv):
            speeds.append(math.hypot(*iv))
        return max(speeds)

    # -- protocol ---------------------------------------------------------------------------------
    def prepare(self, t: float, dt: float, dt_prev: float) -> None:
        if self.scene.boundaries.time_dependent:
            self.fluid.update_boundary_values(t + dt)
        self.fluid.set_clock(t, dt, dt_prev)

    def step(self) -> None:
        self.fluid.step()

    def stable_dt(self, cfl: float) -> float:
        st = self.fluid.stats()
        rate = st["cfl_rate"]
        if not math.isfinite(rate):
            return math.nan
        if rate == 0.0:
            uref = self.reference_speed()
            h = self.grid.min_spacing
            rate = uref / h if uref > 0 else 0.0
        dt = self.fluid.stable_dt(cfl, rate=rate)
        if not math.isfinite(dt):  # nothing moves and no velocity scale: a viscous time
            dt = 0.25 * self.grid.min_spacing ** 2 / self.fluid.nu
        return dt

    def health(self) -> list[str]:
        return self.fluid.health(self._failed_seen)

    def diagnostics(self) -> dict:
        st = self.fluid.stats()
        row = {"kinetic_energy": st["kinetic_energy"], "max_speed": st["max_speed"],
               "max_divergence": st["max_divergence"], "cfl_rate": st["cfl_rate"]}
        ps = self.fluid.pressure_solver.stats()
        row.update(pressure_iterations=ps.iterations, pressure_residual=ps.residual,
                   pressure_max_iterations=ps.max_iterations)
        if self.fluid.implicit:
            ms = self.fluid.momentum_solver.stats()
            row.update(momentum_iterations=ms.iterations, momentum_residual=ms.residual)
        return row

    def snapshot(self) -> Snapshot:
        f = self.fluid.centre_fields()
        fields = {"velocity": np.stack([f["u"], f["v"]], axis=-1), "u": f["u"], "v": f["v"], "p": f["p"],
                  "vorticity": f["vorticity"], "divergence": f["divergence"]}
        return Snapshot(fields=fields, x_faces=self.grid.ax.faces, y_faces=self.grid.ay.faces,
                        node_fields={"velocity": self.fluid.node_velocity()})

    def _state(self):
        f = self.fluid
        return [f.u, f.v, f.p, f.phi, f.conv_u, f.conv_v]

    def save_state(self) -> None:
        if self._backup is None:
            self._backup = [wp.empty_like(a) for a in self._state()]
        for src, dst in zip(self._state(), self._backup):
            wp.copy(dst, src)

    def restore_state(self) -> None:
        if self._backup is not None:
            for src, dst in zip(self._backup, self._state()):
                wp.copy(dst, src)

    def state_arrays(self) -> dict:
        f = self.fluid
        return {"u": f.interior("u"), "v": f.interior("v"), "p": f.interior("p"),
                "x_faces": self.grid.ax.faces, "y_faces": self.grid.ay.faces}


def build_stepper(scene: Scene, device):
    """The stepper a scene needs: fluid only, fluid with fixed or prescribed immersed bodies, fluid with
    bodies it moves (the coupled stepper), or dry bodies."""
    if scene.has_fluid and not scene.bodies:
        return FluidStepper(scene, device)
    if scene.has_fluid and scene.bodies:
        from .coupling.stepper import build_coupled_stepper, needs_coupling

        if needs_coupling(scene.bodies):
            return build_coupled_stepper(scene, device)
        try:
            from .ibm.stepper import build_ibm_stepper
        except ModuleNotFoundError as exc:
            raise ConfigError("scenes with immersed bodies need the IBM module, which is not available") from exc
        return build_ibm_stepper(scene, device)
    try:
        from .dem.stepper import build_dem_stepper
    except ModuleNotFoundError as exc:
        raise ConfigError("dry scenes need the DEM module, which is not available") from exc
    return build_dem_stepper(scene, device)
