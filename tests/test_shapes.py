"""Shape descriptions: geometry against closed forms, decompositions, IBM outline markers, bad input."""

import math

import numpy as np
import pytest

from rcfdem_warp.errors import ConfigError
from rcfdem_warp.shapes import Disk, Polygon, rectangle, regular_polygon, shape_from_dict, square

# Closed-form geometry is computed with a few dozen float64 operations on O(1) numbers:
# agreement to 1e-12 relative leaves room for the rounding of shoelace sums.
RTOL = 1e-12

L_SHAPE = [[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]]  # area 4, not convex
STAR = [
    [math.cos(2 * math.pi * k / 10) * (1.0 if k % 2 == 0 else 0.4),
     math.sin(2 * math.pi * k / 10) * (1.0 if k % 2 == 0 else 0.4)]
    for k in range(10)
]


def _tri_polar_moment(a, b, c):
    """Independent formula: integral of |x|^2 over triangle abc (about the origin)."""
    area = 0.5 * abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    return area / 6.0 * (a @ a + b @ b + c @ c + a @ b + b @ c + c @ a)


def test_disk_geometry():
    d = Disk(0.5)
    assert d.area == pytest.approx(math.pi * 0.25, rel=RTOL)
    assert d.polar_moment_per_density == pytest.approx(math.pi * 0.5**4 / 2, rel=RTOL)
    assert d.bounding_radius == 0.5
    assert d.mass(2.0) == pytest.approx(2.0 * math.pi * 0.25, rel=RTOL)
    assert np.all(d.centroid == 0.0)


def test_rectangle_and_regular_polygon_geometry():
    w, h = 3.0, 1.5
    r = rectangle(w, h)
    assert r.area == pytest.approx(w * h, rel=RTOL)
    assert r.polar_moment_per_density == pytest.approx(w * h * (w * w + h * h) / 12.0, rel=RTOL)
    assert r.bounding_radius == pytest.approx(0.5 * math.hypot(w, h), rel=RTOL)
    assert r.is_convex
    n, R = 7, 1.3
    p = regular_polygon(n, circumradius=R)
    assert p.area == pytest.approx(0.5 * n * R * R * math.sin(2 * math.pi / n), rel=RTOL)
    j_exact = n * R**4 / 12.0 * math.sin(2 * math.pi / n) * (2.0 + math.cos(2 * math.pi / n))
    assert p.polar_moment_per_density == pytest.approx(j_exact, rel=RTOL)
    q = regular_polygon(n, side=2 * R * math.sin(math.pi / n))
    np.testing.assert_allclose(q.vertices, p.vertices, atol=1e-14)
    s = square(2.0)
    assert s.polar_moment_per_density == pytest.approx(2.0**4 / 6.0, rel=RTOL)
    # regular_polygon(4) is the axis-aligned square
    np.testing.assert_allclose(
        np.sort(regular_polygon(4, side=2.0).vertices, axis=0), np.sort(s.vertices, axis=0), atol=1e-14
    )


def test_polygon_recentred_ccw_and_offset_recorded():
    cw = [[2, 1], [2, 3], [6, 3], [6, 1]]  # clockwise rectangle centred at (4, 2)
    p = Polygon(cw)
    np.testing.assert_allclose(p.centroid, [4.0, 2.0], rtol=RTOL)
    assert p.area == pytest.approx(8.0, rel=RTOL)
    # counter-clockwise: positive shoelace area, and body-frame centroid at the origin
    v = p.vertices
    assert 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]) > 0
    np.testing.assert_allclose(v.mean(axis=0), [0.0, 0.0], atol=1e-14)


@pytest.mark.parametrize("verts", [L_SHAPE, STAR])
def test_nonconvex_decompositions_cover_the_polygon(verts):
    p = Polygon(verts)
    assert not p.is_convex
    v = p.vertices
    tris = p.triangles
    assert len(tris) == len(v) - 2
    areas = [0.5 * ((v[b] - v[a])[0] * (v[c] - v[a])[1] - (v[b] - v[a])[1] * (v[c] - v[a])[0]) for a, b, c in tris]
    assert min(areas) > 0  # CCW, non-degenerate
    assert sum(areas) == pytest.approx(p.area, rel=RTOL)
    # polar moment: shoelace formula against the independent per-triangle sum
    j_tri = sum(_tri_polar_moment(v[a], v[b], v[c]) for a, b, c in tris)
    assert p.polar_moment_per_density == pytest.approx(j_tri, rel=1e-11)  # sums of ~10 terms of O(1)
    parts = p.convex_parts
    assert 1 < len(parts) <= len(tris)
    assert sum(Polygon(q).area for q in parts) == pytest.approx(p.area, rel=RTOL)
    assert all(Polygon(q).is_convex for q in parts)
    ct = p.contact_triangles
    ct_area = sum(0.5 * abs((t[1] - t[0])[0] * (t[2] - t[0])[1] - (t[1] - t[0])[1] * (t[2] - t[0])[0]) for t in ct)
    assert ct_area == pytest.approx(p.area, rel=RTOL)


