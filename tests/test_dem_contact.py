"""Contact laws of the DEM kernels against the NumPy reference (tests/reference/dem_reference.py)
and against closed forms: Munjiza's polygon force and torque, the disk laws, walls, the
tangential incremental law, and the polygon force being the gradient of its energy."""

import math

import numpy as np
import pytest
from reference import dem_reference as ref

from rcfdem_warp.dem import Body, ContactParams, DemSolver, Wall
from rcfdem_warp.shapes import Disk, Polygon, regular_polygon, square

L_SHAPE = Polygon(np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]]) * 0.4)
SHAPES = [square(1.0), regular_polygon(3, side=1.2), regular_polygon(7, circumradius=0.6), L_SHAPE, Disk(0.5)]
# Both sides are exact integrals of piecewise-linear potentials (kernel: area integrals over
# clipped pieces; reference: boundary integrals split at every kink, 2-point Gauss): they agree
# to round-off, a few 1e-14 of the force for O(1) coordinates; 1e-11 leaves margin, while a wrong
# piece or sign would be off by O(1).
RTOL = 1e-11


def _touching_pair(rng, si, sj, depth=0.02):
    """Random angles and direction; j placed so that the pair overlaps by about ``depth``."""
    thi, thj = rng.uniform(0, 2 * np.pi, 2)
    xi = np.array([0.3, -0.2])
    u = rng.normal(size=2)
    u /= np.linalg.norm(u)
    for dist in np.linspace(si.bounding_radius + sj.bounding_radius, 0, 2000):
        fj, _, _ = ref.pair_elastic(si, xi, thi, sj, xi + dist * u, thj, 1.0, 1.0)
        if np.linalg.norm(fj) > 0:
            return xi, thi, xi + (dist - depth) * u, thj
    raise AssertionError("no contact found")


def _solver(bodies, cp, **kw):
    return DemSolver(bodies, contact=cp, gravity=(0.0, 0.0), device="cpu", max_initial_overlap=1.0, **kw)


def test_elastic_pair_forces_match_reference_on_random_configurations():
    rng = np.random.default_rng(7)
    cp = ContactParams(kn=1e5, kp=2e5)  # restitution 1, no tangential damping: elastic only
    checked = set()
    for trial in range(16):
        si = SHAPES[rng.integers(len(SHAPES))]
        sj = SHAPES[rng.integers(len(SHAPES))]
        xi, thi, xj, thj = _touching_pair(rng, si, sj)
        fj, ti, tj = ref.pair_elastic(si, xi, thi, sj, xj, thj, cp.kn, cp.kp)
        s = _solver([Body(shape=si, density=1.0, position=xi, angle=thi),
                     Body(shape=sj, density=1.0, position=xj, angle=thj)], cp)
        a = s.arrays()
        scale = np.linalg.norm(fj)
        assert scale > 0
        np.testing.assert_allclose(a["contact_force"][1], fj, rtol=0, atol=RTOL * scale)
        np.testing.assert_allclose(a["contact_force"][0], -fj, rtol=0, atol=RTOL * scale)
        # torques are compared on the force scale times the body size (~1 m here)
        assert abs(a["contact_torque"][0] - ti) <= RTOL * scale
        assert abs(a["contact_torque"][1] - tj) <= RTOL * scale
        checked.add((type(si).__name__, type(sj).__name__))
    assert {("Polygon", "Polygon"), ("Polygon", "Disk"), ("Disk", "Polygon")} <= checked


@pytest.mark.parametrize("shape", SHAPES, ids=["square", "triangle", "heptagon", "L", "disk"])
def test_wall_forces_match_reference(shape):
    rng = np.random.default_rng(11)
    cp = ContactParams(kn=1e5, kp=3e5)
    nrm = np.array([math.sin(0.3), math.cos(0.3)])  # a tilted floor through the origin
    wall = Wall(point=(0.0, 0.0), normal=tuple(nrm))
    for _ in range(4):
        th = rng.uniform(0, 2 * np.pi)
        # lowest point of the body along -n, then push it 3 % of its size into the wall
        if isinstance(shape, Disk):
            low = shape.radius
        else:
            low = float(np.max(-(shape.vertices @ ref.rot(th).T) @ nrm))
        x = nrm * (low - 0.03 * shape.bounding_radius) + 0.2 * np.array([nrm[1], -nrm[0]])
        s = _solver([Body(shape=shape, density=1.0, position=x, angle=th)], cp, walls=[wall])
        a = s.arrays()
        if isinstance(shape, Disk):
            delta = shape.radius - float(x @ nrm)
            f, t = cp.kn * delta * nrm, 0.0
        else:
            f, t = ref.polygon_wall(shape, x, th, (0.0, 0.0), nrm, cp.kp)
        scale = np.linalg.norm(f)
        np.testing.assert_allclose(a["contact_force"][0], f, rtol=0, atol=RTOL * scale)
        assert abs(a["contact_torque"][0] - t) <= RTOL * scale


