"""Discrete delta functions of the immersed boundary method, and interpolation / spreading between the
staggered (MAC) grid and the Lagrangian markers.

Regularised delta (Peskin 2002): ``delta_h(x - X) = phi((x - X)/h) phi((y - Y)/h) / h^2`` with a 1D
kernel ``phi`` of half-width ``w``:

* ``hat2``     (w = 1, 2 points):  ``phi(r) = 1 - |r|``;
* ``roma3``    (w = 1.5, 3 points; Roma, Peskin & Berger 1999), the default:
  ``(1 + sqrt(1 - 3 r^2)) / 3`` for ``|r| <= 1/2``, ``(5 - 3|r| - sqrt(1 - 3 (1 - |r|)^2)) / 6`` for ``|r| <= 3/2``;
* ``peskin4``  (w = 2, 4 points; Peskin 2002):
  ``(3 - 2|r| + sqrt(1 + 4|r| - 4 r^2)) / 8`` for ``|r| <= 1``, ``(5 - 2|r| - sqrt(-7 + 12|r| - 4 r^2)) / 8`` for ``|r| <= 2``.

All three satisfy, for every shift ``s``, ``sum_i phi(s - i) = 1`` and ``sum_i (s - i) phi(s - i) = 0``
(hence linear fields are interpolated exactly); roma3 and peskin4 also have ``sum_i phi(s - i)^2``
constant (1/2 and 3/8).

Interpolation (grid -> marker):  ``U(X) = sum_x u(x) phi_x phi_y``  (= sum u delta_h h^2);
spreading (marker -> grid):      ``f(x) += F dV / h^2 phi_x phi_y`` (= F delta_h dV),
so that ``sum_X U F dV == sum_x u f h^2`` (adjoint pair). Markers must lie in the *uniform* part of
the grid: a :class:`Lattice` describes it for one staggered component (the coordinate of array
index 0 if the uniform spacing continued, ``1/h``, and the range of array indices a stencil may
touch). A marker whose stencil leaves that range is not interpolated or spread; it raises
``flags[0]`` (the stepper reports it as a health problem).
"""

from typing import Any

import warp as wp

DELTA_HAT2 = wp.constant(0)
DELTA_ROMA3 = wp.constant(1)
DELTA_PESKIN4 = wp.constant(2)


@wp.struct
class Lattice:
    """Uniform lattice of one staggered component (array indices, ghosts included)."""

    ox: wp.float64  # x of array index i = 0, on the uniform spacing
    oy: wp.float64  # y of array index j = 0
    inv_h: wp.float64  # 1 / h
    i_lo: int  # smallest array index i a stencil may touch
    i_hi: int  # largest
    j_lo: int
    j_hi: int


@wp.func
def delta_phi(kind: int, r: wp.float64) -> wp.float64:
    """The 1D kernel phi(r) (r in cells)."""
    a = wp.abs(r)
    one = wp.float64(1.0)
    if kind == DELTA_ROMA3:
        if a <= wp.float64(0.5):
            return (one + wp.sqrt(one - wp.float64(3.0) * a * a)) / wp.float64(3.0)
        if a <= wp.float64(1.5):
            b = one - a
            return (wp.float64(5.0) - wp.float64(3.0) * a - wp.sqrt(wp.max(one - wp.float64(3.0) * b * b, wp.float64(0.0)))) / wp.float64(6.0)
        return wp.float64(0.0)
    if kind == DELTA_PESKIN4:
        if a <= one:
            return (wp.float64(3.0) - wp.float64(2.0) * a + wp.sqrt(one + wp.float64(4.0) * a - wp.float64(4.0) * a * a)) / wp.float64(8.0)
        if a <= wp.float64(2.0):
            q = wp.float64(-7.0) + wp.float64(12.0) * a - wp.float64(4.0) * a * a
            return (wp.float64(5.0) - wp.float64(2.0) * a - wp.sqrt(wp.max(q, wp.float64(0.0)))) / wp.float64(8.0)
        return wp.float64(0.0)
    return wp.max(one - a, wp.float64(0.0))


@wp.func
def delta_points(kind: int) -> int:
    """Number of lattice points per direction in the kernel's support (2, 3, 4)."""
    if kind == DELTA_ROMA3:
        return 3
    if kind == DELTA_PESKIN4:
        return 4
    return 2


@wp.func
def delta_half_width(kind: int) -> wp.float64:
    if kind == DELTA_ROMA3:
        return wp.float64(1.5)
    if kind == DELTA_PESKIN4:
        return wp.float64(2.0)
    return wp.float64(1.0)


@wp.func
def first_node(s: wp.float64, kind: int) -> int:
    """Lowest lattice index i with |s - i| < half width (the support holds delta_points(kind) nodes)."""
    return int(wp.floor(s - delta_half_width(kind))) + 1


@wp.func
def stencil_inside(lat: Lattice, i0: int, j0: int, n: int) -> bool:
    return i0 >= lat.i_lo and i0 + n - 1 <= lat.i_hi and j0 >= lat.j_lo and j0 + n - 1 <= lat.j_hi


