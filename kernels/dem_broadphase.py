"""DEM broad phase (device code): candidate pairs from the spatial hash of body centroids
(``dem_cells.CellGrid``), or from all pairs when there are few bodies.

Body i keeps, in its row of ``max_pairs`` slots, the partners j > i whose bounding circles come
within ``skin`` of each other, sorted by j (so the list, and the force summation order on the CPU,
does not depend on the hash's binning order). The tangential history of a pair that stays a
candidate is carried from the old row to the new one by a merge of the two sorted rows; a pair
that left the list loses its history. Pairs of two bodies that cannot move (fixed, prescribed)
are never listed.
"""

import warp as wp

from .dem_cells import CellGrid, cell_fill, cell_window, window_cell
from .dem_geometry import min_image


@wp.func
def _is_candidate(i: int, j: int, xi: wp.vec2d, ri: wp.float64, static_i: bool, skin: wp.float64,
                  bound_radius: wp.array(dtype=wp.float64), inv_mass: wp.array(dtype=wp.float64),
                  x: wp.array(dtype=wp.vec2d), period: wp.vec2d) -> bool:
    """Whether j > i belongs in row i: not both static, bounding circles within skin."""
    out = bool(False)
    if j > i:
        if not (static_i and inv_mass[j] == wp.float64(0.0)):
            dd = min_image(x[j] - xi, period)
            reach = ri + bound_radius[j] + skin
            out = wp.dot(dd, dd) < reach * reach
    return out


@wp.func
def _add_candidate(i: int, j: int, xi: wp.vec2d, ri: wp.float64, static_i: bool, base: int, cnt: int, max_pairs: int,
                   skin: wp.float64, bound_radius: wp.array(dtype=wp.float64), inv_mass: wp.array(dtype=wp.float64),
                   x: wp.array(dtype=wp.vec2d), pair_new: wp.array(dtype=wp.int32), period: wp.vec2d) -> int:
    """Insert j > i into row i (kept sorted by j) if the bounding circles come within skin; the new count."""
    if _is_candidate(i, j, xi, ri, static_i, skin, bound_radius, inv_mass, x, period):
        if cnt < max_pairs:
            # insertion sort (no short-circuit in Warp's 'and': test pos first)
            pos = cnt
            moving = bool(True)
            while moving:
                moving = False
                if pos > 0:
                    if pair_new[base + pos - 1] > j:
                        pair_new[base + pos] = pair_new[base + pos - 1]
                        pos -= 1
                        moving = True
            pair_new[base + pos] = j
        return cnt + 1
    return cnt


@wp.func
def _finish_row(i: int, cnt: int, base: int, max_pairs: int, xi: wp.vec2d, count_old: wp.array(dtype=wp.int32),
                pair_old: wp.array(dtype=wp.int32), ft_old: wp.array(dtype=wp.float64),
                count_new: wp.array(dtype=wp.int32), pair_new: wp.array(dtype=wp.int32),
                ft_new: wp.array(dtype=wp.float64), x_build: wp.array(dtype=wp.vec2d), flags: wp.array(dtype=wp.int32)):
    """Overflow flag, and the tangential history carried from the old sorted row (a merge)."""
    if cnt > max_pairs:
        wp.atomic_max(flags, 0, cnt)
        cnt = max_pairs
    count_new[i] = cnt
    o = int(0)
    co = count_old[i]
    for k in range(cnt):
        jn = pair_new[base + k]
        advancing = bool(True)
        while advancing:
            advancing = False
            if o < co:
                if pair_old[base + o] < jn:
                    o += 1
                    advancing = True
        f = wp.float64(0.0)
        if o < co:
            if pair_old[base + o] == jn:
                f = ft_old[base + o]
        ft_new[base + k] = f
    x_build[i] = xi


@wp.func
def find_pairs_rows(
    i0: int,
    i1: int,
    n_bodies: int,
    max_pairs: int,
    grid: CellGrid,
    r_max: wp.float64,
    skin: wp.float64,
    bound_radius: wp.array(dtype=wp.float64),
    inv_mass: wp.array(dtype=wp.float64),
    x: wp.array(dtype=wp.vec2d),
    count_old: wp.array(dtype=wp.int32),
    pair_old: wp.array(dtype=wp.int32),
    ft_old: wp.array(dtype=wp.float64),
    count_new: wp.array(dtype=wp.int32),
    pair_new: wp.array(dtype=wp.int32),
    ft_new: wp.array(dtype=wp.float64),
    x_build: wp.array(dtype=wp.vec2d),
    flags: wp.array(dtype=wp.int32),
    period: wp.vec2d,
):
    """The candidate rows of bodies i0..i1-1 (see dem_find_pairs)."""
    for i in range(i0, i1):
        xi = x[i]
        ri = bound_radius[i]
        base = i * max_pairs
        static_i = inv_mass[i] == wp.float64(0.0)
        cnt = int(0)
        if grid.active != 0:
            win = cell_window(grid, xi, ri + r_max + skin)
            for w in range(win.count):
                c = window_cell(grid, win, w)
                for k in range(cell_fill(grid, c)):
                    cnt = _add_candidate(i, grid.bodies[c * grid.cap + k], xi, ri, static_i, base, cnt, max_pairs,
                                         skin, bound_radius, inv_mass, x, pair_new, period)
        else:
            for j in range(i + 1, n_bodies):
                cnt = _add_candidate(i, j, xi, ri, static_i, base, cnt, max_pairs, skin, bound_radius, inv_mass, x,
                                     pair_new, period)
        _finish_row(i, cnt, base, max_pairs, xi, count_old, pair_old, ft_old, count_new, pair_new, ft_new, x_build,
                    flags)


