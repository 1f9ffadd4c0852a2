"""Diagnostics of flows past bodies: force coefficients, the periodic (shedding) state and its
statistics (Strouhal number, mean and amplitude of cd and cl), and for steady wakes the
recirculation length and the separation angle.

Conventions (shared/reference/VALIDATION.md): ``cd = 2 Fx / (rho U^2 D)``, ``cl = 2 Fy / (rho U^2 D)``
per unit span; the cl "amplitude" is half the peak-to-peak range; the "±" on cd is half the drag
oscillation range; ``St = f D / U`` with f the lift frequency.

Periodic-state detection (:func:`periodic_state`): the lift signal is cut into cycles at its upward
crossings of its late-time mean (linear interpolation between samples); walking back from the last
complete cycle, cycles are accepted while their period and amplitude stay within ``rtol_period``
and ``rtol_amplitude`` of the last cycle's. The accepted window is the periodic state; with fewer
than ``min_cycles`` cycles the signal is reported as not (yet) periodic. Growing oscillations of the
transient, and a drift of the mean, end the window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["force_coefficients", "PeriodicState", "periodic_state", "WakeStatistics", "wake_statistics",
           "recirculation_length", "separation_angle", "steady_value"]


def force_coefficients(force: np.ndarray, rho: float, speed: float, diameter: float) -> np.ndarray:
    """2 F / (rho U^2 D) for an array of forces (..., 2) per unit span."""
    return 2.0 * np.asarray(force, dtype=np.float64) / (rho * speed * speed * diameter)


def _crossings(t: np.ndarray, s: np.ndarray, level: float) -> np.ndarray:
    """Times of upward crossings of ``level`` (linear interpolation)."""
    d = s - level
    idx = np.nonzero((d[:-1] < 0) & (d[1:] >= 0))[0]
    frac = d[idx] / (d[idx] - d[idx + 1])
    return t[idx] + frac * (t[idx + 1] - t[idx])


def _window_mean(t: np.ndarray, s: np.ndarray, t0: float, t1: float) -> float:
    """Time average of the sampled s over [t0, t1] (trapezoids, end points interpolated)."""
    grid = np.concatenate([[t0], t[(t > t0) & (t < t1)], [t1]])
    vals = np.interp(grid, t, s)
    return float(np.trapezoid(vals, grid) / (t1 - t0)) if hasattr(np, "trapezoid") else float(
        np.trapz(vals, grid) / (t1 - t0))


@dataclass
class PeriodicState:
    """Result of :func:`periodic_state`."""

    periodic: bool
    """Whether at least ``min_cycles`` consistent cycles were found."""
    n_cycles: int
    """Number of cycles in the accepted window."""
    t_start: float
    t_end: float
    period: float
    """Mean period over the window (nan if no cycle)."""
    amplitude: float
    """Mean half peak-to-peak of the cycles in the window."""
    mean: float
    """Time average over the window."""
    periods: np.ndarray = field(default_factory=lambda: np.zeros(0))
    amplitudes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reason: str = ""

    @property
    def frequency(self) -> float:
        return 1.0 / self.period if self.period > 0 else math.nan


def periodic_state(t, s, min_cycles: int = 3, rtol_period: float = 0.01, rtol_amplitude: float = 0.02,
                   min_amplitude: float = 1e-4) -> PeriodicState:
    """The periodic window at the end of the signal s(t) (see the module docstring)."""
    t = np.asarray(t, dtype=np.float64)
    s = np.asarray(s, dtype=np.float64)
    nan = math.nan
    if len(t) < 8:
        return PeriodicState(False, 0, nan, nan, nan, nan, nan, reason="fewer than 8 samples")
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    level = 0.5 * (s[half].max() + s[half].min())
    ups = _crossings(t, s, level)
    if len(ups) < 2:
        amp = 0.5 * float(s[half].max() - s[half].min())
        return PeriodicState(False, 0, nan, nan, nan, amp, float(s[-1]),
                             reason="no oscillation" if amp < min_amplitude else "fewer than two cycles")
    periods = np.diff(ups)
    amps = np.empty(len(periods))
    means = np.empty(len(periods))
    for k in range(len(periods)):
        sel = (t >= ups[k]) & (t <= ups[k + 1])
        seg = s[sel]
        amps[k] = 0.5 * (seg.max() - seg.min()) if len(seg) else 0.0
        means[k] = _window_mean(t, s, ups[k], ups[k + 1])
    last = len(periods) - 1
    if amps[last] < min_amplitude:
        return PeriodicState(False, 0, nan, nan, nan, float(amps[last]), float(means[last]), periods, amps,
                             reason="no oscillation")
    k0 = last
    while k0 - 1 >= 0:
        k = k0 - 1
        if abs(periods[k] - periods[last]) > rtol_period * periods[last]:
            break
        if abs(amps[k] - amps[last]) > rtol_amplitude * amps[last]:
            break
        if abs(means[k] - means[last]) > rtol_amplitude * amps[last]:
            break
        k0 = k
    n = last - k0 + 1
    t0, t1 = float(ups[k0]), float(ups[last + 1])
    st = PeriodicState(periodic=n >= min_cycles, n_cycles=n, t_start=t0, t_end=t1, period=(t1 - t0) / n,
                       amplitude=float(np.mean(amps[k0:])), mean=_window_mean(t, s, t0, t1),
                       periods=periods, amplitudes=amps)
    if not st.periodic:
        st.reason = f"only {n} consistent cycle(s) at the end (need {min_cycles})"
    return st


@dataclass
class WakeStatistics:
    """Shedding statistics of a body's force signals over the periodic window."""

    periodic: bool
    n_cycles: int
    t_start: float
    t_end: float
    st: float
    """Strouhal number f D / U from the lift (nan if not periodic)."""
    cd_mean: float
    cd_amplitude: float
    """Half of the drag's oscillation range in the window (the ± of Table 1)."""
    cl_amplitude: float
    """Mean half peak-to-peak lift per cycle."""
    cl_mean: float
    cl_rms: float
    reason: str = ""

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def wake_statistics(t, cd, cl, diameter: float = 1.0, speed: float = 1.0, **kw) -> WakeStatistics:
    """St, mean/amplitude of cd and cl over the periodic window of the lift signal (or, when the wake is
    steady, the last values: cd at the end, St = nan)."""
    t = np.asarray(t, float)
    cd = np.asarray(cd, float)
    cl = np.asarray(cl, float)
    ps = periodic_state(t, cl, **kw)
    if ps.n_cycles >= 1 and math.isfinite(ps.t_start):
        t0, t1 = ps.t_start, ps.t_end
        sel = (t >= t0) & (t <= t1)
        cd_mean = _window_mean(t, cd, t0, t1)
        cd_amp = 0.5 * float(cd[sel].max() - cd[sel].min())
        cl_mean = _window_mean(t, cl, t0, t1)
        cl_rms = math.sqrt(max(_window_mean(t, (cl - cl_mean) ** 2, t0, t1), 0.0))
        st = diameter / (speed * ps.period)
        return WakeStatistics(ps.periodic, ps.n_cycles, t0, t1, st if ps.periodic else math.nan, cd_mean, cd_amp,
                              ps.amplitude, cl_mean, cl_rms, ps.reason)
    return WakeStatistics(False, 0, math.nan, math.nan, math.nan, float(cd[-1]), 0.0, 0.0, float(cl[-1]), 0.0,
                          ps.reason)


