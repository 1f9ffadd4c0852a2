"""Validation of the fluid-solid coupling on the seed paper's three moving-body cases
(shared/reference/VALIDATION.md sections 2-4; scenes in rcfdem_warp/scenes/coupled.py).

* ``viv``: the vibration frequency (seed 0.187, locked in with the shedding), the in-line frequency
  (twice the cross-flow one), the cross-flow and in-line amplitudes, the mean in-line offset against
  the mean drag over the stiffness (a self-consistency check), and the oscillation centre against
  Blackburn & Karniadakis (1993): 0.62 D (the seed reads 0.632 D); statistics over the periodic
  window of the cross-flow displacement at the end of the run.
* ``sedimentation``: the largest particle Reynolds number (Glowinski et al. 2001: 17.27-17.31; Wan &
  Turek 17.15-17.45), the arrival at the floor (the seed: t ~ 0.73 s) and how gradually the disk
  slows before it (the seed's Figures 12-13).
* ``dkt``: the times of kissing, of the pair falling together and of separation (the seed: kissing
  ~1.2 s, together until ~2.4 s), the gap, and the stage sequence; the post-tumbling paths are
  chaotic and are not compared.

Each report has the measured values, the references, the errors, pass/fail, the wall time and the
device, a cost table (cells, steps, coupling iterations) and PNG plots (with the ``plot`` extra).
``output_dir`` keeps each run's per-step records; ``from_dir`` rebuilds the report from them
(``benchmarks/plot_coupled.py``: plots of a GPU run, made on a machine with matplotlib).
``--quick``: coarse and short, as in the test suite, with tolerances measured for that resolution.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import replace

import numpy as np

from ..errors import Interrupted
from ..io import checkpoint as ckpt
from ..ibm.diagnostics import periodic_state
from ..scenes.coupled import DKT, GLOWINSKI, viv as viv_scene, sedimentation as sedimentation_scene, dkt as dkt_scene
from ..schedule import Schedule
from ..simulation import Simulation
from . import register
from .cylinder import _parse_list
from .report import Report

GLOWINSKI_RE_MAX = (17.15, 17.45)  # Glowinski et al. 2001 17.27-17.31; Wan & Turek 2006 17.15-17.45
GLOWINSKI_RE_REFERENCE = 17.3
SEED_ARRIVAL = 0.73  # s, the seed's Figures 12-13
SEED_VIV_FREQUENCY = 0.187
BLACKBURN_CENTRE = 0.62  # D, Blackburn & Karniadakis 1993 (the seed: 0.632)
SEED_KISS, SEED_TOGETHER_UNTIL = 1.2, 2.4  # s


CHECKPOINT_WALL = 300.0
"""A validation run with an output folder writes a checkpoint every this many seconds of wall time: a run
that is killed loses at most that much (one cut by a signal checkpoints where it stops)."""


def run_coupled(scene, device: str = "cpu", output_dir: str | None = None, progress: str | None = None,
                divergence_every: int | None = None) -> dict:
    """Run a coupled scene, resolved or unresolved (no field output); return its per-step records and
    its cost. With ``output_dir`` the records and the cost are also saved there (records.npz,
    run.json), from which :func:`load_run` rebuilds the result (a GPU machine without matplotlib: plots
    made elsewhere). The same records serve ``validate`` and ``compare`` (``rcfdem compare dkt``'s
    resolved folder is a ``validate dkt`` run folder). ``divergence_every``: also the largest
    max |div u| after the projection, read every that many steps (``max_divergence``; a host read).
    A signal that ends the run early still saves the records so far (run.json: ``interrupted``), then
    raises :class:`~rcfdem_warp.errors.Interrupted`: a GPU job cut by its time limit keeps its data.
    ``clock``: (t, wall seconds) every 100 steps and at the end, for the wall time to any t.

    Resuming: with ``output_dir`` the run also writes its time series and checkpoints there (no VTK;
    every CHECKPOINT_WALL seconds and where a signal stops it). Run again with the same folder, a run that
    did not finish (cut by a signal, or killed) continues from its last checkpoint, bit for bit the run
    in one go; its wall time and clock add up across the parts (``resumed``: the times it resumed at)."""
    run = _CoupledRun(scene, device, output_dir, progress, divergence_every)
    out = run.finish(run.sim.run())
    if "interrupted" in out:
        raise Interrupted(f"{scene.name}: {out['interrupted']}", run.sim.interrupted or "SIGINT")
    return out


def run_coupled_together(scenes: list, device: str = "cpu", output_dirs: list | None = None,
                         progress: str | None = None, divergence_every: int | None = None) -> list[dict]:
    """:func:`run_coupled` of several scenes in one process, stepped in turn (each run's every phase,
    ``Simulation.run_phases``, before the next run's), each on a CUDA stream of its own: one run's DEM pass,
    a kernel of one thread block, runs beside the other's fluid kernels, which two processes on one GPU would
    take in turns. The results are each run's alone bit for bit. A signal ends every run after its step
    (each saves its records and checkpoint), then :class:`~rcfdem_warp.errors.Interrupted` is raised."""
    import signal
    from contextlib import nullcontext

    import warp as wp

    from ..simulation import resolve_device

    dev = resolve_device(device)
    dirs = output_dirs or [None] * len(scenes)
    streams = [None if dev.is_cpu else wp.Stream(dev) for _ in scenes]
    on = (lambda st: nullcontext()) if dev.is_cpu else (lambda st: wp.ScopedStream(st, sync_enter=False))
    runs = []
    for sc, d, st in zip(scenes, dirs, streams):
        with on(st):
            runs.append(_CoupledRun(sc, device, d, progress, divergence_every))
    signalled: list[str] = []

    def handler(signum, frame):  # as one run's (Simulation._catch_signals): a second signal stops at once
        if signalled:
            raise KeyboardInterrupt
        signalled.append(signal.Signals(signum).name)
        for r in runs:
            r.sim.interrupted, r.sim.stop_requested = signalled[0], f"interrupted by {signalled[0]}"

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    summaries: dict[int, object] = {}
    failed: list[Exception] = []
    try:
        phases = {k: r.sim.run_phases() for k, r in enumerate(runs)}
        while phases:
            for k in list(phases):
                try:
                    with on(streams[k]):
                        next(phases[k])
                except StopIteration as done:
                    summaries[k] = done.value
                    del phases[k]
                except Exception as exc:  # (a SimulationError: that run kept its last good state) the others
                    failed.append(exc)  # stop after their step as at a signal: records, checkpoint, resumable
                    del phases[k]
                    for r in runs:
                        if not r.sim.interrupted:
                            r.sim.interrupted = "SIGTERM"
                            r.sim.stop_requested = f"stopped with the run beside it ({exc})"
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)
    outs = [r.finish(summaries[k]) if k in summaries else None for k, r in enumerate(runs)]
    if failed:
        raise failed[0]
    cut = [f"{sc.name}{'' if d is None else f' ({os.path.basename(d)})'}: {o['interrupted']}"
           for sc, d, o in zip(scenes, dirs, outs) if "interrupted" in o]
    if cut:
        raise Interrupted("; ".join(cut), signalled[0] if signalled else "SIGINT")
    return outs


class _CoupledRun:
    """One run of :func:`run_coupled`: the simulation with the validation's callbacks (the divergence, the
    clock, the progress beside each checkpoint), resumed from an unfinished ``output_dir``; ``finish`` turns
    its summary into the result (saved with ``output_dir``)."""

    def __init__(self, scene, device, output_dir, progress, divergence_every):
        self.scene, self.output_dir, self.divergence_every = scene, output_dir, divergence_every
        before = _unfinished(output_dir) if output_dir is not None else None
        if output_dir is not None:
            scene = scene.without_vtk()
            scene = scene.with_changes(outputs=replace(scene.outputs,
                                                       checkpoint=Schedule.every_wall(CHECKPOINT_WALL)))
        sim = self.sim = Simulation(scene, device=device, out_dir=output_dir, write_outputs=output_dir is not None,
                                    overwrite=True, progress=progress,
                                    resume=output_dir if before is not None else None)
        if output_dir is not None:  # (runs stepped together print their lines in turn)
            sim.progress_label = f"{scene.name} ({os.path.basename(os.path.normpath(output_dir))})"
        before = before or {"wall": 0.0, "clock": [], "resumed": []}
        div = self.div = [before["max_divergence"]] if before.get("max_divergence") is not None else []
        if divergence_every:
            sim.add_callback("divergence", lambda s: div.append(s.stepper.fluid.stats()["max_divergence"]),
                             Schedule.every_iterations(int(divergence_every)))
        # (simulated time, wall time): the time to reach any t of the run (a host-side note, no read)
        clock = self.clock = [tuple(c) for c in before["clock"]]
        t0 = self.t0 = time.perf_counter() - before["wall"]
        sim.add_callback("clock", lambda s: clock.append((s.t, time.perf_counter() - t0)),
                         Schedule.every_iterations(100))
        if output_dir is not None:  # what a killed run's next part needs beside the checkpoint (written just before it)
            sim.add_callback("progress", lambda s: _write_progress(output_dir, s.t, time.perf_counter() - t0, clock,
                                                                   div, before["resumed"]),
                             Schedule.every_wall(CHECKPOINT_WALL))
        self.resumed = list(before["resumed"]) + ([sim.resume_time] if sim.resume_time is not None else [])

    def finish(self, summary) -> dict:
        """The run's records and cost (``interrupted``: where a signal cut it), saved with ``output_dir``."""
        sim, scene = self.sim, self.scene
        wall = time.perf_counter() - self.t0
        st = sim.stepper
        rec = sim.step_records()
        it = rec["coupling_iterations"]
        out = {"rec": rec, "wall": wall, "steps": summary.iterations, "cells": st.grid.cells, "device": summary.device,
               "grid": f"{st.grid.nx} x {st.grid.ny}", "wall_gap": getattr(st, "wall_gap", 0.0),
               "mean_iterations": float(np.mean(it)), "max_iterations": int(np.max(it)),
               "nonconverged": int(np.sum(rec["coupling_converged"] == 0)),
               "clock": self.clock + [(summary.time, wall)], "resumed": self.resumed}
        if self.divergence_every:
            out["max_divergence"] = float(max(self.div)) if self.div else math.nan
        if hasattr(st, "model"):  # the immersed boundary (the unresolved mode has none)
            out.update({"markers": st.model.marker_count, "h": st.model.h,
                        "tolerances": [st.tol_position, st.tol_velocity, st.tol_force],
                        "mean_inner": float(summary.final.get("ibm_mean_inner_iterations", float("nan"))),
                        "mean_outer": float(summary.final.get("ibm_mean_outer_iterations", float("nan")))})
        if summary.status == "interrupted":
            out["interrupted"] = f"{summary.message} at t = {summary.time:.6g} of {scene.time.end_time:.6g}"
        if self.output_dir is not None:
            save_run(out, self.output_dir)
        return out


