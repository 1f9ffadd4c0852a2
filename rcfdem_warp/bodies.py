"""Rigid-body specifications shared by every solver: shape, density, initial state and how the body
moves (SI units, 2D per unit span).

A :class:`Body` is written once per scene and read by the DEM (``rcfdem_warp/dem``), the immersed
boundary method (``rcfdem_warp/ibm``) and their coupling (``rcfdem_warp/coupling``); neither
subpackage owns it. Motions: ``free`` (Newton's law), ``fixed``, ``prescribed``
(:class:`PrescribedMotion`) and ``mounted`` (Newton's law with an :class:`ElasticMount`).
``body_from_dict`` reads a ``[[bodies]]`` table of a TOML scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from .errors import ConfigError
from .shapes import Disk, Polygon, Shape, rectangle, regular_polygon, square
from .tables import check_keys, dataclass_from

__all__ = ["Body", "ElasticMount", "Motion", "MOTION_CODE", "PrescribedMotion", "body_from_dict", "BODY_TYPES"]


class Motion(str, Enum):
    """How a body moves: by Newton's law (free), not at all (fixed), along a prescribed velocity
    (prescribed), or by Newton's law with a spring-damper to an anchor in x and y (mounted)."""

    FREE = "free"
    FIXED = "fixed"
    PRESCRIBED = "prescribed"
    MOUNTED = "mounted"


MOTION_CODE = {Motion.FREE: 0, Motion.FIXED: 1, Motion.PRESCRIBED: 2, Motion.MOUNTED: 3}


def _vec2(name: str, value) -> tuple[float, float]:
    try:
        a = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} = {value!r} is not allowed: must be a pair of numbers") from None
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} = {value!r} is not allowed: must be a pair of finite numbers")
    return float(a[0]), float(a[1])


def _finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} = {value!r} is not allowed: must be a finite number") from None
    if not math.isfinite(v):
        raise ConfigError(f"{name} = {value!r} is not allowed: must be a finite number")
    return v


@dataclass(frozen=True, kw_only=True)
class PrescribedMotion:
    """Velocity as a function of time, evaluated (and integrated exactly) on the device.

    ``v(t) = velocity + amplitude * sin(frequency * (t - t0) + phase)`` (m/s, component-wise) and
    ``omega(t) = angular_velocity + angular_amplitude * sin(angular_frequency * (t - t0) + angular_phase)``
    (rad/s), with t0 the time the solver starts; the pose is the exact integral from the initial pose.
    """

    velocity: tuple[float, float] = (0.0, 0.0)
    """Constant part of the velocity (m/s)."""
    amplitude: tuple[float, float] = (0.0, 0.0)
    """Velocity amplitude of the harmonic part (m/s)."""
    frequency: float = 0.0
    """Angular frequency of the harmonic part (rad/s); 0 makes it the constant amplitude*sin(phase)."""
    phase: float = 0.0
    """Phase of the harmonic part (rad)."""
    angular_velocity: float = 0.0
    """Constant part of the angular velocity (rad/s)."""
    angular_amplitude: float = 0.0
    """Amplitude of the harmonic part of the angular velocity (rad/s)."""
    angular_frequency: float = 0.0
    """Angular frequency of the rotation's harmonic part (rad/s)."""
    angular_phase: float = 0.0
    """Phase of the rotation's harmonic part (rad)."""

    def __post_init__(self):
        object.__setattr__(self, "velocity", _vec2("prescribed.velocity", self.velocity))
        object.__setattr__(self, "amplitude", _vec2("prescribed.amplitude", self.amplitude))
        for name in ("frequency", "phase", "angular_velocity", "angular_amplitude", "angular_frequency", "angular_phase"):
            object.__setattr__(self, name, _finite(f"prescribed.{name}", getattr(self, name)))
        if self.frequency < 0 or self.angular_frequency < 0:
            raise ConfigError("prescribed.frequency and angular_frequency must be >= 0 (rad/s)")

    def velocity_at(self, tau: float) -> tuple[np.ndarray, float]:
        """(velocity, angular velocity) at time tau after the start (host-side, for checks)."""
        v = np.array(self.velocity) + np.array(self.amplitude) * math.sin(self.frequency * tau + self.phase)
        w = self.angular_velocity + self.angular_amplitude * math.sin(self.angular_frequency * tau + self.angular_phase)
        return v, w

    def displacement_at(self, tau: float) -> tuple[np.ndarray, float]:
        """(displacement, rotation) after time tau (the exact integral of velocity_at)."""

        def integ(v0, amp, f, ph):
            if f == 0.0:
                return (v0 + amp * math.sin(ph)) * tau
            return v0 * tau + amp / f * (math.cos(ph) - math.cos(f * tau + ph))

        dx = np.array([integ(self.velocity[k], self.amplitude[k], self.frequency, self.phase) for k in range(2)])
        return dx, integ(self.angular_velocity, self.angular_amplitude, self.angular_frequency, self.angular_phase)


