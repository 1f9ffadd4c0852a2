"""Launch helpers: the "rows" layout of grid kernels (see kernels/linalg.py) on CPU and CUDA."""

from __future__ import annotations

import itertools
import math

import warp as wp

NB = object()  # placeholder for the number of threads per row (kernels/linalg.py row_range)


def _f64(a):
    """Scalar float arguments of the project's kernels are float64 (a bare Python float would be float32)."""
    return wp.float64(a) if isinstance(a, float) else a


# Compulsory memory traffic of each row kernel, in arrays of its launch shape read or written once
# (stencil neighbours come from cache). Used by the benchmarks to report achieved bandwidth.
TRAFFIC = {
    "apply_operator": 2, "residual": 3, "dot": 2, "total": 1, "subtract_mean": 2, "cg_step": 6, "cg_step_jacobi": 7,
    "jacobi_precondition": 2, "cg_direction": 3, "copy2d": 2, "fill2d": 1, "jacobi_sweep": 3,
    "rbgs_sweep": 2,  # one colour: all of x (neighbours), half of b, half of x written
    "rbgs_first_sweep": 1.5,  # half of b read, x written
    "restrict_residual": 5,  # launched on the coarse shape: 4 fine values read, 1 written
    "prolong_add": 2.25,  # fine x read and written, a quarter-size coarse array read
    "momentum_rhs": 6, "weight_rhs": 4, "add_increment": 3, "apply_implicit_increment": 5,
    "divergence_rhs": 3,
    "initial_residual": 3,  # x, b read (b again from cache for |b|^2), r written
    "rbgs_first_two_sweeps": 2,  # b read, x written
    "rbgs_sweep_dot": 2.5,  # rbgs_sweep and the other half of b for r.z
    "residual_restrict": 10,  # on the coarse shape: 4 fine x and 4 fine b read, the coarse b and x written
    "prolong_sweep": 1.75,  # x read, half of it written, half of b, a quarter-size coarse array
    "cg_first_direction_mean_free": 2,
    "project_u": 3, "project_v": 3, "update_pressure": 4,
}


def loop_flag(ctl: wp.array) -> wp.array:
    """ctl[0] as a one-element view, the condition of a ``wp.capture_while`` loop. Outside a graph,
    Warp's CUDA path copies the whole condition array into a one-int host buffer, so passing a longer
    control array fails on CUDA only (seen on the first H100 run)."""
    return ctl[:1]


def _itemsize(args) -> int:
    for a in args:
        if isinstance(a, wp.array):
            return wp.types.type_size_in_bytes(a.dtype)
    return 4


def block_threads_per_row(ni: int, nj: int, threads: int) -> int:
    """The row layout inside one block of ``threads`` threads on CUDA: the threads spread over the ni rows,
    at most one per column."""
    return max(1, min(nj, math.ceil(threads / ni)))