def _write_progress(directory: str, t: float, wall: float, clock: list, div: list, resumed: list) -> None:
    """progress.json: the wall time, clock and largest divergence up to the checkpoint written next."""
    path = os.path.join(directory, "progress.json")
    with open(path + ".tmp", "w") as f:
        json.dump({"time": t, "wall": wall, "clock": clock, "resumed": resumed,
                   "max_divergence": max(div) if div else None}, f)
    os.replace(path + ".tmp", path)


def _unfinished(directory: str) -> dict | None:
    """The earlier part of a run that ``directory`` holds unfinished (a checkpoint, and run.json missing or
    marked interrupted): its wall time, clock, divergence and resumes up to the checkpoint; None to start
    afresh (no checkpoint, or a finished run)."""
    path = os.path.join(directory, "checkpoint.h5")
    if not os.path.isfile(path):
        return None
    run = os.path.join(directory, "run.json")
    if os.path.isfile(run):
        with open(run) as f:
            done = json.load(f)
        if "interrupted" not in done:
            return None
        return {"wall": done["wall"], "clock": done["clock"], "resumed": done.get("resumed", []),
                "max_divergence": done.get("max_divergence")}
    t = ckpt.read_info(path)["time"]
    progress = os.path.join(directory, "progress.json")
    if not os.path.isfile(progress):  # killed before its first scheduled checkpoint
        return {"wall": 0.0, "clock": [], "resumed": [], "max_divergence": None}
    with open(progress) as f:
        p = json.load(f)
    if p["time"] <= t * (1 + 1e-12):  # written with the checkpoint (they share their schedule)
        return {"wall": p["wall"], "clock": p["clock"], "resumed": p["resumed"], "max_divergence": p["max_divergence"]}
    # killed between the two writes: the checkpoint is the one before, and the clock is kept up to it (the
    # divergence maximum stays: the steps after the checkpoint run again and give the same values)
    clock = [c for c in p["clock"] if c[0] <= t * (1 + 1e-12)]
    return {"wall": clock[-1][1] if clock else 0.0, "clock": clock, "resumed": p["resumed"],
            "max_divergence": p["max_divergence"]}


