"""DEM time integration (device code): velocity Verlet for translation and rotation.

One DEM step of size h (``dt[0]``), body forces F(t) known from the previous step:
  1. ``dem_drift`` over moving bodies: free/mounted ``v += h/2 F/m, x += h v`` (same for omega, theta),
     F(t) = the state's own forces (contacts, gravity, damping, mount: ``force_int``) + the current
     fluid and external inputs;
     prescribed bodies get their exact pose and velocity at t + h; free and mounted bodies whose
     ``release`` time lies after the middle of the step stay in place at rest (``held`` = 1);
  2. broad phase (``dem_find_pairs``) and ``dem_pair_forces`` accumulate contact forces;
  3. ``dem_kick`` over free/mounted bodies: wall contacts, gravity, fluid and external forces,
     damping ``-c v``, the elastic mount ``-k (x - anchor) - c_m v``; ``v += h/2 F/m``; stores F(t + h);
     thread 0 advances the clock ``time[0] += h``.
Velocity-dependent forces use the half-step velocity (the usual DEM velocity Verlet).
"""

import warp as wp

from .dem_cells import CellGrid, cell_fill, cell_window, window_cell
from .dem_geometry import min_image
from .dem_contact import (ContactGeom, ContactParams, ShapeTable, SHAPE_DISK, contact_response, disk_wall, polygon_wall,
                          summed_potential)

MOTION_FREE = wp.constant(0)
MOTION_FIXED = wp.constant(1)
MOTION_PRESCRIBED = wp.constant(2)
MOTION_MOUNTED = wp.constant(3)


@wp.struct
class Prescribed:
    """Prescribed motion of one body: v(t) = v0 + amp sin(freq (t - t0) + phase), likewise omega."""

    x0: wp.vec2d
    v0: wp.vec2d
    amp: wp.vec2d
    freq: wp.float64
    phase: wp.float64
    t0: wp.float64
    theta0: wp.float64
    w0: wp.float64
    wamp: wp.float64
    wfreq: wp.float64
    wphase: wp.float64


@wp.func
def harmonic(tau: wp.float64, v0: wp.float64, amp: wp.float64, freq: wp.float64, phase: wp.float64) -> wp.vec2d:
    """(displacement, velocity) of v(tau) = v0 + amp sin(freq tau + phase), exactly integrated."""
    if freq == wp.float64(0.0):
        vel = v0 + amp * wp.sin(phase)
        return wp.vec2d(vel * tau, vel)
    return wp.vec2d(
        v0 * tau + amp / freq * (wp.cos(phase) - wp.cos(freq * tau + phase)),
        v0 + amp * wp.sin(freq * tau + phase),
    )


@wp.kernel
def dem_set_scalar(a: wp.array(dtype=wp.float64), value: wp.float64):
    a[0] = value


