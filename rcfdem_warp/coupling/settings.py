"""Settings of the fluid-solid coupling (``Scene.coupling``, the ``[coupling]`` TOML table)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import Enum

import numpy as np

from ..errors import ConfigError, require
from ..unresolved.settings import UnresolvedSettings, unresolved_settings_from_dict

__all__ = ["CouplingMethod", "CouplingMode", "CouplingSettings", "Relaxation", "Repulsion",
           "coupling_settings_from_dict"]


class CouplingMethod(str, Enum):
    """resolved: bodies larger than the cells, their surfaces imposed by the immersed boundary (the seed
    paper's method); unresolved: particles seen through a void fraction and a drag law (docs/unresolved.md)."""

    RESOLVED = "resolved"
    UNRESOLVED = "unresolved"


class CouplingMode(str, Enum):
    """strong: the iterative partitioned loop of the seed paper's section 2.5; explicit: one pass
    (bodies predicted with the last step's force, the fluid solved once, the bodies advanced with its
    force), for comparison."""

    STRONG = "strong"
    EXPLICIT = "explicit"


class Relaxation(str, Enum):
    """Under-relaxation of the force the DEM integrates: a constant factor, or Aitken's dynamic factor
    (started each step from the last step's, ``carry_relaxation``, or from the constant one)."""

    CONSTANT = "constant"
    AITKEN = "aitken"


def _enum(cls, name, value):
    try:
        return cls(value)
    except ValueError:
        raise ConfigError(f"coupling.{name} = {value!r} is not allowed: one of {[c.value for c in cls]}") from None


def _positive_or_none(name: str, value) -> None:
    if value is not None:
        require(isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0,
                name, value, "a positive number or None")


@dataclass(frozen=True, kw_only=True)
class Repulsion:
    """Short-range repulsion between bodies and from walls (Glowinski et al. 1999; Wan & Turek 2006):
    ``F = strength ((reach - g) / reach)^2`` for a gap g < reach between bounding circles, along the
    line of centres (or the wall normal). It stands in for the lubrication pressure of a film thinner
    than the grid resolves, and keeps markers of two bodies from sharing cells."""

    range: float = 2.0
    """Reach in cells of the uniform core (h), > 0."""
    strength: float | None = None
    """Force at contact (N/m); None: the largest buoyant weight |rho_s - rho_f| A |g| of the moving
    bodies (or rho_f U^2 D if they are all neutrally buoyant)."""

    def __post_init__(self):
        _positive_or_none("coupling.repulsion.range", self.range)
        require(self.range is not None, "coupling.repulsion.range", self.range, "a positive number of cells")
        _positive_or_none("coupling.repulsion.strength", self.strength)


@dataclass(frozen=True, kw_only=True)
class CouplingSettings:
    """How fluid and bodies are coupled in a scene with free or mounted bodies (docs/coupling.md)."""

    method: CouplingMethod | str = CouplingMethod.RESOLVED
    """resolved (immersed boundary, the strong loop below) or unresolved (void fraction and drag law,
    settings in ``unresolved``; the iteration settings below do not apply)."""
    unresolved: UnresolvedSettings | None = None
    """Settings of the unresolved mode (None: defaults)."""
    mode: CouplingMode | str = CouplingMode.STRONG
    """strong (iterate to the tolerances) or explicit (one pass)."""
    max_iterations: int = 10
    """Cap of the coupling iterations per step (strong mode); a step that reaches it unconverged is
    counted and reported, never silent."""
    relaxation: Relaxation | str = Relaxation.AITKEN
    """aitken (dynamic factor) or constant."""
    carry_relaxation: bool = True
    """Aitken: start each step from the factor the last step ended with (per body), where the last
    step's secant estimate of the fluid's response already sits, instead of from ``relaxation_factor``
    or the added-mass estimate (those start a body's first step). Measured at the seed's set-ups: 1.82
    instead of 2.38 iterations per step (sedimentation D/12), 2.23 instead of 2.80 (DKT D/12.8), the
    results the same to the tolerances (docs/validation.md)."""
    relaxation_factor: float | None = None
    """The constant factor, or Aitken's first factor (of every step without ``carry_relaxation``), in
    (0, 1]; None: per body
    ``m / (m + added_mass * rho_f A)``, the factor that cancels the added-mass feedback of a body of
    mass m and area A (the fixed point's rate is ``-m_a / m``; docs/coupling.md)."""
    added_mass: float = 1.0
    """Added-mass coefficient C_a of that estimate (a circle in unbounded fluid: 1), >= 0."""
    position_tol: float | None = None
    """Change of a body's position (plus bounding radius x change of angle) between two iterations (m);
    None: 1e-4 h."""
    velocity_tol: float | None = None
    """Change of a body's velocity (plus bounding radius x change of angular velocity) (m/s); None:
    1e-3 of the reference velocity."""
    force_tol: float | None = None
    """Change of a body's hydrodynamic force (plus torque / bounding radius) (N/m); None: 2e-2 of
    the reference force, max(|rho_s - rho_f| A |g|, rho_f U^2 D) over the moving bodies: in one step
    at CFL 0.5 it moves the velocity by about the velocity tolerance. Much below it the force is not
    a smooth function of the bodies' state: the forcing loop stops at a slip tolerance
    (``ibm.inner_tol``), and one forcing update more or less moves the force by ~5e-3 of it."""
    domain_walls: bool = True
    """The solid sides of the fluid domain (walls, moving walls, slip sides) act as DEM walls when the
    scene's [dem] table gives none."""
    wall_gap: float | None = None
    """Distance in cells (h) by which those DEM walls stand inside the fluid domain, so that a body in
    contact keeps its markers' delta support off the boundary; None: the delta kernel's half width
    + 1/4 (roma3: 1.75 h), plus for polygons the depth a corner may sink into a wall
    (``coupling.stepper.corner_sink``)."""
    repulsion: Repulsion | None = None
    """Optional short-range repulsion (None: off)."""
    substeps: int | None = None
    """DEM steps per fluid step, every step; None: adaptive, enough for the DEM's stable step when a
    contact may begin within the step, and one (or what a mount or dashpot needs) in free flight."""

    def __post_init__(self):
        object.__setattr__(self, "method", _enum(CouplingMethod, "method", self.method))
        if self.unresolved is not None and not isinstance(self.unresolved, UnresolvedSettings):
            raise ConfigError(f"coupling.unresolved = {self.unresolved!r} is not allowed: an UnresolvedSettings or None")
        object.__setattr__(self, "mode", _enum(CouplingMode, "mode", self.mode))
        object.__setattr__(self, "relaxation", _enum(Relaxation, "relaxation", self.relaxation))
        k = self.max_iterations
        require(isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 1 <= k <= 1000,
                "coupling.max_iterations", k, "an integer in [1, 1000]")
        require(isinstance(self.carry_relaxation, (bool, np.bool_)), "coupling.carry_relaxation",
                self.carry_relaxation, "true or false")
        w = self.relaxation_factor
        if w is not None:
            require(isinstance(w, (int, float)) and not isinstance(w, bool) and math.isfinite(w) and 0 < w <= 1,
                    "coupling.relaxation_factor", w, "a factor in (0, 1], or None for the added-mass estimate")
        ca = self.added_mass
        require(isinstance(ca, (int, float)) and math.isfinite(ca) and ca >= 0, "coupling.added_mass", ca,
                "a coefficient >= 0")
        for name in ("position_tol", "velocity_tol", "force_tol", "wall_gap"):
            _positive_or_none(f"coupling.{name}", getattr(self, name))
        if self.repulsion is not None and not isinstance(self.repulsion, Repulsion):
            raise ConfigError(f"coupling.repulsion = {self.repulsion!r} is not allowed: a Repulsion or None")
        if self.substeps is not None:
            require(isinstance(self.substeps, (int, np.integer)) and not isinstance(self.substeps, bool)
                    and self.substeps >= 1, "coupling.substeps", self.substeps, "a positive integer or None")

    @property
    def iteration_cap(self) -> int:
        return 1 if self.mode is CouplingMode.EXPLICIT else int(self.max_iterations)

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["method"] = self.method.value
        d["unresolved"] = None if self.unresolved is None else self.unresolved.to_dict()
        d["mode"] = self.mode.value
        d["relaxation"] = self.relaxation.value
        d["repulsion"] = None if self.repulsion is None else {"range": self.repulsion.range,
                                                               "strength": self.repulsion.strength}
        return d


def coupling_settings_from_dict(d: dict, where: str = "coupling") -> CouplingSettings:
    """The ``[coupling]`` table (with optional ``[coupling.repulsion]`` and ``[coupling.unresolved]``), or
    just the method (``coupling = "unresolved"``); unknown keys are errors."""
    if isinstance(d, str):
        return CouplingSettings(method=d)
    if not isinstance(d, dict):
        raise ConfigError(f"{where} = {d!r} is not allowed: a table of coupling settings")
    allowed = {f.name for f in fields(CouplingSettings)}
    unknown = set(d) - allowed
    if unknown:
        raise ConfigError(f"{where} has unknown key(s) {sorted(unknown)}: allowed {sorted(allowed)}")
    kw = dict(d)
    if kw.get("unresolved") is not None:
        kw["unresolved"] = unresolved_settings_from_dict(kw["unresolved"], f"{where}.unresolved")
    rep = kw.get("repulsion")
    if isinstance(rep, dict):
        ra = {f.name for f in fields(Repulsion)}
        if set(rep) - ra:
            raise ConfigError(f"{where}.repulsion has unknown key(s) {sorted(set(rep) - ra)}: allowed {sorted(ra)}")
        kw["repulsion"] = Repulsion(**rep)
    elif rep is not None and rep is not False:
        raise ConfigError(f"{where}.repulsion = {rep!r} is not allowed: a table {{range = ..., strength = ...}}")
    elif rep is False:
        kw["repulsion"] = None
    return CouplingSettings(**kw)


def _register() -> None:
    from .. import scene

    scene.SETTINGS_PARSERS.setdefault("coupling", coupling_settings_from_dict)


_register()
