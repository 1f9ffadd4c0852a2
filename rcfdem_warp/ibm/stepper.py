"""The immersed boundary stepper: fluid + fixed and prescribed-motion bodies (the stepper protocol of
docs/notes/stepper-protocol.md).

One step t^n -> t^{n+1} (seed paper, section 2.3, on the project's incremental-pressure
Crank-Nicolson/AB2 projection; docs/ibm.md has the derivation):

1. bodies and markers at t^{n+1} (prescribed poses exactly; fixed bodies stay);
2. predictor without forcing: ``u*_K = u^n + K`` (``FluidSolver.predict`` and ``advance_momentum``
   with ``use_force = 0``; the incremental scheme keeps ``-grad p^{n-1/2}`` in K, so the pressure
   loop starts from a good guess);
3. outer loop k = 1, 2, ... (at most ``outer_iterations``; one for single direct forcing):
   a. inner multi-direct forcing loop on the working velocity ``w = u*_K + dt f - dt grad phi^{k-1}``:
      ``f += D((V - I w)/dt)`` until the RMS slip is within ``inner_tol`` or ``inner_iterations``
      updates were made (one for single direct forcing);
   b. ``u* = u*_K + dt f``, pressure solve and correction (``FluidSolver.project``) from ``p^n``;
   c. converged when the slip of ``u^{n+1,k}`` at the markers, or its change since k - 1, is within
      ``outer_tol``;
4. force and torque on each body (Eq. 33, kernels/ibm_forces.py).

``step`` is ``begin_step`` (2, once), the body update (1), ``correct`` (3-4, the part the coupled
stepper repeats for every estimate of the bodies) and ``end_step`` (statistics and histories).
Everything is device work without allocation or read-back (both loops are ``wp.capture_while`` on
device flags), so ``step()`` can be captured in a graph. Per-step residuals and iteration counts
are kept on the device (``stats``) and read by ``diagnostics()``.
"""

from __future__ import annotations

import logging
import numpy as np
import warp as wp

from rcfdem_warp.kernels import ibm_forces as KFo
from rcfdem_warp.kernels import ibm_forcing as KI

from ..boundary import SIDES, Boundaries, BoundaryKind
from ..bodies import Body, Motion
from ..errors import ConfigError
from ..fluid import FluidProperties, FluidSettings, FluidSolver
from ..grid import GHOST, Grid, GridSpec
from ..io.vtk import Snapshot
from ..launch import NB, loop_flag
from ..state_backup import StateBackup
from .bodies import IBM_MOTIONS, BodyState, IBMBodies, body_outline
from .settings import DELTA_CODE, INTERNAL_CODE, IBMSettings, InternalMomentum

__all__ = ["IBMStepper", "build_ibm_stepper"]

log = logging.getLogger("rcfdem_warp.ibm")

F64 = wp.float64

_DTYPES = {"float32": wp.float32, "float64": wp.float64}


def boundary_and_body_speed(boundaries: Boundaries, bodies: list[Body]) -> float:
    """The largest inlet or wall speed and the largest speed of a prescribed body's points (0 if none)."""
    speeds = [abs(boundaries.side(s).speed) for s in SIDES
              if boundaries.side(s).kind in (BoundaryKind.INLET, BoundaryKind.WALL, BoundaryKind.MOVING_WALL)]
    for b in bodies:
        if b.motion is Motion.PRESCRIBED:
            p = b.prescribed
            r = b.shape.bounding_radius
            speeds.append(float(np.linalg.norm(p.velocity) + np.linalg.norm(p.amplitude)
                                + (abs(p.angular_velocity) + abs(p.angular_amplitude)) * r))
    return max(speeds, default=0.0)


def drain_ring(counter, hist, read: int) -> tuple[np.ndarray, int, int]:
    """The rows of a device ring buffer (``hist``, ``counter[0]`` rows written so far) not read yet:
    (rows, new read count, rows lost because the buffer wrapped before they were read). Host read."""
    n = int(counter.numpy()[0])
    new = n - read
    if new <= 0:
        return np.zeros((0, hist.shape[1])), read, 0
    cap = hist.shape[0]
    lost = 0
    if new > cap:
        lost = new - cap
        log.warning("step history: %d steps were not drained in time and are lost", lost)
        read = n - cap
        new = cap
    h = hist.numpy()
    rows = [(read + k) % cap for k in range(new)]
    return h[rows].copy(), n, lost


