"""Immersed bodies and their markers: the static :class:`IBMBodies` and the time-varying :class:`BodyState`.

Bodies are the DEM's :class:`rcfdem_warp.dem.bodies.Body` specs (shape, density, pose, motion), so a
scene describes a body once for both methods. The IBM stepper moves fixed and prescribed bodies
itself; free bodies (a later issue) are moved by the DEM, which writes the same float64 state arrays
(``x`` vec2d, ``theta``, ``v`` vec2d, ``omega``) that the markers are placed from: a
:class:`rcfdem_warp.dem.model.DemState` can stand in for :class:`BodyState` (it has the same names,
and ``fluid_force``/``fluid_torque`` for the result).

Markers (flat over all bodies, in body coordinates, moved with the body every step) come from
``shape.outline_points(spacing, retract)`` with ``spacing = marker_spacing * h`` and
``retract = retraction * h``; each has the volume ``dV = arc length x h`` (Uhlmann 2005).

Checks before a run (ConfigError): bodies overlapping each other, outside the domain or crossing a
side, and markers whose delta support reaches outside the grid's uniform core (also along a
prescribed trajectory, sampled up to the end time).
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from rcfdem_warp.kernels import ibm_forces as KFo
from rcfdem_warp.kernels.dem_integrate import Prescribed

from ..bodies import MOTION_CODE, Body, Motion
from ..errors import ConfigError
from ..grid import Grid
from ..shapes import Disk, Polygon, Shape
from .lattice import UniformRegion, uniform_region
from .settings import DELTA_HALF_WIDTH, IBMSettings

__all__ = ["IBMBodies", "BodyState", "check_bodies", "body_outline"]

IBM_MOTIONS = (Motion.FIXED, Motion.PRESCRIBED)


def _label(k: int, body: Body) -> str:
    return f"body {k} ('{body.name}')" if body.name else f"body {k}"


def body_outline(shape: Shape, n_disk: int = 128) -> np.ndarray:
    """Closed outline of a shape in body coordinates (polygon vertices, or n_disk points on a circle)."""
    if isinstance(shape, Disk):
        t = 2 * math.pi * np.arange(n_disk) / n_disk
        return shape.radius * np.stack([np.cos(t), np.sin(t)], axis=1)
    return np.asarray(shape.vertices)


def _pose_at(body: Body, tau: float) -> tuple[np.ndarray, float]:
    if body.motion is Motion.PRESCRIBED:
        dx, dth = body.prescribed.displacement_at(tau)
        return np.asarray(body.position) + dx, body.angle + dth
    return np.asarray(body.position, dtype=np.float64), body.angle


def _dense_outline(shape: Shape, spacing: float) -> np.ndarray:
    return shape.outline_points(spacing).points


def _overlap(a: Body, pa, tha, b: Body, pb, thb) -> bool:
    ra, rb = a.shape.bounding_radius, b.shape.bounding_radius
    d = float(np.linalg.norm(np.asarray(pa) - np.asarray(pb)))
    if d >= ra + rb:
        return False
    if isinstance(a.shape, Disk) and isinstance(b.shape, Disk):
        return d < ra + rb
    spacing = min(ra, rb) / 64.0
    for s, ps, ths, o, po, tho in ((a, pa, tha, b, pb, thb), (b, pb, thb, a, pa, tha)):
        world = s.shape.world_points(_dense_outline(s.shape, spacing), ps, ths)
        c, sn = math.cos(tho), math.sin(tho)
        local = (world - np.asarray(po)) @ np.array([[c, -sn], [sn, c]])
        if np.any(o.shape.contains(local)):
            return True
    return False


def _touching_pairs(bodies: list[Body]) -> set[tuple[int, int]]:
    """Pairs (a < b) whose bounding circles overlap at their initial poses, by sweeping the circles sorted by
    their lowest x: O(n log n + pairs), where every pair would take minutes at 10,000 bodies."""
    if len(bodies) < 2:
        return set()
    c = np.array([_pose_at(b, 0.0)[0] for b in bodies], dtype=np.float64)
    r = np.array([b.shape.bounding_radius for b in bodies], dtype=np.float64)
    order = np.argsort(c[:, 0] - r, kind="stable")
    lo = (c[:, 0] - r)[order]
    pairs = set()
    for i, a in enumerate(order):
        end = int(np.searchsorted(lo, c[a, 0] + r[a], side="left"))
        if end <= i + 1:
            continue
        cand = order[i + 1:end]
        near = np.hypot(c[cand, 0] - c[a, 0], c[cand, 1] - c[a, 1]) < r[cand] + r[a]
        pairs.update((min(int(a), int(b)), max(int(a), int(b))) for b in cand[near])
    return pairs


def _trajectory_times(body: Body, t0: float, end_time: float | None, h: float) -> np.ndarray:
    if body.motion is not Motion.PRESCRIBED or end_time is None or end_time <= t0:
        return np.zeros(1)
    p = body.prescribed
    speed = float(np.linalg.norm(p.velocity) + np.linalg.norm(p.amplitude)
                  + (abs(p.angular_velocity) + abs(p.angular_amplitude)) * body.shape.bounding_radius)
    n = int(np.clip(math.ceil((end_time - t0) * speed / (0.5 * h)) + 1, 2, 4000))
    f = max(p.frequency, p.angular_frequency)
    if f > 0:
        n = max(n, min(4000, int(math.ceil((end_time - t0) * f / (2 * math.pi) * 32)) + 1))
    return np.linspace(0.0, end_time - t0, n)


def check_bodies(bodies: list[Body], grid: Grid, region: UniformRegion, settings: IBMSettings,
                 t0: float = 0.0, end_time: float | None = None, motions=IBM_MOTIONS) -> None:
    """Raise ConfigError for bodies the IBM cannot run (see the module docstring)."""
    ax, ay = grid.ax, grid.ay
    x0, x1, y0, y1 = ax.faces[0], ax.faces[-1], ay.faces[0], ay.faces[-1]
    h = region.h
    w = DELTA_HALF_WIDTH[settings.delta]
    for k, body in enumerate(bodies):
        if not isinstance(body, Body):
            raise ConfigError(f"bodies[{k}] = {body!r} is not allowed: an rcfdem_warp.dem.bodies.Body")
        if body.motion not in motions:
            raise ConfigError(
                f"{_label(k, body)}: motion = {body.motion.value!r} is not allowed with the immersed boundary "
                "stepper: fixed or prescribed (free and mounted bodies need the coupled fluid-DEM stepper)")
    for k, body in enumerate(bodies):
        lab = _label(k, body)
        outline = body_outline(body.shape)
        for tau in _trajectory_times(body, t0, end_time, h):
            pos, th = _pose_at(body, float(tau))
            when = "" if tau == 0 else f" at t = {t0 + tau:.6g} s of its prescribed motion"
            pts = body.shape.world_points(outline, pos, th)
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            if hi[0] <= x0 or lo[0] >= x1 or hi[1] <= y0 or lo[1] >= y1:
                raise ConfigError(
                    f"{lab}: position = {tuple(np.round(pos, 12))}{when} is not allowed: the body lies outside "
                    f"the domain [{x0:.6g}, {x1:.6g}] x [{y0:.6g}, {y1:.6g}] m")
            if lo[0] <= x0 or hi[0] >= x1 or lo[1] <= y0 or hi[1] >= y1:
                raise ConfigError(
                    f"{lab}: position = {tuple(np.round(pos, 12))}{when} is not allowed: the body overlaps a "
                    f"domain side (its extent is [{lo[0]:.6g}, {hi[0]:.6g}] x [{lo[1]:.6g}, {hi[1]:.6g}] m, the "
                    f"domain [{x0:.6g}, {x1:.6g}] x [{y0:.6g}, {y1:.6g}] m)")
            mk = body.shape.outline_points(settings.marker_spacing * h, settings.retraction * h).points
            mpts = body.shape.world_points(mk, pos, th)
            fits = region.fits(mpts, w)
            if not np.all(fits):
                bad = mpts[int(np.argmin(fits))]
                xr, yr = region.x_range, region.y_range
                raise ConfigError(
                    f"{lab}: position = {tuple(np.round(pos, 12))}{when} is not allowed: marker at "
                    f"({bad[0]:.6g}, {bad[1]:.6g}) m has its {settings.delta.value} delta support ({w:g} h) "
                    f"outside the grid's uniform core [{xr[0]:.6g}, {xr[1]:.6g}] x [{yr[0]:.6g}, {yr[1]:.6g}] m "
                    f"(h = {h:.6g} m) or within one cell of a domain side: enlarge the uniform core "
                    "(StretchedAxis core_lo/core_hi) or move the body")
    # overlaps (initial poses; prescribed bodies against fixed ones along their trajectories)
    fixed = [k for k, b in enumerate(bodies) if b.motion is Motion.FIXED]
    prescribed = [k for k, b in enumerate(bodies) if b.motion is Motion.PRESCRIBED]
    swept = {(min(a, b), max(a, b)) for a in fixed for b in prescribed}
    for a, b in sorted(swept | _touching_pairs(bodies)):
        A, B = bodies[a], bodies[b]
        times = np.zeros(1)
        if (a, b) in swept:
            times = np.union1d(_trajectory_times(A, t0, end_time, h), _trajectory_times(B, t0, end_time, h))
        for tau in times:
            pa, ta = _pose_at(A, float(tau))
            pb, tb = _pose_at(B, float(tau))
            if _overlap(A, pa, ta, B, pb, tb):
                when = "" if tau == 0 else f" at t = {t0 + tau:.6g} s"
                raise ConfigError(
                    f"{_label(a, A)} at {tuple(np.round(pa, 12))} and {_label(b, B)} at "
                    f"{tuple(np.round(pb, 12))} overlap{when}: bodies must not overlap (move one of them)")


class IBMBodies:
    """Static data of the immersed bodies on one device (built once per run)."""

    def __init__(self, bodies: list[Body], grid: Grid, settings: IBMSettings, device, t0: float = 0.0,
                 end_time: float | None = None, motions=IBM_MOTIONS):
        self.device = d = wp.get_device(device)
        self.bodies = list(bodies)
        if not self.bodies:
            raise ConfigError("bodies = () is not allowed: the immersed boundary stepper needs at least one body")
        self.settings = settings
        self.region = uniform_region(grid)
        check_bodies(self.bodies, grid, self.region, settings, t0, end_time, motions)
        h = self.h = self.region.h
        self.count = n = len(self.bodies)

        # markers
        locals_, normals, weights, owner, offsets = [], [], [], [], [0]
        for k, body in enumerate(self.bodies):
            out = body.shape.outline_points(settings.marker_spacing * h, settings.retraction * h)
            locals_.append(np.asarray(out.points))
            normals.append(np.asarray(out.normals))
            weights.append(np.asarray(out.weights) * h)
            owner.append(np.full(len(out.points), k, dtype=np.int32))
            offsets.append(offsets[-1] + len(out.points))
        self.marker_local_np = np.concatenate(locals_)
        self.marker_normal_np = np.concatenate(normals)
        self.marker_weight_np = np.concatenate(weights)
        self.marker_body_np = np.concatenate(owner)
        self.marker_offsets = np.array(offsets)
        self.marker_count = len(self.marker_weight_np)
        self.m_local = wp.array(self.marker_local_np, dtype=wp.vec2d, device=d)
        self.m_weight = wp.array(self.marker_weight_np, dtype=wp.float64, device=d)
        self.m_body = wp.array(self.marker_body_np, dtype=wp.int32, device=d)

        # per body
        self.area_np = np.array([b.shape.area for b in self.bodies])
        self.polar_np = np.array([b.shape.polar_moment_per_density for b in self.bodies])
        self.area = wp.array(self.area_np, dtype=wp.float64, device=d)
        self.polar = wp.array(self.polar_np, dtype=wp.float64, device=d)
        self.motion_np = np.array([MOTION_CODE[b.motion] for b in self.bodies], dtype=np.int32)
        self.motion = wp.array(self.motion_np, dtype=wp.int32, device=d)
        presc_index = -np.ones(n, dtype=np.int32)
        rows = []
        for k, body in enumerate(self.bodies):
            if body.motion is Motion.PRESCRIBED:
                p = body.prescribed
                row = Prescribed()
                row.x0 = wp.vec2d(*body.position)
                row.v0 = wp.vec2d(*p.velocity)
                row.amp = wp.vec2d(*p.amplitude)
                row.freq, row.phase, row.t0 = p.frequency, p.phase, float(t0)
                row.theta0 = body.angle
                row.w0, row.wamp, row.wfreq, row.wphase = (p.angular_velocity, p.angular_amplitude,
                                                           p.angular_frequency, p.angular_phase)
                presc_index[k] = len(rows)
                rows.append(row)
        if not rows:
            rows.append(Prescribed())
        self.presc_index = wp.array(presc_index, dtype=wp.int32, device=d)
        self.presc = wp.array(rows, dtype=Prescribed, device=d)
        self.any_prescribed = bool(np.any(presc_index >= 0))

        # shapes (volume fraction)
        kind, radius, vstart, vcount, verts = [], [], [], [], []
        for body in self.bodies:
            s = body.shape
            if isinstance(s, Disk):
                kind.append(0)
                radius.append(s.radius)
                vstart.append(len(verts))
                vcount.append(0)
            else:
                assert isinstance(s, Polygon)
                kind.append(1)
                radius.append(s.bounding_radius)
                vstart.append(len(verts))
                vcount.append(len(s.vertices))
                verts.extend(np.asarray(s.vertices))
        sh = KFo.BodyShapes()
        sh.kind = wp.array(np.array(kind, dtype=np.int32), dtype=wp.int32, device=d)
        sh.radius = wp.array(np.array(radius), dtype=wp.float64, device=d)
        sh.vert_start = wp.array(np.array(vstart, dtype=np.int32), dtype=wp.int32, device=d)
        sh.vert_count = wp.array(np.array(vcount, dtype=np.int32), dtype=wp.int32, device=d)
        sh.verts = wp.array(np.array(verts if verts else np.zeros((1, 2))), dtype=wp.vec2d, device=d)
        self.shapes = sh
        r_max = max(b.shape.bounding_radius for b in self.bodies)
        self.nbox = int(math.ceil(2 * r_max / h)) + 6

        self.lat_u = self.region.lat_u.to_device()
        self.lat_v = self.region.lat_v.to_device()

    def body_label(self, k: int) -> str:
        return _label(k, self.bodies[k])

    def marker_slice(self, k: int) -> slice:
        return slice(int(self.marker_offsets[k]), int(self.marker_offsets[k + 1]))

    def initial_state_arrays(self):
        x = np.array([b.position for b in self.bodies], dtype=np.float64)
        th = np.array([b.angle for b in self.bodies], dtype=np.float64)
        v = np.zeros((self.count, 2))
        w = np.zeros(self.count)
        for k, b in enumerate(self.bodies):
            if b.motion is Motion.PRESCRIBED:
                vel, om = b.prescribed.velocity_at(0.0)
                v[k], w[k] = vel, om
        return x, th, v, w


class BodyState:
    """Time-varying body data (float64 device arrays): pose and velocity at the current time, the
    velocity of the previous step (``v_prev``, ``omega_prev``), and the hydrodynamic force and torque
    on each body (``fluid_force`` N/m, ``fluid_torque`` N m/m) of the last step."""

    SAVED = ("x", "theta", "v", "omega", "v_prev", "omega_prev", "fluid_force", "fluid_torque")

    def __init__(self, model: IBMBodies):
        d = model.device
        x, th, v, w = model.initial_state_arrays()
        self.x = wp.array(x, dtype=wp.vec2d, device=d)
        self.theta = wp.array(th, dtype=wp.float64, device=d)
        self.v = wp.array(v, dtype=wp.vec2d, device=d)
        self.omega = wp.array(w, dtype=wp.float64, device=d)
        self.v_prev = wp.array(v, dtype=wp.vec2d, device=d)
        self.omega_prev = wp.array(w, dtype=wp.float64, device=d)
        self.fluid_force = wp.zeros(model.count, dtype=wp.vec2d, device=d)
        self.fluid_torque = wp.zeros(model.count, dtype=wp.float64, device=d)

    def copy_from(self, other: "BodyState") -> None:
        for name in self.SAVED:
            wp.copy(getattr(self, name), getattr(other, name))
