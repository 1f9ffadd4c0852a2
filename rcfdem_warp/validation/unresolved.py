"""``rcfdem validate unresolved``: the unresolved mode against its drag law (docs/unresolved.md).

* one disk on cells of 8 d (``unresolved-particle``): its slip speed against the Di Felice terminal
  speed at eps = 1 (1 %); its speed in the box frame is reported (2D entrainment);
* homogeneous suspensions at solid fractions 0.1 and 0.3 (``hindered-settling``: disks on a jittered
  lattice in a periodic box of 40 d, 40 x 40 cells, kernel radius 16 d; quick: 24 d, 24 x 24, 10 d,
  one fraction): the superficial slip at the particles against the law's hindered slip, and the
  settling speed in the zero-volume-flux frame against Richardson & Zaki (both 5 %), with the spread
  of the particles' vertical speeds (how far the suspension has left homogeneity);
* over every run: the solid volume on the grid and the exchanged momentum (round-off), the averaged
  continuity after the projection.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..scenes import make_builtin
from ..steppers import build_stepper
from ..unresolved.settings import richardson_zaki_exponent, terminal_slip
from . import register
from .report import Report


def advance(st, end: float, sample=None, every: int = 1, cfl: float = 0.5) -> int:
    """Run a stepper from t = 0 to ``end`` with its adaptive step (renewed every 10 steps), calling
    ``sample(st, t)`` every ``every`` steps; returns the number of steps. No Simulation: no outputs."""
    t, dt_prev, k = 0.0, 0.0, 0
    while t < end * (1 - 1e-12):
        if k % 10 == 0:
            dt = min(st.stable_dt(cfl), end - t)
        st.prepare(t, dt, dt_prev)
        st.step()
        t, dt_prev, k = t + dt, dt, k + 1
        if sample is not None and k % every == 0:
            sample(st, t)
    return k


def _fractions(value) -> list[float]:
    if value is None:
        return []
    if isinstance(value, str):
        return [float(v) for v in value.split(",") if v.strip()]
    if isinstance(value, (int, float)):
        return [float(value)]
    return [float(v) for v in value]


def _law(md):
    d, rho = md["diameter"], md["fluid_density"]
    nu = md["viscosity"] / rho
    weight = (md["density"] - rho) * 9.81 * math.pi * d * d / 4
    return d, rho, nu, weight


def unresolved(device: str = "cpu", quick: bool = False, fractions=None, end_time: float | None = None,
               smoothing: float | None = None, placement: str = "lattice",
               void_fraction_estimate: str = "exclude_self") -> Report:
    fr = _fractions(fractions) or ([0.1] if quick else [0.1, 0.3])
    # quick: a small box and the largest kernel it holds (under half the box); full: the scene's 16 d
    box, cells, default = (24.0, 24, 10.0) if quick else (40.0, 40, 16.0)
    smoothing = float(smoothing or default)
    end = float(end_time or (0.4 if quick else 1.0))
    rep = Report(case="unresolved", title="Unresolved mode against the Di Felice law" + (" [quick]" if quick else ""),
                 device=device, parameters={"solid fractions": fr, "box (d)": box, "cells": cells, "smoothing (d)": smoothing,
                             "end_time": end, "placement": placement,
                             "void fraction estimate": void_fraction_estimate})
    worst = {"volume": 0.0, "momentum": 0.0, "continuity": 0.0}
    t_start = time.perf_counter()

    def track(st):
        b = st.balance()
        drag = max(float(np.abs(b["drag_total"]).max()), 1e-300)
        worst["volume"] = max(worst["volume"], abs(b["solid_volume_error"]))
        worst["momentum"] = max(worst["momentum"], float(b["momentum_balance"].max()) / drag)
        worst["continuity"] = max(worst["continuity"], st.continuity_residual())

    # one particle on a coarse grid
    sc = make_builtin("unresolved-particle", end_time=1.5)
    st = build_stepper(sc, device)
    slip, eps, speed = [], [], []

    def one(s, t):
        track(s)
        if t > 1.0:
            d = s.diagnostics()
            slip.append(d["body_slip"][0])
            eps.append(d["body_void_fraction"][0])
            speed.append(-d["body_velocity"][0, 1])

    advance(st, 1.5, one, every=5)
    d, rho, nu, weight = _law(sc.metadata)
    ut = terminal_slip(weight, 1.0, d, rho, nu)
    rep.check("one disk: slip speed / Di Felice terminal speed at eps = 1", float(np.mean(slip)) / ut, 1.0,
              tolerance=0.01, note=f"U_t = {ut * 100:.3f} cm/s (Re {ut * d / nu:.2f}); eps around the disk "
                                   f"{np.mean(eps):.4f}")
    rep.notes.append(f"one disk: speed in the box frame {np.mean(speed) * 100:.3f} cm/s = {np.mean(speed) / ut:.3f} U_t "
                     "(the disk entrains the fluid its own drag reaction spreads; of the order of the slip in 2D)")
    rows = []
    n = richardson_zaki_exponent(ut * d / nu)
    for phi in fr:
        sc = make_builtin("hindered-settling", solid_fraction=phi, box=box, cells=cells, end_time=end,
                          smoothing=smoothing, placement=placement, void_fraction_estimate=void_fraction_estimate)
        st = build_stepper(sc, device)
        e_bar = 1.0 - sc.metadata["solid_fraction"]
        us, vz, ep, spread = [], [], [], []

        def sample(s, t):
            track(s)
            if t > 0.5 * end:
                dd = s.diagnostics()
                w = dd["body_fluid_velocity"][:, 1] - dd["body_velocity"][:, 1]
                us.append(np.mean(dd["body_void_fraction"] * w))
                ep.append(np.mean(dd["body_void_fraction"]))
                vz.append(-(np.mean(dd["body_velocity"][:, 1]) - s.volume_flux()[1]))
                spread.append(np.std(dd["body_velocity"][:, 1]))

        steps = advance(st, end, sample, every=2)
        law = e_bar * terminal_slip(e_bar * weight, e_bar, d, rho, nu)
        rz = ut * e_bar ** n
        rows.append([sc.metadata["solid_fraction"], len(sc.bodies), steps, round(float(np.mean(ep)), 4),
                     round(float(np.mean(us)) * 100, 4), round(law * 100, 4), round(float(np.mean(vz)) * 100, 4),
                     round(rz * 100, 4), round(float(np.mean(spread)) * 100, 4)])
        rep.check(f"phi = {phi:g}: superficial slip at the particles / the law's hindered slip", float(np.mean(us)) / law,
                  1.0, tolerance=0.05, note="the drag law as applied in a suspension")
        rep.check(f"phi = {phi:g}: settling speed (zero-volume-flux frame) / Richardson-Zaki", float(np.mean(vz)) / rz, 1.0,
                  tolerance=0.05, note=f"U_t eps^n, n = {n:.2f}")
    rep.table("suspensions (speeds in cm/s)", ["solid fraction", "disks", "steps", "eps around a disk",
                                               "eps_p <u_f - v>", "law's hindered slip", "settling (zero-volume-flux)",
                                               "Richardson-Zaki", "spread of the vertical speeds"], rows)
    rep.check("solid volume on the grid (relative error)", worst["volume"], 1e-12, kind="max")
    rep.check("exchanged momentum (relative imbalance)", worst["momentum"], 1e-12, kind="max")
    rep.check("div(eps u) + d(eps)/dt after the projection", worst["continuity"], 1e-4, kind="max", unit="1/s")
    rep.notes.append(f"placement: {placement}. A homogeneous suspension is unstable in the mean-field model: concentration "
                     "fluctuations drive a convection in which particle-rich regions fall faster (the spread of the vertical "
                     "speeds grows). Random placement seeds it with Poisson clusters and settles ~10 % above "
                     "Richardson-Zaki; docs/unresolved.md")
    rep.wall_time = time.perf_counter() - t_start
    return rep


register("unresolved", "rcfdem_warp.validation.unresolved", "unresolved",
         "unresolved mode: one particle's terminal slip, hindered settling at 0.1 and 0.3 (Richardson-Zaki)")
