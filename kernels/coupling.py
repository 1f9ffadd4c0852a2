"""The strong fluid-solid coupling loop of the seed paper's section 2.5 (device code). Host driver:
rcfdem_warp/coupling/stepper.py.

Per body b (float64; one thread per body, so the loop costs the same launches for any number of
bodies), with ``L_b`` the body's bounding radius (it turns angles into lengths and torques into
forces, so that one tolerance in m, m/s or N/m covers translation and rotation):

* the hydrodynamic force of iteration k, ``F^k`` (from the fluid solved with the markers at the
  bodies' estimate of iteration k - 1), and the force the DEM integrates, ``G^k``, relaxed:
  ``r^k = F^k - G^{k-1}``, ``G^k = G^{k-1} + w_b^k r^k`` (r and G as 3-vectors (Fx, Fy, T / L_b));
* ``w_b^1`` is the body's initial factor (constant mode: the only one); Aitken's dynamic factor
  (Irons & Tuck 1969; Kuettler & Wall 2008), per body:
  ``w^k = -w^{k-1} r^{k-1} . (r^k - r^{k-1}) / |r^k - r^{k-1}|^2``, clipped to [w_min, 1];
* residuals of Eq. 41, maxima over the moving bodies: force ``|r^k|``, position
  ``|x^k - x^{k-1}| + L_b |theta^k - theta^{k-1}|`` and velocity ``|v^k - v^{k-1}| + L_b |omega^k - omega^{k-1}|``.

A body takes part when Newton's law moves it (``inv_mass > 0``) and it is not waiting for its
release (``held``); the others (fixed, prescribed, held) neither relax nor count in the residuals.

Control (int32 ``ctl``): ``ctl[0]`` continue flag of the ``wp.capture_while``, ``ctl[1]`` iterations
done. Statistics (float64 ``stats``, ``CSTAT_*`` slots).
"""

import warp as wp

from .dem_cells import CellGrid, cell_fill, cell_window, window_cell
from .dem_contact import SHAPE_DISK, ShapeTable
from .dem_integrate import MOTION_FIXED

# residual accumulators (acc)
ACC_POSITION = wp.constant(0)
ACC_VELOCITY = wp.constant(1)
ACC_FORCE = wp.constant(2)
ACC_COUNT = 4

# statistics slots
CSTAT_ITERATIONS = wp.constant(0)  # coupling iterations of this step
CSTAT_CONVERGED = wp.constant(1)  # 1 if this step met all three tolerances
CSTAT_POSITION = wp.constant(2)  # final residuals of this step (m, m/s, N/m)
CSTAT_VELOCITY = wp.constant(3)
CSTAT_FORCE = wp.constant(4)
CSTAT_RELAXATION = wp.constant(5)  # smallest relaxation factor used in the last iteration
CSTAT_TOTAL_ITERATIONS = wp.constant(8)  # cumulative
CSTAT_STEPS = wp.constant(9)  # cumulative
CSTAT_NONCONVERGED = wp.constant(10)  # cumulative: steps that stopped at the iteration cap
CSTAT_MAX_ITERATIONS = wp.constant(11)  # cumulative: most iterations a step took
CSTAT_COUNT = 12

RELAX_CONSTANT = wp.constant(0)
RELAX_AITKEN = wp.constant(1)  # Aitken, each step's first factor w_initial
RELAX_AITKEN_CARRY = wp.constant(2)  # Aitken, each step's first factor the last step's final one (w_initial at first)


@wp.func
def takes_part(inv_mass: wp.float64, held: int) -> bool:
    return inv_mass > wp.float64(0.0) and held == 0


@wp.kernel
def coupling_begin(ctl: wp.array(dtype=wp.int32), acc: wp.array(dtype=wp.float64), stats: wp.array(dtype=wp.float64)):
    ctl[0] = 1
    ctl[1] = 0
    for s in range(ACC_COUNT):
        acc[s] = wp.float64(0.0)
    for s in range(8):
        stats[s] = wp.float64(0.0)
    stats[CSTAT_RELAXATION] = wp.float64(1.0)


