"""The unresolved CFD-DEM stepper: particles smaller than (or spread over) the fluid cells, seen by
the fluid through a void fraction and a drag law (docs/unresolved.md; the stepper protocol of
docs/notes/stepper-protocol.md).

One step t^n -> t^{n+1}, explicit coupling (one pass; the drag is integrated over the step in closed
form, so it stays stable when the particle response time m / beta is shorter than dt):

1. at each particle, from u^n, p^n and eps^n: fluid velocity, void fraction, pressure gradient; the
   Di Felice drag averaged over the step, the pressure-gradient force and buoyancy (``particle_forces``);
2. the DEM from t^n to t^{n+1} under those forces (adaptive sub-steps, as in the resolved mode);
   particles that crossed a periodic side are wrapped;
3. eps^{n+1} from the new positions (normalised kernel: the solid volume on the grid is the particles');
4. the drag's reaction spread on the faces (the fluid gets exactly minus the particles' drag);
5. the fluid step with the volume-averaged continuity (``VolumeAveragedFluid``).

All device work without allocation or read-back: the Simulation captures the step in a graph.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import warp as wp

from rcfdem_warp.kernels import coupling as KC
from rcfdem_warp.kernels.ibm_forces import ring_advance
from rcfdem_warp.kernels import unresolved as KU

from ..bodies import Body, Motion
from ..dem.config import DEMSettings
from ..dem.solver import DemSolver
from ..errors import ConfigError
from ..grid import Grid, GridSpec, UniformAxis
from ..io.vtk import Snapshot
from ..shapes import Disk
from ..state_backup import StateBackup
from .fluid import VolumeAveragedFluid
from .settings import KERNEL_MIN_CELLS, MAX_SUPPORT_CELLS, UnresolvedSettings

__all__ = ["UnresolvedStepper", "unresolved_grid", "equivalent_diameter"]

log = logging.getLogger("rcfdem_warp.unresolved")
F64 = wp.float64


def equivalent_diameter(body: Body) -> float:
    """A disk's diameter; for a polygon the diameter of the disk of the same area (the drag law is for
    disks: a stated limitation)."""
    if isinstance(body.shape, Disk):
        return 2.0 * body.shape.radius
    return 2.0 * math.sqrt(body.shape.area / math.pi)


def unresolved_grid(scene, settings: UnresolvedSettings) -> GridSpec:
    """The unresolved grid: ``settings.cells`` over the scene's domain, or the scene's grid (uniform)."""
    gs = scene.grid
    if settings.cells is None:
        g = Grid(gs)
        for name, ax in (("x", g.ax), ("y", g.ay)):
            w = ax.widths
            if w.max() - w.min() > 1e-9 * w.max():
                raise ConfigError(f"grid.{name} is stretched ({w.min():.4g} to {w.max():.4g} m), which the unresolved "
                                  "mode does not allow: give coupling.unresolved.cells = [nx, ny] (a uniform grid "
                                  "over the domain)")
        return gs
    g = Grid(gs)
    (x0, x1), (y0, y1) = (g.ax.faces[0], g.ax.faces[-1]), (g.ay.faces[0], g.ay.faces[-1])
    nx, ny = settings.cells
    return GridSpec(x=UniformAxis(lo=float(x0), hi=float(x1), cells=nx), y=UniformAxis(lo=float(y0), hi=float(y1),
                                                                                      cells=ny))


class UnresolvedStepper:
    """Fluid + free particles, unresolved (void fraction and drag law)."""

    capturable = True

    def __init__(self, scene, device="cpu", history: int = 4096):
        from ..coupling.stepper import domain_walls, gravitational_velocity

        cs = scene.coupling
        us = cs.unresolved if cs.unresolved is not None else UnresolvedSettings()
        self.scene, self.settings = scene, us
        self.device = wp.get_device(device)
        bodies = list(scene.bodies)
        for k, b in enumerate(bodies):
            if not isinstance(b, Body) or b.motion != Motion.FREE:
                what = type(b).__name__ if not isinstance(b, Body) else f"motion = {b.motion.value!r}"
                raise ConfigError(f"bodies[{k}]: {what} is not allowed with coupling.method = 'unresolved': it models "
                                  "free particles only (fixed, prescribed and mounted bodies need the resolved mode)")
        bcs = scene.boundaries
        self.grid = Grid(unresolved_grid(scene, us), bcs.periodic_x, bcs.periodic_y)
        g = self.grid
        hx, hy = float(g.ax.widths[0]), float(g.ay.widths[0])
        h = max(hx, hy)
        self.h = h
        self.diameters = np.array([equivalent_diameter(b) for b in bodies])
        self.kernel_radius = np.maximum(us.smoothing * self.diameters, KERNEL_MIN_CELLS * h)
        self._check_sizes(bodies)
        rho = scene.fluid.density
        self.rho = rho
        self.max_acceleration = max(abs(1.0 - rho / b.density) for b in bodies) * math.hypot(*scene.gravity)
        nu = scene.fluid.kinematic_viscosity
        self.u_ref = max(gravitational_velocity(b, rho, scene.gravity) for b in bodies) or \
            min(nu / d for d in self.diameters)
        ts = scene.time
        self.dt_bound = float(ts.dt or ts.dt_max or ts.cfl * h / self.u_ref)
        dems = scene.dem if scene.dem is not None else DEMSettings()
        walls = dems.all_walls() or (domain_walls(g, bcs, 0.0) if cs.domain_walls else ())
        self.dem = DemSolver(bodies, contact=dems.contact, wall_contact=dems.wall_contact, walls=walls,
                             gravity=scene.gravity, device=self.device, dt=dems.dt, safety=dems.safety,
                             broad_phase=dems.broad_phase, max_initial_overlap=dems.max_initial_overlap,
                             dt_unlimited=self.dt_bound,
                             period=(g.ax.length if g.ax.periodic else 0.0, g.ay.length if g.ay.periodic else 0.0))
        dm = self.dem.model
        n = dm.body_count
        self.count = n
        # a periodic suspension's weight is carried by a mean pressure gradient, which a periodic p lacks
        area_dom = g.ax.length * g.ay.length
        excess = sum((b.density - rho) * b.shape.area for b in bodies) / area_dom  # kg/m^3 of the mixture
        gvec = np.asarray(scene.gravity, dtype=float)
        mean_grad = np.array([excess * gvec[0] if g.ax.periodic else 0.0, excess * gvec[1] if g.ay.periodic else 0.0])
        self.mean_gradient = wp.vec2d(*mean_grad)  # Pa/m
        fb = np.asarray(scene.body_force, dtype=float) - mean_grad / rho
        if scene.fluid_gravity:
            fb = fb + gvec
        self.fluid = VolumeAveragedFluid(g, bcs, scene.fluid, scene.numerics, body_force=tuple(fb), device=self.device,
                                         dtype=scene.dtype)
        self.fluid.set_initial_velocity(scene.initial_velocity)
        d = self.device
        self.ugrid = KU.UGrid()
        self.ugrid.x0, self.ugrid.y0 = F64(g.ax.faces[0]), F64(g.ay.faces[0])
        self.ugrid.hx, self.ugrid.hy = F64(hx), F64(hy)
        self.ugrid.nx, self.ugrid.ny = g.nx, g.ny
        self.ugrid.px, self.ugrid.py = int(g.ax.periodic), int(g.ay.periodic)
        self.radius = wp.array(self.kernel_radius, dtype=wp.float64, device=d)
        self.diameter = wp.array(self.diameters, dtype=wp.float64, device=d)
        self.area = wp.array(dm.area_np[:n], dtype=wp.float64, device=d)
        self.solid = wp.zeros((g.nx, g.ny), dtype=wp.float64, device=d)
        self.ustats = wp.array([0.0, 1.0, 0.0, 1.0], dtype=wp.float64, device=d)
        self.drag = wp.zeros(n, dtype=wp.vec2d, device=d)
        self.sample = wp.zeros((n, 6), dtype=wp.float64, device=d)
        self.exchange = wp.zeros(2, dtype=wp.float64, device=d)  # what the faces received this step (N/m)
        self.cstats = wp.array(np.r_[1.0, 1.0, np.zeros(3), 1.0, np.zeros(KC.CSTAT_COUNT - 6)], dtype=wp.float64,
                               device=d)  # one pass, "converged": the record layout of the coupled stepper
        self.zero_torque = wp.zeros(n, dtype=wp.float64, device=d)
        self.history_capacity = int(history)
        self.rec = wp.zeros((self.history_capacity, KC.RECORD_HEAD + KC.RECORD_PER_BODY * n), dtype=wp.float64,
                            device=d)
        self.rec_counter = wp.zeros(1, dtype=wp.int32, device=d)
        self._rec_read = 0
        self.history_lost = 0
        self._failed_seen: dict[str, int] = {}
        self._clipped_seen = 0.0
        self._backup = StateBackup()
        self.solid_volume = float(dm.area_np[:n].sum())
        self._void_fraction()
        wp.copy(self.fluid.eps_old, self.fluid.eps)
        log.info("unresolved: %d particles, %d x %d cells (h = %.4g m), kernel radius %.3g-%.3g m, drag %s",
                 n, g.nx, g.ny, h, self.kernel_radius.min(), self.kernel_radius.max(), us.drag)

    def _check_sizes(self, bodies) -> None:
        g, us = self.grid, self.settings
        for k, b in enumerate(bodies):
            R, d = self.kernel_radius[k], self.diameters[k]
            cells = 2.0 * R / self.h
            if cells > MAX_SUPPORT_CELLS:
                raise ConfigError(
                    f"bodies[{k}]: diameter {d:.4g} m is {d / self.h:.3g} cells of the unresolved grid (h = {self.h:.4g} m); "
                    f"its kernel of radius {us.smoothing:g} d spans {cells:.0f} cells, above the limit "
                    f"{MAX_SUPPORT_CELLS}: the grid cannot average a body this large at this cost (limit d/h <= "
                    f"{MAX_SUPPORT_CELLS / (2 * us.smoothing):.3g}); use coarser coupling.unresolved.cells or the "
                    "resolved mode")
            for name, ax in (("x", g.ax), ("y", g.ay)):
                if R > 0.5 * ax.length:
                    raise ConfigError(
                        f"bodies[{k}]: diameter {d:.4g} m needs a kernel of radius {R:.4g} m, more than half the "
                        f"domain's {name} extent ({ax.length:.4g} m): the unresolved mode cannot average a body "
                        f"this large in this domain (limit d <= {ax.length / (2 * us.smoothing):.4g} m at smoothing "
                        f"{us.smoothing:g}); use the resolved mode")

    # ---------------------------------------------------------------------------------------------
    def _faces(self):
        return (*self.fluid.u_faces, *self.fluid.v_faces)

    def _void_fraction(self) -> None:
        fl, d, n = self.fluid, self.device, self.count
        self.solid.zero_()
        wp.launch(KU.reset_step_stats, dim=1, inputs=[self.ustats], device=d)
        st = self.dem.state
        wp.launch(KU.spread_solid, dim=n, inputs=[st.x, self.area, self.radius, self.ugrid, self.solid], device=d)
        wp.launch(KU.void_fraction, dim=(self.grid.nx, self.grid.ny),
                  inputs=[self.solid, F64(self.settings.min_void_fraction), fl.eps, self.ustats], device=d)
        wp.launch(KU.face_void_fraction, dim=(self.grid.nx + 1, self.grid.ny + 1),
                  inputs=[fl.eps, self.ugrid.px, self.ugrid.py, fl.eps_x, fl.eps_y], device=d)

    # stepper protocol ---------------------------------------------------------------------------------
    def prepare(self, t: float, dt: float, dt_prev: float) -> None:
        self.fluid.set_clock(t, dt, dt_prev)
        if self.fluid.bcs.time_dependent:
            self.fluid.update_boundary_values(t + dt)

    @property
    def graph_key(self) -> tuple:
        return self.fluid.graph_key

    def step(self) -> None:
        fl, d, n, dm, st = self.fluid, self.device, self.count, self.dem.model, self.dem.state
        u0, u1, v0, v1 = self._faces()
        wp.launch(KU.particle_forces, dim=n,
                  inputs=[self.ugrid, fl.u, fl.v, fl.p, fl.eps, fl.gx, fl.gy, u0, u1, v0, v1, self.radius,
                          self.diameter, self.area, dm.mass, dm.inv_mass, F64(self.rho), F64(fl.nu),
                          wp.vec2d(*self.scene.gravity), self.mean_gradient, int(self.settings.pressure_force),
                          int(self.settings.void_fraction_estimate == "hard_disk"), fl.clock, st.x, st.v,
                          st.contact_force, st.fluid_force, self.drag, self.sample], device=d)
        self.dem.run_adaptive(fl.clock, 1)
        if self.ugrid.px or self.ugrid.py:
            wp.launch(KU.wrap_positions, dim=n, inputs=[self.ugrid, st.x], device=d)
        wp.copy(fl.eps_old, fl.eps)
        self._void_fraction()
        fl.force_u.zero_()
        fl.force_v.zero_()
        self.exchange.zero_()
        wp.launch(KU.spread_exchange, dim=n,
                  inputs=[self.ugrid, st.x, self.radius, self.drag, F64(self.rho), fl.eps_x, fl.eps_y, u0, u1, v0, v1,
                          fl.force_u, fl.force_v, self.exchange], device=d)
        fl.predict()
        fl.advance_momentum()
        fl.project()
        wp.launch(KC.record_coupled_step, dim=max(n, 1),
                  inputs=[fl.clock, self.cstats, n, st.x, st.theta, st.v, st.omega, st.fluid_force, self.zero_torque,
                          st.contact_force, st.contact_torque, self.rec_counter, self.rec], device=d)
        wp.launch(ring_advance, dim=1, inputs=[self.rec_counter], device=d)

    def reference_speed(self) -> float:
        return self.u_ref

    def body_speed(self) -> float:
        n = self.count
        v = self.dem.state.v.numpy()[:n]
        return float(np.max(np.linalg.norm(v, axis=1))) if n else 0.0

    def stable_dt(self, cfl: float = 0.5) -> float:
        """The fluid's CFL step, with particles moving at most cfl * h per step, counting the speed they can
        gain within it: (|v| + a dt) dt <= cfl h with a = |1 - rho_f / rho_s| |g| (a particle at rest in a
        flow whose own CFL step is long would otherwise take one step of free fall)."""
        v = self.body_speed()
        dt = self.fluid.stable_step(cfl, self.u_ref, v, self.h)
        a = self.max_acceleration
        if a > 0 and math.isfinite(dt):
            dt = min(dt, (-v + math.sqrt(v * v + 4.0 * a * cfl * self.h)) / (2.0 * a))
        return dt

    def health(self) -> list[str]:
        msgs = self.fluid.health(self._failed_seen) + self.dem.health_messages()
        s = self.ustats.numpy()
        total = float(s[KU.STAT_CLIPPED_TOTAL])
        # warned at the first clip, then each time the total doubles: a bed at the floor clips every step
        if total > 2.0 * self._clipped_seen:
            log.warning("unresolved: the void fraction fell below coupling.unresolved.min_void_fraction = %g in %d "
                        "cell-steps so far (lowest %.3g) and was clipped there: the solid volume is not conserved in "
                        "those cells; use a larger coupling.unresolved.smoothing", self.settings.min_void_fraction,
                        int(total), s[KU.STAT_MIN_EPS_EVER])
            self._clipped_seen = total
        if not np.all(np.isfinite(self.dem.state.fluid_force.numpy())):
            msgs.append("unresolved: particle forces are not finite (the flow diverged)")
        return msgs

    # what the Simulation and the checks read ------------------------------------------------------------
    def balance(self) -> dict:
        """The checks of the method now (host read): solid volume on the grid against the particles'
        (relative), and the momentum the faces received this step plus the particles' drag (N/m)."""
        g = self.grid
        eps = self.fluid.eps.numpy()
        vol = float(((1.0 - eps) * np.outer(g.ax.widths, g.ay.widths)).sum())
        drag = self.drag.numpy()[:self.count].sum(axis=0)
        exch = self.exchange.numpy()
        return {"solid_volume_error": (vol - self.solid_volume) / self.solid_volume,
                "momentum_balance": np.abs(exch + drag), "drag_total": drag, "min_void_fraction": float(eps.min())}

    def volume_flux(self) -> np.ndarray:
        """The mixture's mean volume flux (fluid eps u plus particles' A v over the domain, m/s): the
        velocity of the zero-volume-flux frame in which hindered settling speeds are defined (host read)."""
        fl, g = self.fluid, self.grid
        u, v = fl.interior("u"), fl.interior("v")
        ex, ey = fl.eps_x.numpy(), fl.eps_y.numpy()
        dxf = np.diff(np.r_[g.ax.faces[0], g.ax.centres, g.ax.faces[-1]])[:, None]  # face control widths
        dyf = np.diff(np.r_[g.ay.faces[0], g.ay.centres, g.ay.faces[-1]])[None, :]
        wx, wy = g.ay.widths[None, :], g.ax.widths[:, None]
        if g.ax.periodic:  # faces 0 and nx are one face
            ex, u, dxf = ex[:-1], u[:-1], np.full((g.nx, 1), g.ax.widths[0])
        if g.ay.periodic:
            ey, v, dyf = ey[:, :-1], v[:, :-1], np.full((1, g.ny), g.ay.widths[0])
        area = g.ax.length * g.ay.length
        n = self.count
        a = self.dem.model.area_np[:n, None]
        vp = self.dem.state.v.numpy()[:n]
        return np.array([(ex * u * dxf * wx).sum(), (ey * v * wy * dyf).sum()]) / area + (a * vp).sum(axis=0) / area

    def continuity_residual(self) -> float:
        """max |div(eps u) + (eps - eps_old) / dt| over the cells (1/s; host arrays)."""
        fl, g = self.fluid, self.grid
        dt = float(fl.clock.numpy()[1])
        if dt <= 0:
            return 0.0
        u, v = fl.interior("u"), fl.interior("v")
        ex, ey = fl.eps_x.numpy(), fl.eps_y.numpy()
        dx, dy = g.ax.widths[:, None], g.ay.widths[None, :]
        div = (np.diff(ex * u, axis=0) / dx + np.diff(ey * v, axis=1) / dy
               + (fl.eps.numpy() - fl.eps_old.numpy()) / dt)
        return float(np.abs(div).max())

    def diagnostics(self) -> dict:
        out = self.fluid.diagnostics()
        n, st = self.count, self.dem.state
        b = self.balance()
        s = self.sample.numpy()[:n]
        s_stats = self.ustats.numpy()
        out.update(min_void_fraction=b["min_void_fraction"], solid_volume_error=b["solid_volume_error"],
                   momentum_balance=float(np.max(b["momentum_balance"])), clipped_cells=float(s_stats[KU.STAT_CLIPPED]),
                   continuity_residual=self.continuity_residual(),
                   body_position=st.x.numpy()[:n].copy(), body_angle=st.theta.numpy()[:n].copy(),
                   body_velocity=st.v.numpy()[:n].copy(), body_angular_velocity=st.omega.numpy()[:n].copy(),
                   body_force=st.fluid_force.numpy()[:n].copy(), body_drag=self.drag.numpy()[:n].copy(),
                   body_contact_force=st.contact_force.numpy()[:n].copy(), body_fluid_velocity=s[:, 0:2].copy(),
                   body_void_fraction=s[:, 2].copy(), body_slip=s[:, 3].copy(), body_reynolds=s[:, 4].copy())
        return out

    def body_forces(self):
        n = self.count
        return self.dem.state.fluid_force.numpy()[:n].copy(), np.zeros(n)

    def snapshot(self) -> Snapshot:
        from ..ibm.bodies import body_outline

        f = self.fluid.centre_fields()
        fields = {"velocity": np.stack([f["u"], f["v"]], axis=-1), "p": f["p"], "vorticity": f["vorticity"],
                  "void_fraction": self.fluid.eps.numpy().copy()}
        n, st = self.count, self.dem.state
        x, th = st.x.numpy()[:n], st.theta.numpy()[:n]
        outlines = [b.shape.world_points(body_outline(b.shape), x[k], th[k]) for k, b in enumerate(self.scene.bodies)]
        return Snapshot(fields=fields, x_faces=self.grid.ax.faces, y_faces=self.grid.ay.faces, bodies=outlines,
                        node_fields={"velocity": self.fluid.node_velocity()},
                        body_data={"body_id": np.arange(n), "force": st.fluid_force.numpy()[:n],
                                   "velocity": st.v.numpy()[:n], "drag": self.drag.numpy()[:n]})

    def drain_records(self) -> dict[str, np.ndarray]:
        """Per-step records since the last drain (the coupled stepper's layout; torques are zero)."""
        from ..coupling.stepper import decode_records
        from ..ibm.stepper import drain_ring

        rows, self._rec_read, lost = drain_ring(self.rec_counter, self.rec, self._rec_read)
        self.history_lost += lost
        return decode_records(rows, self.count)

    # -- state ------------------------------------------------------------------------------------------
    def _state_arrays_device(self) -> dict:
        fl, st = self.fluid, self.dem.state
        arrs = fl.state_arrays_device()
        arrs.update(eps=fl.eps, eps_old=fl.eps_old, eps_x=fl.eps_x, eps_y=fl.eps_y)
        for name in st.SAVED:
            arrs["dem_" + name] = getattr(st, name)
        return arrs

    def save_state(self) -> None:
        self._backup.save(self._state_arrays_device())

    def restore_state(self) -> None:
        self._backup.restore(self._state_arrays_device())

    def state_arrays(self) -> dict:
        out = {k: a.numpy().copy() for k, a in self._state_arrays_device().items()}
        out["x_faces"], out["y_faces"] = self.grid.ax.faces, self.grid.ay.faces
        return out


def build_unresolved_stepper(scene, device) -> UnresolvedStepper:
    return UnresolvedStepper(scene, device)
