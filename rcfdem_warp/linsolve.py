"""Iterative solvers written as Warp kernels: weighted Jacobi, (Jacobi-)preconditioned CG and
multigrid-preconditioned CG (geometric V-cycle), all for symmetric tensor-product operators.

Every solve runs on the device: the convergence loop is ``wp.capture_while`` on a device flag, so a
solve can sit inside a captured graph. It stops when ``||r|| <= tol max(||b||, 1e-4 max ||b||)`` (the
largest right-hand side of the run: kernels/linalg.py RHS_FLOOR) or after ``max_iter``
iterations; ``stats()`` (a host read, call it only when needed) reports iterations, relative
residual and whether it converged; a device counter records failed solves so that the simulation
can stop with a clear message.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
import warp as wp

from rcfdem_warp.kernels import block_cg as KB
from rcfdem_warp.kernels import linalg as K
from rcfdem_warp.kernels import vcycle_tail as KT

from .errors import ConfigError, require
from .grid import AxisGeometry
from .launch import NB, Launcher, loop_flag
from .stencil import AxisStencil, cell_axis, coarsen_axis, prolongation_1d, restriction_1d
from .trig_transform import TrigFamily, transformed_axis

# acc slots
RZ, PQ, RR, BB, RZ_NEW, SUM, LAST_RR, SCRATCH, FAILED_RES, BB_MAX, SUM_Z, SUM_R = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11
# ctl slots
CONTINUE, ITERS, CONVERGED, FAILED, MAX_ITERS, TOTAL_ITERS, FAILED_ITERS = 0, 1, 2, 3, 4, 5, 6


class PressureSolverKind(str, Enum):
    JACOBI = "jacobi"
    CG = "cg"
    MGPCG = "mgpcg"
    FDM = "fdm"
    AUTO = "auto"


SMOOTHERS = ("auto", "point", "line")
LINE_SOLVERS = ("auto", "thomas", "pcr", "block")
FUSE_CELLS_CUDA = 1 << 16
"""Multigrid levels of at most this many cells (256²) fuse the residual with the restriction and the
prolongation with the next sweep on CUDA: one launch instead of two, for several times the arithmetic of
the fused pair (rcfdem_warp/kernels/linalg.py residual_restrict, prolong_sweep). Below this size a launch
(~3 us of a graph) costs more than that arithmetic; the value is a first estimate, not yet timed."""
DIRECT_COARSE_CELLS_CUDA = 1024
"""Auto size of the dense coarsest level on CUDA: its inverse (4 MB in float32) is read once per
V-cycle, a few microseconds, and it replaces the 4-5 coarsest levels, ~11 launches each (measured
on an H100: the 128² cavity step 1.56 ms instead of 2.81 ms)."""
MAX_DIRECT_COARSE_CELLS = 4096
TAIL_CELLS_CPU = 4096
"""Auto ``tail_cells`` on the CPU: the levels from the first of at most 64² cells down run as one launch
(kernels/vcycle_tail.py), the level-by-level cycle's numbers bit for bit with ~8 launches less per level.
CUDA: off (0) until timed on a GPU (benchmarks/profile_step.py variant ``tail``)."""
ONE_LAUNCH_CELLS_CPU = 1 << 16
"""Auto ``one_launch_cells`` on the CPU: a CG solve of at most 2^16 unknowns (the paired Jacobi-PCG momentum
solve, or an MGPCG pressure solve whose V-cycle is one launch) runs in one launch (kernels/block_cg.py), the
launch-by-launch solve's numbers bit for bit. CUDA: off (0) until timed."""
TAIL_DIRECT_CELLS = 256
"""The largest dense coarsest level inside a one-launch tail: one thread block forms its product (an
inverse of 256² entries is 256 KB in float32; the CUDA auto size's 4 MB would take one block ~20 us)."""
FDM_WORK_CUDA = 10**9
"""The exact solve by fast diagonalization in its dense form (rcfdem_warp/fast_diagonalization.py) on CUDA, for
systems with no other form (a periodic x) whose solves together are at most this many multiply-adds
(``2 nx ny (nx + ny)`` each: 480² is 0.44e9). Chosen from the operation counts: at a tenth of an H100's
float64 rate one solve of 0.2e9 takes ~0.1 ms. Where the lines form exists it is as fast or faster on an
H100 (the developed D/40 cylinder step 1.540 ms dense, 1.545 ms in lines; the 128² cavity 0.426 ms dense,
0.349 ms by FFT; docs/benchmarks.md)."""
FDM_LINES_WORK_CUDA = 10**9
"""``kind = "auto"`` on CUDA: the exact pressure solve in the form of y's dense basis with tridiagonal lines
along x up to this many multiply-adds per solve (lines_work: the D/80 cylinder grid's 0.36e9 is in). On an
H100 the cylinder at Re 100 to t = 110 so takes 15.4 s at D/40; the developed D/80 step takes 2.80 ms
(docs/benchmarks.md)."""
FDM_LINES_WORK_CPU = 10**8
"""``kind = "auto"`` on the CPU: the exact pressure solve in the form of y's dense basis with tridiagonal lines
along x (grids stretched both ways: the cylinders) up to this many multiply-adds per solve (lines_work: the
D/20 cylinder grid, 269 x 200, is 0.02e9, D/40's 0.08e9, D/80's 0.36e9). Measured on the CPU against
line-smoothed MGPCG (`profile_step.py`, 2026-12-22): the developed D/20 step 26.2 against 38.4 ms, the D/40
step from the impulsive start 141 against 309 ms, D/80's 561 against 709 ms (its solve, ~0.24 s, is
where the n^3 work catches up)."""
LINE_SMOOTHER_ASPECT = 16.0
"""``smoother = "auto"`` picks line relaxation above this cell aspect ratio. Measured, MGPCG with the
point smoother: 10-17 iterations (to 1e-10) on the stretched Poisson grids of docs/validation.md
(aspect <= 8.2), but 40 / 75 / 151 (to 1e-6) on the cylinder grids of D/10, D/20, D/40 (aspect 19,
39, 76), where the line smoother needs 5-6."""
MASS_DOMINATED = 0.25
"""A Helmholtz level ``V - alpha Laplacian`` with a = alpha / h_min^2 at most this is within a factor
1 + 4a = 2 of its mass term: point Jacobi contracts its error by 4a / (1 + 4a) <= 1/2 per sweep and
red-black Gauss-Seidel by about the square, so the two symmetric sweep pairs of the momentum V-cycle
solve it to about 1 % and it goes no coarser (Multigrid.depth_for). Measured on the Re 100 cavity: the
full depth's iterations per step (2.0 at 128^2, 3.9 at 512^2 to tol 1e-6; 3.3 at 128^2 to 1e-9); 0.5
keeps them at 1e-6 but takes 4.2 instead of 3.3 at 1e-9."""


