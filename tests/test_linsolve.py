"""Linear solvers: operator symmetry against the dense matrix, convergence, reporting of failures."""

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.grid import AxisGeometry, Grid, GridSpec, StretchedAxis, UniformAxis
from rcfdem_warp.launch import Launcher, block_threads_per_row
from rcfdem_warp.linsolve import Multigrid, Operator2D, SolverSettings
from rcfdem_warp.pressure import make_pressure_solver
from rcfdem_warp.stencil import cell_axis, coarsen_axis, face_axis, prolongation_1d, restriction_1d
from rcfdem_warp.validation.poisson import solve_mms


def _apply(op: Operator2D, x: np.ndarray, dtype=wp.float64) -> np.ndarray:
    from rcfdem_warp.kernels import linalg as K
    from rcfdem_warp.launch import NB

    L = Launcher("cpu")
    xw = wp.array(x, dtype=dtype)
    yw = wp.zeros_like(xw)
    acc = wp.zeros(8, dtype=wp.float64)
    L.launch(K.apply_operator, op.shape, [xw, op.sx, op.sy, op.ab, NB, yw, acc, 1])
    return yw.numpy()


@pytest.mark.parametrize("ends", [("neumann", "neumann"), ("dirichlet", "neumann"), ("periodic", "periodic")])
def test_operator_matches_dense_and_is_symmetric(ends):
    faces = np.cumsum(np.r_[0.0, 0.1 * 1.1 ** np.arange(7)])  # stretched
    ax = AxisGeometry(faces, periodic=ends[0] == "periodic")
    ay = AxisGeometry(np.linspace(0, 1, 6))
    op = Operator2D(cell_axis(ax, *ends), cell_axis(ay, "dirichlet", "neumann", quadratic_walls=True), 0.3, 1.7, "cpu")
    A = op.dense()
    np.testing.assert_allclose(A, A.T, atol=1e-13)  # the volume-weighted form is symmetric
    assert np.all(np.linalg.eigvalsh(A) > 0)  # beta > 0: positive definite
    x = np.random.default_rng(0).standard_normal(op.shape)
    np.testing.assert_allclose(_apply(op, x).ravel(), A @ x.ravel(), rtol=1e-12, atol=1e-12)


def test_float32_operator_matches_dense():
    """float32 unknowns: the kernels compute in float32 with float32 stencils (kernels/linalg.py)."""
    faces = np.cumsum(np.r_[0.0, 0.1 * 1.1 ** np.arange(7)])
    ax = AxisGeometry(faces)
    ay = AxisGeometry(np.linspace(0, 1, 6))
    op = Operator2D(cell_axis(ax, "dirichlet", "neumann"), cell_axis(ay, "dirichlet", "neumann", quadratic_walls=True),
                    0.3, 1.7, "cpu", wp.float32)
    A = op.dense()
    x = np.random.default_rng(1).standard_normal(op.shape).astype(np.float32)
    y = _apply(op, x, wp.float32).ravel()
    # float32 arithmetic (eps 6e-8) over ~10 terms, and float32 coefficients: within 1e-6 of the size of
    # the terms (|A| |x|); a kernel computing the wrong operator is off by O(1)
    scale = np.abs(A) @ np.abs(x.ravel().astype(np.float64))
    assert np.all(np.abs(y - A @ x.ravel()) <= 1e-6 * scale)
    assert np.max(np.abs(y - A @ x.ravel()) / scale) > 1e-9  # really float32 arithmetic (not float64)


def test_float32_operator_annihilates_constants():
    """The all-Neumann Poisson operator maps constants to exactly 0 in float32 arithmetic too (the
    difference form of kernels/linalg.py row_apply). With the form dg x - cm x_m - cp x_p it did not,
    and the multigrid-preconditioned CG of the cavity stalled (104 iterations per solve at 256²)."""
    faces = np.cumsum(np.r_[0.0, 0.1 * 1.1 ** np.arange(9)])  # stretched: dg = cm + cp does not round exactly
    op = Operator2D(cell_axis(AxisGeometry(faces), "neumann", "neumann"),
                    cell_axis(AxisGeometry(np.linspace(0, 1, 8)), "neumann", "neumann"), 1.0, 0.0, "cpu", wp.float32)
    y = _apply(op, np.full(op.shape, 1234.5, dtype=np.float32), wp.float32)
    assert np.all(y == 0.0)


