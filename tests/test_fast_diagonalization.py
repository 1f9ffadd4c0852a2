"""The exact solve by fast diagonalization: against the dense operator's solve, against MGPCG, and in a
scene (the cylinder's pressure)."""

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.fast_diagonalization import FastDiagonalizationSolver, eigenbasis
from rcfdem_warp.grid import AxisGeometry
from rcfdem_warp.launch import Launcher
from rcfdem_warp.linsolve import Operator2D, SolverSettings, dense_inverse, pure_neumann
from rcfdem_warp.pressure import make_pressure_solver
from rcfdem_warp.stencil import cell_axis, face_axis
from rcfdem_warp.validation.poisson import solve_mms

STRETCHED = np.cumsum(np.r_[0.0, 0.1 * 1.15 ** np.arange(13)])  # 13 cells, growing by 15 % each (aspect ~5)
UNIFORM = np.linspace(0.0, 0.7, 10)


def test_eigenbasis_diagonalizes_the_axis_operator():
    st = cell_axis(AxisGeometry(STRETCHED), "neumann", "dirichlet")
    lam, s = eigenbasis(st)
    a, w = st.matrix(), np.diag(st.w)
    # float64 eigenvectors of a 13 x 13 operator with entries up to ~1e2: round-off ~1e-13 of its norm
    np.testing.assert_allclose(s.T @ w @ s, np.eye(st.n), atol=1e-12)
    np.testing.assert_allclose(s.T @ a @ s, np.diag(lam), atol=1e-11 * np.abs(lam).max())
    assert np.all(np.diff(lam) >= 0) and lam[0] > 0  # a Dirichlet end: positive definite


def _form(solver) -> list[str]:
    """Each block's form: fft (an FFT and lines), lines (y's dense basis and lines along x) or dense."""
    names = {"AxisTransform": "fft", "_DenseY": "lines"}
    return [names[type(bk.transform).__name__] if hasattr(bk, "transform") else "dense" for bk in solver.blocks]


# (ends of x, ends of y, x stretched, y stretched, the form the CPU's auto uses): the FFT along y with lines
# along x (y uniform), along x with lines along y (x uniform, y stretched), y's dense basis with lines along x
# (no trig family: both stretched, or y periodic), and the dense form where x is periodic
CASES = [(("neumann", "neumann"), ("neumann", "neumann"), True, False, "fft"),
         (("neumann", "dirichlet"), ("neumann", "neumann"), True, False, "fft"),
         (("dirichlet", "neumann"), ("dirichlet", "dirichlet"), False, True, "fft"),
         (("neumann", "neumann"), ("neumann", "neumann"), False, False, "fft"),
         (("neumann", "dirichlet"), ("neumann", "neumann"), True, True, "lines"),
         (("neumann", "neumann"), ("neumann", "neumann"), True, True, "lines"),
         (("dirichlet", "neumann"), ("periodic", "periodic"), True, False, "lines"),
         (("neumann", "neumann"), ("periodic", "periodic"), True, False, "lines"),
         (("periodic", "periodic"), ("dirichlet", "neumann"), False, False, "dense"),
         (("periodic", "periodic"), ("periodic", "periodic"), False, False, "dense")]