class Launcher:
    """Launches row-layout kernels on one device.

    On the CPU one thread handles a whole row (Warp's CPU backend pays per thread); on CUDA a
    thread handles about ``chunk`` interleaved columns of its row and blocks of ``block_dim`` threads
    combine reductions.
    """

    def __init__(self, device, chunk: int | None = None, block_dim: int | None = None):
        self.device = wp.get_device(device)
        self.is_cpu = self.device.is_cpu
        self.block_dim = block_dim or (1 if self.is_cpu else 256)
        self.chunk = chunk  # None: auto_chunk of each launch's size
        self.traffic: float | None = None  # bytes counted while not None (benchmarks)

    @staticmethod
    def auto_chunk(cells: int) -> int:
        """Columns per CUDA thread: one below 2^20 cells, two from 2^20, four from 2^21, eight from 2^22
        (fewer, longer threads: fewer blocks each add their partial sums to a reduction's one address).
        Measured on an H100 (bench_fluid --layouts, docs/benchmarks.md): the 2048² step takes 32.6 ms
        with 1 column per thread, 22.5 ms with 8; 512² the same with 1 and 4, slower with 8."""
        c = 1
        while c < 8 and cells >= (c * 2) << 19:
            c *= 2
        return c

    def rows(self, ni: int, nj: int) -> tuple[int, int]:
        """Launch size and threads per row (nb) of the row layout for an ni x nj array."""
        if self.is_cpu:
            return ni, 1
        chunk = self.chunk or self.auto_chunk(ni * nj)
        nb = max(1, math.ceil(nj / chunk))
        n = ni * nb
        dim = math.ceil(n / self.block_dim) * self.block_dim
        return dim, nb

    def block_rows(self, ni: int, nj: int, threads: int) -> int:
        """Threads per row (nb) of the row layout inside one block of ``threads`` threads for an ni x nj
        array: block_threads_per_row on CUDA, 1 on the CPU (the block is one thread)."""
        return 1 if self.is_cpu else block_threads_per_row(ni, nj, threads)

    def launch(self, kernel, shape: tuple[int, int], inputs: list) -> None:
        dim, nb = self.rows(shape[0], shape[1])
        args = [nb if a is NB else _f64(a) for a in inputs]
        if self.traffic is not None:
            self.traffic += TRAFFIC.get(kernel.key, 0) * shape[0] * shape[1] * _itemsize(args)
        wp.launch(kernel, dim=dim, inputs=args, device=self.device, block_dim=self.block_dim)

    def pair(self, kernel, shapes: tuple[tuple[int, int], tuple[int, int]], inputs0: list, inputs1: list,
             shared: list) -> None:
        """A ``*_pair`` kernel (kernels/linalg.py): one launch over two arrays of different shapes, the
        first block's threads, then the second's. Its arguments: ``inputs0`` (NB: the first block's
        threads per row), ``inputs1``, the first block's thread count, ``shared``."""
        self.group(kernel, shapes, [inputs0, inputs1], shared)

    def group(self, kernel, shapes: list[tuple[int, int]], inputs: list[list], shared: list,
              traffic_names: list[str] | None = None) -> None:
        """One launch over k arrays of different shapes (``pair`` is k = 2): block b's threads follow block
        b - 1's. The kernel's arguments: each block's ``inputs`` (NB: that block's threads per row), the
        k - 1 thread counts where blocks 1..k-1 start, ``shared``. ``traffic_names``: the TRAFFIC entry of each
        block (default: the kernel's name without ``_pair``)."""
        nbs = [self.rows(ni, nj)[1] for ni, nj in shapes]
        ends = list(itertools.accumulate(ni * nb for (ni, _), nb in zip(shapes, nbs)))  # block b: [ends[b-1], ends[b])
        dim = ends[-1] if self.is_cpu else math.ceil(ends[-1] / self.block_dim) * self.block_dim
        args = [nb if a is NB else _f64(a) for ins, nb in zip(inputs, nbs) for a in ins] + ends[:-1] + [
            _f64(a) for a in shared]
        if self.traffic is not None:
            names = traffic_names or [kernel.key.removesuffix("_pair")] * len(shapes)
            self.traffic += sum(TRAFFIC.get(n, 0) * ni * nj for n, (ni, nj) in zip(names, shapes)) * _itemsize(args)
        wp.launch(kernel, dim=dim, inputs=args, device=self.device, block_dim=self.block_dim)

    def blocks(self, kernel, n: int, inputs: list, traffic: float = 0.0, block_dim: int = 256) -> None:
        """n thread blocks of a tiled kernel (blocks of ``block_dim`` threads on CUDA, one thread on the
        CPU); ``traffic``: its compulsory traffic in array elements."""
        if self.traffic is not None:
            self.traffic += traffic * _itemsize(inputs)
        wp.launch_tiled(kernel, dim=n, inputs=[_f64(a) for a in inputs], device=self.device,
                        block_dim=1 if self.is_cpu else block_dim)

    def single(self, kernel, inputs: list) -> None:
        """A one-thread control kernel."""
        wp.launch(kernel, dim=1, inputs=[_f64(a) for a in inputs], device=self.device)
