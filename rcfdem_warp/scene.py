"""The declarative scene: everything a run needs, validated, serialisable, buildable from TOML.

A scene with a ``grid`` has a fluid; a scene without one is a dry (DEM-only) scene. See
``docs/scenes.md`` for the TOML format; ``scene_from_dict`` rejects unknown keys.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from .boundary import Boundaries, boundaries_from_dict
from .errors import ConfigError, require
from .fluid import FluidProperties, FluidSettings
from .grid import GridSpec, axis_from_dict
from .linsolve import SolverSettings
from .schedule import Schedule, schedule_from
from .tables import check_keys, dataclass_from

PRECISIONS = ("float32", "float64")

if TYPE_CHECKING:  # the settings' own modules import this one: types only, no import at run time
    from .bodies import Body
    from .coupling.settings import CouplingSettings
    from .dem.config import DEMSettings
    from .ibm.settings import IBMSettings


STEADY_WATCH = ("kinetic_energy", "body_forces", "probes")


@dataclass(frozen=True, kw_only=True)
class TimeSettings:
    """Time stepping of a run."""

    end_time: float
    """Simulation time at which the run stops [s]."""
    dt: float | None = None
    """Fixed time step [s]; None chooses dt adaptively from the CFL number."""
    cfl: float = 0.5
    """Target CFL number of the adaptive step (0 < cfl <= 1)."""
    dt_max: float | None = None
    """Upper bound of the adaptive step [s]."""
    viscous_number: float | None = None
    """Upper bound of nu dt / h^2 for the adaptive step (h the smallest cell width): an immersed body's drag
    has an error of first order in this number (Stokes flow: -2.6 % at 0.69, -0.6 % at 0.23; docs/ibm.md),
    which the CFL step does not bound where the flow is slow. None: no bound."""
    dt_initial: float | None = None
    """First step when the fluid starts at rest [s] (default: from the boundary speeds)."""
    dt_update_interval: int = 10
    """Steps between updates of the adaptive dt (each update reads a few scalars from the device)."""
    max_dt_growth: float = 1.2
    """Largest ratio between consecutive adaptive steps."""
    steady_tolerance: float | None = None
    """Stop early when the relative rate of change of each watched quantity falls below this [1/s]."""
    steady_watch: tuple[str, ...] = ("kinetic_energy",)
    """What must be steady: ``kinetic_energy``, ``body_forces`` (every body's force and torque),
    ``probes`` (every probe value); each at a relative rate below ``steady_tolerance``."""

    def __post_init__(self):
        require(isinstance(self.end_time, (int, float)) and math.isfinite(self.end_time) and self.end_time > 0,
                "time.end_time", self.end_time, "a positive simulation time in s")
        if self.dt is not None:
            require(math.isfinite(self.dt) and self.dt > 0, "time.dt", self.dt, "a positive time step in s, or None")
        require(0 < self.cfl <= 1.0, "time.cfl", self.cfl, "a CFL number in (0, 1]")
        for name in ("dt_max", "dt_initial", "steady_tolerance", "viscous_number"):
            val = getattr(self, name)
            if val is not None:
                require(math.isfinite(val) and val > 0, f"time.{name}", val, "a positive number or None")
        require(self.dt is None or self.viscous_number is None, "time.viscous_number", self.viscous_number,
                "None with a fixed time.dt (it bounds the adaptive step)")
        require(isinstance(self.dt_update_interval, int) and self.dt_update_interval >= 1, "time.dt_update_interval",
                self.dt_update_interval, "a positive integer")
        require(1.0 < self.max_dt_growth <= 2.0, "time.max_dt_growth", self.max_dt_growth, "a ratio in (1, 2]")
        watch = self.steady_watch
        require(isinstance(watch, (list, tuple)) and len(watch) >= 1 and all(w in STEADY_WATCH for w in watch),
                "time.steady_watch", watch, f"a non-empty list of {STEADY_WATCH}")
        object.__setattr__(self, "steady_watch", tuple(watch))


@dataclass(frozen=True, kw_only=True)
class OutputSettings:
    """What a run writes, and when."""

    directory: str | None = None
    """Output directory (default: runs/<scene name>, numbered if it already holds a run)."""
    vtk: Schedule | None = None
    """When to write VTK fields/bodies (None: only at the start and the end)."""
    diagnostics: Schedule | None = field(default_factory=lambda: Schedule.every_iterations(10))
    """When to record a row of scalar diagnostics in timeseries.h5."""
    vtk_initial: bool = True
    """Write VTK at t = 0."""
    vtk_final: bool = True
    """Write VTK at the end of the run."""
    health_interval: int | None = None
    """Steps between NaN/solver checks (default: 10 on the CPU, 20 on CUDA)."""
    probes: tuple = ()
    """Point probes (:class:`rcfdem_warp.probes.Probe`), TOML ``[[outputs.probes]]``."""
    checkpoint: Schedule | None = None
    """When to write ``checkpoint.h5`` (``{time|iteration|wall = ...}``); one is also written at the end
    and on SIGINT/SIGTERM. ``rcfdem run --resume RUN_DIR`` continues from it."""

    def __post_init__(self):
        for name in ("vtk", "diagnostics", "checkpoint"):
            val = getattr(self, name)
            if val is not None and not isinstance(val, Schedule):
                object.__setattr__(self, name, schedule_from(val, f"outputs.{name}"))
        if self.health_interval is not None:
            require(isinstance(self.health_interval, int) and self.health_interval >= 1, "outputs.health_interval",
                    self.health_interval, "a positive integer or None")

    @property
    def writes_vtk(self) -> bool:
        return self.vtk is not None or self.vtk_initial or self.vtk_final


@dataclass(frozen=True, kw_only=True)
class Scene:
    """A complete, validated description of a run."""

    name: str = "scene"
    """Name of the scene (used for the default output directory)."""
    grid: GridSpec | None = None
    """Fluid grid; None for a dry (DEM-only) scene."""
    fluid: FluidProperties | None = None
    """Fluid properties (required with a grid)."""
    boundaries: Boundaries | None = None
    """Boundary conditions of the fluid domain (required with a grid)."""
    gravity: tuple[float, float] = (0.0, 0.0)
    """Gravitational acceleration [m/s^2] acting on the bodies (and on the fluid if fluid_gravity)."""
    fluid_gravity: bool = False
    """Apply gravity to the fluid too (False: it would only add a hydrostatic pressure)."""
    body_force: tuple[float, float] = (0.0, 0.0)
    """Extra body force per unit mass on the fluid [m/s^2] (e.g. a pressure gradient driving a channel)."""
    numerics: FluidSettings = field(default_factory=FluidSettings)
    """Fluid discretisation and solvers."""
    time: TimeSettings = field(default_factory=lambda: TimeSettings(end_time=1.0))
    """Time stepping."""
    precision: str = "float32"
    """float32 (default) or float64 for the fluid fields."""
    bodies: tuple[Body, ...] = ()
    """Rigid bodies (see rcfdem_warp.dem / rcfdem_warp.ibm)."""
    ibm: IBMSettings | None = None
    """Immersed-boundary settings (rcfdem_warp.ibm.IBMSettings) or None for defaults."""
    dem: DEMSettings | None = None
    """DEM settings (rcfdem_warp.dem) or None for defaults."""
    coupling: CouplingSettings | None = None
    """Fluid-solid coupling settings (rcfdem_warp.coupling.CouplingSettings) or None for defaults
    (used when a body is free or mounted)."""
    outputs: OutputSettings = field(default_factory=OutputSettings)
    """Outputs."""
    initial_velocity: Callable | tuple[float, float] | None = None
    """Initial fluid velocity: (u, v) constant, or function(x, y) -> (u, v) arrays; None: at rest."""
    metadata: dict = field(default_factory=dict)
    """Free-form information stored with the outputs (reference values, the case's parameters)."""

    def __post_init__(self):
        require(isinstance(self.name, str) and self.name.strip() != "" and "/" not in self.name, "name", self.name,
                "a non-empty name without '/'")
        require(self.precision in PRECISIONS, "precision", self.precision, f"one of {PRECISIONS}")
        for name in ("gravity", "body_force"):
            val = tuple(float(x) for x in getattr(self, name))
            require(len(val) == 2 and all(math.isfinite(x) for x in val), name, getattr(self, name),
                    "two finite numbers (x, y) in m/s^2")
            object.__setattr__(self, name, val)
        if self.grid is not None:
            if not isinstance(self.grid, GridSpec):
                raise ConfigError(f"grid = {self.grid!r} is not allowed: a GridSpec")
            if self.fluid is None:
                raise ConfigError("fluid = None is not allowed with a grid: give FluidProperties(density=..., viscosity=...)")
            if self.boundaries is None:
                raise ConfigError("boundaries = None is not allowed with a grid: give Boundaries(left=..., right=..., ...)")
        elif not self.bodies:
            raise ConfigError("grid = None and bodies = () is not allowed: a scene needs a fluid grid, bodies, or both")
        if not isinstance(self.numerics, FluidSettings):
            raise ConfigError(f"numerics = {self.numerics!r} is not allowed: a FluidSettings")
        if not isinstance(self.time, TimeSettings):
            raise ConfigError(f"time = {self.time!r} is not allowed: a TimeSettings")
        if not isinstance(self.outputs, OutputSettings):
            raise ConfigError(f"outputs = {self.outputs!r} is not allowed: an OutputSettings")
        object.__setattr__(self, "bodies", tuple(self.bodies))
        if isinstance(self.coupling, str):  # coupling = "resolved" | "unresolved": the method with defaults
            from .coupling.settings import CouplingSettings

            object.__setattr__(self, "coupling", CouplingSettings(method=self.coupling))
        iv = self.initial_velocity
        if iv is not None and not callable(iv):
            iv = tuple(float(x) for x in iv)
            require(len(iv) == 2 and all(math.isfinite(x) for x in iv), "initial_velocity", self.initial_velocity,
                    "None, (u, v), or a function(x, y) -> (u, v)")
            object.__setattr__(self, "initial_velocity", iv)

    @property
    def has_fluid(self) -> bool:
        return self.grid is not None

    @property
    def dtype(self):
        import warp as wp

        return wp.float32 if self.precision == "float32" else wp.float64

    def with_changes(self, **changes) -> "Scene":
        return replace(self, **changes)

    def without_vtk(self) -> "Scene":
        """The scene with no VTK output (``rcfdem run --no-vtk``): the time series and checkpoints only."""
        return replace(self, outputs=replace(self.outputs, vtk=None, vtk_initial=False, vtk_final=False))

    def to_dict(self) -> dict:
        """JSON-serialisable description (functions by name)."""
        return {f.name: _to_jsonable(getattr(self, f.name)) for f in fields(self)}


def _to_jsonable(obj):
    from enum import Enum

    if obj is None or isinstance(obj, (bool, int, str)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else str(obj)
    if isinstance(obj, Enum):
        return obj.value
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.integer, np.floating)):
        return obj.item()
    if isinstance(obj, dict):
        return {str(k): _to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_jsonable(v) for v in obj]
    if callable(obj) and not hasattr(obj, "__dataclass_fields__"):
        return f"<function {getattr(obj, '__name__', repr(obj))}>"
    if hasattr(obj, "to_dict") and not isinstance(obj, Scene):
        return _to_jsonable(obj.to_dict())
    if hasattr(obj, "__dataclass_fields__"):
        d = {"type": type(obj).__name__}
        for f in fields(obj):
            d[f.name] = _to_jsonable(getattr(obj, f.name))
        return d
    return repr(obj)


# ------------------------------------------------------------------------------------------------
# TOML / dict scenes


SETTINGS_PARSERS: dict[str, Callable[[dict, str], Any]] = {}
"""Parsers of the [ibm] and [dem] tables (registered by those modules)."""


def _load_plugins() -> None:
    """Import the modules that register body and settings parsers (if present)."""
    import importlib

    for mod in ("rcfdem_warp.ibm.config", "rcfdem_warp.dem.config", "rcfdem_warp.coupling"):
        importlib.import_module(mod)


def scene_from_dict(d: dict, name: str | None = None) -> Scene:
    """Build a Scene from a TOML/JSON-like dict; unknown keys are errors."""
    _load_plugins()
    top = {"name", "grid", "fluid", "boundaries", "gravity", "fluid_gravity", "body_force", "numerics", "time",
           "precision", "bodies", "ibm", "dem", "coupling", "outputs", "initial_velocity", "metadata"}
    check_keys(d, top, "scene")
    kw: dict[str, Any] = {}
    if name is not None:
        kw["name"] = name
    if "name" in d:
        kw["name"] = d["name"]
    if "grid" in d:
        check_keys(d["grid"], {"x", "y"}, "grid")
        if "x" not in d["grid"] or "y" not in d["grid"]:
            raise ConfigError("grid needs both [grid.x] and [grid.y] tables")
        kw["grid"] = GridSpec(x=axis_from_dict(d["grid"]["x"]), y=axis_from_dict(d["grid"]["y"]))
    if "fluid" in d:
        kw["fluid"] = dataclass_from(FluidProperties, d["fluid"], "fluid")
    if "boundaries" in d:
        kw["boundaries"] = boundaries_from_dict(d["boundaries"])
    for k in ("gravity", "body_force", "fluid_gravity", "precision", "metadata", "initial_velocity"):
        if k in d:
            kw[k] = d[k]
    if "numerics" in d:
        num = dict(d["numerics"])
        pressure = num.pop("pressure", None)
        ns = dataclass_from(FluidSettings, num, "numerics")
        if pressure is not None:
            ns = replace(ns, pressure=dataclass_from(SolverSettings, pressure, "numerics.pressure"))
        kw["numerics"] = ns
    if "time" in d:
        kw["time"] = dataclass_from(TimeSettings, d["time"], "time")
    else:
        raise ConfigError("a scene file needs a [time] table with end_time")
    if "outputs" in d:
        from .probes import probe_from_dict

        kw["outputs"] = dataclass_from(OutputSettings, d["outputs"], "outputs", convert={"probes": lambda lst: tuple(
            probe_from_dict(t, f"outputs.probes[{k}]") for k, t in enumerate(lst))})
    if "bodies" in d:
        from .bodies import BODY_TYPES, body_from_dict

        bodies = []
        for k, b in enumerate(d["bodies"]):
            where = f"bodies[{k}]"
            if not isinstance(b, dict) or "type" not in b:
                raise ConfigError(f"{where} needs a 'type' key: one of {list(BODY_TYPES)}")
            bodies.append(body_from_dict(b, where))
        kw["bodies"] = tuple(bodies)
    for k in ("ibm", "dem", "coupling"):
        if k in d:
            parser = SETTINGS_PARSERS.get(k)
            if parser is None:
                raise ConfigError(f"[{k}] settings are not available in this version")
            kw[k] = parser(d[k], k)
    return Scene(**kw)


def load_scene_file(path: str) -> Scene:
    """A scene from a .toml file, or from a .py file defining ``scene`` or ``make_scene()``."""
    import os

    if os.path.isdir(path):
        raise ConfigError(f"scene file {path!r} is a directory: give a .toml or .py scene file, or a built-in "
                          "scene name (rcfdem list)")
    if not os.path.isfile(path):
        raise ConfigError(f"scene file {path!r} does not exist")
    stem = os.path.splitext(os.path.basename(path))[0]
    if path.endswith(".toml"):
        try:
            import tomllib
        except ModuleNotFoundError:  # Python 3.10
            import tomli as tomllib
        with open(path, "rb") as f:
            try:
                d = tomllib.load(f)
            except tomllib.TOMLDecodeError as exc:
                raise ConfigError(f"scene file {path!r} is not valid TOML: {exc}") from None
        return scene_from_dict(d, name=d.get("name", stem))
    if path.endswith(".py"):
        import importlib.util

        spec = importlib.util.spec_from_file_location(f"rcfdem_scene_{stem}", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        if hasattr(mod, "make_scene"):
            sc = mod.make_scene()
        elif hasattr(mod, "scene"):
            sc = mod.scene
        else:
            raise ConfigError(f"scene file {path!r} defines neither 'scene' nor 'make_scene()'")
        if not isinstance(sc, Scene):
            raise ConfigError(f"scene file {path!r}: 'scene' is a {type(sc).__name__}, not a Scene")
        return sc
    raise ConfigError(f"scene file {path!r} is not allowed: a .toml or .py file")
