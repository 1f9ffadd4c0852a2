"""``rcfdem compare sedimentation|dkt|sedimentation-64``: one case in the resolved and in the unresolved
mode, side by side, as the seed paper draws them (Figures 12-13, 15, 18-19): trajectories, stage
times, settling and the final bed, and each mode's wall time, device and the cost ratio (the point of
the unresolved mode is cost).

Resolved grids: the seed's (D/48, D/25.6, 480 x 480) by default, coarse ones with ``quick`` (D/8,
D/8 to t = 2 s, 120 x 120); unresolved: ``unresolved_cells`` across (8, 10, 144: the seed's for the box).
The checks are the behaviours the seed reports for the two modes.

``output_dir`` keeps each mode's per-step records (OUT/resolved, OUT/unresolved: records.npz,
run.json; ``rcfdem compare --out`` passes its report folder); ``from_dir`` rebuilds the report, plots
included, from them (``benchmarks/plot_coupled.py compare-CASE DIR``: a GPU run has no matplotlib).
"""

from __future__ import annotations

import numpy as np

from ..scenes.coupled import DKT, GLOWINSKI, dkt as dkt_scene, sedimentation as sedimentation_scene
from ..scenes.suspension import SEED_64, sedimentation_64 as scene_64
from . import register
from .coupled import (SEED_ARRIVAL, SEED_KISS, SEED_TOGETHER_UNTIL, dkt_metrics, draw_sedimentation, run_or_load,
                      sedimentation_metrics)
from .report import Report
from .suspension import _metrics as bed_metrics

MODES = ("resolved", "unresolved")


def _cost(rep: Report, runs: dict) -> float:
    ratio = runs["resolved"]["wall"] / max(runs["unresolved"]["wall"], 1e-9)
    rep.table("cost of each mode", ["mode", "grid", "steps", "wall s", "ms/step", "device"],
              [[m, r["grid"], r["steps"], round(r["wall"], 2), round(1e3 * r["wall"] / max(r["steps"], 1), 2),
                r["device"]] for m, r in runs.items()])
    rep.notes.append(f"cost ratio (resolved / unresolved wall time): {ratio:.0f}")
    rep.wall_time = sum(r["wall"] for r in runs.values())
    rep.check("the unresolved mode is cheaper", ratio, 1.0, kind="min", note="resolved / unresolved wall time")
    return ratio


def compare_sedimentation(device: str = "cpu", quick: bool = False, resolution: float | None = None,
                          unresolved_cells: int = 8, end_time: float = 1.0, output_dir: str | None = None,
                          from_dir: str | None = None, **scene_params) -> Report:
    res = float(resolution or (8 if quick else 48))
    rep = Report(case="compare-sedimentation", title="Sedimentation of one disk: resolved and unresolved"
                 + (" [quick]" if quick else ""), device=device,
                 parameters={"resolved (cells per D)": res, "unresolved cells across": unresolved_cells,
                             "end_time": end_time, **scene_params})
    D, nu = GLOWINSKI["diameter"], GLOWINSKI["viscosity"] / GLOWINSKI["fluid_density"]
    runs, met = {}, {}
    for mode in MODES:
        sc = sedimentation_scene(resolution=res, end_time=end_time, coupling=mode, unresolved_cells=unresolved_cells,
                                 vtk_interval=None, **scene_params)
        runs[mode] = r = run_or_load(sc, device, output_dir, mode, None, from_dir)
        met[mode] = sedimentation_metrics(r["rec"], D, nu, D / 2 + r["wall_gap"])
    rep.table("one disk: maximum Reynolds number, arrival, approach to the floor",
              ["mode", "Re max", "arrival (s)", "gap at 0.9 v_max (D)", "gap at 0.5 v_max (D)"],
              [[m, round(v["re_max"], 2), round(v["arrival"], 3), round(v["slow_90"] / D, 2), round(v["slow_50"] / D, 2)]
               for m, v in met.items()]
              + [["Glowinski et al. 2001", 17.3, "", "", ""], ["seed (Figs. 12-13)", "", f"~{SEED_ARRIVAL}", "", ""]])
    _cost(rep, runs)
    rep.check("resolved: the disk slows before the floor (gap at 0.9 v_max)", met["resolved"]["slow_90"] / D, 0.25,
              kind="min", unit="D", note="the seed: the resolved speed decays gradually (ground effect)")
    rep.check("unresolved: the speed drops abruptly at the floor (gap at 0.9 v_max)", met["unresolved"]["slow_90"] / D,
              0.25, kind="max", unit="D", note="the seed: the unresolved speed plummets (no lift near the wall)")

    rep.figure("compare-sedimentation.png", lambda fig: draw_sedimentation(
        fig, met, "One disk settling, resolved and unresolved (seed Figs. 12-13)"))
    return rep


