"""Critical time step of the DEM's velocity Verlet.

A contact is a spring between the body and its partner; with effective inverse mass ``w`` and
stiffness k its angular frequency is ``omega = sqrt(k w)``. Velocity Verlet is stable for
``omega dt < 2`` (undamped); with a dashpot of damping ratio zeta the limit is
``dt < 2 (sqrt(1 + zeta^2) - zeta) / omega``. The estimate takes, for each body that Newton's law
moves, the stiffest contact it can make and the lightest partner it can meet:

- disks, normal: ``k = kn`` (Hertz: ``1.5 kn sqrt(delta_ref)``, delta_ref = 5 % of the radius),
  ``w = 1/m`` (the force passes through the centre);
- polygons, normal: ``k = kp (sigma_i + sigma_j)`` (wall: ``kp sigma_i``), sigma from the shape
  (``ShapeInfo.face_stiffness_factor``: a face contact's stiffness), ``w = 1/m + R^2/I``;
- tangential: ``k = kt``, ``w = 1/m + R^2/I`` (the contact point is a distance <= R from the centre);
  only with friction: without it the Coulomb cap holds the tangential force (spring and dashpot) at 0;
- elastic mounts: ``omega^2 = k_mount / m``; dashpots (body damping c): ``dt < 2 m / c``.

The partner adds its own ``w`` (0 for walls, fixed and prescribed bodies). Several simultaneous
contacts raise the frequency further (up to ~sqrt(z) for z contacts); the working step is
``safety`` (default 0.1) times this single-contact limit, which leaves room for that and gives
about 15-30 steps per contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .materials import ContactLaw, ContactParams
from .model import DemModel

HERTZ_REFERENCE_OVERLAP = 0.05  # delta_ref / radius used for the Hertz stiffness in the estimate


@dataclass(frozen=True)
class StableStep:
    dt: float
    """The single-contact stability limit (s)."""
    body: int
    """The body that sets it (-1 when nothing moves)."""
    reason: str
    """Which parameter and contact set it, for messages."""


def _per_body(model: DemModel, contact: ContactParams, wall: ContactParams,
              contacts: bool = True) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """omega^2 bound of every body and which candidate set it (vectorised over bodies); without
    ``contacts``, only mounts and dashpots."""
    n = model.body_count
    dyn = model.inv_mass_np > 0
    r = model.bound_np
    inv_m = model.inv_mass_np
    inv_rot = np.where(model.inv_inertia_np > 0, r * r * model.inv_inertia_np, 0.0)
    is_disk = model.shape_is_disk_np[model.shape_id_np]
    sigma = model.shape_sigma_np[model.shape_id_np]
    w_normal = np.where(is_disk, inv_m, inv_m + inv_rot)
    w_full = inv_m + inv_rot
    # the lightest partner a body may meet among the other moving bodies
    partner_n = float(w_normal[dyn].max()) if dyn.sum() >= 2 else 0.0
    partner_t = float(w_full[dyn].max()) if dyn.sum() >= 2 else 0.0
    sigma_max = float(sigma.max()) if n else 0.0
    has_poly = bool((~is_disk).any())

    def disk_k(p: ContactParams) -> np.ndarray:
        if p.law is ContactLaw.HERTZ:
            return 1.5 * p.kn * np.sqrt(HERTZ_REFERENCE_OVERLAP * r)
        return np.full(n, p.kn)

    zero = np.zeros(n)
    cands: list[tuple[np.ndarray, str]] = []
    if n >= 2 and contacts:
        cands.append((np.where(is_disk, disk_k(contact) * (w_normal + partner_n), 0.0), f"kn = {contact.kn:g} Pa (disk contact)"))
        cands.append((np.where(~is_disk, contact.kp * (sigma + sigma_max) * (w_normal + partner_n), 0.0),
                      f"kp = {contact.kp:g} Pa (polygon contact)"))
        if has_poly:
            cands.append((contact.kn * (w_full + partner_n), f"kn = {contact.kn:g} Pa (disk-polygon contact)"))
        if contact.mu > 0:  # frictionless: the cap mu F_n keeps the tangential force at zero
            cands.append((contact.kt * (w_full + partner_t), f"kt = {contact.kt:g} Pa (tangential)"))
    if model.wall_count and contacts:
        cands.append((np.where(is_disk, disk_k(wall) * w_normal, wall.kp * sigma * w_normal),
                      f"wall kn = {wall.kn:g} Pa / kp = {wall.kp:g} Pa"))
        if wall.mu > 0:
            cands.append((wall.kt * w_full, f"wall kt = {wall.kt:g} Pa"))
    # a pure dashpot is stable for dt < 2 m / c: the same form as 2 / omega
    c_over_m = (model.damping_np + model.mount_c_np.max(axis=1, initial=0.0)) * inv_m
    cands.append((c_over_m**2, "damping"))
    cands.append((model.mount_k_np.max(axis=1, initial=0.0) * inv_m, "mount stiffness"))
    table = np.stack([c for c, _ in cands]) if cands else np.zeros((1, n))
    table = np.where(dyn[None, :], table, 0.0)
    which = np.argmax(table, axis=0)
    omega2 = table[which, np.arange(n)] if n else zero
    return omega2, which, [why for _, why in cands]


def stable_time_step(model: DemModel, contact: ContactParams, wall: ContactParams,
                     contacts: bool = True) -> StableStep:
    """The single-contact Verlet stability limit and the body that sets it (``contacts=False``: the
    limit while no contact acts, set by mounts and dashpots only)."""
    omega2, which, reasons = _per_body(model, contact, wall, contacts)
    if not np.any(omega2 > 0):
        return StableStep(math.inf, -1, "no contact or spring can act")
    b = int(np.argmax(omega2))
    reason = reasons[which[b]]
    # the tangential dashpot acts only with friction (the cap holds it at zero otherwise)
    zeta = max(contact.zeta_disk, contact.zeta_linear, wall.zeta_disk, wall.zeta_linear,
               contact.zeta_t if contact.mu > 0 else 0.0, wall.zeta_t if wall.mu > 0 else 0.0)
    dt = 2.0 * (math.sqrt(1.0 + zeta * zeta) - zeta) / math.sqrt(omega2[b])
    return StableStep(dt, b, reason)
