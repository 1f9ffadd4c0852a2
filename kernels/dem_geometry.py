"""DEM device geometry: convex clipping, polygon moments, the Munjiza triangle potential.

Only ``@wp.func`` pieces (no kernels): the contact and integration kernels import them.

Munjiza's potential of a point P in a triangle (a, b, c) is ``phi = min(3 A_a/A, 3 A_b/A, 3 A_c/A)``
where ``A_k`` is the area of the sub-triangle that P forms with the edge opposite vertex k. Since
``A_k / A`` is the barycentric coordinate ``lambda_k``, ``phi = 3 min(lambda_a, lambda_b, lambda_c)``:
piecewise linear, zero on the three edges, 1 at the triangle's centroid. The triangle splits into
three regions (centroid + one edge) on each of which ``phi = 3 lambda_k`` with the constant gradient
``3 grad lambda_k``; every integral below is exact on those pieces.
"""

import warp as wp

vec8d = wp.types.vector(length=8, dtype=wp.float64)


@wp.func
def cross2(a: wp.vec2d, b: wp.vec2d) -> wp.float64:
    return a[0] * b[1] - a[1] * b[0]


@wp.func
def perp(a: wp.vec2d) -> wp.vec2d:
    """Rotate by +90 degrees: ``omega * perp(r)`` is the velocity of r for an angular velocity omega."""
    return wp.vec2d(-a[1], a[0])


@wp.func
def rotate(c: wp.float64, s: wp.float64, p: wp.vec2d) -> wp.vec2d:
    return wp.vec2d(c * p[0] - s * p[1], s * p[0] + c * p[1])


@wp.func
def rotate_t(c: wp.float64, s: wp.float64, p: wp.vec2d) -> wp.vec2d:
    """Inverse rotation (world to body frame)."""
    return wp.vec2d(c * p[0] + s * p[1], -s * p[0] + c * p[1])


@wp.func
def clip_halfplane(px: vec8d, py: vec8d, n: int, gx: wp.float64, gy: wp.float64, g0: wp.float64):
    """Sutherland-Hodgman: the part of convex polygon (px, py, n) where ``gx x + gy y + g0 >= 0``.

    A convex polygon crossing a line gains at most one vertex; the buffer holds 8 (a triangle
    clipped by a triangle has at most 6, then two more half-planes add at most 2).
    """
    qx = vec8d()
    qy = vec8d()
    m = int(0)
    zero = wp.float64(0.0)
    if n > 0:
        xp = px[n - 1]
        yp = py[n - 1]
        sp = gx * xp + gy * yp + g0
        for k in range(n):
            xk = px[k]
            yk = py[k]
            sk = gx * xk + gy * yk + g0
            if (sk >= zero) != (sp >= zero):
                t = sp / (sp - sk)
                if m < 8:
                    qx[m] = xp + t * (xk - xp)
                    qy[m] = yp + t * (yk - yp)
                    m += 1
            if sk >= zero:
                if m < 8:
                    qx[m] = xk
                    qy[m] = yk
                    m += 1
            xp = xk
            yp = yk
            sp = sk
    return qx, qy, m


@wp.func
def poly_moments(px: vec8d, py: vec8d, n: int) -> wp.vec3d:
    """(area, integral of x, integral of y) of a counter-clockwise polygon."""
    a = wp.float64(0.0)
    sx = wp.float64(0.0)
    sy = wp.float64(0.0)
    for k in range(n):
        k1 = (k + 1) % n
        cr = px[k] * py[k1] - px[k1] * py[k]
        a += cr
        sx += (px[k] + px[k1]) * cr
        sy += (py[k] + py[k1]) * cr
    return wp.vec3d(a * wp.float64(0.5), sx / wp.float64(6.0), sy / wp.float64(6.0))


@wp.func
def poly_second_moments(px: vec8d, py: vec8d, n: int) -> wp.vec3d:
    """(integral of x^2, of x y, of y^2) of a counter-clockwise polygon."""
    ixx = wp.float64(0.0)
    ixy = wp.float64(0.0)
    iyy = wp.float64(0.0)
    for k in range(n):
        k1 = (k + 1) % n
        x0 = px[k]
        y0 = py[k]
        x1 = px[k1]
        y1 = py[k1]
        cr = x0 * y1 - x1 * y0
        ixx += (x0 * x0 + x0 * x1 + x1 * x1) * cr
        iyy += (y0 * y0 + y0 * y1 + y1 * y1) * cr
        ixy += (x0 * y1 + wp.float64(2.0) * x0 * y0 + wp.float64(2.0) * x1 * y1 + x1 * y0) * cr
    return wp.vec3d(ixx / wp.float64(12.0), ixy / wp.float64(24.0), iyy / wp.float64(12.0))


