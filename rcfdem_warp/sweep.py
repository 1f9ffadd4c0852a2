"""Parameter sweeps: ``rcfdem sweep SCENE -p re=100,150,200 -p resolution=20,40`` runs every case of the
product, each in its own folder, and writes a summary table.

Two ways to run the cases, at most ``jobs`` at a time (``mode``):

- ``processes`` (the default): each case is an ``rcfdem run`` in its own process. On the CPU Warp
  runs a process on one core, so ``jobs`` defaults to the core count. On CUDA the processes' contexts
  take turns on the GPU (time slices, without MPS), so their small kernels do not overlap.
- ``streams``: one process, one CUDA stream per case. The runs are stepped in turn
  (``Simulation.run_phases``), each phase for every case before the next, so that every case's step
  is queued on its stream before a host read waits for the device (Warp's streams synchronise with
  the default stream that its reads use), and the cases' kernels run side by side. On the CPU the
  same driver steps the cases in turn on one core: no gain, but the same results (the tests).

Either way a case is the same computation as the case run alone, bit for bit. Before any case
starts, every case's scene is built, so a bad value stops the sweep with a clear error before
anything is written. The first case's step is compiled once in this process, so the cases do not
all compile the same kernels at once.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
from contextlib import nullcontext

from .errors import ConfigError, SimulationError
from .io.atomic import write_text

__all__ = ["expand", "case_folder", "run_sweep", "MODES"]

MODES = ("processes", "streams")


def expand(param_lists: dict[str, list]) -> list[dict]:
    """The cases of the product of the parameter lists, in order (the last parameter varies fastest)."""
    names = list(param_lists)
    return [dict(zip(names, values)) for values in itertools.product(*(param_lists[n] for n in names))]


def case_folder(params: dict) -> str:
    """A folder name from a case's parameters: ``re=100_resolution=20``."""
    if not params:
        return "case"
    text = "_".join(f"{k}={v}" for k, v in params.items())
    return "".join(c if c.isalnum() or c in "=._-" else "-" for c in text)


def _precompile(scene, device) -> None:
    """One step of the first case here, so that the kernels it needs are in Warp's cache before the
    cases start (concurrent processes would otherwise each compile the same modules)."""
    from .steppers import build_stepper

    st = build_stepper(scene, device)
    dt = st.stable_dt(scene.time.cfl) if scene.time.dt is None else scene.time.dt
    if hasattr(st, "prepare"):
        st.prepare(0.0, dt, 0.0)
    st.step()