def steady_value(t, s, window: float) -> tuple[float, float]:
    """(mean over the last ``window`` of time, its max deviation): the value and drift of a signal that
    should have settled."""
    t = np.asarray(t, float)
    s = np.asarray(s, float)
    sel = t >= t[-1] - window
    return float(np.mean(s[sel])), float(np.max(np.abs(s[sel] - s[-1])))


def _interpolator(xc: np.ndarray, yc: np.ndarray, f: np.ndarray):
    """Bilinear interpolation of ``f`` (len(xc), len(yc)) on the rectilinear grid (xc, yc): a callable of
    an (n, 2) array of points, nan outside the grid. numpy only (scipy is not a dependency)."""
    xc = np.asarray(xc, float)
    yc = np.asarray(yc, float)
    f = np.asarray(f, float)

    def _locate(axis: np.ndarray, q: np.ndarray):
        i = np.clip(np.searchsorted(axis, q, side="right") - 1, 0, len(axis) - 2)
        w = (q - axis[i]) / (axis[i + 1] - axis[i])
        return i, w, (q < axis[0]) | (q > axis[-1])

    def evaluate(points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, float)
        i, wx, out_x = _locate(xc, points[:, 0])
        j, wy, out_y = _locate(yc, points[:, 1])
        val = ((1 - wx) * (1 - wy) * f[i, j] + wx * (1 - wy) * f[i + 1, j]
               + (1 - wx) * wy * f[i, j + 1] + wx * wy * f[i + 1, j + 1])
        val[out_x | out_y] = np.nan
        return val

    return evaluate


