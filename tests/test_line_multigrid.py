"""Line-relaxation multigrid (rcfdem_warp/line_multigrid.py): same solution as the project's MGPCG,
few iterations on the strongly stretched grids around bodies, every boundary combination."""

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.grid import Grid, GridSpec, StretchedAxis, UniformAxis
from rcfdem_warp.launch import Launcher
from rcfdem_warp.linsolve import SolverSettings
from rcfdem_warp.pressure import make_pressure_solver

wp.config.quiet = True


def _solve(smoother, g, ends_x, ends_y, rhs, dtype=wp.float64, tol=1e-10):
    L = Launcher("cpu")
    x = wp.zeros((g.nx, g.ny), dtype=dtype)
    b = wp.array(rhs, dtype=dtype)
    s = make_pressure_solver(L, SolverSettings(kind="mgpcg", tol=tol, max_iter=400, smoother=smoother), g.ax, g.ay,
                             ends_x, ends_y, x, b, dtype)
    s.solve()
    return x.numpy(), s.stats()


def _stretched(ratio=1.1):
    # uniform core of h = 1/32 in a 12 x 8 box: cells up to ~35 h next to the core (aspect ~35)
    h = 1 / 32
    return Grid(GridSpec(x=StretchedAxis(lo=0, hi=12, core_lo=3, core_hi=5, h=h, max_ratio=ratio),
                         y=StretchedAxis(lo=0, hi=8, core_lo=3.5, core_hi=4.5, h=h, max_ratio=ratio)))


@pytest.mark.parametrize("ends", [(("neumann", "dirichlet"), ("neumann", "neumann")),
                                  (("dirichlet", "dirichlet"), ("dirichlet", "neumann")),
                                  (("neumann", "neumann"), ("neumann", "neumann"))])
def test_same_solution_as_point_multigrid_with_fewer_iterations(ends):
    g = _stretched()
    rng = np.random.default_rng(0)
    rhs = rng.standard_normal((g.nx, g.ny)) * np.outer(g.ax.widths, g.ay.widths)
    if ends[0] == ("neumann", "neumann") and ends[1] == ("neumann", "neumann"):
        rhs -= rhs.mean()  # compatible right-hand side of the all-Neumann problem
    xl, sl = _solve("line", g, *ends, rhs)
    xp, sp = _solve("point", g, *ends, rhs)
    assert sl.converged and sp.converged
    # both to a relative residual of 1e-10: the solutions agree to ~1e-10 of their size (times the
    # condition number's effect, ~1e2 here)
    scale = np.abs(xp).max()
    np.testing.assert_allclose(xl, xp, rtol=0, atol=1e-7 * scale)
    # the line smoother is robust to the aspect ratio: measured 8-9 iterations vs 60+ for the point smoother
    assert sl.iterations <= 12 and sl.iterations < 0.5 * sp.iterations, (sl.iterations, sp.iterations)


def test_periodic_direction():
    g = Grid(GridSpec(x=UniformAxis(lo=0, hi=2, cells=64),
                      y=StretchedAxis(lo=0, hi=4, core_lo=1.5, core_hi=2.5, h=1 / 32, max_ratio=1.1)),
             periodic_x=True)
    X, Y = np.meshgrid(g.ax.centres, g.ay.centres, indexing="ij")
    rhs = np.sin(np.pi * X) * np.exp(-((Y - 2.0) ** 2)) * np.outer(g.ax.widths, g.ay.widths)
    xl, sl = _solve("line", g, ("periodic", "periodic"), ("neumann", "dirichlet"), rhs)
    xp, sp = _solve("point", g, ("periodic", "periodic"), ("neumann", "dirichlet"), rhs)
    assert sl.converged
    np.testing.assert_allclose(xl, xp, rtol=0, atol=1e-7 * np.abs(xp).max())


def test_float32_cylinder_grid():
    from rcfdem_warp.scenes.cylinder import cylinder_grid

    g = Grid(cylinder_grid(10))
    rhs = np.random.default_rng(1).standard_normal((g.nx, g.ny)) * np.outer(g.ax.widths, g.ay.widths)
    _, s = _solve("line", g, ("neumann", "dirichlet"), ("neumann", "neumann"), rhs,
                  dtype=wp.float32, tol=1e-6)
    # float32 to 1e-6: 5 iterations measured at D/10, D/20 and D/40 (the point smoother: 40, 75, 151)
    assert s.converged and s.iterations <= 8


