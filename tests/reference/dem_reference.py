"""Slow, obvious NumPy reference of the DEM contact laws (for checking the Warp kernels).

The polygon law is evaluated in the paper's own form, independently of the kernels' area
integrals: ``F_c = kp * boundary integral over the overlap of n (phi_c - phi_t) dS`` and the torque
``kp * boundary integral of ((x - x_c) x n) (phi_c - phi_t) dS`` (the 2D identity
``integral of r x grad(phi) dA = boundary integral of (r x n) phi dS``). The overlap is taken convex
part by convex part (shapes.Polygon.convex_parts); each boundary edge is split at every crossing
with the lines where a potential has a kink (triangle edges and the segments from each triangle's
centroid to its vertices), so that the potentials are linear on each piece and a 2-point Gauss
rule is exact. phi at a point is ``3 min(barycentric coordinates)`` of the contact triangle holding it.
"""

from __future__ import annotations

import math

import numpy as np

from rcfdem_warp.shapes import Disk, Polygon


def rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def clip_convex(poly: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Keep the part of a convex polygon left of the directed line a -> b."""
    out = []
    n = len(poly)
    for k in range(n):
        p, q = poly[k - 1], poly[k]
        sp, sq = cross(b - a, p - a), cross(b - a, q - a)
        if (sq >= 0) != (sp >= 0):
            t = sp / (sp - sq)
            out.append(p + t * (q - p))
        if sq >= 0:
            out.append(q)
    return np.array(out).reshape(-1, 2)


def convex_intersection(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    out = p
    for k in range(len(q)):
        if len(out) == 0:
            break
        out = clip_convex(out, q[k], q[(k + 1) % len(q)])
    return out


class WorldPolygon:
    """A polygon body placed in the world: its convex parts and contact triangles."""

    def __init__(self, shape: Polygon, position, angle: float):
        R = rot(angle)
        x = np.asarray(position, dtype=np.float64)
        self.x = x
        self.parts = [part @ R.T + x for part in shape.convex_parts]
        self.tris = [t @ R.T + x for t in shape.contact_triangles]

    def phi(self, p: np.ndarray) -> float:
        best = 0.0
        for a, b, c in self.tris:
            area2 = cross(b - a, c - a)
            la = cross(c - b, p - b) / area2
            lb = cross(a - c, p - c) / area2
            lc = cross(b - a, p - a) / area2
            lam = min(la, lb, lc)
            if lam >= -1e-12:
                best = max(best, 3.0 * max(lam, 0.0))
        return best

    def kink_segments(self):
        for a, b, c in self.tris:
            g = (a + b + c) / 3.0
            yield from ((a, b), (b, c), (c, a), (g, a), (g, b), (g, c))


def _segment_params(p0, p1, segs) -> list[float]:
    """Parameters t in (0, 1) where p0 + t (p1 - p0) crosses any of the segments."""
    d = p1 - p0
    ts = []
    for a, b in segs:
        e = b - a
        den = cross(d, e)
        if abs(den) < 1e-300:
            continue
        t = cross(a - p0, e) / den
        u = cross(a - p0, d) / den
        if 1e-14 < t < 1 - 1e-14 and -1e-12 <= u <= 1 + 1e-12:
            ts.append(t)
    return ts


def boundary_integrals(region: np.ndarray, phi, segs, origin: np.ndarray):
    """(boundary integral of n phi dS, of ((x - origin) x n) phi dS) over a CCW convex region."""
    g = np.array([-1.0, 1.0]) / math.sqrt(3.0) * 0.5 + 0.5  # 2-point Gauss on [0, 1]
    f = np.zeros(2)
    m = 0.0
    for k in range(len(region)):
        p0, p1 = region[k], region[(k + 1) % len(region)]
        d = p1 - p0
        length = float(np.linalg.norm(d))
        if length == 0.0:
            continue
        nrm = np.array([d[1], -d[0]]) / length  # outward for CCW
        ts = sorted(set([0.0, 1.0] + _segment_params(p0, p1, segs)))
        for t0, t1 in zip(ts[:-1], ts[1:]):
            for gq in g:
                t = t0 + (t1 - t0) * gq
                x = p0 + t * d
                w = 0.5 * (t1 - t0) * length
                val = phi(x)
                f += w * val * nrm
                m += w * val * cross(x - origin, nrm)
    return f, m


def polygon_polygon(shape_i: Polygon, xi, thi, shape_j: Polygon, xj, thj, kp: float):
    """Munjiza force on i and torques on i and j (about their centroids); force on j is -F_i."""
    bi = WorldPolygon(shape_i, xi, thi)
    bj = WorldPolygon(shape_j, xj, thj)
    segs = list(bi.kink_segments()) + list(bj.kink_segments())

    def dphi(p):
        return bi.phi(p) - bj.phi(p)

    f = np.zeros(2)
    m = 0.0
    for pa in bi.parts:
        for pb in bj.parts:
            region = convex_intersection(pa, pb)
            if len(region) < 3:
                continue
            ff, mm = boundary_integrals(region, dphi, segs, bi.x)
            f += ff
            m += mm
    fi = kp * f
    ti = kp * m
    tj = -ti + cross(bj.x - bi.x, fi)  # torque of the opposite distribution about x_j
    return fi, ti, tj


def polygon_wall(shape: Polygon, x, th, point, normal, kp: float):
    """Force and torque on a polygon from a wall (domain side (y - point) . normal >= 0, phi_wall = 0)."""
    b = WorldPolygon(shape, x, th)
    n = np.asarray(normal, dtype=np.float64)
    p = np.asarray(point, dtype=np.float64)
    t = np.array([-n[1], n[0]])
    f = np.zeros(2)
    m = 0.0
    for part in b.parts:
        # keep the part beyond the wall: left of the line running along t = perp(n) is the -n side
        region = clip_convex(part, p, p + t)
        if len(region) < 3:
            continue
        ff, mm = boundary_integrals(region, b.phi, list(b.kink_segments()), b.x)
        f += ff
        m += mm
    return kp * f, kp * m


def normal_law(delta: float, kn: float, law: str = "linear"):
    if law == "hertz":
        return kn * delta**1.5, kn * math.sqrt(delta)
    return kn * delta, kn


def disk_disk(ri, xi, rj, xj, kn, law="linear"):
    """(active, n from i to j, overlap, elastic force on j, contact point)."""
    d = np.asarray(xj, float) - np.asarray(xi, float)
    dist = float(np.linalg.norm(d))
    delta = ri + rj - dist
    if delta <= 0:
        return False, None, 0.0, np.zeros(2), None
    n = d / dist
    fn, _ = normal_law(delta, kn, law)
    return True, n, delta, fn * n, np.asarray(xi, float) + n * (ri - 0.5 * delta)


def polygon_disk(shape: Polygon, xp, thp, r, xd, kn, law="linear"):
    """(active, n from polygon to disk, depth, elastic force on the disk, contact point)."""
    R = rot(thp)
    q = R.T @ (np.asarray(xd, float) - np.asarray(xp, float))
    v = shape.vertices
    best, closest = np.inf, None
    for k in range(len(v)):
        a, b = v[k], v[(k + 1) % len(v)]
        e = b - a
        t = np.clip(np.dot(q - a, e) / np.dot(e, e), 0, 1)
        c = a + t * e
        dd = float(np.linalg.norm(q - c))
        if dd < best:
            best, closest = dd, c
    inside = bool(shape.contains(q)[0])
    depth = r + best if inside else r - best
    if depth <= 0:
        return False, None, 0.0, np.zeros(2), None
    nb = (closest - q) / best if inside else (q - closest) / best
    n = R @ nb
    fn, _ = normal_law(depth, kn, law)
    xc = np.asarray(xd, float) - n * (r - 0.5 * depth)
    return True, n, depth, fn * n, xc


def pair_elastic(shape_i, xi, thi, shape_j, xj, thj, kn, kp, law="linear"):
    """Elastic contact force on j and torques on i, j for any pair of shapes (reference)."""
    xi = np.asarray(xi, float)
    xj = np.asarray(xj, float)
    if isinstance(shape_i, Disk) and isinstance(shape_j, Disk):
        act, n, delta, fj, xc = disk_disk(shape_i.radius, xi, shape_j.radius, xj, kn, law)
        return fj, 0.0, 0.0
    if isinstance(shape_i, Polygon) and isinstance(shape_j, Disk):
        act, n, delta, fj, xc = polygon_disk(shape_i, xi, thi, shape_j.radius, xj, kn, law)
        if not act:
            return np.zeros(2), 0.0, 0.0
        return fj, -cross(xc - xi, fj), 0.0
    if isinstance(shape_i, Disk) and isinstance(shape_j, Polygon):
        fi, ti, tj = pair_elastic(shape_j, xj, thj, shape_i, xi, thi, kn, kp, law)
        return -fi, tj, ti
    fi, ti, tj = polygon_polygon(shape_i, xi, thi, shape_j, xj, thj, kp)
    return -fi, ti, tj


def tangential_update(ft_old, vt, dt, kt, ct, mu, fn):
    """The paper's incremental law (scalar along t = perp(n)): returns (force, new spring state)."""
    spring = ft_old - kt * vt * dt
    f = spring - ct * vt
    cap = mu * max(fn, 0.0)
    if abs(f) > cap:
        f = math.copysign(cap, f)
        spring = f
    return f, spring


def overlap_area_centroid(shape_i: Polygon, xi, thi, shape_j: Polygon, xj, thj):
    """(area, centroid) of the overlap of two polygon bodies (union of convex part overlaps)."""
    bi = WorldPolygon(shape_i, xi, thi)
    bj = WorldPolygon(shape_j, xj, thj)
    area, first = 0.0, np.zeros(2)
    for pa in bi.parts:
        for pb in bj.parts:
            reg = convex_intersection(pa, pb)
            if len(reg) < 3:
                continue
            x0, y0 = reg[:, 0], reg[:, 1]
            x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
            c = x0 * y1 - x1 * y0
            area += 0.5 * c.sum()
            first += np.array([((x0 + x1) * c).sum(), ((y0 + y1) * c).sum()]) / 6.0
    return area, (first / area if area > 0 else None)