@pytest.mark.parametrize("kind, ends, n, stretched", [
    ("cg", (("neumann", "dirichlet"), ("neumann", "neumann")), 32, True),
    ("mgpcg", (("neumann", "dirichlet"), ("neumann", "neumann")), 32, True),
    ("cg", (("neumann", "neumann"), ("neumann", "neumann")), 64, True),
    ("mgpcg", (("neumann", "neumann"), ("neumann", "neumann")), 128, False),  # stalled before the difference form
])
def test_float32_solves_converge_to_the_float64_solution(kind, ends, n, stretched):
    """A float32 solve to 1e-5 lands on the float64 solution: their difference is far below the
    discretisation error, in the same number of iterations (within 2)."""
    e64, st64, _, _ = solve_mms(kind, *ends, n, stretched, 0, "cpu", tol=1e-5)
    e32, st32, _, _ = solve_mms(kind, *ends, n, stretched, 0, "cpu", tol=1e-5, dtype=wp.float32)
    assert st32.converged and st64.converged
    # a float32 solve's error (cond ~ n² times eps32, ~1e-4 relative at most) is ~1 % of the
    # discretisation error here; more than 5 % means the float32 path is inaccurate
    assert abs(e32 - e64) <= 0.05 * e64
    assert st32.iterations <= st64.iterations + 2  # float32 rounding must not stall the convergence


def test_face_axis_periodic_and_walls():
    ax = AxisGeometry(np.linspace(0, 1, 9))
    s = face_axis(ax)
    assert s.n == 7 and s.offset == 3  # interior faces 1..7 stored from ghosted index G + 1
    a = s.matrix()
    np.testing.assert_allclose(a, a.T)
    ax = AxisGeometry(np.linspace(0, 1, 9), periodic=True)
    assert face_axis(ax).n == 8


def test_restriction_is_transpose_of_prolongation():
    fine = AxisGeometry(np.cumsum(np.r_[0.0, 1.07 ** np.arange(11)]))  # 11 cells: odd, stretched
    coarse = coarsen_axis(fine)
    assert coarse.n == 6
    a, b, w = prolongation_1d(fine, coarse)
    P = np.zeros((fine.n, coarse.n))
    for k in range(fine.n):
        P[k, a[k]] += w[k]
        P[k, b[k]] += 1.0 - w[k] if a[k] != b[k] else 0.0
    np.testing.assert_allclose(P.sum(axis=1), 1.0)  # constants are interpolated exactly
    lin = coarse.centres * 2.0 + 1.0
    inner = (fine.centres > coarse.centres[0]) & (fine.centres < coarse.centres[-1])
    np.testing.assert_allclose((P @ lin)[inner], 2.0 * fine.centres[inner] + 1.0)  # and linears inside
    idx, wgt = restriction_1d(a, b, w, coarse.n)
    R = np.zeros((coarse.n, fine.n))
    for i in range(coarse.n):
        for s in range(idx.shape[1]):
            R[i, idx[i, s]] += wgt[i, s]
    np.testing.assert_allclose(R, P.T, atol=1e-14)


@pytest.mark.parametrize("kind", ["jacobi", "cg", "mgpcg"])
def test_solvers_second_order_on_manufactured_solution(kind):
    ns = [8, 16, 32]
    errs = [solve_mms(kind, ("neumann", "dirichlet"), ("neumann", "neumann"), n, False, 0, "cpu")[0] for n in ns]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert orders[-1] > 1.9, orders  # second-order FV Laplacian, solve to 1e-10


def test_mgpcg_iterations_do_not_grow_with_the_grid():
    its = [solve_mms("mgpcg", ("neumann", "neumann"), ("periodic", "periodic"), n, False, 0, "cpu")[1].iterations
           for n in (16, 32, 64, 128)]
    # multigrid preconditioning: a constant number of iterations (measured 7-9); plain CG would double
    assert max(its) - min(its) <= 3, its
    assert max(its) <= 12, its


def test_failed_solve_is_reported():
    g = Grid(GridSpec.uniform(32, 32))
    L = Launcher("cpu")
    b = np.random.default_rng(2).standard_normal((32, 32))
    b -= b.mean()
    x = wp.zeros((32, 32), dtype=wp.float64)
    solver = make_pressure_solver(L, SolverSettings(kind="cg", tol=1e-12, max_iter=5), g.ax, g.ay,
                                  ("neumann", "neumann"), ("neumann", "neumann"), x, wp.array(b, dtype=wp.float64),
                                  wp.float64)
    solver.solve()
    st = solver.stats()
    assert not st.converged and st.iterations == 5 and st.failed_solves == 1
    assert st.residual > 1e-12