@dataclass(frozen=True, kw_only=True)
class ElasticMount:
    """A mass-spring-damper in x and y about an anchor (the vortex-induced-vibration cylinder).

    Adds ``-stiffness * (x - anchor) - damping * v`` component-wise to the body force.
    """

    stiffness: tuple[float, float]
    """Spring constants (kx, ky) (N/m per m of span, i.e. Pa), >= 0."""
    damping: tuple[float, float] = (0.0, 0.0)
    """Dashpot constants (cx, cy) (N s/m per m of span), >= 0."""
    anchor: tuple[float, float] | None = None
    """Spring rest position of the centroid (m); defaults to the body's initial position."""
    rotate: bool = True
    """Whether the body may rotate (False locks its angle)."""

    def __post_init__(self):
        k = _vec2("mount.stiffness", self.stiffness)
        c = _vec2("mount.damping", self.damping)
        if min(k) < 0 or min(c) < 0:
            raise ConfigError(f"mount stiffness {k} and damping {c} are not allowed: must be >= 0")
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "damping", c)
        if self.anchor is not None:
            object.__setattr__(self, "anchor", _vec2("mount.anchor", self.anchor))


@dataclass(frozen=True, kw_only=True)
class Body:
    """A rigid body: shape (body frame, origin at its centroid), density and initial state."""

    shape: Shape
    """Disk or Polygon (rcfdem_warp.shapes); its body frame has the centroid at the origin."""
    density: float
    """Density (kg/m^3); mass per unit span is density * area."""
    position: tuple[float, float]
    """Initial position of the centroid (m)."""
    angle: float = 0.0
    """Initial angle (rad, counter-clockwise) of the body frame."""
    velocity: tuple[float, float] = (0.0, 0.0)
    """Initial velocity of the centroid (m/s) (prescribed bodies: set by the prescription)."""
    angular_velocity: float = 0.0
    """Initial angular velocity (rad/s)."""
    motion: Motion = Motion.FREE
    """free, fixed, prescribed (needs ``prescribed``) or mounted (needs ``mount``)."""
    prescribed: PrescribedMotion | None = None
    """Prescribed velocity for motion = prescribed."""
    mount: ElasticMount | None = None
    """Spring-damper mount for motion = mounted."""
    damping: float = 0.0
    """The paper's damping coefficient c of ``-c d(delta)/dt`` (N s/m per m of span), >= 0."""
    angular_damping: float = 0.0
    """Rotational damping coefficient (N m s per m of span), >= 0."""
    name: str = field(default="")
    """Optional label used in messages and output."""
    release_time: float = 0.0
    """Free and mounted bodies are held in place until this time (s): e.g. released into a developed
    flow. 0 releases them at the start."""

    def __post_init__(self):
        if not isinstance(self.shape, (Disk, Polygon)):
            raise ConfigError(f"shape = {self.shape!r} is not allowed: must be a Disk or a Polygon")
        label = self.name or "body"
        try:
            rho = float(self.density)
        except (TypeError, ValueError):
            rho = float("nan")
        if not (math.isfinite(rho) and rho > 0.0):
            raise ConfigError(f"{label}: density = {self.density!r} is not allowed: must be > 0 (kg/m^3)")
        object.__setattr__(self, "density", rho)
        object.__setattr__(self, "position", _vec2(f"{label}: position", self.position))
        object.__setattr__(self, "velocity", _vec2(f"{label}: velocity", self.velocity))
        object.__setattr__(self, "angle", _finite(f"{label}: angle", self.angle))
        object.__setattr__(self, "angular_velocity", _finite(f"{label}: angular_velocity", self.angular_velocity))
        try:
            object.__setattr__(self, "motion", Motion(self.motion))
        except ValueError:
            raise ConfigError(
                f"{label}: motion = {self.motion!r} is not allowed: must be one of {[m.value for m in Motion]}"
            ) from None
        if self.motion is Motion.PRESCRIBED and not isinstance(self.prescribed, PrescribedMotion):
            raise ConfigError(f"{label}: motion = 'prescribed' needs prescribed=PrescribedMotion(...)")
        if self.motion is Motion.MOUNTED and not isinstance(self.mount, ElasticMount):
            raise ConfigError(f"{label}: motion = 'mounted' needs a mount (ElasticMount, or a "
                              "mount = {stiffness = ..., anchor = ...} table in TOML)")
        if self.motion is Motion.MOUNTED and max(self.mount.stiffness) <= 0.0:
            raise ConfigError(f"{label}: mount.stiffness = {self.mount.stiffness} is not allowed for motion = 'mounted': "
                              "at least one spring constant must be > 0 (Pa); use motion = 'free' for no spring")
        rt = _finite(f"{label}: release_time", self.release_time)
        if rt < 0.0:
            raise ConfigError(f"{label}: release_time = {rt!r} is not allowed: must be >= 0 (s)")
        object.__setattr__(self, "release_time", rt)
        for name in ("damping", "angular_damping"):
            c = _finite(f"{label}: {name}", getattr(self, name))
            if c < 0:
                raise ConfigError(f"{label}: {name} = {c!r} is not allowed: must be >= 0")
            object.__setattr__(self, name, c)

    @property
    def mass(self) -> float:
        return self.density * self.shape.area

    @property
    def inertia(self) -> float:
        return self.density * self.shape.polar_moment_per_density




