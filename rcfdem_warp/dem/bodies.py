"""Rigid bodies and walls of the DEM (host-side descriptions, SI units, 2D per unit span)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ..errors import ConfigError
from ..shapes import Disk, Polygon, Shape

__all__ = ["Body", "BodyGroup", "ElasticMount", "Motion", "PrescribedMotion", "Wall", "box_walls"]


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
            raise ConfigError(f"{label}: motion = 'mounted' needs mount=ElasticMount(...)")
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


@dataclass(frozen=True, kw_only=True)
class Wall:
    """An infinite straight wall: the domain is the side ``(x - point) . normal >= 0``."""

    point: tuple[float, float]
    """A point on the wall line (m)."""
    normal: tuple[float, float]
    """Normal pointing into the domain (normalised on construction)."""
    name: str = ""

    def __post_init__(self):
        object.__setattr__(self, "point", _vec2("wall point", self.point))
        n = np.array(_vec2("wall normal", self.normal))
        length = float(np.linalg.norm(n))
        if length == 0.0:
            raise ConfigError(f"wall normal = {self.normal!r} is not allowed: must be non-zero")
        object.__setattr__(self, "normal", (float(n[0] / length), float(n[1] / length)))


def box_walls(lower, upper) -> tuple[Wall, Wall, Wall, Wall]:
    """The four walls of the box [lower, upper] (m): left, right, bottom, top."""
    lo = _vec2("box lower", lower)
    hi = _vec2("box upper", upper)
    if not (hi[0] > lo[0] and hi[1] > lo[1]):
        raise ConfigError(f"box lower = {lo}, upper = {hi} is not allowed: upper must exceed lower")
    return (
        Wall(point=lo, normal=(1.0, 0.0), name="left"),
        Wall(point=hi, normal=(-1.0, 0.0), name="right"),
        Wall(point=lo, normal=(0.0, 1.0), name="bottom"),
        Wall(point=hi, normal=(0.0, -1.0), name="top"),
    )


def _column2(name: str, value, n: int) -> np.ndarray:
    if value is None:
        return np.zeros((n, 2))
    a = np.array(value, dtype=np.float64)
    if a.shape == (2,):
        a = np.broadcast_to(a, (n, 2)).copy()
    if a.shape != (n, 2) or not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} of shape {a.shape} is not allowed: must be ({n}, 2) finite values or one pair")
    return a


def _column1(name: str, value, n: int) -> np.ndarray:
    if value is None:
        return np.zeros(n)
    a = np.array(value, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} of shape {a.shape} is not allowed: must be ({n},) finite values or one number")
    return a


@dataclass(frozen=True, kw_only=True, eq=False)
class BodyGroup:
    """Many free (or fixed) bodies of one shape and density, given as arrays (fast for 10^5-10^6 bodies).

    Equivalent to a list of :class:`Body` with the same shape, density, motion and damping.
    """

    shape: Shape
    """Disk or Polygon shared by the group."""
    density: float
    """Density (kg/m^3), > 0."""
    positions: np.ndarray
    """(n, 2) centroid positions (m)."""
    angles: np.ndarray | None = None
    """(n,) angles (rad); default 0."""
    velocities: np.ndarray | None = None
    """(n, 2) velocities (m/s) or one pair; default 0."""
    angular_velocities: np.ndarray | None = None
    """(n,) angular velocities (rad/s) or one number; default 0."""
    motion: Motion = Motion.FREE
    """free or fixed."""
    damping: float = 0.0
    """The paper's damping coefficient c (N s/m per m of span), >= 0."""
    angular_damping: float = 0.0
    """Rotational damping coefficient (N m s per m of span), >= 0."""
    name: str = "group"
    """Label prefix: body k of the group is called '<name>[k]' in messages."""

    def __post_init__(self):
        if not isinstance(self.shape, (Disk, Polygon)):
            raise ConfigError(f"{self.name}: shape = {self.shape!r} is not allowed: must be a Disk or a Polygon")
        rho = float(self.density)
        if not (math.isfinite(rho) and rho > 0.0):
            raise ConfigError(f"{self.name}: density = {self.density!r} is not allowed: must be > 0 (kg/m^3)")
        object.__setattr__(self, "density", rho)
        pos = np.array(self.positions, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2 or not np.all(np.isfinite(pos)):
            raise ConfigError(f"{self.name}: positions of shape {pos.shape} is not allowed: must be (n, 2) finite values")
        n = len(pos)
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "angles", _column1(f"{self.name}: angles", self.angles, n))
        object.__setattr__(self, "velocities", _column2(f"{self.name}: velocities", self.velocities, n))
        object.__setattr__(
            self, "angular_velocities", _column1(f"{self.name}: angular_velocities", self.angular_velocities, n)
        )
        try:
            motion = Motion(self.motion)
        except ValueError:
            motion = None
        if motion not in (Motion.FREE, Motion.FIXED):
            raise ConfigError(f"{self.name}: motion = {self.motion!r} is not allowed: a BodyGroup is 'free' or 'fixed'")
        object.__setattr__(self, "motion", motion)
        for name in ("damping", "angular_damping"):
            c = _finite(f"{self.name}: {name}", getattr(self, name))
            if c < 0:
                raise ConfigError(f"{self.name}: {name} = {c!r} is not allowed: must be >= 0")
            object.__setattr__(self, name, c)

    def __len__(self) -> int:
        return len(self.positions)

    def to_dict(self) -> dict:
        return {"type": "BodyGroup", "shape": self.shape.to_dict(), "density": self.density, "count": len(self),
                "motion": self.motion.value, "name": self.name}