@wp.kernel
def dem_find_pairs(
    n_bodies: int,
    chunk: int,
    max_pairs: int,
    grid: CellGrid,
    r_max: wp.float64,
    skin: wp.float64,
    # Model:
    bound_radius: wp.array(dtype=wp.float64),
    inv_mass: wp.array(dtype=wp.float64),
    # State in:
    x: wp.array(dtype=wp.vec2d),
    count_old: wp.array(dtype=wp.int32),
    pair_old: wp.array(dtype=wp.int32),
    ft_old: wp.array(dtype=wp.float64),
    # Out:
    count_new: wp.array(dtype=wp.int32),
    pair_new: wp.array(dtype=wp.int32),
    ft_new: wp.array(dtype=wp.float64),
    x_build: wp.array(dtype=wp.vec2d),
    flags: wp.array(dtype=wp.int32),
    period: wp.vec2d,
):
    """Candidates from the spatial hash (``grid.active``), or from all bodies (few bodies, where binning
    costs more than testing every pair, or periodic axes that no whole number of cells fits); distances
    to the nearest periodic image."""
    i0 = wp.tid() * chunk
    find_pairs_rows(i0, wp.min(i0 + chunk, n_bodies), n_bodies, max_pairs, grid, r_max, skin, bound_radius, inv_mass,
                    x, count_old, pair_old, ft_old, count_new, pair_new, ft_new, x_build, flags, period)


BROAD_CHUNK = wp.constant(8)
"""Partners j a work item of the split all-pairs search tests (one 8-bit mask each)."""


@wp.func
def mark_candidates(w: int, n_chunks: int, n_bodies: int, skin: wp.float64, bound_radius: wp.array(dtype=wp.float64),
                    inv_mass: wp.array(dtype=wp.float64), x: wp.array(dtype=wp.vec2d), marks: wp.array(dtype=wp.int32),
                    marks_at: int, period: wp.vec2d):
    """Work item w = (row i, chunk c) of the all-pairs search split over threads: bit b of marks[marks_at + w] set
    if j = BROAD_CHUNK c + b belongs in row i (_is_candidate). The rows' longest, body 0's n - 1 tests, is what a
    thread a row waits for; BROAD_CHUNK tests an item are not."""
    i = w // n_chunks
    j0 = (w - i * n_chunks) * BROAD_CHUNK
    bits = int(0)
    if j0 + BROAD_CHUNK > i + 1:  # (a chunk of partners j <= i only: none)
        xi = x[i]
        ri = bound_radius[i]
        static_i = inv_mass[i] == wp.float64(0.0)
        for b in range(BROAD_CHUNK):
            j = j0 + b
            if j < n_bodies:
                if _is_candidate(i, j, xi, ri, static_i, skin, bound_radius, inv_mass, x, period):
                    bits = bits | (1 << b)
    marks[marks_at + w] = bits


@wp.func
def rows_from_marks(i: int, n_chunks: int, max_pairs: int, marks: wp.array(dtype=wp.int32), marks_at: int,
                    x: wp.array(dtype=wp.vec2d), count_old: wp.array(dtype=wp.int32), pair_old: wp.array(dtype=wp.int32),
                    ft_old: wp.array(dtype=wp.float64), count_new: wp.array(dtype=wp.int32),
                    pair_new: wp.array(dtype=wp.int32), ft_new: wp.array(dtype=wp.float64),
                    x_build: wp.array(dtype=wp.vec2d), flags: wp.array(dtype=wp.int32)):
    """Row i from its marks (mark_candidates), j ascending: the row find_pairs_rows builds from all pairs, entry for
    entry, with its overflow flag and carried history (_finish_row)."""
    base = i * max_pairs
    cnt = int(0)
    for c in range(n_chunks):
        bits = marks[marks_at + i * n_chunks + c]
        if bits != 0:
            for b in range(BROAD_CHUNK):
                if (bits >> b) & 1 != 0:
                    if cnt < max_pairs:
                        pair_new[base + cnt] = c * BROAD_CHUNK + b
                    cnt += 1
    _finish_row(i, cnt, base, max_pairs, x[i], count_old, pair_old, ft_old, count_new, pair_new, ft_new, x_build,
                flags)
