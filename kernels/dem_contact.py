"""DEM contact laws and the body-body narrow phase (device code).

Conventions for a contact between body i and body j (j may be a wall):
  ``n``   unit normal pointing from i to j (the direction of the normal force on j);
  ``t``   = perp(n), the tangent; tangential forces are stored as the scalar component along t,
          which *is* the previous tangential force rotated into the current contact frame (2D);
  ``xc``  contact point, relative to the centroid of i;
  forces are returned as the force on j (i gets the opposite); torques about each centroid.

Normal laws:
  disks (disk-disk, disk-polygon, disk-wall): linear spring-dashpot ``kn delta + cn d(delta)/dt`` with
    ``cn = 2 zeta sqrt(kn m_eff)``, or Hertz ``kn delta^1.5`` with ``cn = alpha sqrt(m_eff kn) delta^0.25``
    (both written ``cn = 2 zeta sqrt(k_eff m_eff)``, ``k_eff = kn`` or ``kn sqrt(delta)``, ``zeta = alpha/2``);
  polygons (polygon-polygon, polygon-wall): Munjiza's potential ``F_i = kp integral of (grad phi_i - grad phi_j) dA``
    over the overlap (equal to ``kp`` times the boundary integral of ``n (phi_i - phi_j)``, divergence theorem),
    with the exact distributed torque; a wall has phi = 0. Its elastic energy is
    ``kp integral of (phi_i + phi_j) dA`` (the force is its exact gradient). A normal dashpot
    ``cn = 2 zeta sqrt(k_eff m_eff)`` uses ``k_eff = |F|^2 / (2 E)`` (exactly the spring constant for a
    face-to-face contact, where F is linear in the depth); spread over the contact like the
    stiffness, it also exerts the rocking couple ``-cn s (omega_j - omega_i)``, s the variance of the
    overlap region along the tangent (``L^2 / 12`` for a contact of length L).
Tangential law (the paper's incremental law): ``ft = ft_prev - kt v_t dt`` (+ optional dashpot
``-ct v_t``), capped by ``mu * max(F_n, 0)`` with ``mu = tan(friction angle)``; when capped the spring
is reset to the capped force.
"""

import os

import warp as wp

from .dem_geometry import (
    clip_by_triangle,
    min_image,
    clip_halfplane,
    cross2,
    halfplane_overlap_moments,
    perp,
    piece_integrals,
    poly_moments,
    poly_second_moments,
    potential_integrals,
    potential_pieces,
    rotate,
    rotate_t,
    separated,
    triangle_overlap_moments,
    triangle_poly,
    vec6d,
    vec8d,
)

OVERLAP_FORM = os.environ.get("RCFDEM_OVERLAP_FORM", "clip")
"""How a triangle pair's (and a wall triangle's) overlap integrals are computed: "clip" (the overlap polygon,
Sutherland-Hodgman, then its moments) or "boundary" (from the overlap's boundary, Green's theorem: no polygon,
no arrays indexed at run time; an experiment for the GPU, where the clipping is half of a squares DEM step).
Read once, at import: a process's kernels are of one form (docs/dem.md)."""
if OVERLAP_FORM not in ("clip", "boundary"):
    raise ValueError(f"RCFDEM_OVERLAP_FORM = {OVERLAP_FORM!r} is not allowed: 'clip' or 'boundary'")
BOUNDARY_FORM = wp.constant(OVERLAP_FORM == "boundary")

SHAPE_DISK = wp.constant(0)
SHAPE_POLYGON = wp.constant(1)
LAW_LINEAR = wp.constant(0)
LAW_HERTZ = wp.constant(1)


@wp.struct
class ShapeTable:
    """Shapes in the body frame (origin at the centroid). Per shape s: kind, radius (disk radius or
    bounding radius), contact triangles [tri_start, tri_start + tri_count) whose vertex a is the
    centroid of the convex part, outline vertices [vert_start, vert_start + vert_count)."""

    kind: wp.array(dtype=wp.int32)
    radius: wp.array(dtype=wp.float64)
    tri_start: wp.array(dtype=wp.int32)
    tri_count: wp.array(dtype=wp.int32)
    tri_a: wp.array(dtype=wp.vec2d)
    tri_b: wp.array(dtype=wp.vec2d)
    tri_c: wp.array(dtype=wp.vec2d)
    tri_center: wp.array(dtype=wp.vec2d)
    tri_radius: wp.array(dtype=wp.float64)
    vert_start: wp.array(dtype=wp.int32)
    vert_count: wp.array(dtype=wp.int32)
    verts: wp.array(dtype=wp.vec2d)


@wp.struct
class ContactParams:
    """Device copy of rcfdem_warp.dem.materials.ContactParams (SI units)."""

    law: int
    kn: wp.float64  # disk normal stiffness (Pa, i.e. N/m per m of span; Hertz: N m^-1.5 per m)
    kp: wp.float64  # Munjiza penalty for polygons (Pa)
    kt: wp.float64  # tangential stiffness (Pa)
    mu: wp.float64  # tan(friction angle)
    zeta_disk: wp.float64  # normal damping ratio of the disk law (Hertz: alpha/2)
    zeta_poly: wp.float64  # normal damping ratio of the polygon law
    zeta_t: wp.float64  # tangential damping ratio


@wp.struct
class ContactGeom:
    active: int
    n: wp.vec2d  # unit normal from i to j
    xc: wp.vec2d  # contact point relative to the centroid of i
    f_el: wp.vec2d  # elastic normal force on j
    t_el_i: wp.float64  # elastic torque on i about its centroid
    t_el_j: wp.float64  # elastic torque on j about its centroid
    energy: wp.float64  # elastic (normal) energy
    k_eff: wp.float64  # effective normal stiffness for the dashpot
    zeta: wp.float64  # normal damping ratio
    overlap: wp.float64  # penetration depth (polygons: sqrt(12 I_min / A) of the overlap region)
    spread: wp.float64  # variance of the overlap region along the tangent (m^2; 0 for a point contact)


