"""The coupled stepper: fluid, immersed boundary and DEM in the iterative partitioned loop of the seed
paper's section 2.5 (the stepper protocol of docs/notes/stepper-protocol.md; method: docs/coupling.md).

One step t^n -> t^{n+1}:

1. save the bodies' state delta^n (the DEM state, contact history included: device copies);
2. the fluid predictor u*_K from u^n and p^n, once (``IBMStepper.begin_step``);
3. the first estimate delta^{n+1,0}: the DEM from delta^n with the force of the last step;
4. iteration k = 1, 2, ... (``wp.capture_while`` on a device flag, at most ``max_iterations``):
   a. the immersed-boundary correction from u*_K and p^n with the markers placed and moving as
      delta^{n+1,k-1} (multi-direct forcing and the outer pressure loop, as for fixed bodies), and
      the hydrodynamic force and torque F^k on each body (Eq. 33), plus the optional repulsion;
   b. the relaxed force G^k = G^{k-1} + w (F^k - G^{k-1}) (constant w or Aitken's, per body, started
      from the factor the last step ended with);
   c. the DEM from delta^n with G^k, sub-stepping the contacts inside dt: delta^{n+1,k};
   d. converged when the change of position, velocity (Eq. 41) and force are each within their
      tolerance (physical units); a step that reaches the cap is counted and reported;
5. the step's record (iterations, residuals, per-body state and forces) into a device ring buffer.

The DEM state is the only body state: the markers are placed from its arrays every iteration, so
the IBM and the DEM cannot disagree. Everything in a step is device work without allocation or
read-back, so the Simulation captures it in one graph.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import warp as wp

from rcfdem_warp.kernels import coupling as KC
from rcfdem_warp.kernels.ibm_forces import ring_advance

from ..bodies import Body, Motion
from ..boundary import SIDES, BoundaryKind
from ..dem.bodies import Wall
from ..dem.config import DEMSettings
from ..dem.solver import DemSolver
from ..errors import ConfigError, SimulationError
from ..grid import Grid
from ..ibm.lattice import uniform_region
from ..ibm.settings import DELTA_HALF_WIDTH, IBMSettings, InternalMomentum
from ..ibm.stepper import IBMStepper, boundary_and_body_speed
from ..launch import loop_flag
from .settings import CouplingMode, CouplingSettings, Relaxation

__all__ = ["CoupledStepper", "build_coupled_stepper", "COUPLED_MOTIONS", "coupled_dem_solver", "decode_records"]

log = logging.getLogger("rcfdem_warp.coupling")

F64 = wp.float64
COUPLED_MOTIONS = (Motion.FREE, Motion.MOUNTED, Motion.FIXED, Motion.PRESCRIBED)
MOVED_BY_FLUID = (Motion.FREE, Motion.MOUNTED)
SOLID_SIDES = (BoundaryKind.WALL, BoundaryKind.MOVING_WALL, BoundaryKind.SLIP)
AITKEN_MIN = 0.01  # smallest dynamic factor (a negative or tiny Aitken estimate would stall the loop)


def needs_coupling(bodies) -> bool:
    """Whether a scene's bodies include one that the fluid moves."""
    return any(isinstance(b, Body) and b.motion in MOVED_BY_FLUID for b in bodies)


def gravitational_velocity(body: Body, rho_f: float, gravity) -> float:
    """sqrt(|rho_s / rho_f - 1| |g| D): the speed scale of a body settling or rising under gravity."""
    g = math.hypot(*gravity)
    return math.sqrt(abs(body.density / rho_f - 1.0) * g * 2.0 * body.shape.bounding_radius)


def corner_sink(bodies, speed: float, kp: float) -> float:
    """How deep (m) a right-angle corner of the heaviest moving polygon sinks into a wall when it hits
    it head-on at ``speed``: its kinetic energy 1/2 m v^2 taken up by the Munjiza corner energy
    2 kp h^3 / R (docs/dem.md: F ~ 6 kp h^2 / H; R the bounding radius), h = (m v^2 R / (4 kp))^(1/3).
    The DEM gives this depth within 0.3 % (``tests/test_suspension.py``). Disks (linear springs) sink far
    less: 0 for them."""
    sink = 0.0
    for b in bodies:
        if b.motion in MOVED_BY_FLUID and b.shape.kind != "disk":
            m, r = b.density * b.shape.area, b.shape.bounding_radius
            sink = max(sink, (m * speed * speed * r / (4.0 * kp)) ** (1.0 / 3.0))
    return sink