@wp.func
def triangle_poly(a: wp.vec2d, b: wp.vec2d, c: wp.vec2d):
    px = vec8d()
    py = vec8d()
    px[0] = a[0]
    py[0] = a[1]
    px[1] = b[0]
    py[1] = b[1]
    px[2] = c[0]
    py[2] = c[1]
    return px, py, 3


@wp.func
def clip_by_triangle(px: vec8d, py: vec8d, n: int, a: wp.vec2d, b: wp.vec2d, c: wp.vec2d):
    """Polygon clipped to the CCW triangle abc (its three inner half-planes)."""
    e = b - a
    qx, qy, m = clip_halfplane(px, py, n, -e[1], e[0], e[1] * a[0] - e[0] * a[1])
    e = c - b
    qx, qy, m = clip_halfplane(qx, qy, m, -e[1], e[0], e[1] * b[0] - e[0] * b[1])
    e = a - c
    qx, qy, m = clip_halfplane(qx, qy, m, -e[1], e[0], e[1] * c[0] - e[0] * c[1])
    return qx, qy, m


@wp.func
def region_integrals(
    px: vec8d,
    py: vec8d,
    n: int,
    g: wp.vec2d,
    k: wp.float64,
    g1: wp.vec2d,
    k1: wp.float64,
    g2: wp.vec2d,
    k2: wp.float64,
) -> wp.vec4d:
    """Integrals over the part of P where lambda = g.x + k is the smallest barycentric coordinate.

    Returns (integral of grad phi (2 comps), integral of x cross grad phi, integral of phi),
    with ``phi = 3 lambda`` there.
    """
    qx, qy, m = clip_halfplane(px, py, n, g1[0] - g[0], g1[1] - g[1], k1 - k)
    out = wp.vec4d()
    if m >= 3:
        qx, qy, m = clip_halfplane(qx, qy, m, g2[0] - g[0], g2[1] - g[1], k2 - k)
    if m >= 3:
        mo = poly_moments(qx, qy, m)
        area = mo[0]
        if area > wp.float64(0.0):
            three = wp.float64(3.0)
            gx = three * g[0]
            gy = three * g[1]
            out = wp.vec4d(
                area * gx,
                area * gy,
                mo[1] * gy - mo[2] * gx,
                three * (g[0] * mo[1] + g[1] * mo[2] + k * area),
            )
    return out


@wp.func
def potential_integrals(px: vec8d, py: vec8d, n: int, a: wp.vec2d, b: wp.vec2d, c: wp.vec2d) -> wp.vec4d:
    """Over a convex polygon P inside the CCW triangle abc: (integral of grad phi (2), of x cross grad phi,
    of phi) for the triangle's Munjiza potential phi (exact: phi is linear on each of three pieces)."""
    area2 = cross2(b - a, c - a)
    ga = perp(c - b) / area2  # grad lambda_a: lambda_a = cross(c - b, x - b) / (2 A)
    gb = perp(a - c) / area2
    gc = perp(b - a) / area2
    ka = -wp.dot(ga, b)
    kb = -wp.dot(gb, c)
    kc = -wp.dot(gc, a)
    # which region holds each vertex of P: if all lie in one (convex) region, so does P, and no
    # clipping is needed (the common case away from the spokes)
    first = int(-1)
    same = bool(True)
    for k in range(n):
        x = wp.vec2d(px[k], py[k])
        la = wp.dot(ga, x) + ka
        lb = wp.dot(gb, x) + kb
        lc = wp.dot(gc, x) + kc
        r = int(0)
        if lb < la and lb <= lc:
            r = 1
        elif lc < la and lc < lb:
            r = 2
        if first < 0:
            first = r
        elif r != first:
            same = False
    s = wp.vec4d()
    if same:
        mo = poly_moments(px, py, n)
        g = ga
        kk = ka
        if first == 1:
            g = gb
            kk = kb
        elif first == 2:
            g = gc
            kk = kc
        three = wp.float64(3.0)
        s = wp.vec4d(
            mo[0] * three * g[0],
            mo[0] * three * g[1],
            three * (mo[1] * g[1] - mo[2] * g[0]),
            three * (g[0] * mo[1] + g[1] * mo[2] + kk * mo[0]),
        )
    else:
        s = region_integrals(px, py, n, ga, ka, gb, kb, gc, kc)
        s += region_integrals(px, py, n, gb, kb, gc, kc, ga, ka)
        s += region_integrals(px, py, n, gc, kc, ga, ka, gb, kb)
    return s


