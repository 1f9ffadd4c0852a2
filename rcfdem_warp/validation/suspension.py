"""``rcfdem validate sedimentation-64``: the seed's 64 bodies settling in a closed box (section 3.5).

Checks (VALIDATION.md section 5), per random seed of the layout:

* at rest at the end: the vertical contact forces on the bodies, summed (the pair forces cancel,
  so this is the walls' reaction), equal the total buoyant weight sum (rho_s - rho_f) A g within 1 %,
  averaged over the last 5 % of the run; the kinetic energy of the bodies has fallen at least 1e4
  below its maximum;
* no pair overlaps beyond 1 % of the smaller body's size at any of ~400 recorded steps (disks: the
  diameter; polygons: the square root of the area, a square's side, and the overlap the DEM's measure,
  sqrt(12 I_min / A) of the intersection: the depth of a thin strip);
* the fluid stays divergence-free: the largest max |div u| of the run below 1e-3 / s (far below the
  settling rate U / D ~ 4 / s; the projection's tolerance is relative);
* reported: the mean arrival time of the large and of the small bodies (screening: large first),
  the time by which 90 % have arrived, the solid fraction of the final bed, and with two seeds the
  statistics side by side.

``quick``: 120 x 120 cells and one seed (CPU, minutes); the full case: 480 x 480 and seeds 0 and 1.
``output_dir`` keeps each seed's per-step records (``DIR/seed<S>``) and ``from_dir`` rebuilds the
report from them, so that the seeds can run as separate processes (``-p seeds=1``) and the report of
a GPU run, with its plot, can be made elsewhere. ``together`` (default: on CUDA) runs the seeds in one
process, stepped in turn on a CUDA stream each (validation/coupled.py run_coupled_together), each seed's
results those of its run alone.
Disks run to t = 35 s, squares to 45 s (REST_TIME: the beds are at rest there); the arrival statistics
are those of the settling, long before.
"""

from __future__ import annotations

import numpy as np

from ..scenes.suspension import SEED_64, sedimentation_64 as scene_64
from . import register
from .coupled import run_or_load_all
from .cylinder import _parse_list
from .report import Report

GRAVITY = 9.81
REST_TIME = {"disk": 35.0, "square": 45.0}
"""End of the runs: the bed at nu = 0.01 m^2/s still compacts at the seed's 15 s (120 x 120, disks: the
walls carry 95.5 % of the buoyant weight). At 25 s a small disk of layout seed 0
(120 x 120) still sinks through a gap between two large ones at 3 cm/s, its walls carrying 98.6 %; at
35 s that bed is at rest (100.00 %, kinetic energy 1e-12 of its maximum). Squares at 25 s: 94.7 %; at
rest by 45 s (100.00 %)."""


def _mean_or_nan(a: np.ndarray) -> float:
    """The mean, NaN for a scene without bodies of that size (no warning)."""
    return float(a.mean()) if a.size else float("nan")