@pytest.mark.parametrize("kind", ["cg", "mgpcg", "jacobi"])
def test_tolerance_is_relative_to_the_largest_right_hand_side_of_the_run(kind):
    """A flow at rest leaves right-hand sides of round-off size, where a relative tolerance cannot be met
    (a float32 pressure solve of 64 settled bodies failed so): below 1e-4 of the run's largest |b| the
    target is tol x 1e-4 max |b|, so such a solve converges at once, while larger ones still iterate."""
    g = Grid(GridSpec.uniform(32, 32))
    b0 = np.random.default_rng(3).standard_normal((32, 32))
    b0 -= b0.mean()
    b = wp.array(b0, dtype=wp.float64)
    x = wp.zeros((32, 32), dtype=wp.float64)
    solver = make_pressure_solver(Launcher("cpu"), SolverSettings(kind=kind, tol=1e-6, max_iter=5000), g.ax, g.ay,
                                  ("neumann", "neumann"), ("neumann", "neumann"), x, b, wp.float64)
    solver.solve()
    assert solver.stats().converged and solver.stats().iterations > 0
    for scale, iterates in ((1e-12, False), (1e-3, True)):
        x.zero_()
        b.assign(b0 * scale)
        solver.solve()
        st = solver.stats()
        assert st.converged and (st.iterations > 0) == iterates, (scale, st)


def test_solver_stops_on_nan():
    g = Grid(GridSpec.uniform(16, 16))
    L = Launcher("cpu")
    b = np.zeros((16, 16))
    b[3, 4] = np.nan
    x = wp.zeros((16, 16), dtype=wp.float64)
    solver = make_pressure_solver(L, SolverSettings(kind="mgpcg", max_iter=400), g.ax, g.ay, ("neumann", "dirichlet"),
                                  ("neumann", "neumann"), x, wp.array(b, dtype=wp.float64), wp.float64)
    solver.solve()
    st = solver.stats()
    assert not st.converged and st.failed_solves == 1
    assert st.iterations <= 1  # a NaN residual ends the loop at once instead of running to max_iter


def test_multigrid_levels_on_odd_and_stretched_grids():
    spec = GridSpec(x=StretchedAxis(lo=0, hi=60, core_lo=13, core_hi=19, h=0.1, max_ratio=1.05),
                    y=UniformAxis(lo=0, hi=1, cells=45))
    g = Grid(spec)
    mg = Multigrid(Launcher("cpu"), g.ax, g.ay, ("neumann", "dirichlet"), ("neumann", "neumann"), wp.float64)
    shapes = [lv["op"].shape for lv in mg.levels]
    assert shapes[0] == (g.nx, 45) and max(shapes[-1]) <= 4
    assert all(a[0] >= b[0] and a[1] >= b[1] for a, b in zip(shapes, shapes[1:]))


@pytest.mark.parametrize("ends", [(("neumann", "neumann"), ("neumann", "neumann")),
                                  (("neumann", "dirichlet"), ("neumann", "neumann")),
                                  (("periodic", "periodic"), ("dirichlet", "dirichlet"))])