def run_sweep(scene_name: str, param_lists: dict[str, list], out: str, device: str = "cpu", jobs: int | None = None,
              end_time: float | None = None, overwrite: bool = False, make_scene=None, echo=print,
              mode: str = "processes", vtk: bool = True) -> list[dict]:
    """Run every case of ``param_lists`` for the built-in scene ``scene_name``; write ``out/<case>/`` per
    case and ``out/sweep.json``, ``out/sweep.md``. ``mode``: ``processes`` or ``streams`` (module
    docstring); ``vtk`` False: the cases write no VTK (``rcfdem run --no-vtk``). Returns the summary rows."""
    from dataclasses import replace

    from .scenes import make_builtin

    if mode not in MODES:
        raise ConfigError(f"mode = {mode!r} is not allowed: one of {list(MODES)}")
    make_scene = make_scene or make_builtin
    cases = expand(param_lists)
    if not cases:
        raise ConfigError("sweep has no cases: give at least one -p NAME=V1,V2,...")
    scenes = [make_scene(scene_name, **c) for c in cases]  # every case checked before anything runs
    if end_time is not None:  # as `rcfdem run --end-time` does
        scenes = [sc.with_changes(time=replace(sc.time, end_time=float(end_time))) for sc in scenes]
        for sc in scenes:
            type(sc.time).__post_init__(sc.time)
    if not vtk:
        scenes = [sc.without_vtk() for sc in scenes]
    folders = [os.path.join(out, case_folder(c)) for c in cases]
    if len(set(folders)) != len(folders):
        raise ConfigError(f"sweep parameters {param_lists} give repeated cases")
    for f in folders:
        if os.path.exists(os.path.join(f, "summary.json")) and not overwrite:
            raise ConfigError(f"sweep out = {out!r} already holds the run {f!r}: choose another --out or give --overwrite")
    is_cpu = device == "cpu"
    jobs = int(jobs or ((os.cpu_count() or 1) if is_cpu else 4))
    if jobs < 1:
        raise ConfigError(f"jobs = {jobs} is not allowed: a positive number of concurrent cases")
    if mode == "streams":  # the cases share this process's device memory: the largest `jobs` of them at once
        from .simulation import estimated_memory, memory_short, resolve_device

        need = sum(sorted((estimated_memory(sc) for sc in scenes), reverse=True)[:jobs])
        free = memory_short(need, resolve_device(device))
        if free is not None:
            raise ConfigError(f"jobs = {jobs} is not allowed with --mode streams on {device}: the largest cases "
                              f"need about {need / 2**30:.3g} GiB together and {free / 2**30:.3g} GiB are free; "
                              "lower --jobs")
    os.makedirs(out, exist_ok=True)
    _precompile(scenes[0], device)
    t_sweep = time.perf_counter()
    if mode == "streams":
        finished = _run_in_turn(scene_name, cases, scenes, folders, device, jobs, end_time, overwrite, vtk, echo)
    else:
        finished = _run_processes(scene_name, cases, folders, device, jobs, end_time, overwrite, vtk, out, echo)
    rows = []
    for k, c in enumerate(cases):
        row = {"case": case_folder(c), "params": c, "exit_code": finished[k][0], "process_wall_s": finished[k][1]}
        path = os.path.join(folders[k], "summary.json")
        if os.path.isfile(path):
            with open(path) as f:
                s = json.load(f)
            row.update(status=s.get("status"), time=s.get("time"), steps=s.get("iterations"),
                       run_wall_s=s.get("wall_time"),
                       final={key: v for key, v in (s.get("final") or {}).items()
                              if isinstance(v, (int, float)) and key not in ("time", "iteration", "wall_time")})
        else:
            row.update(status="no summary (see the log)", time=math.nan, steps=0, run_wall_s=math.nan, final={})
        rows.append(row)
    total = time.perf_counter() - t_sweep
    info = {"scene": scene_name, "device": device, "mode": mode, "jobs": jobs, "wall_s": total, "cases": rows}
    write_text(os.path.join(out, "sweep.json"), json.dumps(info, indent=2, default=str))
    write_text(os.path.join(out, "sweep.md"), _markdown(info))
    return rows


def _run_processes(scene_name, cases, folders, device, jobs, end_time, overwrite, vtk, out, echo) -> dict:
    """Each case as an ``rcfdem run`` process, ``jobs`` at a time, its output in out/logs/<case>.log:
    {case index: (exit code, wall s)}."""
    os.makedirs(os.path.join(out, "logs"), exist_ok=True)
    pending = list(range(len(cases)))
    running: dict[int, tuple[subprocess.Popen, float, object]] = {}
    finished: dict[int, tuple[int, float]] = {}
    while pending or running:
        while pending and len(running) < jobs:
            k = pending.pop(0)
            argv = [sys.executable, "-m", "rcfdem_warp.cli", "run", scene_name, "--out", folders[k], "--device", device,
                    "--progress", "log"]
            for name, value in cases[k].items():
                argv += ["-p", f"{name}={value}"]
            if end_time is not None:
                argv += ["--end-time", repr(float(end_time))]
            if overwrite:
                argv.append("--overwrite")
            if not vtk:
                argv.append("--no-vtk")
            log = open(os.path.join(out, "logs", case_folder(cases[k]) + ".log"), "w")
            running[k] = (subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT), time.perf_counter(), log)
            echo(f"sweep: started {case_folder(cases[k])} ({len(finished) + len(running)}/{len(cases)})")
        time.sleep(0.2)
        for k in list(running):
            proc, t0, log = running[k]
            if proc.poll() is not None:
                log.close()
                finished[k] = (proc.returncode, time.perf_counter() - t0)
                del running[k]
                echo(f"sweep: {case_folder(cases[k])} ended with code {proc.returncode} after {finished[k][1]:.1f} s")
    return finished