def domain_walls(grid: Grid, boundaries, gap: float) -> tuple[Wall, ...]:
    """DEM walls at the solid sides of the fluid domain, ``gap`` (m) inside it."""
    x0, x1 = float(grid.ax.faces[0]), float(grid.ax.faces[-1])
    y0, y1 = float(grid.ay.faces[0]), float(grid.ay.faces[-1])
    where = {"left": ((x0 + gap, y0), (1.0, 0.0)), "right": ((x1 - gap, y0), (-1.0, 0.0)),
             "bottom": ((x0, y0 + gap), (0.0, 1.0)), "top": ((x0, y1 - gap), (0.0, -1.0))}
    return tuple(Wall(point=where[s][0], normal=where[s][1], name=f"{s} wall")
                 for s in SIDES if boundaries.side(s).kind in SOLID_SIDES)


def coupled_dem_solver(scene, bodies, grid: Grid, device, **dem_kw):
    """The DEM of a coupled scene: its walls (the scene's, or the domain's solid sides ``wall_gap`` inside:
    the markers' delta support, a quarter cell and a polygon corner's sink) and its largest step. Returns
    (solver, the reference speed u_ref, the largest fluid step dt_bound, wall_gap); ``dem_kw`` for DemSolver
    (a benchmark's pass settings)."""
    cs = scene.coupling if scene.coupling is not None else CouplingSettings()
    ibm = scene.ibm if scene.ibm is not None else IBMSettings()
    dems = scene.dem if scene.dem is not None else DEMSettings()
    bcs = scene.boundaries
    h = uniform_region(grid).h
    rho_f = scene.fluid.density
    moved = [b for b in bodies if b.motion in MOVED_BY_FLUID]
    nu = scene.fluid.kinematic_viscosity
    u_ref = (ibm.reference_velocity
             or max([boundary_and_body_speed(bcs, bodies)] + [gravitational_velocity(b, rho_f, scene.gravity)
                                                              for b in moved])
             or min(nu / (2.0 * b.shape.bounding_radius) for b in moved))  # nothing drives: viscous scale
    ts = scene.time
    dt_bound = float(ts.dt or ts.dt_max or ts.cfl * h / u_ref)
    walls = dems.all_walls()
    if cs.wall_gap is not None:
        wall_gap = cs.wall_gap * h
    else:  # the markers' delta support, a quarter cell, and room for a polygon's corner to sink: a
        # head-on hit at twice the speed scale (seed 3.5's large squares: 2.0 cm; a body thrown against
        # the wall by the bed, spinning, sank 1.3 cm at 240 x 240)
        kp = (dems.wall_contact or dems.contact).kp
        speed = max([u_ref] + [gravitational_velocity(b, rho_f, scene.gravity) for b in moved])
        wall_gap = (DELTA_HALF_WIDTH[ibm.delta] + 0.25) * h + corner_sink(bodies, 2.0 * speed, kp)
    if not walls and cs.domain_walls:
        walls = domain_walls(grid, bcs, wall_gap)
    kw = dict(dt=dems.dt, safety=dems.safety, broad_phase=dems.broad_phase,
              max_initial_overlap=dems.max_initial_overlap)
    kw.update(dem_kw)
    dem = DemSolver(bodies, contact=dems.contact, wall_contact=dems.wall_contact, walls=walls,
                    gravity=scene.gravity, device=device, dt_unlimited=dt_bound, **kw)
    return dem, u_ref, dt_bound, wall_gap