def test_direct_coarsest_level_gives_the_same_solution_in_as_many_iterations(ends):
    """The dense coarsest-level solve (the CUDA default, fewer launches) is a drop-in for the coarsening to
    a few cells: the coarsest inverse is exact (pseudo-inverse on the range for all-Neumann) and the
    MGPCG solution and iteration count are those of the deep V-cycle."""
    from rcfdem_warp.linsolve import dense_inverse

    g = Grid(GridSpec(x=StretchedAxis(lo=0, hi=4, core_lo=1, core_hi=3, h=1 / 32, max_ratio=1.08),
                      y=UniformAxis(lo=0, hi=1, cells=48)), periodic_x=ends[0][0] == "periodic")
    rng = np.random.default_rng(5)
    rhs = rng.standard_normal((g.nx, g.ny)) * np.outer(g.ax.widths, g.ay.widths)
    null_space = "dirichlet" not in ends[0] + ends[1]
    if null_space:
        rhs -= rhs.mean()
    out = {}
    for cells in (0, 256):
        x = wp.zeros((g.nx, g.ny), dtype=wp.float64)
        s = make_pressure_solver(Launcher("cpu"), SolverSettings(kind="mgpcg", tol=1e-10, max_iter=200,
                                                                 smoother="point", direct_coarse_cells=cells),
                                 g.ax, g.ay, *ends, x, wp.array(rhs, dtype=wp.float64), wp.float64)
        s.solve()
        mg = s.preconditioner
        out[cells] = (x.numpy(), s.stats(), mg)
    deep, direct = out[0][2], out[256][2]
    coarse = direct.levels[-1]["op"]
    assert direct.coarse_inverse is not None and coarse.shape[0] * coarse.shape[1] <= 256 < \
        direct.levels[-2]["op"].shape[0] * direct.levels[-2]["op"].shape[1]
    assert deep.coarse_inverse is None and direct.depth < deep.depth
    # the coarse inverse solves consistent coarse problems exactly
    a = coarse.dense()
    z = rng.standard_normal(a.shape[0])
    r = a @ z
    sol = dense_inverse(a, null_space) @ r
    if null_space:
        sol += z.mean() - sol.mean()
    np.testing.assert_allclose(sol, z, rtol=0, atol=1e-9 * np.abs(z).max())
    assert out[0][1].converged and out[256][1].converged
    # exact vs 40 symmetric Gauss-Seidel sweeps on 3x3 cells: the V-cycles differ by rounding-level
    # amounts, so CG needs the same number of iterations, +-1
    assert abs(out[0][1].iterations - out[256][1].iterations) <= 1, (out[0][1].iterations, out[256][1].iterations)
    scale = np.abs(out[0][0]).max()
    xa, xb = out[0][0], out[256][0]
    if null_space:
        xa, xb = xa - xa.mean(), xb - xb.mean()
    np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-7 * scale)


def test_direct_coarse_cells_setting():
    assert SolverSettings().direct_cells_on("cpu") == 0  # auto: deep V-cycle on the CPU
    assert SolverSettings(direct_coarse_cells=64).direct_cells_on("cpu") == 64
    with pytest.raises(Exception, match="direct_coarse_cells"):
        SolverSettings(direct_coarse_cells=-1)
    with pytest.raises(Exception, match="direct_coarse_cells"):
        SolverSettings(direct_coarse_cells=100000)
    assert SolverSettings().fuse_cells_on("cpu") == 0  # auto: no fused multigrid kernels on the CPU
    assert SolverSettings(fuse_cells=4096).fuse_cells_on("cpu") == 4096
    with pytest.raises(Exception, match="fuse_cells"):
        SolverSettings(fuse_cells=-1)
    from rcfdem_warp.linsolve import TAIL_CELLS_CPU, TAIL_DIRECT_CELLS

    assert SolverSettings().tail_cells_on("cpu") == TAIL_CELLS_CPU  # auto: the one-launch tail on the CPU
    assert SolverSettings(tail_cells=0).tail_cells_on("cpu") == 0
    with pytest.raises(Exception, match="tail_cells"):
        SolverSettings(tail_cells=-1)
    # with a tail the auto dense coarsest level is one a thread block multiplies quickly (CUDA only: the
    # CPU's auto is 0); an explicit size stays
    assert TAIL_DIRECT_CELLS <= 256 and SolverSettings(tail_cells=64, direct_coarse_cells=1024).direct_cells_on("cpu") == 1024


@pytest.mark.parametrize("dtype", [wp.float64, wp.float32])
@pytest.mark.parametrize("ends", [(("neumann", "neumann"), ("neumann", "neumann")),
                                  (("neumann", "dirichlet"), ("dirichlet", "neumann")),
                                  (("periodic", "periodic"), ("dirichlet", "dirichlet"))])