def pure_neumann(ends_x: tuple[str, str], ends_y: tuple[str, str]) -> bool:
    """No Dirichlet end: the Poisson operator has the constants as its null space."""
    return "dirichlet" not in ends_x + ends_y


def fdm_work(shape: tuple[int, int]) -> int:
    """Multiply-adds of one solve by fast diagonalization's dense form on an nx x ny grid (four dense products)."""
    nx, ny = shape
    return 2 * nx * ny * (nx + ny)


def lines_work(shape: tuple[int, int]) -> int:
    """Multiply-adds of one solve in the form of y's dense basis with tridiagonal lines along x (two products
    along y, and the lines)."""
    nx, ny = shape
    return 2 * nx * ny * ny + 8 * nx * ny


def lines_form(sx: AxisStencil, sy: AxisStencil) -> tuple[int, TrigFamily | None] | None:
    """The FFT form where the system has one, else y's dense basis with lines along x ``(1, None)`` where x is
    not periodic (its lines would be cyclic), else None."""
    form = transformed_axis(sx, sy)
    if form is None and not sx.periodic:
        form = (1, None)
    return form


def fdm_pays(device, systems: list[tuple[AxisStencil, AxisStencil]], lines_work_cpu: int = 0,
             lines_work_cuda: int = 0) -> bool:
    """``auto``'s choice of the exact solve for these systems (their axes' stencils): where each has the FFT
    form (on the CPU: measured 2.1-3.0x faster per cavity step than MGPCG and CG at 32²-512², docs/benchmarks.md);
    also where y's dense basis with lines along x costs at most ``lines_work_cpu`` (on the CPU) or
    ``lines_work_cuda`` (on CUDA) multiply-adds: the pressure passes FDM_LINES_WORK_CPU / FDM_LINES_WORK_CUDA,
    the momentum 0, as its CG needs ~2 cheap iterations (on an H100 the D/40 cylinder step 1.55 ms with CG,
    2.38 ms with the exact momentum solves); on CUDA, where a system has neither form (a periodic x), where
    the dense form's solves are at most FDM_WORK_CUDA multiply-adds."""
    forms = [lines_form(sx, sy) for sx, sy in systems]
    if all(f is not None and f[1] is not None for f in forms):
        return True
    cpu = wp.get_device(device).is_cpu
    if any(f is None for f in forms):
        return not cpu and sum(fdm_work((sx.n, sy.n)) for sx, sy in systems) <= FDM_WORK_CUDA
    dense_y = sum(lines_work((sx.n, sy.n)) for (sx, sy), f in zip(systems, forms) if f[1] is None)
    return dense_y <= (lines_work_cpu if cpu else lines_work_cuda)


def max_cell_aspect(ax: AxisGeometry, ay: AxisGeometry) -> float:
    """Largest aspect ratio of a cell of the tensor grid (ax, ay)."""
    dx, dy = ax.widths, ay.widths
    return float(max(dx.max() / dy.min(), dy.max() / dx.min()))


@dataclass(frozen=True, kw_only=True)
class SolverSettings:
    """Settings of an iterative solve."""

    kind: PressureSolverKind | str = PressureSolverKind.AUTO
    """jacobi (weighted Jacobi), cg (Jacobi-preconditioned CG), mgpcg (multigrid-preconditioned CG), fdm
    (the exact solve by fast diagonalization, rcfdem_warp/fast_diagonalization.py: no iterations; by FFT
    and tridiagonal lines where an axis is uniform, else dense products whose work grows as nx ny (nx + ny))
    or auto (fdm where fdm_pays, mgpcg otherwise)."""
    tol: float = 1e-6
    """Relative residual tolerance ||b - Ax|| / ||b||."""
    max_iter: int = 500
    """Iteration cap (Jacobi counts sweeps)."""
    smoothing: int = 2
    """Multigrid: red-black Gauss-Seidel sweeps before and after the coarse correction."""
    jacobi_weight: float = 0.8
    """Weighted Jacobi relaxation factor (0 < w <= 1)."""
    smoother: str = "auto"
    """Multigrid smoother: point (red-black Gauss-Seidel), line (alternating zebra line Gauss-Seidel,
    rcfdem_warp/line_multigrid.py: robust on strongly stretched grids) or auto (line where cells
    have an aspect ratio above LINE_SMOOTHER_ASPECT, point elsewhere)."""
    line_solver: str = "auto"
    """Tridiagonal solver of the line smoother: thomas (a thread per line), pcr (parallel cyclic
    reduction, a thread per cell, ~log2(n) launches per sweep), block (the same reduction in one
    launch per sweep, a thread block per line in shared memory; lines of up to LINE_BLOCK cells) or
    auto (thomas on the CPU, block on CUDA, pcr where a line is longer than LINE_BLOCK)."""
    direct_coarse_cells: int | None = None
    """Multigrid: stop coarsening at a level of at most this many cells and solve it with its dense
    inverse (one launch, instead of the smoothing, residual and transfer launches of every level
    below). 0: coarsen to a few cells and solve those by Gauss-Seidel sweeps. None (auto):
    DIRECT_COARSE_CELLS_CUDA on CUDA, 0 on the CPU (where launches are cheap and the dense product
    is not)."""

    fuse_cells: int | None = None
    """Multigrid: levels of at most this many cells fuse the residual with the restriction and the
    prolongation with the next sweep (fewer launches, more arithmetic; the same numbers). None (auto):
    FUSE_CELLS_CUDA on CUDA, 0 on the CPU."""

    tail_cells: int | None = None
    """Point-smoother multigrid: the levels from the first of at most this many cells (the finest too)
    down to the coarsest, and back up, run in one launch of one thread block (kernels/vcycle_tail.py; the
    same numbers). 0: off. None (auto): TAIL_CELLS_CPU on the CPU, 0 on CUDA. With a tail the auto dense
    coarsest level is at most TAIL_DIRECT_CELLS."""

    one_launch_cells: int | None = None
    """A CG solve of at most this many unknowns runs in one launch of one thread block (kernels/block_cg.py;
    the same numbers): CG with the Jacobi preconditioner on two blocks (the u and v momentum solve), or on
    one block with a point-smoother multigrid whose whole V-cycle is its tail (a small pressure solve).
    0: off. None (auto): ONE_LAUNCH_CELLS_CPU on the CPU, 0 on CUDA."""

    def __post_init__(self):
        try:
            object.__setattr__(self, "kind", PressureSolverKind(self.kind))
        except ValueError:
            raise ConfigError(
                f"pressure solver = {self.kind!r} is not allowed: one of {[k.value for k in PressureSolverKind]}"
            ) from None
        require(0 < self.tol < 1, "solver tol", self.tol, "a relative tolerance in (0, 1)")
        require(isinstance(self.max_iter, (int, np.integer)) and self.max_iter >= 1, "solver max_iter",
                self.max_iter, "a positive integer")
        require(isinstance(self.smoothing, (int, np.integer)) and 1 <= self.smoothing <= 8, "solver smoothing",
                self.smoothing, "an integer in [1, 8]")
        require(0 < self.jacobi_weight <= 1, "solver jacobi_weight", self.jacobi_weight, "a weight in (0, 1]")
        require(self.smoother in SMOOTHERS, "solver smoother", self.smoother, f"one of {list(SMOOTHERS)}")
        require(self.line_solver in LINE_SOLVERS, "solver line_solver", self.line_solver,
                f"one of {list(LINE_SOLVERS)}")
        require(self.direct_coarse_cells is None or (isinstance(self.direct_coarse_cells, (int, np.integer))
                                                     and 0 <= self.direct_coarse_cells <= MAX_DIRECT_COARSE_CELLS),
                "solver direct_coarse_cells", self.direct_coarse_cells,
                f"none (auto) or an integer in [0, {MAX_DIRECT_COARSE_CELLS}]")
        require(self.fuse_cells is None or (isinstance(self.fuse_cells, (int, np.integer)) and self.fuse_cells >= 0),
                "solver fuse_cells", self.fuse_cells, "none (auto) or a non-negative integer")
        require(self.tail_cells is None or (isinstance(self.tail_cells, (int, np.integer)) and self.tail_cells >= 0),
                "solver tail_cells", self.tail_cells, "none (auto) or a non-negative integer")
        require(self.one_launch_cells is None or (isinstance(self.one_launch_cells, (int, np.integer))
                                                  and self.one_launch_cells >= 0),
                "solver one_launch_cells", self.one_launch_cells, "none (auto) or a non-negative integer")

    def kind_on(self, device, sx: AxisStencil, sy: AxisStencil) -> PressureSolverKind:
        """kind with auto resolved for ``device`` and the Poisson operator of axes (sx, sy)."""
        if self.kind != PressureSolverKind.AUTO:
            return self.kind
        return PressureSolverKind.FDM if fdm_pays(device, [(sx, sy)], FDM_LINES_WORK_CPU, FDM_LINES_WORK_CUDA) else PressureSolverKind.MGPCG

    def fuse_cells_on(self, device) -> int:
        """fuse_cells with auto resolved for ``device``."""
        if self.fuse_cells is not None:
            return int(self.fuse_cells)
        return 0 if wp.get_device(device).is_cpu else FUSE_CELLS_CUDA

    def direct_cells_on(self, device) -> int:
        """direct_coarse_cells with auto resolved for ``device``."""
        if self.direct_coarse_cells is not None:
            return int(self.direct_coarse_cells)
        if wp.get_device(device).is_cpu:
            return 0
        return TAIL_DIRECT_CELLS if self.tail_cells_on(device) else DIRECT_COARSE_CELLS_CUDA

    def one_launch_cells_on(self, device) -> int:
        """one_launch_cells with auto resolved for ``device``."""
        if self.one_launch_cells is not None:
            return int(self.one_launch_cells)
        return ONE_LAUNCH_CELLS_CPU if wp.get_device(device).is_cpu else 0

    def tail_cells_on(self, device) -> int:
        """tail_cells with auto resolved for ``device``."""
        if self.tail_cells is not None:
            return int(self.tail_cells)
        return TAIL_CELLS_CPU if wp.get_device(device).is_cpu else 0