def recirculation_length(xc: np.ndarray, yc: np.ndarray, u: np.ndarray, centre, radius: float,
                         samples_per_cell: int = 8) -> float:
    """Length L of the closed wake behind a body at ``centre`` (flow along +x): from the rear point
    ``centre + (radius, 0)`` to where the centreline velocity u(x, y_c) turns from negative to positive.
    ``u`` is the cell-centre field (len(xc), len(yc)); 0 when there is no reversed flow."""
    cx, cy = float(centre[0]), float(centre[1])
    h = float(np.min(np.diff(xc)))
    x = np.arange(cx + radius, xc[-1], h / samples_per_cell)
    vals = _interpolator(xc, yc, u)(np.column_stack([x, np.full_like(x, cy)]))
    neg = np.nonzero(vals < 0)[0]
    if len(neg) == 0:
        return 0.0
    k = neg[0]
    while k + 1 < len(vals) and vals[k + 1] < 0:
        k += 1
    if k + 1 >= len(vals):
        return math.nan
    x0 = x[k] + (x[k + 1] - x[k]) * vals[k] / (vals[k] - vals[k + 1])
    return float(x0 - (cx + radius))


def separation_angle(xc: np.ndarray, yc: np.ndarray, u: np.ndarray, v: np.ndarray, centre, radius: float,
                     h: float, n_angles: int = 721) -> float:
    """Separation angle (degrees, measured from the rear stagnation point, upper side) of a steady wake
    past a circle: where the wall shear of the tangential velocity changes sign. The wall shear at each
    angle is estimated from the tangential velocity at r = R + h and R + 2h as ``(4 u1 - u2)/(2h)`` (the
    slope at r = R of the parabola through 0 at the wall and the two samples). Flow along +x; nan if
    the shear does not change sign (no separation)."""
    cx, cy = float(centre[0]), float(centre[1])
    th = np.linspace(0.0, math.pi, n_angles)  # 0: rear (downstream) point, pi: front
    iu, iv = _interpolator(xc, yc, u), _interpolator(xc, yc, v)
    shear = np.zeros_like(th)
    ut = []
    for r in (radius + h, radius + 2 * h):
        pts = np.column_stack([cx + r * np.cos(th), cy + r * np.sin(th)])
        ut.append(-iu(pts) * np.sin(th) + iv(pts) * np.cos(th))  # counter-clockwise tangential velocity
    shear = (4 * ut[0] - ut[1]) / (2 * h)
    # reversed flow near the rear: shear > 0 (counter-clockwise, towards the front); attached: < 0.
    # The rear point itself has zero shear by symmetry: start a few degrees off it.
    k = int(np.searchsorted(th, math.radians(3.0)))
    if not shear[k] > 0:
        return math.nan
    while k + 1 < len(shear) and shear[k + 1] > 0:
        k += 1
    if k + 1 >= len(shear):
        return math.nan
    a = th[k] + (th[k + 1] - th[k]) * shear[k] / (shear[k] - shear[k + 1])
    return float(math.degrees(a))
