"""Boundary conditions of the fluid domain, one per side.

Kinds (``kind`` in TOML):

* ``wall``        no-slip wall; ``speed`` gives a tangential wall velocity (a moving wall / lid);
* ``moving_wall`` the same as ``wall`` with a required ``speed`` (kept as its own name for clarity);
* ``slip``        free-slip wall (no normal flow, no shear);
* ``inlet``       velocity inlet: ``profile = "uniform" | "parabolic" | "function"`` with ``speed``
  (mean speed into the domain for uniform, peak speed for parabolic) or ``function(s, t)``
  returning the inflow speed at side coordinate ``s`` (y on left/right, x on bottom/top);
* ``outflow``     ``mode = "convective"`` (du/dt + U_c du/dn = 0, U_c the mean outflow speed) or
  ``"zero_gradient"``; the pressure is fixed (p = 0) there;
* ``periodic``    must be given on both opposite sides.

Sign convention: an inlet's ``speed`` is positive *into* the domain; a wall's ``speed`` is the
tangential velocity along +x (bottom/top) or +y (left/right).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable

import numpy as np

from .errors import ConfigError, require

SIDES = ("left", "right", "bottom", "top")


class BoundaryKind(str, Enum):
    WALL = "wall"
    MOVING_WALL = "moving_wall"
    SLIP = "slip"
    INLET = "inlet"
    OUTFLOW = "outflow"
    PERIODIC = "periodic"


# kernel codes (see kernels/boundary.py)
CODE_DIRICHLET = 0  # normal and tangential velocity given (walls, inlets)
CODE_SLIP = 1
CODE_OUTFLOW = 2
CODE_PERIODIC = 3

INLET_PROFILES = ("uniform", "parabolic", "function")
OUTFLOW_MODES = ("convective", "zero_gradient")


@dataclass(frozen=True, kw_only=True)
class Boundary:
    """One side's boundary condition."""

    kind: BoundaryKind | str
    """One of wall, moving_wall, slip, inlet, outflow, periodic."""
    speed: float = 0.0
    """Wall: tangential velocity [m/s]. Inlet: mean (uniform) or peak (parabolic) inflow speed [m/s]."""
    profile: str = "uniform"
    """Inlet profile: uniform, parabolic or function."""
    function: Callable[[np.ndarray, float], np.ndarray] | None = None
    """Inlet: inflow speed [m/s] as a function of the side coordinate s [m] and time t [s]."""
    mode: str = "convective"
    """Outflow: convective or zero_gradient."""

    def __post_init__(self):
        try:
            kind = BoundaryKind(self.kind)
        except ValueError:
            raise ConfigError(
                f"boundary kind = {self.kind!r} is not allowed: one of {[k.value for k in BoundaryKind]}") from None
        object.__setattr__(self, "kind", kind)
        require(math.isfinite(self.speed), "boundary speed", self.speed, "a finite velocity")
        if kind == BoundaryKind.INLET:
            require(self.profile in INLET_PROFILES, "inlet profile", self.profile, f"one of {INLET_PROFILES}")
            if self.profile == "function":
                require(callable(self.function), "inlet function", self.function,
                        "a callable function(s, t) -> inflow speed, required by profile = 'function'")
        elif self.function is not None:
            raise ConfigError(f"boundary function = {self.function!r} is not allowed: only an inlet takes a function")
        if kind == BoundaryKind.OUTFLOW:
            require(self.mode in OUTFLOW_MODES, "outflow mode", self.mode, f"one of {OUTFLOW_MODES}")

    @property
    def code(self) -> int:
        return {
            BoundaryKind.WALL: CODE_DIRICHLET,
            BoundaryKind.MOVING_WALL: CODE_DIRICHLET,
            BoundaryKind.INLET: CODE_DIRICHLET,
            BoundaryKind.SLIP: CODE_SLIP,
            BoundaryKind.OUTFLOW: CODE_OUTFLOW,
            BoundaryKind.PERIODIC: CODE_PERIODIC,
        }[self.kind]

    @property
    def pressure_dirichlet(self) -> bool:
        return self.kind == BoundaryKind.OUTFLOW

    @property
    def time_dependent(self) -> bool:
        return self.kind == BoundaryKind.INLET and self.profile == "function"

    def to_dict(self) -> dict:
        d = {"kind": self.kind.value}
        if self.kind in (BoundaryKind.WALL, BoundaryKind.MOVING_WALL) and self.speed:
            d["speed"] = self.speed
        if self.kind == BoundaryKind.MOVING_WALL:
            d["speed"] = self.speed
        if self.kind == BoundaryKind.INLET:
            d["profile"] = self.profile
            if self.profile == "function":
                d["function"] = getattr(self.function, "__name__", repr(self.function))
            else:
                d["speed"] = self.speed
        if self.kind == BoundaryKind.OUTFLOW:
            d["mode"] = self.mode
        return d