@dataclass
class SolveStats:
    iterations: int
    residual: float
    converged: bool
    failed_solves: int
    max_iterations: int
    total_iterations: int
    failed_iterations: int = 0
    """Iterations of the last solve that did not converge (a later solve may have converged)."""
    failed_residual: float = 0.0
    """Its relative residual (nan: it diverged)."""


class Operator2D:
    """``beta * V x - alpha * Laplacian x`` on a compact array, from two axis stencils."""

    def __init__(self, sx: AxisStencil, sy: AxisStencil, alpha: float, beta: float, device, dtype=wp.float64):
        self.host_x, self.host_y = sx, sy
        # float64 stencils for the line smoother's tridiagonal solves; the row kernels compute in the
        # precision of the unknowns (kernels/linalg.py), with stencils in it
        self.sx64 = sx.to_device(device)
        self.sy64 = sy.to_device(device)
        self.sx = self.sx64 if dtype == wp.float64 else sx.to_device(device, dtype)
        self.sy = self.sy64 if dtype == wp.float64 else sy.to_device(device, dtype)
        self.alpha = float(alpha)
        self.beta = float(beta)
        self.ab = wp.array([self.alpha, self.beta], dtype=wp.float64, device=device)
        self.shape = (sx.n, sy.n)

    def dense(self) -> np.ndarray:
        """Dense matrix in row-major (i, j) order (tests only)."""
        ax, ay = self.host_x.matrix(), self.host_y.matrix()
        wx, wy = np.diag(self.host_x.w), np.diag(self.host_y.w)
        return self.beta * np.kron(wx, wy) + self.alpha * (np.kron(ax, wy) + np.kron(wx, ay))


class _Block:
    """One unknown array of a (possibly block-diagonal) system with its CG work arrays."""

    def __init__(self, op: Operator2D, x: wp.array, b: wp.array, dtype, device):
        self.op, self.x, self.b = op, x, b
        self.r = wp.zeros(op.shape, dtype=dtype, device=device)
        self.z = wp.zeros(op.shape, dtype=dtype, device=device)
        self.p = wp.zeros(op.shape, dtype=dtype, device=device)
        self.q = wp.zeros(op.shape, dtype=dtype, device=device)


class IterativeSolver:
    """Common parts: control arrays, stats."""

    def __init__(self, launcher: Launcher, settings: SolverSettings):
        self.L = launcher
        self.settings = settings
        dev = launcher.device
        self.acc = wp.zeros(12, dtype=wp.float64, device=dev)
        self.ctl = wp.zeros(8, dtype=wp.int32, device=dev)
        self.loop_flag = loop_flag(self.ctl)

    def stats(self) -> SolveStats:
        acc = self.acc.numpy()
        ctl = self.ctl.numpy()
        bb = acc[BB]
        res = float(np.sqrt(acc[LAST_RR] / bb)) if bb > 0 else 0.0
        return SolveStats(iterations=int(ctl[ITERS]), residual=res, converged=bool(ctl[CONVERGED]),
                          failed_solves=int(ctl[FAILED]), max_iterations=int(ctl[MAX_ITERS]),
                          total_iterations=int(ctl[TOTAL_ITERS]), failed_iterations=int(ctl[FAILED_ITERS]),
                          failed_residual=float(acc[FAILED_RES]))

    def _subtract_mean(self, a: wp.array, shape) -> None:
        """a -= mean(a) (the null space of an all-Neumann problem), on the device."""
        L = self.L
        L.single(K.clear_slots, [self.acc, SUM, 1])
        L.launch(K.total, shape, [a, NB, self.acc, SUM])
        L.launch(K.subtract_mean, shape, [a, self.acc, SUM, float(shape[0] * shape[1]), NB])