@wp.func
def drift_bodies(
    k0: int,
    k1: int,
    ids: wp.array(dtype=wp.int32),
    # Model:
    motion: wp.array(dtype=wp.int32),
    inv_mass: wp.array(dtype=wp.float64),
    inv_inertia: wp.array(dtype=wp.float64),
    presc_index: wp.array(dtype=wp.int32),
    presc: wp.array(dtype=Prescribed),
    release: wp.array(dtype=wp.float64),
    h: wp.float64,
    time: wp.array(dtype=wp.float64),
    stale_r2: wp.float64,
    # State in:
    force_int: wp.array(dtype=wp.vec2d),
    torque_int: wp.array(dtype=wp.float64),
    fluid_force: wp.array(dtype=wp.vec2d),
    fluid_torque: wp.array(dtype=wp.float64),
    external_force: wp.array(dtype=wp.vec2d),
    external_torque: wp.array(dtype=wp.float64),
    x_build: wp.array(dtype=wp.vec2d),
    # State in/out:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    # Out:
    held: wp.array(dtype=wp.int32),
    flags: wp.array(dtype=wp.int32),
):
    """Step 1 for the moving bodies ids[k0:k1] (module docstring)."""
    half = wp.float64(0.5) * h
    for k in range(k0, k1):
        b = ids[k]
        xb = x[b]
        held[b] = 0
        if motion[b] != MOTION_PRESCRIBED and time[0] + half < release[b]:
            held[b] = 1
            v[b] = wp.vec2d()
            omega[b] = wp.float64(0.0)
        elif motion[b] == MOTION_PRESCRIBED:
            p = presc[presc_index[b]]
            tau = time[0] + h - p.t0
            hx = harmonic(tau, p.v0[0], p.amp[0], p.freq, p.phase)
            hy = harmonic(tau, p.v0[1], p.amp[1], p.freq, p.phase)
            hw = harmonic(tau, p.w0, p.wamp, p.wfreq, p.wphase)
            xb = p.x0 + wp.vec2d(hx[0], hy[0])
            v[b] = wp.vec2d(hx[1], hy[1])
            theta[b] = p.theta0 + hw[0]
            omega[b] = hw[1]
        else:
            # F(t) = the forces of the state at t + the inputs as they are now (a coupling may have
            # just rewritten the fluid force: it acts over the whole step)
            vb = v[b] + half * inv_mass[b] * (force_int[b] + fluid_force[b] + external_force[b])
            wb = omega[b] + half * inv_inertia[b] * (torque_int[b] + fluid_torque[b] + external_torque[b])
            xb = xb + h * vb
            v[b] = vb
            omega[b] = wb
            theta[b] = theta[b] + h * wb
        x[b] = xb
        if stale_r2 >= wp.float64(0.0):
            dx = xb - x_build[b]
            if wp.dot(dx, dx) > stale_r2:
                flags[1] = 1


@wp.func
def clear_contact_sums(b0: int, b1: int, contact_force: wp.array(dtype=wp.vec2d),
                       contact_torque: wp.array(dtype=wp.float64)):
    for b in range(b0, b1):
        contact_force[b] = wp.vec2d()
        contact_torque[b] = wp.float64(0.0)


@wp.kernel
def dem_drift(
    n_ids: int,
    chunk: int,
    ids: wp.array(dtype=wp.int32),
    # Model:
    motion: wp.array(dtype=wp.int32),
    inv_mass: wp.array(dtype=wp.float64),
    inv_inertia: wp.array(dtype=wp.float64),
    presc_index: wp.array(dtype=wp.int32),
    presc: wp.array(dtype=Prescribed),
    release: wp.array(dtype=wp.float64),
    dt: wp.array(dtype=wp.float64),
    time: wp.array(dtype=wp.float64),
    stale_r2: wp.float64,
    # State in:
    force_int: wp.array(dtype=wp.vec2d),
    torque_int: wp.array(dtype=wp.float64),
    fluid_force: wp.array(dtype=wp.vec2d),
    fluid_torque: wp.array(dtype=wp.float64),
    external_force: wp.array(dtype=wp.vec2d),
    external_torque: wp.array(dtype=wp.float64),
    x_build: wp.array(dtype=wp.vec2d),
    # State in/out:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    # Out:
    held: wp.array(dtype=wp.int32),
    flags: wp.array(dtype=wp.int32),
    n_all: int,
    clear_chunk: int,
    contact_force: wp.array(dtype=wp.vec2d),
    contact_torque: wp.array(dtype=wp.float64),
):
    tid = wp.tid()
    # the contact sums of every body (fixed ones too) start from zero for the pair kernel after this
    # one: cleared here, one launch instead of two memsets per DEM step
    clear_contact_sums(tid * clear_chunk, wp.min((tid + 1) * clear_chunk, n_all), contact_force, contact_torque)
    k0 = tid * chunk
    drift_bodies(k0, wp.min(k0 + chunk, n_ids), ids, motion, inv_mass, inv_inertia, presc_index, presc, release,
                 dt[0], time, stale_r2, force_int, torque_int, fluid_force, fluid_torque, external_force,
                 external_torque, x_build, x, theta, v, omega, held, flags)


