"""Rigid-body shape descriptions shared by the DEM and the immersed boundary method.

Two kinds of shape exist: :class:`Disk` and :class:`Polygon` (any simple polygon; helpers
:func:`regular_polygon`, :func:`rectangle`, :func:`square`). Every shape lives in its *body frame*,
whose origin is the shape's centroid: a polygon given about any origin is recentred on its
centroid, and the offset is kept in :attr:`Polygon.centroid` (where the centroid lay in the input
coordinates). Everything else (vertices, outline points, triangles) is in the body frame.

Per shape:

- ``area`` (m^2 per unit span in 2D), ``centroid`` (m, input coordinates),
  ``polar_moment_per_density`` (m^4: the second moment of area about the centroid,
  ``J = integral of |x - c|^2 dA``; the moment of inertia is ``density * J``),
  ``bounding_radius`` (m, about the centroid), ``perimeter`` (m);
- ``outline_points(spacing, retract=0.0)``: IBM marker positions with arc-length weights and
  outward normals (:class:`Outline`);
- polygons also give ``triangles`` (an ear-clipping triangulation), ``convex_parts``
  (Hertel-Mehlhorn merge of that triangulation) and ``contact_triangles`` (each convex part
  triangulated from its own centroid: the DEM's Munjiza potential lives on these).

Errors are :class:`rcfdem_warp.errors.ConfigError` naming the parameter and the value.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .errors import ConfigError

log = logging.getLogger("rcfdem_warp")

__all__ = [
    "Disk",
    "Outline",
    "Polygon",
    "Shape",
    "rectangle",
    "regular_polygon",
    "shape_from_dict",
    "square",
]

_REL_TOL = 1e-12  # relative tolerance (to the polygon's size) for collinearity and degeneracy tests


class Outline(NamedTuple):
    """IBM markers on a shape's outline, in body coordinates (origin at the centroid).

    points:  (n, 2) marker positions (m)
    weights: (n,)   arc length each marker stands for (m); they sum to the length of the closed
             curve through the markers (for a disk: the retracted circle, exactly)
    normals: (n, 2) unit outward normals (at a polygon corner: the bisector of the two edge normals)
    """

    points: np.ndarray
    weights: np.ndarray
    normals: np.ndarray


def _check_positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} = {value!r} is not allowed: must be a positive finite number (m)") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name} = {value!r} is not allowed: must be a positive finite number (m)")
    return v


def _check_spacing_retract(spacing, retract) -> tuple[float, float]:
    spacing = _check_positive("spacing", spacing)
    try:
        retract = float(retract)
    except (TypeError, ValueError):
        raise ConfigError(f"retract = {retract!r} is not allowed: must be a finite number >= 0 (m)") from None
    if not (math.isfinite(retract) and retract >= 0.0):
        raise ConfigError(f"retract = {retract!r} is not allowed: must be a finite number >= 0 (m)")
    return spacing, retract


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


class Shape:
    """Common interface of :class:`Disk` and :class:`Polygon` (see the module docstring)."""

    kind: str = ""

    @property
    def area(self) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def mass(self, density: float) -> float:
        """Mass per unit span (kg/m) for a density (kg/m^3)."""
        return float(density) * self.area

    def moment_of_inertia(self, density: float) -> float:
        """Moment of inertia about the centroid per unit span (kg m) for a density (kg/m^3)."""
        return float(density) * self.polar_moment_per_density

    def world_points(self, points: np.ndarray, position, angle: float) -> np.ndarray:
        """Map body-frame points to the world for a body at ``position`` (its centroid) and ``angle`` (rad)."""
        c, s = math.cos(angle), math.sin(angle)
        p = np.asarray(points, dtype=np.float64)
        rot = np.array([[c, -s], [s, c]])
        return p @ rot.T + np.asarray(position, dtype=np.float64)


@dataclass(frozen=True, eq=True)
class Disk(Shape):
    """A disk of ``radius`` (m), centred on its centroid."""

    radius: float
    kind = "disk"

    def __post_init__(self):
        object.__setattr__(self, "radius", _check_positive("radius", self.radius))

    @property
    def area(self) -> float:
        return math.pi * self.radius**2

    @property
    def centroid(self) -> np.ndarray:
        return np.zeros(2)

    @property
    def polar_moment_per_density(self) -> float:
        return 0.5 * math.pi * self.radius**4

    @property
    def bounding_radius(self) -> float:
        return self.radius

    @property
    def perimeter(self) -> float:
        return 2.0 * math.pi * self.radius

    @property
    def is_convex(self) -> bool:
        return True

    def contains(self, points) -> np.ndarray:
        """Whether body-frame points lie inside (or on) the disk."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        return np.einsum("ij,ij->i", p, p) <= self.radius**2 * (1.0 + 1e-14)

    def outline_points(self, spacing: float, retract: float = 0.0) -> Outline:
        """Markers on the circle of radius ``radius - retract``, equally spaced, at most ``spacing`` apart.

        The count is ``ceil(2 pi R / spacing)`` with the unretracted radius R, so the arc between
        two markers is at most ``spacing`` on the outline and shorter on the retracted circle.
        Weights are the retracted circle's arc length per marker.
        """
        spacing, retract = _check_spacing_retract(spacing, retract)
        if retract >= self.radius:
            raise ConfigError(
                f"retract = {retract!r} is not allowed: must be smaller than the disk radius {self.radius!r} m"
            )
        n = max(3, math.ceil(self.perimeter / spacing - 1e-12))
        theta = 2.0 * math.pi * np.arange(n) / n
        normals = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        r = self.radius - retract
        weights = np.full(n, 2.0 * math.pi * r / n)
        return Outline(points=r * normals, weights=weights, normals=normals)

    def to_dict(self) -> dict:
        return {"kind": "disk", "radius": self.radius}


