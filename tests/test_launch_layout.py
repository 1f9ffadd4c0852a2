"""The CUDA launch layout of the row kernels, exercised on the CPU: the threads of a row interleave over
its columns (kernels/linalg.py row_range), which the CPU's one-thread-per-row layout never does.
Each test runs the same work in both layouts and compares."""

import math

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.grid import Grid, GridSpec, StretchedAxis, UniformAxis
from rcfdem_warp.launch import Launcher
from rcfdem_warp.linsolve import SolverSettings
from rcfdem_warp.pressure import make_pressure_solver

wp.config.quiet = True

COLUMNS_PER_THREAD = 3  # odd, and not a divisor of the row lengths: partial last threads and both colour parities


def _interleaved_rows(self, ni, nj):
    """Launcher.rows as on CUDA (block_dim stays 1 on the CPU)."""
    nb = max(1, math.ceil(nj / COLUMNS_PER_THREAD))
    return ni * nb, nb


def _cavity_step_fields(steps=3, precision="float64", **numerics):
    from dataclasses import replace

    from rcfdem_warp.scenes.fluid import lid_driven_cavity
    from rcfdem_warp.steppers import FluidStepper

    sc = lid_driven_cavity(re=100, n=24, precision=precision)
    if numerics:
        num = sc.numerics
        pressure = {k: numerics.pop(k) for k in list(numerics) if k in ("tail_cells",)}
        sc = sc.with_changes(numerics=replace(num, pressure=replace(num.pressure, **pressure), **numerics))
    st = FluidStepper(sc, "cpu")
    dt, t = 0.5 / 24, 0.0
    for k in range(steps):
        st.prepare(t, dt, dt if k else 0.0)
        st.step()
        t += dt
    f = st.fluid
    return f.u.numpy(), f.v.numpy(), f.p.numpy()


def test_fluid_step_is_the_same_in_the_cuda_layout(monkeypatch):
    """Momentum (Jacobi-PCG), pressure (MGPCG, red-black smoother) and projection kernels: the same
    fields after three cavity steps in float64; only the reductions' summation order differs."""
    ref = _cavity_step_fields()
    monkeypatch.setattr(Launcher, "rows", _interleaved_rows)
    got = _cavity_step_fields()
    for a, b in zip(ref, got):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-11 * max(1.0, np.abs(a).max()))


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_fluid_step_is_the_same_in_one_launch_solves(precision):
    """The CPU's defaults run the momentum solve in one launch (kernels/block_cg.py) and the pressure
    V-cycle of the 24² cavity in one launch (kernels/vcycle_tail.py): the fields after three steps are
    those of the launch-by-launch solves, bit for bit."""
    ref = _cavity_step_fields(precision=precision, momentum_one_launch_cells=0, tail_cells=0)
    got = _cavity_step_fields(precision=precision)
    for a, b in zip(ref, got):
        np.testing.assert_array_equal(b, a)


@pytest.mark.parametrize("smoother,fuse_cells", [("point", 0), ("point", 1 << 16), ("line", 0), ("line", 1 << 16)])
def test_pressure_solve_is_the_same_in_the_cuda_layout(monkeypatch, smoother, fuse_cells):
    """Also with the fused multigrid kernels of CUDA's small levels (fuse_cells): the two-colour loops of
    prolong_sweep, rbgs_sweep_dot and rbgs_first_two_sweeps in interleaved threads."""
    g = Grid(GridSpec(x=StretchedAxis(lo=0, hi=6, core_lo=2, core_hi=3, h=1 / 16, max_ratio=1.1),
                      y=UniformAxis(lo=0, hi=1, cells=23)))
    rhs = np.random.default_rng(3).standard_normal((g.nx, g.ny)) * np.outer(g.ax.widths, g.ay.widths)

    def solve():
        x = wp.zeros((g.nx, g.ny), dtype=wp.float64)
        s = make_pressure_solver(Launcher("cpu"), SolverSettings(kind="mgpcg", tol=1e-10, max_iter=100,
                                                                 smoother=smoother, fuse_cells=fuse_cells),
                                 g.ax, g.ay, ("neumann", "dirichlet"), ("neumann", "neumann"), x,
                                 wp.array(rhs, dtype=wp.float64), wp.float64)
        s.solve()
        return x.numpy(), s.stats()

    xa, sa = solve()
    monkeypatch.setattr(Launcher, "rows", _interleaved_rows)
    xb, sb = solve()
    assert sa.converged and sb.converged and sa.iterations == sb.iterations
    np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-9 * np.abs(xa).max())


