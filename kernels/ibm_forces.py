"""Hydrodynamic force and torque on immersed bodies (paper Eq. 33) and the volume-fraction integrals
of the fluid momentum inside them. Host driver: rcfdem_warp/ibm/stepper.py.

Force on body b per unit span (rho the fluid density, F_k the marker forcing per unit mass, dV_k the
marker volumes, f_b the body force per unit mass that the fluid feels, g the scene's gravity):

    F_b = rho [ -sum_k F_k dV_k + d/dt int_{body} u dV ] - rho A_b g
    T_b = rho [ -sum_k (X_k - x_b) x F_k dV_k + d/dt int_{body} (r x u) dV ]

The last term is the buoyancy: Eq. 33's ``-int f_b`` when the fluid feels gravity (f_b = g), or the
hydrostatic pressure the fluid does not carry when it does not (f_b = 0); either way ``-rho A_b g``.
The momentum inside the body is either the rigid-body value (``A_b v_b``, ``J_b omega_b``) or taken from
the grid velocity weighted by the volume fraction ``alpha`` of each face's control volume,
``alpha = clamp(1/2 - d/h, 0, 1)`` from the signed distance d to the outline: the rigid motion whose
alpha-weighted integrals on the pose's faces equal the grid's (``fitted_momentum``), times the exact A_b
and J_b. The raw integrals have O(h^2) area and centroid errors (exact only for an outline along a grid
line) that change with the body's sub-cell position, so their difference over a step swung by ~0.5 %
of the momentum from step to step; the fit cancels them for the rigid part of the inner flow.
"""

from typing import Any

import warp as wp

from .ibm_delta import Lattice

SHAPE_DISK = wp.constant(0)
SHAPE_POLYGON = wp.constant(1)

INTERNAL_RIGID = wp.constant(0)
INTERNAL_VOLUME_FRACTION = wp.constant(1)
INTERNAL_NONE = wp.constant(2)

# body_momentum's quadrature moments per body: sum alpha h^2, sum alpha r_y h^2, sum alpha r_y^2 h^2 on
# the u faces, and alpha, r_x, r_x^2 on the v faces
MOMENT_AREA_U = wp.constant(0)
MOMENT_AREA_V = wp.constant(1)
MOMENT_FIRST_U = wp.constant(2)
MOMENT_FIRST_V = wp.constant(3)
MOMENT_SECOND_U = wp.constant(4)
MOMENT_SECOND_V = wp.constant(5)
MOMENT_COUNT = 6


@wp.struct
class BodyShapes:
    """Per body: kind (0 disk, 1 polygon), radius (disk) and the polygon's vertices (body frame)."""

    kind: wp.array(dtype=wp.int32)
    radius: wp.array(dtype=wp.float64)
    vert_start: wp.array(dtype=wp.int32)
    vert_count: wp.array(dtype=wp.int32)
    verts: wp.array(dtype=wp.vec2d)


@wp.func
def signed_distance(shapes: BodyShapes, b: int, q: wp.vec2d) -> wp.float64:
    """Signed distance of body-frame point q to body b's outline (negative inside)."""
    if shapes.kind[b] == SHAPE_DISK:
        return wp.length(q) - shapes.radius[b]
    s = shapes.vert_start[b]
    n = shapes.vert_count[b]
    best = wp.float64(1.0e300)
    crossings = int(0)
    for e in range(n):
        a = shapes.verts[s + e]
        c = shapes.verts[s + (e + 1) % n]
        ab = c - a
        t = wp.clamp(wp.dot(q - a, ab) / wp.dot(ab, ab), wp.float64(0.0), wp.float64(1.0))
        d = q - (a + t * ab)
        best = wp.min(best, wp.dot(d, d))
        if (a[1] > q[1]) != (c[1] > q[1]):
            xint = a[0] + (q[1] - a[1]) * ab[0] / ab[1]
            if q[0] < xint:
                crossings += 1
    dist = wp.sqrt(best)
    if crossings % 2 == 1:
        return -dist
    return dist


@wp.func
def to_body(x: wp.vec2d, theta: wp.float64, p: wp.vec2d) -> wp.vec2d:
    c = wp.cos(theta)
    s = wp.sin(theta)
    d = p - x
    return wp.vec2d(c * d[0] + s * d[1], -s * d[0] + c * d[1])


@wp.func
def volume_fraction(shapes: BodyShapes, b: int, x: wp.vec2d, theta: wp.float64, p: wp.vec2d, h: wp.float64) -> wp.float64:
    d = signed_distance(shapes, b, to_body(x, theta, p))
    return wp.clamp(wp.float64(0.5) - d / h, wp.float64(0.0), wp.float64(1.0))


