"""Ghost-layer filling for the MAC fields (layout in rcfdem_warp/grid.py).

Side order: 0 left, 1 right, 2 bottom, 3 top. Velocity codes (rcfdem_warp/boundary.py):
0 Dirichlet (walls, inlets: normal value from ``un_*``, tangential from ``ut_*``), 1 free slip,
2 outflow (normal face value set by the outflow update and the projection; ghosts zero-gradient),
3 periodic. Pressure codes: 0 Neumann, 1 Dirichlet (p = 0 on the boundary face), 2 periodic.

Tangential velocity behind a no-slip (or moving) wall: quadratic extrapolation (see ``wall_ghost``).
Velocity: fill the y-sides first, then the x-sides over all rows (ghost rows included), so corners are
consistent; each kernel thread handles one row (x-sides) or one column (y-sides). Scalars: both in one
launch, with the same result (``fill_scalar_ghosts``).
"""

from typing import Any

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward-only kernels: half the compile time

G = wp.constant(2)  # ghost layers (rcfdem_warp.grid.GHOST)

DIRICHLET = wp.constant(0)
SLIP = wp.constant(1)
OUTFLOW = wp.constant(2)
PERIODIC = wp.constant(3)

P_NEUMANN = wp.constant(0)
P_DIRICHLET = wp.constant(1)
P_PERIODIC = wp.constant(2)


@wp.func
def wall_ghost(uw: wp.float64, q0: wp.float64, q1: wp.float64, k: int):
    """Tangential velocity in ghost cell k (1 or 2) behind a wall moving at uw: the quadratic through the
    wall value and the first two cell values (exact for linear and parabolic profiles, so Couette and
    Poiseuille flows are reproduced to round-off; the mirror ghost 2 uw - q0 would offset a parabola by
    a constant of order h^2)."""
    if k == 1:
        return (wp.float64(8.0) * uw - wp.float64(6.0) * q0 + q1) / wp.float64(3.0)
    return wp.float64(8.0) * uw - wp.float64(9.0) * q0 + wp.float64(2.0) * q1


@wp.kernel
def fill_velocity_x_sides(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    codes: wp.array(dtype=wp.int32),
    un_left: wp.array(dtype=wp.float64),
    un_right: wp.array(dtype=wp.float64),
    ut_left: wp.array(dtype=wp.float64),
    ut_right: wp.array(dtype=wp.float64),
    nx: int,
):
    J = wp.tid()
    lo = G
    hi = G + nx  # face index of the right boundary for u; first right ghost cell for v is hi
    cl = codes[0]
    cr = codes[1]
    if J < u.shape[1]:
        # normal component u on x-faces
        if cl == DIRICHLET:
            u[lo, J] = u.dtype(un_left[J])
        elif cl == SLIP:
            u[lo, J] = u.dtype(0.0)
        if cr == DIRICHLET:
            u[hi, J] = u.dtype(un_right[J])
        elif cr == SLIP:
            u[hi, J] = u.dtype(0.0)
        if cl == PERIODIC:
            u[hi, J] = u[lo, J]
        for k in range(1, G + 1):
            if cl == PERIODIC:
                u[lo - k, J] = u[hi - k, J]
                u[hi + k, J] = u[lo + k, J]
            else:
                if cl == OUTFLOW:
                    u[lo - k, J] = u[lo, J]
                else:
                    u[lo - k, J] = u.dtype(2.0) * u[lo, J] - u[lo + k, J]
                if cr == OUTFLOW:
                    u[hi + k, J] = u[hi, J]
                else:
                    u[hi + k, J] = u.dtype(2.0) * u[hi, J] - u[hi - k, J]
    if J < v.shape[1]:
        # tangential component v in the ghost columns
        for k in range(1, G + 1):
            if cl == PERIODIC:
                v[lo - k, J] = v[hi - k, J]
                v[hi - 1 + k, J] = v[lo + k - 1, J]
            else:
                if cl == DIRICHLET:
                    v[lo - k, J] = v.dtype(wall_ghost(ut_left[J], wp.float64(v[lo, J]), wp.float64(v[lo + 1, J]), k))
                else:
                    v[lo - k, J] = v[lo + k - 1, J]
                if cr == DIRICHLET:
                    v[hi - 1 + k, J] = v.dtype(wall_ghost(ut_right[J], wp.float64(v[hi - 1, J]), wp.float64(v[hi - 2, J]), k))
                else:
                    v[hi - 1 + k, J] = v[hi - k, J]