class CGSolver(IterativeSolver):
    """Preconditioned CG on one or more blocks ``A_k x_k = b_k`` sharing one inner product.

    Several blocks (the u and v components of the Crank-Nicolson momentum solve) converge together
    with one set of reductions. ``preconditioner`` is ``"jacobi"``, a :class:`Multigrid`, or a list of
    them, one per block.
    ``null_space=True`` (all-Neumann Poisson problems): b is projected onto the range of A and the
    mean of x is removed after the solve. With a multigrid preconditioner the search directions are
    kept free of the constant too: the V-cycle passes on the round-off mean of r, and in float32 that
    constant, fed back through r.z, made CG diverge (the unresolved 64-disk bed, residual 18).
    """

    pair_vcycles = True
    """Two blocks with a V-cycle each (the u and v momentum components) enqueue their cycles side by side,
    like kernels as one launch (paired_vcycles); False: one cycle after the other (the tests' reference)."""

    def __init__(self, launcher: Launcher, settings: SolverSettings, blocks: list[tuple[Operator2D, wp.array, wp.array]],
                 dtype, preconditioner="jacobi", null_space: bool = False):
        super().__init__(launcher, settings)
        dev = launcher.device
        self.blocks = [_Block(op, x, b, dtype, dev) for op, x, b in blocks]
        self._system_structs = None
        self.preconditioner = preconditioner
        self.null_space = null_space
        if null_space and len(self.blocks) != 1:
            raise ValueError("null-space handling is for single-block systems")
        if isinstance(preconditioner, (list, tuple)):
            if len(preconditioner) != len(self.blocks):
                raise ValueError("one multigrid preconditioner per block")
        elif not isinstance(preconditioner, str) and len(self.blocks) != 1:
            raise ValueError("a single multigrid preconditioner is for single-block systems")
        if not isinstance(preconditioner, str):  # the V-cycle tails' level arrays: allocated here, not in a step
            for bk, mg in zip(self.blocks, preconditioner if isinstance(preconditioner, (list, tuple))
                              else [preconditioner]):
                mg.bind_tail(bk.r, bk.z)

    # -- pieces -------------------------------------------------------------------------------
    @property
    def _mean_free(self) -> bool:
        """Search directions kept orthogonal to the constants (null space with a multigrid preconditioner)."""
        return self.null_space and not isinstance(self.preconditioner, str)

    @property
    def _cells(self) -> float:
        """Unknowns of the first block (the mean-free sums' count; single-block systems only use it)."""
        shape = self.blocks[0].op.shape
        return float(shape[0] * shape[1])

    @property
    def _plain_operator(self) -> bool:
        """The operator of Operator2D (a subclass with another one replaces _apply_operator and _residual)."""
        return (type(self)._apply_operator is CGSolver._apply_operator
                and type(self)._residual is CGSolver._residual)

    @property
    def _paired(self) -> bool:
        """Two blocks of the plain operator (the u and v momentum blocks): their row kernels run as one
        launch each (kernels/linalg.py ``*_pair``), which halves the launches of a small-grid solve."""
        return len(self.blocks) == 2 and self._plain_operator

    @property
    def _one_launch(self) -> bool:
        """A solve of at most one_launch_cells unknowns in one launch (kernels/block_cg.py): the paired
        Jacobi-PCG solve (the momentum solve), or one block with a multigrid whose whole V-cycle is one
        launch (a small pressure solve)."""
        cells = sum(bk.op.shape[0] * bk.op.shape[1] for bk in self.blocks)
        if cells > self.settings.one_launch_cells_on(self.L.device):
            return False
        if self._paired and self.preconditioner == "jacobi" and not self.null_space:
            return True
        return (len(self.blocks) == 1 and self._plain_operator and isinstance(self.preconditioner, Multigrid)
                and self.preconditioner.tail_from == 0)

    def _systems(self) -> list:
        """pcg_jacobi_pair's CGSystem structs (built once: the arrays are the solver's own)."""
        if self._system_structs is None:
            dtype = self.blocks[0].x.dtype
            out = []
            for bk in self.blocks:
                t = KB.SYSTEM_TYPES[dtype]()
                t.x, t.b, t.r, t.z, t.p, t.q = bk.x, bk.b, bk.r, bk.z, bk.p, bk.q
                t.sx, t.sy, t.ab = bk.op.sx, bk.op.sy, bk.op.ab
                t.nb = self.L.block_rows(bk.op.shape[0], bk.op.shape[1], KB.SOLVE_BLOCK)
                out.append(t)
            self._system_structs = out
        return self._system_structs

    def _each(self, kernel, pair_kernel, args, shared: list) -> None:
        """``kernel`` once per block with ``args(block) + shared``, or ``pair_kernel`` once for both."""
        if self._paired:
            b0, b1 = self.blocks
            self.L.pair(pair_kernel, (b0.op.shape, b1.op.shape), args(b0), args(b1), shared)
        else:
            for bk in self.blocks:
                self.L.launch(kernel, bk.op.shape, args(bk) + shared)

    def _precondition(self) -> None:
        """z = M^-1 r and acc[RZ_NEW] += r.z (mean-free: and the sums of z and r)."""
        if self._mean_free:
            bk = self.blocks[0]
            self.preconditioner.vcycle(bk.r, bk.z, self.acc, sums=True)
            return
        if self.preconditioner == "jacobi":
            self._each(K.jacobi_precondition, K.jacobi_precondition_pair,
                       lambda bk: [bk.r, bk.op.sx, bk.op.sy, bk.op.ab, NB, bk.z], [self.acc])
        else:
            pre = self.preconditioner if isinstance(self.preconditioner, (list, tuple)) else [self.preconditioner]
            if self._paired and self.pair_vcycles:
                paired_vcycles(self.L, [(mg, bk.r, bk.z) for bk, mg in zip(self.blocks, pre)], self.acc)
            else:
                for bk, mg in zip(self.blocks, pre):
                    mg.vcycle(bk.r, bk.z, self.acc)

    def _project_rhs(self) -> None:
        bk = self.blocks[0]
        self._subtract_mean(bk.b, bk.op.shape)

    def _remove_mean(self) -> None:
        bk = self.blocks[0]
        self._subtract_mean(bk.x, bk.op.shape)

    def _apply_operator(self, bk: _Block) -> None:
        """q = A p and acc[PQ] += p . q (a subclass with another operator replaces this and _residual)."""
        op = bk.op
        self.L.launch(K.apply_operator, op.shape, [bk.p, op.sx, op.sy, op.ab, NB, bk.q, self.acc, PQ])

    def _residual(self, bk: _Block) -> None:
        """r = b - A x and acc[RR] += r . r."""
        op = bk.op
        self.L.launch(K.residual, op.shape, [bk.x, bk.b, op.sx, op.sy, op.ab, NB, bk.r, self.acc, RR, 1])

    def _iteration(self) -> None:
        """One CG iteration: q = A p, the x and r updates (with the Jacobi preconditioner fused in), z = M^-1 r,
        the new direction, and one control kernel (counters, convergence, the scalars of the next iteration)."""
        L, acc = self.L, self.acc
        if self._paired:
            self._each(K.apply_operator, K.apply_operator_pair, lambda bk: [bk.p, bk.op.sx, bk.op.sy, bk.op.ab, NB, bk.q],
                       [acc, PQ])
        else:  # a subclass's operator, or one block
            for bk in self.blocks:
                self._apply_operator(bk)
        if self.preconditioner == "jacobi":  # update and precondition in one pass
            self._each(K.cg_step_jacobi, K.cg_step_jacobi_pair,
                       lambda bk: [bk.x, bk.r, bk.p, bk.q, bk.op.sx, bk.op.sy, bk.op.ab, NB, bk.z], [acc])
        else:
            self._each(K.cg_step, K.cg_step_pair, lambda bk: [bk.x, bk.r, bk.p, bk.q, NB], [acc])
            self._precondition()
        count = self._cells
        if self._mean_free:
            bk = self.blocks[0]
            L.launch(K.cg_direction_mean_free, bk.op.shape, [bk.p, bk.z, acc, count, NB])
        else:
            self._each(K.cg_direction, K.cg_direction_pair, lambda bk: [bk.p, bk.z, NB], [acc])
        L.single(K.cg_end_iteration, [acc, self.ctl, self.settings.tol, self.settings.max_iter, count,
                                      1 if self._mean_free else 0])

    # -- solve ----------------------------------------------------------------------------------
    def solve(self) -> None:
        """Enqueue the whole solve (x holds the initial guess on entry, the solution on exit)."""
        L, acc = self.L, self.acc
        if self._one_launch:
            control = [acc, self.ctl, self.settings.tol, self.settings.max_iter, self._cells]
            if self.preconditioner == "jacobi":
                L.blocks(KB.pcg_jacobi_pair, 1, [*self._systems(), *control], block_dim=KB.SOLVE_BLOCK)
            else:
                mg, bk = self.preconditioner, self.blocks[0]
                L.blocks(KB.mgpcg, 1, [self._systems()[0], mg.tail_levels(bk.r, bk.z), *mg.tail_constants(), *control,
                                       int(self.null_space)], block_dim=KB.SOLVE_BLOCK)
            return
        if self.null_space:
            self._project_rhs()
        L.single(K.clear_slots, [acc, 0, 5])
        if self._plain_operator:  # r, r.r and b.b in one pass
            self._each(K.initial_residual, K.initial_residual_pair,
                       lambda bk: [bk.x, bk.b, bk.op.sx, bk.op.sy, bk.op.ab, NB, bk.r], [acc])
        else:
            for bk in self.blocks:
                self._residual(bk)
                L.launch(K.dot, bk.op.shape, [bk.b, bk.b, NB, acc, BB])
        count = self._cells
        if self._mean_free:  # the first direction: z without its mean (the sums come from the V-cycle)
            bk = self.blocks[0]
            self.preconditioner.vcycle(bk.r, bk.z, acc, sums=True)
            L.launch(K.cg_first_direction_mean_free, bk.op.shape, [bk.p, bk.z, acc, count, NB])
        else:
            self._precondition()
            self._each(K.copy2d, K.copy2d_pair, lambda bk: [bk.z, bk.p, NB], [])
        L.single(K.cg_begin, [acc, self.ctl, self.settings.tol, self.settings.max_iter, count,
                              1 if self._mean_free else 0])
        wp.capture_while(self.loop_flag, self._iteration)
        L.single(K.cg_finish, [self.acc, self.ctl])
        if self.null_space:
            self._remove_mean()