@wp.kernel
def body_momentum(
    # Model:
    shapes: BodyShapes,
    nbox: int,
    lat_u: Lattice,
    lat_v: Lattice,
    # Body state in:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    # Data in:
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    # Data out (accumulated; clear first):
    mom: wp.array(dtype=wp.vec2d),
    ang: wp.array(dtype=wp.float64),
    moments: wp.array2d(dtype=wp.float64),
):
    """mom[b] += sum alpha u h^2, ang[b] += sum alpha (r x u) h^2 over an nbox x nbox box of faces
    around body b (one thread per box row and body), and the pose's quadrature moments into
    moments[b, :] (MOMENT_* slots: the areas, first and second moments of alpha on the u and v faces)."""
    tid = wp.tid()
    b = tid // nbox
    row = tid - b * nbox
    xb = x[b]
    th = theta[b]
    h = wp.float64(1.0) / lat_u.inv_h
    h2 = h * h
    half = nbox // 2
    px = wp.float64(0.0)
    py = wp.float64(0.0)
    lz = wp.float64(0.0)
    au = wp.float64(0.0)
    av = wp.float64(0.0)
    suy = wp.float64(0.0)
    svx = wp.float64(0.0)
    quy = wp.float64(0.0)
    qvx = wp.float64(0.0)
    # u-faces: row = i offset
    ic = int(wp.floor((xb[0] - lat_u.ox) * lat_u.inv_h))
    jc = int(wp.floor((xb[1] - lat_u.oy) * lat_u.inv_h))
    i = ic - half + row
    if i >= lat_u.i_lo and i <= lat_u.i_hi:
        for c in range(nbox):
            j = jc - half + c
            if j >= lat_u.j_lo and j <= lat_u.j_hi:
                p = wp.vec2d(lat_u.ox + wp.float64(i) * h, lat_u.oy + wp.float64(j) * h)
                a = volume_fraction(shapes, b, xb, th, p, h)
                if a > wp.float64(0.0):
                    ry = p[1] - xb[1]
                    val = a * wp.float64(u[i, j]) * h2
                    px += val
                    lz -= ry * val
                    au += a * h2
                    suy += a * ry * h2
                    quy += a * ry * ry * h2
    ic = int(wp.floor((xb[0] - lat_v.ox) * lat_v.inv_h))
    jc = int(wp.floor((xb[1] - lat_v.oy) * lat_v.inv_h))
    i = ic - half + row
    if i >= lat_v.i_lo and i <= lat_v.i_hi:
        for c in range(nbox):
            j = jc - half + c
            if j >= lat_v.j_lo and j <= lat_v.j_hi:
                p = wp.vec2d(lat_v.ox + wp.float64(i) * h, lat_v.oy + wp.float64(j) * h)
                a = volume_fraction(shapes, b, xb, th, p, h)
                if a > wp.float64(0.0):
                    rx = p[0] - xb[0]
                    val = a * wp.float64(v[i, j]) * h2
                    py += val
                    lz += rx * val
                    av += a * h2
                    svx += a * rx * h2
                    qvx += a * rx * rx * h2
    wp.atomic_add(mom, b, wp.vec2d(px, py))
    wp.atomic_add(ang, b, lz)
    wp.atomic_add(moments, b, MOMENT_AREA_U, au)
    wp.atomic_add(moments, b, MOMENT_AREA_V, av)
    wp.atomic_add(moments, b, MOMENT_FIRST_U, suy)
    wp.atomic_add(moments, b, MOMENT_FIRST_V, svx)
    wp.atomic_add(moments, b, MOMENT_SECOND_U, quy)
    wp.atomic_add(moments, b, MOMENT_SECOND_V, qvx)


@wp.func
def fitted_momentum(mom: wp.vec2d, ang: wp.float64, moments: wp.array2d(dtype=wp.float64), b: int,
                    area: wp.float64, polar: wp.float64) -> wp.vec3d:
    """(A V_x, A V_y, J omega) of the rigid motion V + omega x r that has the volume-fraction integrals
    ``mom``, ``ang`` on the pose's quadrature (``moments``): the raw integrals carry the quadrature's
    area and centroid errors, which change with the body's sub-cell position from step to step."""
    au = moments[b, MOMENT_AREA_U]
    av = moments[b, MOMENT_AREA_V]
    if au <= wp.float64(0.0) or av <= wp.float64(0.0):  # no face inside the body (none in the lattice): the raw sums
        return wp.vec3d(mom[0], mom[1], ang)
    cy = moments[b, MOMENT_FIRST_U] / au  # the u faces' centroid offset (y), the v faces' (x)
    cx = moments[b, MOMENT_FIRST_V] / av
    # rigid u = V_x - omega r_y on the u faces, v = V_y + omega r_x on the v faces: about the quadrature's
    # centroids the angular integral is omega J_q alone
    jq = moments[b, MOMENT_SECOND_U] - au * cy * cy + moments[b, MOMENT_SECOND_V] - av * cx * cx
    omega = wp.float64(0.0)
    if jq > wp.float64(0.0):
        omega = (ang + cy * mom[0] - cx * mom[1]) / jq
    vx = mom[0] / au + omega * cy
    vy = mom[1] / av - omega * cx
    return wp.vec3d(area * vx, area * vy, polar * omega)