@pytest.mark.parametrize("dtype", [wp.float64, wp.float32])
@pytest.mark.parametrize("case", CASES)
def test_solution_is_the_dense_operators(case, dtype):
    ex, ey, sx, sy, form = case
    ax = AxisGeometry(STRETCHED if sx else UNIFORM, periodic=ex[0] == "periodic")
    ay = AxisGeometry(STRETCHED if sy else UNIFORM, periodic=ey[0] == "periodic")
    op = Operator2D(cell_axis(ax, *ex), cell_axis(ay, *ey), 1.0, 0.0, "cpu", dtype)
    null = pure_neumann(ex, ey)
    rng = np.random.default_rng(3)
    b = rng.standard_normal(op.shape)
    if null:
        b -= b.mean()  # a consistent right-hand side (the solver projects it, as CG does)
    x_ref = (dense_inverse(op.dense(), null) @ b.ravel()).reshape(op.shape)
    if null:
        x_ref -= x_ref.mean()
    xw, bw = wp.zeros(op.shape, dtype=dtype), wp.array(b, dtype=dtype)
    solver = FastDiagonalizationSolver(Launcher("cpu"), SolverSettings(kind="fdm"), [(op, xw, bw)], dtype,
                                       null_space=null)
    assert _form(solver) == [form]
    solver.solve()
    err = np.abs(xw.numpy() - x_ref).max() / np.abs(x_ref).max()
    # float64: products or FFTs of <= 26 terms and tridiagonal lines of <= 13 in float64, ~1e-15 each,
    # times the operator's condition (~1e3 here); float32: the rounding of b and x (6e-8) times that
    # condition. Either way 100x below what a wrong mode, scale or null-space treatment gives (O(1))
    assert err <= (1e-11 if dtype == wp.float64 else 1e-4), err
    st = solver.stats()
    assert st.iterations == 1 and st.converged and st.failed_solves == 0
    assert st.residual <= (1e-12 if dtype == wp.float64 else 1e-5)  # what the stats report is the true residual


@pytest.mark.parametrize("grid, form", [((STRETCHED, UNIFORM), "lines"), ((UNIFORM, STRETCHED), "fft"),
                                        ((UNIFORM, UNIFORM), "fft")])
def test_helmholtz_operator_of_the_momentum_step(grid, form):
    """beta V - alpha Laplacian on a face axis (the normal velocity) times a cell axis with a quadratic-wall
    closure (whose extents are not uniform: no trig family): positive definite, no null space. A uniform face
    axis is transformed by FFT with lines along the quadratic one (the cavity's u)."""
    ax, ay = AxisGeometry(grid[0]), AxisGeometry(grid[1])
    op = Operator2D(face_axis(ax), cell_axis(ay, "dirichlet", "dirichlet", quadratic_walls=True), 0.05, 1.0, "cpu")
    b = np.random.default_rng(4).standard_normal(op.shape)
    x_ref = np.linalg.solve(op.dense(), b.ravel()).reshape(op.shape)
    xw, bw = wp.zeros(op.shape, dtype=wp.float64), wp.array(b, dtype=wp.float64)
    solver = FastDiagonalizationSolver(Launcher("cpu"), SolverSettings(kind="fdm"), [(op, xw, bw)], wp.float64)
    assert _form(solver) == [form]
    solver.solve()
    np.testing.assert_allclose(xw.numpy(), x_ref, rtol=0, atol=1e-12 * np.abs(x_ref).max())  # round-off, as above


@pytest.mark.parametrize("stretched", [False, True])
def test_manufactured_solution_matches_mgpcg_and_is_second_order(stretched):
    ends = (("neumann", "dirichlet"), ("neumann", "neumann"))
    ns = (64, 128) if stretched else (16, 32)
    errs = []
    for level, n in enumerate(ns):
        e_fdm, st, _, _ = solve_mms("fdm", *ends, n, stretched, level + 2, "cpu")
        e_mg, _, _, _ = solve_mms("mgpcg", *ends, n, stretched, level + 2, "cpu", tol=1e-12)
        # both are the exact discrete solution to ~1e-12, so their errors against the continuous one agree
        # to many digits (the discretisation error is ~1e-4 here)
        assert abs(e_fdm - e_mg) <= 1e-8 * e_mg
        errs.append(e_fdm)
    assert np.log2(errs[0] / errs[1]) > 1.9  # the second-order operator (measured 1.96-2.00 in validate poisson)


def test_pressure_factory_builds_it_and_the_bad_kind_names_it():
    from rcfdem_warp.errors import ConfigError

    ax, ay = AxisGeometry(STRETCHED), AxisGeometry(UNIFORM)
    x, b = wp.zeros((ax.n, ay.n), dtype=wp.float32), wp.zeros((ax.n, ay.n), dtype=wp.float32)
    s = make_pressure_solver(Launcher("cpu"), SolverSettings(kind="fdm"), ax, ay, ("neumann", "dirichlet"),
                             ("neumann", "neumann"), x, b, wp.float32)
    assert isinstance(s, FastDiagonalizationSolver)
    with pytest.raises(ConfigError, match="'fdm'"):
        SolverSettings(kind="fft")