def save_run(out: dict, directory: str) -> None:
    """A run's per-step records (``out["rec"]``: records.npz) and its other entries (run.json) in
    ``directory``, for :func:`load_run`."""
    os.makedirs(directory, exist_ok=True)
    np.savez_compressed(os.path.join(directory, "records.npz"), **out["rec"])
    with open(os.path.join(directory, "run.json"), "w") as f:
        json.dump({k: v for k, v in out.items() if k != "rec"}, f, indent=1)


def load_run(directory: str) -> dict:
    """A run saved by :func:`save_run` (:func:`run_coupled` with ``output_dir``)."""
    with open(os.path.join(directory, "run.json")) as f:
        out = json.load(f)
    with np.load(os.path.join(directory, "records.npz")) as z:
        out["rec"] = {k: z[k] for k in z.files}
    return out


def run_or_load(scene, device, output_dir, tag, progress, from_dir, **run_kw):
    """Run a scene (results saved under output_dir/tag; ``run_kw`` for :func:`run_coupled`), or load it
    from from_dir/tag."""
    if from_dir is not None:
        return load_run(os.path.join(from_dir, tag))
    return run_coupled(scene, device, None if output_dir is None else os.path.join(output_dir, tag), progress,
                       **run_kw)


def run_or_load_all(scenes, device, output_dir, tags, progress, from_dir, together: bool = False, **run_kw) -> list:
    """:func:`run_or_load` of each scene in turn, or with ``together`` all in one go
    (:func:`run_coupled_together`)."""
    if from_dir is not None or not together or len(scenes) < 2:
        return [run_or_load(sc, device, output_dir, tag, progress, from_dir, **run_kw) for sc, tag in zip(scenes, tags)]
    dirs = None if output_dir is None else [os.path.join(output_dir, tag) for tag in tags]
    return run_coupled_together(scenes, device, dirs, progress, **run_kw)


