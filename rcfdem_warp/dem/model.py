"""Device arrays of the DEM: the static ``DemModel`` and the time-varying ``DemState``.

All rigid-body data is float64 (``wp.float64``, ``wp.vec2d``) on the solver's device; see
docs/dem.md for the table of arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from ..kernels.dem_contact import ShapeTable
from ..kernels.dem_integrate import Prescribed
from ..shapes import Disk, Polygon, Shape
from .bodies import MOTION_CODE, Body, Motion, Wall

__all__ = ["DemModel", "DemState", "ShapeInfo"]


@dataclass(frozen=True)
class ShapeInfo:
    """Host-side facts about one distinct shape, used by the time-step estimate."""

    shape: Shape
    bounding_radius: float
    face_stiffness_factor: float
    """sigma = max over contact triangles of 3 L / H (L the outer edge, H the centroid's distance to it):
    a face contact of overlap depth delta against a flat wall gives at most ``kp sigma delta``."""


def _shape_arrays(shapes: list[Shape]):
    kind, radius, tri_start, tri_count, vert_start, vert_count = [], [], [], [], [], []
    ta, tb, tc, tcen, trad, verts = [], [], [], [], [], []
    infos = []
    for s in shapes:
        if isinstance(s, Disk):
            kind.append(0)
            radius.append(s.radius)
            tri_start.append(len(ta))
            tri_count.append(0)
            vert_start.append(len(verts))
            vert_count.append(0)
            infos.append(ShapeInfo(s, s.radius, 0.0))
            continue
        assert isinstance(s, Polygon)
        kind.append(1)
        radius.append(s.bounding_radius)
        tris = s.contact_triangles
        tri_start.append(len(ta))
        tri_count.append(len(tris))
        sigma = 0.0
        for a, b, c in tris:
            ctr = (a + b + c) / 3.0
            ta.append(a)
            tb.append(b)
            tc.append(c)
            tcen.append(ctr)
            trad.append(max(np.linalg.norm(a - ctr), np.linalg.norm(b - ctr), np.linalg.norm(c - ctr)))
            edge = float(np.linalg.norm(c - b))
            height = abs(float((b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0])) / edge
            sigma = max(sigma, 3.0 * edge / height)
        vert_start.append(len(verts))
        vert_count.append(len(s.vertices))
        verts.extend(s.vertices)
        infos.append(ShapeInfo(s, s.bounding_radius, sigma))
    return (kind, radius, tri_start, tri_count, ta, tb, tc, tcen, trad, vert_start, vert_count, verts), infos


class DemModel:
    """Static data of a DEM scene on one device (built once; never changes during a run).

    Per body (length ``body_count``): ``mass``, ``inv_mass`` (0 for fixed and prescribed bodies),
    ``inertia``, ``inv_inertia`` (0 also for bodies whose rotation is locked), ``shape_id``,
    ``bound_radius``, ``motion`` (0 free, 1 fixed, 2 prescribed, 3 mounted), ``damping``,
    ``angular_damping``, ``mount_anchor``, ``mount_k``, ``mount_c`` (zeros unless mounted),
    ``presc_index`` (row in ``presc``, -1 otherwise). Index lists: ``dyn_ids`` (free and mounted:
    the bodies Newton's law moves), ``moving_ids`` (dyn_ids then prescribed).
    Shapes: ``shapes`` (a ShapeTable struct). Walls: ``wall_point``, ``wall_normal`` (into the domain).
    """

    def __init__(self, bodies: list[Body], walls: list[Wall], device, t0: float = 0.0):
        self.device = wp.get_device(device)
        self.bodies = list(bodies)
        self.walls = list(walls)
        n = len(self.bodies)
        self.body_count = n
        self.wall_count = len(self.walls)
        distinct: list[Shape] = []
        index: dict = {}
        shape_id = np.zeros(n, dtype=np.int32)
        for b, body in enumerate(self.bodies):
            key = body.shape
            if key not in index:
                index[key] = len(distinct)
                distinct.append(key)
            shape_id[b] = index[key]
        arrays, self.shape_infos = _shape_arrays(distinct)
        self.distinct_shapes = distinct
        d = self.device
        (kind, radius, tri_start, tri_count, ta, tb, tc, tcen, trad, vert_start, vert_count, verts) = arrays

        def v2(a):
            a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
            if len(a) == 0:
                a = np.zeros((1, 2))
            return wp.array(a, dtype=wp.vec2d, device=d)

        def f64(a):
            a = np.asarray(a, dtype=np.float64).reshape(-1)
            return wp.array(a if len(a) else np.zeros(1), dtype=wp.float64, device=d)

        def i32(a):
            a = np.asarray(a, dtype=np.int32).reshape(-1)
            return wp.array(a if len(a) else np.zeros(1, np.int32), dtype=wp.int32, device=d)

        st = ShapeTable()
        st.kind = i32(kind)
        st.radius = f64(radius)
        st.tri_start = i32(tri_start)
        st.tri_count = i32(tri_count)
        st.tri_a, st.tri_b, st.tri_c, st.tri_center = v2(ta), v2(tb), v2(tc), v2(tcen)
        st.tri_radius = f64(trad)
        st.vert_start = i32(vert_start)
        st.vert_count = i32(vert_count)
        st.verts = v2(verts)
        self.shapes = st

        mass = np.array([b.mass for b in self.bodies], dtype=np.float64)
        inertia = np.array([b.inertia for b in self.bodies], dtype=np.float64)
        motion = np.array([MOTION_CODE[b.motion] for b in self.bodies], dtype=np.int32)
        dynamic = np.isin(motion, [MOTION_CODE[Motion.FREE], MOTION_CODE[Motion.MOUNTED]])
        rot_locked = np.array(
            [b.motion is Motion.MOUNTED and not b.mount.rotate for b in self.bodies], dtype=bool
        )
        inv_mass = np.where(dynamic, 1.0 / mass, 0.0)
        inv_inertia = np.where(dynamic & ~rot_locked, 1.0 / inertia, 0.0)
        bound = np.array([b.shape.bounding_radius for b in self.bodies], dtype=np.float64)
        anchor = np.zeros((n, 2))
        mk = np.zeros((n, 2))
        mc = np.zeros((n, 2))
        presc_index = -np.ones(n, dtype=np.int32)
        presc_rows = []
        for b, body in enumerate(self.bodies):
            if body.motion is Motion.MOUNTED:
                m = body.mount
                anchor[b] = m.anchor if m.anchor is not None else body.position
                mk[b] = m.stiffness
                mc[b] = m.damping
            elif body.motion is Motion.PRESCRIBED:
                p = body.prescribed
                row = Prescribed()
                row.x0 = wp.vec2d(*body.position)
                row.v0 = wp.vec2d(*p.velocity)
                row.amp = wp.vec2d(*p.amplitude)
                row.freq = p.frequency
                row.phase = p.phase
                row.t0 = t0
                row.theta0 = body.angle
                row.w0 = p.angular_velocity
                row.wamp = p.angular_amplitude
                row.wfreq = p.angular_frequency
                row.wphase = p.angular_phase
                presc_index[b] = len(presc_rows)
                presc_rows.append(row)
        if not presc_rows:
            presc_rows.append(Prescribed())
        self.mass_np = mass
        self.inertia_np = inertia
        self.inv_mass_np = inv_mass
        self.inv_inertia_np = inv_inertia
        self.motion_np = motion
        self.bound_np = bound
        self.shape_id_np = shape_id
        self.mount_k_np = mk
        self.mount_anchor_np = anchor
        self.mount_c_np = mc
        self.mass = f64(mass)
        self.inertia = f64(inertia)
        self.inv_mass = f64(inv_mass)
        self.inv_inertia = f64(inv_inertia)
        self.shape_id = i32(shape_id)
        self.bound_radius = f64(bound)
        self.motion = i32(motion)
        self.damping = f64([b.damping for b in self.bodies])
        self.angular_damping = f64([b.angular_damping for b in self.bodies])
        self.mount_anchor = v2(anchor)
        self.mount_k = v2(mk)
        self.mount_c = v2(mc)
        self.presc_index = i32(presc_index)
        self.presc = wp.array(presc_rows, dtype=Prescribed, device=d)
        dyn_ids = np.nonzero(dynamic)[0].astype(np.int32)
        presc_ids = np.nonzero(motion == MOTION_CODE[Motion.PRESCRIBED])[0].astype(np.int32)
        self.dyn_count = len(dyn_ids)
        self.moving_count = len(dyn_ids) + len(presc_ids)
        self.dyn_ids_np = dyn_ids
        self.dyn_ids = i32(dyn_ids)
        self.moving_ids = i32(np.concatenate([dyn_ids, presc_ids]))
        self.wall_point = v2([w.point for w in self.walls])
        self.wall_normal = v2([w.normal for w in self.walls])
        self.r_max = float(bound.max()) if n else 0.0

    def body_label(self, b: int) -> str:
        name = self.bodies[b].name
        return f"body {b} ('{name}')" if name else f"body {b}"


class DemState:
    """Time-varying DEM data (device arrays). ``x`` position of the centroid (m), ``theta`` angle (rad),
    ``v`` (m/s), ``omega`` (rad/s), ``force``/``torque`` the total force (N/m) and torque (N m/m) at the
    current time (the next step's first half-kick uses them), ``contact_force``/``contact_torque`` their
    contact part (walls included), inputs ``fluid_force``/``fluid_torque`` (written by the fluid coupling)
    and ``external_force``/``external_torque`` (user loads), ``time`` (1 element, s), and the contact
    history: per body a row of ``max_pairs`` slots (``pair_count``, ``pair_j``, ``pair_ft`` = the
    tangential spring force along t = perp(n) of pair (i, j > i), ``pair_energy``, ``pair_overlap``) and
    per (body, wall) ``wall_ft``, ``wall_energy``, ``wall_overlap``."""

    SAVED = ("x", "theta", "v", "omega", "force", "torque", "contact_force", "contact_torque", "time",
             "pair_count", "pair_j", "pair_ft", "wall_ft", "x_build")

    def __init__(self, model: DemModel, max_pairs: int):
        d = model.device
        n = max(model.body_count, 1)
        nw = max(model.wall_count, 1)
        self.max_pairs = max_pairs
        bodies = model.bodies
        x = np.array([b.position for b in bodies], dtype=np.float64).reshape(-1, 2)
        v = np.array([b.velocity for b in bodies], dtype=np.float64).reshape(-1, 2)
        # prescribed bodies start with their prescribed velocity; fixed bodies at rest
        for k, b in enumerate(bodies):
            if b.motion is Motion.PRESCRIBED:
                vel, w = b.prescribed.velocity_at(0.0)
                v[k] = vel
            elif b.motion is Motion.FIXED:
                v[k] = 0.0
        omega = np.array(
            [
                b.prescribed.velocity_at(0.0)[1] if b.motion is Motion.PRESCRIBED
                else 0.0 if b.motion is Motion.FIXED else b.angular_velocity
                for b in bodies
            ],
            dtype=np.float64,
        )
        self.x = wp.array(x if len(x) else np.zeros((1, 2)), dtype=wp.vec2d, device=d)
        self.theta = wp.array(np.array([b.angle for b in bodies] or [0.0]), dtype=wp.float64, device=d)
        self.v = wp.array(v if len(v) else np.zeros((1, 2)), dtype=wp.vec2d, device=d)
        self.omega = wp.array(omega if len(omega) else np.zeros(1), dtype=wp.float64, device=d)
        for name in ("force", "contact_force", "fluid_force", "external_force", "x_build"):
            setattr(self, name, wp.zeros(n, dtype=wp.vec2d, device=d))
        for name in ("torque", "contact_torque", "fluid_torque", "external_torque"):
            setattr(self, name, wp.zeros(n, dtype=wp.float64, device=d))
        self.time = wp.zeros(1, dtype=wp.float64, device=d)
        self.pair_count = wp.zeros(n, dtype=wp.int32, device=d)
        self.pair_j = wp.full(n * max_pairs, -1, dtype=wp.int32, device=d)
        for name in ("pair_ft", "pair_energy", "pair_overlap"):
            setattr(self, name, wp.zeros(n * max_pairs, dtype=wp.float64, device=d))
        for name in ("wall_ft", "wall_energy", "wall_overlap"):
            setattr(self, name, wp.zeros(n * nw, dtype=wp.float64, device=d))

    def copy_from(self, other: "DemState") -> None:
        """Copy the evolving part (pose, velocity, forces, time, contact history) from ``other``.

        Device-to-device copies only: safe inside a captured graph.
        """
        for name in self.SAVED:
            wp.copy(getattr(self, name), getattr(other, name))
