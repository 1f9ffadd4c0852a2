"""Ghost filling against a NumPy reference, and boundary-condition input errors."""

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.boundary import Boundaries, Boundary, boundaries_from_dict, inlet, outflow, periodic, slip, wall
from rcfdem_warp.errors import ConfigError
from rcfdem_warp.fluid import FluidProperties, FluidSettings, FluidSolver
from rcfdem_warp.grid import GHOST as G
from rcfdem_warp.grid import Grid, GridSpec


def _solver(bcs, nx=6, ny=5):
    g = Grid(GridSpec.uniform(nx, ny, 1.2, 1.0), periodic_x=bcs.periodic_x, periodic_y=bcs.periodic_y)
    return FluidSolver(g, bcs, FluidProperties(), FluidSettings(), dtype=wp.float64)


def test_wall_and_moving_wall_ghosts_are_quadratic_extrapolations():
    fs = _solver(Boundaries(left=wall(), right=wall(), bottom=wall(), top=wall(2.0)))
    rng = np.random.default_rng(0)
    fs.set_interior("u", rng.standard_normal((7, 5)))
    u = fs.u.numpy()
    nx, ny = 6, 5
    # normal velocity on the walls is zero
    np.testing.assert_array_equal(u[G, G:G + ny], 0.0)
    np.testing.assert_array_equal(u[G + nx, G:G + ny], 0.0)
    # tangential ghost behind the moving top wall: (8 U - 6 u0 + u1) / 3 and 8 U - 9 u0 + 2 u1
    top0, top1 = u[G + 1:G + nx, G + ny - 1], u[G + 1:G + nx, G + ny - 2]
    np.testing.assert_allclose(u[G + 1:G + nx, G + ny], (16.0 - 6 * top0 + top1) / 3, rtol=1e-14)
    np.testing.assert_allclose(u[G + 1:G + nx, G + ny + 1], 16.0 - 9 * top0 + 2 * top1, rtol=1e-14)
    # a parabola vanishing on the bottom wall is continued exactly by the ghost
    y = fs.grid.ay.centres
    prof = y * (1.0 - y) + 0.3 * y
    fs.set_interior("u", np.tile(prof, (7, 1)))
    yg = -0.5 * fs.grid.ay.widths[0]
    assert fs.u.numpy()[G + 3, G - 1] == pytest.approx(yg * (1 - yg) + 0.3 * yg, rel=1e-12)


def test_periodic_and_slip_ghosts():
    fs = _solver(Boundaries(left=periodic(), right=periodic(), bottom=slip(), top=slip()))
    rng = np.random.default_rng(1)
    fs.set_interior("u", rng.standard_normal((7, 5)))
    fs.set_interior("v", rng.standard_normal((6, 6)))
    u, v = fs.u.numpy(), fs.v.numpy()
    nx, ny = 6, 5
    np.testing.assert_array_equal(u[G + nx], u[G])  # face nx is face 0
    np.testing.assert_array_equal(u[G - 1], u[G + nx - 1])
    np.testing.assert_array_equal(v[G - 2], v[G + nx - 2])
    np.testing.assert_array_equal(v[G:G + nx, G], 0.0)  # no flow through the slip walls
    np.testing.assert_array_equal(u[:, G - 1], u[:, G])  # zero shear: mirror
    np.testing.assert_array_equal(u[:, G + ny], u[:, G + ny - 1])


