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