# ------------------------------------------------------------------------------------------------
# TOML: one [[bodies]] table

_SHAPE_KEYS = {
    "disk": ({"radius"}, lambda t: Disk(t["radius"])),
    "square": ({"side"}, lambda t: square(t["side"])),
    "rectangle": ({"width", "height"}, lambda t: rectangle(t["width"], t["height"])),
    "regular_polygon": ({"n", "circumradius", "side"},
                        lambda t: regular_polygon(t["n"], circumradius=t.get("circumradius"), side=t.get("side"))),
    "polygon": ({"vertices"}, lambda t: Polygon(t["vertices"])),
}
BODY_TYPES = tuple(sorted(_SHAPE_KEYS))
"""The ``type`` values of a ``[[bodies]]`` table."""
_BODY_KEYS = {"type", "density", "position", "angle", "velocity", "angular_velocity", "motion", "prescribed",
              "mount", "damping", "angular_damping", "name", "release_time"}


def body_from_dict(d: dict, where: str = "bodies[0]") -> Body:
    """One ``[[bodies]]`` table: ``type`` (disk: ``radius``; square: ``side``; rectangle: ``width``,
    ``height``; regular_polygon: ``n`` and ``circumradius`` or ``side``; polygon: ``vertices``),
    ``density``, ``position`` and optionally ``angle``, ``velocity``, ``angular_velocity``, ``motion``
    (free/fixed/prescribed/mounted), ``prescribed = {...}`` (:class:`PrescribedMotion` fields),
    ``mount = {...}`` (:class:`ElasticMount` fields), ``damping``, ``angular_damping``, ``name``,
    ``release_time``."""
    kind = d.get("type") if isinstance(d, dict) else None
    if kind not in _SHAPE_KEYS:
        raise ConfigError(f"{where}.type = {kind!r} is not allowed: one of {list(BODY_TYPES)}")
    shape_keys, make = _SHAPE_KEYS[kind]
    check_keys(d, _BODY_KEYS | shape_keys, where)
    missing = {"density", "position"} - set(d)
    if missing:
        raise ConfigError(f"{where} needs {sorted(missing)}")
    try:
        shape = make(d)
    except KeyError as exc:
        raise ConfigError(f"{where} ({kind}) needs {exc.args[0]!r}") from None
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    kw = {k: d[k] for k in _BODY_KEYS - {"type"} if k in d}
    if "prescribed" in kw:
        kw["prescribed"] = dataclass_from(PrescribedMotion, kw["prescribed"], f"{where}.prescribed")
    if "mount" in kw:
        kw["mount"] = dataclass_from(ElasticMount, kw["mount"], f"{where}.mount")
    try:
        return Body(shape=shape, **kw)
    except ConfigError as exc:  # name the table, not the generic 'body'
        msg = str(exc)
        raise ConfigError(f"{where}: {msg[len('body: '):] if msg.startswith('body: ') else msg}") from None
