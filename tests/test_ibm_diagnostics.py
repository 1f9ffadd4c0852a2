"""Wake diagnostics on synthetic signals and fields with known answers: periodic-state detection,
Strouhal number, cd/cl statistics, recirculation length, separation angle."""

import math

import numpy as np
import pytest

from rcfdem_warp.ibm.diagnostics import (force_coefficients, periodic_state, recirculation_length, separation_angle,
                                         steady_value, wake_statistics)


def _signal(f=0.17, amp=0.33, t_end=150.0, dt=0.01, growth=0.25, t_sat=60.0, seed=0):
    """A lift that grows from noise (exponentially, rate ``growth``) and saturates at ``amp`` around t_sat,
    with a matching drag (mean 1.4, oscillating at 2f with amplitude 0.01)."""
    t = np.arange(0.0, t_end, dt)
    env = amp / (1.0 + np.exp(-growth * (t - t_sat)))
    cl = env * np.sin(2 * math.pi * f * t) + 1e-4 * np.random.default_rng(seed).standard_normal(len(t))
    cd = 1.4 + (env / amp) * 0.01 * np.cos(4 * math.pi * f * t)
    return t, cd, cl


def test_periodic_state_of_a_growing_then_saturated_signal():
    t, cd, cl = _signal()
    ps = periodic_state(t, cl)
    assert ps.periodic
    # the window excludes the growth phase: the envelope is within 2 % of saturation only after
    # t_sat + ln(50)/growth ~ 75.6
    assert ps.t_start > 70.0
    assert ps.n_cycles >= 10
    # period from interpolated crossings over >= 10 cycles: error ~ dt^2 + noise/slope, far below 1e-4
    assert ps.frequency == pytest.approx(0.17, rel=1e-4)
    assert ps.amplitude == pytest.approx(0.33, rel=5e-3)  # sampled peaks: (2 pi f dt)^2 / 2 ~ 6e-5; envelope 0.5 %


def test_wake_statistics():
    t, cd, cl = _signal()
    w = wake_statistics(t, cd, cl, diameter=2.0, speed=4.0)
    assert w.periodic and w.st == pytest.approx(0.17 * 2.0 / 4.0, rel=1e-4)
    assert w.cd_mean == pytest.approx(1.4, abs=2e-4)  # whole lift cycles hold whole drag cycles
    assert w.cd_amplitude == pytest.approx(0.01, rel=0.02)
    assert w.cl_amplitude == pytest.approx(0.33, rel=5e-3)
    assert w.cl_rms == pytest.approx(0.33 / math.sqrt(2), rel=5e-3)
    assert abs(w.cl_mean) < 1e-3


def test_not_yet_periodic_and_steady_signals():
    t, cd, cl = _signal(t_end=70.0)  # still growing at the end
    ps = periodic_state(t, cl)
    assert not ps.periodic and "consistent cycle" in ps.reason
    w = wake_statistics(t, cd, cl)
    assert not w.periodic and math.isnan(w.st)
    t = np.linspace(0, 50, 5000)
    steady = 2.05 + 0.5 * np.exp(-t / 5)
    ps = periodic_state(t, 1e-7 * np.sin(t))
    assert not ps.periodic and ps.reason == "no oscillation"
    val, drift = steady_value(t, steady, 5.0)
    # 0.5 exp(-9) and 0.5 exp(-9) (1 - exp(-1)) = 3.9e-5 over the last 5 time units
    assert val == pytest.approx(2.05, abs=1e-4) and drift < 4e-5


def test_force_coefficients():
    c = force_coefficients(np.array([[0.7, -0.2]]), rho=1000.0, speed=0.1, diameter=0.02)
    np.testing.assert_allclose(c, [[0.7 * 2 / (1000 * 0.01 * 0.02), -0.2 * 2 / (1000 * 0.01 * 0.02)]])


def _rankine_wake(L, R=0.5):
    """A synthetic centreline velocity u(x, y) = U (x - x_r - L)(...)-like field: negative behind the body
    for a length L, positive after."""
    xc = np.linspace(-3, 10, 521)
    yc = np.linspace(-3, 3, 241)
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    u = np.tanh(X - R - L) * np.exp(-Y**2) + (1 - np.exp(-Y**2))
    return xc, yc, u