def _metrics(scene, rec, wall_gap: float) -> dict:
    bodies = scene.bodies
    t = rec["time"]
    x, v = rec["body_position"], rec["body_velocity"]
    m = np.array([b.density * b.shape.area for b in bodies])
    inertia = np.array([b.shape.moment_of_inertia(b.density) for b in bodies])
    ke = 0.5 * (m[None, :] * (v ** 2).sum(axis=2)).sum(axis=1)
    if "body_angular_velocity" in rec:
        ke = ke + 0.5 * (inertia[None, :] * rec["body_angular_velocity"] ** 2).sum(axis=1)
    weight = float(sum((b.density - scene.fluid.density) * b.shape.area * GRAVITY for b in bodies))
    late = t >= t[-1] - 0.05 * t[-1]
    reaction = float(rec["body_contact_force"][late, :, 1].sum(axis=1).mean())
    y = x[:, :, 1]
    drop = y[0] - y[-1]
    arrived = np.array([t[np.argmax(y[:, k] <= y[-1, k] + 0.05 * max(drop[k], 1e-9))] for k in range(len(bodies))])
    large = np.array([b.name.startswith("large") for b in bodies])
    out = {"weight": weight, "reaction": reaction, "ke_max": float(ke.max()), "ke_end": float(ke[-1]),
           "arrive_large": _mean_or_nan(arrived[large]), "arrive_small": _mean_or_nan(arrived[~large]),
           "settled_90": float(np.quantile(arrived, 0.9))}
    # The bed's solid fraction from its height: a bed of uniform fraction phi and height H between the DEM's
    # walls (wall_gap inside the box) has its solid centroid at H / 2 above the floor, so H = 2 y_c. The
    # top of the highest body would let one body perched on the bed (a large disk is half the bed's height
    # here) change the fraction by a third; with 64 bodies the centroid moves it by ~1 %
    # (tests/test_suspension.py: 18 disks in a row, a fifth of the top-based change).
    area = np.array([b.shape.area for b in bodies])
    floor, width = wall_gap, SEED_64["box"] - 2 * wall_gap
    centroid = float((area * (y[-1] - floor)).sum() / area.sum())
    out["bed_fraction"] = float(area.sum() / (width * 2 * centroid))
    samples = range(0, len(t), max(1, len(t) // 400))  # up to ~400 recorded steps
    if all(type(b.shape).__name__ == "Disk" for b in bodies):
        r = np.array([b.shape.radius for b in bodies])
        worst = 0.0
        for s in samples:
            d = np.hypot(*(x[s, :, None] - x[s, None]).transpose(2, 0, 1))
            np.fill_diagonal(d, np.inf)
            worst = max(worst, float(((r[:, None] + r[None]) - d).max() / (2 * r.min())))
        out["overlap"] = worst
    elif all(type(b.shape).__name__ == "Polygon" for b in bodies) and "body_angle" in rec:
        out["overlap"] = _polygon_overlap(bodies, x, rec["body_angle"], samples)
    return out


def _clip_left(poly: list, a, b) -> list:
    """Sutherland-Hodgman: the part of convex polygon ``poly`` (a list of (x, y)) left of the line a -> b."""
    out = []
    ex, ey = b[0] - a[0], b[1] - a[1]
    n = len(poly)
    for k in range(n):
        p, q = poly[k - 1], poly[k]
        sp = ex * (p[1] - a[1]) - ey * (p[0] - a[0])
        sq = ex * (q[1] - a[1]) - ey * (q[0] - a[0])
        if (sq >= 0.0) != (sp >= 0.0):
            f = sp / (sp - sq)
            out.append((p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1])))
        if sq >= 0.0:
            out.append(q)
    return out


def _moments(poly: list) -> np.ndarray:
    """(area, integral of x, of y, of x^2, of x y, of y^2) of a CCW polygon."""
    m = np.zeros(6)
    for k in range(len(poly)):
        (x0, y0), (x1, y1) = poly[k - 1], poly[k]
        c = x0 * y1 - x1 * y0
        m += c * np.array([0.5, (x0 + x1) / 6, (y0 + y1) / 6, (x0 * x0 + x0 * x1 + x1 * x1) / 12,
                           (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0) / 24, (y0 * y0 + y0 * y1 + y1 * y1) / 12])
    return m


def _polygon_overlap(bodies, x: np.ndarray, angle: np.ndarray, samples) -> float:
    """The largest overlap of two polygons over the sampled steps, as the DEM measures it (sqrt(12 I_min / A) of
    their intersection, the depth of a thin strip), over the smaller body's size (sqrt of its area: a square's
    side). Each body's convex parts clipped against the other's, the parts' moments summed."""
    parts = [[np.asarray(p, dtype=float) for p in b.shape.convex_parts] for b in bodies]
    reach = np.array([b.shape.bounding_radius for b in bodies])
    size = np.sqrt([b.shape.area for b in bodies])
    worst = 0.0
    for s in samples:
        c, sn = np.cos(angle[s]), np.sin(angle[s])
        # the parts rotated, about each body's centroid; a pair is clipped in a frame centred on x_i, as in the
        # DEM: in the box's frame (coordinates ~10 m) the moments of a sliver of overlap lose its thickness to
        # round-off (a 1.6e-7 m sliver read 2.6 mm)
        turned = [[p @ np.array([[c[k], sn[k]], [-sn[k], c[k]]]) for p in parts[k]] for k in range(len(bodies))]
        d = np.hypot(*(x[s, :, None] - x[s, None]).transpose(2, 0, 1))
        for i, j in zip(*np.nonzero(np.triu(d < reach[:, None] + reach[None], 1))):
            m = np.zeros(6)
            shift = x[s, j] - x[s, i]
            for pi in turned[i]:
                for pj in [q + shift for q in turned[j]]:
                    poly = [tuple(v) for v in pi]
                    for k in range(len(pj)):
                        poly = _clip_left(poly, pj[k - 1], pj[k])
                        if len(poly) < 3:
                            break
                    if len(poly) >= 3:
                        m += _moments(poly)
            if m[0] > 0.0:
                cx, cy = m[1] / m[0], m[2] / m[0]
                cxx, cxy, cyy = m[3] / m[0] - cx * cx, m[4] / m[0] - cx * cy, m[5] / m[0] - cy * cy
                lmin = 0.5 * (cxx + cyy) - np.hypot(0.5 * (cxx - cyy), cxy)
                worst = max(worst, float(np.sqrt(12.0 * max(lmin, 0.0))) / min(size[i], size[j]))
    return worst