def test_fused_vcycle_is_the_unfused_one(ends, dtype):
    """The fused kernels of small levels (CUDA's default: residual with restriction, prolongation with the
    next sweep) compute the same numbers in the same order: the V-cycle is bit-identical to the unfused
    one (the CPU default), on a stretched grid with odd counts. The last sweep's r.z and sums match the
    separate reductions to rounding (another summation order)."""
    from rcfdem_warp.kernels import linalg as K
    from rcfdem_warp.launch import NB

    periodic = ends[0][0] == "periodic"
    # a periodic axis needs even counts on the smoothed levels (odd ones have no red-black colouring)
    x = UniformAxis(lo=0, hi=4, cells=48) if periodic else StretchedAxis(lo=0, hi=4, core_lo=1, core_hi=3, h=1 / 16,
                                                                          max_ratio=1.08)
    g = Grid(GridSpec(x=x, y=UniformAxis(lo=0, hi=1, cells=37)), periodic_x=periodic)
    L = Launcher("cpu")
    r = wp.array(np.random.default_rng(3).standard_normal((g.nx, g.ny)), dtype=dtype)
    out = {}
    for fuse in (0, 1 << 20):
        mg = Multigrid(L, g.ax, g.ay, *ends, dtype, fuse_cells=fuse)
        assert mg.depth >= 3
        z = wp.zeros((g.nx, g.ny), dtype=dtype)
        acc = wp.zeros(12, dtype=wp.float64)
        mg.vcycle(r, z, acc, sums=True)
        out[fuse] = (z.numpy(), acc.numpy())
    np.testing.assert_array_equal(out[1 << 20][0], out[0][0])
    z = out[0][0].astype(np.float64)
    rv = r.numpy().astype(np.float64)
    acc = out[0][1]
    # float64 sums of float32/float64 values in another order: agreement to 1e-12 of the sum of magnitudes
    np.testing.assert_allclose(acc[[4, 10, 11]], [np.sum(rv * z), z.sum(), rv.sum()], rtol=0,
                               atol=1e-12 * np.abs(rv * z).sum() + 1e-12 * np.abs(z).sum() + 1e-12 * np.abs(rv).sum())
    # the separate reductions give the same r.z (the line smoother's path)
    acc2 = wp.zeros(12, dtype=wp.float64)
    L.launch(K.dot_and_sums, (g.nx, g.ny), [r, wp.array(out[0][0], dtype=dtype), NB, acc2])
    np.testing.assert_allclose(acc2.numpy()[[4, 10, 11]], acc[[4, 10, 11]], rtol=1e-12, atol=1e-12 * np.abs(rv).sum())


def _vcycle_outputs(mg, r, dtype):
    z = wp.zeros(r.shape, dtype=dtype)
    acc = wp.zeros(12, dtype=wp.float64)
    mg.vcycle(r, z, acc, sums=True)
    return z.numpy(), acc.numpy()


def _launches_of_vcycle(mg, r, dtype) -> int:
    from rcfdem_warp.linsolve import _LaunchRecorder

    rec, real = _LaunchRecorder(), mg.L
    mg.L = rec
    try:
        mg.vcycle(r, wp.zeros(r.shape, dtype=dtype), wp.zeros(12, dtype=wp.float64), sums=True)
    finally:
        mg.L = real
    return len(rec.calls)


@pytest.mark.parametrize("dtype", [wp.float64, wp.float32])
@pytest.mark.parametrize("fuse,direct", [(0, 0), (1 << 20, 256)])
@pytest.mark.parametrize("ends", [(("neumann", "neumann"), ("neumann", "neumann")),
                                  (("periodic", "periodic"), ("dirichlet", "dirichlet"))])