def compare_dkt(device: str = "cpu", quick: bool = False, resolution: float | None = None, unresolved_cells: int = 10,
                end_time: float | None = None, output_dir: str | None = None, from_dir: str | None = None,
                **scene_params) -> Report:
    res = float(resolution or (8 if quick else 25.6))
    end = float(end_time or (2.0 if quick else 4.0))
    rep = Report(case="compare-dkt", title="Drafting, kissing, tumbling: resolved and unresolved"
                 + (" [quick]" if quick else ""), device=device,
                 parameters={"resolved (cells per D)": res, "unresolved cells across": unresolved_cells, "end_time": end,
                             **scene_params})
    D = DKT["diameter"]
    runs, met = {}, {}
    for mode in MODES:
        sc = dkt_scene(resolution=res, end_time=end, coupling=mode, unresolved_cells=unresolved_cells, vtk_interval=None,
                       **scene_params)
        runs[mode] = r = run_or_load(sc, device, output_dir, mode, None, from_dir)
        met[mode] = dkt_metrics(r["rec"], D)
    rep.table("stage times (s): kissing (gap < 0.05 D), tumbling (line of centres past 45 deg while together), "
              "separation (gap > 0.5 D)", ["mode", "kissing", "tumbling", "separation", "min gap (D)", "DKT in order"],
              [[m, round(v["kiss"], 3), round(v["tumble"], 3), round(v["separation"], 3), round(v["min_gap"] / D, 4),
                "yes" if v["sequence"] else "no"] for m, v in met.items()]
              + [["seed", f"~{SEED_KISS}", f"~{SEED_TOGETHER_UNTIL}", "", "", "yes (resolved), no (unresolved)"]])
    _cost(rep, runs)
    rep.check("resolved: drafting, then kissing within the run", float(met["resolved"]["drafting"]
                                                                          and met["resolved"]["kiss"] < end), 1.0,
              kind="min", note="the seed's resolved run: kissing at ~1.2 s")
    rep.notes.append(f"unresolved: drafting {'yes' if met['unresolved']['drafting'] else 'no'}, kissing at "
                     f"{met['unresolved']['kiss']:.3f} s, tumbling at {met['unresolved']['tumble']:.3f} s (nan: none); "
                     "the seed's unresolved run settles without the DKT sequence: the drag law knows one particle "
                     "in a uniform suspension, not the wake of the other")

    def draw(fig):
        ax1, ax2 = fig.subplots(1, 2)
        for m, v in met.items():
            ax1.plot(v["t"], v["gap"] / D, label=m)
            ax2.plot(v["x1"][:, 0] * 100, v["x1"][:, 1] * 100, label=f"{m} P1")
            ax2.plot(v["x2"][:, 0] * 100, v["x2"][:, 1] * 100, ls="--", label=f"{m} P2")
        ax1.axvline(SEED_KISS, color="grey", ls=":", lw=0.8)
        ax1.set_xlabel("t (s)")
        ax1.set_ylabel("surface gap (D)")
        ax2.set_xlabel("x (cm)")
        ax2.set_ylabel("y (cm)")
        for ax in (ax1, ax2):
            ax.legend(fontsize=7)
        fig.suptitle("DKT, resolved and unresolved (seed Fig. 15); dotted: the seed's kissing at 1.2 s")

    rep.figure("compare-dkt.png", draw)
    return rep