@wp.func
def normal_law(delta: wp.float64, law: int, kn: wp.float64) -> wp.vec3d:
    """(force, energy, effective stiffness) of the disk law at overlap delta > 0."""
    if law == LAW_HERTZ:
        sq = wp.sqrt(delta)
        return wp.vec3d(kn * delta * sq, wp.float64(0.4) * kn * delta * delta * sq, kn * sq)
    return wp.vec3d(kn * delta, wp.float64(0.5) * kn * delta * delta, kn)


@wp.func
def disk_disk(d: wp.vec2d, ri: wp.float64, rj: wp.float64, p: ContactParams) -> ContactGeom:
    g = ContactGeom()
    g.active = 0
    rs = ri + rj
    dist2 = wp.dot(d, d)
    if dist2 < rs * rs:
        dist = wp.sqrt(dist2)
        n = wp.vec2d(wp.float64(1.0), wp.float64(0.0))
        if dist > wp.float64(0.0):
            n = d / dist
        delta = rs - dist
        law = normal_law(delta, p.law, p.kn)
        g.active = 1
        g.n = n
        g.xc = n * (ri - wp.float64(0.5) * delta)
        g.f_el = n * law[0]
        g.energy = law[1]
        g.k_eff = law[2]
        g.zeta = p.zeta_disk
        g.overlap = delta
    return g


