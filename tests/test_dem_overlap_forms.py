"""The two forms of Munjiza's overlap integrals (kernels/dem_contact.py OVERLAP_FORM): the clipped overlap
polygon and the overlap's boundary (Green's theorem) agree to round-off on random triangle pairs and wall
triangles, and on the exact ties a bed of squares makes (edges along each other, the same way or opposite,
shared vertices, one triangle inside the other)."""

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.kernels.dem_contact import (OVERLAP_SUMS, OverlapSums, triangle_pair_boundary, triangle_pair_clipped,
                                             wall_triangle_boundary, wall_triangle_clipped)

wp.config.quiet = True


@wp.func
def _flat(o: OverlapSums, out: wp.array(dtype=wp.float64, ndim=2), k: int):
    out[k, 0] = o.area
    out[k, 1] = o.s[0]
    out[k, 2] = o.s[1]
    out[k, 3] = o.sec[0]
    out[k, 4] = o.sec[1]
    out[k, 5] = o.sec[2]
    out[k, 6] = o.g[0]
    out[k, 7] = o.g[1]
    out[k, 8] = o.m
    out[k, 9] = o.e


@wp.kernel
def _pairs(t: wp.array(dtype=wp.vec2d, ndim=2), clipped: wp.array(dtype=wp.float64, ndim=2),
           boundary: wp.array(dtype=wp.float64, ndim=2)):
    k = wp.tid()
    _flat(triangle_pair_clipped(t[k, 0], t[k, 1], t[k, 2], t[k, 3], t[k, 4], t[k, 5]), clipped, k)
    _flat(triangle_pair_boundary(t[k, 0], t[k, 1], t[k, 2], t[k, 3], t[k, 4], t[k, 5]), boundary, k)


@wp.kernel
def _walls(t: wp.array(dtype=wp.vec2d, ndim=2), h: wp.array(dtype=wp.float64), nw: wp.array(dtype=wp.vec2d),
           clipped: wp.array(dtype=wp.float64, ndim=2), boundary: wp.array(dtype=wp.float64, ndim=2)):
    k = wp.tid()
    _flat(wall_triangle_clipped(t[k, 0], t[k, 1], t[k, 2], h[k], nw[k]), clipped, k)
    _flat(wall_triangle_boundary(t[k, 0], t[k, 1], t[k, 2], h[k], nw[k]), boundary, k)


def _ccw(tri):
    a, b, c = tri
    u, v = b - a, c - a
    return tri if u[0] * v[1] - u[1] * v[0] > 0 else np.array([a, c, b])


def _run_pairs(pairs):
    t = wp.array(np.asarray(pairs, dtype=np.float64), dtype=wp.vec2d)
    n = t.shape[0]
    c = wp.zeros((n, OVERLAP_SUMS), dtype=wp.float64)
    b = wp.zeros((n, OVERLAP_SUMS), dtype=wp.float64)
    wp.launch(_pairs, dim=n, inputs=[t, c, b], device="cpu")
    return c.numpy(), b.numpy()


def _agree(c, b, size):
    """Each integral to round-off of its scale: area L^2, first moments L^3, second L^4, the potential's force L,
    moment L^2, energy L^2 (L the triangles' size; coordinates of order L from the origin)."""
    powers = np.array([2, 3, 3, 4, 4, 4, 1, 1, 2, 2])
    scale = size ** powers
    worst = np.max(np.abs(c - b) / scale, axis=0)
    # clipping and the boundary terms sum the same quantities in other orders: ~100 float64 operations each
    assert worst.max() < 1e-11, worst
    return worst


def _square_fan(centre, side, angle=0.0):
    """A square's four contact triangles (centre, two corners), CCW, as the shapes' triangulation makes them."""
    h = side / 2
    corners = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    c, s = np.cos(angle), np.sin(angle)
    corners = corners @ np.array([[c, s], [-s, c]]) + centre
    return [np.array([centre, corners[k], corners[(k + 1) % 4]]) for k in range(4)]


def test_random_triangle_pairs_agree():
    rng = np.random.default_rng(7)
    pairs = []
    for size in (1.0, 0.01):
        for _ in range(1500):
            a = _ccw(rng.normal(0.0, size, (3, 2)))
            b = _ccw(rng.normal(0.0, size, (3, 2)) + rng.normal(0.0, 0.7 * size, 2))
            pairs.append(np.vstack([a, b]))
    c, b = _run_pairs(pairs)
    assert (c[:, 0] > 0).sum() > 1000 and (c[:, 0] == 0).sum() > 100  # overlapping and apart, both common
    _agree(c[:1500], b[:1500], 1.0)
    _agree(c[1500:], b[1500:], 0.01)


