"""The exact pressure and momentum solves by fast diagonalization (Lynch, Rice & Thomas 1964), for any
tensor-product grid.

The finite-volume operator of a tensor grid, uniform or stretched, is ``beta Wx (x) Wy + alpha (Ax (x) Wy +
Wx (x) Ay)`` (the 1D operators of rcfdem_warp/stencil.py and the cell extents ``W``): the 1D generalized
eigenvectors of one axis (``Ax s = lambda Wx s``) turn it into one tridiagonal system per mode along the
other axis. Three forms, chosen per system (linsolve.lines_form; FastDiagonalizationSolver.forms):

* **a uniform axis** whose eigenvectors are sines or cosines (rcfdem_warp/trig_transform.py: Neumann or
  Dirichlet ends, cell or face unknowns) is transformed by an FFT, ``O(n log n)`` per line, and the lines
  of the other axis (any spacing, any non-periodic ends) are solved by the Thomas algorithm: a solve costs
  a few FFT passes over the grid, like a few multigrid sweeps, whatever its size;
* **y's dense basis** (no trig family: both axes stretched, or y periodic) with the same lines along x: two
  dense products along y (kernels/fast_diagonalization.py forward_y44, back_y44), ``2 nx ny^2`` multiply-adds;
* **dense**: both axes in their dense eigenbases, computed once on the host in float64, four products,
  ``2 nx ny (nx + ny)`` multiply-adds in four wide launches (the form of a periodic x).

Neither iterates nor has a tolerance, nor depends on the cell aspect ratio that makes the multigrid need
line smoothing on stretched grids. An all-Neumann operator is treated as CGSolver treats it: b made
mean-free, the constant mode skipped, x made mean-free.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from rcfdem_warp.kernels import fast_diagonalization as KD
from rcfdem_warp.kernels import linalg as K
from rcfdem_warp.kernels import trig_transform as KT

from .launch import NB, Launcher
from .linsolve import BB, RR, IterativeSolver, Operator2D, SolverSettings, SolveStats, lines_form
from .stencil import AxisStencil
from .trig_transform import AxisTransform, family_basis, transformed_axis

__all__ = ["FastDiagonalizationSolver", "eigenbasis"]


def eigenbasis(st: AxisStencil) -> tuple[np.ndarray, np.ndarray]:
    """(lam, S) with ``A S = W S diag(lam)`` and ``S^T W S = I`` for the 1D operator A and extents W of ``st``;
    lam ascending."""
    a = st.matrix()
    r = 1.0 / np.sqrt(st.w)
    m = r[:, None] * a * r[None, :]
    lam, q = np.linalg.eigh(0.5 * (m + m.T))
    return lam, r[:, None] * q


class _DenseY:
    """``S^T`` and ``S`` along y from the axis's dense eigenbasis (kernels/fast_diagonalization.py forward_y44,
    back_y44: blocks of 4 x 4 entries per thread, 1.9x faster on the CPU than four rows per thread; the axis
    without a trig family of a system solved by lines along x)."""

    def __init__(self, s: np.ndarray, shape, device):
        self.s = wp.array(s, dtype=wp.float64, device=device)
        self.st = wp.array(np.ascontiguousarray(s.T), dtype=wp.float64, device=device)
        self.dim, self.device = ((shape[0] + 3) // 4, (shape[1] + 3) // 4), device

    def forward(self, b: wp.array, t: wp.array) -> None:
        wp.launch(KD.forward_y44, dim=self.dim, inputs=[b, self.s, t], device=self.device)

    def back(self, c: wp.array, x: wp.array) -> None:
        wp.launch(KD.back_y44, dim=self.dim, inputs=[c, self.st, x], device=self.device)


class _TransformLines:
    """One system solved by a transform along one axis, into its 1D eigenbasis, and tridiagonal solves along the
    other: the FFT of a trig family (``fam``), or the dense basis of y (``fam`` None; lines along x)."""

    def __init__(self, op: Operator2D, x: wp.array, b: wp.array, axis: int, fam, null_space: bool, device):
        self.op, self.x, self.b = op, x, b
        st = op.host_y if axis == 1 else op.host_x
        if fam is None:
            assert axis == 1, "the dense transform is along y"
            lam, s = eigenbasis(st)
            self.transform = _DenseY(s, op.shape, device)
        else:
            lam, d = family_basis(st, fam)
            self.transform = AxisTransform(fam, d, axis, op.shape[1 - axis], device)
        self.null_mode = -1
        if null_space:  # the constants: the transformed axis's mode 0, whose eigenvalue is 0 to round-off
            assert abs(lam[0]) <= 1e-9 * abs(lam).max(), "an all-Neumann axis's first mode is its constant"
            lam[0] = 0.0
            self.null_mode = 0
        # The null line's kernel makes its right-hand side and solution mean-free; that is b's and x's mean
        # where the transformed axis is uniform (its other modes sum to 0). A stretched one needs the launches.
        self.remove_means = null_space and not st.uniform
        self.lam = wp.array(lam, dtype=wp.float64, device=device)
        self.lines_axis = 1 - axis
        self.lines = op.sx64 if axis == 1 else op.sy64
        self.t = wp.zeros(op.shape, dtype=wp.float64, device=device)  # the modes' right-hand sides, then solutions
        self.cprime = wp.zeros(op.shape, dtype=wp.float64, device=device)
        self.r = wp.zeros(op.shape, dtype=x.dtype, device=device)  # the residual, for stats() only

    def solve(self, solver: IterativeSolver) -> None:
        shape = self.op.shape
        if self.remove_means:
            solver._subtract_mean(self.b, shape)
        self.transform.forward(self.b, self.t)
        wp.launch(KT.tridiagonal_modes, dim=self.lam.shape[0], device=solver.L.device, block_dim=solver.lines_block,
                  inputs=[self.t, self.lines_axis, self.lines, self.lam, self.op.ab, self.null_mode, self.cprime, self.t])
        self.transform.back(self.t, self.x)
        if self.remove_means:
            solver._subtract_mean(self.x, shape)


class _Basis:
    """One system's operator, unknowns, right-hand side and the device copies of its 1D bases."""

    def __init__(self, op: Operator2D, x: wp.array, b: wp.array, dtype, null_space: bool, device):
        self.op, self.x, self.b = op, x, b
        lam_x, sx = eigenbasis(op.host_x)
        lam_y, sy = eigenbasis(op.host_y)
        self.null_mode = (-1, -1)
        if null_space:  # the constants: the lowest mode of each axis, whose eigenvalue is 0 to round-off
            lam_x[0] = lam_y[0] = 0.0
            self.null_mode = (0, 0)
        # With uniform extents the skipped constant mode is orthogonal to the others in the plain inner
        # product too: skipping it removes the mean of b and leaves x mean-free, as CG's projections do, so
        # the two mean launches of each are needed only on stretched axes
        self.remove_means = null_space and not (op.host_x.uniform and op.host_y.uniform)
        f64 = wp.float64
        self.lam_x, self.lam_y = wp.array(lam_x, dtype=f64, device=device), wp.array(lam_y, dtype=f64, device=device)
        self.sx = wp.array(sx, dtype=f64, device=device)
        self.sxt = wp.array(np.ascontiguousarray(sx.T), dtype=f64, device=device)
        self.sy = wp.array(sy, dtype=f64, device=device)
        self.syt = wp.array(np.ascontiguousarray(sy.T), dtype=f64, device=device)
        self.t = wp.zeros(op.shape, dtype=f64, device=device)
        self.c = wp.zeros(op.shape, dtype=f64, device=device)
        self.r = wp.zeros(op.shape, dtype=dtype, device=device)  # the residual, for stats() only

    def solve(self, solver: "FastDiagonalizationSolver") -> None:
        dev, shape = solver.L.device, self.op.shape
        four = solver.rows_per_thread == 4
        fx, fy, bx, by = ((KD.forward_x4, KD.forward_y_scale4, KD.back_x4, KD.back_y4) if four else
                          (KD.forward_x, KD.forward_y_scale, KD.back_x, KD.back_y))
        dim = ((shape[0] + 3) // 4, shape[1]) if four else shape
        if self.remove_means:
            solver._subtract_mean(self.b, shape)
        wp.launch(fx, dim=dim, inputs=[self.b, self.sxt, self.t], device=dev)
        wp.launch(fy, dim=dim, inputs=[self.t, self.sy, self.lam_x, self.lam_y, self.op.ab, *self.null_mode, self.c],
                  device=dev)
        wp.launch(bx, dim=dim, inputs=[self.c, self.sx, self.t], device=dev)
        wp.launch(by, dim=dim, inputs=[self.t, self.syt, self.x], device=dev)
        if self.remove_means:
            solver._subtract_mean(self.x, shape)


class FastDiagonalizationSolver(IterativeSolver):
    """``op_k x_k = b_k`` for each block (the pressure, or the u and v momentum components) solved exactly,
    to round-off, by fast diagonalization, with the IterativeSolver interface: ``solve()`` enqueues the
    solve (no host read: it can sit in a captured graph), ``stats()`` reports one iteration and the
    relative residual of the last solve over all blocks, computed when asked. ``null_space``: a single
    all-Neumann Poisson block (see the module docstring)."""

    rows_per_thread = 4
    """Rows of each dense-form product's result per thread: 4 (kernels/fast_diagonalization.py ``*4``: each entry
    that neighbouring threads read side by side serves four rows) or 1 (a thread per entry; for comparison).
    The lines form's products along y always take four."""
    lines_block = 32
    """Threads per block of the tridiagonal lines (kernels/trig_transform.py tridiagonal_modes) on CUDA: a
    thread per line gives only ~n threads, which small blocks spread over more of the device's SMs."""
    forms = "auto"
    """The form of each system's solve: auto (linsolve.lines_form: the FFT form, else y's dense basis with lines
    along x, else, on a periodic x, the dense form; on an H100 as fast as the dense form or faster,
    docs/benchmarks.md); for comparison, dense (four products, every system) or fft (the FFT form where a
    system has it, else the dense form)."""

    def __init__(self, launcher: Launcher, settings: SolverSettings,
                 blocks: list[tuple[Operator2D, wp.array, wp.array]], dtype, null_space: bool = False):
        super().__init__(launcher, settings)
        if null_space and len(blocks) != 1:
            raise ValueError("null-space handling is for single-block systems")
        self.null_space = null_space
        dev = launcher.device
        systems = [(op.host_x, op.host_y) for op, _, _ in blocks]
        forms = {"auto": lambda: [lines_form(sx, sy) for sx, sy in systems], "dense": lambda: [None] * len(systems),
                 "fft": lambda: [transformed_axis(sx, sy) for sx, sy in systems]}[self.forms]()
        self.blocks = [_Basis(op, x, b, dtype, null_space, dev) if form is None else
                       _TransformLines(op, x, b, *form, null_space, dev) for (op, x, b), form in zip(blocks, forms)]

    def solve(self) -> None:
        """Enqueue the solve (x's value on entry is not used)."""
        for bk in self.blocks:
            bk.solve(self)

    def stats(self) -> SolveStats:
        """One iteration; the relative residual ||b - A x|| / ||b|| of the last solve (a host read)."""
        self.L.single(K.clear_slots, [self.acc, 0, 5])
        for bk in self.blocks:
            op = bk.op
            self.L.launch(K.initial_residual, op.shape, [bk.x, bk.b, op.sx, op.sy, op.ab, NB, bk.r, self.acc])
        acc = self.acc.numpy()
        res = float(np.sqrt(acc[RR] / acc[BB])) if acc[BB] > 0 else 0.0
        return SolveStats(iterations=1, residual=res, converged=bool(np.isfinite(res)), failed_solves=0,
                          max_iterations=1, total_iterations=0)
