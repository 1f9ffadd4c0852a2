"""The volume-averaged fluid of the unresolved mode: the projection step of rcfdem_warp/fluid.py with
the continuity equation d(eps)/dt + div(eps u) = 0 (docs/unresolved.md).

Model A (Gidaspow's, "set II" of Zhou et al. 2010), divided by eps with continuity:
``du/dt + u.grad u = -grad p / rho + nu lap u + g - F_drag / (rho eps)``, the drag's reaction spread
on the faces as a forcing (``force_u``/``force_v``), the viscous stress's eps-gradient term dropped
(the common simplification; small where eps varies over a few diameters). The projection enforces
the averaged continuity exactly: ``u = u* - dt grad phi`` with ``div(eps grad phi) = (div(eps u*) +
(eps^{n+1} - eps^n) / dt) / dt``, solved by CG preconditioned with the constant-coefficient multigrid
V-cycle (spectrally equivalent within max eps / min eps). The pressure update is the plain
incremental one (the rotational correction assumes div u* is the whole splitting error).
"""

from __future__ import annotations

import warp as wp

from rcfdem_warp.kernels import fluid as KF
from rcfdem_warp.kernels import linalg as K
from rcfdem_warp.kernels import unresolved as KU

from ..fluid import FluidSolver, _pressure_end
from ..launch import NB
from ..linsolve import CGSolver, Multigrid, Operator2D, SolverSettings, pure_neumann
from ..stencil import cell_axis

__all__ = ["VolumeAveragedFluid"]


class WeightedPoissonCG(CGSolver):
    """CG on the volume-weighted ``-div(eps grad x) = b`` (eps on the faces, device arrays that may
    change between solves), preconditioned by the multigrid V-cycle of the plain Laplacian."""

    def __init__(self, launcher, settings: SolverSettings, op: Operator2D, x, b, eps_x, eps_y, multigrid,
                 null_space: bool, dtype):
        super().__init__(launcher, settings, [(op, x, b)], dtype, preconditioner=multigrid, null_space=null_space)
        self.eps_x, self.eps_y = eps_x, eps_y

    def _iteration(self) -> None:
        L, acc = self.L, self.acc
        bk = self.blocks[0]
        op = bk.op
        L.launch(KU.weighted_apply, op.shape, [bk.p, op.sx, op.sy, self.eps_x, self.eps_y, NB, bk.q, acc, 1])
        L.launch(K.cg_step, op.shape, [bk.x, bk.r, bk.p, bk.q, acc, NB])
        L.single(K.cg_after_update, [acc, self.ctl, self.settings.tol, self.settings.max_iter])
        self._precondition()
        L.launch(K.cg_direction, op.shape, [bk.p, bk.z, acc, NB])
        L.single(K.cg_next, [acc])

    def solve(self) -> None:
        L, acc = self.L, self.acc
        bk = self.blocks[0]
        op = bk.op
        if self.null_space:
            self._project_rhs()
        L.single(K.clear_slots, [acc, 0, 5])
        L.launch(KU.weighted_residual, op.shape, [bk.x, bk.b, op.sx, op.sy, self.eps_x, self.eps_y, NB, bk.r, acc, 2])
        L.launch(K.dot, op.shape, [bk.b, bk.b, NB, acc, 3])
        self._precondition()
        L.launch(K.copy2d, op.shape, [bk.z, bk.p, NB])
        L.single(K.cg_begin, [acc, self.ctl, self.settings.tol, self.settings.max_iter])
        wp.capture_while(self.loop_flag, self._iteration)
        L.single(K.cg_finish, [acc, self.ctl])
        if self.null_space:
            self._remove_mean()


class VolumeAveragedFluid(FluidSolver):
    """FluidSolver whose projection enforces d(eps)/dt + div(eps u) = 0 with the void fraction of the
    particles (``eps`` at the cells, ``eps_old`` of the previous step, ``eps_x``/``eps_y`` on the faces;
    the unresolved stepper fills them)."""

    def __init__(self, grid, boundaries, fluid, settings, **kw):
        super().__init__(grid, boundaries, fluid, settings, **kw)
        dev, nx, ny = self.device, grid.nx, grid.ny
        self.rotational = 0.0
        self.use_force = 1  # the drag's reaction acts inside the momentum step
        self.eps = wp.ones((nx, ny), dtype=wp.float64, device=dev)
        self.eps_old = wp.ones((nx, ny), dtype=wp.float64, device=dev)
        self.eps_x = wp.ones((nx + 1, ny), dtype=wp.float64, device=dev)
        self.eps_y = wp.ones((nx, ny + 1), dtype=wp.float64, device=dev)
        ends_x = (_pressure_end(boundaries.left), _pressure_end(boundaries.right))
        ends_y = (_pressure_end(boundaries.bottom), _pressure_end(boundaries.top))
        op = Operator2D(cell_axis(grid.ax, *ends_x), cell_axis(grid.ay, *ends_y), 1.0, 0.0, dev, self.dtype)
        ps = settings.pressure
        mg = Multigrid(self.L, grid.ax, grid.ay, ends_x, ends_y, self.dtype, smoothing=ps.smoothing,
                       direct_cells=ps.direct_cells_on(dev))
        self.pressure_solver = WeightedPoissonCG(self.L, ps, op, self.phi_view, self.div_b, self.eps_x, self.eps_y,
                                                 mg, pure_neumann(ends_x, ends_y), self.dtype)

    def project(self) -> None:
        L, g = self.L, self.grid
        wp.launch(KU.continuity_rhs, dim=(g.nx, g.ny), inputs=[self.u, self.v, self.eps_x, self.eps_y, self.eps,
                                                               self.eps_old, self.gx, self.gy, self.clock, self.div_b],
                  device=L.device)
        self.pressure_solver.solve()
        self.fill_scalar_ghosts(self.phi)
        f0, f1 = self.u_faces
        L.launch(KF.project_u, (f1 - f0 + 1, g.ny), [self.u, self.phi, self.gx, self.clock, f0, f1, g.ny, NB])
        f0, f1 = self.v_faces
        L.launch(KF.project_v, (g.nx, f1 - f0 + 1), [self.v, self.phi, self.gy, self.clock, f0, f1, g.nx, NB])
        L.launch(KF.update_pressure, (g.nx, g.ny), [self.p, self.phi, self.div_b, self.gx, self.gy, self.clock,
                                                     0.0, NB])
        self.fill_scalar_ghosts(self.p)
        self.fill_velocity_ghosts()
