"""The DEM's spatial hash (device code): body centroids binned into square cells of a fixed capacity.

Warp's ``HashGrid`` sorts its points and then uploads its descriptor from host memory; CUDA does not
allow that copy inside a conditional graph body, where the adaptive DEM pass (``wp.capture_while``)
rebuilds the broad phase every step. This hash is two kernels (clear the counts, bin the bodies with an
atomic slot per body) and nothing else, so it is capturable anywhere.

Cell ``(ix mod dim_x, iy mod dim_y)`` holds up to ``cap`` bodies, ``ix = floor(x / cell)``: far cells
share a bucket (their bodies are candidates that the distance test rejects), and on a periodic axis
whose period is a whole number of cells a query near one side sees the bodies near the other. A body
that finds its cell full raises ``flags[3]`` (``DemSolver.check`` names the setting). A query visits
the cells that the disk of radius r around a point touches, each bucket once.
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
