"""The DEM's spatial hash (device code): body centroids binned into square cells of a fixed capacity.

Warp's ``HashGrid`` sorts its points and then uploads its descriptor from host memory; CUDA does not
allow that copy inside a conditional graph body, where the adaptive DEM pass (``wp.capture_while``)
rebuilds the broad phase every step. This hash is two kernels (clear the counts, bin the bodies with an
atomic slot per body) and nothing else, so it is capturable anywhere.

Cell ``(ix mod dim_x, iy mod dim_y)`` holds up to ``cap`` bodies, ``ix = floor(x / cell)``: far cells
share a bucket (their bodies are candidates that the distance test rejects), and on a periodic axis
whose period is a whole number of cells a query near one side sees the bodies near the other. A body
that finds its cell full raises ``flags[3]`` (``DemSolver.check`` names the setting). A query visits
the cells that the disk of radius r around a point touches, each bucket once::

    win = cell_window(grid, x, r)
    for w in range(win.count):
        c = window_cell(grid, win, w)
        for k in range(cell_fill(grid, c)):
            j = grid.bodies[c * grid.cap + k]   # a candidate (the caller tests the distance)
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.struct
class CellGrid:
    active: int  # 0: no hash, every pair is tested
    inv_cell: wp.float64
    dim_x: int
    dim_y: int
    cap: int
    count: wp.array(dtype=wp.int32)  # bodies binned per cell (may exceed cap: then flagged)
    bodies: wp.array(dtype=wp.int32)  # cell c's bodies in [c * cap, c * cap + min(count, cap))


@wp.func
def wrap(i: int, dim: int) -> int:
    return ((i % dim) + dim) % dim


@wp.func
def cell_span(x: wp.float64, r: wp.float64, inv_cell: wp.float64, dim: int) -> wp.vec2i:
    """(first cell index, number of cells) that [x - r, x + r] touches along one axis, at most dim."""
    lo = int(wp.floor((x - r) * inv_cell))
    hi = int(wp.floor((x + r) * inv_cell))
    return wp.vec2i(lo, wp.min(hi - lo + 1, dim))


@wp.struct
class CellWindow:
    """The cells a query visits: n_x x n_y from (lo_x, lo_y), unwrapped indices."""

    lo_x: int
    lo_y: int
    n_x: int
    n_y: int
    count: int


@wp.func
def cell_window(g: CellGrid, p: wp.vec2d, r: wp.float64) -> CellWindow:
    sx = cell_span(p[0], r, g.inv_cell, g.dim_x)
    sy = cell_span(p[1], r, g.inv_cell, g.dim_y)
    w = CellWindow()
    w.lo_x = sx[0]
    w.n_x = sx[1]
    w.lo_y = sy[0]
    w.n_y = sy[1]
    w.count = sx[1] * sy[1]
    return w


@wp.func
def window_cell(g: CellGrid, w: CellWindow, k: int) -> int:
    """The bucket of the window's k-th cell (x outer, y inner)."""
    return wrap(w.lo_y + k % w.n_y, g.dim_y) * g.dim_x + wrap(w.lo_x + k // w.n_y, g.dim_x)


@wp.func
def cell_fill(g: CellGrid, c: int) -> int:
    """Bodies listed in bucket c (a full bucket's overflow is flagged when binning)."""
    return wp.min(g.count[c], g.cap)


@wp.func
def cell_of(x: wp.vec2d, g: CellGrid) -> int:
    return wrap(int(wp.floor(x[1] * g.inv_cell)), g.dim_y) * g.dim_x + wrap(int(wp.floor(x[0] * g.inv_cell)), g.dim_x)


@wp.kernel
def cells_clear(count: wp.array(dtype=wp.int32)):
    count[wp.tid()] = 0


@wp.kernel
def cells_bin(n_bodies: int, x: wp.array(dtype=wp.vec2d), g: CellGrid, flags: wp.array(dtype=wp.int32)):
    i = wp.tid()
    if i < n_bodies:
        c = cell_of(x[i], g)
        k = wp.atomic_add(g.count, c, 1)
        if k < g.cap:
            g.bodies[c * g.cap + k] = i
        else:
            wp.atomic_max(flags, 3, k + 1)