@wp.kernel
def fill_velocity_y_sides(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    codes: wp.array(dtype=wp.int32),
    un_bottom: wp.array(dtype=wp.float64),
    un_top: wp.array(dtype=wp.float64),
    ut_bottom: wp.array(dtype=wp.float64),
    ut_top: wp.array(dtype=wp.float64),
    ny: int,
):
    I = wp.tid()
    lo = G
    hi = G + ny
    cb = codes[2]
    ct = codes[3]
    if I < v.shape[0]:
        if cb == DIRICHLET:
            v[I, lo] = v.dtype(un_bottom[I])
        elif cb == SLIP:
            v[I, lo] = v.dtype(0.0)
        if ct == DIRICHLET:
            v[I, hi] = v.dtype(un_top[I])
        elif ct == SLIP:
            v[I, hi] = v.dtype(0.0)
        if cb == PERIODIC:
            v[I, hi] = v[I, lo]
        for k in range(1, G + 1):
            if cb == PERIODIC:
                v[I, lo - k] = v[I, hi - k]
                v[I, hi + k] = v[I, lo + k]
            else:
                if cb == OUTFLOW:
                    v[I, lo - k] = v[I, lo]
                else:
                    v[I, lo - k] = v.dtype(2.0) * v[I, lo] - v[I, lo + k]
                if ct == OUTFLOW:
                    v[I, hi + k] = v[I, hi]
                else:
                    v[I, hi + k] = v.dtype(2.0) * v[I, hi] - v[I, hi - k]
    if I < u.shape[0]:
        for k in range(1, G + 1):
            if cb == PERIODIC:
                u[I, lo - k] = u[I, hi - k]
                u[I, hi - 1 + k] = u[I, lo + k - 1]
            else:
                if cb == DIRICHLET:
                    u[I, lo - k] = u.dtype(wall_ghost(ut_bottom[I], wp.float64(u[I, lo]), wp.float64(u[I, lo + 1]), k))
                else:
                    u[I, lo - k] = u[I, lo + k - 1]
                if ct == DIRICHLET:
                    u[I, hi - 1 + k] = u.dtype(wall_ghost(ut_top[I], wp.float64(u[I, hi - 1]), wp.float64(u[I, hi - 2]), k))
                else:
                    u[I, hi - 1 + k] = u[I, hi - k]


@wp.func
def scalar_y_ghost(p: wp.array2d(dtype=Any), pcodes: wp.array(dtype=wp.int32), ny: int, col: int, row: int):
    """The value of ghost row ``row`` of column ``col`` behind the bottom or top side, from the column's cells."""
    lo = G
    hi = G + ny
    cb = pcodes[2]
    ct = pcodes[3]
    if row < lo:
        k = lo - row
        if cb == P_PERIODIC:
            return p[col, hi - k]
        if cb == P_DIRICHLET:
            return -p[col, lo + k - 1]
        return p[col, lo + k - 1]
    k = row - hi + 1
    if cb == P_PERIODIC:
        return p[col, lo + k - 1]
    if ct == P_DIRICHLET:
        return -p[col, hi - k]
    return p[col, hi - k]


@wp.func
def scalar_cell_or_y_ghost(p: wp.array2d(dtype=Any), pcodes: wp.array(dtype=wp.int32), ny: int, col: int, row: int):
    """p[col, row] once the bottom and top ghosts are filled, without reading a ghost row (another thread
    writes it)."""
    if row >= G and row < G + ny:
        return p[col, row]
    return scalar_y_ghost(p, pcodes, ny, col, row)


@wp.func
def scalar_x_ghost(p: wp.array2d(dtype=Any), pcodes: wp.array(dtype=wp.int32), nx: int, ny: int, col: int, row: int):
    """The value of ghost column ``col`` of row ``row`` (ghost rows included) behind the left or right side,
    from the row's cells once the bottom and top ghosts are filled (scalar_cell_or_y_ghost)."""
    lo = G
    hi = G + nx
    cl = pcodes[0]
    cr = pcodes[1]
    if col < lo:
        k = lo - col
        if cl == P_PERIODIC:
            return scalar_cell_or_y_ghost(p, pcodes, ny, hi - k, row)
        if cl == P_DIRICHLET:
            return -scalar_cell_or_y_ghost(p, pcodes, ny, lo + k - 1, row)
        return scalar_cell_or_y_ghost(p, pcodes, ny, lo + k - 1, row)
    k = col - hi + 1
    if cl == P_PERIODIC:
        return scalar_cell_or_y_ghost(p, pcodes, ny, lo + k - 1, row)
    if cr == P_DIRICHLET:
        return -scalar_cell_or_y_ghost(p, pcodes, ny, hi - k, row)
    return scalar_cell_or_y_ghost(p, pcodes, ny, hi - k, row)


@wp.kernel
def fill_scalar_ghosts(p: wp.array2d(dtype=Any), pcodes: wp.array(dtype=wp.int32), nx: int, ny: int):
    """Cell-centred scalar ghosts in one launch: thread t fills the bottom and top ghosts of cell column t
    and the left and right ghosts of row t (ghost rows included: the corners). A corner is the left/right
    rule applied to the bottom/top rule's value, which the row's thread computes from the cells itself, so
    the result is that of filling the y-sides over every column and then the x-sides over every row."""
    t = wp.tid()
    if t >= G and t < G + nx:
        for k in range(1, G + 1):
            p[t, G - k] = scalar_y_ghost(p, pcodes, ny, t, G - k)
            p[t, G + ny - 1 + k] = scalar_y_ghost(p, pcodes, ny, t, G + ny - 1 + k)
    if t < p.shape[1]:
        for k in range(1, G + 1):
            p[G - k, t] = scalar_x_ghost(p, pcodes, nx, ny, G - k, t)
            p[G + nx - 1 + k, t] = scalar_x_ghost(p, pcodes, nx, ny, G + nx - 1 + k, t)


from ._generic import register_float_overloads  # noqa: E402

register_float_overloads(globals())