@pytest.mark.parametrize("layout", ["cpu", "cuda"])
def test_vcycle_tail_is_the_level_by_level_cycle(monkeypatch, ends, fuse, direct, dtype, layout):
    """The coarse levels in one launch (kernels/vcycle_tail.py) run the level-by-level cycle's row functions
    in its order: on the CPU (one thread) the V-cycle is bit-identical, fused or not, with the dense or the
    swept coarsest level, and also with CUDA's threads per row inside the block (layout "cuda": nb > 1; the
    block barriers themselves only run on a GPU). The tail takes the levels from the first of at most
    tail_cells cells and replaces their launches with one; from the finest level it also carries CG's
    r . z and sums."""
    periodic = ends[0][0] == "periodic"
    x = UniformAxis(lo=0, hi=4, cells=48) if periodic else StretchedAxis(lo=0, hi=4, core_lo=1, core_hi=3, h=1 / 16,
                                                                          max_ratio=1.08)
    g = Grid(GridSpec(x=x, y=UniformAxis(lo=0, hi=1, cells=37)), periodic_x=periodic)
    if layout == "cuda":
        monkeypatch.setattr(Launcher, "block_rows", lambda self, ni, nj, threads: block_threads_per_row(ni, nj, threads))
    L = Launcher("cpu")
    r = wp.array(np.random.default_rng(3).standard_normal((g.nx, g.ny)), dtype=dtype)
    level = Multigrid(L, g.ax, g.ay, *ends, dtype, fuse_cells=fuse, direct_cells=direct)
    assert level.tail_from is None and level.depth >= 3
    a = _vcycle_outputs(level, r, dtype)
    n_level = _launches_of_vcycle(level, r, dtype)
    # 48 x 37 = 1776 cells: the tail from level 1 (24 x 19) with tail_cells 1024, the whole cycle with 4096
    for tail_cells, start in ((1024, 1), (4096, 0)):
        tail = Multigrid(L, g.ax, g.ay, *ends, dtype, fuse_cells=fuse, direct_cells=direct, tail_cells=tail_cells)
        assert tail.tail_from == start and tail.depth == level.depth
        assert (tail.coarse_inverse is not None) == (direct > 0)
        b = _vcycle_outputs(tail, r, dtype)
        np.testing.assert_array_equal(b[0], a[0])
        # r . z, sum z, sum r: the tail adds one total of the rows' shares, level by level each row's share
        # is added in turn (the same order from zero on the CPU); with CUDA's rows inside the block the
        # shares are other partial sums (float64 sums of ~2000 terms: rounding, 1e-13 relative)
        if layout == "cpu":
            np.testing.assert_array_equal(b[1], a[1])
        else:
            np.testing.assert_allclose(b[1], a[1], rtol=1e-13, atol=0)
        if start == 1:
            # the smoothed levels below the finest take 8 launches each fused (11 unfused), all gone; the
            # coarsest solve's launch becomes the tail's
            per_level = 8 if fuse else 11
            assert n_level - _launches_of_vcycle(tail, r, dtype) == per_level * (level.depth - 2)
        else:
            assert _launches_of_vcycle(tail, r, dtype) == 1


def test_vcycle_tail_of_many_levels():
    """A tall hierarchy in the tail (2048 x 2 cells: ten levels, all of at most 4096 cells): the same cycle,
    bit for bit."""
    g = Grid(GridSpec(x=UniformAxis(lo=0, hi=1024, cells=2048), y=UniformAxis(lo=0, hi=1, cells=2)))
    ends = (("neumann", "dirichlet"), ("neumann", "neumann"))
    L = Launcher("cpu")
    r = wp.array(np.random.default_rng(4).standard_normal((g.nx, g.ny)), dtype=wp.float64)
    level = Multigrid(L, g.ax, g.ay, *ends, wp.float64)
    tail = Multigrid(L, g.ax, g.ay, *ends, wp.float64, tail_cells=2048)
    assert tail.depth >= 10 and tail.tail_from == 1
    a, b = _vcycle_outputs(level, r, wp.float64), _vcycle_outputs(tail, r, wp.float64)
    np.testing.assert_array_equal(b[0], a[0])
    np.testing.assert_array_equal(b[1], a[1])


def test_paired_two_block_cg_is_the_block_by_block_one():
    """The u and v blocks of the momentum solve run as one launch per kernel (*_pair kernels): the solve is
    bit-identical to launching each block's kernels in turn (on the CPU both add the blocks' partial sums
    in the same order)."""
    from rcfdem_warp.linsolve import CGSolver

    class BlockByBlock(CGSolver):  # an overridden operator turns the pairing off
        def _apply_operator(self, bk):
            super()._apply_operator(bk)

    ax = AxisGeometry(np.cumsum(np.r_[0.0, 0.05 * 1.06 ** np.arange(30)]))
    ay = AxisGeometry(np.linspace(0, 1, 24))
    L = Launcher("cpu")
    rng = np.random.default_rng(4)
    ops = [Operator2D(face_axis(ax), cell_axis(ay, "dirichlet", "dirichlet"), 0.0, 1.0, "cpu"),
           Operator2D(cell_axis(ax, "dirichlet", "neumann"), face_axis(ay), 0.0, 1.0, "cpu")]
    res = {}
    for cls in (CGSolver, BlockByBlock):
        blocks = []
        for op in ops:
            op.ab.assign(np.array([0.3, 1.0]))
            blocks.append((op, wp.zeros(op.shape, dtype=wp.float64), wp.array(rng.standard_normal(op.shape))))
        rng = np.random.default_rng(4)
        s = cls(L, SolverSettings(kind="cg", tol=1e-10, max_iter=200, one_launch_cells=0), blocks, wp.float64)
        assert s._paired == (cls is CGSolver) and not s._one_launch
        s.solve()
        st = s.stats()
        assert st.converged and st.iterations > 5
        res[cls] = ([b[1].numpy() for b in blocks], st.iterations)
    assert res[CGSolver][1] == res[BlockByBlock][1]
    for a, b in zip(res[CGSolver][0], res[BlockByBlock][0]):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("dtype", [wp.float64, wp.float32])
