"""The pressure solver of a scene: the kind its settings choose (Jacobi, CG, multigrid-preconditioned
CG with point or line smoothing, the exact solve by fast diagonalization) for the Poisson operator of the grid. This factory is the one place
that knows both the solvers (``linsolve``) and the line-smoothed multigrid (``line_multigrid``), so
neither imports the other's users.
"""

from __future__ import annotations

import warp as wp

from .fast_diagonalization import FastDiagonalizationSolver
from .grid import AxisGeometry
from .launch import Launcher
from .line_multigrid import LineMultigrid
from .linsolve import (LINE_SMOOTHER_ASPECT, CGSolver, JacobiSolver, Multigrid, Operator2D, PressureSolverKind,
                       SolverSettings, max_cell_aspect, pure_neumann)
from .stencil import cell_axis

__all__ = ["make_pressure_solver"]


def make_pressure_solver(launcher: Launcher, settings: SolverSettings, ax: AxisGeometry, ay: AxisGeometry,
                         ends_x: tuple[str, str], ends_y: tuple[str, str], x: wp.array, b: wp.array, dtype):
    """Build the pressure solver of the chosen kind for the Poisson operator on (ax, ay)."""
    dev = launcher.device
    op = Operator2D(cell_axis(ax, *ends_x), cell_axis(ay, *ends_y), 1.0, 0.0, dev, dtype)
    null_space = pure_neumann(ends_x, ends_y)
    kind = settings.kind_on(dev, op.host_x, op.host_y)
    if kind == PressureSolverKind.FDM:
        return FastDiagonalizationSolver(launcher, settings, [(op, x, b)], dtype, null_space=null_space)
    if kind == PressureSolverKind.JACOBI:
        return JacobiSolver(launcher, settings, op, x, b, dtype, null_space=null_space)
    pre = "jacobi"
    if kind == PressureSolverKind.MGPCG:
        smoother = settings.smoother
        if smoother == "auto":
            smoother = "line" if max_cell_aspect(ax, ay) > LINE_SMOOTHER_ASPECT else "point"
        if smoother == "line":
            # one line sweep in each direction and colour before and after the coarse correction
            line_solver = None if settings.line_solver == "auto" else settings.line_solver
            pre = LineMultigrid(launcher, ax, ay, ends_x, ends_y, dtype, smoothing=1, line_solver=line_solver,
                                direct_cells=settings.direct_cells_on(dev), fuse_cells=settings.fuse_cells_on(dev))
        else:
            pre = Multigrid(launcher, ax, ay, ends_x, ends_y, dtype, smoothing=settings.smoothing,
                            direct_cells=settings.direct_cells_on(dev), fuse_cells=settings.fuse_cells_on(dev),
                            tail_cells=settings.tail_cells_on(dev))
    return CGSolver(launcher, settings, [(op, x, b)], dtype, preconditioner=pre, null_space=null_space)
