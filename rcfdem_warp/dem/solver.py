"""The DEM solver: velocity Verlet with a hash-grid broad phase, sub-cycled inside an outer step.

Typical use::

    solver = DemSolver(bodies, contact=ContactParams(kn=1e6, friction_angle=30, restitution=0.5),
                       walls=box_walls((0, 0), (1, 1)), device="cpu")
    for _ in range(steps):
        # a fluid coupling writes solver.state.fluid_force / fluid_torque here
        solver.advance(dt_outer)     # as many DEM sub-steps as stability needs

``advance`` makes no allocation and no host read-back, so it can run inside a graph capture
(``wp.ScopedCapture``), also inside a ``wp.capture_while`` body: the broad phase's spatial hash is two
kernels (``kernels/dem_cells.py``), not Warp's ``HashGrid``, whose build uploads its descriptor from
host memory, a copy CUDA does not allow in a conditional graph body. ``save(snapshot)`` / ``restore(snapshot)``
copy the evolving state on the device, for coupling iterations that repeat a step.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from ..errors import ConfigError, SimulationError
from ..kernels.dem_broadphase import dem_find_pairs
from ..kernels.dem_cells import CellGrid, cells_bin, cells_clear
from ..kernels.dem_contact import ContactParams as DeviceContactParams
from ..kernels.dem_contact import OVERLAP_SUMS, dem_pair_forces
from ..kernels.dem_integrate import (dem_choose_substeps, dem_contact_horizon, dem_drift, dem_kick, dem_reach,
                                     dem_set_scalar)
from ..kernels.dem_broadphase import BROAD_CHUNK
from ..kernels.dem_serial import dem_serial_steps
from ..launch import loop_flag
from ..bodies import Body
from .bodies import BodyGroup, Wall
from .materials import ContactLaw, ContactParams
from .model import DemModel, DemState
from .timestep import StableStep, stable_time_step

__all__ = ["BroadPhase", "DemSolver"]

log = logging.getLogger("rcfdem_warp.dem")
F64 = wp.float64
SERIAL_BODIES_CUDA = 64
"""On CUDA, up to this many bodies an adaptive pass runs all its DEM steps in one kernel
(``kernels/dem_serial.py``): its all-pairs work grows as n^2, a launched step costs four launches (the
64-disk bed at 480² in contact: 6.36 ms per coupled step against 8.92 launched, H200, docs/benchmarks.md)."""
SERIAL_BODIES_CPU = 64
"""On the CPU, where a launch's threads run one after the other anyway, the same one-kernel pass for
every scene without the spatial hash (``BroadPhase.all_pairs_below``): it saves the four launches of each
DEM step (docs/dem.md)."""
PASS_THREADS_CUDA = None
"""Threads of that kernel's one block on CUDA; None: ``auto_pass_threads``."""
POLYGON_PASS_THREADS = 256
"""Threads of the block in a scene with polygons, whose pair stage is split over triangle pairs."""


OVERLAP_LISTS = True
"""The split pair stage lists the triangle pairs (and polygons' wall triangles) that pass the cheap tests and
clips them in a stage of their own (``DemSolver.overlap_lists``)."""
CLIP_BY_KIND = True
"""The overlap lists' triangle pairs and wall triangles clipped by separate warps of the block
(``DemSolver.clip_by_kind``; in a bed of 64 squares ~10 and ~30 of them: a warp with both runs the two in turn)."""
OVERLAP_ITEMS_MAX = 1 << 20
"""Room for the overlapping triangle pairs of the pass's pair stage (int32 entries; the squares' bed lists ~100)."""