@wp.func
def kick_bodies(
    k0: int,
    k1: int,
    ids: wp.array(dtype=wp.int32),
    kick: wp.float64,
    # Model:
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    mass: wp.array(dtype=wp.float64),
    inv_mass: wp.array(dtype=wp.float64),
    inv_inertia: wp.array(dtype=wp.float64),
    damping: wp.array(dtype=wp.float64),
    angular_damping: wp.array(dtype=wp.float64),
    mount_anchor: wp.array(dtype=wp.vec2d),
    mount_k: wp.array(dtype=wp.vec2d),
    mount_c: wp.array(dtype=wp.vec2d),
    held: wp.array(dtype=wp.int32),
    gravity: wp.vec2d,
    wall_params: ContactParams,
    n_walls: int,
    wall_point: wp.array(dtype=wp.vec2d),
    wall_normal: wp.array(dtype=wp.vec2d),
    h: wp.float64,
    # State in:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    fluid_force: wp.array(dtype=wp.vec2d),
    fluid_torque: wp.array(dtype=wp.float64),
    external_force: wp.array(dtype=wp.vec2d),
    external_torque: wp.array(dtype=wp.float64),
    # State in/out:
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    contact_force: wp.array(dtype=wp.vec2d),
    contact_torque: wp.array(dtype=wp.float64),
    wall_ft: wp.array(dtype=wp.float64),
    # Out:
    wall_energy: wp.array(dtype=wp.float64),
    wall_overlap: wp.array(dtype=wp.float64),
    force: wp.array(dtype=wp.vec2d),
    torque: wp.array(dtype=wp.float64),
    force_int: wp.array(dtype=wp.vec2d),
    torque_int: wp.array(dtype=wp.float64),
    flags: wp.array(dtype=wp.int32),
    wall_sums: wp.array(dtype=wp.float64),
    wall_sums_at: int,
):
    """Step 3 for the free and mounted bodies ids[k0:k1] (module docstring). wall_sums_at >= 0: the polygons'
    wall overlap integrals are already summed in wall_sums from entry wall_sums_at on (one per body and
    wall: the block pass's add_wall_triangle); < 0: polygon_wall here."""
    zero2 = wp.vec2d()
    for k in range(k0, k1):
        b = ids[k]
        xb = x[b]
        vb = v[b]
        wb = omega[b]
        th = theta[b]
        sid = shape_id[b]
        fc = contact_force[b]
        tc = contact_torque[b]
        for w in range(n_walls):
            nw = wall_normal[w]
            hdist = wp.dot(xb - wall_point[w], nw)
            slot = b * n_walls + w
            g = ContactGeom()
            g.active = 0
            if hdist < shapes.radius[sid]:
                if shapes.kind[sid] == SHAPE_DISK:
                    g = disk_wall(shapes.radius[sid], hdist, nw, wall_params)
                elif wall_sums_at >= 0:
                    g = summed_potential(wall_params.kp, wall_params.zeta_poly, wall_sums, wall_sums_at + slot,
                                         zero2)
                else:
                    g = polygon_wall(shapes, sid, wp.cos(th), wp.sin(th), hdist, nw, wall_params)
            ft_new = wp.float64(0.0)
            e = wp.float64(0.0)
            ov = wp.float64(0.0)
            if g.active != 0:
                fj, ti, tj, fts, et = contact_response(
                    g, zero2, vb, wb, zero2, wp.float64(0.0), inv_mass[b], wp.float64(0.0), wall_params,
                    wall_ft[slot], h
                )
                fc -= fj
                tc += ti
                ft_new = fts
                e = g.energy + et
                ov = g.overlap
            wall_ft[slot] = ft_new
            wall_energy[slot] = e
            wall_overlap[slot] = ov
        contact_force[b] = fc
        contact_torque[b] = tc
        mk = mount_k[b]
        mc = mount_c[b]
        dxa = xb - mount_anchor[b]
        f_int = (
            fc
            + mass[b] * gravity
            - damping[b] * vb
            - wp.vec2d(mk[0] * dxa[0] + mc[0] * vb[0], mk[1] * dxa[1] + mc[1] * vb[1])
        )
        t_int = tc - angular_damping[b] * wb
        f = f_int + fluid_force[b] + external_force[b]
        t = t_int + fluid_torque[b] + external_torque[b]
        force_int[b] = f_int
        torque_int[b] = t_int
        force[b] = f
        torque[b] = t
        vn = vb + kick * h * inv_mass[b] * f
        wn = wb + kick * h * inv_inertia[b] * t
        if held[b] != 0:
            vn = wp.vec2d()
            wn = wp.float64(0.0)
        v[b] = vn
        omega[b] = wn
        if not (wp.isfinite(vn[0]) and wp.isfinite(vn[1]) and wp.isfinite(wn) and wp.isfinite(xb[0]) and wp.isfinite(xb[1])):
            flags[2] = 1