@wp.kernel
def relax_forces(
    # Model:
    inv_mass: wp.array(dtype=wp.float64),
    length: wp.array(dtype=wp.float64),
    w_initial: wp.array(dtype=wp.float64),
    mode: int,
    w_min: wp.float64,
    ctl: wp.array(dtype=wp.int32),
    held: wp.array(dtype=wp.int32),
    # Data in:
    force: wp.array(dtype=wp.vec2d),
    torque: wp.array(dtype=wp.float64),
    # Data in/out:
    relaxed_force: wp.array(dtype=wp.vec2d),
    relaxed_torque: wp.array(dtype=wp.float64),
    r_prev: wp.array(dtype=wp.vec3d),
    w: wp.array(dtype=wp.float64),
    acc: wp.array(dtype=wp.float64),
    stats: wp.array(dtype=wp.float64),
):
    """G^k = G^{k-1} + w (F^k - G^{k-1}) per body; the force residual into acc. Bodies that do not take
    part get G = F (their force does not feed back: fixed, prescribed and held bodies). ``w`` keeps each
    body's factor of its last iteration across steps (0 before its first): RELAX_AITKEN_CARRY starts the
    next step from it."""
    b = wp.tid()
    f = force[b]
    if not takes_part(inv_mass[b], held[b]):
        relaxed_force[b] = f
        relaxed_torque[b] = torque[b]
        return
    lb = length[b]
    g = relaxed_force[b]
    r = wp.vec3d(f[0] - g[0], f[1] - g[1], (torque[b] - relaxed_torque[b]) / lb)
    om = w_initial[b]
    if mode == RELAX_AITKEN_CARRY and ctl[1] == 0 and w[b] > wp.float64(0.0):
        om = w[b]
    if ctl[1] > 0 and mode != RELAX_CONSTANT:
        dr = r - r_prev[b]
        den = wp.dot(dr, dr)
        om = w[b]
        if den > wp.float64(0.0):
            om = wp.clamp(-w[b] * wp.dot(r_prev[b], dr) / den, w_min, wp.float64(1.0))
    relaxed_force[b] = g + om * wp.vec2d(r[0], r[1])
    relaxed_torque[b] = relaxed_torque[b] + om * r[2] * lb
    r_prev[b] = r
    w[b] = om
    wp.atomic_max(acc, ACC_FORCE, wp.length(r))
    wp.atomic_min(stats, CSTAT_RELAXATION, om)


@wp.kernel
def body_change(
    # Model:
    inv_mass: wp.array(dtype=wp.float64),
    length: wp.array(dtype=wp.float64),
    held: wp.array(dtype=wp.int32),
    # Data in:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    x_est: wp.array(dtype=wp.vec2d),
    theta_est: wp.array(dtype=wp.float64),
    v_est: wp.array(dtype=wp.vec2d),
    omega_est: wp.array(dtype=wp.float64),
    # Data out:
    acc: wp.array(dtype=wp.float64),
):
    """Change of each moving body's pose and velocity since the estimate the fluid was solved with."""
    b = wp.tid()
    if not takes_part(inv_mass[b], held[b]):
        return
    lb = length[b]
    dp = wp.length(x[b] - x_est[b]) + lb * wp.abs(theta[b] - theta_est[b])
    dv = wp.length(v[b] - v_est[b]) + lb * wp.abs(omega[b] - omega_est[b])
    wp.atomic_max(acc, ACC_POSITION, dp)
    wp.atomic_max(acc, ACC_VELOCITY, dv)