@wp.func
def separated(a: wp.vec2d, b: wp.vec2d, c: wp.vec2d, p: wp.vec2d, q: wp.vec2d, r: wp.vec2d) -> bool:
    """Whether some edge of the CCW triangle abc has the whole triangle pqr strictly outside."""
    out = bool(False)
    e = b - a
    if cross2(e, p - a) < wp.float64(0.0) and cross2(e, q - a) < wp.float64(0.0) and cross2(e, r - a) < wp.float64(0.0):
        out = True
    e = c - b
    if cross2(e, p - b) < wp.float64(0.0) and cross2(e, q - b) < wp.float64(0.0) and cross2(e, r - b) < wp.float64(0.0):
        out = True
    e = a - c
    if cross2(e, p - c) < wp.float64(0.0) and cross2(e, q - c) < wp.float64(0.0) and cross2(e, r - c) < wp.float64(0.0):
        out = True
    return out


@wp.func
def min_image(d: wp.vec2d, period: wp.vec2d) -> wp.vec2d:
    """The displacement d to the nearest periodic image (period[k] = 0: axis k not periodic)."""
    r = d
    if period[0] > wp.float64(0.0):
        r = wp.vec2d(r[0] - period[0] * wp.round(r[0] / period[0]), r[1])
    if period[1] > wp.float64(0.0):
        r = wp.vec2d(r[0], r[1] - period[1] * wp.round(r[1] / period[1]))
    return r


# -- The same integrals from the overlap's boundary (Green's theorem) -----------------------------------------
# The overlap of two triangles is bounded by the parts of each one's edges inside the other, so its area and
# moments are sums of one term per such part (the polygon formulas above, term by term): no polygon is built,
# no array is indexed at run time, and every overlap takes the same fixed sequence of steps.

vec6d = wp.types.vector(length=6, dtype=wp.float64)
"""(area, integral of x, of y, of x^2, of x y, of y^2) of a region."""


@wp.func
def segment_terms(p0: wp.vec2d, p1: wp.vec2d) -> vec6d:
    """Boundary segment p0 -> p1's term of vec6d (poly_moments' and poly_second_moments' terms): summed over a
    closed boundary, counter-clockwise, they are the enclosed region's integrals."""
    x0 = p0[0]
    y0 = p0[1]
    x1 = p1[0]
    y1 = p1[1]
    cr = x0 * y1 - x1 * y0
    two = wp.float64(2.0)
    return vec6d(
        cr * wp.float64(0.5),
        (x0 + x1) * cr / wp.float64(6.0),
        (y0 + y1) * cr / wp.float64(6.0),
        (x0 * x0 + x0 * x1 + x1 * x1) * cr / wp.float64(12.0),
        (x0 * y1 + two * x0 * y0 + two * x1 * y1 + x1 * y0) * cr / wp.float64(24.0),
        (y0 * y0 + y0 * y1 + y1 * y1) * cr / wp.float64(12.0),
    )


@wp.func
def keep_side(t0: wp.float64, t1: wp.float64, f0: wp.float64, f1: wp.float64, along: bool):
    """The part [t0, t1] of a segment where f = f0 + t (f1 - f0) >= 0 (f linear along it). A segment on the line
    f = 0 (f0 = f1 = 0) is kept whole if ``along``, else dropped."""
    zero = wp.float64(0.0)
    a = t0
    b = t1
    if f0 == zero and f1 == zero:
        if not along:
            b = wp.float64(-1.0)
    elif f0 < zero:
        if f1 < zero:
            b = wp.float64(-1.0)
        else:
            a = wp.max(a, f0 / (f0 - f1))
    elif f1 < zero:
        b = wp.min(b, f0 / (f0 - f1))
    return a, b


@wp.func
def segment_part(p: wp.vec2d, q: wp.vec2d, t0: wp.float64, t1: wp.float64) -> vec6d:
    """segment_terms of the part [t0, t1] of p -> q (none if empty); the ends at t = 0 and 1 are p and q exactly."""
    out = vec6d()
    if t1 > t0:
        a = p
        b = q
        if t0 > wp.float64(0.0):
            a = p + t0 * (q - p)
        if t1 < wp.float64(1.0):
            b = p + t1 * (q - p)
        out = segment_terms(a, b)
    return out


@wp.func
def edge_in_triangle(p: wp.vec2d, q: wp.vec2d, a: wp.vec2d, b: wp.vec2d, c: wp.vec2d, first: bool) -> vec6d:
    """segment_terms of the part of edge p -> q inside the CCW triangle abc (closed). An edge along one of abc's
    edges is the boundary of both triangles there: kept if ``first`` (the edges of the first of the two
    triangles) and it runs the way abc's edge does (both triangles on one side), else dropped, so that a piece
    of boundary counts once, or, the triangles on either side, not at all."""
    zero = wp.float64(0.0)
    one = wp.float64(1.0)
    d = q - p
    e = b - a
    t0, t1 = keep_side(zero, one, cross2(e, p - a), cross2(e, q - a), first and wp.dot(d, e) > zero)
    e = c - b
    t0, t1 = keep_side(t0, t1, cross2(e, p - b), cross2(e, q - b), first and wp.dot(d, e) > zero)
    e = a - c
    t0, t1 = keep_side(t0, t1, cross2(e, p - c), cross2(e, q - c), first and wp.dot(d, e) > zero)
    return segment_part(p, q, t0, t1)


