"""Settings of the immersed boundary method."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..errors import ConfigError, require

__all__ = ["DeltaKernel", "Forcing", "IBMSettings", "InternalMomentum", "DELTA_CODE", "DELTA_HALF_WIDTH"]


class DeltaKernel(str, Enum):
    """Regularised delta function: Roma et al. 3-point, Peskin 4-point, or the 2-point hat."""

    ROMA3 = "roma3"
    PESKIN4 = "peskin4"
    HAT2 = "hat2"


class Forcing(str, Enum):
    """multi_direct: inner multi-direct forcing loop inside an outer pressure loop (the seed paper);
    single_direct: one forcing update and one pressure solve per step (Uhlmann 2005)."""

    MULTI_DIRECT = "multi_direct"
    SINGLE_DIRECT = "single_direct"


class InternalMomentum(str, Enum):
    """How Eq. 33's rate of change of the fluid momentum inside a body is evaluated (auto: rigid for
    fixed and prescribed bodies, volume_fraction in scenes where the fluid moves a body)."""

    AUTO = "auto"
    RIGID = "rigid"
    VOLUME_FRACTION = "volume_fraction"
    NONE = "none"


DELTA_CODE = {DeltaKernel.HAT2: 0, DeltaKernel.ROMA3: 1, DeltaKernel.PESKIN4: 2}
DELTA_HALF_WIDTH = {DeltaKernel.HAT2: 1.0, DeltaKernel.ROMA3: 1.5, DeltaKernel.PESKIN4: 2.0}
INTERNAL_CODE = {InternalMomentum.RIGID: 0, InternalMomentum.VOLUME_FRACTION: 1, InternalMomentum.NONE: 2}


def _enum(cls, name: str, value):
    try:
        return cls(value)
    except ValueError:
        raise ConfigError(f"ibm.{name} = {value!r} is not allowed: one of {[c.value for c in cls]}") from None


@dataclass(frozen=True, kw_only=True)
class IBMSettings:
    """Numerical settings of the immersed boundary method (all lengths as fractions of the uniform
    cell size h around the bodies)."""

    delta: DeltaKernel | str = DeltaKernel.ROMA3
    """Regularised delta function: roma3 (default), peskin4 or hat2."""
    forcing: Forcing | str = Forcing.MULTI_DIRECT
    """multi_direct (paper, sections 2.3) or single_direct (Uhlmann 2005: one update, no outer loop)."""
    inner_iterations: int = 10
    """Cap of the multi-direct forcing iterations per outer iteration (the paper uses 5 to 10). With 10
    the inner loop usually meets ``inner_tol`` (~7 updates), the slip after the first projection
    is then within ``outer_tol`` and the outer loop stops after one pass. A cap of 5 stops short
    of the tolerance and triggers a second pressure solve. Measured on the Re 100 cylinder
    (docs/validation.md): at D/20, 10 instead of 5 halved the wall time (450 s vs 886 s) and lowered
    the cd error from +1.6 % to +1.4 %; at D/10 it took 106 s vs 191 s, cd +1.0 % vs +2.5 %."""
    inner_tol: float = 1e-3
    """Inner loop tolerance: RMS marker slip |V - I u| / reference_velocity (dimensionless)."""
    outer_iterations: int = 2
    """Cap of the outer (pressure) iterations per step."""
    outer_tol: float = 1e-3
    """Outer loop tolerance: RMS slip of u^{n+1} at the markers, or its change between two outer
    iterations, over reference_velocity (dimensionless)."""
    marker_spacing: float = 1.0
    """Marker spacing along the outline as a fraction of h; at most 1 (at least one marker per cell length)."""
    retraction: float = 0.0
    """Inward retraction of the markers as a fraction of h (Breugem 2012 uses about 0.3)."""
    relaxation: float = 1.0
    """Relaxation factor of each forcing update, in (0, 2)."""
    internal_momentum: InternalMomentum | str = InternalMomentum.AUTO
    """Rate of change of the momentum inside a body in Eq. 33: rigid (A dv/dt, J domega/dt),
    volume_fraction (the rigid motion fitted to the grid velocity inside the body, weighted by the
    volume fraction), none, or auto: rigid when every body is fixed or prescribed (exact there),
    volume_fraction when the fluid moves a body (it keeps the coupled step stable for light and
    neutrally buoyant bodies and takes fewer coupling iterations; docs/coupling.md)."""
    reference_velocity: float | None = None
    """Velocity scale of the tolerances [m/s]; None takes the largest inlet, wall or body speed."""

    def __post_init__(self):
        object.__setattr__(self, "delta", _enum(DeltaKernel, "delta", self.delta))
        object.__setattr__(self, "forcing", _enum(Forcing, "forcing", self.forcing))
        object.__setattr__(self, "internal_momentum", _enum(InternalMomentum, "internal_momentum",
                                                            self.internal_momentum))
        for name in ("inner_iterations", "outer_iterations"):
            val = getattr(self, name)
            require(isinstance(val, (int, np.integer)) and not isinstance(val, bool) and 1 <= val <= 1000,
                    f"ibm.{name}", val, "an integer in [1, 1000]")
        for name in ("inner_tol", "outer_tol"):
            val = getattr(self, name)
            require(isinstance(val, (int, float)) and math.isfinite(val) and 0 <= val < 1, f"ibm.{name}", val,
                    "a relative tolerance in [0, 1)")
        s = self.marker_spacing
        require(isinstance(s, (int, float)) and math.isfinite(s) and 0.1 <= s <= 1.0 + 1e-12, "ibm.marker_spacing", s,
                "a fraction of the cell size in [0.1, 1]: a coarser spacing leaves fewer markers than the "
                "outline needs (at least one per cell length), and the fluid leaks between them")
        r = self.retraction
        require(isinstance(r, (int, float)) and math.isfinite(r) and 0 <= r <= 1.0, "ibm.retraction", r,
                "a fraction of the cell size in [0, 1]")
        w = self.relaxation
        require(isinstance(w, (int, float)) and math.isfinite(w) and 0 < w < 2, "ibm.relaxation", w,
                "a relaxation factor in (0, 2)")
        if self.reference_velocity is not None:
            u = self.reference_velocity
            require(isinstance(u, (int, float)) and math.isfinite(u) and u > 0, "ibm.reference_velocity", u,
                    "a positive velocity in m/s, or None")

    @property
    def effective_inner_iterations(self) -> int:
        return 1 if self.forcing == Forcing.SINGLE_DIRECT else int(self.inner_iterations)

    @property
    def effective_outer_iterations(self) -> int:
        return 1 if self.forcing == Forcing.SINGLE_DIRECT else int(self.outer_iterations)

    @property
    def effective_inner_tol(self) -> float:
        return 0.0 if self.forcing == Forcing.SINGLE_DIRECT else float(self.inner_tol)

    def to_dict(self) -> dict:
        return {"delta": self.delta.value, "forcing": self.forcing.value, "inner_iterations": int(self.inner_iterations),
                "inner_tol": float(self.inner_tol), "outer_iterations": int(self.outer_iterations),
                "outer_tol": float(self.outer_tol), "marker_spacing": float(self.marker_spacing),
                "retraction": float(self.retraction), "relaxation": float(self.relaxation),
                "internal_momentum": self.internal_momentum.value,
                "reference_velocity": self.reference_velocity}


_KEYS = {"delta", "forcing", "inner_iterations", "inner_tol", "outer_iterations", "outer_tol", "marker_spacing",
         "retraction", "relaxation", "internal_momentum", "reference_velocity"}


def ibm_settings_from_dict(d: dict) -> IBMSettings:
    """IBMSettings from a TOML/JSON table (unknown keys are errors)."""
    if not isinstance(d, dict):
        raise ConfigError(f"ibm = {d!r} is not allowed: a table of IBM settings")
    unknown = set(d) - _KEYS
    if unknown:
        raise ConfigError(f"ibm has unknown key(s) {sorted(unknown)}: allowed {sorted(_KEYS)}")
    return IBMSettings(**d)