@wp.kernel
def marker_force_sums(
    # Model:
    m_body: wp.array(dtype=wp.int32),
    m_weight: wp.array(dtype=wp.float64),
    # Data in:
    m_pos: wp.array(dtype=wp.vec2d),
    m_force: wp.array(dtype=wp.vec2d),
    x: wp.array(dtype=wp.vec2d),
    # Data out (accumulated; clear first):
    sum_f: wp.array(dtype=wp.vec2d),
    sum_t: wp.array(dtype=wp.float64),
):
    """sum_f[b] += F_k dV_k, sum_t[b] += (X_k - x_b) x F_k dV_k."""
    k = wp.tid()
    b = m_body[k]
    F = m_weight[k] * m_force[k]
    r = m_pos[k] - x[b]
    wp.atomic_add(sum_f, b, F)
    wp.atomic_add(sum_t, b, r[0] * F[1] - r[1] * F[0])


@wp.kernel
def body_forces(
    # Model:
    rho: wp.float64,
    mode: int,
    area: wp.array(dtype=wp.float64),
    polar: wp.array(dtype=wp.float64),
    buoyancy: wp.array(dtype=wp.vec2d),
    clock: wp.array(dtype=wp.float64),
    # Data in:
    sum_f: wp.array(dtype=wp.vec2d),
    sum_t: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    v_prev: wp.array(dtype=wp.vec2d),
    omega_prev: wp.array(dtype=wp.float64),
    mom_new: wp.array(dtype=wp.vec2d),
    ang_new: wp.array(dtype=wp.float64),
    mom_old: wp.array(dtype=wp.vec2d),
    ang_old: wp.array(dtype=wp.float64),
    moments_new: wp.array2d(dtype=wp.float64),
    moments_old: wp.array2d(dtype=wp.float64),
    # Data out:
    force: wp.array(dtype=wp.vec2d),
    torque: wp.array(dtype=wp.float64),
    force_forcing: wp.array(dtype=wp.vec2d),
    force_internal: wp.array(dtype=wp.vec2d),
):
    """Eq. 33 per body (see the module docstring); buoyancy[b] = -rho A_b g (host constant)."""
    b = wp.tid()
    inv_dt = wp.float64(1.0) / clock[1]
    dp = wp.vec2d(wp.float64(0.0), wp.float64(0.0))
    dl = wp.float64(0.0)
    if mode == INTERNAL_RIGID:
        dp = area[b] * (v[b] - v_prev[b]) * inv_dt
        dl = polar[b] * (omega[b] - omega_prev[b]) * inv_dt
    elif mode == INTERNAL_VOLUME_FRACTION:
        m1 = fitted_momentum(mom_new[b], ang_new[b], moments_new, b, area[b], polar[b])
        m0 = fitted_momentum(mom_old[b], ang_old[b], moments_old, b, area[b], polar[b])
        dp = wp.vec2d(m1[0] - m0[0], m1[1] - m0[1]) * inv_dt
        dl = (m1[2] - m0[2]) * inv_dt
    ff = -rho * sum_f[b]
    fi = rho * dp
    force_forcing[b] = ff
    force_internal[b] = fi
    force[b] = ff + fi + buoyancy[b]
    torque[b] = rho * (dl - sum_t[b])


@wp.kernel
def record_forces(
    clock: wp.array(dtype=wp.float64),
    force: wp.array(dtype=wp.vec2d),
    torque: wp.array(dtype=wp.float64),
    nbody: int,
    counter: wp.array(dtype=wp.int32),
    hist: wp.array2d(dtype=wp.float64),
):
    """Write [t + dt, (Fx, Fy, T) per body] into row counter % capacity of the ring buffer hist, one thread
    per body (at least one); ``ring_advance`` moves the counter on after it."""
    b = wp.tid()
    row = counter[0] % hist.shape[0]
    if b == 0:
        hist[row, 0] = clock[0] + clock[1]
    if b < nbody:
        f = force[b]
        hist[row, 1 + 3 * b] = f[0]
        hist[row, 2 + 3 * b] = f[1]
        hist[row, 3 + 3 * b] = torque[b]


@wp.kernel
def ring_advance(counter: wp.array(dtype=wp.int32)):
    """counter += 1: the row just written to a ring buffer is complete (a separate launch, after the
    writers, which all read the row from the counter)."""
    counter[0] = counter[0] + 1


@wp.kernel
def record_step_stats(
    clock: wp.array(dtype=wp.float64),
    stats: wp.array(dtype=wp.float64),
    counter: wp.array(dtype=wp.int32),
    hist: wp.array2d(dtype=wp.float64),
):
    """Append [t + dt, inner iterations, outer iterations, RMS slip, max slip, inner residual, predictor
    slip] of this step (kernels/ibm_forcing.py STAT_* slots) to the ring buffer hist; counter += 1."""
    row = counter[0] % hist.shape[0]
    hist[row, 0] = clock[0] + clock[1]
    hist[row, 1] = stats[0]
    hist[row, 2] = stats[2]
    hist[row, 3] = stats[3]
    hist[row, 4] = stats[4]
    hist[row, 5] = stats[1]
    hist[row, 6] = stats[7]
    counter[0] = counter[0] + 1


from ._generic import register_float_overloads  # noqa: E402

register_float_overloads(globals())
