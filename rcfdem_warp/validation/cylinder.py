"""Validation of the immersed boundary method on the flow past a cylinder (seed paper section 3.1,
shared/reference/VALIDATION.md section 1), and on prescribed motion (towed cylinder).

Cases (``rcfdem validate CASE``):

* ``cylinder --re 100|150|200``: wake statistics over the periodic state against Table 1: St within
  2 % of Williamson's experiment, mean cd inside the published band, cl amplitude within 8 % of the
  body-conformal result (Liu, Zheng & Sung 1998); checked at D/40, other resolutions tabulated
  (``-p resolutions=20,40,80``).
* ``cylinder --re 20|40``: steady wake: cd, recirculation length L/D, separation angle.
* ``cylinder-towed``: a cylinder towed at constant speed through fluid at rest against its Galilean
  twin, the fixed cylinder in a stream started impulsively on the same grid: drag histories and
  recirculation lengths must agree.

``--quick``: a coarse, short version (the test suite runs it) on a reduced domain, with tolerances
measured for that resolution (see each check's note).
"""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np

from ..errors import ConfigError
from ..ibm.diagnostics import force_coefficients, recirculation_length, separation_angle, steady_value, wake_statistics
from ..schedule import Schedule
from ..scenes.cylinder import STEADY_RE_LIMIT, cylinder as cylinder_scene, cylinder_oscillating as oscillating_scene
from ..scenes.cylinder import cylinder_towed as towed_scene
from ..simulation import Simulation
from . import register
from .report import Report

# Table 1 of the seed paper / VALIDATION.md section 1: (cd mean, cd ±, cl amplitude, St) per source
TABLE1 = {
    100: {"Liu et al. 1998 (body-conformal)": (1.350, 0.012, 0.339, 0.165), "Williamson 1989 (experiment)": (None, None, None, 0.166),
          "Ji et al. 2012 (IBM)": (1.402, 0.010, 0.349, 0.167), "Uhlmann 2005 (IBM)": (1.453, 0.011, 0.339, 0.169),
          "seed paper (IBM)": (1.399, 0.010, 0.339, 0.168)},
    150: {"Liu et al. 1998 (body-conformal)": (1.33, 0.03, 0.53, 0.182), "Williamson 1989 (experiment)": (None, None, None, 0.183),
          "Ji et al. 2012 (IBM)": (1.385, 0.027, 0.538, 0.186), "seed paper (IBM)": (1.404, 0.028, 0.527, 0.184)},
    200: {"Liu et al. 1998 (body-conformal)": (1.31, 0.049, 0.69, 0.192), "Williamson 1989 (experiment)": (None, None, None, 0.197),
          "Ji et al. 2012 (IBM)": (1.391, 0.047, 0.699, 0.198), "seed paper (IBM)": (1.430, 0.040, 0.684, 0.198)},
}
ST_EXPERIMENT = {100: 0.166, 150: 0.183, 200: 0.197}
CL_BODY_CONFORMAL = {100: 0.339, 150: 0.53, 200: 0.69}
CD_BODY_CONFORMAL = {100: 1.350, 150: 1.33, 200: 1.31}
# steady wakes (VALIDATION.md: Dennis & Chang 1970, Fornberg 1980, Taira & Colonius 2007); separation angles
# from the rear stagnation point: Dennis & Chang 43.7 / 53.8 deg, Taira & Colonius 43.3 / 53.7 deg
STEADY = {20: {"cd": (2.00, 2.09), "L/D": (0.91, 0.94), "theta": (43.3, 43.7)},
          40: {"cd": (1.50, 1.58), "L/D": (2.13, 2.35), "theta": (53.7, 53.8)}}


def cd_band(re: int) -> tuple[float, float]:
    """Published band of the mean drag in Table 1: lowest mean minus its ± to highest mean plus its ±
    (Re 100: 1.338-1.464, the issue's "1.33-1.46")."""
    rows = [v for v in TABLE1[re].values() if v[0] is not None]
    return min(a - b for a, b, _, _ in rows), max(a + b for a, b, _, _ in rows)


def _parse_list(value, cast=int) -> list:
    if value is None:
        return []
    if isinstance(value, (list, tuple)):
        return [cast(v) for v in value]
    if isinstance(value, str):
        return [cast(float(v)) for v in value.replace(";", ",").split(",") if v.strip()]
    return [cast(value)]


