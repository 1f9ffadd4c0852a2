"""Built-in scenes, by name: ``make_builtin(name, **params)``; ``BUILTIN_SCENES`` lists them."""

from __future__ import annotations

import importlib
import inspect
import math

from ..errors import ConfigError, show

# name -> (module, factory, one-line description)
BUILTIN_SCENES: dict[str, tuple[str, str, str]] = {
    "cavity": ("rcfdem_warp.scenes.fluid", "lid_driven_cavity", "lid-driven cavity (Ghia et al. 1982), Re 100 by default"),
    "taylor-green": ("rcfdem_warp.scenes.fluid", "taylor_green", "decaying Taylor-Green vortex, periodic box"),
    "poiseuille": ("rcfdem_warp.scenes.fluid", "poiseuille", "pressure-driven channel flow between no-slip walls"),
    "couette": ("rcfdem_warp.scenes.fluid", "couette", "shear flow between a fixed and a moving wall"),
}

DEFAULT_SCENE = "cavity"


def register(name: str, module: str, factory: str, description: str) -> None:
    """Register a built-in scene (used by the IBM and DEM modules)."""
    BUILTIN_SCENES[name] = (module, factory, description)


def _load_plugins() -> None:
    # the scene modules register themselves on import (they import this module, hence not at the top)
    for mod in ("rcfdem_warp.scenes.cylinder", "rcfdem_warp.scenes.dry_pour", "rcfdem_warp.scenes.coupled",
                "rcfdem_warp.scenes.suspension", "rcfdem_warp.scenes.unresolved"):
        importlib.import_module(mod)


def make_builtin(name: str, **params):
    _load_plugins()
    if name not in BUILTIN_SCENES:
        raise ConfigError(f"scene {name!r} is not a built-in scene or a scene file: built-in scenes are "
                          f"{sorted(BUILTIN_SCENES)}; files end in .toml or .py")
    module, factory, _ = BUILTIN_SCENES[name]
    fn = getattr(importlib.import_module(module), factory)
    params = check_params(name, fn, params)
    try:
        return fn(**params)
    except TypeError as exc:
        raise ConfigError(f"scene {name!r}: {exc}") from None
    except ArithmeticError as exc:  # a value the factory's own checks missed
        raise ConfigError(f"scene {name!r} with {params_text(params)}: the parameters do not make a scene "
                          f"({type(exc).__name__}: {exc})") from None


def scene_parameters(fn) -> dict[str, inspect.Parameter]:
    """The named parameters of a scene factory (those ``-p`` may set)."""
    return {k: p for k, p in inspect.signature(fn).parameters.items()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def params_text(params: dict) -> str:
    return ", ".join(f"{k}={show(v)}" for k, v in params.items())


def _expected(p: inspect.Parameter) -> set[str]:
    """The value kinds a parameter takes, from its annotation (a string: ``from __future__ import annotations``)."""
    ann = p.annotation if isinstance(p.annotation, str) else getattr(p.annotation, "__name__", "")
    kinds = {k for k in ("bool", "int", "float", "str", "None") if k in ann.replace("NoneType", "None")}
    if not kinds and p.default is not inspect.Parameter.empty and p.default is not None:
        kinds = {type(p.default).__name__}
    return kinds


def check_params(name: str, fn, params: dict) -> dict:
    """Each ``-p`` value checked against the factory's signature: unknown names list the scene's
    parameters with their defaults; a number where a number is due, true/false for a switch."""
    accepted = scene_parameters(fn)
    forwards = any(p.kind is p.VAR_KEYWORD for p in inspect.signature(fn).parameters.values())
    out = {}
    for key, value in params.items():
        if key not in accepted and forwards:  # passed on to another factory, which checks it
            out[key] = value
            continue
        if key not in accepted:
            listing = ", ".join(f"{k}={show(p.default)}" if p.default is not inspect.Parameter.empty else k
                                for k, p in accepted.items())
            raise ConfigError(f"scene {name!r} has no parameter {key!r}; its parameters (with defaults): {listing}")
        kinds = _expected(accepted[key])
        if value is None or (isinstance(value, str) and value.lower() == "none"):
            if "None" not in kinds and kinds:
                raise ConfigError(f"{key} = {show(value)} is not allowed for scene {name!r}: a value is needed")
            value = None
        elif "bool" in kinds and not (kinds & {"int", "float", "str"}):
            if not isinstance(value, bool):
                raise ConfigError(f"{key} = {show(value)} is not allowed for scene {name!r}: true or false")
        elif "float" in kinds:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                if not ("str" in kinds and isinstance(value, str)):
                    raise ConfigError(f"{key} = {show(value)} is not allowed for scene {name!r}: a finite number")
        elif "int" in kinds:
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            if isinstance(value, bool) or not isinstance(value, int):
                if not ("str" in kinds and isinstance(value, str)):
                    raise ConfigError(f"{key} = {show(value)} is not allowed for scene {name!r}: an integer")
        elif kinds == {"str"} and not isinstance(value, str):
            value = str(value)
        out[key] = value
    return out


TYPICAL_COST: dict[str, str] = {
    "cavity": "~5 s on a CPU core (64 x 64 to t = 15)",
    "taylor-green": "~2 s on a CPU core",
    "poiseuille": "~2 s on a CPU core",
    "couette": "~2 s on a CPU core",
    "cylinder": "~26 min on a CPU core (D/40, t = 120), -p resolution=20: ~3.7 min; ~60 s on an H100 (D/40, t = 110, "
                "before the exact pressure)",
    "cylinder-towed": "~2.7 min on a CPU core (D/20, t = 20)",
    "cylinder-oscillating": "~40 s on a CPU core (D/20, 4 periods)",
    "dry-pour": "~26 s on a CPU core (300 bodies, t = 1.5)",
    "sedimentation": "~45 s on a CPU core (D/24, t = 1); -p resolution=12: ~8 s; -p coupling=unresolved: ~2 s",
    "dkt": "~4 min on a CPU core (D/25.6, t = 4); -p resolution=12.8: ~40 s; -p coupling=unresolved: ~12 s",
    "viv": "~42 min on a CPU core (D/40, t = 160; to t = 150: 39.5 min); -p resolution=20: ~7 min",
    "sedimentation-64": "-p cells=120: ~4 min on a CPU core (t = 15); the default 480 x 480 is a GPU job; "
                        "-p coupling=unresolved (144 x 144): ~75 s",
    "unresolved-particle": "~3 s on a CPU core",
    "hindered-settling": "~5 s on a CPU core (0.1 solid fraction, t = 1); -p solid_fraction=0.3: ~10 s",
}
"""Wall time of each built-in scene with its defaults, measured on the 2-core development machine (one
core per run, `rcfdem run NAME`, compilation included; docs/benchmarks.md, docs/validation.md)."""


def describe_builtin(name: str) -> tuple[str, str, str]:
    """(description, parameters with their defaults, typical cost) of a built-in scene."""
    _load_plugins()
    module, factory, description = BUILTIN_SCENES[name]
    fn = getattr(importlib.import_module(module), factory)
    params = ", ".join(f"{k}={show(p.default)}" if p.default is not inspect.Parameter.empty else k
                       for k, p in scene_parameters(fn).items())
    return description, params, TYPICAL_COST.get(name, "")


def list_builtin() -> dict[str, str]:
    _load_plugins()
    return {k: v[2] for k, v in sorted(BUILTIN_SCENES.items())}
