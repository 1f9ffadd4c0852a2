"""Direct-forcing immersed boundary: body and marker kinematics, the multi-direct forcing loop, and
the velocity composition of the outer (pressure) loop. Host driver: rcfdem_warp/ibm/stepper.py.

Marker data is flat over all bodies, float64: ``m_body`` (owner), ``m_local`` (body frame),
``m_weight`` (volume dV = arc length x h), ``m_pos``/``m_vel`` (world position and rigid-body
velocity at t^{n+1}), ``m_force`` (the accumulated forcing F per unit mass, m/s^2), ``m_dforce``
(the increment of the current inner iteration), ``m_prev`` (interpolated velocity of the previous
outer iteration).

One inner (multi-direct forcing) iteration, with w the working velocity on the grid:
``dF = relax (V - I w) / dt``; ``F += dF``; ``f += D(dF)``; ``w += dt D(dF)``. The loop checks the
relative RMS slip ``|V - I w| / U_ref`` *before* each update and stops at the tolerance or the cap,
so the number of iterations is the number of updates applied.

Control arrays (int32): ``ctl[0]`` continue flag (the ``wp.capture_while`` condition), ``ctl[1]``
iteration count. Statistics (float64) ``stats``: see ``STAT_*`` below.
"""

from typing import Any

import warp as wp

from .dem_integrate import MOTION_PRESCRIBED, Prescribed, harmonic
from .ibm_delta import Lattice, interp_at, spread_pair
from .linalg import row_range

# stats slots (per step unless noted)
STAT_INNER_ITERS = wp.constant(0)  # forcing updates in this step (all outer iterations and corrections)
STAT_INNER_RES = wp.constant(1)  # relative RMS slip before the last check of the last inner loop
STAT_OUTER_ITERS = wp.constant(2)  # pressure solves in this step (all corrections)
STAT_SLIP_RMS = wp.constant(3)  # relative RMS slip of u^{n+1} at the markers (after the projection)
STAT_SLIP_MAX = wp.constant(4)  # relative max slip of u^{n+1}
STAT_OUTER_CHANGE = wp.constant(5)  # relative RMS change of I u^{n+1} between the last two outer iterations (-1: one)
STAT_INNER_LAST = wp.constant(6)  # forcing updates in the last outer iteration
STAT_PREDICTOR_SLIP = wp.constant(7)  # relative RMS slip of the predictor (before any forcing)
STAT_INNER_CAPPED = wp.constant(8)  # inner loops of this step that stopped at the cap above the tolerance
STAT_TOTAL_INNER = wp.constant(10)  # cumulative: forcing updates since the start
STAT_TOTAL_OUTER = wp.constant(11)  # cumulative: pressure solves since the start
STAT_STEPS = wp.constant(12)  # cumulative: steps
STAT_MAX_SLIP = wp.constant(13)  # cumulative: largest relative max slip after a step
STAT_NONFINITE = wp.constant(14)  # cumulative: steps whose slip was not finite
STAT_COUNT = 16


@wp.func
def block_sum_and_max(acc: wp.array(dtype=wp.float64), sum_slot: int, value: wp.float64, max_slot: int,
                      peak: wp.float64, tid: int):
    """acc[sum_slot] += the block's sum of value, acc[max_slot] = max(it, the block's largest peak): one
    atomic of each per block (every thread of the block must call it)."""
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(value)), offset=sum_slot)
    m = wp.tile_max(wp.tile(peak))
    if tid % wp.block_dim() == 0:
        wp.atomic_max(acc, max_slot, m[0])


@wp.kernel
def update_prescribed_bodies(
    # Model:
    motion: wp.array(dtype=wp.int32),
    presc_index: wp.array(dtype=wp.int32),
    presc: wp.array(dtype=Prescribed),
    clock: wp.array(dtype=wp.float64),
    # State in/out:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    v_prev: wp.array(dtype=wp.vec2d),
    omega_prev: wp.array(dtype=wp.float64),
):
    """Keep v^n in v_prev; prescribed bodies get their exact pose and velocity at t + dt (the other
    bodies are left to whoever moves them: fixed ones do not move, free ones belong to the DEM)."""
    b = wp.tid()
    v_prev[b] = v[b]
    omega_prev[b] = omega[b]
    if motion[b] == MOTION_PRESCRIBED:
        p = presc[presc_index[b]]
        tau = clock[0] + clock[1] - p.t0
        hx = harmonic(tau, p.v0[0], p.amp[0], p.freq, p.phase)
        hy = harmonic(tau, p.v0[1], p.amp[1], p.freq, p.phase)
        hw = harmonic(tau, p.w0, p.wamp, p.wfreq, p.wphase)
        x[b] = p.x0 + wp.vec2d(hx[0], hy[0])
        v[b] = wp.vec2d(hx[1], hy[1])
        theta[b] = p.theta0 + hw[0]
        omega[b] = hw[1]


