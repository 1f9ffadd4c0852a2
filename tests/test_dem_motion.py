"""Motion without and with contacts: free fall, projectile, prescribed, fixed and mounted bodies,
fluid-force input, momentum conservation in free collisions, objectivity."""

import math

import numpy as np
import pytest
import warp as wp
from dem_helpers import rotation, zero_crossings

from rcfdem_warp.dem import (
    Body,
    ContactParams,
    DemSolver,
    ElasticMount,
    Motion,
    PrescribedMotion,
    Wall,
    box_walls,
)
from rcfdem_warp.shapes import Disk, regular_polygon, square

CP = ContactParams(kn=1e5, restitution=0.6, friction_angle=30.0)
G = (0.0, -9.81)


def test_free_fall_and_projectile_are_exact():
    x0, v0, w0 = np.array([0.1, 2.0]), np.array([1.5, 3.0]), 2.5
    bodies = [Body(shape=square(0.1), density=800.0, position=tuple(x0), velocity=tuple(v0), angular_velocity=w0),
              Body(shape=Disk(0.05), density=800.0, position=(5.0, 5.0))]
    s = DemSolver(bodies, contact=CP, gravity=G, device="cpu", dt=1e-3)
    for _ in range(50):
        s.advance(0.01)
    t = s.time
    a = s.arrays()
    # velocity Verlet integrates a constant force exactly: only round-off of ~500 steps remains
    np.testing.assert_allclose(a["position"][0], x0 + v0 * t + 0.5 * np.array(G) * t * t, rtol=1e-12)
    np.testing.assert_allclose(a["velocity"][0], v0 + np.array(G) * t, rtol=1e-12)
    assert a["angle"][0] == pytest.approx(w0 * t, rel=1e-12)
    np.testing.assert_allclose(a["position"][1], [5.0, 5.0 + 0.5 * G[1] * t * t], rtol=1e-12)
    assert s.steps_taken == 500


def test_fluid_force_and_torque_inputs_act_like_body_forces():
    body = Body(shape=regular_polygon(5, circumradius=0.1), density=1200.0, position=(0.0, 0.0))
    s = DemSolver([body], contact=CP, gravity=(0.0, 0.0), device="cpu", dt=1e-3)
    f, tq = np.array([[0.3, -0.2]]), np.array([0.01])
    s.state.fluid_force.assign(wp.array(f, dtype=wp.vec2d))
    s.state.fluid_torque.assign(wp.array(tq, dtype=wp.float64))
    # inputs written before a step act from its first half-kick: exact constant-force motion
    s.advance(0.1)
    a2 = s.arrays()
    m, inertia = body.mass, body.inertia
    np.testing.assert_allclose(a2["velocity"][0], f[0] / m * 0.1, rtol=1e-10)
    np.testing.assert_allclose(a2["position"][0], 0.5 * f[0] / m * 0.1**2, rtol=1e-10)
    assert a2["angular_velocity"][0] == pytest.approx(tq[0] / inertia * 0.1, rel=1e-10)


def test_fixed_and_prescribed_bodies_follow_their_motion():
    presc = PrescribedMotion(velocity=(0.2, 0.0), amplitude=(0.0, 0.3), frequency=7.0, phase=0.4,
                             angular_velocity=1.0, angular_amplitude=0.5, angular_frequency=3.0)
    bodies = [
        Body(shape=square(0.1), density=1000.0, position=(0.0, 0.0), motion=Motion.FIXED),
        Body(shape=Disk(0.05), density=1000.0, position=(1.0, 1.0), angle=0.2, motion=Motion.PRESCRIBED,
             prescribed=presc),
        Body(shape=Disk(0.05), density=1000.0, position=(3.0, 3.0)),
    ]
    s = DemSolver(bodies, contact=CP, gravity=G, device="cpu")
    assert s.model.dyn_count == 1 and s.model.moving_count == 2  # the fixed body gets no integration pass
    for _ in range(20):
        s.advance(0.005)
    a = s.arrays()
    assert np.array_equal(a["position"][0], [0.0, 0.0]) and a["angle"][0] == 0.0
    dx, dth = presc.displacement_at(s.time)
    v, w = presc.velocity_at(s.time)
    # the prescribed pose is the exact integral, evaluated on the device at t (round-off only)
    np.testing.assert_allclose(a["position"][1], np.array([1.0, 1.0]) + dx, rtol=1e-12)
    np.testing.assert_allclose(a["velocity"][1], v, rtol=1e-12)
    assert a["angle"][1] == pytest.approx(0.2 + dth, rel=1e-12)
    assert a["angular_velocity"][1] == pytest.approx(w, rel=1e-12)