@wp.kernel
def coupling_control(
    tol_position: wp.float64,
    tol_velocity: wp.float64,
    tol_force: wp.float64,
    max_iter: int,
    acc: wp.array(dtype=wp.float64),
    ctl: wp.array(dtype=wp.int32),
    stats: wp.array(dtype=wp.float64),
):
    """Converged when all three residuals are within their tolerances; else iterate up to the cap.
    A non-finite residual stops the loop (the health check reports the diverged state)."""
    k = ctl[1] + 1
    ctl[1] = k
    dp = acc[ACC_POSITION]
    dv = acc[ACC_VELOCITY]
    df = acc[ACC_FORCE]
    converged = dp <= tol_position and dv <= tol_velocity and df <= tol_force
    finite = wp.isfinite(dp) and wp.isfinite(dv) and wp.isfinite(df)
    stats[CSTAT_ITERATIONS] = wp.float64(k)
    stats[CSTAT_POSITION] = dp
    stats[CSTAT_VELOCITY] = dv
    stats[CSTAT_FORCE] = df
    if converged or k >= max_iter or not finite:
        ctl[0] = 0
        stats[CSTAT_TOTAL_ITERATIONS] = stats[CSTAT_TOTAL_ITERATIONS] + wp.float64(k)
        stats[CSTAT_STEPS] = stats[CSTAT_STEPS] + wp.float64(1.0)
        stats[CSTAT_MAX_ITERATIONS] = wp.max(stats[CSTAT_MAX_ITERATIONS], wp.float64(k))
        if converged:
            stats[CSTAT_CONVERGED] = wp.float64(1.0)
        else:
            stats[CSTAT_NONCONVERGED] = stats[CSTAT_NONCONVERGED] + wp.float64(1.0)
    else:
        ctl[0] = 1
        stats[CSTAT_RELAXATION] = wp.float64(1.0)
    for s in range(ACC_COUNT):
        acc[s] = wp.float64(0.0)


@wp.func
def pair_repulsion(xi: wp.vec2d, xj: wp.vec2d, ri: wp.float64, rj: wp.float64, reach: wp.float64,
                   strength: wp.float64) -> wp.vec2d:
    d = xi - xj
    dist = wp.length(d)
    gap = dist - ri - rj
    f = wp.vec2d()
    if gap < reach and dist > wp.float64(0.0):
        s = (reach - wp.max(gap, wp.float64(0.0))) / reach
        f = (strength * s * s / dist) * d
    return f


@wp.kernel
def repulsion_forces(
    # Model:
    n_bodies: int,
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    inv_mass: wp.array(dtype=wp.float64),
    n_walls: int,
    wall_point: wp.array(dtype=wp.vec2d),
    wall_normal: wp.array(dtype=wp.vec2d),
    reach: wp.float64,
    strength: wp.float64,
    grid: CellGrid,
    search: wp.float64,
    # Data in:
    x: wp.array(dtype=wp.vec2d),
    # Data in/out:
    force: wp.array(dtype=wp.vec2d),
):
    """Short-range repulsion (Glowinski et al. 1999, Wan & Turek 2006) between bounding circles whose
    gap g is below the reach: ``strength ((reach - g) / reach)^2`` along the line of centres (walls:
    along the wall normal). Added to the hydrodynamic force of the moving bodies: it stands in for
    the lubrication pressure of the film that the grid does not resolve. Partners from the DEM's spatial
    hash (``grid.active``, centres within ``search`` of body i: its radius + the largest radius + the
    reach + the hash's staleness), or all bodies."""
    i = wp.tid()
    if inv_mass[i] <= wp.float64(0.0):
        return
    xi = x[i]
    ri = shapes.radius[shape_id[i]]
    f = wp.vec2d()
    if grid.active != 0:
        win = cell_window(grid, xi, ri + search)
        for w in range(win.count):
            c = window_cell(grid, win, w)
            for k in range(cell_fill(grid, c)):
                j = grid.bodies[c * grid.cap + k]
                if j != i:
                    f = f + pair_repulsion(xi, x[j], ri, shapes.radius[shape_id[j]], reach, strength)
    else:
        for j in range(n_bodies):
            if j != i:
                f = f + pair_repulsion(xi, x[j], ri, shapes.radius[shape_id[j]], reach, strength)
    for w in range(n_walls):
        nw = wall_normal[w]
        gap = wp.dot(xi - wall_point[w], nw) - ri
        if gap < reach:
            s = (reach - wp.max(gap, wp.float64(0.0))) / reach
            f = f + strength * s * s * nw
    force[i] = force[i] + f


