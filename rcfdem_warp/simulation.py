"""The simulation loop: clock, adaptive time step, callbacks on schedules, writers, stop criteria.

``Simulation(scene).run()`` builds the stepper the scene needs, optionally captures its step in a
graph (CUDA graph on GPUs, Warp's APIC replay on the CPU), and advances it to ``time.end_time``.
Writers read from the device only when their schedule fires. A NaN or a failed solve stops the
run with a clear message after the last good state has been written.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import warp as wp

from . import __version__
from .errors import ConfigError, Interrupted, SimulationError
from .io import checkpoint as ckpt
from .io.atomic import write_text
from .io.hdf5 import TimeSeriesWriter, write_state
from .io.vtk import VTKSeries
from .schedule import Schedule, ScheduleState
from .scene import Scene
from .steppers import build_stepper

log = logging.getLogger("rcfdem_warp.simulation")
LANDING_STEPS = 8
"""Steps over which the time step is shortened to land on an output or end time (at most by a factor
(n - 1)/n per landing instead of 1/2)."""


def init_warp() -> None:
    """``wp.init()`` without the CUDA-driver warning Warp's native library prints on a machine without a
    GPU (it is written to the process's stderr, so the descriptor is muted for the call); with
    RCFDEM_VERBOSE=1 (``rcfdem --verbose``) everything is shown."""
    if os.environ.get("RCFDEM_VERBOSE"):
        wp.init()
        return
    sys.stderr.flush()
    saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        wp.init()
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def resolve_device(device: str | None) -> wp.context.Device:
    """The Warp device for a name ('cpu', 'cuda', 'cuda:N'), with a clear error if it does not exist."""
    name = "cpu" if device is None else device
    if not isinstance(name, str) or name not in ("cpu", "cuda") and not (name.startswith("cuda:") and name[5:].isdigit()):
        raise ConfigError(f"device = {name!r} is not allowed: 'cpu', 'cuda' or 'cuda:N'")
    init_warp()
    if name.startswith("cuda"):
        n = wp.get_cuda_device_count()
        idx = 0 if name == "cuda" else int(name[5:])
        if n == 0:
            raise ConfigError(f"device = {name!r} is not available: this machine has no CUDA device (use --device cpu)")
        if idx >= n:
            raise ConfigError(f"device = {name!r} does not exist: this machine has {n} CUDA device(s), cuda:0..cuda:{n - 1}")
        name = f"cuda:{idx}"
    return wp.get_device(name)


BYTES_PER_CELL_WORDS = 48
"""Device arrays per grid cell, in words of the scene's precision: measured 32 (fluid), 46 (fixed
cylinder), 41 (a coupled scene), plus headroom; bodies, markers and DEM arrays are small beside them."""


BYTES_PER_MARKER = 16 * 8
"""Device memory per immersed-boundary marker: position, velocity, force, force increment, previous
interpolation and the model's body index, local position and weight, in float64."""
BYTES_PER_BODY = 256 * 8
"""Device memory per body: the DEM state and model (~60 words), its pair slots (~3 words each) and
the coupling's per-body arrays; a generous round figure."""


def estimated_markers(scene: Scene) -> int:
    """Markers a resolved scene's bodies will carry: perimeter / (ibm.marker_spacing x the smallest cell)."""
    if scene.grid is None or not scene.bodies:
        return 0
    coupling = scene.coupling
    if coupling is not None and getattr(coupling, "method", None) is not None and coupling.method.value == "unresolved":
        return 0
    from .bodies import Body
    from .grid import Grid

    spacing = (scene.ibm.marker_spacing if scene.ibm is not None else 1.0) * Grid(scene.grid).min_spacing
    return int(sum(math.ceil(b.shape.perimeter / spacing) for b in scene.bodies if isinstance(b, Body)))


def estimated_memory(scene: Scene) -> int:
    """Bytes the run will allocate on its device (an estimate from the cells, markers and bodies)."""
    if scene.grid is None:  # a dry DEM scene: bodies only
        return 0
    itemsize = 8 if scene.precision == "float64" else 4
    cells = int(scene.grid.nx * scene.grid.ny) * BYTES_PER_CELL_WORDS * itemsize
    return cells + estimated_markers(scene) * BYTES_PER_MARKER + len(scene.bodies) * BYTES_PER_BODY