def run_scene(scene, device: str = "cpu", output_dir: str | None = None, drain_every: int = 1000,
              progress: str | None = None) -> dict:
    """Run a cylinder scene through the Simulation; return the per-step force coefficients, the final
    fields and the cost."""
    md = scene.metadata
    missing = [k for k in ("diameter", "speed", "density") if k not in md]
    if missing:  # no silent 1.0: a coefficient with a wrong reference reads plausible and is wrong
        raise ConfigError(f"scene {scene.name!r}: metadata needs {missing} (the reference diameter, speed and "
                          "density of cd = 2 F / (rho U^2 D)) to form force coefficients")
    sim = Simulation(scene, device=device, out_dir=output_dir, write_outputs=output_dir is not None,
                     progress=progress, overwrite=True)
    st = sim.stepper
    rows = []
    sim.add_callback("ibm-forces", lambda s: rows.append(s.stepper.drain_force_history()),
                     Schedule.every_iterations(min(drain_every, st.history_capacity // 2)))
    steps = []
    sim.add_callback("ibm-steps", lambda s: steps.append(s.stepper.drain_step_stats()),
                     Schedule.every_iterations(min(drain_every, st.history_capacity // 2)))
    t0 = time.perf_counter()
    summary = sim.run(whole=True)
    wall = time.perf_counter() - t0
    rows.append(st.drain_force_history())
    steps.append(st.drain_step_stats())
    hist = np.concatenate([r for r in rows if len(r)]) if rows else np.zeros((0, 4))
    sh = np.concatenate([r for r in steps if len(r)]) if steps else np.zeros((0, 7))
    late = sh[sh[:, 0] >= 0.5 * sh[-1, 0]] if len(sh) else sh  # developed flow: the second half
    c = force_coefficients(hist[:, 1:3], md["density"], md["speed"], md["diameter"])
    fields = st.fluid.centre_fields()
    ibm = st.ibm_stats()
    return {"t": hist[:, 0], "cd": c[:, 0], "cl": c[:, 1], "torque": hist[:, 3], "fields": fields,
            "xc": st.grid.ax.centres, "yc": st.grid.ay.centres, "h": st.model.h, "wall": wall,
            "steps": summary.iterations, "cells": st.grid.cells, "markers": st.model.marker_count,
            "device": summary.device, "mean_inner": ibm["ibm_mean_inner_iterations"],
            "mean_outer": ibm["ibm_mean_outer_iterations"], "max_slip": ibm["ibm_max_slip_seen"],
            "slip_rms_late": float(np.mean(late[:, 3])) if len(late) else float("nan"),
            "slip_max_late": float(np.max(late[:, 4])) if len(late) else float("nan"),
            "inner_late": float(np.mean(late[:, 1])) if len(late) else float("nan"),
            "outer_late": float(np.mean(late[:, 2])) if len(late) else float("nan"),
            "history_lost": st.history_lost,
            "position": st.state.x.numpy()[0].copy(), "end_time": summary.time}


def _save(output_dir: str | None, tag: str, res: dict) -> None:
    if output_dir is None:
        return
    os.makedirs(output_dir, exist_ok=True)
    np.savez_compressed(os.path.join(output_dir, f"forces-{tag}.npz"), t=res["t"], cd=res["cd"], cl=res["cl"],
                        torque=res["torque"])


def _quick_domain(re: float) -> dict:
    # a reduced domain (24D x 16D, 6D upstream) and D/10: the suite's coarse version (tolerances measured for it)
    return {"length": 24.0, "width": 16.0, "upstream": 6.0, "core": (-1.5, 4.5, 1.5)}


def cylinder(device: str = "cpu", quick: bool = False, re: float = 100.0, resolutions=None, check_resolution=None,
             end_time: float | None = None, output_dir: str | None = None, progress: str | None = None,
             **scene_params) -> Report:
    """Flow past a fixed cylinder at Re (steady for Re < 47, shedding above); see the module docstring."""
    re_key = int(round(float(re)))
    steady = re < STEADY_RE_LIMIT
    if not steady and re_key not in TABLE1:
        raise ConfigError(f"re = {re!r} is not allowed for the cylinder validation: 20, 40 (steady) or 100, 150, 200")
    if steady and re_key not in STEADY:
        raise ConfigError(f"re = {re!r} is not allowed for the cylinder validation: 20, 40 (steady) or 100, 150, 200")
    if quick:
        res_list = _parse_list(resolutions) or [10]
        check_res = int(check_resolution or res_list[-1])
        scene_params = {**_quick_domain(re), **scene_params}
        end_time = end_time or (40.0 if steady else 50.0)
    else:
        res_list = _parse_list(resolutions) or [20, 40]
        check_res = int(check_resolution or (40 if 40 in res_list else res_list[-1]))
    rep = Report(case="cylinder", title=f"Flow past a fixed cylinder, Re = {re:g}"
                 + (" (steady wake)" if steady else " (vortex shedding)") + (" [quick]" if quick else ""),
                 device=device, parameters={"re": re, "resolutions": res_list, "checked at": f"D/{check_res}",
                                            "quick": quick, **{k: v for k, v in scene_params.items()}})
    results = {}
    for res in res_list:
        sc = cylinder_scene(re=float(re), resolution=int(res), end_time=end_time, **scene_params)
        r = run_scene(sc, device=device, output_dir=None if output_dir is None else os.path.join(output_dir, f"d{res}"),
                      progress=progress)
        _save(output_dir, f"re{re:g}-d{res}", r)
        results[res] = r
    if steady:
        _steady_report(rep, results, re_key, check_res, quick)
    else:
        _wake_report(rep, results, re_key, check_res, quick)
    cost_rows = [[f"D/{res}", r["cells"], r["markers"], r["steps"], round(r["wall"], 1),
                  round(r["cells"] * r["steps"] / r["wall"] / 1e6, 3), round(r["mean_inner"], 2), round(r["mean_outer"], 2),
                  f"{r['slip_rms_late']:.2g}", f"{r['slip_max_late']:.2g}"] for res, r in results.items()]
    rep.table("cost and IBM convergence (slips over U, per step, second half of the run)",
              ["grid", "cells", "markers", "steps", "wall s", "Mcell-steps/s", "mean inner its", "mean outer its",
               "mean RMS slip", "max slip"], cost_rows)
    if output_dir is not None:
        summary = {str(res): {k: (v.tolist() if isinstance(v, np.ndarray) and v.size < 64 else v)
                              for k, v in r.items() if k not in ("t", "cd", "cl", "torque", "fields", "xc", "yc",
                                                                 "step_stats")} for res, r in results.items()}
        with open(os.path.join(output_dir, f"summary-re{re:g}.json"), "w") as f:
            json.dump(summary, f, indent=2, default=float)
    return rep


def _wake_report(rep: Report, results: dict, re: int, check_res: int, quick: bool) -> None:
    rows = []
    stats = {}
    for res, r in results.items():
        # quick: the short run reaches only a few cycles; accept 5 % amplitude drift between them
        w = wake_statistics(r["t"], r["cd"], r["cl"], rtol_amplitude=0.05 if quick else 0.02)
        stats[res] = w
        rows.append([f"D/{res}", f"{w.cd_mean:.4f} ± {w.cd_amplitude:.4f}", round(w.cl_amplitude, 4), round(w.st, 4),
                     w.n_cycles, f"{w.t_start:.1f}-{w.t_end:.1f}", "yes" if w.periodic else f"no ({w.reason})"])
    for src, (cdm, cda, cla, st) in TABLE1[re].items():
        rows.append([src, "-" if cdm is None else f"{cdm:.3f} ± {cda:.3f}", "-" if cla is None else cla, st, "", "", ""])
    rep.table(f"Re = {re}: mean cd ± half range, cl amplitude, St (our rows: periodic window of the lift)",
              ["grid / source", "cd", "cl amplitude", "St", "cycles", "window", "periodic"], rows)
    w = stats[check_res]
    lo, hi = cd_band(re)
    st_ref, cl_ref, cd_bc = ST_EXPERIMENT[re], CL_BODY_CONFORMAL[re], CD_BODY_CONFORMAL[re]
    if quick:
        # D/10 on a 24D x 16D domain (blockage 1/16), t = 50: measured St +0.3 %, cd 1.47 (+9 % against the
        # body-conformal value: coarse diffuse interface and blockage), cl amplitude +3 %; the tolerances
        # are about twice (cd: 1.5 times) those errors
        rep.check(f"periodic shedding, cycles (D/{check_res})", w.n_cycles, 3, kind="min",
                  note="at least 3 consistent lift cycles at the end of the run")
        rep.check(f"St (D/{check_res})", w.st, st_ref, tolerance=0.04 * st_ref,
                  note="quick: 4 % (D/10, reduced domain); full case: 2 %")
        rep.check(f"mean cd (D/{check_res})", w.cd_mean, 1.45, tolerance=0.10,
                  note="quick: 1.35-1.55 (D/10 and blockage 1/16 read 6-9 % above the body-conformal 1.35)")
        rep.check(f"cl amplitude (D/{check_res})", w.cl_amplitude, cl_ref, tolerance=0.10 * cl_ref,
                  note="quick: 10 % of the body-conformal value")
    else:
        rep.check(f"periodic shedding, cycles (D/{check_res})", w.n_cycles, 10, kind="min",
                  note="VALIDATION.md: average over at least 10 shedding cycles")
        rep.check(f"St (D/{check_res})", w.st, st_ref, tolerance=0.02 * st_ref,
                  note="within 2 % of Williamson's experiment")
        rep.check(f"mean cd (D/{check_res})", w.cd_mean, 0.5 * (lo + hi), tolerance=0.5 * (hi - lo),
                  note=f"inside the published band of Table 1, {lo:.3f}-{hi:.3f}")
        rep.check(f"cl amplitude (D/{check_res})", w.cl_amplitude, cl_ref, tolerance=0.08 * cl_ref,
                  note="within 8 % of the body-conformal result (Liu et al. 1998)")
    rep.notes.append(f"cd over-prediction against the body-conformal result (Liu et al.: {cd_bc}) at D/{check_res}: "
                     f"{100 * (w.cd_mean / cd_bc - 1):+.1f} % (the seed paper's IBM: "
                     f"{100 * (TABLE1[re]['seed paper (IBM)'][0] / cd_bc - 1):+.1f} %).")
    if len(results) > 1:
        ks = sorted(results)
        conv = [[f"D/{k}", round(stats[k].st, 4), f"{100 * (stats[k].st / st_ref - 1):+.2f} %", round(stats[k].cd_mean, 4),
                 f"{100 * (stats[k].cd_mean / cd_bc - 1):+.2f} %", round(stats[k].cl_amplitude, 4),
                 f"{100 * (stats[k].cl_amplitude / cl_ref - 1):+.2f} %"] for k in ks]
        rep.table("grid convergence (errors against the experiment's St and the body-conformal cd, cl)",
                  ["grid", "St", "St error", "cd", "cd vs BCM", "cl amp", "cl vs BCM"], conv)


def _steady_report(rep: Report, results: dict, re: int, check_res: int, quick: bool) -> None:
    ref = STEADY[re]
    rows = []
    meas = {}
    for res, r in results.items():
        window = 5.0
        # the last 0.5 D/U are left out: the steps that land on the end time change dt, which
        # perturbs the forcing (and cd) for a few steps
        keep = r["t"] <= r["t"][-1] - 0.5
        cd, drift = steady_value(r["t"][keep], r["cd"][keep], window)
        f = r["fields"]
        centre = (r["position"][0], r["position"][1])
        L = recirculation_length(r["xc"], r["yc"], f["u"], centre, 0.5)
        th = separation_angle(r["xc"], r["yc"], f["u"], f["v"], centre, 0.5, r["h"])
        meas[res] = (cd, drift, L, th)
        rows.append([f"D/{res}", round(cd, 4), f"{drift:.2g}", round(L, 3), round(th, 2)])
    rows.append(["published", f"{ref['cd'][0]}-{ref['cd'][1]}", "", f"{ref['L/D'][0]}-{ref['L/D'][1]}",
                 f"{ref['theta'][0]}-{ref['theta'][1]}"])
    rep.table(f"Re = {re}, steady wake at the end of the run", ["grid", "cd", "cd drift (last 5 D/U)", "L/D",
                                                                "separation angle (deg)"], rows)
    cd, drift, L, th = meas[check_res]
    lo, hi = ref["cd"]
    Llo, Lhi = ref["L/D"]
    tlo, thi = ref["theta"]
    if quick:
        # D/10 on a 24D x 16D domain (blockage 1/16), t = 40: measured cd 1.75 (0.17 above the band: blockage
        # and the diffuse interface, ~h/2 thick, at D/h = 10), L/D 2.45 (0.1 above, still growing slowly),
        # separation 50.6 deg; tolerances about 1.5 times those deviations
        rep.check(f"cd (D/{check_res})", cd, 0.5 * (lo + hi), tolerance=0.5 * (hi - lo) + 0.25,
                  note=f"quick: band {lo}-{hi} widened by 0.25")
        rep.check(f"L/D (D/{check_res})", L, 0.5 * (Llo + Lhi), tolerance=0.5 * (Lhi - Llo) + 0.25,
                  note="quick: band widened by 0.25 D (2.5 cells)")
        rep.check(f"separation angle (D/{check_res})", th, 0.5 * (tlo + thi), tolerance=0.5 * (thi - tlo) + 6.0,
                  unit="deg", note="quick: +-6 deg (D/10)")
    else:
        rep.check(f"cd (D/{check_res})", cd, 0.5 * (lo + hi), tolerance=0.5 * (hi - lo) + 0.02 * hi,
                  note=f"published band {lo}-{hi}, +2 % (VALIDATION.md: diffuse-interface IBMs read cd 1-3 % high)")
        rep.check(f"L/D (D/{check_res})", L, 0.5 * (Llo + Lhi), tolerance=0.5 * (Lhi - Llo) + 0.05 * Lhi,
                  note=f"published band {Llo}-{Lhi}, +5 %")
        rep.check(f"separation angle (D/{check_res})", th, 0.5 * (tlo + thi), tolerance=0.5 * (thi - tlo) + 3.0,
                  unit="deg", note="Dennis & Chang 1970, Taira & Colonius 2007; +-3 deg for the diffuse interface")
        rep.check(f"cd settled (D/{check_res})", drift, 2e-3 * cd, kind="max",
                  note="max |cd - cd_end| over the last 5 D/U below 0.2 % (steady)")


def cylinder_towed(device: str = "cpu", quick: bool = False, re: float = 40.0, resolution: int | None = None,
                   end_time: float | None = None, output_dir: str | None = None, **scene_params) -> Report:
    """Towed cylinder in fluid at rest against the fixed cylinder in a stream, same grid and Re."""
    res = int(resolution or (10 if quick else 20))
    end = float(end_time or (8.0 if quick else 20.0))
    params = dict(re=float(re), resolution=res, end_time=end, **scene_params)
    if quick:
        params.setdefault("start", 14.0)
        params.setdefault("length", 30.0)
        params.setdefault("width", 20.0)
    rep = Report(case="cylinder-towed", title=f"Cylinder towed at constant speed vs fixed in a stream, Re = {re:g}"
                 + (" [quick]" if quick else ""), device=device, parameters={**params, "quick": quick})
    towed = run_scene(towed_scene(**params), device=device,
                      output_dir=None if output_dir is None else os.path.join(output_dir, "towed"))
    fixed = run_scene(towed_scene(fixed=True, **params), device=device,
                      output_dir=None if output_dir is None else os.path.join(output_dir, "fixed"))
    _save(output_dir, "towed", towed)
    _save(output_dir, "fixed", fixed)
    # compare the drag histories on common times after the start-up (t >= 1 D/U) and before the last
    # half time unit: the Simulation shortens the last steps to land on the end time, and the force
    # estimate has a transient after an abrupt change of dt (+3 % for a halving, gone in ~20 steps:
    # the slip of u^n is corrected with weight 1/dt)
    t = np.linspace(max(1.0, 0.1 * end), end - 0.5, 200)
    cd_t = np.interp(t, towed["t"], towed["cd"])
    cd_f = np.interp(t, fixed["t"], fixed["cd"])
    diff = float(np.max(np.abs(cd_t - cd_f)) / np.mean(np.abs(cd_f)))
    late = t >= 0.5 * end
    mean_t, mean_f = float(np.mean(cd_t[late])), float(np.mean(cd_f[late]))
    # recirculation bubbles at the end: the towed one in its own frame (velocity relative to the body, u + U)
    ft, ff = towed["fields"], fixed["fields"]
    Lt = recirculation_length(towed["xc"], towed["yc"], ft["u"] + 1.0, towed["position"], 0.5)  # u - u_body
    Lf = recirculation_length(fixed["xc"], fixed["yc"], ff["u"], fixed["position"], 0.5)
    rep.table("drag of the towed and the fixed cylinder", ["t", "cd towed", "cd fixed"],
              [[round(float(a), 3), round(float(b), 4), round(float(c), 4)] for a, b, c in
               zip(t[::20], cd_t[::20], cd_f[::20])])
    rep.table("cost", ["run", "cells", "steps", "wall s", "mean inner its", "max slip / U"],
              [[k, r["cells"], r["steps"], round(r["wall"], 1), round(r["mean_inner"], 2), f"{r['max_slip']:.2g}"]
               for k, r in (("towed", towed), ("fixed", fixed))])
    # The two runs are the same flow in two frames; they differ by the discretisation: the towed markers
    # cross the grid (sampling the delta kernels at all sub-cell offsets), the convective truncation
    # error depends on the velocity relative to the grid, and the time steps differ. Measured: max
    # difference of cd(t) 3.9 % (D/10, quick) and 0.63 % (D/20), mean 2.2 % and 0.2 %, L/D 2.3 % and
    # 0.7 %; the tolerances are 1.5-3 times the measured differences at each resolution.
    tol_max, tol_mean, tol_L = (0.06, 0.04, 0.05) if quick else (0.02, 0.01, 0.03)
    rep.check("max relative difference of cd(t), 1 <= t <= end - 0.5", diff, tol_max, kind="max",
              note=f"towed vs fixed drag histories agree within {100 * tol_max:g} % at every time")
    rep.check("mean cd, second half of the run (towed)", mean_t, mean_f, tolerance=tol_mean * mean_f,
              note=f"equal to the fixed cylinder's within {100 * tol_mean:g} %")
    rep.check("recirculation length L/D at the end (towed)", Lt, Lf, tolerance=max(tol_L * Lf, 1.0 / res),
              note=f"equal to the fixed cylinder's within {100 * tol_L:g} % or one cell")
    return rep


def stokes_coefficients(beta: float) -> tuple[float, float]:
    """Linear (KC -> 0) force on a cylinder oscillating with velocity U in fluid at rest (Stokes 1851):
    F = -rho A [k1 dU/dt + omega k2 U], k1 - i k2 = 1 + 4 K1(z) / (z K0(z)), z = R sqrt(i omega / nu),
    |z|^2 = pi beta / 2 with beta = D^2 / (nu T). Large beta: k1 ~ 1 + 4/sqrt(pi beta), k2 ~ 4/sqrt(pi beta)
    (Wang 1968)."""
    z = math.sqrt(math.pi * beta / 2.0) * complex(math.cos(math.pi / 4), math.sin(math.pi / 4))
    k = 1.0 + 4.0 * bessel_k1_over_k0(z) / z
    return float(k.real), float(-k.imag)


def bessel_k1_over_k0(z: complex) -> complex:
    """K1(z) / K0(z) for Re z > 0 from K_n(z) = int_0^inf exp(-z cosh t) cosh(n t) dt (numpy only;
    scipy is not a dependency). The common factor exp(-z) is taken out so large |z| does not
    underflow; the integrand is smooth and even in t, so the trapezoidal rule converges
    geometrically: with step 1/64 the ratio is exact to round-off for Re z >= 0.05."""
    z = complex(z)
    if not z.real > 0:
        raise ValueError(f"bessel_k1_over_k0: z = {z} must have a positive real part")
    t_end = math.acosh(1.0 + 60.0 / z.real)  # exp(-Re z (cosh t - 1)) < 1e-26 beyond
    t = np.linspace(0.0, t_end, int(64 * t_end) + 2)
    decay = np.exp(-z * (np.cosh(t) - 1.0))
    weights = np.full_like(t, t[1] - t[0])
    weights[0] *= 0.5
    weights[-1] *= 0.5
    return complex(np.sum(weights * decay * np.cosh(t)) / np.sum(weights * decay))


def cylinder_oscillating(device: str = "cpu", quick: bool = False, kc: float = 0.5, beta: float = 50.0,
                         resolutions=None, periods: float | None = None, **scene_params) -> Report:
    """In-line oscillation in fluid at rest against the linear Stokes solution: the added-mass and the
    damping coefficients from a least-squares fit of the in-line force over the last two periods."""
    res_list = _parse_list(resolutions) or ([10] if quick else [20, 40])
    periods = float(periods or (3.0 if quick else 4.0))
    k1_ref, k2_ref = stokes_coefficients(beta)
    rep = Report(case="cylinder-oscillating", title=f"Cylinder oscillating in line in fluid at rest, KC = {kc:g}, "
                 f"beta = {beta:g}" + (" [quick]" if quick else ""), device=device,
                 parameters={"kc": kc, "beta": beta, "resolutions": res_list, "periods": periods, **scene_params})
    rows, fits = [], {}
    for res in res_list:
        sc = oscillating_scene(kc=kc, beta=beta, resolution=int(res), periods=periods, **scene_params)
        r = run_scene(sc)
        t = r["t"]
        fx = r["cd"] * 0.5 * sc.metadata["velocity_amplitude"] ** 2  # back to force per (rho D) (rho = D = 1)
        om = 2 * math.pi
        um = sc.metadata["velocity_amplitude"]
        sel = t >= periods - 2.0
        U = um * np.sin(om * t[sel])
        dU = um * om * np.cos(om * t[sel])
        area = math.pi * 0.25
        A = np.column_stack([dU, om * U])
        coef, *_ = np.linalg.lstsq(A, -fx[sel] / area, rcond=None)
        fits[res] = (float(coef[0]), float(coef[1]))
        rows.append([f"D/{res}", round(coef[0], 4), f"{100 * (coef[0] / k1_ref - 1):+.2f} %", round(coef[1], 4),
                     f"{100 * (coef[1] / k2_ref - 1):+.2f} %", r["steps"], round(r["wall"], 1)])
    rows.append(["Stokes (linear, exact)", round(k1_ref, 4), "", round(k2_ref, 4), "", "", ""])
    rep.table("force coefficients: F = -rho A [k1 dU/dt + omega k2 U]",
              ["grid", "k1 (added mass)", "k1 error", "k2 (damping)", "k2 error", "steps", "wall s"], rows)
    k1, k2 = fits[res_list[-1]]
    rn = res_list[-1]
    # The diffuse interface makes the body look larger (effective radius ~R + h/2 without retraction):
    # k1 ~ (R_eff/R)^2 (1 + Ca) - 1 reads high by ~3.5 h/D, a first-order interface error. Measured
    # (retraction 0): k1 +35 %, +13.7 %, +6.2 % at D/10, D/20, D/40 (order 1.15 between the last two);
    # k2 -7 %, +7 %, +16 % (the Stokes layer, 0.08 D, spans 0.8-3 cells; KC = 0.5 adds O(KC^2) nonlinearity).
    if quick:
        rep.check(f"added-mass coefficient k1 (D/{rn})", k1, k1_ref, tolerance=0.45 * k1_ref,
                  note="quick: 45 % (first-order interface error, ~3.5 h/D at D/10)")
        rep.check(f"damping coefficient k2 (D/{rn})", k2, k2_ref, tolerance=0.3 * k2_ref,
                  note="quick: 30 % (Stokes layer under one cell)")
    else:
        rep.check(f"added-mass coefficient k1 (D/{rn})", k1, k1_ref, tolerance=0.10 * k1_ref,
                  note="within 10 %: first-order interface error (effective radius ~R + h/2), ~3.5 h/D")
        rep.check(f"damping coefficient k2 (D/{rn})", k2, k2_ref, tolerance=0.25 * k2_ref,
                  note="within 25 %: Stokes layer of 0.08 D on ~3 cells, finite KC")
        if len(res_list) >= 2:
            (ra, (ka, _)), (rb, (kb, _)) = list(fits.items())[-2:]
            order = math.log(abs(ka - k1_ref) / abs(kb - k1_ref)) / math.log(rb / ra)
            rep.check("observed order of the k1 error", order, 0.8, kind="min",
                      note="the interface error falls at first order in h (measured 1.15)")
    rep.notes.append(f"KC = {kc:g} is small but finite: the convective (nonlinear) part of the force is O(KC^2) "
                     "relative to the linear solution.")
    return rep


register("cylinder", "rcfdem_warp.validation.cylinder", "cylinder",
         "flow past a fixed cylinder (seed paper 3.1): --re 20|40 (steady) or 100|150|200 (Table 1)")
register("cylinder-towed", "rcfdem_warp.validation.cylinder", "cylinder_towed",
         "prescribed motion: cylinder towed through fluid at rest = fixed cylinder in a stream")
register("cylinder-oscillating", "rcfdem_warp.validation.cylinder", "cylinder_oscillating",
         "prescribed motion: in-line oscillation in fluid at rest vs the linear Stokes solution (added mass, damping)")