def compare_sedimentation_64(device: str = "cpu", quick: bool = False, cells: int | None = None,
                             unresolved_cells: int = SEED_64["unresolved_cells"], end_time: float = 15.0, seed: int = 0,
                             output_dir: str | None = None, from_dir: str | None = None, **scene_params) -> Report:
    n = int(cells or (120 if quick else SEED_64["cells"]))
    rep = Report(case="compare-sedimentation-64", title="64 disks settling: resolved and unresolved"
                 + (" [quick]" if quick else ""), device=device,
                 parameters={"resolved cells": n, "unresolved cells": unresolved_cells, "end_time": end_time, "seed": seed,
                             **scene_params})
    runs, met, scenes = {}, {}, {}
    for mode in MODES:
        sc = scene_64(cells=n, end_time=end_time, seed=seed, coupling=mode, unresolved_cells=unresolved_cells,
                      vtk_interval=None, **scene_params)
        scenes[mode] = sc
        runs[mode] = r = run_or_load(sc, device, output_dir, mode, None, from_dir)
        met[mode] = bed_metrics(sc, r["rec"], r["wall_gap"])
    rep.table("settling and the final bed",
              ["mode", "large arrive (s)", "small arrive (s)", "90 % arrived (s)", "bed solid fraction",
               "wall reaction / buoyant weight", "max overlap (D)"],
              [[m, round(v["arrive_large"], 2), round(v["arrive_small"], 2), round(v["settled_90"], 2),
                round(v["bed_fraction"], 3), round(v["reaction"] / v["weight"], 4), f"{v.get('overlap', np.nan):.2g}"]
               for m, v in met.items()])
    _cost(rep, runs)
    for m, v in met.items():
        rep.check(f"{m}: at rest, the walls carry the buoyant weight", v["reaction"], v["weight"],
                  tolerance=0.05 * v["weight"], unit="N/m", note="within 5 % (last 5 % of the run)")
    rep.notes.append("the seed: the resolved sedimentation lasts longer than the unresolved one")

    def draw(fig):
        from matplotlib.patches import Circle

        axes = fig.subplots(1, 3)
        for ax, m in zip(axes[:2], MODES):
            x = runs[m]["rec"]["body_position"][-1]
            for k, b in enumerate(scenes[m].bodies):
                ax.add_patch(Circle(x[k], b.shape.bounding_radius, fill=False))
            ax.set_xlim(0, SEED_64["box"])
            ax.set_ylim(0, SEED_64["box"])
            ax.set_aspect("equal")
            ax.set_title(f"{m}: final bed")
        for m in MODES:
            rec = runs[m]["rec"]
            axes[2].plot(rec["time"], rec["body_position"][:, :, 1].mean(axis=1), label=m)
        axes[2].set_xlabel("t (s)")
        axes[2].set_ylabel("mean height (m)")
        axes[2].legend(fontsize=8)
        fig.suptitle("64 disks, resolved and unresolved (seed Figs. 18-19)")

    rep.figure("compare-sedimentation-64.png", draw)
    return rep


register("compare-sedimentation", "rcfdem_warp.validation.compare", "compare_sedimentation",
         "one disk in both modes, side by side (seed Figs. 12-13); --quick: D/8")
register("compare-dkt", "rcfdem_warp.validation.compare", "compare_dkt",
         "DKT in both modes, side by side (seed Fig. 15); --quick: D/8 to t = 2 s")
register("compare-sedimentation-64", "rcfdem_warp.validation.compare", "compare_sedimentation_64",
         "64 disks in both modes, side by side (seed Figs. 18-19); --quick: 120 x 120")