@wp.kernel
def place_markers(
    # Model:
    m_body: wp.array(dtype=wp.int32),
    m_local: wp.array(dtype=wp.vec2d),
    # Body state in:
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    # Data out:
    m_pos: wp.array(dtype=wp.vec2d),
    m_vel: wp.array(dtype=wp.vec2d),
):
    """World position X = x_b + R(theta) X_local and rigid velocity V = v_b + omega x (X - x_b)."""
    k = wp.tid()
    b = m_body[k]
    c = wp.cos(theta[b])
    s = wp.sin(theta[b])
    q = m_local[k]
    r = wp.vec2d(c * q[0] - s * q[1], s * q[0] + c * q[1])
    m_pos[k] = x[b] + r
    w = omega[b]
    m_vel[k] = v[b] + wp.vec2d(-w * r[1], w * r[0])


@wp.kernel
def begin_step(stats: wp.array(dtype=wp.float64)):
    for s in range(10):
        stats[s] = wp.float64(0.0)


@wp.kernel
def begin_correction(stats: wp.array(dtype=wp.float64), ctl_outer: wp.array(dtype=wp.int32)):
    """Start the outer loop of one correction (a step has one per coupling iteration)."""
    stats[STAT_OUTER_CHANGE] = wp.float64(-1.0)
    ctl_outer[0] = 1
    ctl_outer[1] = 0


@wp.kernel
def reset_loop(ctl: wp.array(dtype=wp.int32), acc: wp.array(dtype=wp.float64)):
    ctl[0] = 1
    ctl[1] = 0
    for s in range(4):
        acc[s] = wp.float64(0.0)


@wp.kernel
def forcing_residual(
    # Model:
    kind: int,
    lat_u: Lattice,
    lat_v: Lattice,
    relax: wp.float64,
    clock: wp.array(dtype=wp.float64),
    n_markers: int,
    # Data in:
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    m_pos: wp.array(dtype=wp.vec2d),
    m_vel: wp.array(dtype=wp.vec2d),
    # Data out:
    m_dforce: wp.array(dtype=wp.vec2d),
    acc: wp.array(dtype=wp.float64),
    flags: wp.array(dtype=wp.int32),
):
    """Slip r = V - I w at each marker; dF = relax r / dt; acc[0] += |r|^2, acc[1] = max |r|. Launched
    over whole blocks (threads from n_markers on add nothing): each block combines its markers first, one
    atomic per block (one per marker to a single address serialises: 5e5 markers at 10,000 disks)."""
    k = wp.tid()
    r2 = wp.float64(0.0)
    if k < n_markers:
        X = m_pos[k]
        U = wp.vec2d(interp_at(u, lat_u, kind, X, flags), interp_at(v, lat_v, kind, X, flags))
        r = m_vel[k] - U
        m_dforce[k] = (relax / clock[1]) * r
        r2 = wp.dot(r, r)
    block_sum_and_max(acc, 0, r2, 1, wp.sqrt(r2), k)


@wp.kernel
def inner_control(
    n_markers: wp.float64,
    inv_uref: wp.float64,
    tol: wp.float64,
    max_iter: int,
    acc: wp.array(dtype=wp.float64),
    ctl: wp.array(dtype=wp.int32),
    ctl_outer: wp.array(dtype=wp.int32),
    stats: wp.array(dtype=wp.float64),
):
    """Decide whether to apply another forcing update (check before update)."""
    it = ctl[1]
    res = wp.sqrt(acc[0] / n_markers) * inv_uref
    if it == 0 and ctl_outer[1] == 0:
        stats[STAT_PREDICTOR_SLIP] = res
    stats[STAT_INNER_RES] = res
    go = res > tol and it < max_iter and wp.isfinite(res)
    if go:
        ctl[1] = it + 1
        stats[STAT_INNER_ITERS] = stats[STAT_INNER_ITERS] + wp.float64(1.0)
        ctl[0] = 1
    else:
        ctl[0] = 0
        stats[STAT_INNER_LAST] = wp.float64(it)
        if it >= max_iter and res > tol:
            stats[STAT_INNER_CAPPED] = stats[STAT_INNER_CAPPED] + wp.float64(1.0)
    acc[0] = wp.float64(0.0)
    acc[1] = wp.float64(0.0)