def _run_in_turn(scene_name, cases, scenes, folders, device, jobs, end_time, overwrite, vtk, echo) -> dict:
    """The cases in this process, ``jobs`` at a time, each on its own CUDA stream, stepped phase by phase
    in turn (``Simulation.run_phases``): {case index: (exit code, wall s)}. A case is admitted only while
    the running ones wait before a step's ``dt`` phase, where its own first wait is: all stay in step."""
    import warp as wp

    from .simulation import Simulation, resolve_device

    dev = resolve_device(device)
    new_stream = (lambda: None) if dev.is_cpu else (lambda: wp.Stream(dev))
    on = (lambda st: nullcontext()) if dev.is_cpu else (lambda st: wp.ScopedStream(st, sync_enter=False))
    pending = list(range(len(cases)))
    running: dict[int, list] = {}  # case: [simulation, its phases, its stream, the phase it waits before, start]
    finished: dict[int, tuple[int, float]] = {}
    signalled: list[str] = []

    def stop(sim) -> None:
        sim.interrupted, sim.stop_requested = signalled[0], f"interrupted by {signalled[0]}"

    def handler(signum, frame):  # as one run's: every running case ends after its step, outputs written;
        if signalled:  # the cases not started stay so
            raise KeyboardInterrupt
        signalled.append(signal.Signals(signum).name)
        for r in running.values():
            stop(r[0])

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        while (pending and not signalled) or running:
            while (pending and not signalled and len(running) < jobs
                   and all(r[3] in ("checks", None) for r in running.values())):
                k = pending.pop(0)
                stream = new_stream()
                with on(stream):
                    sim = Simulation(scenes[k], device=device, out_dir=folders[k], overwrite=overwrite)
                sim.source = {"scene": scene_name, "params": [f"{n}={v}" for n, v in cases[k].items()],
                              "no_vtk": not vtk, "end_time": end_time}  # as `rcfdem run` writes it: it resumes
                running[k] = [sim, sim.run_phases(), stream, None, time.perf_counter()]
                if signalled:  # it came while the case was being built
                    stop(sim)
                echo(f"sweep: started {case_folder(cases[k])} ({len(finished) + len(running)}/{len(cases)})")
            for k in list(running):
                sim, phases, stream, _, t0 = running[k]
                try:
                    with on(stream):
                        running[k][3] = next(phases)
                    continue
                except StopIteration as done:
                    code = (128 + int(getattr(signal, sim.interrupted)) if done.value.status == "interrupted"
                            else 0)
                except SimulationError as exc:  # the run wrote its last good state and its summary
                    echo(f"sweep: {case_folder(cases[k])}: {exc}")
                    code = 1
                finished[k] = (code, time.perf_counter() - t0)
                del running[k]
                echo(f"sweep: {case_folder(cases[k])} ended with code {code} after {finished[k][1]:.1f} s")
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)
    for k in pending:  # not started (a signal came): no summary, the signal's exit code
        finished[k] = (128 + int(getattr(signal, signalled[0])), 0.0)
    return finished


def _markdown(info: dict) -> str:
    rows = info["cases"]
    params = list(rows[0]["params"]) if rows else []
    finals = [k for k in ("kinetic_energy", "max_speed", "cfl_rate", "pressure_iterations") if any(
        k in r.get("final", {}) for r in rows)]
    head = params + ["status", "t", "steps", "run wall s"] + finals
    lines = [f"# Sweep of `{info['scene']}` on `{info['device']}`", "",
             f"{len(rows)} cases, at most {info['jobs']} at a time ({info.get('mode', 'processes')}), "
             f"{info['wall_s']:.1f} s in all.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        vals = [r["params"][p] for p in params] + [r.get("status"), r.get("time"), r.get("steps"),
                                                   None if r.get("run_wall_s") is None else round(r["run_wall_s"], 2)]
        vals += [r.get("final", {}).get(k, "") for k in finals]
        lines.append("| " + " | ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in vals) + " |")
    return "\n".join(lines) + "\n"
