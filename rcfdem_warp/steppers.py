"""Steppers: what advances a scene by one step (protocol in docs/notes/stepper-protocol.md), and
``build_stepper``, which assembles only what the scene needs."""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from .boundary import SIDES
from .fluid import FluidSolver
from .grid import Grid
from .io.vtk import Snapshot
from .scene import Scene
from .state_backup import StateBackup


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
        self.fluid.set_initial_velocity(scene.initial_velocity)
        self._backup = StateBackup()
        self._failed_seen = {"pressure": 0, "momentum": 0}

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

    @property
    def graph_key(self) -> tuple:
        return self.fluid.graph_key

    def stable_dt(self, cfl: float) -> float:
        return self.fluid.stable_step(cfl, self.reference_speed())

    def health(self) -> list[str]:
        return self.fluid.health(self._failed_seen)

    def diagnostics(self) -> dict:
        return self.fluid.diagnostics()

    def snapshot(self) -> Snapshot:
        f = self.fluid.centre_fields()
        fields = {"velocity": np.stack([f["u"], f["v"]], axis=-1), "u": f["u"], "v": f["v"], "p": f["p"],
                  "vorticity": f["vorticity"], "divergence": f["divergence"]}
        return Snapshot(fields=fields, x_faces=self.grid.ax.faces, y_faces=self.grid.ay.faces,
                        node_fields={"velocity": self.fluid.node_velocity()})

    def save_state(self) -> None:
        self._backup.save(self.fluid.state_arrays_device())

    def restore_state(self) -> None:
        self._backup.restore(self.fluid.state_arrays_device())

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

        from .ibm.stepper import build_ibm_stepper

        if needs_coupling(scene.bodies):
            if scene.coupling is not None and scene.coupling.method.value == "unresolved":
                from .unresolved.stepper import build_unresolved_stepper

                return build_unresolved_stepper(scene, device)
            return build_coupled_stepper(scene, device)
        return build_ibm_stepper(scene, device)
    from .dem.stepper import build_dem_stepper

    return build_dem_stepper(scene, device)