def test_squares_face_to_face_force_and_no_spurious_torque():
    a, delta, kp = 0.2, 0.004, 1e6
    cp = ContactParams(kn=kp)
    s = _solver([Body(shape=square(a), density=1.0, position=(0.0, 0.0)),
                 Body(shape=square(a), density=1.0, position=(0.0, a - delta))], cp)
    f = s.arrays()["contact_force"][1]
    # Munjiza's potential with phi = min(3 A_i / A) on centroid triangles: 6 w / a at depth w
    # below a face, except near the corners (u < 3 w from a side) where the spoke term is smaller;
    # integrating gives E = kp (6 delta^2 - 44 delta^3 / (3 a)), hence F = dE/d(delta):
    f_exact = 12 * kp * delta * (1 - 11 * delta / (3 * a))
    assert f[1] == pytest.approx(f_exact, rel=1e-12)  # both exact integrals of the same pieces
    assert abs(f[0]) <= 1e-12 * f_exact  # symmetric overlap: no tangential part
    torques = s.arrays()["contact_torque"]
    assert np.all(np.abs(torques) <= 1e-12 * f_exact * a)  # and no torque on either body
    assert s.state.pair_energy.numpy()[0] == pytest.approx(kp * (6 * delta**2 - 44 * delta**3 / (3 * a)), rel=1e-12)


def test_square_resting_on_wall_force():
    a, delta, kp = 0.2, 0.003, 1e6
    s = _solver([Body(shape=square(a), density=1.0, position=(0.0, 0.5 * a - delta))], ContactParams(kn=kp),
                walls=[Wall(point=(0, 0), normal=(0, 1))])
    f = s.arrays()["contact_force"][0]
    # the wall's potential is zero: half of the body-body energy, E = kp (3 delta^2 - 22 delta^3 / (3 a))
    assert f[1] == pytest.approx(kp * (6 * delta - 22 * delta**2 / a), rel=1e-12)
    assert abs(f[0]) <= 1e-12 * f[1]
    assert abs(s.arrays()["contact_torque"][0]) <= 1e-12 * f[1] * a


def test_offset_squares_balance_angular_momentum():
    a, delta = 0.2, 0.004
    s = _solver([Body(shape=square(a), density=1.0, position=(0.0, 0.0)),
                 Body(shape=square(a), density=1.0, position=(0.3 * a, a - delta))], ContactParams(kn=1e6))
    arr = s.arrays()
    f, t, x = arr["contact_force"], arr["contact_torque"], arr["position"]
    np.testing.assert_allclose(f[0], -f[1], rtol=0, atol=1e-12 * np.abs(f).max())
    moment = t.sum() + sum(x[k, 0] * f[k, 1] - x[k, 1] * f[k, 0] for k in range(2))
    assert abs(moment) <= 1e-12 * np.abs(f).max() * a  # the pair exerts no net moment
    assert abs(t[0]) > 1e-3 * np.abs(f).max() * a  # but each body feels the real off-centre torque


@pytest.mark.parametrize("pair", [(0, 0), (1, 3), (3, 2)], ids=["square-square", "triangle-L", "L-heptagon"])
def test_polygon_force_is_the_gradient_of_its_energy(pair):
    rng = np.random.default_rng(5)
    si, sj = SHAPES[pair[0]], SHAPES[pair[1]]
    xi, thi, xj, thj = _touching_pair(rng, si, sj, depth=0.03)
    cp = ContactParams(kn=1e5)

    def evaluate(dx=(0.0, 0.0), dth=0.0):
        s = _solver([Body(shape=si, density=1.0, position=xi, angle=thi),
                     Body(shape=sj, density=1.0, position=tuple(np.add(xj, dx)), angle=thj + dth)], cp)
        return s.state.pair_energy.numpy()[0], s.arrays()

    _, arr = evaluate()
    h = 1e-6
    grad = [(evaluate((h, 0))[0] - evaluate((-h, 0))[0]) / (2 * h),
            (evaluate((0, h))[0] - evaluate((0, -h))[0]) / (2 * h)]
    dth = (evaluate(dth=h)[0] - evaluate(dth=-h)[0]) / (2 * h)
    scale = np.linalg.norm(arr["contact_force"][1])
    # central differences: O(h^2 F'') ~ 1e-12 relative, round-off E eps / h ~ 1e-10 relative;
    # the energy is piecewise smooth, so 1e-7 allows a kink inside the +-h stencil
    np.testing.assert_allclose(arr["contact_force"][1], -np.array(grad), rtol=0, atol=1e-7 * scale)
    assert abs(arr["contact_torque"][1] + dth) <= 1e-7 * scale