def _scalar_ghosts_two_passes(p, pcodes, nx, ny):
    """The bottom/top ghosts over every column, then the left/right ghosts over every row (corners included)."""
    P_DIRICHLET, P_PERIODIC = 1, 2  # 0: Neumann
    p = p.copy()
    cl, cr, cb, ct = pcodes
    lo, hi = G, G + ny
    for k in range(1, G + 1):
        if cb == P_PERIODIC:
            p[:, lo - k], p[:, hi - 1 + k] = p[:, hi - k], p[:, lo + k - 1]
        else:
            p[:, lo - k] = -p[:, lo + k - 1] if cb == P_DIRICHLET else p[:, lo + k - 1]
            p[:, hi - 1 + k] = -p[:, hi - k] if ct == P_DIRICHLET else p[:, hi - k]
    lo, hi = G, G + nx
    for k in range(1, G + 1):
        if cl == P_PERIODIC:
            p[lo - k], p[hi - 1 + k] = p[hi - k], p[lo + k - 1]
        else:
            p[lo - k] = -p[lo + k - 1] if cl == P_DIRICHLET else p[lo + k - 1]
            p[hi - 1 + k] = -p[hi - k] if cr == P_DIRICHLET else p[hi - k]
    return p


@pytest.mark.parametrize("bcs", [
    Boundaries(left=wall(), right=wall(), bottom=wall(), top=wall()),
    Boundaries(left=periodic(), right=periodic(), bottom=wall(), top=outflow()),
    Boundaries(left=inlet(1.0), right=outflow(), bottom=periodic(), top=periodic()),
    Boundaries(left=outflow(), right=wall(), bottom=outflow(), top=slip()),
    Boundaries(left=periodic(), right=periodic(), bottom=periodic(), top=periodic()),
], ids=["walls", "periodic-x-outflow-top", "outflow-right-periodic-y", "outflow-left-bottom", "periodic"])
def test_scalar_ghosts_in_one_launch_equal_the_two_passes(bcs):
    """fill_scalar_ghosts fills the y-sides and the x-sides in one launch, each corner from the cells through
    both rules: the same bits as a y-pass over every column followed by an x-pass over every row (garbage in
    the ghosts beforehand must not leak into them)."""
    nx, ny = 6, 5
    fs = _solver(bcs, nx, ny)
    pcodes = fs.pcodes.numpy()
    rng = np.random.default_rng(7)
    p0 = rng.standard_normal(fs.p.shape)
    f = wp.array(p0, dtype=wp.float64)
    fs.fill_scalar_ghosts(f)
    np.testing.assert_array_equal(f.numpy(), _scalar_ghosts_two_passes(p0, pcodes, nx, ny))


def test_inlet_profiles():
    fs = _solver(Boundaries(left=inlet(1.5, "parabolic"), right=outflow(), bottom=wall(), top=wall()))
    u = fs.u.numpy()
    y = fs.grid.ay.centres
    np.testing.assert_allclose(u[G, G:G + 5], 1.5 * 4 * y * (1 - y), rtol=1e-12)
    f = lambda s, t: 2.0 + s + t  # noqa: E731
    fs = _solver(Boundaries(left=slip(), right=inlet(function=f, profile="function"), bottom=wall(), top=wall()))
    fs.update_boundary_values(0.5)
    fs.fill_velocity_ghosts()
    # an inlet on the right blows towards -x
    np.testing.assert_allclose(fs.u.numpy()[G + 6, G:G + 5], -(2.5 + y), rtol=1e-12)


@pytest.mark.parametrize("make, match", [
    (lambda: Boundary(kind="wal"), "boundary kind"),
    (lambda: Boundaries(left=periodic(), right=wall(), bottom=wall(), top=wall()), "both opposite sides"),
    (lambda: inlet(profile="function"), "inlet function"),
    (lambda: inlet(profile="spline"), "inlet profile"),
    (lambda: outflow("open"), "outflow mode"),
    (lambda: boundaries_from_dict({"left": {"kind": "wall"}, "right": {"kind": "wall"}, "bottom": {"kind": "wall"}}),
     "missing side"),
    (lambda: boundaries_from_dict({"left": {"kind": "wall", "sped": 1}, "right": {"kind": "wall"},
                                   "bottom": {"kind": "wall"}, "top": {"kind": "wall"}}), "unknown key"),
])
def test_bad_boundaries(make, match):
    with pytest.raises(ConfigError, match=match):
        make()
