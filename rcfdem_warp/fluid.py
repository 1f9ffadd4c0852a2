"""Incompressible Navier-Stokes on the MAC grid: the projection step, as Warp kernels.

One step from ``t^n`` to ``t^{n+1} = t^n + dt``:

1. outflow sides: the normal boundary velocity from du/dt + U_c du/dn = 0 (or zero gradient);
   ghost layers filled with the boundary values of t^{n+1};
2. explicit increment ``rhs = dt [ -AB2(H) - grad p^n + f_b + nu L u^n ]`` (variable-step AB2 for
   the convective term H; with ``diffusion="explicit"`` the viscous term is in H too);
3. the immersed-boundary forcing ``f`` (filled by the IBM, zero otherwise) is added;
4. Crank-Nicolson: ``(I - nu dt/2 L) du = rhs + dt f`` solved by Jacobi-PCG for both components
   together (homogeneous boundary conditions on du, since the boundary values of t^{n+1} are
   already in place); explicit: ``du = rhs + dt f``; ``u* = u^n + du``;
5. ``L phi = div u* / dt`` (pressure solver), ``u^{n+1} = u* - dt grad phi``,
   ``p^{n+1} = p^n + phi - (nu/2) div u*`` (rotational incremental form with Crank-Nicolson,
   ``p^n + phi`` otherwise).

Second order in time and space on smooth grids (checked by tests/test_fluid_validation.py::test_taylor_green_second_order_in_space_and_time). The time
``t``, ``dt`` and the previous ``dt`` live in the device array ``clock``; ``set_clock`` writes it from
the host before a step, so the step itself (``step``) allocates nothing and reads nothing back and
can be captured in a graph.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
import warp as wp

from rcfdem_warp.kernels import boundary as KB
from rcfdem_warp.kernels import fluid as KF
from rcfdem_warp.kernels import linalg as K

from .boundary import (CODE_DIRICHLET, CODE_OUTFLOW, CODE_PERIODIC, CODE_SLIP, SIDES, Boundaries, BoundaryKind,
                       inlet_profile)
from .errors import ConfigError, require
from .grid import GHOST, AxisGeometry, Grid
from .launch import NB, Launcher
from .fast_diagonalization import FastDiagonalizationSolver
from .linsolve import CGSolver, Multigrid, Operator2D, SolverSettings, fdm_pays
from .pressure import make_pressure_solver
from .stencil import cell_axis, face_axis, face_control_volumes


class Convection(str, Enum):
    CENTRAL = "central"
    QUICK = "quick"


class Diffusion(str, Enum):
    CRANK_NICOLSON = "crank_nicolson"
    EXPLICIT = "explicit"


@dataclass(frozen=True, kw_only=True)
class FluidProperties:
    """Newtonian fluid."""

    density: float = 1.0
    """Density rho [kg/m^3]."""
    viscosity: float = 0.01
    """Dynamic viscosity mu [Pa s]."""

    def __post_init__(self):
        require(math.isfinite(self.density) and self.density > 0, "fluid.density", self.density,
                "a positive density in kg/m^3")
        require(math.isfinite(self.viscosity) and self.viscosity > 0, "fluid.viscosity", self.viscosity,
                "a positive dynamic viscosity in Pa s")

    @property
    def kinematic_viscosity(self) -> float:
        return self.viscosity / self.density


@dataclass(frozen=True, kw_only=True)
class FluidSettings:
    """Numerical settings of the fluid solver."""

    convection: Convection | str = Convection.CENTRAL
    """central (second order) or quick (upwind-biased, robust at high cell Reynolds numbers)."""
    diffusion: Diffusion | str = Diffusion.CRANK_NICOLSON
    """crank_nicolson (implicit, no viscous time-step limit) or explicit (AB2)."""
    pressure: SolverSettings = SolverSettings()
    """Pressure Poisson solver."""
    momentum_tol: float = 1e-6
    """Relative tolerance of the Crank-Nicolson momentum solve (of the velocity increment: 1e-6 of a
    step's change is far below the discretisation error; tighten it for time-convergence studies)."""
    momentum_max_iter: int = 200
    """Iteration cap of the Crank-Nicolson momentum solve."""
    momentum_one_launch_cells: int | None = None
    """The Jacobi-PCG momentum solve of at most this many unknowns (u and v) runs in one launch
    (SolverSettings.one_launch_cells; None: auto by device)."""
    momentum_preconditioner: str = "jacobi"
    """Preconditioner of the Crank-Nicolson momentum CG: jacobi (cheap iterations; their number grows
    with nu dt / h^2, ~45 at 2048^2) or multigrid (a V-cycle per component on the face grids: few
    iterations at any size, each dearer)."""
    momentum_solver: str = "auto"
    """The Crank-Nicolson momentum solve: cg (CG with momentum_preconditioner, to momentum_tol), fdm (the
    exact solve by fast diagonalization, as linsolve.SolverSettings kind fdm) or auto (fdm where
    linsolve.fdm_pays for the u and v systems, cg otherwise)."""
    rotational: bool = True
    """Rotational pressure update p += phi - nu/2 div u* (Crank-Nicolson only)."""

    def momentum_solver_on(self, device, systems) -> str:
        """momentum_solver with auto resolved for ``device`` and the u and v operators' axis stencils
        ``[(ux, uy), (vx, vy)]``."""
        if self.momentum_solver != "auto":
            return self.momentum_solver
        return "fdm" if fdm_pays(device, systems) else "cg"

    def __post_init__(self):
        try:
            object.__setattr__(self, "convection", Convection(self.convection))
        except ValueError:
            raise ConfigError(f"convection = {self.convection!r} is not allowed: one of "
                              f"{[c.value for c in Convection]}") from None
        try:
            object.__setattr__(self, "diffusion", Diffusion(self.diffusion))
        except ValueError:
            raise ConfigError(f"diffusion = {self.diffusion!r} is not allowed: one of "
                              f"{[c.value for c in Diffusion]}") from None
        if not isinstance(self.pressure, SolverSettings):
            raise ConfigError(f"pressure = {self.pressure!r} is not allowed: a SolverSettings")
        require(0 < self.momentum_tol < 1, "momentum_tol", self.momentum_tol, "a relative tolerance in (0, 1)")
        require(self.momentum_max_iter >= 1, "momentum_max_iter", self.momentum_max_iter, "a positive integer")
        require(self.momentum_one_launch_cells is None or (isinstance(self.momentum_one_launch_cells, int)
                                                           and self.momentum_one_launch_cells >= 0),
                "momentum_one_launch_cells", self.momentum_one_launch_cells, "none (auto) or a non-negative integer")
        require(self.momentum_preconditioner in ("jacobi", "multigrid"), "momentum_preconditioner",
                self.momentum_preconditioner, "'jacobi' or 'multigrid'")
        require(self.momentum_solver in ("auto", "cg", "fdm"), "momentum_solver", self.momentum_solver,
                "'auto', 'cg' or 'fdm'")


def _tangential_end(code: int) -> str:
    return {CODE_DIRICHLET: "dirichlet", CODE_SLIP: "neumann", CODE_OUTFLOW: "neumann",
            CODE_PERIODIC: "periodic"}[code]


def _pressure_end(b) -> str:
    if b.kind == BoundaryKind.PERIODIC:
        return "periodic"
    return "dirichlet" if b.pressure_dirichlet else "neumann"


def _axis_struct(ax: AxisGeometry, device) -> KF.Axis:
    a = KF.Axis()
    a.xc = wp.array(ax.ghosted_centres(GHOST), dtype=wp.float64, device=device)
    a.dxc = wp.array(ax.ghosted_widths(GHOST), dtype=wp.float64, device=device)
    a.dxf = wp.array(ax.face_distances(GHOST), dtype=wp.float64, device=device)
    return a


class FluidSolver:
    """Owns the fluid fields on one device and advances them by one projection step."""

    def __init__(self, grid: Grid, boundaries: Boundaries, fluid: FluidProperties, settings: FluidSettings,
                 body_force=(0.0, 0.0), device="cpu", dtype=wp.float32, launcher: Launcher | None = None):
        if grid.nx < 2 or grid.ny < 2:
            raise ConfigError(f"grid cells = ({grid.nx}, {grid.ny}) is not allowed: at least 2 cells per direction")
        self.grid, self.bcs, self.props, self.settings = grid, boundaries, fluid, settings
        self.device = wp.get_device(device)
        self.dtype = dtype
        self.L = launcher or Launcher(self.device)
        self.nu = fluid.kinematic_viscosity
        self.body_force = (float(body_force[0]), float(body_force[1]))
        dev = self.device
        nx, ny = grid.nx, grid.ny
        self.codes_host = boundaries.codes()
        self.codes = wp.array(self.codes_host, dtype=wp.int32, device=dev)
        pcodes = [{"neumann": 0, "dirichlet": 1, "periodic": 2}[_pressure_end(boundaries.side(s))] for s in SIDES]
        self.pcodes = wp.array(np.array(pcodes, dtype=np.int32), dtype=wp.int32, device=dev)

        # fields
        self.u = wp.zeros(grid.shape_u, dtype=dtype, device=dev)
        self.v = wp.zeros(grid.shape_v, dtype=dtype, device=dev)
        self.p = wp.zeros(grid.shape_p, dtype=dtype, device=dev)
        self.phi = wp.zeros(grid.shape_p, dtype=dtype, device=dev)
        self.force_u = wp.zeros(grid.shape_u, dtype=dtype, device=dev)  # immersed-boundary forcing [m/s^2]
        self.force_v = wp.zeros(grid.shape_v, dtype=dtype, device=dev)
        self.use_force = 0
        self.clock = wp.zeros(3, dtype=wp.float64, device=dev)  # t, dt, dt_prev
        self.gx = _axis_struct(grid.ax, dev)
        self.gy = _axis_struct(grid.ay, dev)

        # unknowns of the momentum equations: u (faces in x, cells in y), v (cells in x, faces in y)
        cb, ct = self.codes_host[2], self.codes_host[3]
        cl, cr = self.codes_host[0], self.codes_host[1]
        self.su_x = face_axis(grid.ax)
        self.su_y = cell_axis(grid.ay, _tangential_end(cb), _tangential_end(ct), quadratic_walls=True)
        self.sv_x = cell_axis(grid.ax, _tangential_end(cl), _tangential_end(cr), quadratic_walls=True)
        self.sv_y = face_axis(grid.ay)
        shape_u = (self.su_x.n, self.su_y.n)
        shape_v = (self.sv_x.n, self.sv_y.n)
        self.conv_u = wp.zeros(shape_u, dtype=dtype, device=dev)
        self.conv_v = wp.zeros(shape_v, dtype=dtype, device=dev)
        self.rhs_u = wp.zeros(shape_u, dtype=dtype, device=dev)
        self.rhs_v = wp.zeros(shape_v, dtype=dtype, device=dev)
        self.implicit = settings.diffusion == Diffusion.CRANK_NICOLSON
        self._momentum_multigrids: list = []  # the V-cycles of the momentum preconditioner, if any
        if self.implicit:
            self.du = wp.zeros(shape_u, dtype=dtype, device=dev)
            self.dv = wp.zeros(shape_v, dtype=dtype, device=dev)
            self.bu = wp.zeros(shape_u, dtype=dtype, device=dev)
            self.bv = wp.zeros(shape_v, dtype=dtype, device=dev)
            # implicit part of the last increment: the next momentum solve's initial guess (weight_rhs)
            self.corr_u = wp.zeros(shape_u, dtype=dtype, device=dev)
            self.corr_v = wp.zeros(shape_v, dtype=dtype, device=dev)
            self.op_u = Operator2D(self.su_x, self.su_y, 0.0, 1.0, dev, dtype)
            self.op_v = Operator2D(self.sv_x, self.sv_y, 0.0, 1.0, dev, dtype)
            self.op_v.ab = self.op_u.ab  # one device array of coefficients [nu dt / 2, 1] for both
            mom = SolverSettings(kind="cg", tol=settings.momentum_tol, max_iter=settings.momentum_max_iter,
                                 one_launch_cells=settings.momentum_one_launch_cells)
            blocks = [(self.op_u, self.du, self.bu), (self.op_v, self.dv, self.bv)]
            if settings.momentum_solver_on(dev, [(self.su_x, self.su_y), (self.sv_x, self.sv_y)]) == "fdm":
                self.momentum_solver = FastDiagonalizationSolver(self.L, mom, blocks, dtype)
            else:
                pre = "jacobi"
                if settings.momentum_preconditioner == "multigrid":
                    normal = lambda ax: ("periodic",) * 2 if ax.periodic else ("dirichlet",) * 2  # noqa: E731
                    pre = [Multigrid(self.L, face_control_volumes(grid.ax), grid.ay, normal(grid.ax),
                                     (_tangential_end(cb), _tangential_end(ct)), dtype, fine_op=self.op_u),
                           Multigrid(self.L, grid.ax, face_control_volumes(grid.ay),
                                     (_tangential_end(cl), _tangential_end(cr)), normal(grid.ay), dtype,
                                     fine_op=self.op_v)]
                    self._momentum_multigrids = pre
                self.momentum_solver = CGSolver(self.L, mom, blocks, dtype, preconditioner=pre)
            self.wu = (wp.array(self.su_x.w, dtype=wp.float64, device=dev), wp.array(self.su_y.w, dtype=wp.float64, device=dev))
            self.wv = (wp.array(self.sv_x.w, dtype=wp.float64, device=dev), wp.array(self.sv_y.w, dtype=wp.float64, device=dev))

        # pressure
        ends_x = (_pressure_end(boundaries.left), _pressure_end(boundaries.right))
        ends_y = (_pressure_end(boundaries.bottom), _pressure_end(boundaries.top))
        self.div_b = wp.zeros((nx, ny), dtype=dtype, device=dev)
        self.phi_view = self.phi[GHOST:GHOST + nx, GHOST:GHOST + ny]
        self.pressure_solver = self._make_pressure_solver(ends_x, ends_y)
        self.rotational = 0.5 * self.nu if (self.implicit and settings.rotational) else 0.0
        # faces the projection corrects
        self.u_faces = (0 if cl in (CODE_OUTFLOW, CODE_PERIODIC) else 1, nx if cr == CODE_OUTFLOW else nx - 1)
        self.v_faces = (0 if cb in (CODE_OUTFLOW, CODE_PERIODIC) else 1, ny if ct == CODE_OUTFLOW else ny - 1)

        # boundary values (normal and tangential velocity per side, on the ghosted index along the side)
        self._bc_arrays = {}
        self._init_boundary_values(0.0)
        self.stats_acc = wp.zeros(8, dtype=wp.float64, device=dev)
        self.outflow_acc = wp.zeros(4, dtype=wp.float64, device=dev)
        self.centre_out = None
        self.node_out = None
        self.last_stats: dict | None = None
        self.fill_velocity_ghosts()  # boundary values of t = 0 in place

    # ---------------------------------------------------------------------------------------------
    # boundary data
    def _side_coords(self, side: str):
        g = self.grid
        if side in ("left", "right"):
            return g.ay.ghosted_centres(GHOST), g.ay.ghosted_faces(GHOST), g.ay
        return g.ax.ghosted_centres(GHOST), g.ax.ghosted_faces(GHOST), g.ax

    def _boundary_values(self, side: str, t: float):
        """(normal velocity component on the side's faces, tangential velocity along the side)."""
        b = self.bcs.side(side)
        centres, faces, ax = self._side_coords(side)
        sign = 1.0 if side in ("left", "bottom") else -1.0  # inflow direction as a velocity component
        un = np.zeros(len(centres))
        ut = np.zeros(len(faces))
        if b.kind == BoundaryKind.INLET:
            lo, hi = ax.faces[0], ax.faces[-1]
            un = sign * inlet_profile(b, centres, lo, hi, t)
            inside = (centres < lo) | (centres > hi)
            un[inside] = 0.0 if b.profile == "parabolic" else un[inside]
        elif b.kind in (BoundaryKind.WALL, BoundaryKind.MOVING_WALL):
            ut[:] = b.speed
        return un, ut

    def _init_boundary_values(self, t: float) -> None:
        dev = self.device
        for side in SIDES:
            un, ut = self._boundary_values(side, t)
            self._bc_arrays[side] = (wp.array(un, dtype=wp.float64, device=dev), wp.array(ut, dtype=wp.float64, device=dev))

    def update_boundary_values(self, t: float) -> None:
        """Re-evaluate time-dependent inlet profiles at time t (host evaluation, upload; outside graphs)."""
        for side in SIDES:
            if self.bcs.side(side).time_dependent:
                un, _ = self._boundary_values(side, t)
                self._bc_arrays[side][0].assign(un)

    # ---------------------------------------------------------------------------------------------
    def set_clock(self, t: float, dt: float, dt_prev: float) -> None:
        """Write [t, dt, dt_prev] to the device (outside any captured graph); dt_prev = 0 starts AB2 with Euler."""
        self.clock.assign(np.array([t, dt, dt_prev], dtype=np.float64))
        if self.implicit:
            self.op_u.ab.assign(np.array([0.5 * self.nu * dt, 1.0]))
            for mg in self._momentum_multigrids:
                mg.active_depth = mg.depth_for(0.5 * self.nu * dt)

    @property
    def graph_key(self) -> tuple:
        """What the launch sequence of a step depends on besides the device data: the momentum V-cycles'
        depths, which follow dt (a captured step is valid for one key)."""
        return tuple(mg.active_depth for mg in self._momentum_multigrids)

    def fill_velocity_ghosts(self) -> None:
        L = self.L
        a = self._bc_arrays
        wp.launch(KB.fill_velocity_y_sides, dim=max(self.grid.shape_u[0], self.grid.shape_v[0]),
                  inputs=[self.u, self.v, self.codes, a["bottom"][0], a["top"][0], a["bottom"][1], a["top"][1],
                          self.grid.ny], device=L.device)
        wp.launch(KB.fill_velocity_x_sides, dim=max(self.grid.shape_u[1], self.grid.shape_v[1]),
                  inputs=[self.u, self.v, self.codes, a["left"][0], a["right"][0], a["left"][1], a["right"][1],
                          self.grid.nx], device=L.device)

    def fill_scalar_ghosts(self, f: wp.array) -> None:
        g = self.grid
        wp.launch(KB.fill_scalar_ghosts, dim=max(g.shape_p), inputs=[f, self.pcodes, g.nx, g.ny], device=self.device)

    def _outflow(self) -> None:
        g, L = self.grid, self.L
        for k, side in enumerate(SIDES):
            if self.codes_host[k] != CODE_OUTFLOW:
                continue
            b = self.bcs.side(side)
            convective = 1 if b.mode == "convective" else 0
            if side in ("left", "right"):
                field, axis, n_along, w_along = self.u, 0, g.ny, self.gy.dxc
                index = GHOST if side == "left" else GHOST + g.nx
                inner = index + 1 if side == "left" else index - 1
                dist = float(g.ax.widths[0] if side == "left" else g.ax.widths[-1])
                length = g.ay.length
            else:
                field, axis, n_along, w_along = self.v, 1, g.nx, self.gx.dxc
                index = GHOST if side == "bottom" else GHOST + g.ny
                inner = index + 1 if side == "bottom" else index - 1
                dist = float(g.ay.widths[0] if side == "bottom" else g.ay.widths[-1])
                length = g.ax.length
            outward = -1.0 if side in ("left", "bottom") else 1.0
            wp.launch(K.clear_slots, dim=1, inputs=[self.outflow_acc, k, 1], device=L.device)
            bd = L.block_dim
            n = int(math.ceil(n_along / bd) * bd)
            wp.launch(KF.side_flux, dim=n, inputs=[field, index, axis, n_along, w_along, self.outflow_acc, k],
                      device=L.device, block_dim=bd)
            wp.launch(KF.outflow_update, dim=n_along,
                      inputs=[field, index, inner, axis, n_along, wp.float64(dist), wp.float64(outward),
                              wp.float64(length), convective, self.clock, self.outflow_acc, k], device=L.device)

    # ---------------------------------------------------------------------------------------------
    def predict(self) -> None:
        """Steps 1-2: boundary values of t^{n+1}, explicit increments rhs_u, rhs_v (AB2 history updated)."""
        L = self.L
        self._outflow()
        self.fill_velocity_ghosts()
        scheme = 1 if self.settings.convection == Convection.QUICK else 0
        imp = 1 if self.implicit else 0
        fbx, fby = self.body_force
        L.group(KF.momentum_rhs_pair, [self.rhs_u.shape, self.rhs_v.shape],
                [[fbx, self.su_x.offset, self.su_y.offset, NB, self.conv_u, self.rhs_u],
                 [fby, self.sv_x.offset, self.sv_y.offset, NB, self.conv_v, self.rhs_v]],
                [self.u, self.v, self.p, self.gx, self.gy, self.clock, self.nu, scheme, imp])

    def advance_momentum(self) -> None:
        """Steps 3-4: u* = u^n + du with the forcing in force_u/force_v (when use_force is set)."""
        L = self.L
        uf = self.use_force
        if self.implicit:
            L.group(KF.weight_rhs_pair, [self.rhs_u.shape, self.rhs_v.shape],
                    [[self.rhs_u, self.force_u, *self.wu, self.su_x.offset, self.su_y.offset, NB, self.corr_u, self.bu,
                      self.du],
                     [self.rhs_v, self.force_v, *self.wv, self.sv_x.offset, self.sv_y.offset, NB, self.corr_v, self.bv,
                      self.dv]], [uf, self.clock])
            self.momentum_solver.solve()
            L.group(KF.apply_implicit_increment_pair, [self.du.shape, self.dv.shape],
                    [[self.u, self.du, self.rhs_u, self.force_u, self.su_x.offset, self.su_y.offset, NB, self.corr_u],
                     [self.v, self.dv, self.rhs_v, self.force_v, self.sv_x.offset, self.sv_y.offset, NB, self.corr_v]],
                    [uf, self.clock])
        else:
            L.group(KF.add_increment_pair, [self.rhs_u.shape, self.rhs_v.shape],
                    [[self.u, self.rhs_u, self.force_u, self.su_x.offset, self.su_y.offset, NB],
                     [self.v, self.rhs_v, self.force_v, self.sv_x.offset, self.sv_y.offset, NB]], [uf, self.clock])
        self.fill_velocity_ghosts()

    def _make_pressure_solver(self, ends_x, ends_y):
        """The solver of ``M phi = div_b`` (a subclass with another continuity equation has its own)."""
        g = self.grid
        return make_pressure_solver(self.L, self.settings.pressure, g.ax, g.ay, ends_x, ends_y, self.phi_view,
                                    self.div_b, self.dtype)

    def _pressure_rhs(self) -> None:
        """div_b = -(net outward volume flux of u*) / dt."""
        g = self.grid
        self.L.launch(KF.divergence_rhs, (g.nx, g.ny), [self.u, self.v, self.gx, self.gy, self.clock, NB, self.div_b])

    def project(self) -> None:
        """Step 5: pressure solve, velocity correction, pressure update."""
        L, g = self.L, self.grid
        self._pressure_rhs()
        self.pressure_solver.solve()
        self.fill_scalar_ghosts(self.phi)
        (u0, u1), (v0, v1) = self.u_faces, self.v_faces
        L.group(KF.project_and_update_pressure, [(u1 - u0 + 1, g.ny), (g.nx, v1 - v0 + 1), (g.nx, g.ny)],
                [[u0, u1, NB], [v0, v1, NB], [NB]],
                [self.u, self.v, self.p, self.phi, self.div_b, self.gx, self.gy, self.clock, g.nx, g.ny, self.rotational],
                traffic_names=["project_u", "project_v", "update_pressure"])
        self.fill_scalar_ghosts(self.p)
        self.fill_velocity_ghosts()

    def step(self) -> None:
        """One full step (no immersed boundaries); set_clock must have been called."""
        self.predict()
        self.advance_momentum()
        self.project()

    # ---------------------------------------------------------------------------------------------
    # host-side helpers (read back: call on schedules only)
    def compute_stats(self) -> None:
        g = self.grid
        wp.launch(K.clear_slots, dim=1, inputs=[self.stats_acc, 0, 8], device=self.device)
        self.L.launch(KF.flow_stats, (g.nx, g.ny), [self.u, self.v, self.gx, self.gy, NB, g.nx, g.ny, self.stats_acc])

    def stats(self) -> dict:
        """Reductions over the field (one read-back); also kept as ``last_stats`` for the checks that
        follow the health check in the same step."""
        self.compute_stats()
        a = self.stats_acc.numpy()
        self.last_stats = {"cfl_rate": float(a[0]), "nonfinite": int(a[1]),
                           "kinetic_energy": float(a[2] * self.props.density), "max_speed": float(a[3]),
                           "max_divergence": float(a[4])}
        return dict(self.last_stats)

    def set_initial_velocity(self, iv) -> None:
        """None (rest), (u, v) constant, or a function(x, y) -> (u, v) evaluated on the face coordinates."""
        if iv is None:
            self.fill_velocity_ghosts()
            return
        (xu, yu), (xv, yv) = self.face_coordinates()
        if callable(iv):
            Xu, Yu = np.meshgrid(xu, yu, indexing="ij")
            Xv, Yv = np.meshgrid(xv, yv, indexing="ij")
            u = np.asarray(iv(Xu, Yu)[0], float) * np.ones_like(Xu)
            v = np.asarray(iv(Xv, Yv)[1], float) * np.ones_like(Xv)
        else:
            u = np.full((len(xu), len(yu)), float(iv[0]))
            v = np.full((len(xv), len(yv)), float(iv[1]))
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v))):
            raise ConfigError("initial_velocity gives non-finite values")
        self.set_interior("u", u)
        self.set_interior("v", v)

    def state_arrays_device(self) -> dict:
        """The arrays that carry the fluid from one step to the next (the last good state copies them)."""
        return {"u": self.u, "v": self.v, "p": self.p, "phi": self.phi, "conv_u": self.conv_u, "conv_v": self.conv_v}

    def diagnostics(self) -> dict:
        """The fluid's row of the time series: energy, speed, divergence, CFL rate, solver iterations."""
        st = self.stats()
        row = {"kinetic_energy": st["kinetic_energy"], "max_speed": st["max_speed"],
               "max_divergence": st["max_divergence"], "cfl_rate": st["cfl_rate"]}
        ps = self.pressure_solver.stats()
        row.update(pressure_iterations=ps.iterations, pressure_residual=ps.residual,
                   pressure_max_iterations=ps.max_iterations)
        if self.implicit:
            ms = self.momentum_solver.stats()
            row.update(momentum_iterations=ms.iterations, momentum_residual=ms.residual)
        return row

    def health(self, failed_seen: dict) -> list[str]:
        """What went wrong since the last check (every stepper with a fluid reports this): solves that
        did not converge, with the iterations and the residual the failed one reached (not those of a
        later solve that converged), and non-finite velocities. ``failed_seen`` (the caller's) keeps
        the count of failed solves already reported."""
        msgs = []
        solvers = [("pressure", self.pressure_solver)] + ([("momentum", self.momentum_solver)] if self.implicit else [])
        for name, solver in solvers:
            st = solver.stats()
            new = st.failed_solves - failed_seen.get(name, 0)
            if new > 0:
                failed_seen[name] = st.failed_solves
                knob = "pressure.max_iter" if name == "pressure" else "momentum_max_iter"
                msgs.append(f"{new} {name} solve(s) did not converge (the last stopped after {st.failed_iterations} "
                            f"iterations at relative residual {st.failed_residual:.3g}, tol {solver.settings.tol:g}); "
                            f"raise numerics.{knob} or reduce dt")
        nonfinite = self.stats()["nonfinite"]
        if nonfinite > 0:
            msgs.append(f"the velocity field has {nonfinite} non-finite values (the run diverged; reduce the time "
                        "step / CFL number or use convection = 'quick')")
        return msgs

    def stable_step(self, cfl: float, reference_speed: float, body_speed: float = 0.0,
                    body_spacing: float | None = None) -> float:
        """The adaptive step of every stepper with a fluid: the CFL limit of the flow and of moving
        bodies (``body_speed`` over ``body_spacing``, a marker moves at most cfl * h); for a fluid at
        rest that of ``reference_speed``; with nothing moving at all, a viscous time. nan if the flow
        is not finite."""
        rate = self.stats()["cfl_rate"]
        if not (math.isfinite(rate) and math.isfinite(body_speed)):
            return math.nan
        h = self.grid.min_spacing
        rate = max(rate, body_speed / (body_spacing or h))
        if rate == 0.0:
            rate = reference_speed / h if reference_speed > 0 else 0.0
        dt = self.stable_dt(cfl, rate=rate)
        if not math.isfinite(dt):
            dt = 0.25 * h * h / self.nu
        return dt

    def stable_dt(self, cfl: float, rate: float | None = None) -> float:
        """Largest dt allowed by the CFL number (and the explicit viscous limit)."""
        if rate is None:
            rate = self.stats()["cfl_rate"]
        h2 = 1.0 / self.grid.ax.widths.min() ** 2 + 1.0 / self.grid.ay.widths.min() ** 2
        dt = cfl / rate if rate > 0 else math.inf
        if not self.implicit:
            # AB2 on diffusion is stable for dt * lambda_max <= 1; lambda_max <= nu (16/3) h2 with the quadratic
            # wall ghosts (Gershgorin on the wall rows); cfl <= 1 keeps a safety factor of 2 at cfl = 0.5
            dt = min(dt, cfl * 3.0 / (16.0 * self.nu * h2))
        return dt

    def centre_fields(self) -> dict[str, np.ndarray]:
        """u, v, p, vorticity, divergence at the cell centres (host arrays, shape (nx, ny))."""
        g = self.grid
        if self.centre_out is None:
            self.centre_out = wp.zeros((5, g.nx, g.ny), dtype=wp.float32, device=self.device)
        wp.launch(KF.cell_centre_fields, dim=(g.nx, g.ny),
                  inputs=[self.u, self.v, self.p, self.phi, self.div_b, self.gx, self.gy, self.clock,
                          wp.float64(self.rotational), g.nx, g.ny, self.centre_out], device=self.device)
        a = self.centre_out.numpy()
        return {"u": a[0], "v": a[1], "p": a[2], "vorticity": a[3], "divergence": a[4]}

    def node_velocity(self) -> np.ndarray:
        """Velocity at the grid nodes, boundary values included (host array (nx + 1, ny + 1, 2))."""
        g = self.grid
        if self.node_out is None:
            self.node_out = wp.zeros((2, g.nx + 1, g.ny + 1), dtype=wp.float32, device=self.device)
        wp.launch(KF.node_velocity, dim=(g.nx + 1, g.ny + 1), inputs=[self.u, self.v, self.gx, self.gy, g.nx, g.ny,
                                                                      int(g.ax.periodic), int(g.ay.periodic),
                                                                      self.node_out], device=self.device)
        return np.moveaxis(self.node_out.numpy(), 0, -1)

    def pressure_at_step_end(self) -> np.ndarray:
        """Pressure at t^{n+1} (host array (nx, ny)); the stored p is centred at t^{n+1/2}."""
        g = self.grid
        out = wp.zeros((g.nx, g.ny), dtype=wp.float64, device=self.device)
        wp.launch(KF.pressure_at_step_end, dim=(g.nx, g.ny), inputs=[self.p, self.phi, self.div_b, self.gx, self.gy,
                  self.clock, wp.float64(self.rotational), out], device=self.device)
        return out.numpy()

    def interior(self, name: str) -> np.ndarray:
        """Host copy of a field without ghosts: u (nx+1, ny), v (nx, ny+1), p (nx, ny)."""
        G, g = GHOST, self.grid
        if name == "u":
            return self.u.numpy()[G:G + g.nx + 1, G:G + g.ny]
        if name == "v":
            return self.v.numpy()[G:G + g.nx, G:G + g.ny + 1]
        if name == "p":
            return self.p.numpy()[G:G + g.nx, G:G + g.ny]
        raise KeyError(name)

    def set_interior(self, name: str, values: np.ndarray) -> None:
        G = GHOST
        arr = {"u": self.u, "v": self.v, "p": self.p}[name]
        a = arr.numpy()
        n0, n1 = values.shape
        a[G:G + n0, G:G + n1] = values
        arr.assign(a)
        if name == "p":
            self.fill_scalar_ghosts(self.p)
        else:
            self.fill_velocity_ghosts()

    def face_coordinates(self):
        """(x of u-faces, y of u-faces), (x of v-faces, y of v-faces) as 1D host arrays."""
        g = self.grid
        return (g.ax.faces, g.ay.centres), (g.ax.centres, g.ay.faces)
