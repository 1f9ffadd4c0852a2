"""Unresolved CFD-DEM (device code): void fraction, particle sampling, Di Felice drag, momentum
exchange, and the projection of the volume-averaged continuity equation. Host driver:
rcfdem_warp/unresolved/stepper.py; method: docs/unresolved.md.

Every particle-grid transfer uses one kernel, ``K(r) = (1 - (r/R)^2)^2`` for r < R (smooth, compact),
with weights normalised over the grid points that exist (the interior cells, or the faces that are
unknowns of the momentum equations), so that a particle near a wall keeps its whole volume and its
whole force: the solid volume on the grid equals the particles' volume, and the momentum the fluid
receives equals minus what the particles receive, both to round-off. Grids are uniform (spacing
hx, hy from x0, y0); a periodic axis wraps indices (the kernel radius is below half the period).

Particle loops: one thread per particle over the (2R/h)^2 points of its support, scattering with
atomic adds (the host limits the support, rcfdem_warp/unresolved/settings.py).
"""

from typing import Any

import warp as wp

from .fluid import G, Axis
from .linalg import row_range

wp.set_module_options({"enable_backward": False})

STAT_CLIPPED = wp.constant(0)  # cells whose void fraction was clipped at the minimum (this step)
STAT_MIN_EPS = wp.constant(1)  # smallest void fraction before clipping (this step)
STAT_CLIPPED_TOTAL = wp.constant(2)  # cumulative
STAT_MIN_EPS_EVER = wp.constant(3)  # cumulative minimum (initialise to 1)
STAT_COUNT = 4


@wp.struct
class UGrid:
    """Uniform grid geometry of the unresolved mode."""

    x0: wp.float64
    y0: wp.float64
    hx: wp.float64
    hy: wp.float64
    nx: int
    ny: int
    px: int  # periodic in x
    py: int


@wp.func
def kernel_weight(dx: wp.float64, dy: wp.float64, radius: wp.float64) -> wp.float64:
    s = (dx * dx + dy * dy) / (radius * radius)
    w = wp.float64(0.0)
    if s < wp.float64(1.0):
        w = (wp.float64(1.0) - s) * (wp.float64(1.0) - s)
    return w


@wp.func
def index_range(c: wp.float64, radius: wp.float64, lo: wp.float64, h: wp.float64, stagger: wp.float64,
                first: int, last: int, periodic: int):
    """Unwrapped indices k whose points lo + (k + stagger) h lie within radius of c; clamped to
    [first, last] on a non-periodic axis."""
    k0 = int(wp.ceil((c - radius - lo) / h - stagger))
    k1 = int(wp.floor((c + radius - lo) / h - stagger))
    if periodic == 0:
        k0 = wp.max(k0, first)
        k1 = wp.min(k1, last)
    return k0, k1


@wp.func
def wrap(k: int, n: int, periodic: int) -> int:
    r = k
    if periodic != 0:
        r = ((k % n) + n) % n
    return r


@wp.func
def support_sum(c: wp.vec2d, radius: wp.float64, g: UGrid, sx: wp.float64, sy: wp.float64, i_first: int,
                i_last: int, j_first: int, j_last: int) -> wp.float64:
    """Sum of the kernel over the points (x0 + (i + sx) hx, y0 + (j + sy) hy) of the index box."""
    i0, i1 = index_range(c[0], radius, g.x0, g.hx, sx, i_first, i_last, g.px)
    j0, j1 = index_range(c[1], radius, g.y0, g.hy, sy, j_first, j_last, g.py)
    s = wp.float64(0.0)
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            s += kernel_weight(g.x0 + (wp.float64(i) + sx) * g.hx - c[0], g.y0 + (wp.float64(j) + sy) * g.hy - c[1],
                               radius)
    return s


