"""Contact parameters of the DEM and the damping that a coefficient of restitution asks for."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from functools import lru_cache

from ..errors import ConfigError

__all__ = ["ContactLaw", "ContactParams", "hertz_alpha", "linear_damping_ratio", "linear_restitution"]


class ContactLaw(str, Enum):
    """Normal law of disk contacts (polygon contacts always use Munjiza's potential)."""

    LINEAR = "linear"
    HERTZ = "hertz"


def linear_damping_ratio(restitution: float) -> float:
    """Damping ratio zeta of a linear spring-dashpot with restitution e: ``zeta = -ln e / sqrt(pi^2 + ln^2 e)``.

    Exact for a contact that ends when the overlap returns to zero (half a damped period).
    """
    ln_e = math.log(restitution)
    return -ln_e / math.sqrt(math.pi**2 + ln_e**2)


def linear_restitution(zeta: float) -> float:
    """Inverse of :func:`linear_damping_ratio`: ``e = exp(-zeta pi / sqrt(1 - zeta^2))``."""
    return math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))


def _hertz_restitution(alpha: float, steps: int = 4000) -> float:
    """Restitution of u'' = -u^1.5 - alpha u^0.25 u' from u = 0, u' = 1 (RK4 until u returns to 0).

    The Hertz law ``m x'' = -k x^1.5 - alpha sqrt(m k) x^0.25 x'`` becomes this equation in the
    units x ~ (m v^2/k)^0.4, so e depends on alpha only.
    """
    # undamped contact lasts 2 * 1.4716... * (5/4)^(2/5) in these units (~3.22); march past it
    h = 4.0 / steps

    def rhs(u, w):
        up = max(u, 0.0)
        return w, -(up**1.5) - alpha * up**0.25 * w

    u, w = 0.0, 1.0
    for _ in range(10 * steps):
        k1 = rhs(u, w)
        k2 = rhs(u + 0.5 * h * k1[0], w + 0.5 * h * k1[1])
        k3 = rhs(u + 0.5 * h * k2[0], w + 0.5 * h * k2[1])
        k4 = rhs(u + h * k3[0], w + h * k3[1])
        un = u + h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        wn = w + h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        if un <= 0.0 and w < 0.0:
            # linear interpolation of the crossing
            s = u / (u - un)
            return -(w + s * (wn - w))
        u, w = un, wn
    return 0.0  # pragma: no cover - overdamped: never leaves


@lru_cache(maxsize=64)
def hertz_alpha(restitution: float) -> float:
    """alpha of the Hertz dashpot ``alpha sqrt(m_eff k) delta^0.25 d(delta)/dt`` giving restitution e (bisection)."""
    if restitution >= 1.0:
        return 0.0
    lo, hi = 0.0, 10.0
    for _ in range(44):  # 10 / 2^44 ~ 6e-13 in alpha
        mid = 0.5 * (lo + hi)
        if _hertz_restitution(mid) > restitution:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _positive(name: str, value, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} = {value!r} is not allowed: must be a positive number ({unit})") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name} = {value!r} is not allowed: must be a positive finite number ({unit})")
    return v


@dataclass(frozen=True, kw_only=True)
class ContactParams:
    """Contact parameters (2D: forces per unit span).

    Every stiffness is in Pa (N/m of force per m of overlap, per m of span).
    """

    kn: float
    """Normal stiffness of disk contacts (Pa; Hertz: N m^-1.5 per m of span, ``F = kn delta^1.5``)."""
    kp: float | None = None
    """Munjiza penalty ``k_p`` of polygon contacts (Pa); defaults to ``kn``. A face-to-face overlap
    of depth delta and length L between polygons whose centroids lie h_i, h_j from the faces gives
    ``F = 3 kp L delta (1/h_i + 1/h_j)`` (two squares of side a: ``12 kp delta``)."""
    kt: float | None = None
    """Tangential (shear) stiffness (Pa); defaults to ``kn``."""
    friction_angle: float = 0.0
    """Maximum static friction angle phi_mu (degrees, in [0, 90)); Coulomb cap ``F_n tan(phi_mu)``."""
    restitution: float = 1.0
    """Normal coefficient of restitution in (0, 1]; sets the normal dashpot (1: no damping)."""
    law: ContactLaw = ContactLaw.LINEAR
    """Normal law of disk contacts: linear spring-dashpot or Hertz."""
    tangential_damping_ratio: float | None = None
    """Damping ratio of the tangential dashpot ``ct = 2 zeta_t sqrt(kt m_eff)``, >= 0; defaults to the
    normal damping ratio (0 when restitution is 1)."""

    def __post_init__(self):
        object.__setattr__(self, "kn", _positive("kn", self.kn, "Pa"))
        object.__setattr__(self, "kp", self.kn if self.kp is None else _positive("kp", self.kp, "Pa"))
        object.__setattr__(self, "kt", self.kn if self.kt is None else _positive("kt", self.kt, "Pa"))
        try:
            phi = float(self.friction_angle)
        except (TypeError, ValueError):
            phi = float("nan")
        if not (math.isfinite(phi) and 0.0 <= phi < 90.0):
            raise ConfigError(
                f"friction_angle = {self.friction_angle!r} is not allowed: must be in [0, 90) degrees"
            )
        object.__setattr__(self, "friction_angle", phi)
        try:
            e = float(self.restitution)
        except (TypeError, ValueError):
            e = float("nan")
        if not (math.isfinite(e) and 0.0 < e <= 1.0):
            raise ConfigError(f"restitution = {self.restitution!r} is not allowed: must be in (0, 1]")
        object.__setattr__(self, "restitution", e)
        try:
            object.__setattr__(self, "law", ContactLaw(self.law))
        except ValueError:
            raise ConfigError(f"law = {self.law!r} is not allowed: must be 'linear' or 'hertz'") from None
        if self.tangential_damping_ratio is not None:
            z = float(self.tangential_damping_ratio)
            if not (math.isfinite(z) and z >= 0.0):
                raise ConfigError(
                    f"tangential_damping_ratio = {self.tangential_damping_ratio!r} is not allowed: must be >= 0"
                )
            object.__setattr__(self, "tangential_damping_ratio", z)

    @property
    def mu(self) -> float:
        """Friction coefficient tan(phi_mu)."""
        return math.tan(math.radians(self.friction_angle))

    @property
    def zeta_linear(self) -> float:
        return linear_damping_ratio(self.restitution)

    @property
    def zeta_disk(self) -> float:
        """Damping ratio of the disk law (Hertz: alpha/2, so that cn = 2 zeta sqrt(kn sqrt(delta) m_eff))."""
        if self.law is ContactLaw.HERTZ:
            return 0.5 * hertz_alpha(self.restitution)
        return self.zeta_linear

    @property
    def zeta_t(self) -> float:
        return self.zeta_linear if self.tangential_damping_ratio is None else self.tangential_damping_ratio

    def to_dict(self) -> dict:
        return {
            "kn": self.kn,
            "kp": self.kp,
            "kt": self.kt,
            "friction_angle": self.friction_angle,
            "restitution": self.restitution,
            "law": self.law.value,
            "tangential_damping_ratio": self.tangential_damping_ratio,
        }