@pytest.mark.parametrize("layout", ["cpu", "cuda"])
def test_one_launch_cg_is_the_launch_by_launch_one(monkeypatch, dtype, layout):
    """The paired Jacobi-PCG solve in one launch (kernels/block_cg.py) runs the pair kernels' work in their
    order: on the CPU (one thread) the solution, the iterations and every statistic are the launch-by-launch
    solve's, bit for bit, for a converged solve, one stopped at max_iter and the solve after it (the sticky
    failure count); with CUDA's threads per row in the block (layout "cuda") the reductions add other
    partial sums, so to rounding."""
    from rcfdem_warp.linsolve import CGSolver

    if layout == "cuda":
        monkeypatch.setattr(Launcher, "block_rows", lambda self, ni, nj, threads: block_threads_per_row(ni, nj, threads))
    ax = AxisGeometry(np.cumsum(np.r_[0.0, 0.05 * 1.06 ** np.arange(30)]))
    ay = AxisGeometry(np.linspace(0, 1, 24))
    L = Launcher("cpu")
    res = {}
    for cells in (0, 1 << 16):
        rng = np.random.default_rng(4)
        ops = [Operator2D(face_axis(ax), cell_axis(ay, "dirichlet", "dirichlet"), 0.0, 1.0, "cpu", dtype),
               Operator2D(cell_axis(ax, "dirichlet", "neumann"), face_axis(ay), 0.0, 1.0, "cpu", dtype)]
        blocks = []
        for op in ops:
            op.ab.assign(np.array([0.3, 1.0]))
            blocks.append((op, wp.zeros(op.shape, dtype=dtype), wp.array(rng.standard_normal(op.shape), dtype=dtype)))
        out = []
        for tol, max_iter in ((1e-5, 200), (1e-9, 4), (1e-5, 200)):
            for _, x, _b in blocks:
                x.zero_()
            s = CGSolver(L, SolverSettings(kind="cg", tol=tol, max_iter=max_iter, one_launch_cells=cells), blocks,
                         dtype)
            assert s._one_launch == (cells > 0)
            if out:  # the counters carry over from solve to solve, as in a run
                s.acc.assign(prev.acc)
                s.ctl.assign(prev.ctl)
            s.solve()
            st = s.stats()
            out.append(([b[1].numpy() for b in blocks], st, s.acc.numpy(), s.ctl.numpy()))
            prev = s
        res[cells] = out
    for (xa, sa, acca, ctla), (xb, sb, accb, ctlb) in zip(res[0], res[1 << 16]):
        assert sa.iterations == sb.iterations and sa.converged == sb.converged
        assert sa.failed_solves == sb.failed_solves and sa.total_iterations == sb.total_iterations
        np.testing.assert_array_equal(ctla, ctlb)
        for a, b in zip(xa, xb):
            if layout == "cpu":
                np.testing.assert_array_equal(b, a)
            else:  # other partial sums of alpha and beta: float32 unknowns move by rounding
                np.testing.assert_allclose(b, a, rtol=0, atol=(1e-4 if dtype == wp.float32 else 1e-12) * np.abs(a).max())
        if layout == "cpu":
            np.testing.assert_array_equal(accb, acca)
        else:
            np.testing.assert_allclose(accb, acca, rtol=1e-3 if dtype == wp.float32 else 1e-10, atol=0)
    assert [o[1].converged for o in res[0]] == [True, False, True] and res[0][1][1].failed_solves == 1


@pytest.mark.parametrize("dtype", [wp.float64, wp.float32])
@pytest.mark.parametrize("ends", [(("neumann", "neumann"), ("neumann", "neumann")),
                                  (("neumann", "dirichlet"), ("neumann", "neumann"))])