# ---------------------------------------------------------------------------------------------
# polygon geometry helpers (NumPy, host side)


def _cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _area_centroid_moment(v: np.ndarray) -> tuple[float, np.ndarray, float]:
    """Area, centroid and polar second moment about the origin of a CCW polygon (shoelace sums)."""
    x0, y0 = v[:, 0], v[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    c = x0 * y1 - x1 * y0
    area = 0.5 * float(np.sum(c))
    cx = float(np.sum((x0 + x1) * c)) / (6.0 * area)
    cy = float(np.sum((y0 + y1) * c)) / (6.0 * area)
    ixx = float(np.sum((y0 * y0 + y0 * y1 + y1 * y1) * c)) / 12.0  # integral of y^2
    iyy = float(np.sum((x0 * x0 + x0 * x1 + x1 * x1) * c)) / 12.0  # integral of x^2
    return area, np.array([cx, cy]), ixx + iyy


def _segments_intersect(p1, p2, q1, q2, tol: float) -> bool:
    """Closed segments p1p2 and q1q2 intersect (touching counts), with a length tolerance."""

    def orient(a, b, c):
        return _cross(b - a, c - a)

    def on_segment(a, b, c):  # c collinear with ab: is it within the box of ab?
        return (
            min(a[0], b[0]) - tol <= c[0] <= max(a[0], b[0]) + tol
            and min(a[1], b[1]) - tol <= c[1] <= max(a[1], b[1]) + tol
        )

    d1 = orient(q1, q2, p1)
    d2 = orient(q1, q2, p2)
    d3 = orient(p1, p2, q1)
    d4 = orient(p1, p2, q2)
    scale_q = float(np.linalg.norm(q2 - q1)) * tol
    scale_p = float(np.linalg.norm(p2 - p1)) * tol
    if ((d1 > scale_q and d2 < -scale_q) or (d1 < -scale_q and d2 > scale_q)) and (
        (d3 > scale_p and d4 < -scale_p) or (d3 < -scale_p and d4 > scale_p)
    ):
        return True
    if abs(d1) <= scale_q and on_segment(q1, q2, p1):
        return True
    if abs(d2) <= scale_q and on_segment(q1, q2, p2):
        return True
    if abs(d3) <= scale_p and on_segment(p1, p2, q1):
        return True
    if abs(d4) <= scale_p and on_segment(p1, p2, q2):
        return True
    return False


def _self_intersection(v: np.ndarray, tol: float):
    """First pair of edges (i, j) that intersect in a way a simple polygon's edges cannot, else None."""
    n = len(v)
    for i in range(n):
        a0, a1 = v[i], v[(i + 1) % n]
        for j in range(i + 1, n):
            b0, b1 = v[j], v[(j + 1) % n]
            adjacent = j == i + 1 or (i == 0 and j == n - 1)
            if adjacent:
                # adjacent edges share one vertex; they must not fold back onto each other
                shared = a1 if j == i + 1 else a0
                other_a = a0 if j == i + 1 else a1
                other_b = b1 if j == i + 1 else b0
                da, db = other_a - shared, other_b - shared
                if abs(_cross(da, db)) <= tol * np.linalg.norm(da) * np.linalg.norm(db) and float(np.dot(da, db)) > 0:
                    return i, j
                continue
            if _segments_intersect(a0, a1, b0, b1, tol):
                return i, j
    return None


def _segment_distances(P: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(n_points, n_edges) distances from points P to the closed polygon's edges v[i] -> v[i+1]."""
    a = v[None, :, :]
    e = (np.roll(v, -1, axis=0) - v)[None, :, :]
    w = P[:, None, :] - a
    t = np.clip(np.sum(w * e, axis=2) / np.sum(e * e, axis=2), 0.0, 1.0)
    return np.linalg.norm(w - t[:, :, None] * e, axis=2)


def _point_in_triangle(p, a, b, c, tol: float) -> bool:
    """p strictly inside or on the boundary of CCW triangle abc (within tol)."""
    return _cross(b - a, p - a) >= -tol and _cross(c - b, p - b) >= -tol and _cross(a - c, p - c) >= -tol


def _ear_clip(v: np.ndarray, tol_area: float) -> np.ndarray:
    """Triangulate a simple CCW polygon by ear clipping; (n-2, 3) vertex indices, zero-area ears dropped."""
    idx = list(range(len(v)))
    tris: list[tuple[int, int, int]] = []
    guard = 0
    while len(idx) > 3:
        guard += 1
        if guard > 10 * len(v) ** 2:  # pragma: no cover - a simple polygon always has an ear
            raise ConfigError("vertices: ear clipping failed; is the polygon simple?")
        m = len(idx)
        best = None
        for k in range(m):
            ia, ib, ic = idx[k - 1], idx[k], idx[(k + 1) % m]
            a, b, c = v[ia], v[ib], v[ic]
            area2 = _cross(b - a, c - a)
            if area2 <= tol_area:
                continue  # reflex or collinear: not a proper ear
            inside = False
            for other in idx:
                if other in (ia, ib, ic):
                    continue
                p = v[other]
                if _point_in_triangle(p, a, b, c, tol_area * 1e-3) and not (
                    np.allclose(p, a) or np.allclose(p, b) or np.allclose(p, c)
                ):
                    inside = True
                    break
            if not inside:
                best = k
                break
        if best is None:
            # only collinear vertices left to clip: remove one without emitting a triangle
            for k in range(m):
                a, b, c = v[idx[k - 1]], v[idx[k]], v[idx[(k + 1) % m]]
                if abs(_cross(b - a, c - a)) <= tol_area:
                    best = k
                    break
            if best is None:  # pragma: no cover
                raise ConfigError("vertices: ear clipping failed; is the polygon simple?")
            idx.pop(best)
            continue
        ia, ib, ic = idx[best - 1], idx[best], idx[(best + 1) % len(idx)]
        tris.append((ia, ib, ic))
        idx.pop(best)
    a, b, c = v[idx[0]], v[idx[1]], v[idx[2]]
    if _cross(b - a, c - a) > tol_area:
        tris.append((idx[0], idx[1], idx[2]))
    return np.array(tris, dtype=np.int64)


def _is_convex_cycle(v: np.ndarray, cycle: list[int], tol: float) -> bool:
    m = len(cycle)
    for k in range(m):
        a, b, c = v[cycle[k - 1]], v[cycle[k]], v[cycle[(k + 1) % m]]
        if _cross(b - a, c - b) < -tol:
            return False
    return True


def _hertel_mehlhorn(v: np.ndarray, tris: np.ndarray, tol: float) -> list[list[int]]:
    """Merge triangles across diagonals while the union stays convex (at most 4x the optimal count)."""
    parts: list[list[int]] = [list(map(int, t)) for t in tris]
    merged = True
    while merged:
        merged = False
        for p in range(len(parts)):
            for q in range(p + 1, len(parts)):
                P, Q = parts[p], parts[q]
                # find a directed edge a->b of P that Q has as b->a
                for k in range(len(P)):
                    a, b = P[k], P[(k + 1) % len(P)]
                    for l in range(len(Q)):
                        if Q[l] == b and Q[(l + 1) % len(Q)] == a:
                            # P rotated to start at b, end at a; Q rotated to start at a, end at b
                            Pr = P[(k + 1) % len(P) :] + P[: (k + 1) % len(P)]
                            Qr = Q[(l + 1) % len(Q) :] + Q[: (l + 1) % len(Q)]
                            cand = Pr + Qr[1:-1]
                            if _is_convex_cycle(v, cand, tol):
                                parts[p] = cand
                                parts.pop(q)
                                merged = True
                            break
                    if merged:
                        break
                if merged:
                    break
            if merged:
                break
    return parts


class Polygon(Shape):
    """A simple polygon from its vertices (m), in any order and about any origin.

    The vertices are validated (at least 3, finite, no self-intersection or zero-length edge,
    non-zero area), normalised to counter-clockwise order and recentred on the centroid:
    :attr:`vertices` is in the body frame, :attr:`centroid` is the centroid in the input
    coordinates (the offset that was removed).
    """

    kind = "polygon"

    def __init__(self, vertices):
        try:
            v = np.array(vertices, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(f"vertices = {vertices!r} is not allowed: must be an (n, 2) array of numbers (m)") from None
        if v.ndim != 2 or v.shape[1] != 2:
            raise ConfigError(f"vertices of shape {v.shape} is not allowed: must be an (n, 2) array (m)")
        if len(v) < 3:
            raise ConfigError(f"vertices = {v.tolist()!r} is not allowed: a polygon needs at least 3 vertices")
        if not np.all(np.isfinite(v)):
            raise ConfigError(f"vertices = {v.tolist()!r} is not allowed: all coordinates must be finite")
        size = float(np.max(np.ptp(v, axis=0)))
        if size <= 0.0:
            raise ConfigError(f"vertices = {v.tolist()!r} is not allowed: the polygon has zero area")
        edges = np.roll(v, -1, axis=0) - v
        lengths = np.linalg.norm(edges, axis=1)
        short = int(np.argmin(lengths))
        if lengths[short] <= _REL_TOL * size:
            raise ConfigError(
                f"vertices: vertex {short} {v[short].tolist()} repeats vertex {(short + 1) % len(v)}: "
                "zero-length edges are not allowed"
            )
        centred = v - v.mean(axis=0)
        if np.linalg.svd(centred, compute_uv=False)[1] <= _REL_TOL * size * math.sqrt(len(v)):
            raise ConfigError(f"vertices = {v.tolist()!r} is not allowed: the polygon has zero area (collinear)")
        hit = _self_intersection(v, _REL_TOL * 1e3)
        if hit is not None:
            i, j = hit
            raise ConfigError(
                f"vertices: edges {i} and {j} intersect: the polygon must be simple (no self-intersection)"
            )
        signed = _signed_area(v)
        if abs(signed) <= _REL_TOL * size * size:
            raise ConfigError(f"vertices = {v.tolist()!r} is not allowed: the polygon has zero area")
        self._input_vertices = _readonly(v.copy())
        if signed < 0.0:  # clockwise input: reordered, and the user told so
            log.warning("polygon vertices given clockwise: reordered counter-clockwise")
            v = v[::-1].copy()
        area, c, _ = _area_centroid_moment(v)
        v = v - c
        _, _, j = _area_centroid_moment(v)
        self._vertices = _readonly(v)
        self._centroid = _readonly(c)
        self._area = area
        self._polar = j
        self._size = size
        self._inradius_ub = None
        tol = _REL_TOL * size * size
        self._is_convex = _is_convex_cycle(v, list(range(len(v))), tol)
        self._triangles = _ear_clip(v, tol)
        self._triangles.setflags(write=False)
        if self._is_convex:
            self._parts = [list(range(len(v)))]
        else:
            self._parts = _hertel_mehlhorn(v, self._triangles, tol)

    # -- basic geometry ---------------------------------------------------------------------
    @property
    def vertices(self) -> np.ndarray:
        """(n, 2) counter-clockwise vertices in the body frame (origin at the centroid)."""
        return self._vertices

    @property
    def centroid(self) -> np.ndarray:
        """The centroid in the input coordinates (the offset removed from the given vertices)."""
        return self._centroid

    @property
    def area(self) -> float:
        return self._area

    @property
    def polar_moment_per_density(self) -> float:
        return self._polar

    @property
    def bounding_radius(self) -> float:
        return float(np.max(np.linalg.norm(self._vertices, axis=1)))

    @property
    def perimeter(self) -> float:
        return float(np.sum(np.linalg.norm(np.roll(self._vertices, -1, axis=0) - self._vertices, axis=1)))

    @property
    def is_convex(self) -> bool:
        return self._is_convex

    @property
    def inradius_upper_bound(self) -> float:
        """An upper bound of the largest inscribed circle's radius (m).

        The distance to the outline is sampled on a 65 x 65 grid over the bounding box; it is
        1-Lipschitz, so the best sample plus half the grid diagonal bounds the true maximum.
        """
        if self._inradius_ub is None:
            lo, hi = self._vertices.min(axis=0), self._vertices.max(axis=0)
            gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 65), np.linspace(lo[1], hi[1], 65))
            pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
            pts = pts[self.contains(pts)]
            best = float(_segment_distances(pts, self._vertices).min(axis=1).max()) if len(pts) else 0.0
            self._inradius_ub = best + 0.5 * float(np.hypot(*((hi - lo) / 64)))
        return self._inradius_ub

    @property
    def edge_normals(self) -> np.ndarray:
        """(n, 2) outward unit normals of the edges v[i] -> v[i+1]."""
        e = np.roll(self._vertices, -1, axis=0) - self._vertices
        n = np.stack([e[:, 1], -e[:, 0]], axis=1)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    # -- decompositions ---------------------------------------------------------------------
    @property
    def triangles(self) -> np.ndarray:
        """(n-2, 3) vertex indices of an ear-clipping triangulation (CCW triangles)."""
        return self._triangles

    @property
    def convex_parts(self) -> list[np.ndarray]:
        """Convex pieces (each a CCW (m, 2) vertex array, body frame); one piece if the polygon is convex."""
        return [self._vertices[p].copy() for p in self._parts]

    @property
    def contact_triangles(self) -> np.ndarray:
        """(k, 3, 2) triangles (centroid of its part, v_i, v_i+1) of every convex part, CCW, body frame.

        The DEM's Munjiza potential is defined triangle by triangle on these: zero on each
        triangle's boundary, rising inward. The first vertex of each triangle is the part's centroid,
        so the edge (v_i, v_i+1) opposite it is the outline edge (or a part seam).
        """
        tris = []
        for part in self.convex_parts:
            _, c, _ = _area_centroid_moment(part)
            for k in range(len(part)):
                a, b = part[k], part[(k + 1) % len(part)]
                if _cross(a - c, b - c) > _REL_TOL * self._size * self._size:
                    tris.append(np.stack([c, a, b]))
        return np.array(tris)

    # -- queries ----------------------------------------------------------------------------
    def contains(self, points) -> np.ndarray:
        """Whether body-frame points lie inside the polygon (even-odd rule; boundary points may go either way)."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        v = self._vertices
        x, y = p[:, 0:1], p[:, 1:2]
        x0, y0 = v[:, 0][None, :], v[:, 1][None, :]
        x1, y1 = np.roll(v[:, 0], -1)[None, :], np.roll(v[:, 1], -1)[None, :]
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        return np.sum(crosses & (x < xint), axis=1) % 2 == 1

    def outline_points(self, spacing: float, retract: float = 0.0) -> Outline:
        """Markers along the outline: every vertex, plus equally spaced points on each edge.

        Each edge gets the fewest equal segments that keep every gap between neighbouring markers
        at most ``spacing`` (measured on the retracted markers). Edge markers have the edge's
        outward normal, a vertex marker the normalised bisector of its two edge normals. ``retract``
        moves every marker inward by that distance along its normal (all markers must stay inside).
        Weights are half the distance to each neighbour (for ``retract = 0``: exactly the arc length).
        """
        spacing, retract = _check_spacing_retract(spacing, retract)
        v = self._vertices
        n = len(v)
        en = self.edge_normals
        vn = en + np.roll(en, 1, axis=0)  # vertex i joins edge i-1 and edge i
        vn /= np.linalg.norm(vn, axis=1, keepdims=True)
        lengths = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
        counts = np.maximum(1, np.ceil(lengths / spacing - 1e-12).astype(np.int64))
        for _ in range(64):
            pts, nrm, edge_of = [], [], []
            for i in range(n):
                a, b = v[i], v[(i + 1) % n]
                m = int(counts[i])
                for k in range(m):
                    t = k / m
                    normal = vn[i] if k == 0 else en[i]
                    pts.append(a + t * (b - a) - retract * normal)
                    nrm.append(normal)
                    edge_of.append(i)
            P = np.array(pts)
            gaps = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
            too_long = gaps > spacing * (1.0 + 1e-12)
            if not np.any(too_long):
                break
            for g in np.nonzero(too_long)[0]:
                counts[edge_of[g]] += 1
        if retract > 0.0:
            if retract >= self.inradius_upper_bound:
                raise ConfigError(
                    f"retract = {retract!r} is not allowed: it must be smaller than the polygon's inscribed "
                    f"radius (at most {self.inradius_upper_bound:.6g} m)"
                )
            inside = self.contains(P)
            if not np.all(inside):
                bad = int(np.argmin(inside))
                raise ConfigError(
                    f"retract = {retract!r} is not allowed: it moves marker {bad} to {P[bad].tolist()}, "
                    "outside the polygon"
                )
        gaps = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
        weights = 0.5 * (gaps + np.roll(gaps, 1))
        return Outline(points=_readonly(P), weights=_readonly(weights), normals=_readonly(np.array(nrm)))

    def to_dict(self) -> dict:
        """The vertices as given (input coordinates, input order): ``shape_from_dict`` rebuilds it bit for bit."""
        return {"kind": "polygon", "vertices": self._input_vertices.tolist()}

    def __repr__(self) -> str:
        return f"Polygon({len(self._vertices)} vertices, area={self._area:.6g})"

    def __eq__(self, other) -> bool:
        return isinstance(other, Polygon) and self._vertices.shape == other._vertices.shape and bool(
            np.array_equal(self._vertices, other._vertices)
        )

    def __hash__(self) -> int:
        return hash(self._vertices.tobytes())


# ---------------------------------------------------------------------------------------------
# helpers


def regular_polygon(n: int, circumradius: float | None = None, side: float | None = None, angle: float = 0.0) -> Polygon:
    """A regular n-gon from its circumradius or its side length (give exactly one), in m.

    With ``angle = 0`` the bottom edge is horizontal (a square is axis-aligned); ``angle`` (rad)
    rotates the vertices about the centre.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 3:
        raise ConfigError(f"n = {n!r} is not allowed: a regular polygon needs an integer n >= 3")
    if (circumradius is None) == (side is None):
        raise ConfigError(
            f"circumradius = {circumradius!r}, side = {side!r} is not allowed: give exactly one of them"
        )
    if circumradius is not None:
        r = _check_positive("circumradius", circumradius)
    else:
        r = _check_positive("side", side) / (2.0 * math.sin(math.pi / n))
    phi = -0.5 * math.pi + math.pi / n + float(angle) + 2.0 * math.pi * np.arange(n) / n
    return Polygon(np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1))


def rectangle(width: float, height: float) -> Polygon:
    """An axis-aligned rectangle ``width`` x ``height`` (m), centred on the origin."""
    w = _check_positive("width", width)
    h = _check_positive("height", height)
    return Polygon([[-0.5 * w, -0.5 * h], [0.5 * w, -0.5 * h], [0.5 * w, 0.5 * h], [-0.5 * w, 0.5 * h]])


def square(side: float) -> Polygon:
    """An axis-aligned square of ``side`` (m)."""
    s = _check_positive("side", side)
    return rectangle(s, s)


def shape_from_dict(d: dict) -> Shape:
    """Inverse of ``shape.to_dict()``: ``{"kind": "disk", "radius": r}`` or ``{"kind": "polygon", "vertices": [...]}``."""
    if not isinstance(d, dict) or "kind" not in d:
        raise ConfigError(f"shape = {d!r} is not allowed: must be a mapping with a 'kind' key")
    kind = d["kind"]
    if kind == "disk":
        return Disk(radius=d.get("radius"))
    if kind == "polygon":
        return Polygon(d.get("vertices"))
    raise ConfigError(f"shape kind = {kind!r} is not allowed: must be 'disk' or 'polygon'")