def test_parallel_cyclic_reduction_matches_thomas():
    """The GPU line solvers (PCR in log2 n launches, and in one launch per sweep with a thread block per
    line) give the same V-cycle as the CPU one (Thomas): same iterations and solution."""
    from rcfdem_warp.line_multigrid import LineMultigrid
    from rcfdem_warp.linsolve import CGSolver, Operator2D
    from rcfdem_warp.stencil import cell_axis

    g = _stretched()
    L = Launcher("cpu")
    ends = (("neumann", "dirichlet"), ("neumann", "neumann"))
    rhs = np.random.default_rng(2).standard_normal((g.nx, g.ny)) * np.outer(g.ax.widths, g.ay.widths)
    out = {}
    for solver in ("thomas", "pcr", "block"):
        x = wp.zeros((g.nx, g.ny), dtype=wp.float64)
        b = wp.array(rhs, dtype=wp.float64)
        op = Operator2D(cell_axis(g.ax, *ends[0]), cell_axis(g.ay, *ends[1]), 1.0, 0.0, "cpu")
        pre = LineMultigrid(L, g.ax, g.ay, *ends, wp.float64, line_solver=solver, pcr_min=4)
        cg = CGSolver(L, SolverSettings(kind="mgpcg", tol=1e-10, max_iter=100), [(op, x, b)], wp.float64,
                      preconditioner=pre)
        cg.solve()
        out[solver] = (x.numpy(), cg.stats().iterations)
    for solver in ("pcr", "block"):
        assert out[solver][1] == out["thomas"][1], solver
        # the eliminations differ only by rounding (diagonally dominant tridiagonal systems)
        np.testing.assert_allclose(out[solver][0], out["thomas"][0], rtol=0,
                                   atol=1e-9 * np.abs(out["thomas"][0]).max())


def test_auto_smoother_picks_line_relaxation_only_on_strongly_stretched_grids():
    from rcfdem_warp.line_multigrid import LineMultigrid
    from rcfdem_warp.linsolve import LINE_SMOOTHER_ASPECT, Multigrid, max_cell_aspect

    def pre(g):
        s = make_pressure_solver(Launcher("cpu"), SolverSettings(kind="mgpcg"), g.ax, g.ay, ("neumann", "dirichlet"),
                                 ("neumann", "neumann"), wp.zeros((g.nx, g.ny), dtype=wp.float32),
                                 wp.zeros((g.nx, g.ny), dtype=wp.float32), wp.float32)
        return s.preconditioner

    stretched = _stretched()  # aspect ~35
    mild = Grid(GridSpec(x=StretchedAxis(lo=0, hi=1, core_lo=0.25, core_hi=0.75, h=1 / 32, max_ratio=1.16),
                         y=UniformAxis(lo=0, hi=1, cells=32)))
    assert max_cell_aspect(stretched.ax, stretched.ay) > LINE_SMOOTHER_ASPECT > max_cell_aspect(mild.ax, mild.ay)
    assert isinstance(pre(stretched), LineMultigrid)
    p = pre(mild)
    assert isinstance(p, Multigrid) and not isinstance(p, LineMultigrid)
    with pytest.raises(Exception, match="smoother"):
        SolverSettings(smoother="zebra")


def test_line_solver_setting_reaches_the_line_multigrid():
    g = _stretched()

    def pre(**kw):
        s = make_pressure_solver(Launcher("cpu"), SolverSettings(kind="mgpcg", smoother="line", **kw), g.ax, g.ay,
                                 ("neumann", "dirichlet"), ("neumann", "neumann"),
                                 wp.zeros((g.nx, g.ny), dtype=wp.float32), wp.zeros((g.nx, g.ny), dtype=wp.float32),
                                 wp.float32)
        return s.preconditioner

    assert pre().line_solver == "thomas"  # auto on the CPU
    assert pre(line_solver="pcr").line_solver == "pcr"
    assert pre(line_solver="block").line_solver == "block"
    with pytest.raises(Exception, match="line_solver"):
        SolverSettings(line_solver="lu")