def wall(speed: float = 0.0) -> Boundary:
    return Boundary(kind="wall", speed=speed)


def moving_wall(speed: float) -> Boundary:
    return Boundary(kind="moving_wall", speed=speed)


def slip() -> Boundary:
    return Boundary(kind="slip")


def inlet(speed: float = 1.0, profile: str = "uniform", function=None) -> Boundary:
    return Boundary(kind="inlet", speed=speed, profile=profile, function=function)


def outflow(mode: str = "convective") -> Boundary:
    return Boundary(kind="outflow", mode=mode)


def periodic() -> Boundary:
    return Boundary(kind="periodic")


_BOUNDARY_KEYS = {"kind", "speed", "profile", "mode"}


def boundary_from_dict(side: str, d: dict) -> Boundary:
    unknown = set(d) - _BOUNDARY_KEYS
    if unknown:
        raise ConfigError(f"boundaries.{side} has unknown key(s) {sorted(unknown)}: allowed {sorted(_BOUNDARY_KEYS)}")
    if "kind" not in d:
        raise ConfigError(f"boundaries.{side} needs a 'kind': one of {[k.value for k in BoundaryKind]}")
    if d.get("profile") == "function":
        raise ConfigError(f"boundaries.{side}.profile = 'function' is not allowed in a TOML scene: "
                          "a function inlet needs a Python scene")
    return Boundary(**d)


@dataclass(frozen=True, kw_only=True)
class Boundaries:
    """The four sides of the domain."""

    left: Boundary
    right: Boundary
    bottom: Boundary
    top: Boundary

    def __post_init__(self):
        for side in SIDES:
            b = getattr(self, side)
            if not isinstance(b, Boundary):
                raise ConfigError(f"boundaries.{side} = {b!r} is not allowed: a Boundary (e.g. wall(), inlet(1.0))")
        for a, b in (("left", "right"), ("bottom", "top")):
            pa = getattr(self, a).kind == BoundaryKind.PERIODIC
            pb = getattr(self, b).kind == BoundaryKind.PERIODIC
            if pa != pb:
                raise ConfigError(
                    f"boundaries.{a} = {getattr(self, a).kind.value!r} and boundaries.{b} = "
                    f"{getattr(self, b).kind.value!r}: periodic must be given on both opposite sides")

    @property
    def periodic_x(self) -> bool:
        return self.left.kind == BoundaryKind.PERIODIC

    @property
    def periodic_y(self) -> bool:
        return self.bottom.kind == BoundaryKind.PERIODIC

    def side(self, name: str) -> Boundary:
        return getattr(self, name)

    @property
    def has_pressure_dirichlet(self) -> bool:
        return any(self.side(s).pressure_dirichlet for s in SIDES)

    @property
    def time_dependent(self) -> bool:
        return any(self.side(s).time_dependent for s in SIDES)

    def codes(self) -> np.ndarray:
        return np.array([self.side(s).code for s in SIDES], dtype=np.int32)

    def to_dict(self) -> dict:
        return {s: self.side(s).to_dict() for s in SIDES}

    @staticmethod
    def closed_box(lid_speed: float = 0.0) -> "Boundaries":
        return Boundaries(left=wall(), right=wall(), bottom=wall(), top=wall(lid_speed))

    @staticmethod
    def all_periodic() -> "Boundaries":
        return Boundaries(left=periodic(), right=periodic(), bottom=periodic(), top=periodic())


def boundaries_from_dict(d: dict) -> Boundaries:
    unknown = set(d) - set(SIDES)
    if unknown:
        raise ConfigError(f"boundaries has unknown side(s) {sorted(unknown)}: allowed {list(SIDES)}")
    missing = [s for s in SIDES if s not in d]
    if missing:
        raise ConfigError(f"boundaries is missing side(s) {missing}: all of {list(SIDES)} are required")
    return Boundaries(**{s: boundary_from_dict(s, d[s]) for s in SIDES})


def inlet_profile(b: Boundary, s: np.ndarray, s_lo: float, s_hi: float, t: float) -> np.ndarray:
    """Inflow speed at side coordinates ``s`` (points outside [s_lo, s_hi] are ghosts)."""
    if b.profile == "uniform":
        return np.full_like(s, b.speed)
    if b.profile == "parabolic":
        eta = (s - s_lo) / (s_hi - s_lo)
        return b.speed * 4.0 * eta * (1.0 - eta)
    vals = np.asarray(b.function(s, t), dtype=np.float64)
    if vals.shape == ():
        vals = np.full_like(s, float(vals))
    if vals.shape != s.shape or not np.all(np.isfinite(vals)):
        raise ConfigError(f"inlet function returned {vals!r}: a finite array of speeds with the shape of s {s.shape}")
    return vals