@wp.func
def delta_weights(kind: int, s: wp.float64, i0: int) -> wp.vec4d:
    """phi(s - (i0 + a)) for the support's nodes a < delta_points(kind) (at most 4), once per marker and axis."""
    w = wp.vec4d()
    for a in range(delta_points(kind)):
        w[a] = delta_phi(kind, s - wp.float64(i0 + a))
    return w


@wp.func
def delta_support(lat: Lattice, kind: int, X: wp.vec2d, flags: wp.array(dtype=wp.int32)):
    """(i0, j0, wx, wy, inside) of marker X: the support's first node on each axis, the kernel weights of its
    nodes along x and y (computed once, only when the support lies inside the lattice), and whether it does
    (if not, flags[0] counts it)."""
    sx = (X[0] - lat.ox) * lat.inv_h
    sy = (X[1] - lat.oy) * lat.inv_h
    i0 = first_node(sx, kind)
    j0 = first_node(sy, kind)
    inside = stencil_inside(lat, i0, j0, delta_points(kind))
    wx = wp.vec4d()
    wy = wp.vec4d()
    if inside:
        wx = delta_weights(kind, sx, i0)
        wy = delta_weights(kind, sy, j0)
    else:
        wp.atomic_add(flags, 0, 1)
    return i0, j0, wx, wy, inside


@wp.func
def interp_at(field: wp.array2d(dtype=Any), lat: Lattice, kind: int, X: wp.vec2d, flags: wp.array(dtype=wp.int32)) -> wp.float64:
    """sum over the support of field * phi_x * phi_y at marker X (0 and a flag if the support leaves the lattice)."""
    i0, j0, wx, wy, inside = delta_support(lat, kind, X, flags)
    acc = wp.float64(0.0)
    if inside:
        n = delta_points(kind)
        for a in range(n):
            for b in range(n):
                acc += wx[a] * wy[b] * wp.float64(field[i0 + a, j0 + b])
    return acc


@wp.func
def spread_at(field: wp.array2d(dtype=Any), lat: Lattice, kind: int, X: wp.vec2d, amount: wp.float64,
              flags: wp.array(dtype=wp.int32)):
    """field += amount * phi_x * phi_y over the support of marker X (atomic)."""
    i0, j0, wx, wy, inside = delta_support(lat, kind, X, flags)
    if inside:
        n = delta_points(kind)
        for a in range(n):
            for b in range(n):
                wp.atomic_add(field, i0 + a, j0 + b, field.dtype(amount * wx[a] * wy[b]))


@wp.func
def spread_pair(field: wp.array2d(dtype=Any), amount: wp.float64, other: wp.array2d(dtype=Any), other_amount: wp.float64,
                lat: Lattice, kind: int, X: wp.vec2d, flags: wp.array(dtype=wp.int32)):
    """spread_at of ``amount`` into field and of ``other_amount`` into other, two arrays of the same lattice,
    with the weights computed once and both arrays added in one pass over the support (two passes were
    ~30 % slower on the CPU)."""
    i0, j0, wx, wy, inside = delta_support(lat, kind, X, flags)
    if inside:
        n = delta_points(kind)
        for a in range(n):
            for b in range(n):
                wp.atomic_add(field, i0 + a, j0 + b, field.dtype(amount * wx[a] * wy[b]))
                wp.atomic_add(other, i0 + a, j0 + b, other.dtype(other_amount * wx[a] * wy[b]))


# ---------------------------------------------------------------------------------------------
# kernels (one thread per marker)


@wp.kernel
def delta_values(kind: int, r: wp.array(dtype=wp.float64), out: wp.array(dtype=wp.float64)):
    """out[k] = phi(r[k]) (tests)."""
    k = wp.tid()
    out[k] = delta_phi(kind, r[k])


@wp.kernel
def interpolate_velocity(
    # Model:
    kind: int,
    lat_u: Lattice,
    lat_v: Lattice,
    # Data in:
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    pos: wp.array(dtype=wp.vec2d),
    # Data out:
    out: wp.array(dtype=wp.vec2d),
    flags: wp.array(dtype=wp.int32),
):
    """out[k] = (I u, I v) at marker k."""
    k = wp.tid()
    X = pos[k]
    out[k] = wp.vec2d(interp_at(u, lat_u, kind, X, flags), interp_at(v, lat_v, kind, X, flags))


@wp.kernel
def spread_vector(
    # Model:
    kind: int,
    lat_u: Lattice,
    lat_v: Lattice,
    weight: wp.array(dtype=wp.float64),
    scale: wp.float64,
    # Data in:
    pos: wp.array(dtype=wp.vec2d),
    value: wp.array(dtype=wp.vec2d),
    # Data out:
    fu: wp.array2d(dtype=Any),
    fv: wp.array2d(dtype=Any),
    flags: wp.array(dtype=wp.int32),
):
    """(fu, fv) += D(value): each marker spreads value * weight * scale (scale = 1/h^2 for the delta's
    normalisation; weight = the marker volume dV)."""
    k = wp.tid()
    X = pos[k]
    F = value[k]
    s = weight[k] * scale
    spread_at(fu, lat_u, kind, X, F[0] * s, flags)
    spread_at(fv, lat_v, kind, X, F[1] * s, flags)


from ._generic import register_float_overloads  # noqa: E402

register_float_overloads(globals())