@wp.func
def polygon_disk(
    shapes: ShapeTable, sp: int, cp: wp.float64, snp: wp.float64, d: wp.vec2d, r: wp.float64, p: ContactParams
) -> ContactGeom:
    """Polygon i (shape sp, rotation (cp, snp)) against a disk j of radius r at d = x_j - x_i.

    Penetration depth of the disk into the polygon: ``r - dist`` outside, ``r + dist`` inside, with
    dist the distance from the disk centre to the outline; the normal is along the nearest outline point.
    """
    g = ContactGeom()
    g.active = 0
    q = rotate_t(cp, snp, d)
    v0 = shapes.vert_start[sp]
    nv = shapes.vert_count[sp]
    best = wp.float64(1.0e300)
    closest = wp.vec2d()
    edge_n = wp.vec2d()
    inside = bool(False)
    for k in range(nv):
        a = shapes.verts[v0 + k]
        b = shapes.verts[v0 + (k + 1) % nv]
        e = b - a
        t = wp.clamp(wp.dot(q - a, e) / wp.dot(e, e), wp.float64(0.0), wp.float64(1.0))
        c = a + t * e
        dc = q - c
        d2 = wp.dot(dc, dc)
        if d2 < best:
            best = d2
            closest = c
            edge_n = wp.normalize(wp.vec2d(e[1], -e[0]))
        if (a[1] > q[1]) != (b[1] > q[1]):
            xint = a[0] + (q[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if q[0] < xint:
                inside = not inside
    dist = wp.sqrt(best)
    delta = r - dist
    n_body = edge_n
    if inside:
        delta = r + dist
        if dist > wp.float64(1.0e-300):
            n_body = (closest - q) / dist
    elif dist > wp.float64(1.0e-300):
        n_body = (q - closest) / dist
    if delta > wp.float64(0.0):
        n = rotate(cp, snp, n_body)
        law = normal_law(delta, p.law, p.kn)
        xc = d - n * (r - wp.float64(0.5) * delta)
        g.active = 1
        g.n = n
        g.xc = xc
        g.f_el = n * law[0]
        g.t_el_i = -cross2(xc, g.f_el)
        g.t_el_j = wp.float64(0.0)  # the normal force passes through the disk centre
        g.energy = law[1]
        g.k_eff = law[2]
        g.zeta = p.zeta_disk
        g.overlap = delta
    return g


@wp.func
def central_moments(area: wp.float64, s: wp.vec2d, sec: wp.vec3d) -> wp.vec3d:
    """(cxx, cxy, cyy): the overlap's second moments about its centroid, per unit area."""
    cx = s[0] / area
    cy = s[1] / area
    return wp.vec3d(sec[0] / area - cx * cx, sec[1] / area - cx * cy, sec[2] / area - cy * cy)


@wp.func
def overlap_thickness(c: wp.vec3d) -> wp.float64:
    """sqrt(12 I_min / A): the thickness of a thin strip, from the overlap's central second moments."""
    half = wp.float64(0.5) * (c[0] - c[2])
    lmin = wp.float64(0.5) * (c[0] + c[2]) - wp.sqrt(half * half + c[1] * c[1])
    return wp.sqrt(wp.float64(12.0) * wp.max(lmin, wp.float64(0.0)))


@wp.func
def finish_potential(
    kp: wp.float64, gsum: wp.vec2d, msum: wp.float64, esum: wp.float64, area: wp.float64, s: wp.vec2d,
    sec: wp.vec3d, d: wp.vec2d, zeta: wp.float64
) -> ContactGeom:
    """Turn overlap integrals into a contact: F_i = kp gsum, torque on i = kp msum (about x_i)."""
    g = ContactGeom()
    g.active = 0
    fi = kp * gsum
    fmag = wp.length(fi)
    energy = kp * esum
    if area > wp.float64(0.0) and fmag > wp.float64(0.0) and energy > wp.float64(0.0):
        g.active = 1
        g.n = -fi / fmag
        g.xc = s / area
        g.f_el = -fi
        g.t_el_i = kp * msum
        g.t_el_j = -kp * msum + cross2(d, fi)
        g.energy = energy
        g.k_eff = fmag * fmag / (wp.float64(2.0) * energy)
        g.zeta = zeta
        c = central_moments(area, s, sec)
        g.overlap = overlap_thickness(c)
        t = perp(g.n)
        g.spread = wp.max(c[0] * t[0] * t[0] + wp.float64(2.0) * c[1] * t[0] * t[1] + c[2] * t[1] * t[1], wp.float64(0.0))
    return g


@wp.struct
class OverlapSums:
    """The integrals over the overlap of two contact triangles that Munjiza's contact sums (frame
    centred on x_i): area, first and second moments, and the potential's force, moment and energy parts."""

    area: wp.float64
    s: wp.vec2d
    sec: wp.vec3d
    g: wp.vec2d
    m: wp.float64
    e: wp.float64


OVERLAP_SUMS = wp.constant(10)
"""float64 words of an OverlapSums in a flat accumulator (area, s, sec, g, m, e)."""


@wp.func
def no_overlap() -> OverlapSums:
    """Zero integrals: the start of a sum over triangle pairs."""
    o = OverlapSums()
    o.area = wp.float64(0.0)
    o.s = wp.vec2d()
    o.sec = wp.vec3d()
    o.g = wp.vec2d()
    o.m = wp.float64(0.0)
    o.e = wp.float64(0.0)
    return o


@wp.func
def plus_overlap(a: OverlapSums, o: OverlapSums) -> OverlapSums:
    """The integrals of two overlap regions together."""
    r = OverlapSums()
    r.area = a.area + o.area
    r.s = a.s + o.s
    r.sec = a.sec + o.sec
    r.g = a.g + o.g
    r.m = a.m + o.m
    r.e = a.e + o.e
    return r


@wp.func
def clear_sums(pair_sums: wp.array(dtype=wp.float64), idx0: int, idx1: int):
    """Accumulators idx0..idx1-1 of pair_sums zeroed."""
    for c in range(idx0 * OVERLAP_SUMS, idx1 * OVERLAP_SUMS):
        pair_sums[c] = wp.float64(0.0)


@wp.func
def overlap_potential(kp: wp.float64, zeta: wp.float64, o: OverlapSums, d: wp.vec2d) -> ContactGeom:
    """finish_potential of summed overlap integrals."""
    return finish_potential(kp, o.g, o.m, o.e, o.area, o.s, o.sec, d, zeta)


@wp.func
def triangle_pair_may_overlap(
    shapes: ShapeTable, ti: int, ci: wp.float64, sni: wp.float64, tj: int, cj: wp.float64, snj: wp.float64,
    d: wp.vec2d, rj: wp.float64
) -> bool:
    """The cheap tests of triangle_pair_overlap: contact triangle ti of body i against tj of body j (x_j = d)
    overlap unless their bounding circles miss (ti's against j's, then against tj's) or an edge of either
    separates them."""
    out = bool(False)
    ctr_i = rotate(ci, sni, shapes.tri_center[ti])
    ri = shapes.tri_radius[ti]
    if wp.length(ctr_i - d) <= ri + rj:
        ctr_j = d + rotate(cj, snj, shapes.tri_center[tj])
        if wp.length(ctr_i - ctr_j) <= ri + shapes.tri_radius[tj]:
            a = rotate(ci, sni, shapes.tri_a[ti])
            b = rotate(ci, sni, shapes.tri_b[ti])
            c = rotate(ci, sni, shapes.tri_c[ti])
            aj = d + rotate(cj, snj, shapes.tri_a[tj])
            bj = d + rotate(cj, snj, shapes.tri_b[tj])
            cj_ = d + rotate(cj, snj, shapes.tri_c[tj])
            out = not (separated(a, b, c, aj, bj, cj_) or separated(aj, bj, cj_, a, b, c))
    return out


@wp.func
def triangle_pair_sums(
    shapes: ShapeTable, ti: int, ci: wp.float64, sni: wp.float64, tj: int, cj: wp.float64, snj: wp.float64,
    d: wp.vec2d
) -> OverlapSums:
    """The overlap integrals of contact triangles ti (body i) and tj (body j, x_j = d), for a pair that
    triangle_pair_may_overlap let through (the clipping and the potential's integrals: the costly part), in
    OVERLAP_FORM."""
    a = rotate(ci, sni, shapes.tri_a[ti])
    b = rotate(ci, sni, shapes.tri_b[ti])
    c = rotate(ci, sni, shapes.tri_c[ti])
    aj = d + rotate(cj, snj, shapes.tri_a[tj])
    bj = d + rotate(cj, snj, shapes.tri_b[tj])
    cj_ = d + rotate(cj, snj, shapes.tri_c[tj])
    o = no_overlap()
    if wp.static(BOUNDARY_FORM):
        o = triangle_pair_boundary(a, b, c, aj, bj, cj_)
    else:
        o = triangle_pair_clipped(a, b, c, aj, bj, cj_)
    return o


@wp.func
def pieces_overlap(m1: vec6d, m2: vec6d, m3: vec6d, ga: wp.vec2d, ka: wp.float64, gb: wp.vec2d, kb: wp.float64,
                   gc: wp.vec2d, kc: wp.float64) -> OverlapSums:
    """The sums of a region cut by a triangle's three potential pieces (potential_pieces) into parts of moments
    m1, m2, m3: its area and moments and that triangle's potential integrals; none if its area is not positive."""
    o = no_overlap()
    m = m1 + m2 + m3
    if m[0] > wp.float64(0.0):
        o.area = m[0]
        o.s = wp.vec2d(m[1], m[2])
        o.sec = wp.vec3d(m[3], m[4], m[5])
        p = piece_integrals(m1, ga, ka) + piece_integrals(m2, gb, kb) + piece_integrals(m3, gc, kc)
        o.g = wp.vec2d(p[0], p[1])
        o.m = p[2]
        o.e = p[3]
    return o


@wp.func
def triangle_pair_boundary(a: wp.vec2d, b: wp.vec2d, c: wp.vec2d, aj: wp.vec2d, bj: wp.vec2d, cj_: wp.vec2d
                           ) -> OverlapSums:
    """triangle_pair_clipped's integrals from the overlap's boundary: each triangle's potential is linear on its
    three pieces (potential_pieces), so the integrals are those of the pieces' overlaps with the other triangle
    (triangle_overlap_moments), the first triangle's pieces also giving the overlap's own moments."""
    ga, ka, gb, kb, gc, kc, g_i = potential_pieces(a, b, c)
    o = pieces_overlap(triangle_overlap_moments(b, c, g_i, aj, bj, cj_),
                       triangle_overlap_moments(c, a, g_i, aj, bj, cj_),
                       triangle_overlap_moments(a, b, g_i, aj, bj, cj_), ga, ka, gb, kb, gc, kc)
    if o.area > wp.float64(0.0):  # less the second triangle's potential integrals (its force on the first)
        ha, la, hb, lb, hc, lc, g_j = potential_pieces(aj, bj, cj_)
        pj = (piece_integrals(triangle_overlap_moments(bj, cj_, g_j, a, b, c), ha, la)
              + piece_integrals(triangle_overlap_moments(cj_, aj, g_j, a, b, c), hb, lb)
              + piece_integrals(triangle_overlap_moments(aj, bj, g_j, a, b, c), hc, lc))
        o.g = wp.vec2d(o.g[0] - pj[0], o.g[1] - pj[1])
        o.m = o.m - pj[2]
        o.e = o.e + pj[3]
    return o


@wp.func
def triangle_pair_clipped(a: wp.vec2d, b: wp.vec2d, c: wp.vec2d, aj: wp.vec2d, bj: wp.vec2d, cj_: wp.vec2d
                          ) -> OverlapSums:
    """The overlap integrals of the CCW triangles abc and aj bj cj_ by clipping: the overlap polygon, its
    moments and each triangle's potential integrals over it."""
    o = no_overlap()
    px, py, n = triangle_poly(a, b, c)
    px, py, n = clip_by_triangle(px, py, n, aj, bj, cj_)
    if n >= 3:
        mo = poly_moments(px, py, n)
        if mo[0] > wp.float64(0.0):
            o.area = mo[0]
            o.s = wp.vec2d(mo[1], mo[2])
            o.sec = poly_second_moments(px, py, n)
            pi = potential_integrals(px, py, n, a, b, c)
            pj = potential_integrals(px, py, n, aj, bj, cj_)
            o.g = wp.vec2d(pi[0] - pj[0], pi[1] - pj[1])
            o.m = pi[2] - pj[2]
            o.e = pi[3] + pj[3]
    return o


@wp.func
def triangle_pair_overlap(
    shapes: ShapeTable, ti: int, ci: wp.float64, sni: wp.float64, tj: int, cj: wp.float64, snj: wp.float64,
    d: wp.vec2d, rj: wp.float64
) -> OverlapSums:
    """Contact triangle ti of body i against tj of body j (x_j = d), culled by bounding circles; area 0
    when they do not overlap."""
    o = no_overlap()
    if triangle_pair_may_overlap(shapes, ti, ci, sni, tj, cj, snj, d, rj):
        o = triangle_pair_sums(shapes, ti, ci, sni, tj, cj, snj, d)
    return o


@wp.func
def polygon_polygon(
    shapes: ShapeTable,
    si: int,
    ci: wp.float64,
    sni: wp.float64,
    sj: int,
    cj: wp.float64,
    snj: wp.float64,
    d: wp.vec2d,
    rj: wp.float64,
    p: ContactParams,
) -> ContactGeom:
    """Munjiza contact of two triangulated bodies (frame centred on x_i, x_j = d): sums over the
    overlaps of every pair of contact triangles, culled by bounding circles."""
    acc = no_overlap()
    ti0 = shapes.tri_start[si]
    tj0 = shapes.tri_start[sj]
    ntj = shapes.tri_count[sj]
    for ti in range(ti0, ti0 + shapes.tri_count[si]):
        for tj in range(tj0, tj0 + ntj):
            o = triangle_pair_overlap(shapes, ti, ci, sni, tj, cj, snj, d, rj)
            if o.area > wp.float64(0.0):
                acc = plus_overlap(acc, o)
    return overlap_potential(p.kp, p.zeta_poly, acc, d)


@wp.func
def wall_triangle_crosses(
    shapes: ShapeTable, ti: int, ci: wp.float64, sni: wp.float64, h: wp.float64, nw: wp.vec2d
) -> bool:
    """Whether contact triangle ti's bounding circle reaches past the wall (polygon_wall's cull)."""
    ctr = rotate(ci, sni, shapes.tri_center[ti])
    return wp.dot(ctr, nw) + h < shapes.tri_radius[ti]


@wp.func
def wall_triangle_sums(
    shapes: ShapeTable, ti: int, ci: wp.float64, sni: wp.float64, h: wp.float64, nw: wp.vec2d
) -> OverlapSums:
    """The overlap integrals of contact triangle ti with the wall (polygon_wall's terms; the wall's potential
    is zero, so only the triangle's own part), in OVERLAP_FORM."""
    a = rotate(ci, sni, shapes.tri_a[ti])
    b = rotate(ci, sni, shapes.tri_b[ti])
    c = rotate(ci, sni, shapes.tri_c[ti])
    o = no_overlap()
    if wp.static(BOUNDARY_FORM):
        o = wall_triangle_boundary(a, b, c, h, nw)
    else:
        o = wall_triangle_clipped(a, b, c, h, nw)
    return o


@wp.func
def wall_triangle_boundary(a: wp.vec2d, b: wp.vec2d, c: wp.vec2d, h: wp.float64, nw: wp.vec2d) -> OverlapSums:
    """wall_triangle_clipped's integrals from the boundary of the triangle's part past the wall, piece by piece of
    its potential (halfplane_overlap_moments)."""
    ga, ka, gb, kb, gc, kc, g_i = potential_pieces(a, b, c)
    return pieces_overlap(halfplane_overlap_moments(b, c, g_i, -nw, -h), halfplane_overlap_moments(c, a, g_i, -nw, -h),
                          halfplane_overlap_moments(a, b, g_i, -nw, -h), ga, ka, gb, kb, gc, kc)


@wp.func
def wall_triangle_clipped(a: wp.vec2d, b: wp.vec2d, c: wp.vec2d, h: wp.float64, nw: wp.vec2d) -> OverlapSums:
    """The part of the CCW triangle abc past the wall (where -nw . x - h >= 0) by clipping: its moments and the
    triangle's potential integrals over it."""
    o = no_overlap()
    px, py, n = triangle_poly(a, b, c)
    # keep the part beyond the wall: -nw . r - h >= 0
    px, py, n = clip_halfplane(px, py, n, -nw[0], -nw[1], -h)
    if n >= 3:
        mo = poly_moments(px, py, n)
        if mo[0] > wp.float64(0.0):
            o.area = mo[0]
            o.s = wp.vec2d(mo[1], mo[2])
            o.sec = poly_second_moments(px, py, n)
            pi = potential_integrals(px, py, n, a, b, c)
            o.g = wp.vec2d(pi[0], pi[1])
            o.m = pi[2]
            o.e = pi[3]
    return o


@wp.func
def polygon_wall(
    shapes: ShapeTable, si: int, ci: wp.float64, sni: wp.float64, h: wp.float64, nw: wp.vec2d, p: ContactParams
) -> ContactGeom:
    """Polygon i against the wall whose free side is ``(x - x_i) . nw >= -h`` (h = signed distance of
    x_i from the wall line, nw the unit normal into the domain); the wall's potential is zero."""
    acc = no_overlap()
    ti0 = shapes.tri_start[si]
    for ti in range(ti0, ti0 + shapes.tri_count[si]):
        if wall_triangle_crosses(shapes, ti, ci, sni, h, nw):
            o = wall_triangle_sums(shapes, ti, ci, sni, h, nw)
            if o.area > wp.float64(0.0):
                acc = plus_overlap(acc, o)
    return overlap_potential(p.kp, p.zeta_poly, acc, wp.vec2d())


@wp.func
def summed_potential(kp: wp.float64, zeta: wp.float64, sums: wp.array(dtype=wp.float64), idx: int, d: wp.vec2d
                     ) -> ContactGeom:
    """overlap_potential of the overlap integrals accumulated in entry idx of sums (add_sums)."""
    b = idx * OVERLAP_SUMS
    o = no_overlap()
    o.area = sums[b]
    o.s = wp.vec2d(sums[b + 1], sums[b + 2])
    o.sec = wp.vec3d(sums[b + 3], sums[b + 4], sums[b + 5])
    o.g = wp.vec2d(sums[b + 6], sums[b + 7])
    o.m = sums[b + 8]
    o.e = sums[b + 9]
    return overlap_potential(kp, zeta, o, d)


@wp.func
def disk_wall(r: wp.float64, h: wp.float64, nw: wp.vec2d, p: ContactParams) -> ContactGeom:
    g = ContactGeom()
    g.active = 0
    delta = r - h
    if delta > wp.float64(0.0):
        law = normal_law(delta, p.law, p.kn)
        g.active = 1
        g.n = -nw
        g.xc = -nw * (r - wp.float64(0.5) * delta)
        g.f_el = -nw * law[0]
        g.energy = law[1]
        g.k_eff = law[2]
        g.zeta = p.zeta_disk
        g.overlap = delta
    return g


@wp.func
def flip_geom(g: ContactGeom, d: wp.vec2d) -> ContactGeom:
    """A contact computed with the roles of i and j swapped (d = x_j - x_i of the wanted order)."""
    h = g
    h.n = -g.n
    h.xc = g.xc + d
    h.f_el = -g.f_el
    h.t_el_i = g.t_el_j
    h.t_el_j = g.t_el_i
    return h


@wp.func
def pair_geometry(
    shapes: ShapeTable,
    si: int,
    sj: int,
    d: wp.vec2d,
    thi: wp.float64,
    thj: wp.float64,
    p: ContactParams,
) -> ContactGeom:
    ki = shapes.kind[si]
    kj = shapes.kind[sj]
    g = ContactGeom()
    if ki == SHAPE_DISK and kj == SHAPE_DISK:
        g = disk_disk(d, shapes.radius[si], shapes.radius[sj], p)
    elif ki == SHAPE_DISK:
        g = flip_geom(polygon_disk(shapes, sj, wp.cos(thj), wp.sin(thj), -d, shapes.radius[si], p), d)
    elif kj == SHAPE_DISK:
        g = polygon_disk(shapes, si, wp.cos(thi), wp.sin(thi), d, shapes.radius[sj], p)
    else:
        g = polygon_polygon(
            shapes, si, wp.cos(thi), wp.sin(thi), sj, wp.cos(thj), wp.sin(thj), d, shapes.radius[sj], p
        )
    return g


@wp.func
def contact_response(
    g: ContactGeom,
    d: wp.vec2d,
    vi: wp.vec2d,
    wi: wp.float64,
    vj: wp.vec2d,
    wj: wp.float64,
    inv_mi: wp.float64,
    inv_mj: wp.float64,
    p: ContactParams,
    ft_old: wp.float64,
    dt: wp.float64,
):
    """Total contact force on j, torques on i and j, the new tangential spring force and its energy."""
    rci = g.xc
    rcj = g.xc - d
    vrel = (vj + wj * perp(rcj)) - (vi + wi * perp(rci))
    n = g.n
    t = perp(n)
    vn = wp.dot(vrel, n)
    vt = wp.dot(vrel, t)
    m_eff = wp.float64(1.0) / (inv_mi + inv_mj)
    cn = wp.float64(2.0) * g.zeta * wp.sqrt(g.k_eff * m_eff)
    fd = -cn * vn
    fn_total = wp.dot(g.f_el, n) + fd
    ft_spring = ft_old - p.kt * vt * dt
    ft = ft_spring - wp.float64(2.0) * p.zeta_t * wp.sqrt(p.kt * m_eff) * vt
    cap = p.mu * wp.max(fn_total, wp.float64(0.0))
    if wp.abs(ft) > cap:
        ft = wp.sign(ft) * cap
        ft_spring = ft
    f_extra = fd * n + ft * t
    fj = g.f_el + f_extra
    # the dashpot spread over the contact like the stiffness (density cn / L along the contact
    # line) also resists rocking: a couple -cn * spread * (omega_j - omega_i)
    couple = -cn * g.spread * (wj - wi)
    ti = g.t_el_i - cross2(rci, f_extra) - couple
    tj = g.t_el_j + cross2(rcj, f_extra) + couple
    e_t = wp.float64(0.0)
    if p.kt > wp.float64(0.0):
        e_t = ft_spring * ft_spring / (wp.float64(2.0) * p.kt)
    return fj, ti, tj, ft_spring, e_t


@wp.func
def respond_to_pair(
    slot: int,
    i: int,
    j: int,
    d: wp.vec2d,
    g: ContactGeom,
    inv_mass: wp.array(dtype=wp.float64),
    params: ContactParams,
    h: wp.float64,
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    ft_in: wp.array(dtype=wp.float64),
    pair_out: wp.array(dtype=wp.int32),
    ft_out: wp.array(dtype=wp.float64),
    energy_out: wp.array(dtype=wp.float64),
    overlap_out: wp.array(dtype=wp.float64),
    contact_force: wp.array(dtype=wp.vec2d),
    contact_torque: wp.array(dtype=wp.float64),
):
    """Pair slot ``slot`` (bodies i and j, x_j - x_i = d) with its contact geometry g: the forces added to both
    bodies' sums, the new history, energy and overlap written."""
    pair_out[slot] = j
    ft_new = wp.float64(0.0)
    e = wp.float64(0.0)
    ov = wp.float64(0.0)
    if g.active != 0:
        fj, ti, tj, fts, et = contact_response(
            g, d, v[i], omega[i], v[j], omega[j], inv_mass[i], inv_mass[j], params, ft_in[slot], h
        )
        wp.atomic_add(contact_force, j, fj)
        wp.atomic_add(contact_force, i, -fj)
        wp.atomic_add(contact_torque, i, ti)
        wp.atomic_add(contact_torque, j, tj)
        ft_new = fts
        e = g.energy + et
        ov = g.overlap
    ft_out[slot] = ft_new
    energy_out[slot] = e
    overlap_out[slot] = ov


@wp.func
def pair_forces_rows(
    i0: int,
    i1: int,
    max_pairs: int,
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    inv_mass: wp.array(dtype=wp.float64),
    params: ContactParams,
    h: wp.float64,
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    count_in: wp.array(dtype=wp.int32),
    pair_in: wp.array(dtype=wp.int32),
    ft_in: wp.array(dtype=wp.float64),
    count_out: wp.array(dtype=wp.int32),
    pair_out: wp.array(dtype=wp.int32),
    ft_out: wp.array(dtype=wp.float64),
    energy_out: wp.array(dtype=wp.float64),
    overlap_out: wp.array(dtype=wp.float64),
    contact_force: wp.array(dtype=wp.vec2d),
    contact_torque: wp.array(dtype=wp.float64),
    period: wp.vec2d,
):
    """The candidate pairs of rows i0..i1-1 (see dem_pair_forces)."""
    for i in range(i0, i1):
        cnt = count_in[i]
        count_out[i] = cnt
        xi = x[i]
        for k in range(cnt):
            slot = i * max_pairs + k
            j = pair_in[slot]
            d = min_image(x[j] - xi, period)
            g = pair_geometry(shapes, shape_id[i], shape_id[j], d, theta[i], theta[j], params)
            respond_to_pair(slot, i, j, d, g, inv_mass, params, h, v, omega, ft_in, pair_out, ft_out, energy_out,
                            overlap_out, contact_force, contact_torque)


# The pair stage split four ways, for a thread block whose threads outnumber the pairs (kernels/dem_serial.py):
# a polygon pair's triangle pairs are its costly part (16 clippings for two squares), and one thread doing
# them all in turn sets the stage's time. (1) each row's candidate slots go into one list (entry 0 counts
# them; whoever resets it must do so a stage ahead), (2) each (listed pair, triangle pair) takes the cheap
# tests and lists itself if it may overlap, (3) each listed triangle pair adds its overlap integrals into the
# pair's accumulator, (4) each listed pair turns them (or its disk geometry) into forces. Stages 2 and 3 are
# apart because a GPU warp runs its threads' branches one after the other: with most triangle pairs culled, a
# warp whose threads each held one overlapping pair among culled ones would clip once per such thread; listed
# together, 32 overlapping pairs clip at once. In one thread the sums come in the order of polygon_polygon
# and pair_forces_rows, so the result is theirs bit for bit.


@wp.func
def both_polygons(shapes: ShapeTable, si: int, sj: int) -> bool:
    """Whether shapes si and sj are both polygons: their contact is the sum over their triangle pairs."""
    return shapes.kind[si] != SHAPE_DISK and shapes.kind[sj] != SHAPE_DISK


@wp.func
def list_pair_rows(
    i: int,
    max_pairs: int,
    theta: wp.array(dtype=wp.float64),
    count_in: wp.array(dtype=wp.int32),
    count_out: wp.array(dtype=wp.int32),
    pair_list: wp.array(dtype=wp.int32),
    pair_sums: wp.array(dtype=wp.float64),
    body_rot: wp.array(dtype=wp.vec2d),
):
    """Row i's candidate slots appended to pair_list (entry 0 the count), their accumulators zeroed; body i's
    (cos, sin) of its angle into body_rot, for the triangle pairs (a float64 sine is dear on a GPU)."""
    body_rot[i] = wp.vec2d(wp.cos(theta[i]), wp.sin(theta[i]))
    cnt = count_in[i]
    count_out[i] = cnt
    idx0 = wp.atomic_add(pair_list, 0, cnt)  # (one atomic a row: each returns only after a round trip)
    for k in range(cnt):
        pair_list[1 + idx0 + k] = i * max_pairs + k
    clear_sums(pair_sums, idx0, idx0 + cnt)


@wp.func
def listed_pair(
    idx: int, max_pairs: int, pair_list: wp.array(dtype=wp.int32), pair_in: wp.array(dtype=wp.int32),
    x: wp.array(dtype=wp.vec2d), period: wp.vec2d
):
    """Listed pair idx: its slot, bodies i and j, and d = x_j - x_i (j's image nearest to i)."""
    slot = pair_list[1 + idx]
    i = slot // max_pairs
    j = pair_in[slot]
    return slot, i, j, min_image(x[j] - x[i], period)


@wp.func
def triangle_pair_item(w: int, tri_max: int, max_pairs: int, shapes: ShapeTable, shape_id: wp.array(dtype=wp.int32),
                       x: wp.array(dtype=wp.vec2d), pair_in: wp.array(dtype=wp.int32),
                       pair_list: wp.array(dtype=wp.int32), period: wp.vec2d):
    """Work item w = (listed pair, triangle ti, triangle tj) of tri_max^2 per pair: the pair's index in the list,
    bodies i and j, d = x_j - x_i, the two triangles' indices in the shape table, and whether the item is real
    (both bodies polygons with those triangles)."""
    per_pair = tri_max * tri_max
    idx = w // per_pair
    ti = (w - idx * per_pair) // tri_max
    tj = w - idx * per_pair - ti * tri_max
    slot, i, j, d = listed_pair(idx, max_pairs, pair_list, pair_in, x, period)
    si = shape_id[i]
    sj = shape_id[j]
    real = bool(False)
    if both_polygons(shapes, si, sj):
        real = ti < shapes.tri_count[si] and tj < shapes.tri_count[sj]
    return idx, i, j, d, shapes.tri_start[si] + ti, shapes.tri_start[sj] + tj, real


@wp.func
def add_sums(pair_sums: wp.array(dtype=wp.float64), idx: int, o: OverlapSums):
    """A triangle pair's overlap integrals added to listed pair idx's accumulator."""
    b = idx * OVERLAP_SUMS
    wp.atomic_add(pair_sums, b, o.area)
    wp.atomic_add(pair_sums, b + 1, o.s[0])
    wp.atomic_add(pair_sums, b + 2, o.s[1])
    wp.atomic_add(pair_sums, b + 3, o.sec[0])
    wp.atomic_add(pair_sums, b + 4, o.sec[1])
    wp.atomic_add(pair_sums, b + 5, o.sec[2])
    wp.atomic_add(pair_sums, b + 6, o.g[0])
    wp.atomic_add(pair_sums, b + 7, o.g[1])
    wp.atomic_add(pair_sums, b + 8, o.m)
    wp.atomic_add(pair_sums, b + 9, o.e)


@wp.func
def add_triangle_pair_sums(shapes: ShapeTable, idx: int, ti: int, rot_i: wp.vec2d, tj: int, rot_j: wp.vec2d,
                           d: wp.vec2d, pair_sums: wp.array(dtype=wp.float64)):
    """Triangles ti and tj's overlap integrals (bodies at cos, sin rot_i and rot_j, x_j - x_i = d) added to listed
    pair idx's accumulator."""
    o = triangle_pair_sums(shapes, ti, rot_i[0], rot_i[1], tj, rot_j[0], rot_j[1], d)
    if o.area > wp.float64(0.0):
        add_sums(pair_sums, idx, o)


@wp.func
def cull_triangle_pair(
    w: int,
    tri_max: int,
    max_pairs: int,
    n_slots: int,
    tri_cap: int,
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    x: wp.array(dtype=wp.vec2d),
    body_rot: wp.array(dtype=wp.vec2d),
    pair_in: wp.array(dtype=wp.int32),
    pair_list: wp.array(dtype=wp.int32),
    pair_sums: wp.array(dtype=wp.float64),
    period: wp.vec2d,
):
    """Work item w (triangle_pair_item): the cheap tests; an item that passes goes into the list of overlapping
    triangle pairs (pair_list past the listed pairs: its count at 1 + n_slots, then room for tri_cap items),
    whose clippings add_overlapping_triangles does in a stage of their own, so that a warp's threads take the
    costly path together instead of one after the other. An item the list has no room for is added here."""
    idx, i, j, d, ti, tj, real = triangle_pair_item(w, tri_max, max_pairs, shapes, shape_id, x, pair_in, pair_list,
                                                    period)
    if real:
        ri = body_rot[i]
        rj = body_rot[j]
        if triangle_pair_may_overlap(shapes, ti, ri[0], ri[1], tj, rj[0], rj[1], d, shapes.radius[shape_id[j]]):
            e = wp.atomic_add(pair_list, 1 + n_slots, 1)
            if e < tri_cap:
                pair_list[2 + n_slots + e] = w
            else:
                add_triangle_pair_sums(shapes, idx, ti, ri, tj, rj, d, pair_sums)


@wp.func
def add_overlapping_triangles(
    e: int,
    tri_max: int,
    max_pairs: int,
    n_slots: int,
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    x: wp.array(dtype=wp.vec2d),
    body_rot: wp.array(dtype=wp.vec2d),
    pair_in: wp.array(dtype=wp.int32),
    pair_list: wp.array(dtype=wp.int32),
    pair_sums: wp.array(dtype=wp.float64),
    period: wp.vec2d,
):
    """Entry e of the overlapping triangle pairs (cull_triangle_pair): their overlap integrals added to the
    pair's accumulator."""
    w = pair_list[2 + n_slots + e]
    idx, i, j, d, ti, tj, real = triangle_pair_item(w, tri_max, max_pairs, shapes, shape_id, x, pair_in, pair_list,
                                                    period)
    add_triangle_pair_sums(shapes, idx, ti, body_rot[i], tj, body_rot[j], d, pair_sums)


@wp.func
def cull_wall_triangles(
    b: int,
    tri_max: int,
    list_at: int,
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    n_walls: int,
    wall_point: wp.array(dtype=wp.vec2d),
    wall_normal: wp.array(dtype=wp.vec2d),
    x: wp.array(dtype=wp.vec2d),
    body_rot: wp.array(dtype=wp.vec2d),
    pair_list: wp.array(dtype=wp.int32),
):
    """Polygon b's contact triangles that may cross a wall (polygon_wall's culls, as kick_bodies calls it) listed
    as (b n_walls + wall) tri_max + triangle at pair_list[list_at + 1 + k], the count at list_at: their clippings
    (add_wall_triangle) then share a stage with the triangle pairs'."""
    sid = shape_id[b]
    if shapes.kind[sid] != SHAPE_DISK:
        rot = body_rot[b]
        xb = x[b]
        t0 = shapes.tri_start[sid]
        for w in range(n_walls):
            nw = wall_normal[w]
            h = wp.dot(xb - wall_point[w], nw)
            if h < shapes.radius[sid]:
                for t in range(shapes.tri_count[sid]):
                    if wall_triangle_crosses(shapes, t0 + t, rot[0], rot[1], h, nw):
                        k = wp.atomic_add(pair_list, list_at, 1)
                        pair_list[list_at + 1 + k] = (b * n_walls + w) * tri_max + t


@wp.func
def add_wall_triangle(
    e: int,
    tri_max: int,
    list_at: int,
    sums_at: int,
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    n_walls: int,
    wall_point: wp.array(dtype=wp.vec2d),
    wall_normal: wp.array(dtype=wp.vec2d),
    x: wp.array(dtype=wp.vec2d),
    body_rot: wp.array(dtype=wp.vec2d),
    pair_list: wp.array(dtype=wp.int32),
    pair_sums: wp.array(dtype=wp.float64),
):
    """Entry e of cull_wall_triangles' list: the triangle's overlap with the wall added to accumulator
    sums_at + b n_walls + wall of pair_sums (kick_bodies turns it into the contact)."""
    u = pair_list[list_at + 1 + e]
    bw = u // tri_max
    b = bw // n_walls
    w = bw - b * n_walls
    nw = wall_normal[w]
    rot = body_rot[b]
    o = wall_triangle_sums(shapes, shapes.tri_start[shape_id[b]] + u - bw * tri_max, rot[0], rot[1],
                           wp.dot(x[b] - wall_point[w], nw), nw)
    if o.area > wp.float64(0.0):
        add_sums(pair_sums, sums_at + bw, o)


@wp.func
def finish_listed_pair(
    idx: int,
    max_pairs: int,
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    inv_mass: wp.array(dtype=wp.float64),
    params: ContactParams,
    h: wp.float64,
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    pair_in: wp.array(dtype=wp.int32),
    ft_in: wp.array(dtype=wp.float64),
    pair_list: wp.array(dtype=wp.int32),
    pair_sums: wp.array(dtype=wp.float64),
    pair_out: wp.array(dtype=wp.int32),
    ft_out: wp.array(dtype=wp.float64),
    energy_out: wp.array(dtype=wp.float64),
    overlap_out: wp.array(dtype=wp.float64),
    contact_force: wp.array(dtype=wp.vec2d),
    contact_torque: wp.array(dtype=wp.float64),
    period: wp.vec2d,
):
    """Listed pair idx: a polygon pair's contact from its accumulated overlap integrals, any other pair's
    from pair_geometry; then its response (respond_to_pair)."""
    slot, i, j, d = listed_pair(idx, max_pairs, pair_list, pair_in, x, period)
    si = shape_id[i]
    sj = shape_id[j]
    g = ContactGeom()
    if both_polygons(shapes, si, sj):
        g = summed_potential(params.kp, params.zeta_poly, pair_sums, idx, d)
    else:
        g = pair_geometry(shapes, si, sj, d, theta[i], theta[j], params)
    respond_to_pair(slot, i, j, d, g, inv_mass, params, h, v, omega, ft_in, pair_out, ft_out, energy_out,
                    overlap_out, contact_force, contact_torque)


@wp.kernel
def dem_pair_forces(
    n_bodies: int,
    chunk: int,
    max_pairs: int,
    # Model:
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    inv_mass: wp.array(dtype=wp.float64),
    params: ContactParams,
    dt: wp.array(dtype=wp.float64),
    # State in:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    count_in: wp.array(dtype=wp.int32),
    pair_in: wp.array(dtype=wp.int32),
    ft_in: wp.array(dtype=wp.float64),
    # State out:
    count_out: wp.array(dtype=wp.int32),
    pair_out: wp.array(dtype=wp.int32),
    ft_out: wp.array(dtype=wp.float64),
    energy_out: wp.array(dtype=wp.float64),
    overlap_out: wp.array(dtype=wp.float64),
    contact_force: wp.array(dtype=wp.vec2d),
    contact_torque: wp.array(dtype=wp.float64),
    period: wp.vec2d,
):
    """Every candidate pair (i, j > i) in body i's row of slots: narrow phase, force, history (j at its
    periodic image nearest to i)."""
    i0 = wp.tid() * chunk
    pair_forces_rows(i0, wp.min(i0 + chunk, n_bodies), max_pairs, shapes, shape_id, inv_mass, params, dt[0], x, theta,
                     v, omega, count_in, pair_in, ft_in, count_out, pair_out, ft_out, energy_out, overlap_out,
                     contact_force, contact_torque, period)
