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


def _per_body(model: DemModel, contact: ContactParams, wall: ContactParams) -> tuple[np.ndarray, list[str]]:
    n = model.body_count
    dyn = model.inv_mass_np > 0
    r = model.bound_np
    inv_m = model.inv_mass_np
    inv_rot = np.where(model.inv_inertia_np > 0, r * r * model.inv_inertia_np, 0.0)
    is_disk = np.array([model.shape_infos[s].face_stiffness_factor == 0.0 for s in model.shape_id_np])
    sigma = np.array([model.shape_infos[s].face_stiffness_factor for s in model.shape_id_np])
    w_normal = np.where(is_disk, inv_m, inv_m + inv_rot)
    w_full = inv_m + inv_rot
    # the lightest partner a body may meet among the other moving bodies
    partner_n = float(w_normal[dyn].max()) if dyn.sum() >= 2 else 0.0
    partner_t = float(w_full[dyn].max()) if dyn.sum() >= 2 else 0.0
    sigma_max = float(sigma.max()) if n else 0.0
    has_poly = bool((~is_disk).any())

    def disk_k(p: ContactParams, radius: float) -> float:
        if p.law is ContactLaw.HERTZ:
            return 1.5 * p.kn * math.sqrt(HERTZ_REFERENCE_OVERLAP * radius)
        return p.kn

    omega2 = np.zeros(n)
    reasons = [""] * n
    for b in np.nonzero(dyn)[0]:
        cands = []
        if n >= 2:
            if is_disk[b]:
                cands.append((disk_k(contact, r[b]) * (w_normal[b] + partner_n), f"kn = {contact.kn:g} Pa (disk contact)"))
            else:
                k = contact.kp * (sigma[b] + sigma_max)
                cands.append((k * (w_normal[b] + partner_n), f"kp = {contact.kp:g} Pa (polygon contact)"))
                cands.append((contact.kn * (w_normal[b] + partner_n), f"kn = {contact.kn:g} Pa (polygon-disk contact)"))
            if has_poly and is_disk[b]:
                cands.append((contact.kn * (w_full[b] + partner_n), f"kn = {contact.kn:g} Pa (disk-polygon contact)"))
            cands.append((contact.kt * (w_full[b] + partner_t), f"kt = {contact.kt:g} Pa (tangential)"))
        if model.wall_count:
            if is_disk[b]:
                cands.append((disk_k(wall, r[b]) * w_normal[b], f"wall kn = {wall.kn:g} Pa"))
            else:
                cands.append((wall.kp * sigma[b] * w_normal[b], f"wall kp = {wall.kp:g} Pa"))
            cands.append((wall.kt * w_full[b], f"wall kt = {wall.kt:g} Pa"))
        c_over_m = (model.bodies[b].damping + float(model.mount_c_np[b].max())) * inv_m[b]
        if c_over_m > 0:  # a pure dashpot is stable for dt < 2 m / c: the same form as 2 / omega
            cands.append((c_over_m**2, f"damping {model.bodies[b].damping:g} N s/m"))
        mk = model.mount_k_np[b]
        if mk.max() > 0:
            cands.append((float(mk.max()) * inv_m[b], f"mount stiffness {mk.max():g} N/m"))
        if cands:
            w2, why = max(cands, key=lambda c: c[0])
            omega2[b] = w2
            reasons[b] = why
    return omega2, reasons


def stable_time_step(model: DemModel, contact: ContactParams, wall: ContactParams) -> StableStep:
    """The single-contact Verlet stability limit and the body that sets it."""
    omega2, reasons = _per_body(model, contact, wall)
    if not np.any(omega2 > 0):
        return StableStep(math.inf, -1, "no contact or spring can act")
    b = int(np.argmax(omega2))
    zeta = max(contact.zeta_disk, contact.zeta_linear, contact.zeta_t, wall.zeta_disk, wall.zeta_linear, wall.zeta_t)
    dt = 2.0 * (math.sqrt(1.0 + zeta * zeta) - zeta) / math.sqrt(omega2[b])
    return StableStep(dt, b, reasons[b])
