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

from rcfdem_warp.kernels import unresolved as KU

from ..fluid import FluidSolver
from ..launch import NB
from ..linsolve import PQ, RR, CGSolver, Multigrid, Operator2D, SolverSettings, pure_neumann
from ..stencil import cell_axis

__all__ = ["VolumeAveragedFluid"]


class WeightedPoissonCG(CGSolver):
    """CG on the volume-weighted ``-div(eps grad x) = b`` (eps on the faces, device arrays that may
    change between solves), preconditioned by the multigrid V-cycle of the plain Laplacian."""

    def __init__(self, launcher, settings: SolverSettings, op: Operator2D, x, b, eps_x, eps_y, multigrid,
                 null_space: bool, dtype):
        super().__init__(launcher, settings, [(op, x, b)], dtype, preconditioner=multigrid, null_space=null_space)
        self.eps_x, self.eps_y = eps_x, eps_y

    def _apply_operator(self, bk) -> None:
        op = bk.op
        self.L.launch(KU.weighted_apply, op.shape, [bk.p, op.sx, op.sy, self.eps_x, self.eps_y, NB, bk.q, self.acc,
                                                    PQ])

    def _residual(self, bk) -> None:
        op = bk.op
        self.L.launch(KU.weighted_residual, op.shape, [bk.x, bk.b, op.sx, op.sy, self.eps_x, self.eps_y, NB, bk.r,
                                                       self.acc, RR])


class VolumeAveragedFluid(FluidSolver):
    """FluidSolver whose projection enforces d(eps)/dt + div(eps u) = 0 with the void fraction of the
    particles (``eps`` at the cells, ``eps_old`` of the previous step, ``eps_x``/``eps_y`` on the faces;
    the unresolved stepper fills them)."""

    def __init__(self, grid, boundaries, fluid, settings, **kw):
        super().__init__(grid, boundaries, fluid, settings, **kw)
        self.rotational = 0.0
        self.use_force = 1  # the drag's reaction acts inside the momentum step

    def _make_pressure_solver(self, ends_x, ends_y):
        g, dev = self.grid, self.device
        nx, ny = g.nx, g.ny
        self.eps = wp.ones((nx, ny), dtype=wp.float64, device=dev)
        self.eps_old = wp.ones((nx, ny), dtype=wp.float64, device=dev)
        self.eps_x = wp.ones((nx + 1, ny), dtype=wp.float64, device=dev)
        self.eps_y = wp.ones((nx, ny + 1), dtype=wp.float64, device=dev)
        op = Operator2D(cell_axis(g.ax, *ends_x), cell_axis(g.ay, *ends_y), 1.0, 0.0, dev, self.dtype)
        ps = self.settings.pressure
        mg = Multigrid(self.L, g.ax, g.ay, ends_x, ends_y, self.dtype, smoothing=ps.smoothing,
                       direct_cells=ps.direct_cells_on(dev), fuse_cells=ps.fuse_cells_on(dev),
                       tail_cells=ps.tail_cells_on(dev))
        return WeightedPoissonCG(self.L, ps, op, self.phi_view, self.div_b, self.eps_x, self.eps_y, mg,
                                 pure_neumann(ends_x, ends_y), self.dtype)

    def _pressure_rhs(self) -> None:
        g = self.grid
        wp.launch(KU.continuity_rhs, dim=(g.nx, g.ny), inputs=[self.u, self.v, self.eps_x, self.eps_y, self.eps,
                                                               self.eps_old, self.gx, self.gy, self.clock, self.div_b],
                  device=self.device)