def test_prescribed_piston_pushes_a_free_disk():
    piston = Body(shape=square(0.2), density=1000.0, position=(0.0, 0.0), motion=Motion.PRESCRIBED,
                  prescribed=PrescribedMotion(velocity=(0.5, 0.0)))
    disk = Body(shape=Disk(0.05), density=1000.0, position=(0.2, 0.0))
    s = DemSolver([piston, disk], contact=ContactParams(kn=1e5, restitution=0.5), gravity=(0, 0), device="cpu")
    for _ in range(40):
        s.advance(0.01)
    a = s.arrays()
    assert a["position"][0, 0] == pytest.approx(0.2, rel=1e-12)
    # the disk was hit and left faster than the piston (restitution 0.5 against an infinite mass:
    # v = (1 + e) * 0.5 = 0.75 m/s up to the O(dt) contact-onset error)
    assert a["velocity"][1, 0] == pytest.approx(0.75, rel=0.02)
    assert a["position"][1, 0] > a["position"][0, 0] + 0.15


def test_elastic_mount_oscillates_at_the_verlet_frequency():
    k, rho, r, amp = 50.0, 1000.0, 0.05, 0.01
    body = Body(shape=Disk(r), density=rho, position=(amp, 0.0), motion=Motion.MOUNTED,
                mount=ElasticMount(stiffness=(k, k), anchor=(0.0, 0.0)))
    s = DemSolver([body], contact=CP, gravity=(0.0, 0.0), device="cpu", safety=0.05)
    m = body.mass
    w = math.sqrt(k / m)
    ts, xs = [], []
    while s.time < 6 * 2 * math.pi / w:
        s.step()
        ts.append(s.time)
        xs.append(s.arrays()["position"][0, 0])
    crossings = zero_crossings(np.array(ts), np.array(xs))
    period = 2 * (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    # velocity Verlet's exact discrete frequency: sin(w~ dt / 2) = w dt / 2; the interpolated zero
    # crossings are O(dt^2) accurate, i.e. (w dt)^2 / 8 of a step ~ 1e-5 of the period here
    w_num = 2 / s.dt_max * math.asin(w * s.dt_max / 2)
    assert period == pytest.approx(2 * math.pi / w_num, rel=1e-4)
    assert abs(w_num - w) / w > 1e-4  # the Verlet shift is resolved, so the test sees the integrator
    e = s.energy()
    assert e["total"] == pytest.approx(0.5 * k * amp * amp, rel=(w * s.dt_max) ** 2)  # bounded energy error


def test_elastic_mount_with_damping_and_gravity():
    k, c, rho, r = 50.0, 5.0, 1000.0, 0.05
    body = Body(shape=Disk(r), density=rho, position=(0.0, 0.0), motion=Motion.MOUNTED,
                mount=ElasticMount(stiffness=(k, k), damping=(c, c)))
    s = DemSolver([body], contact=CP, gravity=G, device="cpu", safety=0.05)
    m = body.mass
    zeta = c / (2 * math.sqrt(k * m))
    peaks, prev = [], (0.0, 0.0)
    while s.time < 25.0:  # ~8 decay times 1 / (zeta w)
        s.step()
        y = s.arrays()["position"][0, 1]
        if prev[1] < prev[0] and prev[1] < y:
            peaks.append(prev[1])
        prev = (prev[1], y)
    y_eq = m * G[1] / k
    assert y - y_eq == pytest.approx(0.0, abs=1e-3 * abs(y_eq))  # settles at the static offset m g / k
    # log decrement 2 pi zeta / sqrt(1 - zeta^2); the half-step damping velocity errs at O(w dt)
    dec = math.log((peaks[0] - y_eq) / (peaks[1] - y_eq))
    w = math.sqrt(k / m)
    assert dec == pytest.approx(2 * math.pi * zeta / math.sqrt(1 - zeta**2), rel=w * s.dt_max)


def _cluster(angle=0.0, shift=(0.0, 0.0), walls=False, gravity=(0.0, 0.0)):
    rng = np.random.default_rng(42)
    R = rotation(angle)
    shapes = [Disk(0.05), square(0.08), regular_polygon(3, side=0.1), Disk(0.04), regular_polygon(6, side=0.05)]
    bodies = []
    for k in range(10):
        x = np.array([(k % 4) * 0.13, (k // 4) * 0.13])
        v = rng.normal(0, 0.3, 2) - 3.0 * (x - np.array([0.2, 0.13]))  # converging
        bodies.append(Body(shape=shapes[k % 5], density=900.0 + 100 * k, position=tuple(R @ x + shift),
                           velocity=tuple(R @ v), angle=rng.uniform(0, 6) + angle,
                           angular_velocity=rng.normal(0, 2)))
    wl = []
    if walls:
        for w in box_walls((-0.15, -0.15), (0.55, 0.45)):
            wl.append(Wall(point=tuple(R @ np.array(w.point) + shift), normal=tuple(R @ np.array(w.normal))))
    s = DemSolver(bodies, contact=CP, walls=wl, gravity=tuple(R @ np.array(gravity)), device="cpu")
    return s


def test_momentum_conserved_in_free_collisions():
    s = _cluster()
    p0, l0 = s.momentum()
    contacts = 0
    for _ in range(60):
        s.advance(0.005)
        contacts += len(s.active_contacts())
    p1, l1 = s.momentum()
    assert contacts > 20  # the bodies did collide (friction, damping and torques at work)
    scale_p = float(np.sum(s.model.mass_np * np.linalg.norm(s.arrays()["velocity"], axis=1)))
    # equal and opposite forces, torques balanced about the origin: exact up to round-off
    # of ~3000 steps (~1e-16 each, relative to the momentum scale)
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12 * scale_p)
    assert l1 == pytest.approx(l0, abs=1e-12 * scale_p * 0.5)


def test_objectivity_rotated_scene_gives_rotated_result():
    beta, shift = 0.7, np.array([2.0, -1.0])
    ref = _cluster(walls=True, gravity=G)
    rot = _cluster(angle=beta, shift=shift, walls=True, gravity=G)
    for _ in range(30):
        ref.advance(0.005)
        rot.advance(0.005)
    assert len(ref.active_contacts()) > 0
    a, b = ref.arrays(), rot.arrays()
    R = rotation(beta)
    # same arithmetic up to the rounding of the rotated inputs (1e-16 of O(1) values), amplified
    # by a few stiff collisions (observed 3e-14 in position, 5e-12 in velocity): 100x margin
    np.testing.assert_allclose(b["position"], a["position"] @ R.T + shift, rtol=0, atol=1e-11)
    np.testing.assert_allclose(b["velocity"], a["velocity"] @ R.T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b["angle"] - beta, a["angle"], rtol=0, atol=1e-10)


def test_release_time_holds_a_body_in_place():
    body = Body(shape=Disk(0.05), density=1000.0, position=(0.0, 1.0), release_time=0.1)
    s = DemSolver([body], contact=CP, gravity=G, device="cpu", dt=1e-3)
    for _ in range(100):
        s.step()
    a = s.arrays()
    np.testing.assert_array_equal(a["position"][0], [0.0, 1.0])
    np.testing.assert_array_equal(a["velocity"][0], [0.0, 0.0])
    for _ in range(100):
        s.step()
    a = s.arrays()
    # free fall from t = 0.1 (velocity Verlet is exact for a constant force): y = 1 - g (t - 0.1)^2 / 2
    assert a["position"][0][1] == pytest.approx(1.0 + 0.5 * G[1] * 0.1**2, rel=1e-12)
    assert a["velocity"][0][1] == pytest.approx(G[1] * 0.1, rel=1e-12)


def _adaptive_pair(kn=1e5):
    bodies = [Body(shape=Disk(0.05), density=1000.0, position=(0.0, 0.3)),
              Body(shape=Disk(0.05), density=1000.0, position=(0.5, 0.2), velocity=(0.0, 0.5))]
    return DemSolver(bodies, contact=ContactParams(kn=kn, restitution=0.5), walls=[Wall(point=(0.0, 0.0), normal=(0.0, 1.0))],
                     gravity=G, device="cpu")


def test_adaptive_substeps_fly_in_one_step_and_resolve_contacts():
    """run_adaptive: one DEM step per advance while no contact can begin (exact under gravity), the
    solver's contact step when one may: the bounce matches fixed sub-steps of the same size."""
    dt = 5e-3
    clock = wp.array(np.array([0.0, dt, 0.0]), dtype=wp.float64, device="cpu")
    a, b = _adaptive_pair(), _adaptive_pair()
    n_contact = b.substeps(dt)
    assert n_contact >= 4  # (5: frictionless, the normal mode sets the DEM step)
    b.set_substep(dt / n_contact)
    y, h = [], []
    for _ in range(60):
        a.run_adaptive(clock, 1)
        b.run_substeps(n_contact)
        y.append(a.arrays()["position"][:, 1].copy())
        h.append(float(a._dt_arr.numpy()[0]))  # the DEM step the device chose for this advance
    # free flight: one step of dt (exact under gravity); near the floor: the contact step
    assert h[0] == dt and min(h) == pytest.approx(dt / n_contact, rel=1e-12)
    pa, pb = a.arrays(), b.arrays()
    y = np.array(y)
    assert y[:, 0].min() < 0.05 + 1e-3  # the first disk reached the floor and bounced (e = 0.5)
    # after the bounce both agree: the contact was integrated with the same step (to round-off of
    # the different step sequences during free flight, ~1e-12 m, amplified by the contact)
    np.testing.assert_allclose(pa["position"], pb["position"], atol=1e-9)
    np.testing.assert_allclose(pa["velocity"], pb["velocity"], atol=1e-7)