def _cost_table(rep: Report, results: dict, label: str = "grid") -> None:
    rep.wall_time = sum(r["wall"] for r in results.values())  # the runs' time (also when loaded from records)
    rep.table("cost and coupling", [label, "cells", "steps", "wall s", "ms/step", "coupling its/step (mean, max)",
                                    "unconverged steps", "forcing updates/step", "pressure solves/step"],
              [[k, r["cells"], r["steps"], round(r["wall"], 1), round(1e3 * r["wall"] / max(r["steps"], 1), 2),
                f"{r['mean_iterations']:.2f}, {r['max_iterations']}", r["nonconverged"], round(r["mean_inner"], 1),
                round(r["mean_outer"], 2)] for k, r in results.items()])
    for k, r in results.items():
        if r.get("resumed"):
            rep.notes.append(f"{label} {k}: run in {len(r['resumed']) + 1} parts, resumed from checkpoints at t = "
                             + ", ".join(f"{t:.4g}" for t in r["resumed"]) + " (wall times summed)")


def _check_converged(rep: Report, results: dict, key, quick: bool = False) -> None:
    r = results[key]
    # quick (coarse) runs may miss the tolerances by a few times in a step where a contact begins
    # inside the loop (the force map is not smooth there: seen once in the D/8 DKT, residuals 2-3.5x
    # the tolerances); up to 1 % of the steps. Full runs: none.
    allowed = math.floor(0.01 * r["steps"]) if quick else 0
    rep.check(f"coupling converged in {'99 % of the steps' if quick else 'every step'} ({key})", r["nonconverged"],
              allowed, kind="max",
              note=f"strong loop within its tolerances {r['tolerances'][0]:.2g} m, {r['tolerances'][1]:.2g} m/s, "
                   f"{r['tolerances'][2]:.2g} N/m; mean {r['mean_iterations']:.2f} iterations per step")


# ------------------------------------------------------------------------------------------------
# sedimentation of one disk


def sedimentation_metrics(rec: dict, diameter: float, nu: float, contact_height: float) -> dict:
    """Re_max = max |v_y| D / nu, its time, the arrival (first contact force), and the height above the
    resting position at which the speed has fallen to 90 % and 50 % of its maximum (slowing down)."""
    t = rec["time"]
    y = rec["body_position"][:, 0, 1]
    vy = rec["body_velocity"][:, 0, 1]
    speed = np.abs(vy)
    k = int(np.argmax(speed))
    re_max = float(speed[k] * diameter / nu)
    contact = np.nonzero(np.abs(rec["body_contact_force"][:, 0, 1]) > 0)[0]
    arrival = float(t[contact[0]]) if len(contact) else math.nan
    after = np.arange(len(t)) > k
    gap = y - contact_height

    def height_at(frac):
        idx = np.nonzero(after & (speed < frac * speed[k]))[0]
        return float(gap[idx[0]]) if len(idx) else math.nan

    return {"re_max": re_max, "t_re_max": float(t[k]), "v_max": float(speed[k]), "arrival": arrival,
            "slow_90": height_at(0.9), "slow_50": height_at(0.5), "final_gap": float(gap[-1]),
            "t": t, "y": y, "vy": vy}


def draw_sedimentation(fig, metrics: dict, title: str) -> None:
    """Height and vertical velocity of the disk against time, one line per entry of ``metrics``
    (``sedimentation_metrics``), with Glowinski's Re 17.3 and the seed's arrival time."""
    D, nu = GLOWINSKI["diameter"], GLOWINSKI["viscosity"] / GLOWINSKI["fluid_density"]
    ax1, ax2 = fig.subplots(1, 2)
    for k, mm in metrics.items():
        ax1.plot(mm["t"], mm["y"] * 100, label=k)
        ax2.plot(mm["t"], mm["vy"] * 100, label=k)
    ax2.axhline(-GLOWINSKI_RE_REFERENCE * nu / D * 100, color="k", ls=":", label="Re 17.3 (Glowinski)")
    for ax in (ax1, ax2):
        ax.axvline(SEED_ARRIVAL, color="grey", ls="--", lw=0.8, label="seed: arrival 0.73 s")
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=8)
    ax1.set_ylabel("height of the centre (cm)")
    ax2.set_ylabel("vertical velocity (cm/s)")
    fig.suptitle(title)