def test_auto_columns_per_thread():
    # one column per thread up to 2^20 cells, then 2, 4, 8 (at most), as measured on an H100
    assert [Launcher.auto_chunk(n * n) for n in (128, 512, 1023, 1024, 1448, 2048, 4096)] == [1, 1, 1, 2, 2, 8, 8]


def test_ibm_step_is_the_same_in_the_cuda_layout(monkeypatch):
    """The IBM stepper's row kernels (velocity composition, forcing field) and the line-smoothed
    pressure solve of the cylinder grid, in both layouts."""
    from rcfdem_warp.scenes.cylinder import cylinder
    from rcfdem_warp.steppers import build_stepper

    def fields():
        st = build_stepper(cylinder(re=100.0, resolution=10, end_time=1.0, precision="float64"), "cpu")
        dt, t = 0.02, 0.0
        for k in range(3):
            st.prepare(t, dt, dt if k else 0.0)
            st.step()
            t += dt
        f = st.fluid
        return f.u.numpy(), f.v.numpy(), f.p.numpy(), f.force_u.numpy()

    ref = fields()
    monkeypatch.setattr(Launcher, "rows", _interleaved_rows)
    got = fields()
    for a, b in zip(ref, got):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * max(1.0, np.abs(a).max()))


def _launches(fn) -> int:
    """Kernel launches (plain and tiled) that ``fn`` makes."""
    count = [0]
    real, real_tiled = wp.launch, wp.launch_tiled

    def launch(*a, **kw):
        count[0] += 1
        return real(*a, **kw)

    def tiled(*a, **kw):
        count[0] += 1
        return real_tiled(*a, **kw)

    wp.launch, wp.launch_tiled = launch, tiled
    try:
        fn()
    finally:
        wp.launch, wp.launch_tiled = real, real_tiled
    return count[0]


def _per_iteration(make_solver) -> tuple[float, int]:
    """Launches per iteration and per solve of a solver at two tolerances (two iteration counts)."""
    counts = []
    for tol in (1e-3, 1e-10):
        s = make_solver(tol)
        n = _launches(s.solve)
        counts.append((s.stats().iterations, n))
    (i1, n1), (i2, n2) = counts
    assert i2 > i1
    per = (n2 - n1) / (i2 - i1)
    return per, n1 - per * i1


