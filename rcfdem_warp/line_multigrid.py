"""A line-relaxation multigrid preconditioner for the pressure solve on strongly stretched grids.

Flows past bodies need a uniform core around the bodies stretched to far boundaries (the cylinder
grid of the seed paper), which gives cells of aspect ratio up to ~80 next to the core. The point
smoother of rcfdem_warp/linsolve.py's multigrid (red-black Gauss-Seidel, full coarsening) loses its
h-independence there: on the D/20 cylinder grid MGPCG needs 75 iterations to 1e-6 (6 on a uniform
grid of the same size), 47 with a stretching ratio of 1.02, and ~120 at D/40.

:class:`LineMultigrid` keeps that multigrid's levels, transfers and coarsest solve and replaces the
smoother by alternating zebra line Gauss-Seidel (kernels/line_smooth.py): x-lines (even, odd),
then y-lines (even, odd) before the coarse correction, the reverse order after it, so that the
V-cycle stays a symmetric preconditioner for CG: 5-6 iterations on those grids. It is chosen by
``SolverSettings.smoother`` ("line", or "auto" on grids with cells of aspect ratio above
``LINE_SMOOTHER_ASPECT``) in pressure.make_pressure_solver.
"""

from __future__ import annotations

import warp as wp

from rcfdem_warp.kernels import line_smooth as KLS
from rcfdem_warp.kernels import linalg as K

from .errors import ConfigError
from .grid import AxisGeometry
from .launch import NB, Launcher
from .linsolve import Multigrid

__all__ = ["LineMultigrid"]


class LineMultigrid(Multigrid):
    """Multigrid V-cycle with alternating zebra line Gauss-Seidel smoothing (see the module docstring)."""

    def __init__(self, launcher: Launcher, ax: AxisGeometry, ay: AxisGeometry, ends_x, ends_y, dtype,
                 smoothing: int = 1, line_solver: str | None = None, pcr_min: int = 48, **kw):
        super().__init__(launcher, ax, ay, ends_x, ends_y, dtype, smoothing=smoothing, **kw)
        dev = launcher.device
        # Thomas on the CPU (O(n) work per line); on GPUs parallel cyclic reduction, in one launch per
        # sweep (block) where lines fit a thread block, else one launch per reduction step (pcr) for
        # lines longer than pcr_min (log2 n parallel steps instead of a chain of n dependent ones per thread)
        longest = max(max(lv["op"].shape) for lv in self.levels)
        if line_solver is None:
            line_solver = "thomas" if dev.is_cpu else ("block" if longest <= KLS.LINE_BLOCK else "pcr")
        if line_solver == "block":
            if longest > KLS.LINE_BLOCK:
                raise ConfigError(f"solver line_solver = 'block' is not allowed for lines of {longest} cells: "
                                  f"at most {KLS.LINE_BLOCK} (use pcr or thomas)")
            if dev.is_cpu:  # Warp runs a CPU thread block as one lane unless told to emulate its lanes
                wp.config.enable_cpu_blocks = True
        self.line_solver = line_solver
        self.pcr_min = pcr_min
        for lv in self.levels:
            shape = lv["op"].shape
            if self.line_solver == "block":
                continue  # no scratch: the block kernel keeps its lines in shared memory
            lv["cs"] = wp.zeros(shape, dtype=wp.float64, device=dev)  # Thomas elimination coefficients
            lv["ds"] = wp.zeros(shape, dtype=wp.float64, device=dev)
            if self.line_solver == "pcr" and max(shape) > pcr_min:
                lv["pcr"] = [wp.zeros(shape, dtype=wp.float64, device=dev) for _ in range(8)]

    def _lines(self, k: int, x, b, order) -> None:
        lv = self.levels[k]
        op = lv["op"]
        ni, nj = op.shape
        dev = self.L.device
        for direction, color in order:
            n_lines = ((nj if direction == 0 else ni) + 1 - color) // 2
            length = ni if direction == 0 else nj
            if self.line_solver == "block":
                segment = 1 << max(0, (length - 1).bit_length())  # the power of two >= length
                steps = segment.bit_length() - 1
                per_block = KLS.LINE_BLOCK // segment
                wp.launch_tiled(KLS.pcr_block_lines, dim=(n_lines + per_block - 1) // per_block,
                                inputs=[x, b, op.sx64, op.sy64, op.ab, direction, color, segment, steps, n_lines],
                                block_dim=KLS.LINE_BLOCK, device=dev)
            elif "pcr" in lv and length > self.pcr_min:
                w = lv["pcr"]
                src, dst = w[:4], w[4:]
                wp.launch(KLS.pcr_setup, dim=(length, n_lines), inputs=[x, b, op.sx64, op.sy64, op.ab, direction, color, *src],
                          device=dev)
                stride = 1
                while stride < length:
                    wp.launch(KLS.pcr_step, dim=(length, n_lines), inputs=[direction, color, stride, ni, nj, *src, *dst],
                              device=dev)
                    src, dst = dst, src
                    stride *= 2
                wp.launch(KLS.pcr_finish, dim=(length, n_lines), inputs=[direction, color, src[1], src[3], x], device=dev)
            elif direction == 0:
                wp.launch(KLS.line_gs_x, dim=n_lines, inputs=[x, b, op.sx64, op.sy64, op.ab, color, lv["cs"], lv["ds"]],
                          device=dev)
            else:
                wp.launch(KLS.line_gs_y, dim=n_lines, inputs=[x, b, op.sx64, op.sy64, op.ab, color, lv["cs"], lv["ds"]],
                          device=dev)

    PRE = ((0, 0), (0, 1), (1, 0), (1, 1))
    POST = ((1, 1), (1, 0), (0, 1), (0, 0))

    zero_coarse_guess = True  # the line sweeps read their neighbour lines: the coarse x starts at zero

    def pre_smooth(self, k: int, x, b) -> None:
        if k == 0:  # the coarser levels' x are zeroed by the restriction (Multigrid.zero_coarse_guess)
            self.L.launch(K.fill2d, self.levels[k]["op"].shape, [x, 0.0, NB])
        for _ in range(self.smoothing):
            self._lines(k, x, b, self.PRE)

    def correct_and_smooth(self, k: int, xc, x, b, acc, sums: bool) -> None:
        lv = self.levels[k]
        op = lv["op"]
        self.L.launch(K.prolong_add, op.shape, [xc, *lv["prolong"], NB, x])
        for _ in range(self.smoothing):
            self._lines(k, x, b, self.POST)
        if acc is not None:
            self.reduce(b, x, acc, sums)
