"""Device arrays of the DEM: the static ``DemModel`` and the time-varying ``DemState``.

All rigid-body data is float64 (``wp.float64``, ``wp.vec2d``) on the solver's device; see
docs/dem.md for the table of arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from ..kernels.dem_contact import ShapeTable
from ..kernels.dem_integrate import Prescribed
from ..errors import ConfigError
from ..shapes import Disk, Polygon, Shape
from ..bodies import MOTION_CODE, Body, Motion
from .bodies import BodyGroup, Wall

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
    ``presc_index`` (row in ``presc``, -1 otherwise), ``release`` (free and mounted bodies stay in
    place until this time, s). Index lists: ``dyn_ids`` (free and mounted:
    the bodies Newton's law moves), ``moving_ids`` (dyn_ids then prescribed).
    Shapes: ``shapes`` (a ShapeTable struct). Walls: ``wall_point``, ``wall_normal`` (into the domain).
    Host copies with a ``_np`` suffix, and the initial state ``position0``, ``angle0``, ``velocity0``,
    ``omega0``.
    """

    def __init__(self, bodies: list, walls: list[Wall], device, t0: float = 0.0):
        self.device = wp.get_device(device)
        self.items = list(bodies)
        self.walls = list(walls)
        self.wall_count = len(self.walls)
        distinct: list[Shape] = []
        index: dict = {}

        def shape_index(shape):
            if shape not in index:
                index[shape] = len(distinct)
                distinct.append(shape)
            return index[shape]

        # columns, one block per item (a Body is a block of one)
        cols = {k: [] for k in ("sid", "rho", "x", "th", "v", "w", "motion", "c", "cw", "anchor", "mk", "mc", "lock",
                                "release")}
        presc_rows, presc_body = [], []
        self._labels: list[tuple[int, int, str, bool]] = []  # (start, count, name, is_group)
        n = 0
        for item in self.items:
            if isinstance(item, BodyGroup):
                m = len(item)
                sid = shape_index(item.shape)
                cols["sid"].append(np.full(m, sid))
                cols["rho"].append(np.full(m, item.density))
                cols["x"].append(item.positions)
                cols["th"].append(item.angles)
                cols["v"].append(item.velocities if item.motion is Motion.FREE else np.zeros((m, 2)))
                cols["w"].append(item.angular_velocities if item.motion is Motion.FREE else np.zeros(m))
                cols["motion"].append(np.full(m, MOTION_CODE[item.motion]))
                cols["c"].append(np.full(m, item.damping))
                cols["cw"].append(np.full(m, item.angular_damping))
                for k in ("anchor", "mk", "mc"):
                    cols[k].append(np.zeros((m, 2)))
                cols["lock"].append(np.zeros(m, dtype=bool))
                cols["release"].append(np.zeros(m))
                self._labels.append((n, m, item.name, True))
                n += m
                continue
            if not isinstance(item, Body):
                raise ConfigError(f"bodies: {item!r} is not allowed: must be a rcfdem_warp.dem.Body or BodyGroup")
            body = item
            v, w = np.array(body.velocity), body.angular_velocity
            anchor, mk, mc = np.zeros(2), np.zeros(2), np.zeros(2)
            if body.motion is Motion.PRESCRIBED:
                v, w = body.prescribed.velocity_at(0.0)
                presc_rows.append(self._prescribed_row(body, t0))
                presc_body.append(n)
            elif body.motion is Motion.FIXED:
                v, w = np.zeros(2), 0.0
            elif body.motion is Motion.MOUNTED:
                mt = body.mount
                anchor = np.array(mt.anchor if mt.anchor is not None else body.position)
                mk, mc = np.array(mt.stiffness), np.array(mt.damping)
            cols["sid"].append(np.array([shape_index(body.shape)]))
            cols["rho"].append(np.array([body.density]))
            cols["x"].append(np.array([body.position]))
            cols["th"].append(np.array([body.angle]))
            cols["v"].append(np.array([v], dtype=np.float64))
            cols["w"].append(np.array([w], dtype=np.float64))
            cols["motion"].append(np.array([MOTION_CODE[body.motion]]))
            cols["c"].append(np.array([body.damping]))
            cols["cw"].append(np.array([body.angular_damping]))
            cols["anchor"].append(anchor[None])
            cols["mk"].append(mk[None])
            cols["mc"].append(mc[None])
            cols["lock"].append(np.array([body.motion is Motion.MOUNTED and not body.mount.rotate]))
            cols["release"].append(np.array([body.release_time]))
            self._labels.append((n, 1, body.name, False))
            n += 1
        self.body_count = n
        col = {k: (np.concatenate(v) if v else np.zeros(0)) for k, v in cols.items()}
        for k in ("x", "v", "anchor", "mk", "mc"):
            col[k] = col[k].reshape(-1, 2)
        shape_id = col["sid"].astype(np.int32)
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

        area = np.array([sh.area for sh in distinct])
        polar = np.array([sh.polar_moment_per_density for sh in distinct])
        shape_bound = np.array([sh.bounding_radius for sh in distinct])
        self.shape_sigma_np = np.array([info.face_stiffness_factor for info in self.shape_infos])
        self.shape_is_disk_np = np.array([isinstance(sh, Disk) for sh in distinct])
        self.area_np = area[shape_id] if n else np.zeros(0)
        mass = col["rho"] * self.area_np
        inertia = col["rho"] * (polar[shape_id] if n else np.zeros(0))
        motion = col["motion"].astype(np.int32)
        dynamic = np.isin(motion, [MOTION_CODE[Motion.FREE], MOTION_CODE[Motion.MOUNTED]])
        inv_mass = np.where(dynamic, 1.0 / mass, 0.0)
        inv_inertia = np.where(dynamic & ~col["lock"].astype(bool), 1.0 / inertia, 0.0)
        bound = shape_bound[shape_id] if n else np.zeros(0)
        presc_index = -np.ones(n, dtype=np.int32)
        presc_index[np.array(presc_body, dtype=np.int64)] = np.arange(len(presc_body), dtype=np.int32)
        if not presc_rows:
            presc_rows.append(Prescribed())
        self.mass_np = mass
        self.inertia_np = inertia
        self.inv_mass_np = inv_mass
        self.inv_inertia_np = inv_inertia
        self.motion_np = motion
        self.bound_np = bound
        self.shape_id_np = shape_id
        self.damping_np = col["c"]
        self.mount_k_np = col["mk"]
        self.mount_c_np = col["mc"]
        self.mount_anchor_np = col["anchor"]
        self.position0 = col["x"]
        self.angle0 = col["th"]
        self.velocity0 = col["v"]
        self.omega0 = col["w"]
        self.mass = f64(mass)
        self.inertia = f64(inertia)
        self.inv_mass = f64(inv_mass)
        self.inv_inertia = f64(inv_inertia)
        self.shape_id = i32(shape_id)
        self.bound_radius = f64(bound)
        self.motion = i32(motion)
        self.damping = f64(col["c"])
        self.angular_damping = f64(col["cw"])
        self.mount_anchor = v2(col["anchor"])
        self.mount_k = v2(col["mk"])
        self.mount_c = v2(col["mc"])
        self.release_np = col["release"]
        self.release = f64(col["release"])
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

    @staticmethod
    def _prescribed_row(body: Body, t0: float) -> Prescribed:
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
        return row

    def body_label(self, b: int) -> str:
        """'body 12', "body 12 ('name')" or "body 12 ('grains[7]')" for messages."""
        for start, count, name, group in self._labels:
            if start <= b < start + count:
                if group:
                    return f"body {b} ('{name}[{b - start}]')"
                return f"body {b} ('{name}')" if name else f"body {b}"
        return f"body {b}"