def auto_pass_threads(n_bodies: int, polygons: bool) -> int:
    """The block's threads: a warp per 32 bodies (one row of each stage per thread; a DKT pair gets the one
    warp that a one-thread block occupies too), ``POLYGON_PASS_THREADS`` with polygons (the triangle pairs of
    the pairs in contact, 16 for two squares, outnumber the rows)."""
    return POLYGON_PASS_THREADS if polygons else min(1024, 32 * max(1, -(-n_bodies // 32)))  # (a block's most)


@dataclass(frozen=True, kw_only=True)
class BroadPhase:
    """Broad-phase settings.

    The spatial hash's cell is ``2 R_max + skin`` (R_max the largest bounding radius) and body i asks
    for neighbours within ``R_i + R_max + skin``; a pair is a candidate when the bounding circles
    come within ``skin``. With ``rebuild_interval = 1`` (default) the hash and the pair list are
    rebuilt every DEM step and ``skin`` may be 0. With ``rebuild_interval = k > 1`` they are rebuilt
    every k steps (and at the start of every ``advance``), so ``skin`` must cover twice the distance
    any body travels in k steps; a device flag records a body that moved more than ``skin / 2``
    since the last rebuild, and :meth:`DemSolver.check` raises on it.
    """

    skin: float = 0.0
    """Extra reach of the candidate test (m), >= 0."""
    rebuild_interval: int = 1
    """Steps between rebuilds, >= 1."""
    max_pairs_per_body: int | None = None
    """Candidate slots per body (partners j > i); default from the size distribution (see _auto_slots)."""
    grid_dim: int | None = None
    """Hash cells per axis; default from the initial extent of the bodies."""
    cell_capacity: int | None = None
    """Bodies a hash cell holds; default from the size distribution (``_auto_cell_capacity``)."""
    all_pairs_below: int = 64
    """Up to this many bodies every pair is tested instead of binning them (cheaper for few bodies:
    docs/dem.md)."""

    def __post_init__(self):
        skin = float(self.skin)
        if not (math.isfinite(skin) and skin >= 0):
            raise ConfigError(f"broad_phase.skin = {self.skin!r} is not allowed: must be >= 0 (m)")
        object.__setattr__(self, "skin", skin)
        k = self.rebuild_interval
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise ConfigError(f"broad_phase.rebuild_interval = {k!r} is not allowed: must be an integer >= 1")
        if k > 1 and skin == 0.0:
            raise ConfigError(
                f"broad_phase.rebuild_interval = {k} needs a skin > 0 (m): the pair list must stay valid between rebuilds"
            )
        if self.max_pairs_per_body is not None and (
            not isinstance(self.max_pairs_per_body, (int, np.integer)) or self.max_pairs_per_body < 1
        ):
            raise ConfigError(
                f"broad_phase.max_pairs_per_body = {self.max_pairs_per_body!r} is not allowed: must be an integer >= 1"
            )
        if self.grid_dim is not None and (not isinstance(self.grid_dim, (int, np.integer)) or self.grid_dim < 1):
            raise ConfigError(f"broad_phase.grid_dim = {self.grid_dim!r} is not allowed: must be an integer >= 1")
        c = self.cell_capacity
        if c is not None and (isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 1):
            raise ConfigError(f"broad_phase.cell_capacity = {c!r} is not allowed: must be an integer >= 1")
        a = self.all_pairs_below
        if isinstance(a, bool) or not isinstance(a, (int, np.integer)) or a < 0:
            raise ConfigError(f"broad_phase.all_pairs_below = {a!r} is not allowed: must be an integer >= 0")


def _device_params(p: ContactParams) -> DeviceContactParams:
    d = DeviceContactParams()
    d.law = 1 if p.law is ContactLaw.HERTZ else 0
    d.kn = p.kn
    d.kp = p.kp
    d.kt = p.kt
    d.mu = p.mu
    d.zeta_disk = p.zeta_disk
    d.zeta_poly = p.zeta_linear
    d.zeta_t = p.zeta_t
    return d


def _auto_cell_capacity(model: DemModel, cell: float) -> int:
    """Bodies whose centroids a square cell of side ``cell`` can hold: they lie inside the cell grown by
    R_max on each side and barely overlap, so at most (cell + 2 R_max)^2 / A_min of them; 4 more for
    far cells that share the bucket."""
    k = math.ceil((cell + 2.0 * float(model.bound_np.max())) ** 2 / float(model.area_np.min()))
    return int(min(k + 4, 1024))


def _auto_slots(model: DemModel, skin: float) -> int:
    """Slots per body: how many bodies can have their centroid within reach of body i.

    A neighbour's centroid lies within D = R_i + R_max + skin of x_i, so the neighbour lies inside
    the circle of radius D + R_max; the bodies barely overlap, so at most area/A_min of them fit.
    """
    if model.body_count < 2:
        return 1
    areas = model.area_np
    r = model.bound_np
    reach = float(r.max()) * 3.0 + skin
    k = math.ceil(math.pi * reach**2 / float(areas.min()))
    return int(min(max(k, 4), 64))


class DemSolver:
    """Discrete element solver for disks and polygons (see the module docstring and docs/dem.md).

    Parameters
    ----------
    bodies: the rigid bodies (``rcfdem_warp.dem.Body``).
    contact: body-body contact parameters; ``wall_contact`` those of body-wall contacts (default: the same).
    walls: straight walls (``rcfdem_warp.dem.Wall``, ``box_walls``); fixed bodies also act as walls.
    gravity: (m/s^2).
    dt: fixed DEM step (s); must not exceed the stable limit. Default: ``safety`` times the limit.
    safety: fraction of the single-contact stability limit used when dt is automatic, in (0, 1].
    broad_phase: BroadPhase settings.
    max_initial_overlap: largest initial overlap allowed, as a fraction of the smaller bounding
        radius of the pair (or of the body, against a wall).
    use_graph: replay each DEM step from a captured Warp graph (CPU and CUDA) instead of launching
        its kernels from Python.
    dt_unlimited: the step to use when no contact or spring limits it (a coupled scene passes its
        largest fluid step); without it such a scene needs ``dt``.
    period: the domain's period along x and y (m; 0: not periodic). Contacts then act between a body
        and the nearest image of another (the unresolved mode's periodic boxes); the spatial hash's cell is
        widened so that each period is a whole number of cells (``_grid_dims``). Positions are not
        wrapped here: the caller keeps them in the box.
    serial_below: up to this many bodies, when every pair is tested (no spatial hash), ``run_adaptive``
        runs all the DEM steps of a pass in one kernel of one thread block instead of four launches per
        step (bit for bit the same on the CPU). Default: ``SERIAL_BODIES_CUDA`` on CUDA,
        ``SERIAL_BODIES_CPU`` on the CPU (docs/dem.md).
    pass_threads: the threads of that block on CUDA (1 to 1024; default ``auto_pass_threads``); the CPU
        runs it in one thread (unless ``wp.config.enable_cpu_blocks``: Warp's fibers, for the tests).
    """

    def __init__(
        self,
        bodies: list[Body],
        *,
        contact: ContactParams,
        walls: tuple[Wall, ...] | list[Wall] = (),
        wall_contact: ContactParams | None = None,
        gravity=(0.0, -9.81),
        device=None,
        dt: float | None = None,
        safety: float = 0.1,
        broad_phase: BroadPhase | None = None,
        max_initial_overlap: float = 0.01,
        use_graph: bool = False,
        dt_unlimited: float | None = None,
        period: tuple[float, float] = (0.0, 0.0),
        serial_below: int | None = None,
        pass_threads: int | None = None,
    ):
        bodies = list(bodies)
        for k, b in enumerate(bodies):
            if not isinstance(b, (Body, BodyGroup)):
                raise ConfigError(f"bodies[{k}] = {b!r} is not allowed: must be a rcfdem_warp.dem.Body or BodyGroup")
        if sum(len(b) if isinstance(b, BodyGroup) else 1 for b in bodies) == 0:
            raise ConfigError("bodies = [] is not allowed: the DEM needs at least one body")
        if not isinstance(contact, ContactParams):
            raise ConfigError(f"contact = {contact!r} is not allowed: must be a ContactParams")
        wall_contact = contact if wall_contact is None else wall_contact
        if not isinstance(wall_contact, ContactParams):
            raise ConfigError(f"wall_contact = {wall_contact!r} is not allowed: must be a ContactParams")
        walls = list(walls)
        for k, w in enumerate(walls):
            if not isinstance(w, Wall):
                raise ConfigError(f"walls[{k}] = {w!r} is not allowed: must be a rcfdem_warp.dem.Wall")
        g = np.asarray(gravity, dtype=np.float64).reshape(-1)
        if g.shape != (2,) or not np.all(np.isfinite(g)):
            raise ConfigError(f"gravity = {gravity!r} is not allowed: must be a pair of finite numbers (m/s^2)")
        safety = float(safety)
        if not (0.0 < safety <= 1.0):
            raise ConfigError(f"safety = {safety!r} is not allowed: must be in (0, 1]")
        if not (math.isfinite(float(max_initial_overlap)) and max_initial_overlap >= 0):
            raise ConfigError(f"max_initial_overlap = {max_initial_overlap!r} is not allowed: must be >= 0")
        self.broad_phase = broad_phase or BroadPhase()
        if not isinstance(self.broad_phase, BroadPhase):
            raise ConfigError(f"broad_phase = {broad_phase!r} is not allowed: must be a BroadPhase")
        self.contact = contact
        self.wall_contact = wall_contact
        self.gravity = (float(g[0]), float(g[1]))
        self.device = wp.get_device(device)
        self.model = DemModel(bodies, walls, self.device)
        m = self.model

        self.stable: StableStep = stable_time_step(m, contact, wall_contact)
        if dt is None and not math.isfinite(self.stable.dt) and dt_unlimited is not None:
            dt = float(dt_unlimited)  # nothing limits the step: the caller's (e.g. the fluid step)
        if dt is None:
            if not math.isfinite(self.stable.dt):
                raise ConfigError(
                    "dt = None is not allowed here: nothing limits the step (no contact or spring can act); give dt"
                )
            self.dt_max = safety * self.stable.dt
            self.fixed_dt = False
        else:
            dt = float(dt)
            if not (math.isfinite(dt) and dt > 0):
                raise ConfigError(f"dt = {dt!r} is not allowed: must be > 0 (s)")
            if dt > self.stable.dt:
                raise ConfigError(
                    f"dt = {dt:g} s is not allowed: it exceeds the stable limit {self.stable.dt:.4g} s set by "
                    f"{m.body_label(self.stable.body)} through {self.stable.reason}"
                )
            self.dt_max = dt
            self.fixed_dt = True

        n = m.body_count
        self.max_pairs = self.broad_phase.max_pairs_per_body or _auto_slots(m, self.broad_phase.skin)
        self.state = DemState(m, self.max_pairs)
        d = self.device
        self._pairs_enabled = n >= 2 and m.dyn_count >= 1
        self._dparams = _device_params(contact)
        self._dwall = _device_params(wall_contact)
        self._chunk = (lambda k: max(k, 1)) if d.is_cpu else (lambda k: 1)
        self._dt_arr = wp.zeros(1, dtype=wp.float64, device=d)
        self._dt_value = None
        self.flags = wp.zeros(4, dtype=wp.int32, device=d)
        self._near = wp.zeros(1, dtype=wp.int32, device=d)  # run_adaptive: a contact may begin this step
        self._reach = wp.zeros(max(n, 1), dtype=wp.float64, device=d)  # how far each body can move in a step
        self._reach_max = wp.zeros(1, dtype=wp.float64, device=d)
        self._loop = wp.zeros(2, dtype=wp.int32, device=d)  # run_adaptive: [continue, steps left]
        self._loop_flag = loop_flag(self._loop)
        free = stable_time_step(m, contact, wall_contact, contacts=False).dt
        self.dt_free = min(safety * free, 1e300) if math.isfinite(free) else 1e300
        """The step while no contact acts (``safety`` times the mount and dashpot limit; 1e300 if none)."""
        # scratch of the broad phase (new rows before the history merge)
        self._new_count = wp.zeros(max(n, 1), dtype=wp.int32, device=d)
        self._new_pair = wp.full(max(n, 1) * self.max_pairs, -1, dtype=wp.int32, device=d)
        self._new_ft = wp.zeros(max(n, 1) * self.max_pairs, dtype=wp.float64, device=d)
        self.cell = 2.0 * m.r_max + self.broad_phase.skin
        # periodic axes (the fluid domain's period, 0: none): contacts with the nearest image
        per = tuple(float(p) for p in period)
        if len(per) != 2 or not all(math.isfinite(p) and p >= 0 for p in per):
            raise ConfigError(f"period = {period!r} is not allowed: two lengths >= 0 (m; 0: not periodic)")
        self._period = wp.vec2d(*per)
        dims = None
        if not n <= self.broad_phase.all_pairs_below:
            dims = self._grid_dims(np.asarray(m.position0)[:n], per)
        self._all_pairs = dims is None
        self.cells = CellGrid()
        """The spatial hash (``cells.active`` = 0: every pair is tested)."""
        self.cells.active = 0
        self.cells.inv_cell, self.cells.dim_x, self.cells.dim_y, self.cells.cap = 1.0, 1, 1, 1
        if self._pairs_enabled and not self._all_pairs:
            self.grid_dim = dims
            cap = self.broad_phase.cell_capacity or _auto_cell_capacity(m, self.cell)
            self.cells.active = 1
            self.cells.inv_cell, self.cells.dim_x, self.cells.dim_y, self.cells.cap = 1.0 / self.cell, dims[0], dims[1], cap
        cells = self.cells.dim_x * self.cells.dim_y
        self.cells.count = wp.zeros(cells, dtype=wp.int32, device=d)
        self.cells.bodies = wp.zeros(cells * self.cells.cap, dtype=wp.int32, device=d)
        if serial_below is None:
            serial_below = SERIAL_BODIES_CPU if d.is_cpu else SERIAL_BODIES_CUDA
        if isinstance(serial_below, bool) or not isinstance(serial_below, (int, np.integer)) or serial_below < 0:
            raise ConfigError(f"serial_below = {serial_below!r} is not allowed: must be an integer >= 0 (bodies)")
        self.serial = self._all_pairs and n <= serial_below
        """run_adaptive runs its DEM steps in one kernel (``kernels/dem_serial.py``)."""
        polygons = bool(n) and not m.shape_is_disk_np[m.shape_id_np[:n]].all()
        if pass_threads is None:
            pass_threads = PASS_THREADS_CUDA or auto_pass_threads(n, polygons)
        if isinstance(pass_threads, bool) or not isinstance(pass_threads, (int, np.integer)) or not 1 <= pass_threads <= 1024:
            raise ConfigError(f"pass_threads = {pass_threads!r} is not allowed: must be an integer from 1 to 1024")
        self.pass_threads = 1 if d.is_cpu and not wp.config.enable_cpu_blocks else int(pass_threads)
        """Threads of that kernel's block (on the CPU only with Warp's cooperative CPU blocks, as a test)."""
        self._tri_max = int(m.shapes.tri_count.numpy()[~m.shape_is_disk_np].max()) if self.serial and polygons else 0
        self._body_rot = wp.zeros(max(n, 1) if self._tri_max else 1, dtype=wp.vec2d, device=d)  # cos, sin
        self._split_polygon_pairs = self.pass_threads > 1 and self._tri_max > 0
        self._overlap_lists = OVERLAP_LISTS
        self.clip_by_kind = CLIP_BY_KIND
        """The overlap lists' triangle pairs and wall triangles clipped by separate warps (else in turn)."""
        # profile_stages: off (one entry: no profile) and on (one entry a stage); both kept for the solver's life
        self._stage_clocks = {False: wp.zeros(1, dtype=wp.int64, device=d), True: None}
        self._stage_clock = self._stage_clocks[False]
        self._allocate_pass_scratch()
        self._steps_since_rebuild = 0
        self._graphs: dict = {}
        self.use_graph = bool(use_graph)
        self.time = 0.0
        self.steps_taken = 0

        self._evaluate_initial_forces()
        self._check_initial_overlaps(float(max_initial_overlap))
        log.info(
            "DEM: %d bodies (%d moving), %d walls, dt %.4g s (stable limit %.4g s, %s), %d pair slots per body",
            n, m.moving_count, m.wall_count, self.dt_max, self.stable.dt, self.stable.reason, self.max_pairs,
        )

    # ----------------------------------------------------------------------------------------
    # set-up helpers
    def _grid_dims(self, pos: np.ndarray, period: tuple[float, float]) -> tuple[int, int] | None:
        """Cells of the spatial hash per axis. The hash takes cell indices modulo its dimensions, so on a
        periodic axis whose period is a whole number of cells (the cell widened to fit) a query near one
        side sees the bodies near the other: their nearest images. Both axes periodic need one cell
        width for both periods; where none fits, None: test all pairs."""
        if not any(p > 0 for p in period):
            dim = self.broad_phase.grid_dim or self._auto_grid_dim(pos)
            return dim, dim
        other = self.broad_phase.grid_dim or self._auto_grid_dim(pos)
        counts = [max(1, int(p // self.cell)) if p > 0 else 0 for p in period]
        if min(c for c in counts if c) < 3:  # a period of one or two cells: a query would see a body twice
            return None
        k = 0 if counts[0] else 1
        cell = period[k] / counts[k]
        if counts[0] and counts[1] and abs(period[1] / cell - round(period[1] / cell)) > 1e-9 * counts[1]:
            return None
        self.cell = cell
        return tuple(int(round(p / cell)) if p > 0 else other for p in period)

    def _auto_grid_dim(self, pos: np.ndarray) -> int:
        span = float(np.max(np.ptp(pos, axis=0))) if len(pos) > 1 else 0.0
        walls = self.model.walls
        if len(walls) >= 4:  # a box: use the distance between opposite walls if it is larger
            pts = np.array([w.point for w in walls])
            span = max(span, float(np.max(np.ptp(pts, axis=0))))
        cells = math.ceil(span / self.cell) + 3
        by_count = math.ceil(2.0 * math.sqrt(self.model.body_count)) + 3
        return int(min(max(min(cells, by_count), 4), 4096))

    def _dims(self, count: int) -> tuple[int, int]:
        chunk = self._chunk(count)
        return max(1, math.ceil(count / chunk)), chunk

    def _set_dt(self, value: float) -> None:
        wp.launch(dem_set_scalar, dim=1, inputs=[self._dt_arr, float(value)], device=self.device)
        self._dt_value = value

    # ----------------------------------------------------------------------------------------
    # the stages of one step (launch wrappers)
    def _drift(self, stale_r2: float) -> None:
        """Drift the moving bodies and clear every body's contact sums (memsets where nothing moves)."""
        m, s = self.model, self.state
        if m.moving_count == 0:
            s.contact_force.zero_()
            s.contact_torque.zero_()
            return
        dim, chunk = self._dims(m.moving_count)
        wp.launch(
            dem_drift,
            dim=dim,
            inputs=[
                m.moving_count, chunk, m.moving_ids, m.motion, m.inv_mass, m.inv_inertia, m.presc_index, m.presc,
                m.release, self._dt_arr, s.time, stale_r2, s.force_int, s.torque_int, s.fluid_force, s.fluid_torque,
                s.external_force, s.external_torque, s.x_build, s.x, s.theta, s.v, s.omega,
                s.held, self.flags, m.body_count, math.ceil(m.body_count / dim), s.contact_force,
                s.contact_torque,
            ],
            device=self.device,
        )

    def _broad_phase(self) -> None:
        m, s = self.model, self.state
        n = m.body_count
        if self.cells.active:
            self._bin_bodies()
        dim, chunk = self._dims(n)
        wp.launch(
            dem_find_pairs,
            dim=dim,
            inputs=[
                n, chunk, self.max_pairs, self.cells, m.r_max, self.broad_phase.skin, m.bound_radius, m.inv_mass,
                s.x, s.pair_count, s.pair_j, s.pair_ft, self._new_count, self._new_pair, self._new_ft, s.x_build,
                self.flags, self._period,
            ],
            device=self.device,
        )

    def _bin_bodies(self) -> None:
        """The spatial hash of the current positions (two launches)."""
        c = self.cells
        wp.launch(cells_clear, dim=c.dim_x * c.dim_y, inputs=[c.count], device=self.device)
        wp.launch(cells_bin, dim=self.model.body_count, inputs=[self.model.body_count, self.state.x, c, self.flags],
                  device=self.device)

    def _pair_forces(self, from_scratch: bool) -> None:
        m, s = self.model, self.state
        n = m.body_count
        dim, chunk = self._dims(n)
        if from_scratch:
            cin, pin, fin = self._new_count, self._new_pair, self._new_ft
        else:
            cin, pin, fin = s.pair_count, s.pair_j, s.pair_ft
        wp.launch(
            dem_pair_forces,
            dim=dim,
            inputs=[
                n, chunk, self.max_pairs, m.shapes, m.shape_id, m.inv_mass, self._dparams, self._dt_arr,
                s.x, s.theta, s.v, s.omega, cin, pin, fin,
                s.pair_count, s.pair_j, s.pair_ft, s.pair_energy, s.pair_overlap, s.contact_force, s.contact_torque,
                self._period,
            ],
            device=self.device,
        )

    def _kick(self, kick: float, advance_clock: int, count_down: int = 0) -> None:
        """The half-kick; with ``count_down`` it also counts one step of run_adaptive's loop down."""
        m, s = self.model, self.state
        dim, chunk = self._dims(m.dyn_count)
        wp.launch(
            dem_kick,
            dim=dim,
            inputs=[
                m.dyn_count, chunk, m.dyn_ids, kick, advance_clock, m.shapes, m.shape_id, m.mass, m.inv_mass,
                m.inv_inertia, m.damping, m.angular_damping, m.mount_anchor, m.mount_k, m.mount_c, s.held,
                wp.vec2d(*self.gravity), self._dwall, m.wall_count, m.wall_point, m.wall_normal, self._dt_arr,
                s.x, s.theta, s.fluid_force, s.fluid_torque, s.external_force, s.external_torque,
                s.v, s.omega, s.contact_force, s.contact_torque, s.wall_ft, s.time,
                s.wall_energy, s.wall_overlap, s.force, s.torque, s.force_int, s.torque_int, self.flags,
                self._loop, count_down,
            ],
            device=self.device,
        )

    def _launch_step(self, rebuild: bool, count_down: int = 0) -> None:
        """All launches of one DEM step of size dt_arr[0] (capturable)."""
        stale_r2 = -1.0
        if not rebuild and self._pairs_enabled:
            stale_r2 = (0.5 * self.broad_phase.skin) ** 2
        self._drift(stale_r2)
        if self._pairs_enabled:
            if rebuild:
                self._broad_phase()
            self._pair_forces(from_scratch=rebuild)
        self._kick(0.5, 1, count_down)

    def _evaluate_initial_forces(self) -> None:
        """Contact and body forces at the initial state (the first half-kick needs F(t0))."""
        s = self.state
        self._set_dt(0.0)
        s.contact_force.zero_()
        s.contact_torque.zero_()
        if self._pairs_enabled:
            self._broad_phase()
            self._pair_forces(from_scratch=True)
        self._kick(0.0, 0)
        self._set_dt(self.dt_max)

    def _check_initial_overlaps(self, tol: float) -> None:
        m, s = self.model, self.state
        n = m.body_count
        r = m.bound_np
        if self._pairs_enabled:
            cnt = s.pair_count.numpy()[:n]
            pj = s.pair_j.numpy().reshape(-1, self.max_pairs)[:n]
            ov = s.pair_overlap.numpy().reshape(-1, self.max_pairs)[:n]
            live = np.arange(self.max_pairs)[None, :] < cnt[:, None]
            partner = np.where(live, pj, 0)
            rel = np.where(live, ov / np.minimum(r[:, None], r[partner]), 0.0)
            if rel.size and rel.max() > tol:
                i, k = np.unravel_index(int(np.argmax(rel)), rel.shape)
                j, o, worst = int(pj[i, k]), float(ov[i, k]), float(rel[i, k])
                raise ConfigError(
                    f"{m.body_label(int(i))} and {m.body_label(j)} overlap by {o:.4g} m at the start "
                    f"({worst:.3g} of the smaller bounding radius); max_initial_overlap = {tol:g} allows less"
                )
        if m.wall_count and m.dyn_count:
            ov = s.wall_overlap.numpy().reshape(-1, m.wall_count)[:n]
            rel = ov / r[:, None]
            rel[m.inv_mass_np == 0] = 0.0
            if rel.max() > tol:
                b, w = np.unravel_index(int(np.argmax(rel)), rel.shape)
                wall = m.walls[w].name or f"wall {w}"
                if ov[b, w] > r[b]:  # the centre is on the wrong side of the wall
                    side = wall if wall.endswith("wall") else f"{wall} wall"
                    raise ConfigError(f"{m.body_label(int(b))} lies outside the {side} at the start (its centre is "
                                      f"{ov[b, w] - r[b]:.4g} m beyond it): place it inside the walls")
                raise ConfigError(
                    f"{m.body_label(int(b))} overlaps {wall} by {ov[b, w]:.4g} m at the start "
                    f"({rel[b, w]:.3g} of its bounding radius); max_initial_overlap = {tol:g} allows less"
                )

    # ----------------------------------------------------------------------------------------
    # stepping
    def _run_step(self, rebuild: bool) -> None:
        if self.use_graph and not self.device.is_capturing:
            graph = self._graphs.get(rebuild)
            if graph is None:
                with wp.ScopedCapture(device=self.device) as cap:
                    self._launch_step(rebuild)
                graph = self._graphs[rebuild] = cap.graph
            wp.capture_launch(graph)
        else:
            self._launch_step(rebuild)

    def step(self, dt: float | None = None) -> None:
        """One DEM step of ``dt`` (default: the solver's step; must not exceed it)."""
        h = self.dt_max if dt is None else float(dt)
        if not (h > 0 and h <= self.dt_max * (1 + 1e-12)):
            raise ConfigError(f"dt = {dt!r} is not allowed: must be in (0, {self.dt_max:g}] s")
        if h != self._dt_value:
            self._set_dt(h)
        k = self.broad_phase.rebuild_interval
        rebuild = self._steps_since_rebuild == 0 or self._steps_since_rebuild >= k
        if rebuild:
            self._steps_since_rebuild = 0
        self._run_step(rebuild)
        self._steps_since_rebuild += 1
        self.time += h
        self.steps_taken += 1

    def substeps(self, dt_outer: float) -> int:
        """How many DEM steps ``advance(dt_outer)`` takes: ``ceil(dt_outer / dt)``."""
        return max(1, math.ceil(dt_outer / self.dt_max * (1.0 - 1e-12)))

    def advance(self, dt_outer: float) -> int:
        """Advance by ``dt_outer`` with ``substeps(dt_outer)`` equal DEM steps; returns their number.

        The fluid force and torque in ``state.fluid_force`` / ``state.fluid_torque`` act, constant,
        during the whole interval. No allocation and no host read-back: safe in a graph capture.
        """
        dt_outer = float(dt_outer)
        if not (math.isfinite(dt_outer) and dt_outer > 0):
            raise ConfigError(f"dt_outer = {dt_outer!r} is not allowed: must be > 0 (s)")
        nsub = self.substeps(dt_outer)
        self.set_substep(dt_outer / nsub, force=self.device.is_capturing)
        self.run_substeps(nsub)
        self.time += dt_outer
        return nsub

    def set_substep(self, h: float, force: bool = False) -> None:
        """Write the DEM step size to the device (one tiny launch; skipped when unchanged unless ``force``).

        For a captured outer step, call this outside the capture and :meth:`run_substeps` inside.
        """
        if not (h > 0 and h <= self.dt_max * (1 + 1e-9)):
            raise SimulationError(f"DEM sub-step {h:g} s is not allowed: must be in (0, {self.dt_max:g}] s")
        if force or h != self._dt_value:
            self._set_dt(h)

    def _contact_horizon(self, dt_source: wp.array, dt_index: int) -> None:
        """_near[0] = 1 if a contact may begin within dt = dt_source[dt_index] (device work only)."""
        m, s, d = self.model, self.state, self.device
        if not m.moving_count:
            return
        self._reach_max.zero_()
        wp.launch(dem_reach, dim=m.body_count,
                  inputs=[m.body_count, m.inv_mass, dt_source, dt_index, s.v, s.force_int, s.fluid_force,
                          s.external_force, self._reach, self._reach_max], device=d)
        if self.cells.active:
            # the hash of the current positions: a coupling iteration or a checkpoint may have put the
            # state back since the last DEM step binned them
            self._bin_bodies()
        wp.launch(dem_contact_horizon, dim=m.moving_count,
                  inputs=[m.moving_count, m.moving_ids, m.body_count, self.cells, m.r_max, m.shapes,
                          m.shape_id, m.wall_count, m.wall_point, m.wall_normal, s.x, self._reach,
                          self._reach_max, self._period, self._near], device=d)

    def run_adaptive(self, dt_source: wp.array, dt_index: int) -> None:
        """Advance by ``dt = dt_source[dt_index]`` (a device value, e.g. a fluid solver's clock) in
        equal DEM steps of at most ``dt_max`` when a contact may begin within dt, else of at most the
        free-flight step (``safety`` times the mount and dashpot limit; one step if nothing limits it).
        The choice is made on the device, so this is capturable (the loop is a ``wp.capture_while``).
        Free flight is exact for the forces that stay constant over the step. The pair list is
        rebuilt every step."""
        d = self.device
        self._contact_horizon(dt_source, dt_index)
        wp.launch(dem_choose_substeps, dim=1, inputs=[self._near, dt_source, dt_index, F64(self.dt_free),
                                                      F64(self.dt_max), self._dt_arr, self._loop], device=d)
        self._dt_value = None  # the device wrote the step size
        if self.serial:
            self._serial_steps()
        else:
            wp.capture_while(self._loop_flag, lambda: self._launch_step(True, count_down=1))
        self._steps_since_rebuild = 1

    @property
    def split_polygon_pairs(self) -> bool:
        """The pass splits its pair stage over (pair, triangle pair) work items, one per thread
        (kernels/dem_contact.py, list_pair_rows): a polygon pair's triangle pairs are the stage's costly part.
        One thread has no use for it (the same sums in the same order, bit for bit); a test sets it."""
        return self._split_polygon_pairs

    @split_polygon_pairs.setter
    def split_polygon_pairs(self, on: bool) -> None:
        self._split_polygon_pairs = bool(on)
        self._allocate_pass_scratch()

    @property
    def overlap_lists(self) -> bool:
        """The split pair stage lists the triangle pairs and wall triangles that pass the cheap tests and clips
        them in a stage of their own (kernels/dem_serial.py); off: each is clipped where it is tested (for
        comparison)."""
        return self._overlap_lists

    @overlap_lists.setter
    def overlap_lists(self, on: bool) -> None:
        self._overlap_lists = bool(on)
        self._allocate_pass_scratch()

    def profile_stages(self, on: bool = True) -> None:
        """Let the one-kernel pass add up each stage's GPU cycles (``stage_cycles``; zeroed here); off: none. A CUDA
        graph captured before the call keeps the counters it was captured with (call it before a captured run's
        first step); both sets live as long as the solver, so such a graph never writes into freed memory."""
        from ..kernels.dem_serial import STAGES

        on = bool(on)
        if on and self._stage_clocks[True] is None:
            self._stage_clocks[True] = wp.zeros(len(STAGES), dtype=wp.int64, device=self.device)
        elif on:
            self._stage_clocks[True].zero_()
        self._stage_clock = self._stage_clocks[on]

    def stage_cycles(self) -> dict:
        """{stage: GPU cycles} added up by the one-kernel pass since ``profile_stages`` (empty when off; 0 on the
        CPU, which has no cycle counter there)."""
        from ..kernels.dem_serial import STAGES

        c = self._stage_clock.numpy()
        return dict(zip(STAGES, c.tolist())) if len(c) == len(STAGES) else {}

    def pass_list_counts(self) -> dict:
        """What the split pair stage listed in the last DEM step of a pass (a host read): the candidate pairs, the
        triangle pairs that passed the cheap tests (all of them, listed or clipped in the cull past the list's
        room) and the wall triangles; empty without the split."""
        if self._list_layout is None:
            return {}
        slots, tri_cap = self._list_layout
        c = self._pair_list.numpy()
        out = {"pairs": int(c[0]), "triangle pairs": int(c[1 + slots])}
        if self._wall_cap:
            out["wall triangles"] = int(c[2 + slots + tri_cap])
        return out

    def _allocate_pass_scratch(self) -> None:
        """The block pass's scratch (kernels/dem_serial.py): the split pair stage's lists ``_pair_list`` and
        accumulators ``_pair_sums``, ``_wall_cap``, the lists' room for wall triangles (0: none, polygon_wall in the
        kick), and the split all-pairs search's marks at the end of ``_pair_list``."""
        m, d = self.model, self.device
        n = max(m.body_count, 1)
        split = self._split_polygon_pairs and bool(self._tri_max)
        slots = n * self.max_pairs if split else 0
        lists = split and self._overlap_lists
        # every triangle pair of every slot (up to OVERLAP_ITEMS_MAX; past it the cull clips the rest itself), and
        # every triangle of every body at every wall
        tri_cap = min(slots * self._tri_max ** 2, OVERLAP_ITEMS_MAX) if lists else 0
        self._wall_cap = n * m.wall_count * self._tri_max if lists and self._pairs_enabled else 0
        self._list_layout = (slots, tri_cap) if split else None  # (pass_list_counts)
        # a block of several threads splits the all-pairs search's rows: a mark per (row, chunk of partners)
        marks = m.body_count * -(-m.body_count // BROAD_CHUNK) if self.serial and self.pass_threads > 1 else 0
        self._pair_list = wp.zeros(3 + slots + tri_cap + self._wall_cap + marks, dtype=wp.int32, device=d)
        sums = slots + (n * m.wall_count if self._wall_cap else 0)
        self._pair_sums = wp.zeros(OVERLAP_SUMS * max(sums, 1), dtype=wp.float64, device=d)

    def _serial_steps(self) -> None:
        """The steps that dem_choose_substeps set, in one block of ``pass_threads``: the stages of
        ``_launch_step(True)``."""
        m, s = self.model, self.state
        wp.launch_tiled(
            dem_serial_steps,
            dim=1,
            block_dim=self.pass_threads,
            inputs=[
                m.body_count, m.moving_count, m.moving_ids, m.dyn_count, m.dyn_ids, int(self._pairs_enabled),
                self.max_pairs, self._tri_max if self.split_polygon_pairs else 0, int(self.clip_by_kind),
                self._wall_cap, self.broad_phase.skin,
                self._period, wp.vec2d(*self.gravity), self._dparams, self._dwall, m.shapes, m.shape_id,
                m.bound_radius, m.motion, m.mass, m.inv_mass, m.inv_inertia, m.presc_index, m.presc, m.release,
                m.damping, m.angular_damping, m.mount_anchor, m.mount_k, m.mount_c, m.wall_count, m.wall_point,
                m.wall_normal, self._dt_arr, s.fluid_force, s.fluid_torque, s.external_force, s.external_torque,
                s.time, s.x, s.theta, s.v, s.omega, s.force_int, s.torque_int, s.pair_count, s.pair_j, s.pair_ft,
                s.wall_ft, s.x_build, s.held, self._new_count, self._new_pair, self._new_ft, s.pair_energy,
                s.pair_overlap, s.contact_force, s.contact_torque, s.wall_energy, s.wall_overlap, s.force, s.torque,
                self.flags, self._loop, self._pair_list, self._pair_sums, self._body_rot, self._stage_clock,
            ],
            device=self.device,
        )

    def run_substeps(self, nsub: int) -> None:
        """Launch ``nsub`` DEM steps of the size last given to :meth:`set_substep` (device work only).

        The pair list is rebuilt at sub-step 0 and every ``rebuild_interval`` after, so the launch
        sequence depends only on ``nsub``. The host clock ``time`` is not advanced here.
        """
        k = self.broad_phase.rebuild_interval
        for i in range(nsub):
            self._run_step(i % k == 0)
        self._steps_since_rebuild = (nsub - 1) % k + 1
        self.steps_taken += nsub

    # ----------------------------------------------------------------------------------------
    # save / restore
    def new_snapshot(self) -> DemState:
        """Allocate a state to save into (do this once, outside the time loop)."""
        return DemState(self.model, self.max_pairs)

    def save(self, snapshot: DemState) -> None:
        snapshot.copy_from(self.state)
        snapshot.host_time = self.time  # type: ignore[attr-defined]

    def restore(self, snapshot: DemState) -> None:
        self.state.copy_from(snapshot)
        self.time = getattr(snapshot, "host_time", self.time)
        self._steps_since_rebuild = 0

    # ----------------------------------------------------------------------------------------
    # health and diagnostics (these read from the device)
    def health_messages(self) -> list[str]:
        """Problems recorded on the device (reads 4 integers): non-finite state, slot overflow, stale pair list."""
        f = self.flags.numpy()
        msgs = []
        if f[2]:
            msgs.append(f"DEM: a body's position or velocity is not finite at t = {self.time:.6g} s")
        if f[0]:
            msgs.append(
                f"DEM: a body had {int(f[0])} candidate partners but only {self.max_pairs} slots; "
                "raise broad_phase.max_pairs_per_body"
            )
        if f[3]:
            msgs.append(
                f"DEM: a cell of the broad phase's spatial hash had {int(f[3])} bodies but holds "
                f"{self.cells.cap}; raise broad_phase.cell_capacity"
            )
        if f[1]:
            msgs.append(
                f"DEM: a body moved more than skin/2 = {0.5 * self.broad_phase.skin:g} m between pair-list "
                "rebuilds; raise broad_phase.skin or lower broad_phase.rebuild_interval"
            )
        return msgs

    def check(self) -> None:
        """Raise SimulationError if a step overflowed the pair slots, used a stale pair list or produced NaN."""
        msgs = self.health_messages()
        if msgs:
            raise SimulationError("; ".join(msgs))

    def arrays(self) -> dict[str, np.ndarray]:
        """Host copies of the per-body state (for output and tests)."""
        n = self.model.body_count
        s = self.state
        names = {"position": s.x, "angle": s.theta, "velocity": s.v, "angular_velocity": s.omega,
                 "force": s.force, "torque": s.torque, "contact_force": s.contact_force,
                 "contact_torque": s.contact_torque}
        # copies: on the CPU, numpy() is a view of the device memory that the next step overwrites
        return {k: a.numpy()[:n].copy() for k, a in names.items()}

    def energy(self) -> dict[str, float]:
        """Kinetic, gravitational, contact (normal + tangential springs) and mount energies (J per m of span)."""
        m, s = self.model, self.state
        n = m.body_count
        dyn = m.inv_mass_np > 0
        v = s.v.numpy()[:n]
        w = s.omega.numpy()[:n]
        x = s.x.numpy()[:n]
        rot = m.inv_inertia_np > 0
        kinetic = 0.5 * float(np.sum(m.mass_np[dyn] * np.sum(v[dyn] ** 2, axis=1)))
        kinetic += 0.5 * float(np.sum(m.inertia_np[rot] * w[rot] ** 2))
        gravity = -float(np.sum(m.mass_np[dyn] * (x[dyn] @ np.array(self.gravity))))
        contact = 0.0
        if self._pairs_enabled:  # slots past a row's count hold stale values
            live = np.arange(self.max_pairs)[None, :] < s.pair_count.numpy()[:n, None]
            contact = float(np.sum(s.pair_energy.numpy().reshape(-1, self.max_pairs)[:n][live]))
        if m.wall_count:
            contact += float(np.sum(s.wall_energy.numpy()))
        dxa = x - m.mount_anchor_np
        mount = 0.5 * float(np.sum(m.mount_k_np * dxa * dxa))
        return {"kinetic": kinetic, "gravity": gravity, "contact": contact, "mount": mount,
                "total": kinetic + gravity + contact + mount}

    def momentum(self) -> tuple[np.ndarray, float]:
        """Linear momentum (kg m/s per m) and angular momentum about the origin of the moving bodies."""
        m, s = self.model, self.state
        n = m.body_count
        dyn = m.inv_mass_np > 0
        v = s.v.numpy()[:n][dyn]
        x = s.x.numpy()[:n][dyn]
        mass = m.mass_np[dyn]
        p = (mass[:, None] * v).sum(axis=0)
        ang = float(np.sum(mass * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0])))
        rot = m.inv_inertia_np[dyn] > 0
        ang += float(np.sum(m.inertia_np[dyn][rot] * s.omega.numpy()[:n][dyn][rot]))
        return p, ang

    def active_contacts(self) -> list[tuple[int, int, float]]:
        """(i, j, overlap) of every body pair in contact now."""
        if not self._pairs_enabled:
            return []
        n = self.model.body_count
        cnt = self.state.pair_count.numpy()[:n]
        pj = self.state.pair_j.numpy().reshape(-1, self.max_pairs)
        ov = self.state.pair_overlap.numpy().reshape(-1, self.max_pairs)
        en = self.state.pair_energy.numpy().reshape(-1, self.max_pairs)
        out = []
        for i in np.nonzero(cnt)[0]:
            for k in range(cnt[i]):
                if en[i, k] > 0 or ov[i, k] > 0:
                    out.append((int(i), int(pj[i, k]), float(ov[i, k])))
        return out