class IBMStepper:
    """Fluid solver plus immersed fixed/prescribed bodies on one device."""

    capturable = True

    def __init__(self, *, grid: GridSpec | Grid, boundaries: Boundaries, fluid: FluidProperties,
                 numerics: FluidSettings, bodies, ibm: IBMSettings | None = None, gravity=(0.0, 0.0),
                 fluid_gravity: bool = False, body_force=(0.0, 0.0), precision: str = "float32", device="cpu",
                 t0: float = 0.0, end_time: float | None = None, history: int = 4096, state=None,
                 motions=IBM_MOTIONS, reference_velocity: float | None = None,
                 auto_internal_momentum: InternalMomentum = InternalMomentum.RIGID):
        """``state``: the body state the markers follow (default: this stepper's own BodyState, moved by
        the prescriptions); ``motions``: the motions allowed; ``reference_velocity``: the velocity
        scale of the tolerances when ``ibm.reference_velocity`` is None (default: boundary and body speeds);
        ``auto_internal_momentum``: what ``ibm.internal_momentum = "auto"`` means here."""
        self.settings = ibm = ibm or IBMSettings()
        self.auto_internal_momentum = InternalMomentum(auto_internal_momentum)
        if not isinstance(ibm, IBMSettings):
            raise ConfigError(f"ibm = {ibm!r} is not allowed: an IBMSettings")
        if precision not in _DTYPES:
            raise ConfigError(f"precision = {precision!r} is not allowed: one of {list(_DTYPES)}")
        self.device = wp.get_device(device)
        self.dtype = _DTYPES[precision]
        g = grid if isinstance(grid, Grid) else Grid(grid, boundaries.periodic_x, boundaries.periodic_y)
        self.grid = g
        self.gravity = (float(gravity[0]), float(gravity[1]))
        self.fluid_gravity = bool(fluid_gravity)
        # the fluid feels the extra body force (a pressure-gradient stand-in) and, if asked, gravity;
        # the buoyancy of the bodies is -rho A g either way (kernels/ibm_forces.py)
        fb = (float(body_force[0]), float(body_force[1]))
        if self.fluid_gravity:
            fb = (fb[0] + self.gravity[0], fb[1] + self.gravity[1])
        self.boundaries = boundaries
        self.history_capacity = int(history)
        self.model = IBMBodies(list(bodies), g, ibm, self.device, t0=t0, end_time=end_time, motions=motions)
        self.fluid = FluidSolver(g, boundaries, fluid, numerics, body_force=fb, device=self.device,
                                 dtype=self.dtype)
        self.fluid.use_force = 0  # the forcing is added after the viscous step, not inside it
        self.state = BodyState(self.model) if state is None else state
        self.rho = fluid.density
        self.u_ref = float(ibm.reference_velocity or reference_velocity
                           or boundary_and_body_speed(boundaries, self.model.bodies) or 1.0)
        self._allocate()
        log.info("IBM: %d bodies, %d markers, h = %.4g m, delta %s, forcing %s", self.model.count,
                 self.model.marker_count, self.model.h, ibm.delta.value, ibm.forcing.value)

    @classmethod
    def from_scene(cls, scene, device="cpu") -> "IBMStepper":
        """Build from a Scene (rcfdem_warp/scene.py) with a fluid and fixed/prescribed bodies."""
        st = cls(grid=scene.grid, boundaries=scene.boundaries, fluid=scene.fluid, numerics=scene.numerics,
                 bodies=list(scene.bodies), ibm=scene.ibm if scene.ibm is not None else IBMSettings(),
                 gravity=scene.gravity, fluid_gravity=scene.fluid_gravity, body_force=scene.body_force,
                 precision=scene.precision, device=device, t0=0.0, end_time=scene.time.end_time)
        st.scene = scene
        st.set_initial_velocity(scene.initial_velocity)
        return st

    # ---------------------------------------------------------------------------------------------
    def _allocate(self) -> None:
        d, fl, m = self.device, self.fluid, self.model
        nm, nb = m.marker_count, m.count
        self.uK = wp.zeros_like(fl.u)
        self.vK = wp.zeros_like(fl.v)
        self.p0 = wp.zeros_like(fl.p)
        self.phi0 = wp.zeros_like(fl.phi)
        self.m_pos = wp.zeros(nm, dtype=wp.vec2d, device=d)
        self.m_vel = wp.zeros(nm, dtype=wp.vec2d, device=d)
        self.m_force = wp.zeros(nm, dtype=wp.vec2d, device=d)
        self.m_dforce = wp.zeros(nm, dtype=wp.vec2d, device=d)
        self.m_prev = wp.zeros(nm, dtype=wp.vec2d, device=d)
        self.acc = wp.zeros(4, dtype=wp.float64, device=d)
        self.ctl_inner = wp.zeros(2, dtype=wp.int32, device=d)
        self.ctl_outer = wp.zeros(2, dtype=wp.int32, device=d)
        self.inner_flag, self.outer_flag = loop_flag(self.ctl_inner), loop_flag(self.ctl_outer)
        self.stats = wp.zeros(KI.STAT_COUNT, dtype=wp.float64, device=d)
        self.flags = wp.zeros(2, dtype=wp.int32, device=d)
        self.sum_f = wp.zeros(nb, dtype=wp.vec2d, device=d)
        self.sum_t = wp.zeros(nb, dtype=wp.float64, device=d)
        self.mom_old = wp.zeros(nb, dtype=wp.vec2d, device=d)
        self.ang_old = wp.zeros(nb, dtype=wp.float64, device=d)
        self.mom_new = wp.zeros(nb, dtype=wp.vec2d, device=d)
        self.ang_new = wp.zeros(nb, dtype=wp.float64, device=d)
        self.moments_old = wp.zeros((nb, KFo.MOMENT_COUNT), dtype=wp.float64, device=d)
        self.moments_new = wp.zeros((nb, KFo.MOMENT_COUNT), dtype=wp.float64, device=d)
        self.force_forcing = wp.zeros(nb, dtype=wp.vec2d, device=d)
        self.force_internal = wp.zeros(nb, dtype=wp.vec2d, device=d)
        buoy = np.array([-self.rho * m.area_np[k] * np.asarray(self.gravity) for k in range(nb)])
        self.buoyancy = wp.array(buoy, dtype=wp.vec2d, device=d)
        s = self.settings
        self.kind = DELTA_CODE[s.delta]
        self.internal_momentum = (self.auto_internal_momentum if s.internal_momentum == InternalMomentum.AUTO
                                  else s.internal_momentum)
        self.internal = INTERNAL_CODE[self.internal_momentum]
        self.inv_h2 = 1.0 / m.h**2
        self._backup = StateBackup()
        self._failed_seen: dict[str, int] = {}  # failed solves already reported
        self.hist = wp.zeros((self.history_capacity, 1 + 3 * nb), dtype=wp.float64, device=d)
        self.hist_counter = wp.zeros(1, dtype=wp.int32, device=d)
        self._hist_read = 0
        self.step_hist = wp.zeros((self.history_capacity, 7), dtype=wp.float64, device=d)
        self.step_counter = wp.zeros(1, dtype=wp.int32, device=d)
        self._step_read = 0
        self.history_lost = 0
        self._place_markers()

    def _place_markers(self) -> None:
        m, st = self.model, self.state
        wp.launch(KI.place_markers, dim=m.marker_count, inputs=[m.m_body, m.m_local, st.x, st.theta, st.v, st.omega,
                                                                 self.m_pos, self.m_vel], device=self.device)

    def use_body_state(self, state) -> None:
        """Drive the markers from another body state with float64 arrays x (vec2d), theta, v (vec2d),
        omega (and, for the rigid internal-momentum term, v_prev and omega_prev), e.g. the DEM's."""
        for name in ("x", "theta", "v", "omega", "fluid_force", "fluid_torque"):
            if not hasattr(state, name):
                raise ConfigError(f"body state {state!r} lacks the array {name!r}")
        self.state = state
        self._place_markers()

    # ---------------------------------------------------------------------------------------------
    # stepper protocol
    def prepare(self, t: float, dt: float, dt_prev: float) -> None:
        self.fluid.set_clock(t, dt, dt_prev)
        if self.fluid.bcs.time_dependent:
            self.fluid.update_boundary_values(t + dt)

    def _launch_marker_blocks(self, kernel, inputs: list) -> None:
        """A marker kernel that reduces per thread block: whole blocks over the markers."""
        bd = self.fluid.L.block_dim
        wp.launch(kernel, dim=-(-self.model.marker_count // bd) * bd, inputs=inputs, device=self.device, block_dim=bd)

    def _inner_iteration(self) -> None:
        fl, m = self.fluid, self.model
        d = self.device
        wp.launch(KI.forcing_update, dim=m.marker_count,
                  inputs=[self.kind, m.lat_u, m.lat_v, m.m_weight, F64(self.inv_h2), fl.clock, self.ctl_inner, self.m_pos,
                          self.m_dforce, self.m_force, fl.force_u, fl.force_v, fl.u, fl.v, self.flags], device=d)
        self._residual_and_check()

    def _residual_and_check(self) -> None:
        fl, m, s = self.fluid, self.model, self.settings
        d = self.device
        self._launch_marker_blocks(KI.forcing_residual,
                                   [self.kind, m.lat_u, m.lat_v, F64(s.relaxation), fl.clock, m.marker_count, fl.u,
                                    fl.v, self.m_pos, self.m_vel, self.m_dforce, self.acc, self.flags])
        wp.launch(KI.inner_control, dim=1,
                  inputs=[F64(m.marker_count), F64(1.0 / self.u_ref), F64(s.effective_inner_tol),
                          s.effective_inner_iterations, self.acc, self.ctl_inner, self.ctl_outer, self.stats], device=d)

    def _outer_iteration(self) -> None:
        fl, m, s = self.fluid, self.model, self.settings
        d, L = self.device, fl.L
        wp.copy(fl.p, self.p0)
        wp.launch(KI.reset_loop, dim=1, inputs=[self.ctl_inner, self.acc], device=d)
        self._residual_and_check()
        wp.capture_while(self.inner_flag, self._inner_iteration)
        L.launch(KI.compose_velocity, fl.u.shape, [self.uK, fl.force_u, fl.clock, NB, fl.u])
        L.launch(KI.compose_velocity, fl.v.shape, [self.vK, fl.force_v, fl.clock, NB, fl.v])
        fl.fill_velocity_ghosts()
        fl.project()
        self._launch_marker_blocks(KI.outer_residual,
                                   [self.kind, m.lat_u, m.lat_v, self.ctl_outer, m.marker_count, fl.u, fl.v, self.m_pos,
                                    self.m_vel, self.m_prev, self.acc, self.flags])
        wp.launch(KI.outer_control, dim=1,
                  inputs=[F64(m.marker_count), F64(1.0 / self.u_ref), F64(s.outer_tol), s.effective_outer_iterations,
                          self.acc, self.ctl_outer, self.stats], device=d)

    def _body_momentum(self, mom, ang, moments) -> None:
        m, fl = self.model, self.fluid
        mom.zero_()
        ang.zero_()
        moments.zero_()
        wp.launch(KFo.body_momentum, dim=m.count * m.nbox,
                  inputs=[m.shapes, m.nbox, m.lat_u, m.lat_v, self.state.x, self.state.theta, fl.u, fl.v, mom, ang,
                          moments], device=self.device)

    # the parts of a step: begin_step once, correct once per body estimate (the coupled stepper repeats
    # it), end_step once
    def begin_step(self) -> None:
        """Once per step, before the bodies move: the fluid predictor u*_K from u^n and p^n (kept in
        uK, vK, p0, phi0 so that every correction restarts from step n) and, for the volume-fraction
        internal momentum, the fluid momentum inside the bodies at their pose of t^n."""
        fl = self.fluid
        if self.internal_momentum == InternalMomentum.VOLUME_FRACTION:
            self._body_momentum(self.mom_old, self.ang_old, self.moments_old)
        fl.predict()
        fl.advance_momentum()
        wp.copy(self.uK, fl.u)
        wp.copy(self.vK, fl.v)
        wp.copy(self.p0, fl.p)
        wp.copy(self.phi0, fl.phi)
        wp.launch(KI.begin_step, dim=1, inputs=[self.stats], device=self.device)

    def correct(self, v_prev, omega_prev, force_out, torque_out, restart: bool = False) -> None:
        """Markers placed from the body state (pose and velocity at t^{n+1}); the forcing loops and the
        projection; the force and torque on each body (Eq. 33) into ``force_out``/``torque_out``, with
        ``v_prev``/``omega_prev`` the body velocities of t^n (rigid internal momentum). ``restart``
        puts the fluid back to the predictor of this step first (a repeated correction)."""
        fl, m, st = self.fluid, self.model, self.state
        d = self.device
        self._place_markers()
        if restart:
            wp.copy(fl.u, self.uK)
            wp.copy(fl.v, self.vK)
            wp.copy(fl.phi, self.phi0)
        fl.force_u.zero_()
        fl.force_v.zero_()
        self.m_force.zero_()
        wp.launch(KI.begin_correction, dim=1, inputs=[self.stats, self.ctl_outer], device=d)
        wp.capture_while(self.outer_flag, self._outer_iteration)
        # forces on the bodies
        self.sum_f.zero_()
        self.sum_t.zero_()
        wp.launch(KFo.marker_force_sums, dim=m.marker_count,
                  inputs=[m.m_body, m.m_weight, self.m_pos, self.m_force, st.x, self.sum_f, self.sum_t], device=d)
        if self.internal_momentum == InternalMomentum.VOLUME_FRACTION:
            self._body_momentum(self.mom_new, self.ang_new, self.moments_new)
        self._body_forces(v_prev, omega_prev, force_out, torque_out)

    def _body_forces(self, v_prev, omega_prev, force_out, torque_out) -> None:
        """Eq. 33 from the marker force sums and the inner momentum of the step's start and end."""
        m, st = self.model, self.state
        wp.launch(KFo.body_forces, dim=m.count,
                  inputs=[F64(self.rho), self.internal, m.area, m.polar, self.buoyancy, self.fluid.clock, self.sum_f,
                          self.sum_t, st.v, st.omega, v_prev, omega_prev, self.mom_new, self.ang_new, self.mom_old,
                          self.ang_old, self.moments_new, self.moments_old, force_out, torque_out,
                          self.force_forcing, self.force_internal],
                  device=self.device)

    def end_step(self, force, torque) -> None:
        """Once per step: the step's statistics and its row of the force history (``force``, ``torque``)."""
        fl, m, d = self.fluid, self.model, self.device
        wp.launch(KI.end_step, dim=1, inputs=[self.stats], device=d)
        wp.launch(KFo.record_forces, dim=max(m.count, 1),
                  inputs=[fl.clock, force, torque, m.count, self.hist_counter, self.hist], device=d)
        wp.launch(KFo.ring_advance, dim=1, inputs=[self.hist_counter], device=d)
        wp.launch(KFo.record_step_stats, dim=1, inputs=[fl.clock, self.stats, self.step_counter, self.step_hist],
                  device=d)

    @property
    def graph_key(self) -> tuple:
        return self.fluid.graph_key

    def step(self) -> None:
        m, st = self.model, self.state
        self.begin_step()
        wp.launch(KI.update_prescribed_bodies, dim=m.count,
                  inputs=[m.motion, m.presc_index, m.presc, self.fluid.clock, st.x, st.theta, st.v, st.omega,
                          st.v_prev, st.omega_prev], device=self.device)
        self.correct(st.v_prev, st.omega_prev, st.fluid_force, st.fluid_torque)
        self.end_step(st.fluid_force, st.fluid_torque)

    def body_speed(self) -> float:
        """Largest speed a prescribed body's points reach (host bound from the prescription)."""
        vmax = 0.0
        for b in self.model.bodies:
            if b.motion is Motion.PRESCRIBED:
                p = b.prescribed
                vmax = max(vmax, float(np.linalg.norm(p.velocity) + np.linalg.norm(p.amplitude)
                                       + (abs(p.angular_velocity) + abs(p.angular_amplitude)) * b.shape.bounding_radius))
        return vmax

    def stable_dt(self, cfl: float = 0.5) -> float:
        """CFL limit of the fluid (or, for a fluid at rest, of the reference speed) and of the bodies:
        a marker moves at most cfl * h per step."""
        return self.fluid.stable_step(cfl, self.u_ref, self.body_speed(), self.model.h)

    def ibm_stats(self) -> dict:
        s = self.stats.numpy()
        steps = max(s[KI.STAT_STEPS], 1.0)
        return {
            "ibm_inner_iterations": float(s[KI.STAT_INNER_ITERS]),
            "ibm_inner_iterations_last": float(s[KI.STAT_INNER_LAST]),
            "ibm_inner_residual": float(s[KI.STAT_INNER_RES]),
            "ibm_inner_capped": float(s[KI.STAT_INNER_CAPPED]),
            "ibm_outer_iterations": float(s[KI.STAT_OUTER_ITERS]),
            "ibm_outer_change": float(s[KI.STAT_OUTER_CHANGE]),
            "ibm_predictor_slip": float(s[KI.STAT_PREDICTOR_SLIP]),
            "ibm_slip_rms": float(s[KI.STAT_SLIP_RMS]),
            "ibm_slip_max": float(s[KI.STAT_SLIP_MAX]),
            "ibm_mean_inner_iterations": float(s[KI.STAT_TOTAL_INNER] / steps),
            "ibm_mean_outer_iterations": float(s[KI.STAT_TOTAL_OUTER] / steps),
            "ibm_max_slip_seen": float(s[KI.STAT_MAX_SLIP]),
        }

    def body_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """(force (nbody, 2) N/m, torque (nbody,) N m/m) of the last step (host read)."""
        return self.state.fluid_force.numpy().copy(), self.state.fluid_torque.numpy().copy()

    def health(self) -> list[str]:
        msgs = []
        flags = self.flags.numpy()
        if flags[0]:
            msgs.append(f"IBM: {int(flags[0])} marker stencils left the grid's uniform core (a body moved into the "
                        "stretched part or next to a domain side); those markers were skipped")
        s = self.stats.numpy()
        if s[KI.STAT_NONFINITE] > 0:
            msgs.append("IBM: the marker slip is not finite (the flow diverged)")
        force = self.state.fluid_force.numpy()
        if not np.all(np.isfinite(force)):
            msgs.append("IBM: body forces are not finite")
        return msgs + self.fluid.health(self._failed_seen)

    def diagnostics(self) -> dict:
        out = self.fluid.diagnostics()
        out.update(self.ibm_stats())
        f, t = self.body_forces()
        out["body_force"] = f
        out["body_torque"] = t
        out["body_force_forcing"] = self.force_forcing.numpy().copy()
        out["body_force_internal"] = self.force_internal.numpy().copy()
        out["body_position"] = self.state.x.numpy().copy()
        out["body_angle"] = self.state.theta.numpy().copy()
        out["body_velocity"] = self.state.v.numpy().copy()
        out["body_angular_velocity"] = self.state.omega.numpy().copy()
        return out

    def marker_positions(self) -> np.ndarray:
        return self.m_pos.numpy().copy()

    def force_field(self) -> np.ndarray:
        """The immersed-boundary forcing f (m/s^2) averaged to the cell centres, (nx, ny, 2) (host read)."""
        G, g = GHOST, self.grid
        fu = self.fluid.force_u.numpy()[G:G + g.nx + 1, G:G + g.ny]
        fv = self.fluid.force_v.numpy()[G:G + g.nx, G:G + g.ny + 1]
        return np.stack([0.5 * (fu[1:] + fu[:-1]), 0.5 * (fv[:, 1:] + fv[:, :-1])], axis=-1)

    def snapshot(self) -> Snapshot:
        m = self.model
        f = self.fluid.centre_fields()
        fields = {"velocity": np.stack([f["u"], f["v"]], axis=-1), "p": f["p"], "vorticity": f["vorticity"],
                  "divergence": f["divergence"], "ibm_force": self.force_field()}
        x = self.state.x.numpy()
        th = self.state.theta.numpy()
        outlines = [b.shape.world_points(body_outline(b.shape), x[k], th[k]) for k, b in enumerate(m.bodies)]
        force, torque = self.body_forces()
        mf = self.m_force.numpy() * (-self.rho * m.marker_weight_np[:, None])  # force on the body from each marker
        return Snapshot(fields=fields, x_faces=self.grid.ax.faces, y_faces=self.grid.ay.faces, bodies=outlines,
                        node_fields={"velocity": self.fluid.node_velocity()},
                        body_data={"body_id": np.arange(m.count), "force": force, "torque": torque,
                                   "velocity": self.state.v.numpy(), "angular_velocity": self.state.omega.numpy()},
                        markers=self.m_pos.numpy(),
                        marker_data={"body_id": m.marker_body_np, "force": mf, "velocity": self.m_vel.numpy(),
                                     "weight": m.marker_weight_np})

    def _drain(self, counter, hist, read_attr: str) -> np.ndarray:
        rows, read, lost = drain_ring(counter, hist, getattr(self, read_attr))
        setattr(self, read_attr, read)
        self.history_lost += lost
        return rows

    def drain_force_history(self) -> np.ndarray:
        """Rows [t, (Fx, Fy, T) per body] of the steps since the last drain (host read). The device keeps
        the last ``history`` steps; older undrained rows are lost (counted in ``history_lost``)."""
        return self._drain(self.hist_counter, self.hist, "_hist_read")

    def drain_step_stats(self) -> np.ndarray:
        """Rows [t, inner iterations, outer iterations, RMS slip, max slip, inner residual, predictor
        slip] (slips relative to the reference velocity) of every step since the last drain."""
        return self._drain(self.step_counter, self.step_hist, "_step_read")

    # -- state --------------------------------------------------------------------------------------
    def _state_arrays_device(self) -> dict:
        arrs = self.fluid.state_arrays_device()
        arrs["m_force"] = self.m_force
        for name in BodyState.SAVED:
            if hasattr(self.state, name):
                arrs["body_" + name] = getattr(self.state, name)
        return arrs

    def save_state(self) -> None:
        self._backup.save(self._state_arrays_device())

    def restore_state(self) -> None:
        if self._backup.restore(self._state_arrays_device()):
            self._place_markers()

    def state_arrays(self) -> dict:
        out = {k: a.numpy().copy() for k, a in self._state_arrays_device().items()}
        out["marker_position"] = self.m_pos.numpy().copy()
        out["force_u"] = self.fluid.force_u.numpy().copy()
        out["force_v"] = self.fluid.force_v.numpy().copy()
        return out

    # -- helpers for drivers and tests ----------------------------------------------------------------
    def set_initial_velocity(self, iv) -> None:
        """None (rest), (u, v) constant, or a function(x, y) -> (u, v) on the face coordinates."""
        self.fluid.set_initial_velocity(iv)

    def set_velocity(self, u: float, v: float = 0.0) -> None:
        """A uniform velocity (u, v) everywhere."""
        self.set_initial_velocity((u, v))

    def advance(self, t: float, dt: float, dt_prev: float) -> None:
        """prepare + step (drivers without the Simulation)."""
        self.prepare(t, dt, dt_prev)
        self.step()


def build_ibm_stepper(scene, device) -> IBMStepper:
    """The stepper of a scene with a fluid and fixed/prescribed bodies (called by rcfdem_warp.steppers)."""
    return IBMStepper.from_scene(scene, device)