@wp.kernel
def dem_kick(
    n_ids: int,
    chunk: int,
    ids: wp.array(dtype=wp.int32),
    kick: wp.float64,
    advance_clock: int,
    # Model:
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    mass: wp.array(dtype=wp.float64),
    inv_mass: wp.array(dtype=wp.float64),
    inv_inertia: wp.array(dtype=wp.float64),
    damping: wp.array(dtype=wp.float64),
    angular_damping: wp.array(dtype=wp.float64),
    mount_anchor: wp.array(dtype=wp.vec2d),
    mount_k: wp.array(dtype=wp.vec2d),
    mount_c: wp.array(dtype=wp.vec2d),
    held: wp.array(dtype=wp.int32),
    gravity: wp.vec2d,
    wall_params: ContactParams,
    n_walls: int,
    wall_point: wp.array(dtype=wp.vec2d),
    wall_normal: wp.array(dtype=wp.vec2d),
    dt: wp.array(dtype=wp.float64),
    # State in:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    fluid_force: wp.array(dtype=wp.vec2d),
    fluid_torque: wp.array(dtype=wp.float64),
    external_force: wp.array(dtype=wp.vec2d),
    external_torque: wp.array(dtype=wp.float64),
    # State in/out:
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    contact_force: wp.array(dtype=wp.vec2d),
    contact_torque: wp.array(dtype=wp.float64),
    wall_ft: wp.array(dtype=wp.float64),
    time: wp.array(dtype=wp.float64),
    # Out:
    wall_energy: wp.array(dtype=wp.float64),
    wall_overlap: wp.array(dtype=wp.float64),
    force: wp.array(dtype=wp.vec2d),
    torque: wp.array(dtype=wp.float64),
    force_int: wp.array(dtype=wp.vec2d),
    torque_int: wp.array(dtype=wp.float64),
    flags: wp.array(dtype=wp.int32),
    loop: wp.array(dtype=wp.int32),
    count_down: int,
):
    tid = wp.tid()
    if tid == 0 and count_down != 0:  # one DEM step of an adaptive pass done (DemSolver.run_adaptive's loop)
        left = loop[1] - 1
        loop[1] = left
        if left <= 0:
            loop[0] = 0
    k0 = tid * chunk
    h = dt[0]
    kick_bodies(k0, wp.min(k0 + chunk, n_ids), ids, kick, shapes, shape_id, mass, inv_mass, inv_inertia, damping,
                angular_damping, mount_anchor, mount_k, mount_c, held, gravity, wall_params, n_walls, wall_point,
                wall_normal, h, x, theta, fluid_force, fluid_torque, external_force, external_torque, v, omega,
                contact_force, contact_torque, wall_ft, wall_energy, wall_overlap, force, torque, force_int,
                torque_int, flags, wall_energy, -1)  # (polygon_wall here: no summed walls)
    if tid == 0 and advance_clock != 0:
        time[0] = time[0] + h