@wp.kernel
def spread_solid(x: wp.array(dtype=wp.vec2d), area: wp.array(dtype=wp.float64), radius: wp.array(dtype=wp.float64),
                 g: UGrid, solid: wp.array2d(dtype=wp.float64)):
    """solid[i, j] += the fraction of cell (i, j) that particle b's volume takes (normalised kernel)."""
    b = wp.tid()
    c = x[b]
    R = radius[b]
    half = wp.float64(0.5)
    s = support_sum(c, R, g, half, half, 0, g.nx - 1, 0, g.ny - 1)
    if s > wp.float64(0.0):
        scale = area[b] / (s * g.hx * g.hy)
        i0, i1 = index_range(c[0], R, g.x0, g.hx, half, 0, g.nx - 1, g.px)
        j0, j1 = index_range(c[1], R, g.y0, g.hy, half, 0, g.ny - 1, g.py)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                w = kernel_weight(g.x0 + (wp.float64(i) + half) * g.hx - c[0], g.y0 + (wp.float64(j) + half) * g.hy - c[1], R)
                if w > wp.float64(0.0):
                    wp.atomic_add(solid, wrap(i, g.nx, g.px), wrap(j, g.ny, g.py), scale * w)


@wp.kernel
def reset_step_stats(stats: wp.array(dtype=wp.float64)):
    stats[STAT_CLIPPED] = wp.float64(0.0)
    stats[STAT_MIN_EPS] = wp.float64(1.0)


@wp.kernel
def void_fraction(solid: wp.array2d(dtype=wp.float64), eps_min: wp.float64, eps: wp.array2d(dtype=wp.float64),
                  stats: wp.array(dtype=wp.float64)):
    """eps = 1 - solid, clipped at eps_min (clipped cells counted, the smallest unclipped value kept)."""
    i, j = wp.tid()
    e = wp.float64(1.0) - solid[i, j]
    wp.atomic_min(stats, STAT_MIN_EPS, e)
    wp.atomic_min(stats, STAT_MIN_EPS_EVER, e)
    if e < eps_min:
        e = eps_min
        wp.atomic_add(stats, STAT_CLIPPED, wp.float64(1.0))
        wp.atomic_add(stats, STAT_CLIPPED_TOTAL, wp.float64(1.0))
    eps[i, j] = e


@wp.kernel
def face_void_fraction(eps: wp.array2d(dtype=wp.float64), px: int, py: int, eps_x: wp.array2d(dtype=wp.float64),
                       eps_y: wp.array2d(dtype=wp.float64)):
    """eps on the faces (compact: eps_x[i, j] between cells i - 1 and i, i = 0..nx): the mean of the two
    cells; on a boundary face the cell's value (periodic: the wrapped mean)."""
    i, j = wp.tid()
    nx = eps.shape[0]
    ny = eps.shape[1]
    if j < ny:
        if i > 0 and i < nx:
            eps_x[i, j] = wp.float64(0.5) * (eps[i - 1, j] + eps[i, j])
        elif i == 0 or i == nx:
            e = eps[0, j] if i == 0 else eps[nx - 1, j]
            if px != 0:
                e = wp.float64(0.5) * (eps[nx - 1, j] + eps[0, j])
            eps_x[i, j] = e
    if i < nx:
        if j > 0 and j < ny:
            eps_y[i, j] = wp.float64(0.5) * (eps[i, j - 1] + eps[i, j])
        elif j == 0 or j == ny:
            e = eps[i, 0] if j == 0 else eps[i, ny - 1]
            if py != 0:
                e = wp.float64(0.5) * (eps[i, ny - 1] + eps[i, 0])
            eps_y[i, j] = e