def _scene(name: str):
    from rcfdem_warp.scenes.cylinder import cylinder
    from rcfdem_warp.scenes.fluid import lid_driven_cavity, taylor_green

    if name == "cylinder":  # IBM, stretched grid, inflow / outflow / slip walls
        return cylinder(re=100.0, resolution=5, end_time=1.0, precision="float64"), 0.05
    if name == "cavity":  # closed box: an all-Neumann pressure, a moving lid
        return lid_driven_cavity(re=100.0, n=16, precision="float64"), 0.02
    return taylor_green(n=16, end_time=1.0), 0.01  # periodic both ways


@pytest.mark.parametrize("name", ["cylinder", "cavity", "taylor-green"])
def test_step_with_exact_solves_is_the_iterative_step(name):
    """Each scene advanced with the exact pressure and momentum solves and with MGPCG / CG to tight
    tolerances: the same flow to the solve tolerance."""
    from dataclasses import replace

    from rcfdem_warp.steppers import build_stepper

    fields = []
    for pressure, momentum in (("fdm", "fdm"), ("mgpcg", "cg")):
        sc, dt = _scene(name)
        num = sc.numerics
        sc = sc.with_changes(numerics=replace(num, pressure=replace(num.pressure, kind=pressure, tol=1e-11),
                                              momentum_solver=momentum, momentum_tol=1e-12))
        st = build_stepper(sc, "cpu")
        assert type(st.fluid.momentum_solver).__name__ == ("FastDiagonalizationSolver" if momentum == "fdm"
                                                            else "CGSolver")
        for k in range(8):
            st.prepare(k * dt, dt, dt)
            st.step()
        fields.append((st.fluid.u.numpy(), st.fluid.p.numpy()))
    (u0, p0), (u1, p1) = fields
    # measured at most 1.7e-13 (u) and 2.7e-12 (p) of their size after 8 steps (the cylinder); MGPCG and CG
    # to 1e-6 instead of 1e-11 is off by 2e-8 and 5e-7, a wrong solve (a sign, a scale, the wrong ends) by O(1)
    assert np.abs(u0 - u1).max() <= 1e-10 * np.abs(u1).max()
    assert np.abs(p0 - p1).max() <= 1e-10 * np.abs(p1 - p1.mean()).max()


def test_auto_on_the_cpu_is_the_fft_form_where_an_axis_has_one():
    """auto on the CPU: the exact solves where every system has the FFT form (a uniform cavity); the pressure
    also in the lines form on a grid stretched both ways up to FDM_LINES_WORK_CPU (the cylinders to D/40),
    MGPCG above and on a periodic x; the momentum's CG wherever there is no FFT form."""
    from rcfdem_warp.fluid import FluidSettings
    from rcfdem_warp.linsolve import PressureSolverKind

    auto = SolverSettings()
    box = AxisGeometry(np.linspace(0.0, 1.0, 33))
    wall, stretched = ("neumann", "neumann"), AxisGeometry(STRETCHED)
    assert auto.kind_on("cpu", cell_axis(box, *wall), cell_axis(box, *wall)) == PressureSolverKind.FDM
    assert auto.kind_on("cpu", cell_axis(stretched, *wall), cell_axis(stretched, *wall)) == PressureSolverKind.FDM
    wide = AxisGeometry(np.cumsum(np.r_[0.0, 0.01 * 1.004 ** np.arange(600)]))  # 2 x 600^3 > FDM_LINES_WORK_CPU
    assert auto.kind_on("cpu", cell_axis(wide, *wall), cell_axis(wide, *wall)) == PressureSolverKind.MGPCG
    ring = AxisGeometry(np.linspace(0.0, 1.0, 33), periodic=True)
    assert auto.kind_on("cpu", cell_axis(ring, "periodic", "periodic"), cell_axis(box, *wall)) == PressureSolverKind.MGPCG
    quad = cell_axis(box, "dirichlet", "dirichlet", quadratic_walls=True)
    momentum = [(face_axis(box), quad), (quad, face_axis(box))]  # the cavity's u and v
    assert FluidSettings().momentum_solver_on("cpu", momentum) == "fdm"
    qs = cell_axis(stretched, "dirichlet", "dirichlet", quadratic_walls=True)
    assert FluidSettings().momentum_solver_on("cpu", [(face_axis(stretched), qs), (qs, face_axis(stretched))]) == "cg"