def _pair_force_reference(si, sj, xi, xj, thi, thj, vi, vj, wi, wj, cp, dt, ft_old, rho=500.0):
    """Reference of one contact evaluation (elastic + normal dashpot + incremental tangential law):
    the total contact force on j and the new tangential spring state."""
    mi, mj = rho * si.area, rho * sj.area
    fj_el, _, _ = ref.pair_elastic(si, xi, thi, sj, xj, thj, cp.kn, cp.kp)
    if isinstance(si, Disk) and isinstance(sj, Disk):
        _, n, _, _, xc = ref.disk_disk(si.radius, xi, sj.radius, xj, cp.kn)
        k_eff, zeta = cp.kn, cp.zeta_disk
    else:  # polygons are tested undamped in the normal direction (their k_eff needs the energy)
        _, xc = ref.overlap_area_centroid(si, xi, thi, sj, xj, thj)
        n = fj_el / np.linalg.norm(fj_el)
        k_eff, zeta = 0.0, 0.0
    perp = lambda r: np.array([-r[1], r[0]])  # noqa: E731
    vrel = (vj + wj * perp(xc - xj)) - (vi + wi * perp(xc - xi))
    t = perp(n)
    m_eff = mi * mj / (mi + mj)
    fd = -2 * zeta * math.sqrt(k_eff * m_eff) * float(vrel @ n)
    fn = float(fj_el @ n) + fd
    ct = 2 * cp.zeta_t * math.sqrt(cp.kt * m_eff)
    ft, spring = ref.tangential_update(ft_old, float(vrel @ t), dt, cp.kt, ct, cp.mu, fn)
    return fj_el + fd * n + ft * t, spring


@pytest.mark.parametrize("kind", ["disks", "polygons"])
@pytest.mark.parametrize("friction", [0.5, 40.0], ids=["sliding", "sticking"])
def test_damped_tangential_step_matches_reference(kind, friction):
    rng = np.random.default_rng(2 if kind == "disks" else 4)
    if kind == "disks":
        si, sj = Disk(0.5), Disk(0.4)
        cp = ContactParams(kn=1e5, kt=5e4, restitution=0.5, friction_angle=friction)
    else:
        si, sj = square(1.0), regular_polygon(5, circumradius=0.6)
        cp = ContactParams(kn=1e5, kt=5e4, restitution=1.0, friction_angle=friction, tangential_damping_ratio=0.0)
    rho, dt = 500.0, 1e-4
    xi, thi, xj, thj = _touching_pair(rng, si, sj, depth=0.01)
    vi, vj = np.array([0.3, -0.1]), np.array([-0.2, 0.4])
    wi, wj = 0.7, -1.1
    bodies = [Body(shape=si, density=rho, position=xi, angle=thi, velocity=tuple(vi), angular_velocity=wi),
              Body(shape=sj, density=rho, position=xj, angle=thj, velocity=tuple(vj), angular_velocity=wj)]
    s = _solver(bodies, cp, dt=dt)
    # t0: the initial evaluation (dt = 0: no spring increment, dashpots and the cap act)
    f0_ref, spring0 = _pair_force_reference(si, sj, xi, xj, thi, thj, vi, vj, wi, wj, cp, 0.0, 0.0)
    a0 = s.arrays()
    scale = np.linalg.norm(f0_ref)
    np.testing.assert_allclose(a0["contact_force"][1], f0_ref, rtol=0, atol=RTOL * scale)
    assert s.state.pair_ft.numpy()[0] == pytest.approx(spring0, rel=0, abs=RTOL * scale)
    # one step: Verlet drift with F(t0), then the law at x(t0 + dt) with the half-step velocities
    mi, mj = rho * si.area, rho * sj.area
    ii, ij = rho * si.polar_moment_per_density, rho * sj.polar_moment_per_density
    vi_h, vj_h = vi + 0.5 * dt * a0["contact_force"][0] / mi, vj + 0.5 * dt * a0["contact_force"][1] / mj
    wi_h, wj_h = wi + 0.5 * dt * a0["contact_torque"][0] / ii, wj + 0.5 * dt * a0["contact_torque"][1] / ij
    s.step()
    fj_ref, spring1 = _pair_force_reference(si, sj, xi + dt * vi_h, xj + dt * vj_h, thi + dt * wi_h,
                                            thj + dt * wj_h, vi_h, vj_h, wi_h, wj_h, cp, dt, spring0)
    scale = np.linalg.norm(fj_ref)
    np.testing.assert_allclose(s.arrays()["contact_force"][1], fj_ref, rtol=0, atol=RTOL * scale)
    assert s.state.pair_ft.numpy()[0] == pytest.approx(spring1, rel=0, abs=RTOL * scale)
    # the case is what its name says: the Coulomb cap binds (sliding) or not (sticking)
    assert (abs(spring1) < 0.99 * cp.mu * np.linalg.norm(fj_ref)) == (friction == 40.0)