@wp.func
def di_felice_coefficient(slip: wp.float64, eps: wp.float64, d: wp.float64, rho: wp.float64,
                          nu: wp.float64) -> wp.float64:
    """beta with F = beta (u_f - v) per unit depth: Di Felice (1994) with the frontal length d of a disk
    in place of a sphere's frontal area, F = 1/2 C_D(Re) rho d eps^2 |w| w eps^-chi, Re = eps |w| d / nu,
    C_D = (0.63 + 4.8 / sqrt(Re))^2, chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2). Written as
    (0.63 sqrt|w| + 4.8 sqrt(nu / (eps d)))^2 = C_D |w|, finite as |w| -> 0."""
    re = wp.max(eps * slip * d / nu, wp.float64(1e-12))
    lg = wp.log10(re)
    chi = wp.float64(3.7) - wp.float64(0.65) * wp.exp(-(wp.float64(1.5) - lg) * (wp.float64(1.5) - lg) / wp.float64(2.0))
    a = wp.float64(0.63) * wp.sqrt(slip) + wp.float64(4.8) * wp.sqrt(nu / (eps * d))
    return wp.float64(0.5) * rho * d * a * a * wp.pow(eps, wp.float64(2.0) - chi)


@wp.func
def sample_component(c: wp.vec2d, radius: wp.float64, g: UGrid, sx: wp.float64, sy: wp.float64, i_first: int,
                     i_last: int, j_first: int, j_last: int, vel: wp.array2d(dtype=Any), p: wp.array2d(dtype=Any),
                     dxf: wp.array(dtype=wp.float64), di: int, dj: int):
    """The kernel averages at c of one velocity component over its unknown faces (points x0 + (i + sx) hx,
    y0 + (j + sy) hy) and of the pressure gradient along it there ((di, dj): the component's axis)."""
    i0, i1 = index_range(c[0], radius, g.x0, g.hx, sx, i_first, i_last, g.px)
    j0, j1 = index_range(c[1], radius, g.y0, g.hy, sy, j_first, j_last, g.py)
    zero = wp.float64(0.0)
    s = zero
    mean = zero
    grad = zero
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            w = kernel_weight(g.x0 + (wp.float64(i) + sx) * g.hx - c[0], g.y0 + (wp.float64(j) + sy) * g.hy - c[1],
                              radius)
            if w > zero:
                I = wrap(i, g.nx, g.px) + G
                J = wrap(j, g.ny, g.py) + G
                s += w
                mean += w * wp.float64(vel[I, J])
                grad += w * (wp.float64(p[I, J]) - wp.float64(p[I - di, J - dj])) / dxf[I * di + J * dj]
    if s > zero:
        mean = mean / s
        grad = grad / s
    return mean, grad


@wp.func
def spread_component(c: wp.vec2d, radius: wp.float64, g: UGrid, sx: wp.float64, sy: wp.float64, i_first: int,
                     i_last: int, j_first: int, j_last: int, f: wp.float64, rho: wp.float64,
                     eps_f: wp.array2d(dtype=wp.float64), force: wp.array2d(dtype=Any)) -> wp.float64:
    """-f spread as a forcing (m/s^2) on the unknown faces of one component, -f w / (S rho eps_f V) with S
    the kernel's sum over them; returns the momentum rate they received, sum of rho eps_f V force."""
    zero = wp.float64(0.0)
    got = zero
    s = support_sum(c, radius, g, sx, sy, i_first, i_last, j_first, j_last)
    if s > zero:
        vol = g.hx * g.hy
        i0, i1 = index_range(c[0], radius, g.x0, g.hx, sx, i_first, i_last, g.px)
        j0, j1 = index_range(c[1], radius, g.y0, g.hy, sy, j_first, j_last, g.py)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                w = kernel_weight(g.x0 + (wp.float64(i) + sx) * g.hx - c[0],
                                  g.y0 + (wp.float64(j) + sy) * g.hy - c[1], radius)
                if w > zero:
                    iw = wrap(i, g.nx, g.px)
                    jw = wrap(j, g.ny, g.py)
                    val = force.dtype(-f * w / (s * rho * eps_f[iw, jw] * vol))
                    wp.atomic_add(force, iw + G, jw + G, val)
                    got += rho * eps_f[iw, jw] * vol * wp.float64(val)
    return got