def sedimentation(device: str = "cpu", quick: bool = False, resolutions=None, end_time: float | None = None,
                  output_dir: str | None = None, progress: str | None = None, from_dir: str | None = None,
                  **scene_params) -> Report:
    """One disk settling in a closed box (Glowinski et al. 2001, case A); see the module docstring."""
    res_list = _parse_list(resolutions, float) or ([8] if quick else [12, 24, 48])
    end = float(end_time or 1.0)
    rep = Report(case="sedimentation", title="Sedimentation of one disk (Glowinski et al. 2001)"
                 + (" [quick]" if quick else ""), device=device,
                 parameters={"resolutions (cells per D)": res_list, "end_time": end, "quick": quick, **scene_params})
    D = GLOWINSKI["diameter"]
    results, metrics = {}, {}
    for res in res_list:
        sc = sedimentation_scene(resolution=res, end_time=end, **scene_params)
        r = run_or_load(sc, device, output_dir, f"d{res:g}", progress, from_dir)
        key = f"D/{res:g}"
        results[key] = r
        metrics[key] = sedimentation_metrics(r["rec"], D, sc.fluid.kinematic_viscosity, D / 2 + r["wall_gap"])
    rows = [[k, round(m["re_max"], 3), f"{100 * (m['re_max'] / GLOWINSKI_RE_REFERENCE - 1):+.1f} %",
             round(m["t_re_max"], 3), round(m["arrival"], 3), round(m["slow_90"] / D, 2), round(m["slow_50"] / D, 2)]
            for k, m in metrics.items()]
    rows.append(["Glowinski et al. 2001 / Wan & Turek 2006", "17.27-17.31 / 17.15-17.45", "", "", "", "", ""])
    rows.append(["seed paper (Figures 12-13)", "", "", "", f"~{SEED_ARRIVAL}", "gradual", ""])
    rep.table("maximum particle Reynolds number, arrival, slowing down before the floor",
              ["grid", "Re max", "vs 17.3", "t of Re max (s)", "arrival (s)", "gap at 0.9 v_max (D)",
               "gap at 0.5 v_max (D)"], rows)
    _cost_table(rep, results)
    key = list(metrics)[-1]
    m = metrics[key]
    if quick:
        # D/8 (markers retracted 0.3 h): measured Re max 14.04, arrival 0.764 s (14.06 and 0.764 s with the raw
        # volume-fraction integrals); the quick check bounds what the coarse grid gives (+-0.5 in Re,
        # +-0.03 s: several times the changes seen between code versions)
        rep.check(f"Re max ({key})", m["re_max"], 14.05, tolerance=0.5, note="quick: D/8 (measured 14.04)")
        rep.check(f"arrival at the floor ({key})", m["arrival"], 0.765, tolerance=0.03, unit="s",
                  note="quick: D/8 (measured 0.764 s)")
    else:
        rep.check(f"Re max ({key})", m["re_max"], GLOWINSKI_RE_REFERENCE, tolerance=0.02 * GLOWINSKI_RE_REFERENCE,
                  note="within 2 % of 17.3 (published 17.15-17.45)")
        rep.check(f"arrival at the floor ({key})", m["arrival"], SEED_ARRIVAL, tolerance=0.10 * SEED_ARRIVAL, unit="s",
                  note="near the seed's t ~ 0.73 s: within 10 % (read off its Figures 12-13)")
    rep.check(f"gradual approach: gap when the speed is down to 90 % ({key})", m["slow_90"] / D, 0.25, kind="min",
              unit="D", note="the resolved fluid slows the disk before contact (seed Fig. 13); abrupt would be ~0")
    _check_converged(rep, results, key, quick)
    if len(metrics) >= 2:
        ks = list(metrics)
        res = [float(k[2:]) for k in ks]
        re = [metrics[k]["re_max"] for k in ks]
        if len(re) >= 3 and (re[1] - re[0]) != 0 and (re[2] - re[1]) / (re[1] - re[0]) > 0:
            order = math.log((re[1] - re[0]) / (re[2] - re[1])) / math.log(res[1] / res[0])
            extrap = re[2] + (re[2] - re[1]) / ((res[2] / res[1]) ** order - 1)
            rep.notes.append(f"Re max converges at order {order:.2f}; Richardson extrapolation: {extrap:.2f}")
    rep.notes.append("Contacts: the DEM's floor stands 1.75 h above the fluid's (the delta support of the markers "
                     "must stay in the grid), so the disk rests with that gap; kn = 1e4 Pa, restitution 0.1 "
                     "(the seed gives no contact parameters for this case; a disk at St ~ 2 does not rebound).")

    rep.figure("sedimentation.png", lambda fig: draw_sedimentation(
        fig, metrics, "Sedimentation of one disk: height and velocity (seed Figs. 12-13)"))
    return rep