def test_auto_on_cuda_takes_the_lines_form_for_the_pressure_and_cg_for_a_stretched_momentum(monkeypatch):
    """auto on CUDA (the device faked: the choice reads only is_cpu): the exact solves where every system has
    the FFT form; the pressure also in y's dense basis with lines up to FDM_LINES_WORK_CUDA (the cylinders to
    D/80), MGPCG above; the momentum's CG wherever there is no FFT form (an H100's D/40 step: 1.55 ms with
    CG, 2.38 ms exact); a periodic x by the dense form, its only one, up to FDM_WORK_CUDA."""
    from types import SimpleNamespace

    from rcfdem_warp import linsolve
    from rcfdem_warp.fluid import FluidSettings
    from rcfdem_warp.linsolve import FDM_LINES_WORK_CUDA, PressureSolverKind, lines_form, lines_work

    real = linsolve.wp.get_device
    monkeypatch.setattr(linsolve.wp, "get_device", lambda d=None: SimpleNamespace(is_cpu=False) if d == "cuda" else real(d))
    assert lines_work((745, 494)) <= FDM_LINES_WORK_CUDA < lines_work((1200, 1200))  # D/80 in, 1200² stretched out
    auto = SolverSettings()
    box = AxisGeometry(np.linspace(0.0, 1.0, 33))
    wall, stretched = ("neumann", "neumann"), AxisGeometry(STRETCHED)
    assert auto.kind_on("cuda", cell_axis(box, *wall), cell_axis(box, *wall)) == PressureSolverKind.FDM
    assert auto.kind_on("cuda", cell_axis(stretched, *wall), cell_axis(stretched, *wall)) == PressureSolverKind.FDM
    wide = AxisGeometry(np.cumsum(np.r_[0.0, 0.01 * 1.002 ** np.arange(1200)]))  # 2 x 1200^3 > FDM_LINES_WORK_CUDA
    assert auto.kind_on("cuda", cell_axis(wide, *wall), cell_axis(wide, *wall)) == PressureSolverKind.MGPCG
    ring = AxisGeometry(np.linspace(0.0, 1.0, 33), periodic=True)
    assert auto.kind_on("cuda", cell_axis(ring, "periodic", "periodic"), cell_axis(box, *wall)) == PressureSolverKind.FDM
    quad = cell_axis(box, "dirichlet", "dirichlet", quadratic_walls=True)
    assert FluidSettings().momentum_solver_on("cuda", [(face_axis(box), quad), (quad, face_axis(box))]) == "fdm"
    qs = cell_axis(stretched, "dirichlet", "dirichlet", quadratic_walls=True)
    momentum = [(face_axis(stretched), qs), (qs, face_axis(stretched))]
    assert FluidSettings().momentum_solver_on("cuda", momentum) == "cg"
    assert lines_form(cell_axis(ring, "periodic", "periodic"), cell_axis(box, *wall)) is None  # the dense form


@pytest.mark.parametrize("shape", [(13, 9), (16, 7)])  # rows not a multiple of 4, and a multiple
def test_four_rows_per_thread_are_the_one_row_products(monkeypatch, shape):
    """The products with four rows per thread (the default) sum the same terms in the same order as a
    thread per entry: the same solution bit for bit, the ragged last block of rows included."""
    ax = AxisGeometry(np.cumsum(np.r_[0.0, 0.1 * 1.15 ** np.arange(shape[0])]))
    ay = AxisGeometry(np.linspace(0.0, 0.7, shape[1] + 1))
    op = Operator2D(cell_axis(ax, "neumann", "dirichlet"), cell_axis(ay, "neumann", "neumann"), 1.0, 0.0, "cpu",
                    wp.float32)
    b = wp.array(np.random.default_rng(5).standard_normal(op.shape).astype(np.float32))
    out = []
    monkeypatch.setattr(FastDiagonalizationSolver, "forms", "dense")  # y is uniform: the dense form forced
    for rows in (1, 4):
        monkeypatch.setattr(FastDiagonalizationSolver, "rows_per_thread", rows)
        x = wp.zeros(op.shape, dtype=wp.float32)
        FastDiagonalizationSolver(Launcher("cpu"), SolverSettings(kind="fdm"), [(op, x, b)], wp.float32).solve()
        out.append(x.numpy())
    assert np.array_equal(out[0], out[1]) and np.abs(out[1]).max() > 0


