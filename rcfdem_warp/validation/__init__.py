"""Validation cases: ``run_case(name, ...)`` returns a Report; ``CASES`` lists them."""

from __future__ import annotations

import importlib
import time

from ..errors import ConfigError

# name -> (module, function, description)
CASES: dict[str, tuple[str, str, str]] = {
    "taylor-green": ("rcfdem_warp.validation.fluid", "taylor_green", "Taylor-Green vortex: order in space and time of u and p"),
    "cavity": ("rcfdem_warp.validation.fluid", "cavity", "lid-driven cavity against Ghia, Ghia & Shin (1982); --re 100|400|1000"),
    "poiseuille": ("rcfdem_warp.validation.fluid", "poiseuille", "plane Poiseuille flow: exact parabola at steady state"),
    "couette": ("rcfdem_warp.validation.fluid", "couette", "plane Couette flow: exact linear profile at steady state"),
    "poisson": ("rcfdem_warp.validation.poisson", "poisson", "manufactured Poisson problems: every solver and boundary combination"),
    "graph-capture": ("rcfdem_warp.validation.fluid", "graph_capture", "a captured step reproduces the eager step"),
}


def register(name: str, module: str, function: str, description: str) -> None:
    CASES[name] = (module, function, description)


def _load_plugins() -> None:
    for mod in ("rcfdem_warp.validation.cylinder", "rcfdem_warp.validation.coupled",
                "rcfdem_warp.validation.suspension", "rcfdem_warp.validation.compare",
                "rcfdem_warp.validation.unresolved"):
        importlib.import_module(mod)


def list_cases() -> dict[str, str]:
    _load_plugins()
    return {k: v[2] for k, v in sorted(CASES.items())}


def run_case(name: str, device: str = "cpu", quick: bool = False, **params):
    _load_plugins()
    if name not in CASES:
        raise ConfigError(f"validation case {name!r} is not allowed: one of {sorted(CASES)}")
    module, function, _ = CASES[name]
    fn = getattr(importlib.import_module(module), function)
    t0 = time.perf_counter()
    try:
        report = fn(device=device, quick=quick, **params)
    except TypeError as exc:
        if "unexpected keyword" in str(exc):
            raise ConfigError(f"validation case {name!r}: {exc}") from None
        raise
    report.wall_time = report.wall_time or time.perf_counter() - t0  # a case may report its runs' own time
    return report