# ------------------------------------------------------------------------------------------------
# drafting, kissing, tumbling


def dkt_metrics(rec: dict, diameter: float, kiss_gap: float = 0.05, apart_gap: float = 0.5) -> dict:
    """Stage times from the surface gap g = |x1 - x2| - D: kissing (g first below kiss_gap D),
    falling together (until g exceeds apart_gap D after the kiss: separation) and the tumbling (the
    line of centres turning past 45 degrees while the pair is together)."""
    t = rec["time"]
    x = rec["body_position"]
    d = x[:, 1] - x[:, 0]  # upper (P2) minus lower (P1)
    dist = np.linalg.norm(d, axis=1)
    gap = dist - diameter
    out = {"t": t, "gap": gap, "dx": d[:, 0], "dy": d[:, 1], "x1": x[:, 0], "x2": x[:, 1],
           "min_gap": float(gap.min())}
    near = np.nonzero(gap < kiss_gap * diameter)[0]
    out["kiss"] = float(t[near[0]]) if len(near) else math.nan
    if len(near):
        k0 = near[0]
        apart = np.nonzero((np.arange(len(t)) > k0) & (gap > apart_gap * diameter))[0]
        out["separation"] = float(t[apart[0]]) if len(apart) else math.nan
        k1 = apart[0] if len(apart) else len(t)
        angle = np.degrees(np.arctan2(np.abs(d[:, 0]), np.abs(d[:, 1])))
        turned = np.nonzero((np.arange(len(t)) >= k0) & (np.arange(len(t)) < k1) & (angle > 45.0))[0]
        out["tumble"] = float(t[turned[0]]) if len(turned) else math.nan
        # drafting: before the kiss the upper body falls faster than the lower one
        v = rec["body_velocity"][:, :, 1]
        out["drafting"] = bool(np.mean(v[:k0, 1] - v[:k0, 0]) < 0) if k0 > 1 else False
    else:
        out.update(separation=math.nan, tumble=math.nan, drafting=False)
    out["sequence"] = bool(out["drafting"] and out["kiss"] < out["tumble"] <= out["separation"])
    return out


def dkt(device: str = "cpu", quick: bool = False, resolutions=None, end_time: float | None = None,
        output_dir: str | None = None, progress: str | None = None, from_dir: str | None = None,
        **scene_params) -> Report:
    """Drafting-kissing-tumbling of two disks (seed section 3.4); see the module docstring."""
    res_list = _parse_list(resolutions, float) or ([8.0] if quick else [12.8, 25.6])
    end = float(end_time or (2.0 if quick else 4.0))
    rep = Report(case="dkt", title="Drafting, kissing and tumbling of two disks" + (" [quick]" if quick else ""),
                 device=device, parameters={"resolutions (cells per D)": res_list, "end_time": end, "quick": quick,
                                            **scene_params})
    D = DKT["diameter"]
    results, metrics = {}, {}
    for res in res_list:
        sc = dkt_scene(resolution=res, end_time=end, **scene_params)
        r = run_or_load(sc, device, output_dir, f"d{res:g}", progress, from_dir)
        key = f"D/{res:g}"
        results[key] = r
        metrics[key] = dkt_metrics(r["rec"], D)
    rows = [[k, round(m["kiss"], 3), round(m["tumble"], 3), round(m["separation"], 3), round(m["min_gap"] / D, 4),
             "yes" if m["sequence"] else "no"] for k, m in metrics.items()]
    rows.append(["seed paper", f"~{SEED_KISS}", f"~{SEED_TOGETHER_UNTIL} (together until)", "", "0 (contact)", "yes"])
    rep.table("stage times (s): kissing (gap < 0.05 D), tumbling (the pair, falling together, turns its line of "
              "centres past 45 deg), separation (gap > 0.5 D again)",
              ["grid", "kissing", "tumbling", "separation", "min gap (D)", "drafting-kissing-tumbling in order"], rows)
    _cost_table(rep, results)
    key = list(metrics)[-1]
    m = metrics[key]
    if quick:
        rep.check(f"stage sequence ({key})", float(m["drafting"] and m["kiss"] < end), 1.0, kind="min",
                  note="quick: drafting then kissing within the run")
    else:
        rep.check(f"kissing time ({key})", m["kiss"], SEED_KISS, tolerance=0.1 * SEED_KISS, unit="s",
                  note="within 10 % of the seed's 1.2 s")
        rep.notes.append(f"tumbling (end of falling together) at {key}: {m['tumble']:.3f} s against the seed's "
                         f"~{SEED_TOGETHER_UNTIL} s ({100 * (m['tumble'] / SEED_TOGETHER_UNTIL - 1):+.1f} %); "
                         "the post-tumbling paths are chaotic and not compared.")
        for k, mm in metrics.items():
            rep.check(f"stage sequence drafting, kissing, tumbling, separation ({k})", float(mm["sequence"]), 1.0,
                      kind="min", note="the same sequence at every resolution")
    contact_tol = 0.01  # of D: the DEM's spring (2e7 Pa) keeps overlaps ~1e-4 D at these speeds
    rep.check(f"largest overlap ({key})", max(0.0, -m["min_gap"]) / D, contact_tol, kind="max", unit="D",
              note="no overlap beyond the contact model's tolerance (1 % of D)")
    _check_converged(rep, results, key, quick)

    def draw(fig):
        ax1, ax2, ax3 = fig.subplots(1, 3)
        for k, mm in metrics.items():
            ax1.plot(mm["t"], mm["gap"] / D, label=k)
            ax2.plot(mm["t"], np.abs(mm["dx"]) / D, label=f"{k} |Dx|")
            ax2.plot(mm["t"], np.abs(mm["dy"]) / D, ls="--", label=f"{k} |Dy|")
            ax3.plot(mm["x1"][:, 0] * 100, mm["x1"][:, 1] * 100, label=f"{k} P1")
            ax3.plot(mm["x2"][:, 0] * 100, mm["x2"][:, 1] * 100, ls="--", label=f"{k} P2")
        for ax in (ax1, ax2):
            ax.axvline(SEED_KISS, color="grey", ls=":", lw=0.8)
            ax.axvline(SEED_TOGETHER_UNTIL, color="grey", ls=":", lw=0.8)
            ax.set_xlabel("t (s)")
            ax.legend(fontsize=7)
        ax1.set_ylabel("surface gap (D)")
        ax2.set_ylabel("distance between centres (D)")
        ax3.set_xlabel("x (cm)")
        ax3.set_ylabel("y (cm)")
        ax3.legend(fontsize=7)
        fig.suptitle("DKT: gap, transverse and longitudinal distances, trajectories (seed Figs. 15-16); "
                     "dotted: the seed's kissing (1.2 s) and end of falling together (2.4 s)")

    rep.figure("dkt.png", draw)
    return rep