@wp.kernel
def particle_forces(
    g: UGrid,
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    eps: wp.array2d(dtype=wp.float64),
    gx: Axis,
    gy: Axis,
    u_first: int,
    u_last: int,
    v_first: int,
    v_last: int,
    radius: wp.array(dtype=wp.float64),
    diameter: wp.array(dtype=wp.float64),
    area: wp.array(dtype=wp.float64),
    mass: wp.array(dtype=wp.float64),
    inv_mass: wp.array(dtype=wp.float64),
    rho: wp.float64,
    nu: wp.float64,
    gravity: wp.vec2d,
    mean_gradient: wp.vec2d,
    pressure_force: int,
    hole: int,
    clock: wp.array(dtype=wp.float64),
    x: wp.array(dtype=wp.vec2d),
    vel: wp.array(dtype=wp.vec2d),
    contact_force: wp.array(dtype=wp.vec2d),
    fluid_force: wp.array(dtype=wp.vec2d),
    drag: wp.array(dtype=wp.vec2d),
    sample: wp.array2d(dtype=wp.float64),
):
    """Per particle at the start of a step: the fluid velocity, void fraction and pressure gradient at
    the particle (normalised kernel over the unknown faces / cells; eps without the particle's own
    volume, with ``hole`` the correlation-hole correction), the Di Felice drag averaged over
    the step, the pressure-gradient force, buoyancy and the mean-gradient force of a periodic
    suspension; the sum into ``fluid_force`` (what the DEM integrates, constant over the step) and the
    drag alone into ``drag`` (what the fluid receives back, with the opposite sign).

    Drag over the step: with beta frozen and the other forces F_o (buoyant weight, pressure, last
    contact force) constant, v relaxes to v_inf = u_f + F_o / beta with time m / beta; the applied
    drag is beta (u_f - mean of v over the step), exact for free flight and stable for any dt.
    sample[b] = [u_f, v_f, eps_p, slip, Re, beta]."""
    b = wp.tid()
    c = x[b]
    R = radius[b]
    zero = wp.float64(0.0)
    half = wp.float64(0.5)
    # fluid velocity and pressure gradient at the particle, from the unknown faces of each component
    uf, dpx = sample_component(c, R, g, zero, half, u_first, u_last, 0, g.ny - 1, u, p, gx.dxf, 1, 0)
    vf, dpy = sample_component(c, R, g, half, zero, 0, g.nx - 1, v_first, v_last, v, p, gy.dxf, 0, 1)
    # void fraction around the particle: the kernel average of eps without the particle's own share
    # (its volume spread with weights w / S and sampled with the same weights: A sum(w^2) / (S^2 V);
    # 0.11 at R = 2 d), which the drag law's eps, that of the suspension around it, does not include
    e = zero
    se = zero
    se2 = zero
    i0, i1 = index_range(c[0], R, g.x0, g.hx, half, 0, g.nx - 1, g.px)
    j0, j1 = index_range(c[1], R, g.y0, g.hy, half, 0, g.ny - 1, g.py)
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            w = kernel_weight(g.x0 + (wp.float64(i) + half) * g.hx - c[0], g.y0 + (wp.float64(j) + half) * g.hy - c[1], R)
            if w > zero:
                se += w
                se2 += w * w
                e += w * eps[wrap(i, g.nx, g.px), wrap(j, g.ny, g.py)]
    se = wp.max(se, wp.float64(1e-300))
    own = area[b] * se2 / (se * se * g.hx * g.hy)
    e = wp.min(e / se + own, wp.float64(1.0))
    if hole != 0:
        # the correlation hole: no neighbour centre lies within a diameter, so the neighbours' solid
        # sampled around a particle is short by (1 - S(0)) times one particle's sampled share; S(0) of
        # hard disks (scaled-particle theory) at the estimate itself (a few fixed-point passes, contracting:
        # own (1 - S) changes by less than own 4 dphi)
        phi_o = wp.float64(1.0) - e
        phi = phi_o
        for _k in range(4):
            q = wp.max(wp.float64(1.0) - phi, wp.float64(0.0))
            s0 = q * q * q / (wp.float64(1.0) + phi)
            phi = wp.min(phi_o + own * (wp.float64(1.0) - s0), wp.float64(1.0))
        e = wp.float64(1.0) - phi
    ufl = wp.vec2d(uf, vf)
    slip_v = ufl - vel[b]
    slip = wp.length(slip_v)
    beta = di_felice_coefficient(slip, e, diameter[b], rho, nu)
    a = area[b]
    other = -rho * a * gravity - a * mean_gradient  # buoyancy (hydrostatic part of p) and a periodic mean gradient
    if pressure_force != 0:
        other = other - rho * a * wp.vec2d(dpx, dpy)  # p is kinematic (p / rho)
    f_drag = wp.vec2d()
    if inv_mass[b] > zero:
        dt = clock[1]
        m = mass[b]
        tau = m / beta
        v_inf = ufl + (other + mass[b] * gravity + contact_force[b]) / beta
        r = dt / tau
        phi = wp.float64(1.0) - half * r  # (1 - exp(-r)) / r, with its series where r is tiny
        if r > wp.float64(1e-6):
            phi = (wp.float64(1.0) - wp.exp(-r)) / r
        v_mean = v_inf + (vel[b] - v_inf) * phi
        f_drag = beta * (ufl - v_mean)
    drag[b] = f_drag
    fluid_force[b] = f_drag + other
    sample[b, 0] = uf
    sample[b, 1] = vf
    sample[b, 2] = e
    sample[b, 3] = slip
    sample[b, 4] = e * slip * diameter[b] / nu
    sample[b, 5] = beta