class DemState:
    """Time-varying DEM data (device arrays). ``x`` position of the centroid (m), ``theta`` angle (rad),
    ``v`` (m/s), ``omega`` (rad/s), ``force``/``torque`` the total force (N/m) and torque (N m/m) at the
    current time, ``force_int``/``torque_int`` the part not from the inputs (contacts, gravity, damping,
    mount; the next step's first half-kick adds the inputs as they are then), ``contact_force``/``contact_torque`` their
    contact part (walls included), inputs ``fluid_force``/``fluid_torque`` (written by the fluid coupling)
    and ``external_force``/``external_torque`` (user loads), ``time`` (1 element, s), ``held`` (1 while a
    body waits for its release time), and the contact
    history: per body a row of ``max_pairs`` slots (``pair_count``, ``pair_j``, ``pair_ft`` = the
    tangential spring force along t = perp(n) of pair (i, j > i), ``pair_energy``, ``pair_overlap``) and
    per (body, wall) ``wall_ft``, ``wall_energy``, ``wall_overlap``."""

    SAVED = ("x", "theta", "v", "omega", "force", "torque", "force_int", "torque_int", "contact_force",
             "contact_torque", "time", "held",
             "pair_count", "pair_j", "pair_ft", "wall_ft", "x_build")

    def __init__(self, model: DemModel, max_pairs: int):
        d = model.device
        n = max(model.body_count, 1)
        nw = max(model.wall_count, 1)
        self.max_pairs = max_pairs
        x = model.position0
        v = model.velocity0
        omega = model.omega0
        self.x = wp.array(x if len(x) else np.zeros((1, 2)), dtype=wp.vec2d, device=d)
        self.theta = wp.array(model.angle0 if len(model.angle0) else np.zeros(1), dtype=wp.float64, device=d)
        self.v = wp.array(v if len(v) else np.zeros((1, 2)), dtype=wp.vec2d, device=d)
        self.omega = wp.array(omega if len(omega) else np.zeros(1), dtype=wp.float64, device=d)
        for name in ("force", "force_int", "contact_force", "fluid_force", "external_force", "x_build"):
            setattr(self, name, wp.zeros(n, dtype=wp.vec2d, device=d))
        for name in ("torque", "torque_int", "contact_torque", "fluid_torque", "external_torque"):
            setattr(self, name, wp.zeros(n, dtype=wp.float64, device=d))
        self.time = wp.zeros(1, dtype=wp.float64, device=d)
        self.held = wp.zeros(n, dtype=wp.int32, device=d)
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