@wp.func
def triangle_overlap_moments(a: wp.vec2d, b: wp.vec2d, c: wp.vec2d, p: wp.vec2d, q: wp.vec2d, r: wp.vec2d) -> vec6d:
    """vec6d of the intersection of the CCW triangles abc and pqr, from its boundary: abc's edges inside pqr,
    then pqr's inside abc (edge_in_triangle's rule where edges lie along each other)."""
    return (edge_in_triangle(a, b, p, q, r, True) + edge_in_triangle(b, c, p, q, r, True)
            + edge_in_triangle(c, a, p, q, r, True) + edge_in_triangle(p, q, a, b, c, False)
            + edge_in_triangle(q, r, a, b, c, False) + edge_in_triangle(r, p, a, b, c, False))


@wp.func
def edge_in_halfplane(p: wp.vec2d, q: wp.vec2d, g: wp.vec2d, g0: wp.float64, along: wp.vec2d) -> vec6d:
    """segment_terms of the part of edge p -> q where g . x + g0 >= 0; an edge on the line counts if it runs
    along ``along`` (the line's direction with the half-plane on its left)."""
    t0, t1 = keep_side(wp.float64(0.0), wp.float64(1.0), wp.dot(g, p) + g0, wp.dot(g, q) + g0,
                       wp.dot(q - p, along) > wp.float64(0.0))
    return segment_part(p, q, t0, t1)


@wp.func
def chord_bound(t0: wp.float64, t1: wp.float64, f0: wp.float64, fd: wp.float64):
    """The part [t0, t1] of a line where f0 + t fd >= 0; on the line f = 0 (f0 = fd = 0): dropped (the triangle's
    edge there is the boundary, edge_in_halfplane)."""
    zero = wp.float64(0.0)
    a = t0
    b = t1
    if fd > zero:
        a = wp.max(a, -f0 / fd)
    elif fd < zero:
        b = wp.min(b, -f0 / fd)
    elif f0 <= zero:
        b = wp.float64(-1.0e300)
    return a, b


@wp.func
def halfplane_overlap_moments(a: wp.vec2d, b: wp.vec2d, c: wp.vec2d, g: wp.vec2d, g0: wp.float64) -> vec6d:
    """vec6d of the part of the CCW triangle abc where g . x + g0 >= 0 (|g| = 1), from its boundary: abc's edges
    in the half-plane and the chord of the line g . x + g0 = 0 inside abc."""
    along = wp.vec2d(g[1], -g[0])  # the half-plane on its left
    out = (edge_in_halfplane(a, b, g, g0, along) + edge_in_halfplane(b, c, g, g0, along)
           + edge_in_halfplane(c, a, g, g0, along))
    x0 = -g0 * g  # the line's point nearest the origin; the chord is x0 + t along
    big = wp.float64(1.0e300)
    t0 = -big
    t1 = big
    e = b - a
    t0, t1 = chord_bound(t0, t1, cross2(e, x0 - a), cross2(e, along))
    e = c - b
    t0, t1 = chord_bound(t0, t1, cross2(e, x0 - b), cross2(e, along))
    e = a - c
    t0, t1 = chord_bound(t0, t1, cross2(e, x0 - c), cross2(e, along))
    if t1 > t0:
        out += segment_terms(x0 + t0 * along, x0 + t1 * along)
    return out


@wp.func
def potential_pieces(a: wp.vec2d, b: wp.vec2d, c: wp.vec2d):
    """Munjiza's potential of the CCW triangle abc on its three pieces: (g_k, k_k) with phi = 3 (g_k . x + k_k)
    on the piece k (centroid and the edge opposite vertex k: (b, c), (c, a), (a, b)), and the centroid."""
    area2 = cross2(b - a, c - a)
    ga = perp(c - b) / area2
    gb = perp(a - c) / area2
    gc = perp(b - a) / area2
    return ga, -wp.dot(ga, b), gb, -wp.dot(gb, c), gc, -wp.dot(gc, a), (a + b + c) / wp.float64(3.0)


@wp.func
def piece_integrals(m: vec6d, g: wp.vec2d, k: wp.float64) -> wp.vec4d:
    """potential_integrals' four integrals over a region of moments m on which phi = 3 (g . x + k)."""
    three = wp.float64(3.0)
    return wp.vec4d(three * g[0] * m[0], three * g[1] * m[0], three * (m[1] * g[1] - m[2] * g[0]),
                    three * (g[0] * m[1] + g[1] * m[2] + k * m[0]))