@wp.kernel
def region_check(
    # Model:
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    motion: wp.array(dtype=wp.int32),
    box: wp.vec4d,
    # Data in:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    # Data out:
    flags: wp.array(dtype=wp.int32),
):
    """flags[0] = 1 + the largest index of a body whose outline has left ``box`` (x_lo, x_hi, y_lo, y_hi:
    the part of the uniform core where every marker's delta support fits). Disks by their radius,
    polygons by their vertices at the current angle (their bounding circle would flag a square lying
    flat against a wall)."""
    b = wp.tid()
    if motion[b] == MOTION_FIXED:  # checked before the run
        return
    sid = shape_id[b]
    p = x[b]
    r = shapes.radius[sid]
    lo = wp.vec2d(p[0] - r, p[1] - r)
    hi = wp.vec2d(p[0] + r, p[1] + r)
    if shapes.kind[sid] != SHAPE_DISK:
        c = wp.cos(theta[b])
        sn = wp.sin(theta[b])
        lo = p
        hi = p
        for k in range(shapes.vert_start[sid], shapes.vert_start[sid] + shapes.vert_count[sid]):
            v = shapes.verts[k]
            w = p + wp.vec2d(c * v[0] - sn * v[1], sn * v[0] + c * v[1])
            lo = wp.vec2d(wp.min(lo[0], w[0]), wp.min(lo[1], w[1]))
            hi = wp.vec2d(wp.max(hi[0], w[0]), wp.max(hi[1], w[1]))
    if lo[0] < box[0] or hi[0] > box[1] or lo[1] < box[2] or hi[1] > box[3] or not (
            wp.isfinite(p[0]) and wp.isfinite(p[1])):
        wp.atomic_max(flags, 0, b + 1)


@wp.kernel
def record_coupled_step(
    clock: wp.array(dtype=wp.float64),
    stats: wp.array(dtype=wp.float64),
    n_bodies: int,
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    hydro_force: wp.array(dtype=wp.vec2d),
    hydro_torque: wp.array(dtype=wp.float64),
    contact_force: wp.array(dtype=wp.vec2d),
    contact_torque: wp.array(dtype=wp.float64),
    counter: wp.array(dtype=wp.int32),
    hist: wp.array2d(dtype=wp.float64),
):
    """Write one row of the ring buffer: [t + dt, iterations, converged, position, velocity and force
    residuals, smallest relaxation factor] then per body [x, y, theta, vx, vy, omega, Fx, Fy, T,
    Fcx, Fcy, Tc] (RECORD_HEAD + RECORD_PER_BODY * b + k). One thread per body (at least one); the
    counter is advanced by ``ring_advance`` after it (a thread that advanced it here could move the row
    under the others; one thread over 10,000 bodies took 3.7 ms of a 47 ms step on an H100)."""
    b = wp.tid()
    row = counter[0] % hist.shape[0]
    if b == 0:
        hist[row, 0] = clock[0] + clock[1]
        for s in range(6):
            hist[row, 1 + s] = stats[s]
    if b < n_bodies:
        c = 7 + 12 * b
        p = x[b]
        u = v[b]
        f = hydro_force[b]
        g = contact_force[b]
        hist[row, c + 0] = p[0]
        hist[row, c + 1] = p[1]
        hist[row, c + 2] = theta[b]
        hist[row, c + 3] = u[0]
        hist[row, c + 4] = u[1]
        hist[row, c + 5] = omega[b]
        hist[row, c + 6] = f[0]
        hist[row, c + 7] = f[1]
        hist[row, c + 8] = hydro_torque[b]
        hist[row, c + 9] = g[0]
        hist[row, c + 10] = g[1]
        hist[row, c + 11] = contact_torque[b]


RECORD_HEAD = 7
RECORD_PER_BODY = 12
