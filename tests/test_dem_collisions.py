"""Head-on collisions: restitution and contact duration against the spring-dashpot (and Hertz)
formulas, and energy conservation over many collisions with zero damping."""

import math

import numpy as np
import pytest
from dem_helpers import zero_crossings

from rcfdem_warp.dem import Body, ContactParams, DemSolver, box_walls, hertz_alpha, linear_damping_ratio
from rcfdem_warp.shapes import Disk

R = 0.01
RHO = 1000.0
KN = 1e5
V0 = 0.5


def _run_collision(e, law="linear", wall=False, safety=0.025):
    """Two disks approaching at +-V0 (or one disk hitting a wall at V0); returns (e_measured, t_contact, solver)."""
    cp = ContactParams(kn=KN, restitution=e, law=law)
    if wall:
        bodies = [Body(shape=Disk(R), density=RHO, position=(0.0, 1.2 * R), velocity=(0.0, -V0))]
        walls = box_walls((-1.0, 0.0), (1.0, 1.0))[2:3]  # the floor y = 0
    else:
        bodies = [
            Body(shape=Disk(R), density=RHO, position=(0.0, 0.0), velocity=(V0, 0.0)),
            Body(shape=Disk(R), density=RHO, position=(2.2 * R, 0.0), velocity=(-V0, 0.0)),
        ]
        walls = ()
    s = DemSolver(bodies, contact=cp, walls=walls, gravity=(0.0, 0.0), device="cpu", safety=safety)
    ts, gaps = [0.0], [0.2 * R]
    for _ in range(20000):
        s.step()
        a = s.arrays()
        x = a["position"]
        gap = x[0, 1] - R if wall else x[1, 0] - x[0, 0] - 2 * R
        ts.append(s.time)
        gaps.append(gap)
        if gap > 0 and min(gaps) < 0:
            break
    v = s.arrays()["velocity"]
    e_meas = v[0, 1] / V0 if wall else (v[1, 0] - v[0, 0]) / (2 * V0)
    t0, t1 = zero_crossings(np.array(ts), np.array(gaps))
    return e_meas, t1 - t0, s


@pytest.mark.parametrize("wall", [False, True], ids=["disk-disk", "disk-wall"])
@pytest.mark.parametrize("e", [1.0, 0.8, 0.5, 0.2])
def test_linear_restitution_and_contact_duration(e, wall):
    e_meas, tc_meas, s = _run_collision(e, wall=wall)
    m = RHO * math.pi * R * R
    m_eff = m if wall else m / 2
    zeta = linear_damping_ratio(e)
    w0 = math.sqrt(KN / m_eff)
    tc = math.pi / (w0 * math.sqrt(1 - zeta * zeta))
    w0dt = w0 * s.dt_max
    # a contact starts and ends between steps: at most one step of the dashpot impulse
    # (2 zeta w0 dt, relative to m_eff V0) is misplaced, plus Verlet's O((w dt)^2) phase error
    assert abs(e_meas - e) <= 2 * zeta * w0dt + w0dt**2
    # damping uses the half-step velocity (first order, ~zeta w0 dt) + Verlet's second-order phase error
    assert abs(tc_meas - tc) / tc <= zeta * w0dt + w0dt**2


def test_contact_duration_converges_at_first_order_with_damping():
    m_eff = RHO * math.pi * R * R / 2
    zeta = linear_damping_ratio(0.5)
    tc = math.pi / (math.sqrt(KN / m_eff) * math.sqrt(1 - zeta * zeta))
    err = [abs(_run_collision(0.5, safety=sf)[1] - tc) for sf in (0.05, 0.025)]
    # halving dt halves the O(dt) error of the half-step damping velocity (ratio 2; 1.6-2.5 allows
    # the O(dt^2) remainder and the sub-step position of the contact onset)
    assert 1.6 < err[0] / err[1] < 2.5


@pytest.mark.parametrize("e", [1.0, 0.6])
def test_hertz_restitution_and_duration(e):
    e_meas, tc_meas, s = _run_collision(e, law="hertz", wall=True)
    m = RHO * math.pi * R * R
    # undamped Hertz: delta_max = (5 m v^2 / (4 k))^(2/5), t_c = 2 * 1.4716 * delta_max / v
    dmax = (5 * m * V0**2 / (4 * KN)) ** 0.4
    w_max = math.sqrt(1.5 * KN * math.sqrt(dmax) / m)  # stiffest point of the contact
    wdt = w_max * s.dt_max
    alpha = hertz_alpha(e)
    # as for the linear law: one step of dashpot impulse (alpha w dt) plus O((w dt)^2)
    assert abs(e_meas - e) <= alpha * wdt + wdt**2
    if e == 1.0:
        tc = 2 * 1.47158 * dmax / V0
        assert abs(tc_meas - tc) / tc <= wdt**2  # second order without damping