class Multigrid:
    """Geometric multigrid V-cycle for the pressure Poisson operator on a tensor-product grid.

    Levels coarsen each axis by merging pairs of cells (the last cell alone when n is odd; a
    periodic axis coarsens only while its count is even), down to a few cells. Smoother: red-black
    Gauss-Seidel, red-black before and black-red after the coarse correction, so the V-cycle is a
    symmetric preconditioner. Prolongation: bilinear in the cell centres; restriction: its transpose
    (the fine operator is volume-weighted, so this is the consistent pair). Coarse operators are
    re-discretised on the coarse geometry with the same boundary kinds. Coarsest level: symmetric
    Gauss-Seidel sweeps. A Helmholtz cycle (``fine_op``) runs only its ``active_depth`` finest levels
    (``depth_for``), the last of them smoothed, not solved.
    """

    def __init__(self, launcher: Launcher, ax: AxisGeometry, ay: AxisGeometry, ends_x: tuple[str, str],
                 ends_y: tuple[str, str], dtype, smoothing: int = 2, coarse_sweeps: int | None = None,
                 min_cells: int = 4, direct_cells: int = 0, fine_op: Operator2D | None = None,
                 fuse_cells: int | None = None, tail_cells: int = 0):
        """``fine_op``: the operator of the finest level as it is (a Helmholtz operator ``beta V - alpha
        Laplacian`` of the momentum equations, on the control volumes ``ax`` x ``ay``); the coarse levels
        re-discretise it with the same (device) coefficients, so the V-cycle follows a changing time
        step. Without it: the Poisson operator on cell axes with ``ends_x``/``ends_y``.
        ``fuse_cells``: levels of at most this many cells fuse the residual with the restriction and the
        prolongation with the next sweep (FUSE_CELLS_CUDA on CUDA, 0 on the CPU by default).
        ``tail_cells``: the levels from the first of at most this many cells down run as one launch
        (SolverSettings.tail_cells; 0: level by level)."""
        self.L = launcher
        dev = launcher.device
        self.smoothing = smoothing
        self.fuse_cells = SolverSettings(fuse_cells=fuse_cells).fuse_cells_on(dev)
        self.levels: list[dict] = []
        gx, gy = ax, ay
        if fine_op is not None:
            direct_cells = 0  # a dense coarse inverse would not follow the coefficients
        while True:
            if fine_op is not None and not self.levels:
                op = fine_op
            else:
                sx = cell_axis(gx, *ends_x)
                sy = cell_axis(gy, *ends_y)
                op = Operator2D(sx, sy, 1.0, 0.0, dev, dtype)
                if fine_op is not None:
                    op.ab = fine_op.ab
            lvl = {"op": op, "gx": gx, "gy": gy}
            if self.levels:
                lvl["x"] = wp.zeros(op.shape, dtype=dtype, device=dev)
                lvl["b"] = wp.zeros(op.shape, dtype=dtype, device=dev)
            lvl["r"] = wp.zeros(op.shape, dtype=dtype, device=dev)
            self.levels.append(lvl)
            if op.shape[0] * op.shape[1] <= direct_cells:
                break
            cx = coarsen_axis(gx) if gx.n > min_cells else None
            cy = coarsen_axis(gy) if gy.n > min_cells else None
            if cx is None and cy is None:
                break
            # transfers between this level and the next
            pxa, pxb, pxw = prolongation_1d(gx, cx)
            pya, pyb, pyw = prolongation_1d(gy, cy)
            ncx = cx.n if cx is not None else gx.n
            ncy = cy.n if cy is not None else gy.n
            kx, wx = restriction_1d(pxa, pxb, pxw, ncx)
            ky, wy = restriction_1d(pya, pyb, pyw, ncy)
            # weights in the precision of the unknowns: the transfer kernels compute in it
            lvl["prolong"] = [wp.array(pxa.astype(np.int32), device=dev), wp.array(pxb.astype(np.int32), device=dev),
                              wp.array(pxw, dtype=dtype, device=dev),
                              wp.array(pya.astype(np.int32), device=dev), wp.array(pyb.astype(np.int32), device=dev),
                              wp.array(pyw, dtype=dtype, device=dev)]
            lvl["restrict"] = [wp.array(kx, dtype=wp.int32, device=dev), wp.array(wx, dtype=dtype, device=dev),
                               wp.array(ky, dtype=wp.int32, device=dev), wp.array(wy, dtype=dtype, device=dev)]
            gx = cx if cx is not None else gx
            gy = cy if cy is not None else gy
        self._scratch = wp.zeros(1, dtype=wp.float64, device=dev)
        # a Helmholtz cycle stops at the first level where the mass term dominates (depth_for); the
        # levels below stay allocated, so a longer time step deepens it without an allocation
        self.helmholtz = fine_op is not None
        self.stiffness = [1.0 / min(_inner_min(lv["gx"].widths), _inner_min(lv["gy"].widths)) ** 2
                          for lv in self.levels]
        self.active_depth = len(self.levels)
        coarse_op = self.levels[-1]["op"]
        coarse = coarse_op.shape
        # symmetric Gauss-Seidel sweeps in one thread on <= 4x4 cells: cheap, so solve it well
        self.coarse_sweeps = coarse_sweeps or max(40, 8 * max(coarse))
        self.coarse_inverse = None
        if coarse[0] * coarse[1] <= direct_cells:
            inv = dense_inverse(coarse_op.dense(), pure_neumann(ends_x, ends_y))
            self.coarse_inverse = wp.array(inv, dtype=dtype, device=dev)
        self.tail_from = self._tail_start(tail_cells)
        self._tail_inputs = self._tail_arguments(dtype) if self.tail_from is not None else None
        if self.tail_from is not None and self.tail_from > 0:  # a tail below the finest level: its arrays are ours
            self.bind_tail(None, None)

    def _tail_start(self, tail_cells: int) -> int | None:
        """The first level of the one-launch tail: the first with at most ``tail_cells`` cells (the finest
        too); None: no tail (off, a Helmholtz cycle, whose depth follows dt, a smoother of its own, or a
        single level)."""
        if tail_cells <= 0 or self.helmholtz or type(self).pre_smooth is not Multigrid.pre_smooth:
            return None
        for k in range(len(self.levels) - 1):
            op = self.levels[k]["op"]
            if op.shape[0] * op.shape[1] <= tail_cells:
                return k
        return None

    def _tail_level(self, k: int, dtype, x, b):
        """The TailLevel of level k (kernels/vcycle_tail.py) with the unknowns x and right-hand side b."""
        lv = self.levels[k]
        op = lv["op"]
        t = KT.TAIL_TYPES[dtype]()
        t.x, t.b, t.r = x, b, lv["r"]
        t.sx, t.sy, t.ab = op.sx, op.sy, op.ab
        t.nb = self._tail_launcher.block_rows(op.shape[0], op.shape[1], KT.TAIL_BLOCK)
        t.fused = 1 if self._fused(k) else 0
        if "restrict" in lv:
            t.kx, t.wx, t.ky, t.wy = lv["restrict"]
            t.pxa, t.pxb, t.pxw, t.pya, t.pyb, t.pyw = lv["prolong"]
        return t

    def _tail_arguments(self, dtype) -> list:
        """vcycle_tail's inputs after its levels: the cycle's constants."""
        dev = self.L.device
        self._tail_launcher = self.L  # the device's (a _LaunchRecorder may stand in for self.L later)
        self._tail_dtype = dtype
        self._tail_levels = {}  # the levels' device array, per (r, z) of the finest level's calls
        self._no_acc = wp.zeros(12, dtype=wp.float64, device=dev)
        direct = self.coarse_inverse is not None
        inverse = self.coarse_inverse if direct else wp.zeros((1, 1), dtype=dtype, device=dev)
        return [self.smoothing, 1 if self.zero_coarse_guess else 0, inverse, int(direct), self.coarse_sweeps // 2]

    def bind_tail(self, r, z) -> None:
        """Build the tail's levels for V-cycles of r into z: a device array of TailLevel structs (the finest
        one, if in the tail, with r and z). Solvers bind their arrays when they are built, so that no step
        allocates; a cycle of other arrays binds them at its first call."""
        if self.tail_from is None or self._tail_key(r, z) in self._tail_levels:
            return
        dtype = self._tail_dtype
        structs = [self._tail_level(k, dtype, *((z, r) if k == 0 else (self.levels[k]["x"], self.levels[k]["b"])))
                   for k in range(self.tail_from, len(self.levels))]
        self._tail_levels[self._tail_key(r, z)] = wp.array(structs, dtype=KT.TAIL_TYPES[dtype],
                                                           device=self._tail_launcher.device)

    def _tail_key(self, r, z):
        return (r.ptr, z.ptr) if self.tail_from == 0 else None

    def tail_levels(self, r, z) -> wp.array:
        """The tail's levels for V-cycles of r into z (bind_tail)."""
        self.bind_tail(r, z)
        return self._tail_levels[self._tail_key(r, z)]

    def tail_constants(self) -> list:
        """vcycle_tail's arguments after ``levels``, up to ``acc`` (kernels/block_cg.py mgpcg takes them too)."""
        return self._tail_inputs

    def _tail(self, r, z, acc, sums: bool) -> None:
        """The levels from tail_from down and back up in one launch (from the finest: with r . z into acc)."""
        reduce = self.tail_from == 0 and acc is not None
        self.L.blocks(KT.vcycle_tail, 1, [self.tail_levels(r, z), *self._tail_inputs,
                                          acc if reduce else self._no_acc, int(reduce), int(sums)],
                      block_dim=KT.TAIL_BLOCK)

    @property
    def depth(self) -> int:
        return len(self.levels)

    def depth_for(self, alpha: float) -> int:
        """The levels a V-cycle of the Helmholtz operator ``V - alpha Laplacian`` needs: down to the first
        on which alpha / h_min^2 <= MASS_DOMINATED (its smoothing sweeps solve it), all of them for the
        Poisson operator. A function of alpha alone, so a restarted run takes the same cycle."""
        if not self.helmholtz:
            return len(self.levels)
        for k, stiffness in enumerate(self.stiffness):
            if alpha * stiffness <= MASS_DOMINATED:
                return k + 1
        return len(self.levels)

    zero_coarse_guess = False
    """The restriction also zeroes the next level's x: for smoothers that read their initial guess (the point
    smoother's first sweep writes every cell)."""

    def _fused(self, k: int) -> bool:
        op = self.levels[k]["op"]
        return op.shape[0] * op.shape[1] <= self.fuse_cells

    def _sweep(self, k: int, x, b, color: int) -> None:
        op = self.levels[k]["op"]
        self.L.launch(K.rbgs_sweep, op.shape, [x, b, op.sx, op.sy, op.ab, color, NB])

    def vcycle(self, r: wp.array, z: wp.array, acc: wp.array | None = None, sums: bool = False) -> None:
        """z = V-cycle approximation of A^-1 r (zero initial guess) over the ``active_depth`` finest levels;
        with ``acc``: acc[RZ_NEW] += r . z, and with ``sums`` also acc[SUM_Z] += sum z, acc[SUM_R] += sum r
        (what CG needs next; the point smoother accumulates them in its last sweep)."""
        L = self.L
        nlev = self.active_depth
        truncated = nlev < len(self.levels)
        xs = [z] + [lv["x"] for lv in self.levels[1:]]
        bs = [r] + [lv["b"] for lv in self.levels[1:]]
        # downward
        bottom = nlev - 1  # the level where the descent turns
        for k in range(nlev):
            lv = self.levels[k]
            op = lv["op"]
            if k == self.tail_from and not truncated:  # this level and all below in one launch
                self._tail(r, z, acc, sums)
                bottom = k
                break
            if k == nlev - 1 and truncated:  # a mass-dominated level: symmetric smoothing solves it
                self.pre_smooth(k, xs[k], bs[k])
                self.post_smooth(k, xs[k], bs[k], acc if k == 0 else None, sums, first_done=False)
                break
            if k == nlev - 1:
                if self.coarse_inverse is not None:
                    L.blocks(K.dense_coarse_solve, op.shape[0] * op.shape[1], [self.coarse_inverse, bs[k], xs[k]],
                              traffic=self.coarse_inverse.size + 2 * op.shape[0] * op.shape[1])
                else:
                    L.single(K.coarse_solve, [xs[k], bs[k], op.sx, op.sy, op.ab, self.coarse_sweeps // 2])
                break
            self.pre_smooth(k, xs[k], bs[k])
            nxt = self.levels[k + 1]["op"]
            zero = 1 if self.zero_coarse_guess else 0
            if self._fused(k):
                L.launch(K.residual_restrict, nxt.shape, [xs[k], bs[k], op.sx, op.sy, op.ab, *lv["restrict"], NB,
                                                          bs[k + 1], xs[k + 1], zero])
            else:
                L.launch(K.residual, op.shape, [xs[k], bs[k], op.sx, op.sy, op.ab, NB, lv["r"], self._scratch, 0, 0])
                L.launch(K.restrict_residual, nxt.shape, [lv["r"], *lv["restrict"], NB, bs[k + 1], xs[k + 1], zero])
        # upward
        for k in range(bottom - 1, -1, -1):
            self.correct_and_smooth(k, xs[k + 1], xs[k], bs[k], acc if k == 0 else None, sums)
        if nlev == 1 and not truncated and acc is not None:  # the coarsest solve alone: no sweep carries the reduction
            self.reduce(r, z, acc, sums)

    def reduce(self, r, z, acc, sums: bool) -> None:
        """acc[RZ_NEW] += r . z (with ``sums``: and the sums of z and r) in a pass of its own."""
        shape = self.levels[0]["op"].shape
        if sums:
            self.L.launch(K.dot_and_sums, shape, [r, z, NB, acc])
        else:
            self.L.launch(K.dot, shape, [r, z, NB, acc, RZ_NEW])

    def pre_smooth(self, k: int, x, b) -> None:
        """Smoothing on level k before the coarse correction, from x = 0 (red-black order)."""
        op = self.levels[k]["op"]
        # the first red sweep from zero (red = b / d, black = 0), then black (fused: both in one pass, the
        # black cells computing their red neighbours' values), then the remaining pairs
        if self._fused(k):
            self.L.launch(K.rbgs_first_two_sweeps, op.shape, [x, b, op.sx, op.sy, op.ab, NB])
        else:
            self.L.launch(K.rbgs_first_sweep, op.shape, [x, b, op.sx, op.sy, op.ab, NB])
            self._sweep(k, x, b, 1)
        for _ in range(self.smoothing - 1):
            self._sweep(k, x, b, 0)
            self._sweep(k, x, b, 1)

    def correct_and_smooth(self, k: int, xc, x, b, acc, sums: bool) -> None:
        """x += P xc (the coarse correction), then smoothing on level k (black-red: the V-cycle stays
        symmetric); with ``acc`` the last sweep adds r . x (and the sums) to it (see vcycle)."""
        lv = self.levels[k]
        op = lv["op"]
        if self._fused(k):  # the correction and the first black sweep in one pass
            self.L.launch(K.prolong_sweep, op.shape, [x, b, op.sx, op.sy, op.ab, 1, xc, *lv["prolong"], NB])
        else:
            self.L.launch(K.prolong_add, op.shape, [xc, *lv["prolong"], NB, x])
            self._sweep(k, x, b, 1)
        self.post_smooth(k, x, b, acc, sums, first_done=True)

    def post_smooth(self, k: int, x, b, acc, sums: bool, first_done: bool) -> None:
        """The black-red sweep pairs after the coarse correction (``first_done``: its first black sweep has
        run); with ``acc`` the last red sweep adds r . x (and the sums) to it."""
        op = self.levels[k]["op"]
        for s in range(self.smoothing):
            if s > 0 or not first_done:
                self._sweep(k, x, b, 1)
            if acc is not None and s == self.smoothing - 1:
                self.L.launch(K.rbgs_sweep_dot, op.shape, [x, b, op.sx, op.sy, op.ab, 0, NB, acc, 1 if sums else 0])
            else:
                self._sweep(k, x, b, 0)


# the V-cycle kernels that have a *_pair form (kernels/linalg.py), with the positions of their arguments
# that both systems share (the rest are per system)
_PAIRED_VCYCLE_KERNELS = {
    K.rbgs_sweep: (K.rbgs_sweep_pair, (5,)),  # color
    K.rbgs_first_sweep: (K.rbgs_first_sweep_pair, ()),
    K.rbgs_first_two_sweeps: (K.rbgs_first_two_sweeps_pair, ()),
    K.rbgs_sweep_dot: (K.rbgs_sweep_dot_pair, (5, 7, 8)),  # color, acc, sums
    K.residual_restrict: (K.residual_restrict_pair, (12,)),  # zero_xc
    K.prolong_sweep: (K.prolong_sweep_pair, (5,)),  # color
}


class _LaunchRecorder:
    """Takes a Launcher's place while a V-cycle is enqueued and keeps its launches, in order."""

    def __init__(self):
        self.calls: list[tuple] = []

    def launch(self, kernel, shape, inputs):
        self.calls.append(("launch", kernel, shape, inputs))

    def single(self, kernel, inputs):
        self.calls.append(("single", kernel, None, inputs))

    def blocks(self, kernel, n, inputs, traffic=0.0, block_dim=256):
        self.calls.append(("blocks", kernel, (n, traffic, block_dim), inputs))


def _replay(L: Launcher, call: tuple) -> None:
    how, kernel, shape, inputs = call
    if how == "launch":
        L.launch(kernel, shape, inputs)
    elif how == "single":
        L.single(kernel, inputs)
    else:
        L.blocks(kernel, shape[0], inputs, traffic=shape[1], block_dim=shape[2])


def _same(a, b) -> bool:
    return a is b if isinstance(a, wp.array) else a == b


def paired_vcycles(L: Launcher, cycles: list[tuple["Multigrid", wp.array, wp.array]], acc: wp.array) -> None:
    """The V-cycles of two systems (z = M^-1 r each, r . z of both into acc) with their like kernels paired:
    where both cycles launch the same kernel at the same place with the same shared arguments (a colour,
    the accumulator), one ``*_pair`` launch runs both (the u and v face grids of the momentum solve have
    the same levels unless a grid is very elongated); elsewhere each launch runs alone. The two systems
    share no array, so only each cycle's own order matters, and it is kept."""
    recorded = []
    for mg, r, z in cycles:
        rec, real = _LaunchRecorder(), mg.L
        mg.L = rec
        try:
            mg.vcycle(r, z, acc)
        finally:
            mg.L = real
        recorded.append(rec.calls)
    a, b = recorded
    for k in range(max(len(a), len(b))):
        ca = a[k] if k < len(a) else None
        cb = b[k] if k < len(b) else None
        pair = None
        if ca is not None and cb is not None and ca[0] == cb[0] == "launch" and ca[1] is cb[1]:
            pair = _PAIRED_VCYCLE_KERNELS.get(ca[1])
        if pair is not None and all(_same(ca[3][i], cb[3][i]) for i in pair[1]):
            kernel, shared = pair
            per = lambda args: [v for i, v in enumerate(args) if i not in shared]  # noqa: E731
            L.pair(kernel, (ca[2], cb[2]), per(ca[3]), per(cb[3]), [ca[3][i] for i in shared])
            continue
        for call in (ca, cb):
            if call is not None:
                _replay(L, call)


def _inner_min(widths: np.ndarray) -> float:
    """The narrowest cell but for the end ones: a face axis's half cells at the walls and a coarse level's
    unmerged last cell are single cells, which the smoothing handles; a stretched grid's fine core is inside."""
    return float(widths[1:-1].min() if len(widths) > 2 else widths.min())


def dense_inverse(a: np.ndarray, null_space: bool) -> np.ndarray:
    """Inverse of a symmetric operator matrix; with ``null_space`` (the constants: all-Neumann Poisson) the
    inverse on the range, which is what a consistent right-hand side needs. Rows without a diagonal
    (no unknown) map to zero."""
    a = np.array(a, dtype=np.float64)
    empty = np.diag(a) == 0.0
    a[empty, empty] = 1.0
    if null_space:  # A + s e e^T / n is regular and agrees with A on the range (orthogonal to e = 1)
        n = a.shape[0]
        shift = float(np.mean(np.diag(a)))
        inv = np.linalg.inv(a + shift / n * np.ones((n, n)))
        inv -= np.full((n, n), 1.0 / (shift * n))  # remove the 1/s e e^T / n it adds on e
    else:
        inv = np.linalg.inv(a)
    inv[empty, :] = 0.0
    inv[:, empty] = 0.0
    return 0.5 * (inv + inv.T)  # exactly symmetric: the V-cycle must stay a symmetric preconditioner


class JacobiSolver(IterativeSolver):
    """Weighted Jacobi iterations to a relative-residual tolerance (slow: for small grids and tests)."""

    def __init__(self, launcher: Launcher, settings: SolverSettings, op: Operator2D, x, b, dtype, null_space=False,
                 check_every: int = 10):
        super().__init__(launcher, settings)
        self.op, self.x, self.b = op, x, b
        self.t = wp.zeros(op.shape, dtype=dtype, device=launcher.device)
        self.null_space = null_space
        self.check_every = max(2, check_every - check_every % 2)
        self.r = wp.zeros(op.shape, dtype=dtype, device=launcher.device)

    def _iteration(self) -> None:
        L, op = self.L, self.op
        w = self.settings.jacobi_weight
        for s in range(self.check_every):
            src, dst = (self.x, self.t) if s % 2 == 0 else (self.t, self.x)
            last = 1 if s == self.check_every - 1 else 0
            L.launch(K.jacobi_sweep, op.shape, [src, self.b, op.sx, op.sy, op.ab, w, NB, dst,
                                                self.acc, last])
        L.single(K.jacobi_check, [self.acc, self.ctl, self.settings.tol, self.settings.max_iter, self.check_every])

    def solve(self) -> None:
        L, acc = self.L, self.acc
        if self.null_space:
            self._subtract_mean(self.b, self.op.shape)
        L.single(K.clear_slots, [acc, 0, 8])
        L.launch(K.initial_residual, self.op.shape, [self.x, self.b, self.op.sx, self.op.sy, self.op.ab, NB, self.r, acc])
        L.single(K.cg_begin, [acc, self.ctl, self.settings.tol, self.settings.max_iter, 1.0, 0])
        wp.capture_while(self.loop_flag, self._iteration)
        L.single(K.cg_finish, [self.acc, self.ctl])
        if self.null_space:
            self._subtract_mean(self.x, self.op.shape)