# ------------------------------------------------------------------------------------------------
# vortex-induced vibration


def viv_metrics(rec: dict, release: float, anchor_x: float, stiffness: float, diameter: float = 1.0) -> dict:
    """Periodic-window statistics of the released cylinder: cross-flow frequency and amplitude, in-line
    frequency and amplitude, mean in-line position against mean drag / stiffness."""
    t = rec["time"]
    keep = t > release
    t, x, y = t[keep], rec["body_position"][keep, 0, 0], rec["body_position"][keep, 0, 1]
    fx = rec["body_force"][keep, 0, 0]
    ps = periodic_state(t, y, min_cycles=3, rtol_period=0.02, rtol_amplitude=0.05)
    if ps.n_cycles >= 1 and math.isfinite(ps.t_start):
        w = (t >= ps.t_start) & (t <= ps.t_end)
    else:
        w = t >= t[0] + 0.5 * (t[-1] - t[0])
    tw, xw, fw = t[w], x[w], fx[w]
    px = periodic_state(tw, xw, min_cycles=3, rtol_period=0.05, rtol_amplitude=0.2)
    x_mean = float(np.mean(xw)) if len(xw) else math.nan
    f_mean = float(np.mean(fw)) if len(fw) else math.nan
    return {"periodic": ps.periodic, "cycles": ps.n_cycles, "window": (ps.t_start, ps.t_end),
            "frequency": ps.frequency, "amp_y": ps.amplitude / diameter, "frequency_x": px.frequency,
            "amp_x": px.amplitude / diameter, "centre": (x_mean - anchor_x) / diameter,
            "offset": x_mean - anchor_x, "drag_offset": f_mean / stiffness, "mean_drag": f_mean,
            "t": t, "x": x, "y": y, "y_mean": ps.mean}