def available_memory(device) -> int | None:
    """Free memory of the device in bytes (CPU: MemAvailable of /proc/meminfo), None if unknown."""
    try:
        if device.is_cuda:
            return int(device.free_memory)
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, AttributeError, ValueError):
        return None
    return None


MEMORY_SHARE = 0.9
"""The share of the device's free memory a run's estimate may take (the estimate leaves out Warp's own
buffers and the solvers' scratch)."""


def memory_short(need: float, device) -> int | None:
    """The device's free bytes when ``need`` bytes exceed their MEMORY_SHARE, else None (it fits, or the
    device does not say)."""
    free = available_memory(device)
    return free if free is not None and need > MEMORY_SHARE * free else None


def check_memory(scene: Scene, device) -> None:
    """Refuse a grid that cannot fit before anything is allocated, with the estimate."""
    need = estimated_memory(scene)
    free = memory_short(need, device)
    if free is not None:
        markers = estimated_markers(scene)
        what = f"grid = {scene.grid.nx} x {scene.grid.ny} cells"
        if scene.bodies:
            what += f" with {len(scene.bodies)} bodies and about {markers} markers"
        raise ConfigError(f"{what} is not allowed on {device}: it needs about {need / 2**30:.3g} GiB "
                          f"({BYTES_PER_CELL_WORDS} words per cell, {scene.precision}; {BYTES_PER_MARKER} bytes per "
                          f"marker) and {free / 2**30:.3g} GiB are free; use fewer cells or bodies, or another device")


CFL_LIMIT = 4.0
"""A run stops as diverging when the CFL number (dt times max |u|/dx + |v|/dy) passes this: the
adaptive step keeps it near time.cfl (0.5); explicit advection is unstable well before 4."""
SPEED_LIMIT = 10.0
"""... or when the largest speed passes this many times the scene's velocity scale (boundary and
body speeds, the initial field, the coupled scenes' reference velocity)."""


def resume_checkpoint_path(resume: str) -> str:
    """The checkpoint file of a run folder (or the file itself), with a clear error if there is none."""
    path = os.path.join(resume, "checkpoint.h5") if os.path.isdir(resume) else resume
    if not os.path.isfile(path):
        raise ConfigError(f"resume = {resume!r} is not allowed: no checkpoint.h5 there (runs write one at the end, "
                          "on SIGINT/SIGTERM and as [outputs] checkpoint schedules)")
    return path


def prepare_output_dir(directory: str | None, scene_name: str, overwrite: bool) -> str:
    """Create (and check) the output directory before anything is written."""
    if directory is None:
        base = os.path.join("runs", scene_name)
        directory, k = base, 1
        while os.path.exists(os.path.join(directory, "summary.json")) or os.path.exists(os.path.join(directory, "series.pvd")):
            k += 1
            directory = f"{base}-{k:03d}"
    elif not overwrite and (os.path.exists(os.path.join(directory, "summary.json"))
                            or os.path.exists(os.path.join(directory, "series.pvd"))):
        raise ConfigError(f"output directory {directory!r} already holds a run: choose another --out or pass --overwrite")
    try:
        os.makedirs(directory, exist_ok=True)
        probe = os.path.join(directory, ".rcfdem_write_test")
        with open(probe, "w") as f:
            f.write("ok")
        os.remove(probe)
    except OSError as exc:
        raise ConfigError(f"output directory {directory!r} is not writable: {exc.strerror or exc}") from None
    return directory


@dataclass
class Callback:
    name: str
    schedule: Schedule
    fn: Callable[["Simulation"], None]
    state: ScheduleState | None = None


@dataclass
class RunSummary:
    status: str  # "completed", "steady", "stopped", "interrupted", "failed"
    message: str
    time: float
    iterations: int
    wall_time: float
    output_dir: str | None
    device: str
    final: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