@wp.kernel
def spread_exchange(
    g: UGrid,
    x: wp.array(dtype=wp.vec2d),
    radius: wp.array(dtype=wp.float64),
    drag: wp.array(dtype=wp.vec2d),
    rho: wp.float64,
    eps_x: wp.array2d(dtype=wp.float64),
    eps_y: wp.array2d(dtype=wp.float64),
    u_first: int,
    u_last: int,
    v_first: int,
    v_last: int,
    force_u: wp.array2d(dtype=Any),
    force_v: wp.array2d(dtype=Any),
    total: wp.array(dtype=wp.float64),
):
    """The reaction of each particle's drag onto the momentum equations: force_u (m/s^2) on the unknown
    u faces, -F_x w / (rho eps_f hx hy) with weights w normalised over those faces (so that the
    momentum rho eps f V summed over the faces is exactly -F_x), likewise v. total[0:2] += what the
    faces received (N/m), for the balance check."""
    b = wp.tid()
    c = x[b]
    R = radius[b]
    f = drag[b]
    zero = wp.float64(0.0)
    half = wp.float64(0.5)
    got_x = spread_component(c, R, g, zero, half, u_first, u_last, 0, g.ny - 1, f[0], rho, eps_x, force_u)
    got_y = spread_component(c, R, g, half, zero, 0, g.nx - 1, v_first, v_last, f[1], rho, eps_y, force_v)
    wp.atomic_add(total, 0, got_x)  # one atomic per particle, not per face
    wp.atomic_add(total, 1, got_y)


@wp.kernel
def wrap_positions(g: UGrid, x: wp.array(dtype=wp.vec2d)):
    """Bring particles that crossed a periodic side back into the domain."""
    b = wp.tid()
    c = x[b]
    if g.px != 0:
        lx = wp.float64(g.nx) * g.hx
        c = wp.vec2d(g.x0 + (c[0] - g.x0) - lx * wp.floor((c[0] - g.x0) / lx), c[1])
    if g.py != 0:
        ly = wp.float64(g.ny) * g.hy
        c = wp.vec2d(c[0], g.y0 + (c[1] - g.y0) - ly * wp.floor((c[1] - g.y0) / ly))
    x[b] = c


# ---------------------------------------------------------------------------------------------------
# the projection of the volume-averaged continuity equation: div(eps grad phi) = (div(eps u*) + deps/dt) / dt