def sedimentation_64(device: str = "cpu", quick: bool = False, shape: str = "disk", cells: int | None = None,
                     end_time: float | None = None, seeds=None, output_dir: str | None = None,
                     from_dir: str | None = None, progress: str | None = None, together: bool | None = None,
                     **scene_params) -> Report:
    cells = int(cells or (120 if quick else SEED_64["cells"]))
    end = float(end_time or REST_TIME.get(shape, REST_TIME["disk"]))  # a bad shape: the scene says so
    seeds = _parse_list(seeds, int) or ([0] if quick else [0, 1])
    rep = Report(case="sedimentation-64", title=f"64 {shape}s settling in a closed box (seed 3.5)"
                 + (" [quick]" if quick else ""), device=device,
                 parameters={"shape": shape, "cells": cells, "end_time": end, "seeds": seeds, **scene_params})
    rows, stats, runs = [], {}, {}
    scenes = [scene_64(shape=shape, cells=cells, end_time=end, seed=seed, vtk_interval=None, **scene_params)
              for seed in seeds]
    if together is None:  # the seeds in one process on CUDA (a stream each), one after the other on the CPU
        together = not str(device).startswith("cpu")
    results = run_or_load_all(scenes, device, output_dir, [f"seed{seed}" for seed in seeds], progress, from_dir,
                              together=bool(together), divergence_every=20)
    for seed, sc, run in zip(seeds, scenes, results):
        rec, wall, div = run["rec"], run["wall"], run.get("max_divergence", float("nan"))
        mt = _metrics(sc, rec, run["wall_gap"])
        mt["div"] = div
        stats[seed], runs[seed] = mt, (sc, rec)
        clock = np.array(run.get("clock") or [[0.0, 0.0]])
        if clock[-1, 0] >= SEED_64["end_time"]:
            rep.notes.append(f"seed {seed}: wall time to the seed's t = {SEED_64['end_time']:g} s: "
                             f"{np.interp(SEED_64['end_time'], clock[:, 0], clock[:, 1]):.0f} s on {run['device']}")
        if run.get("interrupted"):
            rep.notes.append(f"seed {seed}: the run was cut ({run['interrupted']}); its checks are of that state "
                             "(the same command with -p output_dir=DIR resumes it from its checkpoint)")
        if run.get("resumed"):
            rep.notes.append(f"seed {seed}: run in {len(run['resumed']) + 1} parts, resumed from checkpoints at t = "
                             + ", ".join(f"{t:.4g}" for t in run["resumed"]) + " s (wall times summed)")
        it = rec["coupling_iterations"]
        rows.append([seed, round(mt["reaction"], 1), round(mt["weight"], 1),
                     f"{100 * (mt['reaction'] / mt['weight'] - 1):+.2f} %", f"{mt['ke_end'] / mt['ke_max']:.2e}",
                     round(mt["arrive_large"], 2), round(mt["arrive_small"], 2), round(mt["settled_90"], 2),
                     round(mt["bed_fraction"], 3), f"{mt.get('overlap', float('nan')):.2g}", f"{div:.2g}",
                     run["steps"], round(float(it.mean()), 2), int((rec["coupling_converged"] == 0).sum()),
                     round(wall, 1)])
        key = f"seed {seed}"
        rep.check(f"wall reaction = buoyant weight ({key})", mt["reaction"], mt["weight"],
                  tolerance=0.01 * mt["weight"], unit="N/m", note="within 1 % at rest (last 5 % of the run)")
        rep.check(f"kinetic energy decay ({key})", mt["ke_end"] / mt["ke_max"], 1e-4, kind="max",
                  note="the bodies come to rest: at least 4 orders of magnitude below the maximum")
        if "overlap" in mt:
            rep.check(f"largest overlap ({key})", mt["overlap"], 0.01, kind="max",
                      note=("of the smaller diameter (4.8e8 Pa springs)" if shape == "disk" else
                            "sqrt(12 I_min / A) of the intersection, of the smaller side (4.8e8 Pa penalty)"))
        rep.check(f"max abs(div u) ({key})", div, 1e-3, kind="max", unit="1/s",
                  note="far below the settling rate U / D ~ 4 / s")
        rep.check(f"screening: large bodies arrive first ({key})", mt["arrive_small"] - mt["arrive_large"], 0.0,
                  kind="min", unit="s", note="mean arrival time of the small minus the large bodies")
    rep.table("per seed: reaction, rest, arrival, bed, overlap, divergence, cost",
              ["seed", "reaction (N/m)", "buoyant weight (N/m)", "difference", "KE end / max", "large arrive (s)",
               "small arrive (s)", "90 % arrived (s)", "bed solid fraction", "max overlap (D)", "max div u (1/s)",
               "steps", "coupling its/step", "unconverged", "wall s"], rows)
    rep.notes.append(f"viscosity {scene_params.get('viscosity', 10.0)} Pa s (nu = 0.01 m^2/s by default: the seed's "
                     "value is garbled, VALIDATION.md section 5); the seed: most bodies settled by ~5 s (disks), "
                     "~9 s (squares)")
    if len(stats) >= 2:
        a, b = list(stats.values())[:2]
        # The measure's granularity: one large body in the bottom layer instead of the top (~1 m higher) moves
        # the solid centroid of the seed's ~1.3 m bed by 0.24 m^2 x 1 m / 9.5 m^2 = 2.5 cm, 4 % of the fraction.
        # Two layouts agree when they differ by at most a couple of such moves: 10 %.
        rep.check("two seeds: bed solid fraction agrees", abs(a["bed_fraction"] - b["bed_fraction"]),
                  0.10 * a["bed_fraction"], kind="max", note="within 10 % (one large body moved from the bottom "
                  "layer to the top changes it by ~4 %)")
        rep.check("two seeds: 90 % arrival time agrees", abs(a["settled_90"] - b["settled_90"]),
                  0.2 * a["settled_90"], kind="max", unit="s", note="within 20 %")
    rep.wall_time = sum(r[-1] for r in rows)
    rep.figure(f"sedimentation-64-{shape}.png", lambda fig: _draw(fig, runs, stats, shape))
    return rep