class Progress:
    """A progress bar on a terminal, plain log lines otherwise."""

    def __init__(self, end_time: float, stream=None, mode: str = "auto", log_every_wall: float = 10.0,
                 label: str = ""):
        self.end_time = end_time
        self.label = f"{label}: " if label else ""
        self.stream = stream or sys.stderr
        tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.mode = ("bar" if tty else "log") if mode == "auto" else mode
        self.log_every = log_every_wall
        self.last = -math.inf
        self.start = time.perf_counter()
        self.ref = None  # (wall, t, iteration) at the first update: the rate leaves out the kernel compilation

    def update(self, sim: "Simulation", final: bool = False) -> None:
        now = time.perf_counter()
        if self.ref is None:  # the first update comes after step 1, which compiled the kernels
            self.ref = (now, sim.t, sim.iteration)
        if not final and now - self.last < (0.2 if self.mode == "bar" else self.log_every):
            return
        self.last = now
        w0, t0, i0 = self.ref
        el = now - w0
        frac = min(1.0, sim.t / self.end_time)
        rate = (sim.iteration - i0) / el if el > 0 else 0.0
        eta = el * (self.end_time - sim.t) / (sim.t - t0) if sim.t > t0 and el > 0 else math.inf
        eta_s = "--:--" if not math.isfinite(eta) else f"{int(eta // 60):d}:{int(eta % 60):02d}"
        rate_s = f"{rate:.1f} steps/s" if rate > 0 else "starting"
        if self.mode == "bar":
            width = 30
            filled = int(width * frac)
            line = (f"\r{self.label}[{'#' * filled}{'.' * (width - filled)}] t={sim.t:.4g}/{self.end_time:.4g}  "
                    f"{rate_s}  ETA {eta_s}\x1b[K")  # clear what a longer earlier line left
            self.stream.write(line + ("\n" if final else ""))
            self.stream.flush()
        elif self.mode == "log":
            self.stream.write(f"{self.label}t = {sim.t:.6g} / {self.end_time:.6g} ({100 * frac:.1f} %), step {sim.iteration}, "
                              f"dt = {sim.dt:.3g}, {rate_s}, ETA {eta_s}\n")
            self.stream.flush()


