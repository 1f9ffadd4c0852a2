"""Dense packings come to rest: a stack of squares and a pile of triangles, with the wall
reactions balancing the weight and the overlaps of the size the contact law predicts.

Contact dashpots damp the contact modes (tens to thousands of rad/s here) quickly, but a leaning
stack also sways as a near-rigid body on its soft contacts (period ~0.3 s at kn = 1e5 Pa), a mode
they barely touch, as in any spring-dashpot DEM. The default tests settle it with the paper's body
damping ``-c d(delta)/dt`` (c/m = 40 1/s, near-critical for the sway); the slow variant shows the
undamped-sway decay.
"""

import math

import numpy as np
import pytest

from rcfdem_warp.dem import Body, ContactParams, DemSolver, box_walls
from rcfdem_warp.shapes import regular_polygon, square

G = 9.81
CP = ContactParams(kn=1e5, restitution=0.3, friction_angle=30.0)
A = 0.05  # square side (m)
OFFSETS = [0.0, 0.008, -0.005, 0.01]  # a leaning but stable stack (each centre above its support)


def _stack(damping_rate):
    m = 1000.0 * A * A
    bodies = [Body(shape=square(A), density=1000.0, position=(0.1 + OFFSETS[k], 0.5 * A + k * A * 1.01),
                   damping=damping_rate * m) for k in range(len(OFFSETS))]
    return DemSolver(bodies, contact=CP, walls=box_walls((0, 0), (0.2, 0.4)), gravity=(0, -G), device="cpu",
                     use_graph=True)


def _wall_reaction(s):
    """Total force of the walls on the bodies (pair forces cancel in the sum)."""
    return s.arrays()["contact_force"].sum(axis=0)


def test_stack_of_squares_comes_to_rest():
    s = _stack(damping_rate=40.0)
    e_prev, increases = s.energy()["total"], 0
    while s.time < 0.8 - 1e-12:
        s.advance(0.02)
        e = s.energy()["total"]
        increases += e > e_prev + 1e-12 * abs(e_prev)
        e_prev = e
    s.check()
    arr = s.arrays()
    m = 1000.0 * A * A
    weight = len(OFFSETS) * m * G
    assert increases == 0  # every element dissipates or conserves: no energy injection
    v_drop = math.sqrt(2 * G * 0.01 * A)  # speed of the initial drop through the 1 % gaps
    # at rest: the body damping decays any oscillation at least as exp(-c t / 2m) = exp(-20 t):
    # from a sway speed ~0.1 v_drop to ~1e-8 v_drop by t = 0.8 s; 1e-6 allows the slower start
    assert np.abs(arr["velocity"]).max() < 1e-6 * v_drop
    # the stack stands: same order, no toppling, faces nearly level
    np.testing.assert_allclose(arr["position"][:, 0] - 0.1, OFFSETS, atol=0.02 * A)
    assert np.all(np.diff(arr["position"][:, 1]) > 0.95 * A)
    assert np.abs(arr["angle"]).max() < 0.01
    # at rest the floor carries the weight (residual accelerations ~1e-5 g)
    np.testing.assert_allclose(_wall_reaction(s), [0.0, weight], rtol=0, atol=1e-4 * weight)
    # overlaps: the floor carries 4 m g through 6 kp d (wall law); the square-square faces k m g
    # through 12 kp d; a leaning stack loads one side more, so allow twice the mean depth
    assert max(o for _, _, o in s.active_contacts()) < 2 * 3 * m * G / (12 * CP.kp)
    # the floor depth: mean d from 4 m g = kp (6 d - 22 d^2 / a); the lean puts the pressure centre
    # e = x_com - x_bottom off the face centre, making the overlap a wedge d (1 + s), |s| <= q = 6 e / a,
    # whose measure sqrt(12 I_min / A) is d sqrt(1 + q^2) (principal axes of the thin wedge, to
    # O(d/a)); the face's tilt and the 22 d^2 / a term's variation along it: 2 %
    d = 4 * m * G / (6 * CP.kp)
    d = d / (1 - 22 * d / (6 * A))
    e = arr["position"][:, 0].mean() - arr["position"][0, 0]
    q = 6 * e / A
    floor = s.state.wall_overlap.numpy().reshape(-1, 4)[0, 2]
    assert floor == pytest.approx(d * math.sqrt(1 + q * q), rel=0.02)


def test_pile_of_triangles_comes_to_rest():
    rng = np.random.default_rng(0)
    tri = regular_polygon(3, side=0.05)
    m = 1000.0 * tri.area
    bodies = [Body(shape=tri, density=1000.0,
                   position=(0.035 + 0.06 * (k % 5) + 0.002 * rng.random(), 0.05 + 0.06 * (k // 5)),
                   angle=rng.uniform(0, 2 * math.pi), damping=20.0 * m) for k in range(15)]
    s = DemSolver(bodies, contact=ContactParams(kn=2e4, restitution=0.3, friction_angle=30.0),
                  walls=box_walls((0, 0), (0.32, 1.0)), gravity=(0, -G), device="cpu", use_graph=True)
    e0 = s.energy()["total"]
    while s.time < 1.0 - 1e-12:
        s.advance(0.02)
    s.check()
    e = s.energy()
    weight = len(bodies) * m * G
    assert e["total"] < e0 - 0.05 * abs(e0)  # it fell
    # at rest: once the pile has formed (~0.3 s) its rattling (~1e-3 of the released energy)
    # decays at least as exp(-c t / m) = exp(-20 t): ~1e-9 by t = 1 s; 1e-6 is a wide bound
    assert e["kinetic"] < 1e-6 * (e0 - e["total"])
    # walls carry the weight; the side walls only push horizontally and balance each other
    np.testing.assert_allclose(_wall_reaction(s), [0.0, weight], rtol=0, atol=1e-4 * weight)
    # overlaps stay within the law's scale. The softest contact is a 60-degree corner pressed a
    # depth h into a face: overlap area tan(30) h^2, potential gradients ~3/H (H the inradius), so
    # F ~ 6 kp tan(30) h^2 / H; with at most the pile's weight on one contact, h < sqrt(F H / (6 kp tan 30))
    inradius = 0.05 / (2 * math.sqrt(3))
    h_max = math.sqrt(weight * inradius / (6 * 2e4 * math.tan(math.radians(30))))
    assert max(o for _, _, o in s.active_contacts()) < h_max
    assert np.all(s.arrays()["position"][:, 1] > 0)


@pytest.mark.slow
def test_stack_sway_decays_without_body_damping():
    s = _stack(damping_rate=0.0)
    ke = []
    while s.time < 4.0 - 1e-12:
        s.advance(0.01)
        ke.append(s.energy()["kinetic"])
    ke = np.array(ke)
    # the sway (period ~0.3 s) loses energy to the contact dashpots' rocking couples: the kinetic
    # energy's envelope (max over each 0.8 s window) falls by > 5x between the first and last windows
    windows = ke[: len(ke) // 80 * 80].reshape(5, -1).max(axis=1)
    assert windows[-1] < windows[0] / 5