def test_launches_per_solver_iteration():
    """The launch budget of the solvers, which small grids on a GPU pay per launch (docs/fluid.md "Fewer
    launches"): the paired u/v Jacobi-PCG iteration is 4 launches (operator, update, direction, control),
    and the whole solve one in one launch (one_launch_cells);
    an MGPCG iteration with the point smoother and CUDA's fused levels is 4 + the V-cycle, whose smoothed
    levels take 8 launches each (two fused sweeps, two sweeps, the fused residual-restriction; the fused
    correction-sweep, three sweeps, the last carrying r.z) and the dense coarsest level 1. With the
    one-launch tail (kernels/vcycle_tail.py) the V-cycle is the finest level's 8 and the tail's 1, or the
    tail's 1 alone, and then the whole solve can be one launch too."""
    from rcfdem_warp.grid import AxisGeometry
    from rcfdem_warp.linsolve import CGSolver, Operator2D
    from rcfdem_warp.stencil import cell_axis, face_axis

    L = Launcher("cpu")
    ax, ay = AxisGeometry(np.linspace(0, 1, 41)), AxisGeometry(np.linspace(0, 1, 33))
    rng = np.random.default_rng(1)

    def momentum(tol):
        ops = [Operator2D(face_axis(ax), cell_axis(ay, "dirichlet", "dirichlet"), 0.0, 1.0, "cpu"),
               Operator2D(cell_axis(ax, "dirichlet", "dirichlet"), face_axis(ay), 0.0, 1.0, "cpu")]
        blocks = []
        for op in ops:
            op.ab.assign(np.array([2.0, 1.0]))
            blocks.append((op, wp.zeros(op.shape, dtype=wp.float64), wp.array(rng.standard_normal(op.shape))))
        return CGSolver(L, SolverSettings(kind="cg", tol=tol, max_iter=500, one_launch_cells=cells), blocks,
                        wp.float64)

    cells = 0
    per, setup = _per_iteration(momentum)
    assert per == 4 and setup <= 6, (per, setup)
    cells = 1 << 16  # the whole solve in one launch (kernels/block_cg.py)
    per, setup = _per_iteration(momentum)
    assert per == 0 and setup == 1, (per, setup)

    g = Grid(GridSpec(x=UniformAxis(lo=0, hi=1, cells=128), y=UniformAxis(lo=0, hi=1, cells=128)))
    rhs = rng.standard_normal((g.nx, g.ny))
    rhs -= rhs.mean()

    def pressure(tol, tail_cells=0, direct=1024, one_launch=0):
        x = wp.zeros((g.nx, g.ny), dtype=wp.float64)
        return make_pressure_solver(L, SolverSettings(kind="mgpcg", tol=tol, smoother="point", direct_coarse_cells=direct,
                                                      fuse_cells=1 << 16, tail_cells=tail_cells,
                                                      one_launch_cells=one_launch),
                                    g.ax, g.ay, ("neumann", "neumann"), ("neumann", "neumann"), x,
                                    wp.array(rhs, dtype=wp.float64), wp.float64)

    smoothed_levels = pressure(1e-6).preconditioner.depth - 1
    assert smoothed_levels == 2  # 128² and 64², then the dense 32²
    per, setup = _per_iteration(pressure)
    assert per == 4 + 8 * smoothed_levels + 1, per
    # the all-Neumann setup: projection and mean removal (3 each), clear, start residual, a V-cycle, first
    # direction, begin, finish
    assert setup == 3 + 1 + 1 + (8 * smoothed_levels + 1) + 1 + 1 + 1 + 3, setup
    # the tail's layout (the dense coarsest of 256 cells): 128² alone, then 64², 32², 16² in one launch
    def pressure_tail(tol):
        return pressure(tol, tail_cells=4096, direct=256)

    assert pressure_tail(1e-6).preconditioner.tail_from == 1
    per, setup = _per_iteration(pressure_tail)
    assert per == 4 + 8 + 1, per
    # and from the finest level (tail_cells 128²): the V-cycle, r . z included, is one launch

    def pressure_whole(tol):
        return pressure(tol, tail_cells=128 * 128, direct=256)

    assert pressure_whole(1e-6).preconditioner.tail_from == 0
    per, setup = _per_iteration(pressure_whole)
    assert per == 4 + 1, per
    # and the whole solve in one launch (one_launch_cells, kernels/block_cg.py)
    per, setup = _per_iteration(lambda tol: pressure(tol, tail_cells=128 * 128, direct=256, one_launch=128 * 128))
    assert per == 0 and setup == 1, (per, setup)


def test_fluid_step_launch_budget(monkeypatch):
    """The launches of one cavity step in the FFT form (the CPU's and CUDA's auto on a uniform grid), which a
    small grid on a GPU pays one graph node each (docs/benchmarks.md): three exact solves of 2 transforms
    and 1 line launch each (P = 2n = 256 is radices 8, 8, 4: 3 stages a transform) and 13 of the step's own
    (3 velocity ghost fills of 2, 2 scalar ghost fills of 1, the paired u/v explicit increments, momentum
    right-hand sides and increments, the divergence, the projections with the pressure update)."""
    from rcfdem_warp.scenes.fluid import lid_driven_cavity
    from rcfdem_warp.steppers import FluidStepper

    n = 128
    st = FluidStepper(lid_driven_cavity(re=100, n=n), "cpu")
    dt, t = 0.5 / n, 0.0
    for k in range(3):
        st.prepare(t, dt, dt if k else 0.0)
        st.step()
        t += dt
    names = []
    real = wp.launch

    def counting(kernel, *a, **kw):
        names.append(kernel.key)
        return real(kernel, *a, **kw)

    monkeypatch.setattr(wp, "launch", counting)
    st.prepare(t, dt, dt)
    st.step()
    transforms = sum(k.startswith("fft_") for k in names)
    assert transforms == 3 * 2 * 3 and names.count("tridiagonal_modes") == 3, names
    assert len(names) - transforms - 3 == 13, names