class Simulation:
    """Runs a scene. ``progress``: None (silent), "auto", "bar" or "log"."""

    def __init__(self, scene: Scene, device: str | None = "cpu", out_dir: str | None = None,
                 progress: str | None = None, capture: bool = True, overwrite: bool = False,
                 write_outputs: bool = True, resume: str | None = None):
        if not isinstance(scene, Scene):
            raise ConfigError(f"scene = {scene!r} is not allowed: a Scene")
        self.scene = scene
        self.device = resolve_device(device)
        self.write_outputs = write_outputs
        self.out_dir = None
        # the solvers loop with wp.capture_while: a CUDA graph needs conditional nodes (CUDA 12.4+ driver)
        self.capture = capture and (self.device.is_cpu or wp.is_conditional_graph_supported())
        if capture and not self.capture:
            log.warning("this CUDA driver has no conditional graph nodes: steps run without graph capture")
        # validate (and other drivers) show progress through RCFDEM_PROGRESS when the caller passes none
        self.progress_mode = progress or os.environ.get("RCFDEM_PROGRESS") or None
        check_memory(scene, self.device)
        self.stepper = build_stepper(scene, self.device)  # every check of the scene, before any output
        self._dt_bound = self._step_bound(scene)
        self.probes = None
        self.last_probes: dict = {}  # the latest sample of each probe (the steady-state stop may watch them)
        if scene.outputs.probes:  # checked against the grid before any output
            from .probes import ProbeSampler

            if getattr(self.stepper, "fluid", None) is None:
                raise ConfigError("outputs.probes need a fluid: this scene has none")
            self.probes = ProbeSampler(scene.outputs.probes, self.stepper.grid, self.device)
        self._resume_info = None
        if resume is not None:  # continue a run in its own folder
            self._resume_path = resume_checkpoint_path(resume)
            self._resume_info = ckpt.read_info(self._resume_path)
            self._check_resumable(self._resume_info)
            out_dir = out_dir or os.path.dirname(os.path.abspath(self._resume_path))
            overwrite = True
        if write_outputs and scene.outputs.writes_vtk and importlib.util.find_spec("pyvista") is None:
            raise ConfigError("the scene's outputs include VTK, which needs pyvista, and pyvista is not installed: "
                              "install it (python -m pip install pyvista) or run without VTK (rcfdem run --no-vtk, "
                              "Scene.without_vtk())")
        if write_outputs:
            self.out_dir = prepare_output_dir(out_dir or scene.outputs.directory, scene.name, overwrite)
        self.t = 0.0
        self.dt = 0.0
        self.dt_prev = 0.0
        self.iteration = 0
        self.callbacks: list[Callback] = []
        self.stop_requested: str | None = None
        self.interrupted: str | None = None  # the signal's name once SIGINT/SIGTERM arrived
        self.progress_label: str | None = None  # the progress lines' name of the run (None: the scene's)
        self.source: dict | None = None  # how the command line built the scene (stored in checkpoints)
        self._graphs: dict = {}  # captured steps by the stepper's graph_key
        self._wall0 = time.perf_counter()
        self._series = None
        self._vtk = None
        self._last_diag = None
        self.last_diagnostics: dict = {}
        self._records: dict[str, list] = {}
        hi = scene.outputs.health_interval
        # each check reads a few scalars and copies the state (the last good state): every 10 steps on the
        # CPU, 20 on CUDA (a read-back stalls the GPU's queue)
        self.health_interval = hi or (10 if self.device.is_cpu else 20)
        self._last_flush = time.perf_counter()

    @property
    def resume_time(self) -> float | None:
        """The time of the checkpoint this run resumes from (None: a run from the start)."""
        return None if self._resume_info is None else float(self._resume_info["time"])

    # -- callbacks --------------------------------------------------------------------------------
    def add_callback(self, name: str, fn: Callable[["Simulation"], None], schedule: Schedule) -> None:
        """Call ``fn(simulation)`` whenever ``schedule`` fires (after the step)."""
        self.callbacks.append(Callback(name, schedule, fn))

    def request_stop(self, reason: str) -> None:
        self.stop_requested = reason

    # -- writers ----------------------------------------------------------------------------------
    def _metadata(self) -> dict:
        return {"scene": json.dumps(self.scene.to_dict()), "device": str(self.device), "rcfdem_warp": __version__,
                "warp": wp.__version__}

    def drain_step_records(self) -> None:
        """Move the stepper's per-step records (if it keeps any) from the device into the time series."""
        drain = getattr(self.stepper, "drain_records", None)
        if drain is None:
            return
        records = drain()
        if not len(next(iter(records.values()), ())):
            return
        for key, values in records.items():
            self._records.setdefault(key, []).append(values)
        if self._series is not None:
            self._series.extend_steps(records)

    def step_records(self) -> dict:
        """The per-step records drained so far (coupled scenes: ``timeseries.h5`` group ``steps/``)."""
        return {k: np.concatenate(v) for k, v in self._records.items()}

    def write_vtk(self) -> None:
        if self._vtk is not None:
            self._vtk.write(self.t, self.stepper.snapshot())

    def record_diagnostics(self) -> None:
        row = {"time": self.t, "iteration": self.iteration, "dt": self.dt, "wall_time": time.perf_counter() - self._wall0}
        row.update(self.stepper.diagnostics())
        self.last_diagnostics = row
        if self._series is not None:
            self._series.append(row)
            if time.perf_counter() - self._last_flush > 30.0:  # a killed run keeps its time series
                self._series.flush()
                self._last_flush = time.perf_counter()
        self._check_steady(row)

    def _watched(self, row: dict) -> dict:
        """The quantities the steady-state stop watches, as flat arrays."""
        out = {}
        for what in self.scene.time.steady_watch:
            if what == "kinetic_energy" and row.get("kinetic_energy") is not None:
                out[what] = np.atleast_1d(float(row["kinetic_energy"]))
            elif what == "body_forces" and row.get("body_force") is not None:
                out[what] = np.concatenate([np.ravel(row["body_force"]), np.ravel(row.get("body_torque", []))])
            elif what == "probes" and self.last_probes:
                out[what] = np.concatenate([np.ravel(v) for p in self.last_probes.values() for v in p.values()])
        return out

    def _check_steady(self, row: dict) -> None:
        steady = self.scene.time.steady_tolerance
        now = self._watched(row)
        if steady is not None and now and self._last_diag is not None:
            t0, before = self._last_diag
            if self.t > t0 and before.keys() == now.keys():
                rates = {}
                for k in now:  # relative to the quantity's size; one that is zero is not yet steady
                    scale = float(np.max(np.abs(now[k])))
                    change = float(np.max(np.abs(now[k] - before[k])))
                    rates[k] = change / (self.t - t0) / scale if scale > 0 else math.inf
                row["relative_energy_rate"] = rates.get("kinetic_energy", max(rates.values()))
                if all(r < steady for r in rates.values()) and self.iteration > 2 * self.scene.time.dt_update_interval:
                    self.request_stop("steady")
        if now:
            self._last_diag = (self.t, now)

    def sample_probes(self, names=None) -> dict:
        """Sample the scene's probes now ({name: {field: values}}) and add them to the time series."""
        if self.probes is None:
            return {}
        values = self.probes.sample(self.stepper.fluid, names)
        if self._series is not None:
            for p in self.probes.probes:
                if p.name in values:
                    self._series.add_probe_row(p.name, p.points, {"time": self.t, "iteration": self.iteration,
                                                                  **values[p.name]})
        self.last_probes.update(values)
        return values

    # -- time step --------------------------------------------------------------------------------
    def _next_time_target(self) -> float:
        target = self.scene.time.end_time
        for cb in self.callbacks:
            if cb.schedule.kind == "time":
                target = min(target, cb.state.next_time)
        return target

    def _step_bound(self, scene) -> float | None:
        """The largest adaptive step: time.dt_max, and the step at which nu dt / h^2 reaches
        time.viscous_number (None: neither)."""
        ts = scene.time
        bounds = [] if ts.dt_max is None else [ts.dt_max]
        if ts.viscous_number is not None:
            fluid = getattr(self.stepper, "fluid", None)
            if fluid is None:
                raise ConfigError(f"time.viscous_number = {ts.viscous_number!r} needs a fluid: this scene has none")
            bounds.append(ts.viscous_number * fluid.grid.min_spacing ** 2 / fluid.nu)
        return min(bounds) if bounds else None

    def _choose_dt(self) -> float:
        ts = self.scene.time
        if ts.dt is not None:
            dt = ts.dt
        elif self.iteration == 0 or self.iteration % ts.dt_update_interval == 0:
            dt = self.stepper.stable_dt(ts.cfl)
            if not math.isfinite(dt) or dt <= 0:
                raise SimulationError(f"the adaptive time step is {dt} at t = {self.t:.6g}: the flow has diverged")
            if self.iteration == 0 and ts.dt_initial is not None:
                dt = ts.dt_initial
            if self.dt_prev > 0:
                dt = min(dt, ts.max_dt_growth * self._dt_nominal)
            if self._dt_bound is not None:
                dt = min(dt, self._dt_bound)
            self._dt_nominal = dt
        else:
            dt = self._dt_nominal
        # Land exactly on output times and on the end time, spreading the shortening over the last
        # LANDING_STEPS steps: one abruptly shortened step (dt/2, say) perturbs the incremental pressure
        # and the IBM forces (a 6 % spike of cd was measured at the end of a steady cylinder run).
        remaining = self._next_time_target() - self.t
        if remaining < LANDING_STEPS * dt:
            dt = remaining / max(1, math.ceil(remaining / dt - 1e-9))
        return dt

    # -- the loop -------------------------------------------------------------------------------------
    def _advance(self) -> None:
        self.stepper.prepare(self.t, self.dt, self.dt_prev)
        key = getattr(self.stepper, "graph_key", None)  # the launch sequence can follow dt (FluidSolver.graph_key)
        graph = self._graphs.get(key)
        if graph is not None:
            wp.capture_launch(graph)
        else:
            self.stepper.step()
            if self.capture and self.stepper.capturable and self.iteration >= 1:
                # recording does not execute (CUDA graphs and the CPU's APIC alike): this step ran above
                with wp.ScopedCapture(device=self.device) as cap:
                    self.stepper.step()
                self._graphs[key] = cap.graph
        self.t += self.dt
        self.dt_prev = self.dt
        self.iteration += 1

    def _fail(self, message: str) -> None:
        """Restore and write the last good state, then raise."""
        self.stepper.restore_state()
        self.t, self.iteration = self._good_time
        if self.write_outputs:
            write_state(os.path.join(self.out_dir, "last_good_state.h5"), self.stepper.state_arrays(),
                        {**self._metadata(), "time": self.t, "iteration": self.iteration})
            try:
                self.write_vtk()
            except Exception as exc:  # pragma: no cover - the HDF5 state is the record
                log.warning("could not write VTK of the last good state: %s", exc)
            if self._series is not None:
                self._series.flush()
        text = (f"{message} (at t = {self._fail_time:.6g}, step {self._fail_iteration}); the last good "
                f"state (t = {self.t:.6g}) was written to {self.out_dir or '(no output)'}")
        self._write_summary(RunSummary(status="failed", message=text, time=self.t, iterations=self.iteration,
                                       wall_time=time.perf_counter() - self._wall0, output_dir=self.out_dir,
                                       device=str(self.device), final=self.last_diagnostics))
        raise SimulationError(text)

    def _write_summary(self, summary: "RunSummary") -> None:
        if not self.write_outputs:
            return
        info = summary.to_dict()
        info.update(scene=self.scene.to_dict(), rcfdem_warp=__version__, warp=wp.__version__,
                    cells=(self.stepper.grid.cells if hasattr(self.stepper, "grid") else 0))
        write_text(os.path.join(self.out_dir, "summary.json"), json.dumps(info, indent=2, default=str))

    # -- divergence guard ------------------------------------------------------------------------
    def _start_guard(self) -> None:
        """The velocity scale and the stable step at the start; a fixed dt above it warns and has the
        state checked after every step, so the run stops before the field blows up."""
        fluid = getattr(self.stepper, "fluid", None)
        self._u_scale = self._stable_start = None
        if fluid is None:
            return
        scales = [fluid.stats()["max_speed"], float(getattr(self.stepper, "u_ref", 0.0) or 0.0)]
        if hasattr(self.stepper, "reference_speed"):
            scales.append(float(self.stepper.reference_speed()))
        self._u_scale = max(scales) if max(scales) > 0 else None
        self._stable_start = self.stepper.stable_dt(0.5)
        dt = self.scene.time.dt
        if dt is not None and math.isfinite(self._stable_start) and dt > 2.0 * self._stable_start:
            log.warning("time.dt = %.4g is above the stable step (about %.4g at CFL 1 from the velocity scale %.4g): "
                        "the run may diverge; its state is checked after every step", dt, 2.0 * self._stable_start,
                        self._u_scale or 0.0)
            self.health_interval = 1

    def _guard(self) -> list[str]:
        """Called right after ``stepper.health()``, whose fluid check left the field's reductions in
        ``fluid.last_stats``: no second read-back."""
        fluid = getattr(self.stepper, "fluid", None)
        if fluid is None:
            return []
        st = fluid.last_stats or fluid.stats()
        cfl, fixed = st["cfl_rate"] * self.dt, self.scene.time.dt is not None
        advice = (f"time.dt is fixed at {self.dt:.4g}: a stable step is about {self._stable_start:.4g} (CFL 0.5 at "
                  "the start)" if fixed else "reduce time.cfl or time.max_dt_growth")
        if cfl > CFL_LIMIT:
            return [f"the run is diverging: the CFL number reached {cfl:.3g} (limit {CFL_LIMIT:g}); {advice}"]
        if self._u_scale is not None and st["max_speed"] > SPEED_LIMIT * self._u_scale:
            return [f"the run is diverging: the largest speed {st['max_speed']:.4g} is over {SPEED_LIMIT:g} times the "
                    f"scene's velocity scale {self._u_scale:.4g}; {advice}"]
        return []

    # -- checkpoints ------------------------------------------------------------------------------
    def _scene_key(self) -> str:
        """The scene as a checkpoint compares it: the end time and the output folder may change."""
        d = self.scene.to_dict()
        d.get("time", {}).pop("end_time", None)
        d.get("outputs", {}).pop("directory", None)
        return json.dumps(d, sort_keys=True, default=str)

    def _check_resumable(self, info: dict) -> None:
        if info.get("rcfdem_warp") != __version__:
            raise ConfigError(f"resume: the checkpoint was written by rcfdem_warp {info.get('rcfdem_warp')}, this is "
                              f"{__version__}; resume with that version")
        if info.get("scene") != self._scene_key():
            raise ConfigError("resume: the checkpoint was written for another scene (only end_time and the output "
                              "directory may change between a run and its resumption)")
        if info["time"] >= self.scene.time.end_time * (1 - 1e-12):
            raise ConfigError(f"resume: the checkpoint is at t = {info['time']:.6g}, not before end_time = "
                              f"{self.scene.time.end_time:g}; raise --end-time to go on")

    def _check(self) -> None:
        """The health check and the divergence guard; a problem stops the run with the last good state."""
        problems = self.stepper.health() or self._guard()
        self.drain_step_records()
        if problems:
            self._fail_time, self._fail_iteration = self.t, self.iteration
            self._fail("; ".join(problems))

    def write_checkpoint(self, checked: bool = False) -> str | None:
        """Write ``checkpoint.h5`` (atomically) with everything the next step reads. The state is
        checked first (unless the caller just did), so a checkpoint always holds a good state."""
        if not self.write_outputs:
            return None
        if not checked:
            self._check()
        self.drain_step_records()
        self._series.flush()
        self._last_flush = time.perf_counter()
        info = {"scene": self._scene_key(), "rcfdem_warp": __version__, "time": self.t, "iteration": self.iteration,
                "dt": self.dt, "dt_prev": self.dt_prev, "dt_nominal": self._dt_nominal,
                "good_time": list(self._good_time),
                "last_diag": ([self._last_diag[0], {k: v.tolist() for k, v in self._last_diag[1].items()}]
                              if self._last_diag else None),
                "schedules": {cb.name: cb.state.next_time for cb in self.callbacks},
                "series_rows": self._series.count, "vtk_entries": self._vtk.entries, "vtk_count": self._vtk.count,
                "probe_rows": {k: len(e["rows"].get("time", [])) for k, e in self._series.probes.items()},
                "source": self.source}
        path = os.path.join(self.out_dir, "checkpoint.h5")
        ckpt.write(path, self.stepper, info)
        return path

    def _resume(self) -> None:
        """Restore the stepper, the clock, the schedules and the outputs written up to the checkpoint."""
        info = self._resume_info
        self.stepper.save_state()  # allocates the last-good-state copies the checkpoint holds
        ckpt.restore(self._resume_path, self.stepper)
        self.t, self.iteration, self.dt, self.dt_prev = info["time"], info["iteration"], info["dt"], info["dt_prev"]
        self._dt_nominal = info["dt_nominal"]
        self._good_time = tuple(info["good_time"])
        ld = info["last_diag"]
        self._last_diag = (ld[0], {k: np.asarray(v, dtype=float) for k, v in ld[1].items()}) if ld else None
        for cb in self.callbacks:
            if cb.name in info["schedules"]:
                cb.state.next_time = info["schedules"][cb.name]
        if self.write_outputs:
            self._series.load(info["series_rows"], self.iteration, info.get("probe_rows"))
            for key, values in self._series.steps.items():
                self._records[key] = list(values)
            self._vtk.entries = [tuple(e) for e in info["vtk_entries"]]
            self._vtk.count = info["vtk_count"]

    def _catch_signals(self):
        """SIGINT/SIGTERM end the run after the current step, with every output written (a second
        signal stops at once). Only the main thread may install handlers; elsewhere nothing changes."""
        if threading.current_thread() is not threading.main_thread():
            return {}

        def handler(signum, frame):
            if self.interrupted:
                raise KeyboardInterrupt
            self.interrupted = signal.Signals(signum).name
            self.stop_requested = f"interrupted by {self.interrupted}"

        return {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}

    def run(self, whole: bool = False) -> RunSummary:
        """Run to the end time (or a stop). ``whole``: the caller needs the whole run (a validation case),
        so a signal that ends it early raises :class:`~rcfdem_warp.errors.Interrupted` once the outputs
        are written, instead of returning a partial run's summary."""
        previous = self._catch_signals()
        try:
            summary = self._run()
        finally:
            for sig, h in previous.items():
                signal.signal(sig, h)
        if whole and summary.status == "interrupted":
            raise Interrupted(f"{self.scene.name}: {summary.message} at t = {summary.time:.6g} of "
                              f"{self.scene.time.end_time:.6g}", self.interrupted or "SIGINT")
        return summary

    def _run(self) -> RunSummary:
        phases = self.run_phases()
        while True:
            try:
                next(phases)
            except StopIteration as done:
                return done.value

    def run_phases(self):
        """The run as a generator (``run`` drives it to the end): it yields ``"dt"`` before choosing each
        step's size, ``"launch"`` before the step's launches and ``"checks"`` before the health check and
        the callbacks, and returns the :class:`RunSummary`. Host reads happen only in the ``dt`` and
        ``checks`` phases, so a driver that steps several runs in turn, each phase for all of them
        before the next (``sweep`` with one CUDA stream per case), has every case's step queued before
        any read waits on the device. Signals are the driver's to catch."""
        scene = self.scene
        wall0 = self._wall0 = time.perf_counter()
        out = scene.outputs
        if self.write_outputs:
            self._series = TimeSeriesWriter(os.path.join(self.out_dir, "timeseries.h5"), self._metadata())
            self._vtk = VTKSeries(self.out_dir)
            if out.vtk is not None:
                self.add_callback("vtk", lambda s: s.write_vtk(), out.vtk)
        if out.diagnostics is not None:
            self.add_callback("diagnostics", lambda s: s.record_diagnostics(), out.diagnostics)
        for probe in out.probes if self.probes is not None else ():
            self.add_callback(f"probe:{probe.name}", lambda s, n=probe.name: s.sample_probes([n]), probe.every)
        for cb in self.callbacks:
            cb.state = ScheduleState(cb.schedule, self.t, 0.0)
        progress = (Progress(scene.time.end_time, mode=self.progress_mode, label=self.progress_label or scene.name)
                    if self.progress_mode else None)
        if out.checkpoint is not None and self.write_outputs:
            self.add_callback("checkpoint", lambda s: s.write_checkpoint(), out.checkpoint)
            self.callbacks[-1].state = ScheduleState(out.checkpoint, self.t, 0.0)
        self._dt_nominal = 0.0
        self._start_guard()
        if self._resume_info is not None:
            self._resume()
        else:
            if self.write_outputs and out.vtk_initial:
                self.write_vtk()
            self.record_diagnostics()
            self.sample_probes()
            self.stepper.save_state()
            self._good_time = (self.t, self.iteration)
        status, message = "completed", f"reached end time {scene.time.end_time:g}"
        end = scene.time.end_time
        while self.t < end * (1 - 1e-12):
            yield "dt"
            self.dt = self._choose_dt()
            yield "launch"
            self._advance()
            yield "checks"
            wall = time.perf_counter() - wall0
            if self.iteration % self.health_interval == 0 or self.t >= end * (1 - 1e-12):
                self._check()
                self.stepper.save_state()
                self._good_time = (self.t, self.iteration)
            for cb in self.callbacks:
                if cb.state.due(self.iteration, self.t, wall):
                    cb.fn(self)
            if progress is not None:
                progress.update(self)
            if self.stop_requested:
                status = ("interrupted" if self.interrupted else
                          "steady" if self.stop_requested == "steady" else "stopped")
                message = ("steady state reached" if status == "steady" else self.stop_requested if self.interrupted
                           else f"stopped: {self.stop_requested}")
                break
        wp.synchronize_device(self.device)
        self._check()
        # the end (or the interrupt): a run can always be resumed from here. Written before the final
        # row and frame, which a resumed run drops (a run in one go has neither at this step).
        self.write_checkpoint(checked=True)
        self.record_diagnostics()
        if self.write_outputs and out.vtk_final:
            last = self._vtk.entries[-1][0] if self._vtk.entries else None
            if last is None or abs(last - self.t) > 1e-12 * max(1.0, self.t):
                self.write_vtk()
        if progress is not None:
            progress.update(self, final=True)
        wall = time.perf_counter() - wall0
        summary = RunSummary(status=status, message=message, time=self.t, iterations=self.iteration, wall_time=wall,
                             output_dir=self.out_dir, device=str(self.device), final=self.last_diagnostics)
        if self.write_outputs:
            self._series.flush()
        self._write_summary(summary)
        return summary