@wp.kernel
def dem_reach(
    n_bodies: int,
    inv_mass: wp.array(dtype=wp.float64),
    dt_source: wp.array(dtype=wp.float64),
    dt_index: int,
    v: wp.array(dtype=wp.vec2d),
    force_int: wp.array(dtype=wp.vec2d),
    fluid_force: wp.array(dtype=wp.vec2d),
    external_force: wp.array(dtype=wp.vec2d),
    reach: wp.array(dtype=wp.float64),
    reach_max: wp.array(dtype=wp.float64),
):
    """reach[j] = (|v| + |F| dt / (2 m)) dt: how far body j can move within dt = dt_source[dt_index] (F: the
    sum of the internal, fluid and external forces now, taken as constant); reach_max[0] = its maximum
    (zeroed by the caller)."""
    j = wp.tid()
    if j < n_bodies:
        dt = dt_source[dt_index]
        a = inv_mass[j] * wp.length(force_int[j] + fluid_force[j] + external_force[j])
        r = (wp.length(v[j]) + wp.float64(0.5) * a * dt) * dt
        reach[j] = r
        wp.atomic_max(reach_max, 0, r)


@wp.func
def may_meet(i: int, j: int, ri: wp.float64, shapes: ShapeTable, shape_id: wp.array(dtype=wp.int32),
             x: wp.array(dtype=wp.vec2d), reach: wp.array(dtype=wp.float64), period: wp.vec2d) -> int:
    """1 if the bounding circles of bodies i and j are closer than twice the distance both can close."""
    gap = wp.length(min_image(x[i] - x[j], period)) - ri - shapes.radius[shape_id[j]]
    if gap < wp.float64(2.0) * (reach[i] + reach[j]):
        return 1
    return 0


@wp.kernel
def dem_contact_horizon(
    n_ids: int,
    ids: wp.array(dtype=wp.int32),
    n_bodies: int,
    grid: CellGrid,
    r_max: wp.float64,
    # Model:
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    n_walls: int,
    wall_point: wp.array(dtype=wp.vec2d),
    wall_normal: wp.array(dtype=wp.vec2d),
    # State in:
    x: wp.array(dtype=wp.vec2d),
    reach: wp.array(dtype=wp.float64),
    reach_max: wp.array(dtype=wp.float64),
    period: wp.vec2d,
    # Out:
    near: wp.array(dtype=wp.int32),
):
    """near[0] = 1 if moving body ids[k] may touch a wall or another body within the step: a gap
    between bounding circles below twice the distance the two can close (``dem_reach``). Candidates
    from the spatial hash (``grid.active``: within the largest distance that can close), or all bodies."""
    k = wp.tid()
    i = ids[k]
    ri = shapes.radius[shape_id[i]]
    reach_i = reach[i]
    two = wp.float64(2.0)
    for w in range(n_walls):
        if wp.dot(x[i] - wall_point[w], wall_normal[w]) - ri < two * reach_i:
            near[0] = 1
    if grid.active != 0:
        xi = x[i]
        win = cell_window(grid, xi, ri + r_max + two * (reach_i + reach_max[0]))
        for w in range(win.count):
            c = window_cell(grid, win, w)
            for k in range(cell_fill(grid, c)):
                j = grid.bodies[c * grid.cap + k]
                if j != i and may_meet(i, j, ri, shapes, shape_id, x, reach, period) != 0:
                    near[0] = 1
    else:
        for j in range(n_bodies):
            if j != i and may_meet(i, j, ri, shapes, shape_id, x, reach, period) != 0:
                near[0] = 1


@wp.kernel
def dem_choose_substeps(
    near: wp.array(dtype=wp.int32),
    dt_source: wp.array(dtype=wp.float64),
    dt_index: int,
    h_free: wp.float64,
    h_contact: wp.float64,
    dt: wp.array(dtype=wp.float64),
    loop: wp.array(dtype=wp.int32),
):
    """Equal steps of at most h_contact if a contact may begin within the advance, else of at most
    h_free; loop = [go, steps left]."""
    total = dt_source[dt_index]
    h = h_free
    if near[0] != 0:
        h = h_contact
    n = wp.max(int(wp.ceil(total / h * wp.float64(1.0 - 1.0e-12))), 1)
    dt[0] = total / wp.float64(n)
    loop[0] = 1
    loop[1] = n
    near[0] = 0