@pytest.mark.parametrize("L", [0.93, 2.3])
def test_recirculation_length(L):
    xc, yc, u = _rankine_wake(L)
    # linear interpolation of a smooth field sampled every 0.025: error ~ h^2 u''/u' -> 1e-4 of a cell
    assert recirculation_length(xc, yc, u, (0.0, 0.0), 0.5) == pytest.approx(L, abs=1e-3)
    assert recirculation_length(xc, yc, np.ones_like(u), (0.0, 0.0), 0.5) == 0.0


@pytest.mark.parametrize("theta_s", [43.5, 53.7])
def test_separation_angle(theta_s):
    """A field whose tangential velocity near the circle is -U f(r) sin(theta - theta_s)-like: its wall
    shear changes sign at theta_s (measured from the rear point)."""
    R, h = 0.5, 1.0 / 40
    xc = np.arange(-2, 2, h / 2) + h / 4
    yc = np.arange(-2, 2, h / 2) + h / 4
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    r = np.hypot(X, Y)
    th = np.arctan2(Y, X)
    ts = math.radians(theta_s)
    # u_theta = (r - R) * sin(ts - |th|) sign(th): positive (reversed) for |th| < ts on the upper side
    ut = (r - R) * np.sin(ts - np.abs(th)) * np.sign(th)
    u = -ut * np.sin(th)
    v = ut * np.cos(th)
    # bilinear interpolation on a grid of h/2 of a field linear in r: the shear zero is found to ~0.1 deg
    assert separation_angle(xc, yc, u, v, (0.0, 0.0), R, h) == pytest.approx(theta_s, abs=0.2)
    # attached everywhere (no reversed flow behind the body): no separation angle
    ut = -(r - R) * np.sign(th)
    assert math.isnan(separation_angle(xc, yc, -ut * np.sin(th), ut * np.cos(th), (0.0, 0.0), R, h))


def test_bilinear_interpolator_is_exact_for_bilinear_fields_and_nan_outside():
    from rcfdem_warp.ibm.diagnostics import _interpolator

    xc = np.array([0.0, 0.3, 1.0, 1.7, 2.0])  # non-uniform on purpose
    yc = np.array([-1.0, -0.2, 0.5, 1.0])
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    f = 1.0 + 2.0 * X - 3.0 * Y + 0.5 * X * Y
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 2, 50), rng.uniform(-1, 1, 50)])
    exact = 1.0 + 2.0 * pts[:, 0] - 3.0 * pts[:, 1] + 0.5 * pts[:, 0] * pts[:, 1]
    # bilinear interpolation reproduces a bilinear function: only round-off remains
    assert np.max(np.abs(_interpolator(xc, yc, f)(pts) - exact)) < 1e-12
    outside = _interpolator(xc, yc, f)(np.array([[-0.1, 0.0], [1.0, 1.1]]))
    assert np.all(np.isnan(outside))


def test_bessel_ratio_against_tables_and_large_argument_expansion():
    from rcfdem_warp.validation.cylinder import bessel_k1_over_k0, stokes_coefficients

    # Abramowitz & Stegun table 9.8: K0(1) = 0.4210244382, K1(1) = 0.6019072302 (10 digits)
    assert bessel_k1_over_k0(1.0).real == pytest.approx(0.6019072302 / 0.4210244382, rel=1e-9)
    # K0(0.1) = 2.4270690247, K1(0.1) = 9.8538447809 (A&S table 9.8)
    assert bessel_k1_over_k0(0.1).real == pytest.approx(9.8538447809 / 2.4270690247, rel=1e-9)
    # large |z|: K1/K0 = 1 + 1/(2z) - 1/(8z^2) + O(z^-3); at |z| = 70 the remainder is ~1e-7
    z = 50.0 * (1 + 1j)
    assert abs(bessel_k1_over_k0(z) - (1 + 1 / (2 * z) - 1 / (8 * z * z))) < 1e-6
    # Stokes' coefficients tend to Wang's expansion k1 ~ 1 + 4/sqrt(pi b), k2 ~ 4/sqrt(pi b) - 1/(pi b)...
    # at beta = 1e4 the leading terms are within 1 % of k - 1
    k1, k2 = stokes_coefficients(1e4)
    lead = 4 / math.sqrt(math.pi * 1e4)
    assert (k1 - 1) == pytest.approx(lead, rel=0.01)
    assert k2 == pytest.approx(lead, rel=0.01)