@pytest.mark.parametrize("layout", ["cpu", "cuda"])
def test_one_launch_mgpcg_is_the_launch_by_launch_one(monkeypatch, ends, dtype, layout):
    """The pressure MGPCG solve in one launch (kernels/block_cg.py mgpcg, with the V-cycle of
    kernels/vcycle_tail.py inside): the launch-by-launch solve with the same one-launch V-cycle, bit for bit
    on the CPU (solution, iterations, accumulators), for the all-Neumann problem (b projected, mean-free
    directions, mean of x removed) and a Dirichlet one, converged and stopped at max_iter; with CUDA's
    threads per row in the block to rounding."""
    if layout == "cuda":
        monkeypatch.setattr(Launcher, "block_rows", lambda self, ni, nj, threads: block_threads_per_row(ni, nj, threads))
    g = Grid(GridSpec(x=StretchedAxis(lo=0, hi=4, core_lo=1, core_hi=3, h=1 / 16, max_ratio=1.08),
                      y=UniformAxis(lo=0, hi=1, cells=37)))
    rhs = np.random.default_rng(3).standard_normal((g.nx, g.ny)) * np.outer(g.ax.widths, g.ay.widths)
    res = {}
    for cells in (0, 1 << 16):
        out = []
        for tol, max_iter in ((1e-6, 100), (1e-12, 2)):
            x = wp.zeros((g.nx, g.ny), dtype=dtype)
            s = make_pressure_solver(Launcher("cpu"), SolverSettings(kind="mgpcg", tol=tol, max_iter=max_iter,
                                                                     smoother="point", tail_cells=4096,
                                                                     one_launch_cells=cells),
                                     g.ax, g.ay, *ends, x, wp.array(rhs, dtype=dtype), dtype)
            assert s.preconditioner.tail_from == 0 and s._one_launch == (cells > 0)
            # the tail's level array is the solver's from its construction: a solve allocates nothing
            assert len(s.preconditioner._tail_levels) == 1
            s.solve()
            assert len(s.preconditioner._tail_levels) == 1
            out.append((x.numpy(), s.stats(), s.acc.numpy(), s.ctl.numpy()))
        res[cells] = out
    for (xa, sa, acca, ctla), (xb, sb, accb, ctlb) in zip(res[0], res[1 << 16]):
        assert sa.iterations == sb.iterations and sa.converged == sb.converged
        np.testing.assert_array_equal(ctlb, ctla)
        if layout == "cpu":
            np.testing.assert_array_equal(xb, xa)
            np.testing.assert_array_equal(accb, acca)
        else:  # other partial sums in the reductions: rounding of the unknowns' precision
            np.testing.assert_allclose(xb, xa, rtol=0, atol=(1e-4 if dtype == wp.float32 else 1e-11) * np.abs(xa).max())
    assert [o[1].converged for o in res[0]] == [True, False]


@pytest.mark.parametrize("ends", [(("neumann", "neumann"), ("neumann", "neumann")),
                                  (("dirichlet", "neumann"), ("neumann", "neumann"))])
def test_mgpcg_on_a_grid_that_is_its_own_coarsest_level(ends):
    """A grid no larger than the dense coarsest level: the V-cycle is the dense solve alone, with no sweep
    to carry CG's r.z, which then needs its own pass (it was missing: CG saw r.z = 0)."""
    g = Grid(GridSpec(x=UniformAxis(lo=0, hi=1, cells=12), y=UniformAxis(lo=0, hi=1, cells=10)))
    rhs = np.random.default_rng(2).standard_normal((g.nx, g.ny)) / (g.nx * g.ny)
    if "dirichlet" not in ends[0] + ends[1]:
        rhs -= rhs.mean()
    x = wp.zeros((g.nx, g.ny), dtype=wp.float64)
    s = make_pressure_solver(Launcher("cpu"), SolverSettings(kind="mgpcg", tol=1e-10, smoother="point",
                                                             direct_coarse_cells=256),
                             g.ax, g.ay, *ends, x, wp.array(rhs, dtype=wp.float64), wp.float64)
    assert s.preconditioner.depth == 1
    s.solve()
    st = s.stats()
    # the exact inverse as preconditioner: one iteration to the tolerance
    assert st.converged and st.iterations <= 2, st