def test_l_shape_centroid_and_moment_from_rectangles():
    p = Polygon(L_SHAPE)
    # L = [0,3]x[0,1] (area 3, centroid (1.5, 0.5)) + [0,1]x[1,2] (area 1, centroid (0.5, 1.5))
    c = (3 * np.array([1.5, 0.5]) + 1 * np.array([0.5, 1.5])) / 4
    np.testing.assert_allclose(p.centroid, c, rtol=RTOL)
    j = 0.0
    for (w, h, cc, a) in [(3, 1, np.array([1.5, 0.5]), 3), (1, 1, np.array([0.5, 1.5]), 1)]:
        j += a * (w * w + h * h) / 12 + a * float((cc - c) @ (cc - c))  # parallel axis theorem
    assert p.polar_moment_per_density == pytest.approx(j, rel=RTOL)
    assert len(p.convex_parts) == 2  # the L splits into two rectangles


@pytest.mark.parametrize("retract", [0.0, 0.03])
def test_disk_outline_points(retract):
    d = Disk(0.25)
    spacing = 0.02
    o = d.outline_points(spacing, retract=retract)
    n = len(o.points)
    assert n == math.ceil(2 * math.pi * 0.25 / spacing)
    np.testing.assert_allclose(np.linalg.norm(o.points, axis=1), 0.25 - retract, rtol=RTOL)
    np.testing.assert_allclose(np.linalg.norm(o.normals, axis=1), 1.0, rtol=RTOL)
    np.testing.assert_allclose(np.einsum("ij,ij->i", o.points, o.normals), 0.25 - retract, rtol=RTOL)
    assert o.weights.sum() == pytest.approx(2 * math.pi * (0.25 - retract), rel=RTOL)
    gaps = np.linalg.norm(np.roll(o.points, -1, axis=0) - o.points, axis=1)
    assert gaps.max() <= spacing


@pytest.mark.parametrize("verts", [L_SHAPE, STAR, rectangle(2.0, 0.5).vertices.tolist()])
@pytest.mark.parametrize("retract", [0.0, 0.05])
def test_polygon_outline_points(verts, retract):
    p = Polygon(verts)
    spacing = 0.13
    o = p.outline_points(spacing, retract=retract)
    gaps = np.linalg.norm(np.roll(o.points, -1, axis=0) - o.points, axis=1)
    assert gaps.max() <= spacing * (1 + 1e-12)
    np.testing.assert_allclose(np.linalg.norm(o.normals, axis=1), 1.0, rtol=RTOL)
    # normals point outward: a small step along +n leaves the polygon, along -n stays in
    eps = 1e-3
    outline = p.outline_points(spacing, retract=0.0)
    assert not np.any(p.contains(outline.points + eps * outline.normals))
    assert np.all(p.contains(outline.points - eps * outline.normals))
    # every vertex is a marker (IBM corners are resolved)
    for vert in p.vertices:
        assert np.min(np.linalg.norm(outline.points - vert, axis=1)) < 1e-14
    if retract == 0.0:
        assert o.weights.sum() == pytest.approx(p.perimeter, rel=RTOL)
    else:
        # moving each marker back out by `retract` along its normal lands on the outline
        back = o.points + retract * o.normals
        v = p.vertices
        e = np.roll(v, -1, axis=0) - v
        w = back[:, None, :] - v[None]
        tt = np.clip(np.sum(w * e[None], axis=2) / np.sum(e * e, axis=1)[None], 0, 1)
        dist = np.linalg.norm(w - tt[:, :, None] * e[None], axis=2).min(axis=1)
        assert dist.max() < 1e-14  # round-off of O(1) coordinates
        assert np.all(p.contains(o.points))
        assert o.weights.sum() == pytest.approx(gaps.sum(), rel=RTOL)


def test_shape_dict_roundtrip():
    for s in (Disk(0.1), Polygon(L_SHAPE), regular_polygon(5, side=0.3)):
        t = shape_from_dict(s.to_dict())
        assert t == s


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: Disk(-1.0), "radius"),
        (lambda: Disk(0.0), "radius"),
        (lambda: Disk(float("nan")), "radius"),
        (lambda: Polygon([[0, 0], [1, 0]]), "at least 3"),
        (lambda: Polygon([[0, 0], [1, 0], [2, 0]]), "zero area"),
        (lambda: Polygon([[0, 0], [1, 1], [1, 0], [0, 1]]), "intersect"),  # bow-tie
        (lambda: Polygon([[0, 0], [1, 0], [1, 0], [0, 1]]), "zero-length"),
        (lambda: Polygon([[0, 0], [2, 0], [1, 0], [1, 1]]), "intersect"),  # edge folds back on itself
        (lambda: Polygon([[0, 0], [1, "a"], [0, 1]]), "vertices"),
        (lambda: regular_polygon(2, circumradius=1.0), "n = 2"),
        (lambda: regular_polygon(5, circumradius=1.0, side=1.0), "exactly one"),
        (lambda: regular_polygon(5), "exactly one"),
        (lambda: rectangle(1.0, -2.0), "height"),
        (lambda: square(0.0), "side"),
        (lambda: Disk(1.0).outline_points(0.0), "spacing"),
        (lambda: Disk(1.0).outline_points(0.1, retract=1.5), "retract"),
        (lambda: square(1.0).outline_points(0.1, retract=0.6), "retract"),
        (lambda: square(1.0).outline_points(0.1, retract=-0.1), "retract"),
        (lambda: shape_from_dict({"kind": "ellipse"}), "kind"),
    ],
)
def test_bad_shapes_raise_config_error_naming_the_parameter(make, words):
    with pytest.raises(ConfigError, match=words):
        make()