def test_ties_of_a_bed_of_squares_agree():
    """Exact ties: squares flush side by side (edges along each other the opposite way: no overlap), overlapping
    by half a side (edges along each other the same way), identical, shifted along their own edges, rotated by
    a right angle (every edge on another's line), a small triangle inside a large one and the reverse, and two
    triangles sharing an edge on either side of it."""
    cases = []
    base = _square_fan(np.array([0.0, 0.0]), 1.0)
    for shift in ([1.0, 0.0], [0.5, 0.0], [0.0, 0.0], [0.25, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]):
        other = _square_fan(np.array(shift), 1.0)
        cases += [np.vstack([ta, tb]) for ta in base for tb in other]
    turned = _square_fan(np.array([0.0, 0.5]), 1.0, np.pi / 2)
    cases += [np.vstack([ta, tb]) for ta in base for tb in turned]
    big = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])
    small = np.array([[0.5, 0.5], [1.0, 0.5], [0.5, 1.0]])
    below = np.array([[0.0, 0.0], [0.0, -1.0], [4.0, 0.0]])
    cases += [np.vstack([big, small]), np.vstack([small, big]), np.vstack([big, big]), np.vstack([big, below]),
              np.vstack([below, big])]
    c, b = _run_pairs(cases)
    _agree(c, b, 1.0)
    # the flush squares do not overlap, the half-side shift overlaps by half a square (fans summed)
    per = 16
    assert np.allclose(c[:per, 0].sum(), 0.0) and np.allclose(b[:per, 0].sum(), 0.0, atol=1e-15)
    assert np.isclose(b[per:2 * per, 0].sum(), 0.5) and np.isclose(b[2 * per:3 * per, 0].sum(), 1.0)
    assert b[-2, 0] == 0.0 and b[-1, 0] == 0.0  # a shared edge, one on either side


def test_near_ties_agree():
    """The ties above moved by a few units of the last place (random, 1e-15 to 1e-12 of a side): each form changes
    continuously through them, so both still agree."""
    rng = np.random.default_rng(11)
    base = _square_fan(np.array([0.0, 0.0]), 1.0)
    cases = []
    for shift in ([1.0, 0.0], [0.5, 0.0], [0.0, 0.0], [0.25, 0.0], [1.0, 1.0], [0.5, 0.5]):
        other = _square_fan(np.array(shift), 1.0)
        for _ in range(8):
            eps = 10.0 ** rng.uniform(-15, -12)
            cases += [np.vstack([ta, tb + eps * rng.normal(size=(3, 2))]) for ta in base for tb in other]
    c, b = _run_pairs(cases)
    _agree(c, b, 1.0)


@pytest.mark.parametrize("size", [1.0, 0.01])
def test_wall_triangles_agree(size):
    """Random triangles against random walls, and the ties: a triangle's edge on the wall line, inside and
    outside, and a vertex on it."""
    rng = np.random.default_rng(3)
    tris, hs, nws = [], [], []
    for _ in range(1500):
        tris.append(_ccw(rng.normal(0.0, size, (3, 2))))
        ang = rng.uniform(0, 2 * np.pi)
        nws.append([np.cos(ang), np.sin(ang)])
        hs.append(rng.normal(0.0, size))
    flat = np.array([[0.0, 0.0], [size, 0.0], [0.0, size]])
    for h, nw in ((0.0, [0.0, 1.0]), (0.0, [0.0, -1.0]), (0.0, [1.0, 0.0]), (size / 2, [0.0, -1.0])):
        tris.append(flat)
        hs.append(h)
        nws.append(nw)
    t = wp.array(np.asarray(tris, dtype=np.float64), dtype=wp.vec2d)
    n = t.shape[0]
    c = wp.zeros((n, OVERLAP_SUMS), dtype=wp.float64)
    b = wp.zeros((n, OVERLAP_SUMS), dtype=wp.float64)
    wp.launch(_walls, dim=n, inputs=[t, wp.array(np.array(hs), dtype=wp.float64),
                                     wp.array(np.array(nws), dtype=wp.vec2d), c, b], device="cpu")
    c, b = c.numpy(), b.numpy()
    assert (c[:, 0] > 0).sum() > 300 and (c[:, 0] == 0).sum() > 300
    _agree(c, b, size)
    # the flat edge on the wall: with the wall's free side (nw) up the triangle is clear; down, all of it is past
    # the wall; the vertical wall through the origin leaves it clear; half-way, the tip past it
    assert b[-4, 0] == 0.0 and np.isclose(b[-3, 0], size ** 2 / 2) and b[-2, 0] == 0.0
    assert np.isclose(b[-1, 0], size ** 2 / 8)