def viv(device: str = "cpu", quick: bool = False, resolutions=None, end_time: float | None = None,
        release: float | None = None, output_dir: str | None = None, progress: str | None = None,
        from_dir: str | None = None, **scene_params) -> Report:
    """Vortex-induced vibration of a cylinder on springs (seed section 3.2); see the module docstring."""
    res_list = _parse_list(resolutions) or ([10] if quick else [20, 40])
    if quick:
        scene_params = {"length": 24.0, "width": 16.0, "upstream": 6.0, "core": (-2.0, 4.5, 2.0), **scene_params}
    rel = float(release if release is not None else (30.0 if quick else 60.0))
    end = float(end_time or (rel + (60.0 if quick else 100.0)))
    rep = Report(case="viv", title="Vortex-induced vibration, Re 200, U* = 5, m* = 4/pi, zeta = 0.01"
                 + (" [quick]" if quick else ""), device=device,
                 parameters={"resolutions": res_list, "release": rel, "end_time": end, "quick": quick, **scene_params})
    results, metrics = {}, {}
    for res in res_list:
        sc = viv_scene(resolution=int(res), end_time=end, release=rel, **scene_params)
        r = run_or_load(sc, device, output_dir, f"d{res}", progress, from_dir)
        key = f"D/{res}"
        results[key] = r
        md = sc.metadata
        metrics[key] = viv_metrics(r["rec"], rel, md["anchor"][0], md["stiffness"])
    rows = [[k, round(m["frequency"], 4), round(m["frequency_x"] / m["frequency"], 3), round(m["amp_y"], 4),
             round(m["amp_x"], 4), round(m["centre"], 4), round(m["offset"], 4), round(m["drag_offset"], 4),
             m["cycles"]] for k, m in metrics.items()]
    rows.append(["seed paper", SEED_VIV_FREQUENCY, 2.0, "", "", 0.632, "", "", ""])
    rows.append(["Blackburn & Karniadakis 1993", "", "", "", "", BLACKBURN_CENTRE, "", "", ""])
    rep.table("vibration over the periodic window of the cross-flow displacement",
              ["grid", "f (U/D)", "f_x / f_y", "A_y (D)", "A_x (D)", "centre (D)", "mean offset (D)",
               "mean drag / k (D)", "cycles"], rows)
    _cost_table(rep, results)
    key = list(metrics)[-1]
    m = metrics[key]
    # quick: the tolerances of that resolution (D/10 on the reduced domain reads -7.4 % and -20 %, with the
    # 10 x 2 and the 5 x 1 forcing alike: the diffuse interface of a ~h/2 larger body); full: the issue's
    ftol, ctol = (0.10, 0.25) if quick else (0.03, 0.05)
    rep.check(f"vibration frequency ({key})", m["frequency"], SEED_VIV_FREQUENCY, tolerance=ftol * SEED_VIV_FREQUENCY,
              note=f"within {100 * ftol:g} % of the seed's 0.187" + (" (quick: D/10, reduced domain)" if quick else ""))
    rep.check(f"in-line frequency / cross-flow frequency ({key})", m["frequency_x"] / m["frequency"], 2.0,
              tolerance=0.04, note="twice, within 2 % (self-consistency of the figure-eight)")
    rep.check(f"mean offset = mean drag / stiffness ({key})", m["offset"], m["drag_offset"],
              tolerance=0.02 * abs(m["drag_offset"]), unit="D",
              note="within 2 % (the spring balances the mean drag over whole cycles)")
    rep.check(f"oscillation centre ({key})", m["centre"], BLACKBURN_CENTRE, tolerance=ctol * BLACKBURN_CENTRE, unit="D",
              note=f"within {100 * ctol:g} % of 0.62 D (Blackburn & Karniadakis 1993)")
    rep.check(f"periodic cycles ({key})", m["cycles"], 3 if quick else 8, kind="min",
              note="consistent cycles (period within 2 %, amplitude within 5 %)")
    _check_converged(rep, results, key, quick)

    def draw(fig):
        ax1, ax2 = fig.subplots(1, 2)
        for k, mm in metrics.items():
            ax1.plot(mm["t"], mm["y"] - mm["y"][0], label=f"{k} y")
            ax1.plot(mm["t"], mm["x"] - mm["x"][0], ls="--", label=f"{k} x")
            t0, t1 = mm["window"]
            sel = (mm["t"] >= t0) & (mm["t"] <= t1) if math.isfinite(t0) else mm["t"] > mm["t"][-1] - 30
            ax2.plot(mm["x"][sel] - np.mean(mm["x"][sel]), mm["y"][sel] - np.mean(mm["y"][sel]), label=k)
        ax1.set_xlabel("t (D/U)")
        ax1.set_ylabel("displacement from release (D)")
        ax2.set_xlabel("x - mean (D)")
        ax2.set_ylabel("y - mean (D)")
        ax2.set_title("trajectory (figure eight), periodic window")
        ax1.legend(fontsize=7)
        ax2.legend(fontsize=7)
        fig.suptitle("VIV of a cylinder on springs, Re 200 (seed Figs. 9-10)")

    rep.figure("viv.png", draw)
    return rep


register("sedimentation", "rcfdem_warp.validation.coupled", "sedimentation",
         "one disk settling in a closed box vs Glowinski et al. 2001 (Re max, arrival): -p resolutions=12,24,48")
register("dkt", "rcfdem_warp.validation.coupled", "dkt",
         "drafting-kissing-tumbling of two disks vs the seed (stage times): -p resolutions=12.8,25.6")
register("viv", "rcfdem_warp.validation.coupled", "viv",
         "vortex-induced vibration at Re 200 vs the seed and Blackburn & Karniadakis 1993: -p resolutions=20,40")