def _draw(fig, runs: dict, stats: dict, shape: str) -> None:
    """Per seed: every body's height against time (large and small bodies in two colours), and the bodies
    at four instants (the start, half the 90 % arrival time, the 90 % arrival time, the end)."""
    axes = fig.subplots(len(runs), 5, squeeze=False)
    fig.set_size_inches(20, 4.2 * len(runs))
    for row, (seed, (sc, rec)) in zip(axes, runs.items()):
        t, x, ang = rec["time"], rec["body_position"], rec.get("body_angle")
        large = [b.name.startswith("large") for b in sc.bodies]
        for k, big in enumerate(large):
            row[0].plot(t, x[:, k, 1], color="C0" if big else "C1", lw=0.7)
        row[0].axvline(stats[seed]["settled_90"], color="grey", ls=":", lw=0.8)
        row[0].set_xlabel("t (s)")
        row[0].set_ylabel(f"seed {seed}: height (m); blue large, orange small")
        t90 = stats[seed]["settled_90"]
        for ax, when in zip(row[1:], (t[0], 0.5 * t90, t90, t[-1])):
            s = int(np.argmin(np.abs(t - when)))
            for k, b in enumerate(sc.bodies):
                pts = b.shape.outline_points(b.shape.bounding_radius / 8).points
                w = b.shape.world_points(pts, x[s, k], 0.0 if ang is None else float(ang[s, k]))
                ax.fill(w[:, 0], w[:, 1], color="C0" if large[k] else "C1", alpha=0.8)
            ax.set_xlim(0.0, SEED_64["box"])
            ax.set_ylim(0.0, SEED_64["box"])
            ax.set_aspect("equal")
            ax.set_title(f"t = {t[s]:.2f} s")
    fig.suptitle(f"64 {shape}s settling (seed 3.5, Figs. 17-20): heights against time (dotted: 90 % arrived) "
                 "and the bodies at four instants")


register("sedimentation-64", "rcfdem_warp.validation.suspension", "sedimentation_64",
         "64 disks or squares settling in a closed box (seed 3.5): -p shape=disk|square; --quick: 120 x 120; "
         "-p seeds=0,1 (-p together=false: one after the other on CUDA too); -p output_dir=DIR keeps each seed's "
         "records, -p from_dir=DIR reports from them")