# (grid, the forms asked for, the form used, whether it needs the mean launches)
NEUMANN_CASES = [((UNIFORM, UNIFORM), "fft", "fft", False), ((STRETCHED, UNIFORM), "fft", "fft", False),
                 ((UNIFORM, STRETCHED), "fft", "fft", False),  # the FFT along x, lines along the stretched y
                 ((STRETCHED, STRETCHED), "auto", "lines", True),
                 ((UNIFORM, UNIFORM), "dense", "dense", False), ((STRETCHED, UNIFORM), "dense", "dense", True)]


@pytest.mark.parametrize("grid, forms, form, means", NEUMANN_CASES)
def test_all_neumann_solution_is_mean_free_and_ignores_the_mean_of_b(monkeypatch, grid, forms, form, means):
    """The cavity's operator, with a right-hand side that has a mean: the solution is CG's (b made
    mean-free, x mean-free). The lines do it in their constant mode's line where the transformed axis is
    uniform, with the mean launches where it is stretched; the dense form with them where an axis is
    stretched."""
    monkeypatch.setattr(FastDiagonalizationSolver, "forms", forms)
    ax = AxisGeometry(grid[0])
    ay = AxisGeometry(grid[1])
    op = Operator2D(cell_axis(ax, "neumann", "neumann"), cell_axis(ay, "neumann", "neumann"), 1.0, 0.0, "cpu")
    b = np.random.default_rng(6).standard_normal(op.shape) + 3.0  # far from consistent
    x_ref = (dense_inverse(op.dense(), True) @ (b - b.mean()).ravel()).reshape(op.shape)
    x_ref -= x_ref.mean()
    xw, bw = wp.zeros(op.shape, dtype=wp.float64), wp.array(b, dtype=wp.float64)
    solver = FastDiagonalizationSolver(Launcher("cpu"), SolverSettings(kind="fdm"), [(op, xw, bw)], wp.float64,
                                       null_space=True)
    assert _form(solver) == [form]
    assert solver.blocks[0].remove_means == means
    solver.solve()
    x = xw.numpy()
    assert abs(x.mean()) <= 1e-13 * np.abs(x).max()  # mean-free to round-off
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-11 * np.abs(x_ref).max())  # round-off, as above


def test_captured_float32_cavity_step_is_the_eager_step():
    """The FFT form in a captured graph (the CPU's APIC replay) in float32, with dt changing between steps: the
    eager steps' flow bit for bit. A generic kernel of a transform's real end launched with float32 and float64
    arrays in one capture replayed wrong (Warp 1.20.1): a cavity run then took 24 steps instead of 18, u max 14
    instead of 5.8; the ends are kernels of their own for float64 since."""
    from rcfdem_warp.scenes.fluid import lid_driven_cavity
    from rcfdem_warp.steppers import build_stepper

    out = []
    for graph in (False, True):
        st = build_stepper(lid_driven_cavity(re=100.0, n=16, precision="float32"), "cpu")
        assert _form(st.fluid.pressure_solver) == ["fft"]
        st.prepare(0.0, 0.02, 0.02)
        st.step()  # loads every module before a capture
        captured = None
        for k in range(1, 6):
            st.prepare(0.02 * k, 0.02 * (1 + 0.1 * k), 0.02)
            if not graph:
                st.step()
                continue
            if captured is None:
                with wp.ScopedCapture(device="cpu") as cap:  # recording does not execute
                    st.step()
                captured = cap.graph
            wp.capture_launch(captured)
        out.append(st.fluid.u.numpy())
    assert np.array_equal(out[0], out[1])