@wp.kernel
def forcing_update(
    # Model:
    kind: int,
    lat_u: Lattice,
    lat_v: Lattice,
    m_weight: wp.array(dtype=wp.float64),
    inv_h2: wp.float64,
    clock: wp.array(dtype=wp.float64),
    ctl: wp.array(dtype=wp.int32),
    # Data in:
    m_pos: wp.array(dtype=wp.vec2d),
    m_dforce: wp.array(dtype=wp.vec2d),
    # Data in/out:
    m_force: wp.array(dtype=wp.vec2d),
    fu: wp.array2d(dtype=Any),
    fv: wp.array2d(dtype=Any),
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    flags: wp.array(dtype=wp.int32),
):
    """When ctl[0] is set: F += dF, f += D(dF), w += dt D(dF)."""
    if ctl[0] == 0:
        return
    k = wp.tid()
    X = m_pos[k]
    dF = m_dforce[k]
    m_force[k] = m_force[k] + dF
    s = m_weight[k] * inv_h2
    dt = clock[1]
    spread_pair(fu, dF[0] * s, u, dt * dF[0] * s, lat_u, kind, X, flags)
    spread_pair(fv, dF[1] * s, v, dt * dF[1] * s, lat_v, kind, X, flags)


@wp.kernel
def compose_velocity(
    base: wp.array2d(dtype=Any),
    force: wp.array2d(dtype=Any),
    clock: wp.array(dtype=wp.float64),
    nb: int,
    out: wp.array2d(dtype=Any),
):
    """out = base + dt force over the whole (ghosted) array: u* = u*_K + dt f."""
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, out.shape[1])
    if i < out.shape[0]:
        dt = clock[1]
        for j in range(j0, j1, js):
            out[i, j] = out.dtype(wp.float64(base[i, j]) + dt * wp.float64(force[i, j]))


@wp.kernel
def outer_residual(
    # Model:
    kind: int,
    lat_u: Lattice,
    lat_v: Lattice,
    ctl_outer: wp.array(dtype=wp.int32),
    n_markers: int,
    # Data in:
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    m_pos: wp.array(dtype=wp.vec2d),
    m_vel: wp.array(dtype=wp.vec2d),
    # Data in/out:
    m_prev: wp.array(dtype=wp.vec2d),
    acc: wp.array(dtype=wp.float64),
    flags: wp.array(dtype=wp.int32),
):
    """After a projection: slip V - I u^{n+1} (acc[0], acc[1]) and change of I u^{n+1} since the previous
    outer iteration (acc[2], acc[3]); m_prev = I u^{n+1}. Whole blocks, as forcing_residual."""
    k = wp.tid()
    r2 = wp.float64(0.0)
    d2 = wp.float64(0.0)
    if k < n_markers:
        X = m_pos[k]
        U = wp.vec2d(interp_at(u, lat_u, kind, X, flags), interp_at(v, lat_v, kind, X, flags))
        r = m_vel[k] - U
        r2 = wp.dot(r, r)
        if ctl_outer[1] > 0:
            d = U - m_prev[k]
            d2 = wp.dot(d, d)
        m_prev[k] = U
    block_sum_and_max(acc, 0, r2, 1, wp.sqrt(r2), k)
    block_sum_and_max(acc, 2, d2, 3, wp.sqrt(d2), k)


@wp.kernel
def outer_control(
    n_markers: wp.float64,
    inv_uref: wp.float64,
    tol: wp.float64,
    max_iter: int,
    acc: wp.array(dtype=wp.float64),
    ctl_outer: wp.array(dtype=wp.int32),
    stats: wp.array(dtype=wp.float64),
):
    """Converged when the slip after the projection, or (from the second iteration on) its change
    between iterations, is within the tolerance; else continue up to the cap."""
    k = ctl_outer[1] + 1
    ctl_outer[1] = k
    stats[STAT_OUTER_ITERS] = stats[STAT_OUTER_ITERS] + wp.float64(1.0)
    slip = wp.sqrt(acc[0] / n_markers) * inv_uref
    stats[STAT_SLIP_RMS] = slip
    stats[STAT_SLIP_MAX] = acc[1] * inv_uref
    converged = slip <= tol
    if k >= 2:
        change = wp.sqrt(acc[2] / n_markers) * inv_uref
        stats[STAT_OUTER_CHANGE] = change
        if change <= tol:
            converged = True
    if converged or k >= max_iter or not wp.isfinite(slip):
        ctl_outer[0] = 0
    else:
        ctl_outer[0] = 1
    for s in range(4):
        acc[s] = wp.float64(0.0)


@wp.kernel
def end_step(stats: wp.array(dtype=wp.float64)):
    stats[STAT_TOTAL_INNER] = stats[STAT_TOTAL_INNER] + stats[STAT_INNER_ITERS]
    stats[STAT_TOTAL_OUTER] = stats[STAT_TOTAL_OUTER] + stats[STAT_OUTER_ITERS]
    stats[STAT_STEPS] = stats[STAT_STEPS] + wp.float64(1.0)
    s = stats[STAT_SLIP_MAX]
    if wp.isfinite(s):
        stats[STAT_MAX_SLIP] = wp.max(stats[STAT_MAX_SLIP], s)
    else:
        stats[STAT_NONFINITE] = stats[STAT_NONFINITE] + wp.float64(1.0)


from ._generic import register_float_overloads  # noqa: E402

register_float_overloads(globals())