def decode_records(rows: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """The per-step records of kernels/coupling.py record_coupled_step as named arrays (per body: (steps, n[, 2]))."""
    H, P = KC.RECORD_HEAD, KC.RECORD_PER_BODY
    per = rows[:, H:].reshape(len(rows), n, P)
    return {"time": rows[:, 0], "coupling_iterations": rows[:, 1], "coupling_converged": rows[:, 2],
            "coupling_residual_position": rows[:, 3], "coupling_residual_velocity": rows[:, 4],
            "coupling_residual_force": rows[:, 5], "coupling_relaxation": rows[:, 6],
            "body_position": per[:, :, 0:2], "body_angle": per[:, :, 2], "body_velocity": per[:, :, 3:5],
            "body_angular_velocity": per[:, :, 5], "body_force": per[:, :, 6:8], "body_torque": per[:, :, 8],
            "body_contact_force": per[:, :, 9:11], "body_contact_torque": per[:, :, 11]}


class CoupledStepper(IBMStepper):
    """Fluid + immersed bodies of which at least one is moved by the fluid (free or mounted)."""

    capturable = True

    def __init__(self, scene, device="cpu", history: int = 4096):
        cs = scene.coupling if scene.coupling is not None else CouplingSettings()
        if not isinstance(cs, CouplingSettings):
            raise ConfigError(f"coupling = {cs!r} is not allowed: a CouplingSettings or None")
        ibm = scene.ibm if scene.ibm is not None else IBMSettings()
        dems = scene.dem if scene.dem is not None else DEMSettings()
        if not isinstance(dems, DEMSettings):
            raise ConfigError(f"dem = {dems!r} is not allowed: a DEMSettings or None")
        bodies = list(scene.bodies)
        for k, b in enumerate(bodies):
            if not isinstance(b, Body):
                raise ConfigError(f"bodies[{k}] = {type(b).__name__} is not allowed in a coupled scene: a "
                                  "rcfdem_warp.bodies.Body (body groups run in dry scenes)")
        self.coupling = cs
        bcs = scene.boundaries
        grid = Grid(scene.grid, bcs.periodic_x, bcs.periodic_y)
        rho_f = scene.fluid.density
        moved = [b for b in bodies if b.motion in MOVED_BY_FLUID]
        # dt_bound: the largest fluid step this run takes (fixed dt, dt_max, or the CFL step at u_ref)
        self.dem, u_ref, self.dt_bound, self.wall_gap = coupled_dem_solver(scene, bodies, grid, device)
        # DEM steps per fluid step: a fixed count, or adaptive (DemSolver.run_adaptive: DEM steps when a
        # contact may begin within the step, else as few as mounts and dashpots allow)
        self.adaptive = cs.substeps is None
        self.nsub = cs.substeps
        super().__init__(grid=grid, boundaries=bcs, fluid=scene.fluid, numerics=scene.numerics, bodies=bodies,
                         ibm=ibm, gravity=scene.gravity, fluid_gravity=scene.fluid_gravity,
                         body_force=scene.body_force, precision=scene.precision, device=device, t0=0.0,
                         end_time=scene.time.end_time, history=history, state=self.dem.state, motions=COUPLED_MOTIONS,
                         reference_velocity=u_ref, auto_internal_momentum=InternalMomentum.VOLUME_FRACTION)
        self.scene = scene
        if self.internal_momentum == InternalMomentum.RIGID:
            light = [k for k, b in enumerate(bodies) if b.motion in MOVED_BY_FLUID and b.density < rho_f]
            if light:
                k = light[0]
                raise ConfigError(
                    f"{self.model.body_label(k)}: density = {bodies[k].density:g} kg/m^3 with ibm.internal_momentum = "
                    f"'rigid' is not allowed: a body lighter than the fluid ({rho_f:g} kg/m^3) makes the rigid "
                    "estimate of the inner fluid's momentum unstable; use 'volume_fraction' (or 'auto')")
        self._allocate_coupling(moved, rho_f, scene.gravity)
        self.set_initial_velocity(scene.initial_velocity)
        self._nonconverged_seen = 0
        log.info("coupling: %s, %s relaxation, cap %d iterations, tolerances %.3g m / %.3g m/s / %.3g N/m, "
                 "DEM step %.3g s (%s)", cs.mode.value, cs.relaxation.value, cs.iteration_cap, self.tol_position,
                 self.tol_velocity, self.tol_force, self.dem.dt_max,
                 "adaptive sub-steps" if self.adaptive else f"{self.nsub} sub-steps per step")

    # ---------------------------------------------------------------------------------------------
    def _allocate_coupling(self, moved, rho_f: float, gravity) -> None:
        d, cs, m, dm = self.device, self.coupling, self.model, self.dem.model
        n = m.count
        self.body_n = self.dem.new_snapshot()  # delta^n
        zeros2 = lambda: wp.zeros(n, dtype=wp.vec2d, device=d)  # noqa: E731
        zeros1 = lambda: wp.zeros(n, dtype=wp.float64, device=d)  # noqa: E731
        self.hydro_force, self.hydro_torque = zeros2(), zeros1()  # F^k: the fluid's force on each body
        self.relaxed_force, self.relaxed_torque = zeros2(), zeros1()  # G^k: what the DEM integrates
        wp.copy(self.relaxed_force, self.buoyancy)  # the first step's guess: the force of fluid at rest
        self.x_est, self.theta_est, self.v_est, self.omega_est = zeros2(), zeros1(), zeros2(), zeros1()
        self.r_prev = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.w = zeros1()
        area = dm.area_np[:n]
        mass = dm.mass_np[:n]
        if cs.mode is CouplingMode.EXPLICIT:
            w0 = np.ones(n)
        elif cs.relaxation_factor is not None:
            w0 = np.full(n, float(cs.relaxation_factor))
        else:
            w0 = mass / (mass + cs.added_mass * rho_f * area)
        self.w_initial_np = w0
        self.w_initial = wp.array(w0, dtype=wp.float64, device=d)
        self.length = wp.array(dm.bound_np[:n], dtype=wp.float64, device=d)
        if cs.relaxation is not Relaxation.AITKEN or cs.mode is not CouplingMode.STRONG:
            self.relax_mode = KC.RELAX_CONSTANT
        else:
            self.relax_mode = KC.RELAX_AITKEN_CARRY if cs.carry_relaxation else KC.RELAX_AITKEN
        self.acc_c = wp.zeros(KC.ACC_COUNT, dtype=wp.float64, device=d)
        self.ctl_c = wp.zeros(2, dtype=wp.int32, device=d)
        self.coupling_flag = loop_flag(self.ctl_c)
        self.cstats = wp.zeros(KC.CSTAT_COUNT, dtype=wp.float64, device=d)
        self.cflags = wp.zeros(1, dtype=wp.int32, device=d)  # 1 + index of a body that left the region
        # tolerances in physical units
        weights = [abs(b.density - rho_f) * b.shape.area * math.hypot(*gravity) for b in moved]  # buoyant
        f_ref = max(weights + [rho_f * self.u_ref**2 * 2.0 * b.shape.bounding_radius for b in moved])
        self.tol_position = float(cs.position_tol or 5e-4 * m.h)
        self.tol_velocity = float(cs.velocity_tol or 1e-3 * self.u_ref)
        self.tol_force = float(cs.force_tol or 2e-2 * f_ref)
        self.f_ref = f_ref
        rep = cs.repulsion
        if rep is not None:
            self.rep_reach = rep.range * m.h
            self.rep_strength = float(rep.strength or (max(weights) if max(weights) > 0 else f_ref))
        # the part of the uniform core where a body's markers keep their delta support inside it: a
        # stencil of half width w reaches the lattice point (w - 1) h beyond a marker's cell
        bu, bv = m.region.lat_u.box(), m.region.lat_v.box()
        w = (DELTA_HALF_WIDTH[self.settings.delta] - 1.0) * m.h
        self.region_box_np = (max(bu[0], bv[0]) + w, min(bu[1], bv[1]) - w, max(bu[2], bv[2]) + w,
                              min(bu[3], bv[3]) - w)
        self.region_box = wp.vec4d(*self.region_box_np)
        self.rec = wp.zeros((self.history_capacity, KC.RECORD_HEAD + KC.RECORD_PER_BODY * n), dtype=wp.float64,
                            device=d)
        self.rec_counter = wp.zeros(1, dtype=wp.int32, device=d)
        self._rec_read = 0

    # ---------------------------------------------------------------------------------------------
    # stepper protocol
    def prepare(self, t: float, dt: float, dt_prev: float) -> None:
        super().prepare(t, dt, dt_prev)
        if not self.adaptive:
            hsub = dt / self.nsub
            if hsub > self.dem.dt_max * (1 + 1e-9):
                raise SimulationError(
                    f"step dt = {dt:g} s needs DEM sub-steps of {hsub:g} s, above the DEM step {self.dem.dt_max:g} s "
                    f"({self.nsub} sub-steps per step): lower time.dt (or time.dt_max) or raise coupling.substeps")
            self.dem.set_substep(hsub)

    def _advance_bodies(self) -> None:
        """delta^{n+1} from delta^n under the relaxed force (DEM steps inside dt)."""
        st = self.dem.state
        st.copy_from(self.body_n)
        wp.copy(st.fluid_force, self.relaxed_force)
        wp.copy(st.fluid_torque, self.relaxed_torque)
        if self.adaptive:
            self.dem.run_adaptive(self.fluid.clock, 1)
        else:
            self.dem.run_substeps(self.nsub)

    def _coupling_iteration(self) -> None:
        d, dm, st, n = self.device, self.dem.model, self.dem.state, self.model.count
        self.correct(self.body_n.v, self.body_n.omega, self.hydro_force, self.hydro_torque, restart=True)
        if self.coupling.repulsion is not None:
            # the DEM's spatial hash as its last broad phase binned it (inactive below all_pairs_below bodies)
            search = dm.r_max + self.rep_reach + self.dem.broad_phase.skin
            wp.launch(KC.repulsion_forces, dim=n,
                      inputs=[n, dm.shapes, dm.shape_id, dm.inv_mass, dm.wall_count, dm.wall_point, dm.wall_normal,
                              F64(self.rep_reach), F64(self.rep_strength), self.dem.cells,
                              F64(search), st.x, self.hydro_force], device=d)
        wp.launch(KC.relax_forces, dim=n,
                  inputs=[dm.inv_mass, self.length, self.w_initial, self.relax_mode, F64(AITKEN_MIN), self.ctl_c,
                          st.held, self.hydro_force, self.hydro_torque, self.relaxed_force, self.relaxed_torque,
                          self.r_prev, self.w, self.acc_c, self.cstats], device=d)
        for src, dst in ((st.x, self.x_est), (st.theta, self.theta_est), (st.v, self.v_est),
                         (st.omega, self.omega_est)):
            wp.copy(dst, src)
        self._advance_bodies()
        wp.launch(KC.body_change, dim=n,
                  inputs=[dm.inv_mass, self.length, st.held, st.x, st.theta, st.v, st.omega, self.x_est,
                          self.theta_est, self.v_est, self.omega_est, self.acc_c], device=d)
        wp.launch(KC.coupling_control, dim=1,
                  inputs=[F64(self.tol_position), F64(self.tol_velocity), F64(self.tol_force),
                          self.coupling.iteration_cap, self.acc_c, self.ctl_c, self.cstats], device=d)

    def step(self) -> None:
        d, st, n = self.device, self.dem.state, self.model.count
        self.body_n.copy_from(st)
        self.begin_step()
        wp.launch(KC.coupling_begin, dim=1, inputs=[self.ctl_c, self.acc_c, self.cstats], device=d)
        self._advance_bodies()  # delta^{n+1,0}: the force of the last step
        wp.capture_while(self.coupling_flag, self._coupling_iteration)
        self.end_step(self.hydro_force, self.hydro_torque)
        dm = self.dem.model
        wp.launch(KC.region_check, dim=n, inputs=[dm.shapes, dm.shape_id, dm.motion, self.region_box, st.x,
                                                  st.theta, self.cflags], device=d)
        wp.launch(KC.record_coupled_step, dim=max(n, 1),
                  inputs=[self.fluid.clock, self.cstats, n, st.x, st.theta, st.v, st.omega, self.hydro_force,
                          self.hydro_torque, st.contact_force, st.contact_torque, self.rec_counter, self.rec],
                  device=d)
        wp.launch(ring_advance, dim=1, inputs=[self.rec_counter], device=d)

    def body_speed(self) -> float:
        """Largest speed of a body's points now, |v| + |omega| R (reads the DEM state)."""
        n = self.model.count
        v = self.dem.state.v.numpy()[:n]
        w = self.dem.state.omega.numpy()[:n]
        return float(np.max(np.linalg.norm(v, axis=1) + np.abs(w) * self.dem.model.bound_np[:n]))

    def stable_dt(self, cfl: float = 0.5) -> float:
        """The immersed-boundary step (fluid CFL, markers moving at most cfl * h per step); with fixed
        sub-steps also at most ``substeps`` DEM steps."""
        dt = super().stable_dt(cfl)
        return dt if self.adaptive else min(dt, self.nsub * self.dem.dt_max)

    # ---------------------------------------------------------------------------------------------
    # what the Simulation reads
    def coupling_stats(self) -> dict:
        s = self.cstats.numpy()
        steps = max(s[KC.CSTAT_STEPS], 1.0)
        return {"coupling_iterations": float(s[KC.CSTAT_ITERATIONS]),
                "coupling_converged": float(s[KC.CSTAT_CONVERGED]),
                "coupling_residual_position": float(s[KC.CSTAT_POSITION]),
                "coupling_residual_velocity": float(s[KC.CSTAT_VELOCITY]),
                "coupling_residual_force": float(s[KC.CSTAT_FORCE]),
                "coupling_relaxation": float(s[KC.CSTAT_RELAXATION]),
                "coupling_mean_iterations": float(s[KC.CSTAT_TOTAL_ITERATIONS] / steps),
                "coupling_max_iterations": float(s[KC.CSTAT_MAX_ITERATIONS]),
                "coupling_nonconverged_steps": float(s[KC.CSTAT_NONCONVERGED])}

    def body_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """(hydrodynamic force (nbody, 2) N/m, torque (nbody,) N m/m) of the last step (host read)."""
        return self.hydro_force.numpy().copy(), self.hydro_torque.numpy().copy()

    def health(self) -> list[str]:
        msgs = super().health() + self.dem.health_messages()
        bad = int(self.cflags.numpy()[0])
        if bad:
            b = bad - 1
            x = self.dem.state.x.numpy()[b]
            box = self.region_box_np
            msgs.append(f"{self.model.body_label(b)} left the uniform part of the grid where its markers fit "
                        f"(centre now at ({x[0]:.6g}, {x[1]:.6g}) m, allowed [{box[0]:.6g}, {box[1]:.6g}] x "
                        f"[{box[2]:.6g}, {box[3]:.6g}] m for the outline): enlarge the uniform core or the domain, "
                        f"or, against a wall, move the DEM walls inward (coupling.wall_gap, now "
                        f"{self.wall_gap / self.model.h:.3g} cells) or stiffen the wall contact")
        nc = int(self.cstats.numpy()[KC.CSTAT_NONCONVERGED])
        if nc > self._nonconverged_seen:
            log.warning("coupling: %d more step(s) reached the cap of %d iterations without meeting the "
                        "tolerances (%d in all); raise coupling.max_iterations or check the relaxation",
                        nc - self._nonconverged_seen, self.coupling.iteration_cap, nc)
            self._nonconverged_seen = nc
        return msgs

    def diagnostics(self) -> dict:
        out = super().diagnostics()
        out.update(self.coupling_stats())
        n = self.model.count
        st = self.dem.state
        out["body_contact_force"] = st.contact_force.numpy()[:n].copy()
        out["body_contact_torque"] = st.contact_torque.numpy()[:n].copy()
        out["body_relaxation"] = self.w.numpy().copy()
        return out

    def snapshot(self):
        snap = super().snapshot()
        snap.body_data["contact_force"] = self.dem.state.contact_force.numpy()[:self.model.count].copy()
        return snap

    def drain_records(self) -> dict[str, np.ndarray]:
        """Per-step records since the last drain (host read): time, coupling iterations, converged,
        the three residuals, the smallest relaxation factor, and per body position, angle, velocity,
        angular velocity, hydrodynamic force and torque, contact force and torque."""
        rows = self._drain(self.rec_counter, self.rec, "_rec_read")
        return decode_records(rows, self.model.count)

    # -- state --------------------------------------------------------------------------------------
    def _state_arrays_device(self) -> dict:
        arrs = super()._state_arrays_device()
        st = self.dem.state
        for name in st.SAVED:
            arrs["dem_" + name] = getattr(st, name)
        arrs.update(hydro_force=self.hydro_force, hydro_torque=self.hydro_torque, relaxed_force=self.relaxed_force,
                    relaxed_torque=self.relaxed_torque, relaxation=self.w, relaxation_residual=self.r_prev)
        return arrs


def build_coupled_stepper(scene, device) -> CoupledStepper:
    """The stepper of a scene with a fluid and free or mounted bodies (called by rcfdem_warp.steppers)."""
    return CoupledStepper(scene, device)