@wp.kernel
def continuity_rhs(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    eps_x: wp.array2d(dtype=wp.float64),
    eps_y: wp.array2d(dtype=wp.float64),
    eps: wp.array2d(dtype=wp.float64),
    eps_old: wp.array2d(dtype=wp.float64),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    b: wp.array2d(dtype=Any),
):
    """b = -(net outward flux of eps u + (eps^{n+1} - eps^n) V / dt) / dt."""
    i, j = wp.tid()
    I = i + G
    J = j + G
    dt = clock[1]
    dx = gx.dxc[I]
    dy = gy.dxc[J]
    flux = (eps_x[i + 1, j] * wp.float64(u[I + 1, J]) - eps_x[i, j] * wp.float64(u[I, J])) * dy + (
        eps_y[i, j + 1] * wp.float64(v[I, J + 1]) - eps_y[i, j] * wp.float64(v[I, J])) * dx
    flux += (eps[i, j] - eps_old[i, j]) * dx * dy / dt
    b[i, j] = b.dtype(-flux / dt)


@wp.func
def weighted_value(x: wp.array2d(dtype=Any), sx: Any, sy: Any, eps_x: wp.array2d(dtype=wp.float64),
                   eps_y: wp.array2d(dtype=wp.float64), i: int, j: int):
    """(A x)[i, j] of the volume-weighted -div(eps grad x): the Poisson stencil with each face
    coefficient times the face's eps (boundary terms with the cell's)."""
    xc = wp.float64(x[i, j])
    ec = wp.float64(0.5) * (eps_x[i, j] + eps_x[i + 1, j])
    lap_x = (wp.float64(sx.cm[i]) * eps_x[i, j] * (xc - wp.float64(x[sx.im[i], j]))
             + wp.float64(sx.cp[i]) * eps_x[i + 1, j] * (xc - wp.float64(x[sx.ip[i], j]))
             + wp.float64(sx.ex[i]) * ec * xc)
    lap_y = (wp.float64(sy.cm[j]) * eps_y[i, j] * (xc - wp.float64(x[i, sy.im[j]]))
             + wp.float64(sy.cp[j]) * eps_y[i, j + 1] * (xc - wp.float64(x[i, sy.ip[j]]))
             + wp.float64(sy.ex[j]) * ec * xc)
    return wp.float64(sy.w[j]) * lap_x + wp.float64(sx.w[i]) * lap_y


@wp.kernel
def weighted_apply(x: wp.array2d(dtype=Any), sx: Any, sy: Any, eps_x: wp.array2d(dtype=wp.float64),
                   eps_y: wp.array2d(dtype=wp.float64), nb: int, y: wp.array2d(dtype=Any),
                   acc: wp.array(dtype=wp.float64), slot: int):
    """y = A x and acc[slot] += x . y (rows layout of kernels/linalg.py; one atomic per block)."""
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    s = wp.float64(0.0)
    if i < x.shape[0]:
        for j in range(j0, j1, js):
            val = weighted_value(x, sx, sy, eps_x, eps_y, i, j)
            y[i, j] = y.dtype(val)
            s += val * wp.float64(x[i, j])
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.kernel
def weighted_residual(x: wp.array2d(dtype=Any), b: wp.array2d(dtype=Any), sx: Any, sy: Any,
                      eps_x: wp.array2d(dtype=wp.float64), eps_y: wp.array2d(dtype=wp.float64), nb: int,
                      r: wp.array2d(dtype=Any), acc: wp.array(dtype=wp.float64), slot: int):
    """r = b - A x and acc[slot] += r . r."""
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, x.shape[1])
    s = wp.float64(0.0)
    if i < x.shape[0]:
        for j in range(j0, j1, js):
            val = wp.float64(b[i, j]) - weighted_value(x, sx, sy, eps_x, eps_y, i, j)
            r[i, j] = r.dtype(val)
            s += val * val
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)

from ._generic import register_float_overloads  # noqa: E402
from .linalg import STENCIL_TYPES  # noqa: E402

register_float_overloads(globals(), STENCIL_TYPES)
