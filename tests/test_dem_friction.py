"""Friction: a block on an incline sticks below the friction angle and slides at
g (sin a - mu cos a) above it; a disk rolls without slipping at (2/3) g sin a."""

import math

import numpy as np
import pytest

from rcfdem_warp.dem import Body, ContactParams, DemSolver, Wall
from rcfdem_warp.shapes import Disk, square

G = 9.81
PHI = 30.0  # friction angle (degrees)
FLOOR = [Wall(point=(0.0, 0.0), normal=(0.0, 1.0), name="incline")]


def _incline(shape, alpha_deg, y0, restitution=0.3):
    """The wall y = 0 is the incline: gravity is tilted by alpha (down-slope is +x)."""
    a = math.radians(alpha_deg)
    cp = ContactParams(kn=1e6, friction_angle=PHI, restitution=restitution)
    body = Body(shape=shape, density=1000.0, position=(0.0, y0))
    return DemSolver([body], contact=cp, walls=FLOOR, gravity=(G * math.sin(a), -G * math.cos(a)), device="cpu")


def _track(s, t_end, every=0.01):
    ts, xs, vs, ws = [], [], [], []
    while s.time < t_end - 1e-12:
        s.advance(every)
        a = s.arrays()
        ts.append(s.time)
        xs.append(a["position"][0, 0])
        vs.append(a["velocity"][0, 0])
        ws.append(a["angular_velocity"][0])
    return np.array(ts), np.array(xs), np.array(vs), np.array(ws)


def _acceleration(t, x, t0):
    """Least-squares fit of x = c0 + c1 t + a t^2 / 2 over t >= t0."""
    sel = t >= t0
    c = np.polyfit(t[sel], x[sel], 2)
    return 2 * c[0]


def _block_rest_height(side, alpha, kp=1e6):
    # wall law: F = kp (6 d - 22 d^2 / a); start at the equilibrium overlap under m g cos(alpha)
    m = 1000.0 * side * side
    d = m * G * math.cos(math.radians(alpha)) / (6 * kp)
    return 0.5 * side - d


def test_block_sticks_below_the_friction_angle():
    side, alpha = 0.1, 20.0
    s = _incline(square(side), alpha, _block_rest_height(side, alpha))
    t, x, v, w = _track(s, 0.4)
    m = 1000.0 * side * side
    creep = m * G * math.sin(math.radians(alpha)) / 1e6  # static deflection of the tangential spring
    # only the elastic deflection of the spring (and the block's rocking): no sliding
    assert abs(x[-1]) < 3 * creep
    assert abs(x[-1] - x[len(x) // 2]) < 0.1 * creep  # and it has stopped moving
    assert abs(v[-1]) < 1e-4  # a sliding block would move at ~0.1 m/s by now


@pytest.mark.parametrize("alpha", [40.0, 55.0])
def test_block_slides_above_the_friction_angle(alpha):
    side = 0.1
    s = _incline(square(side), alpha, _block_rest_height(side, alpha))
    t, x, v, w = _track(s, 0.4)
    a = math.radians(alpha)
    mu = math.tan(math.radians(PHI))
    a_exact = G * (math.sin(a) - mu * math.cos(a))
    # the normal and rocking oscillations decay within ~10 ms (restitution 0.3, w ~ 1.5e3 rad/s);
    # the fit over [0.1, 0.4] s then sees a steady slide with the Coulomb force exactly mu N, so
    # only round-off and the e^-30 remnant of the transient are left: 1e-4 is a wide bound
    assert _acceleration(t, x, 0.1) == pytest.approx(a_exact, rel=1e-4)


def test_disk_rolls_without_slipping():
    r, alpha = 0.05, 20.0
    m = 1000.0 * math.pi * r * r
    s = _incline(Disk(r), alpha, r - m * G * math.cos(math.radians(alpha)) / 1e6)
    t, x, v, w = _track(s, 0.4)
    a = math.radians(alpha)
    assert math.tan(a) / 3 < math.tan(math.radians(PHI))  # friction suffices for rolling
    # rolling: a = g sin(alpha) / (1 + I / (m r r_c)) = (2/3) g sin(alpha) up to the lever arm
    # r_c = r - delta/2 (delta / r ~ 1.4e-3 here, -2.4e-4 in a) and the tangential spring's elastic
    # oscillation about the rolling state (~1e-3 of the friction force, averaged by the fit): 2e-3
    assert _acceleration(t, x, 0.05) == pytest.approx(2.0 / 3.0 * G * math.sin(a), rel=2e-3)
    delta = m * G * math.cos(a) / 1e6
    slip = v[-1] + w[-1] * (r - 0.5 * delta)  # contact point (omega < 0 when rolling towards +x)
    # the tangential spring lets the contact point oscillate by ~F_t / kt per contact period;
    # averaged over the motion this is ~1e-5 of v; 1e-4 would catch any real slip
    assert abs(slip) < 1e-4 * abs(v[-1])
