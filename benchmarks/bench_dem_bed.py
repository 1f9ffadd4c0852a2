"""The DEM of a coupled bed alone, without the fluid: the seed's 64 squares (or disks) of
``sedimentation-64`` at 480² in the state and under the hydrodynamic forces recorded at one time of a
coupled run, timed over coupling passes of that run's fluid step, the DEM pass's variants side by side
(docs/benchmarks.md). Each pass starts from the recorded state, as a coupling iteration does.

    python benchmarks/bench_dem_bed.py --device cuda               # every variant, both recorded beds
    python benchmarks/bench_dem_bed.py --write-state square DIR/records.npz 5.6   # a bed from a run's records
    python benchmarks/bench_dem_bed.py --safety 0.0125 0.025 0.05 0.1 0.2 0.4 --passes 50   # the DEM step's error

Variants: the launched steps (four launches a DEM step); the pass in one thread (the CPU's form: one GPU
thread against one CPU core) and in one block of T threads, its pair stage split over triangle pairs or not,
with or without the lists of overlapping triangle pairs and wall triangles, the lists' two kinds clipped by
separate warps or in turn; and, to see where a DEM step's time goes, the block without the walls' contacts,
without the pair stages, or without both (drift, kick and the barriers left). Those two change the physics;
their times only tell the stages' shares. Each row also gives what the lists held at the pass's end and the
split of the pass's GPU cycles between its stages (``DemSolver.profile_stages``). The overlap integrals' form
(clipped polygon or boundary) is the process's: ``RCFDEM_OVERLAP_FORM`` (kernels/dem_contact.py). A GPU
machine's Warp compiles no CPU kernels: write the state files on a CPU machine (benchmarks/reference/).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace

import numpy as np
import warp as wp

wp.config.quiet = True
HERE = os.path.dirname(os.path.abspath(__file__))
STATE = os.path.join(HERE, "reference", "bed_{}_480.npz")
KEYS = ("body_position", "body_angle", "body_velocity", "body_angular_velocity", "body_force", "body_torque")


def write_state(shape: str, records: str, at: float) -> str:
    """The bodies' state and hydrodynamic forces at the first recorded step at or after ``at`` (s), and
    the fluid step there (the records' time spacing)."""
    z = np.load(records)
    t = z["time"]
    k = int(np.searchsorted(t, at))
    thin = 1
    note = os.path.join(os.path.dirname(records), "thinned.txt")
    if os.path.exists(note):  # "... thinned to every K steps"
        thin = int(open(note).read().split("every")[1].split()[0])
    out = STATE.format(shape)
    np.savez(out, shape=shape, time=float(t[k]), dt=float(t[k + 1] - t[k]) / thin,
             **{key: z[key][k].astype(np.float64) for key in KEYS})
    return out


def bed_solver(state: dict, device: str, **dem_kw):
    """The coupled scene's DEM (walls, contact laws, steps: coupling.stepper.coupled_dem_solver) with the
    bodies placed and moving as recorded, the recorded forces as its fluid force."""
    from rcfdem_warp.coupling.stepper import coupled_dem_solver
    from rcfdem_warp.grid import Grid
    from rcfdem_warp.scenes import make_builtin

    sc = make_builtin("sedimentation-64", shape=str(state["shape"]), vtk_interval=None)
    x, th, v, w = (state[k] for k in KEYS[:4])
    bodies = [replace(b, position=tuple(x[k]), angle=float(th[k]), velocity=tuple(v[k]),
                      angular_velocity=float(w[k])) for k, b in enumerate(sc.bodies)]
    bcs = sc.boundaries
    grid = Grid(sc.grid, bcs.periodic_x, bcs.periodic_y)
    # the recorded poses are float32 (thinned records): allow their contacts' overlaps at the start
    dem, *_ = coupled_dem_solver(sc, bodies, grid, device, max_initial_overlap=0.05, **dem_kw)
    dem.state.fluid_force.assign(state["body_force"])
    dem.state.fluid_torque.assign(state["body_torque"])
    return dem


def time_passes(dem, dt: float, warmup: int, passes: int, attrs: dict) -> tuple[float, float, str]:
    """(ms per pass, DEM steps per pass, the one-kernel pass's stage split): each pass restored to the starting
    state, then run_adaptive over dt; ``attrs`` set on the solver (``wall_count`` on its model) once the snapshot
    is taken. The split (each stage's share of the GPU cycles, to its barrier: kernels/dem_serial.py STAGES) comes
    from as many passes again with the profile on, after the timed ones."""
    snap = dem.new_snapshot()
    dem.save(snap)
    for name, value in attrs.items():
        setattr(dem.model if name == "wall_count" else dem, name, value)
    clock = wp.array(np.array([0.0, dt]), dtype=wp.float64, device=dem.device)
    t0 = 0.0
    for k in range(warmup + passes):
        if k == warmup:
            wp.synchronize_device(dem.device)
            t0 = time.perf_counter()
        dem.restore(snap)
        dem.run_adaptive(clock, 1)
    wp.synchronize_device(dem.device)
    ms = 1e3 * (time.perf_counter() - t0) / passes
    split = "-"
    if dem.serial and not dem.device.is_cpu:
        dem.profile_stages()
        for _ in range(passes):
            dem.restore(snap)
            dem.run_adaptive(clock, 1)
        cycles = dem.stage_cycles()
        dem.profile_stages(False)
        total = sum(cycles.values())
        split = ", ".join(f"{k} {100 * c / total:.0f}" for k, c in cycles.items() if c) if total else "-"
    return ms, dt / float(dem._dt_arr.numpy()[0]), split


def safety_sweep(state: dict, device: str, factors: list[float], passes: int) -> str:
    """Speed against error of the DEM step: ``passes`` consecutive fluid steps of the recorded size (the
    recorded forces held) with the step at each factor of the stable limit, against the smallest factor's
    end state."""
    ends, rows = {}, []
    dt = float(state["dt"])
    for f in sorted(factors):
        dem = bed_solver(state, device, safety=f)
        snap = dem.new_snapshot()
        dem.save(snap)
        clock = wp.array(np.array([0.0, dt]), dtype=wp.float64, device=dem.device)
        dem.run_adaptive(clock, 1)  # (compiles)
        dem.restore(snap)
        wp.synchronize_device(dem.device)
        t0 = time.perf_counter()
        for _ in range(passes):
            dem.run_adaptive(clock, 1)
        wp.synchronize_device(dem.device)
        ms = 1e3 * (time.perf_counter() - t0) / passes
        ends[f] = dem.arrays()
        rows.append((f, dt / float(dem._dt_arr.numpy()[0]), ms))
    ref = ends[min(factors)]
    v_ref = float(np.abs(ref["velocity"]).max())
    f_ref = float(np.abs(ref["contact_force"]).max())
    out = ("| bed | device | DEM step (x stable limit) | DEM steps/pass | ms/pass | max abs(dx) (m) | "
           "max abs(dv) / max abs(v) | max abs(dF_contact) / max abs(F_contact) |\n|---|---|---:|---:|---:|---:|---:|---:|\n")
    for f, steps, ms in rows:
        e = ends[f]
        dx = float(np.abs(e["position"] - ref["position"]).max())
        dv = float(np.abs(e["velocity"] - ref["velocity"]).max()) / v_ref
        dfc = float(np.abs(e["contact_force"] - ref["contact_force"]).max()) / f_ref
        out += (f"| 64 {state['shape']}s, t = {float(state['time']):.2f} s | {device} | {f:g} | {steps:.0f} | "
                f"{ms:.2f} | {dx:.2e} | {dv:.2e} | {dfc:.2e} |\n")
    return out


def variants(device: str) -> list[tuple[str, dict, dict]]:
    """(label, DemSolver keywords, attributes set after construction)."""
    if device == "cpu":  # one thread: the split gives the same numbers bit for bit, at the cost of its listing
        return [("launched steps", {"serial_below": 0}, {}),
                ("one-kernel pass", {}, {}),
                ("one-kernel pass, pairs split", {}, {"split_polygon_pairs": True})]
    rows = [("launched steps", {"serial_below": 0}, {}),
            ("one thread (the CPU's pass)", {"serial_below": 64, "pass_threads": 1}, {})]
    for t in (32, 64, 128, 256):  # (512 and 1,024 threads: too many registers for one block, H200 2026-12-24)
        rows.append((f"block of {t}, pairs split", {"serial_below": 64, "pass_threads": t}, {}))
    rows += [("block of 256, pairs split, no overlap lists", {"serial_below": 64, "pass_threads": 256},
              {"overlap_lists": False}),
             ("block of 256, pairs split, both kinds clipped in turn", {"serial_below": 64, "pass_threads": 256},
              {"clip_by_kind": False}),
             ("block of 64, pairs not split", {"serial_below": 64, "pass_threads": 64}, {"split_polygon_pairs": False}),
             ("block of 256, no wall contacts", {"serial_below": 64, "pass_threads": 256}, {"wall_count": 0}),
             ("block of 256, no pair stages", {"serial_below": 64, "pass_threads": 256}, {"_pairs_enabled": False}),
             ("block of 256, neither", {"serial_below": 64, "pass_threads": 256},
              {"wall_count": 0, "_pairs_enabled": False})]
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--device", default="cpu")
    p.add_argument("--shapes", nargs="+", default=["square", "disk"], choices=["square", "disk"])
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--passes", type=int, default=10)
    p.add_argument("--write-state", nargs=3, metavar=("SHAPE", "RECORDS", "TIME"))
    p.add_argument("--safety", nargs="+", type=float,
                   help="instead of the variants: the DEM step at these factors of the stable limit, speed against "
                        "the end state's difference from the smallest factor's")
    p.add_argument("--only", nargs="+", help="the variants whose labels contain one of these")
    p.add_argument("--markdown")
    args = p.parse_args(argv)
    if args.write_state:
        print("wrote", write_state(args.write_state[0], args.write_state[1], float(args.write_state[2])))
        return 0
    if args.safety:
        return emit("".join(safety_sweep(dict(np.load(STATE.format(shape))), args.device, args.safety, args.passes)
                            for shape in args.shapes), args.markdown)
    from rcfdem_warp.kernels.dem_contact import OVERLAP_FORM

    head = ("| bed | t (s) | device | overlap form | DEM pass | threads | DEM steps/pass | ms/pass | us/DEM step | "
            "max abs(dx) (m) | listed at the end (pairs, triangle pairs, wall triangles) | stage split (% of cycles) |\n"
            "|---|---:|---|---|---|---:|---:|---:|---:|---:|---|---|\n")
    lines = []
    for shape in args.shapes:
        state = dict(np.load(STATE.format(shape)))
        first = None  # the first variant's end poses: the others' (same physics) agree to round-off
        for label, kw, attrs in variants(args.device):
            if args.only and not any(o in label for o in args.only):
                continue
            dem = bed_solver(state, args.device, **kw)
            try:
                ms, steps, split = time_passes(dem, float(state["dt"]), args.warmup, args.passes, attrs)
            except RuntimeError as e:  # a block the device cannot launch: say so, time the others
                print(f"{label}: {e}", flush=True)
                continue
            threads = dem.pass_threads if dem.serial else "-"
            x_end = dem.state.x.numpy()
            same_physics = not ({"wall_count", "_pairs_enabled"} & set(attrs))
            if first is None and same_physics:
                first = x_end
            dx = f"{np.abs(x_end - first).max():.1e}" if same_physics else "(other physics)"
            listed = ", ".join(str(v) for v in dem.pass_list_counts().values()) or "-"
            lines.append(f"| 64 {shape}s | {float(state['time']):.2f} | {dem.device} | {OVERLAP_FORM} | {label} | {threads} | "
                         f"{steps:.0f} | {ms:.2f} | {1e3 * ms / steps:.1f} | {dx} | {listed} | {split} |\n")
            print(lines[-1], end="", flush=True)
    return emit(head + "".join(lines), args.markdown)


def emit(table: str, markdown: str | None) -> int:
    """Print the table and write it to ``markdown`` (if given)."""
    print(table)
    if markdown:
        with open(markdown, "w") as f:
            f.write(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