def _gas(safety, steps_per_unit, n=24, seed=3):
    rng = np.random.default_rng(seed)
    bodies = []
    side = 0.3
    grid = [(x, y) for x in np.linspace(0.03, side - 0.03, 6) for y in np.linspace(0.03, side - 0.03, 6)]
    for k in range(n):
        x, y = grid[k]
        bodies.append(Body(shape=Disk(0.012 + 0.004 * rng.random()), density=RHO, position=(x, y),
                           velocity=tuple(rng.normal(0, 0.5, 2))))
    cp = ContactParams(kn=KN, restitution=1.0, friction_angle=0.0)
    s = DemSolver(bodies, contact=cp, walls=box_walls((0, 0), (side, side)), gravity=(0, -9.81),
                  device="cpu", safety=safety)
    e0 = s.energy()["total"]
    worst = 0.0
    t_end = 0.3  # ~60 collisions (mean free time ~5 ms at these speeds and densities)
    while s.time < t_end - 1e-12:
        s.advance(t_end / steps_per_unit)
        worst = max(worst, abs(s.energy()["total"] - e0))
    return worst / e0, s


def test_energy_conserved_without_damping_and_drift_shrinks_with_dt():
    err1, s1 = _gas(0.1, 100)
    err2, s2 = _gas(0.05, 100)
    m_min = float(s1.model.mass_np.min())
    wdt = math.sqrt(2 * KN / m_min) * s1.dt_max  # the stiffest normal contact mode
    # Verlet is symplectic: the energy error stays bounded (no drift) at O((w dt)^2) of the energy
    # stored in a contact, a small fraction of the total; contacts starting between steps add O(dt)
    assert err1 < wdt**2
    # so halving dt cuts the error by 2 (first order) to 4 (second order) at least
    assert err2 < err1 / 2


@pytest.mark.parametrize("axis", [0, 1])
def test_head_on_collision_through_a_periodic_side(axis):
    """Two disks either side of a periodic side, approaching through it: with the period they collide as
    in the open head-on case (same restitution), without it they pass each other's images untouched."""
    L = 10 * R
    e = 0.5
    cp = ContactParams(kn=KN, restitution=e)
    a, b = np.zeros(2), np.zeros(2)
    a[axis], b[axis] = 0.1 * R + R, L - 0.1 * R - R  # gap 0.2 R across the side at 0 / L
    va, vb = np.zeros(2), np.zeros(2)
    va[axis], vb[axis] = -V0, V0
    results = {}
    for per in (L, 0.0):
        period = (per, 0.0) if axis == 0 else (0.0, per)
        bodies = [Body(shape=Disk(R), density=RHO, position=tuple(a), velocity=tuple(va)),
                  Body(shape=Disk(R), density=RHO, position=tuple(b), velocity=tuple(vb))]
        s = DemSolver(bodies, contact=cp, gravity=(0.0, 0.0), device="cpu", safety=0.025, period=period)
        for _ in range(int(0.6 * R / V0 / s.dt_max) + 1):  # long enough to approach, collide and part
            s.step()
        results[per] = s.arrays()["velocity"][:, axis]
    v = results[L]
    # the collision reverses and damps the approach: restitution as in the open case (to its dt bound)
    assert v[0] > 0 and v[1] < 0
    assert abs((v[0] - v[1]) / (2 * V0) - e) < 0.05
    assert np.allclose(results[0.0], [-V0, V0])  # no period: no contact


def test_periodic_contacts_from_the_hash_grid_equal_all_pairs():
    """Above all_pairs_below bodies the broad phase uses the hash grid, whose cell is widened so that the
    period is a whole number of cells: a query near one side then sees the bodies near the other. The
    disks approaching through the sides collide as when every pair is tested."""
    from rcfdem_warp.dem.solver import BroadPhase

    L = 41.3 * R  # not a whole number of the unwidened cell (2 R + skin)
    rng = np.random.default_rng(7)
    bodies = [Body(shape=Disk(R), density=RHO, position=(0.1 * R + R, 0.5 * L), velocity=(-V0, 0.0)),
              Body(shape=Disk(R), density=RHO, position=(L - 0.1 * R - R, 0.5 * L), velocity=(V0, 0.0)),
              Body(shape=Disk(R), density=RHO, position=(0.5 * L, L - 0.1 * R - R), velocity=(0.0, V0)),
              Body(shape=Disk(R), density=RHO, position=(0.5 * L, 0.1 * R + R), velocity=(0.0, -V0))]
    while len(bodies) < 80:  # bystanders at rest, clear of each other and of the moving ones
        p = rng.uniform(3 * R, L - 3 * R, 2)
        if np.abs(p - 0.5 * L).min() > 3 * R and all(np.hypot(*(p - b.position)) > 2.5 * R for b in bodies):
            bodies.append(Body(shape=Disk(R), density=RHO, position=tuple(p)))
    out = []
    for bp in (BroadPhase(), BroadPhase(all_pairs_below=1000)):
        s = DemSolver(bodies, contact=ContactParams(kn=KN, restitution=0.5), gravity=(0.0, 0.0), device="cpu",
                      safety=0.025, period=(L, L), broad_phase=bp)
        for _ in range(int(0.6 * R / V0 / s.dt_max) + 1):
            s.step()
        out.append((bool(s.cells.active), s.arrays()["velocity"][:4]))
    (grid_used, v_grid), (all_used, v_all) = out
    assert grid_used and not all_used
    assert v_grid[0, 0] > 0 and v_grid[1, 0] < 0 and v_grid[2, 1] < 0 and v_grid[3, 1] > 0  # both pairs bounced
    np.testing.assert_allclose(v_grid, v_all, rtol=1e-9, atol=1e-12)
