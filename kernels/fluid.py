"""Kernels of the incompressible Navier-Stokes step on the MAC grid (layout in rcfdem_warp/grid.py).

Scheme (rcfdem_warp/fluid.py has the derivation): Adams-Bashforth 2 (variable step) for convection,
Crank-Nicolson or AB2 for diffusion, incremental pressure correction. Convection is in divergence
form with linear interpolation of the transported and transporting velocities on stretched grids
(central, default) or QUICK for the transported value (upwind-biased). The ``clock`` device array
holds ``[t, dt, dt_prev]`` so that a captured step stays valid as dt changes.

Kernels write the explicit increment ``rhs = u* - u^n`` (without the immersed-boundary forcing) of
the unknown faces into compact arrays and update the stored convective term in place.
"""

from typing import Any

import warp as wp

# forward-only kernels: half the compile time. CUDA: at most 64 registers per thread, measured on an H100
# (bench_fluid --max-registers, docs/benchmarks.md): 4 % faster steps at 2048² and 4096² than no cap;
# 48, 40 and 32 spill and are slower.
wp.set_module_options({"enable_backward": False, "cuda_max_registers": 64})

from .linalg import row_range

G = wp.constant(2)


@wp.struct
class Axis:
    """Ghosted 1D geometry of one axis (index k <-> physical index k - G)."""

    xc: wp.array(dtype=wp.float64)  # cell centres
    dxc: wp.array(dtype=wp.float64)  # cell widths
    dxf: wp.array(dtype=wp.float64)  # distance between the centres either side of each face


@wp.func
def quick(vel: wp.float64, qm: wp.float64, q0: wp.float64, q1: wp.float64, q2: wp.float64):
    """Face value between q0 and q1 for transporting velocity ``vel`` (QUICK, uniform weights)."""
    mid = wp.float64(0.5) * (q0 + q1)
    if vel >= wp.float64(0.0):
        return mid - wp.float64(0.125) * (q1 - wp.float64(2.0) * q0 + qm)
    return mid - wp.float64(0.125) * (q0 - wp.float64(2.0) * q1 + q2)


@wp.func
def ab2_weights(clock: wp.array(dtype=wp.float64)):
    dt = clock[1]
    dtp = clock[2]
    r = wp.float64(0.0)
    if dtp > wp.float64(0.0):
        r = dt / dtp
    return wp.float64(1.0) + wp.float64(0.5) * r, -wp.float64(0.5) * r


@wp.func
def momentum_rhs_u_rows(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    nu: wp.float64,
    body_force: wp.float64,
    scheme: int,
    implicit_diffusion: int,
    off_x: int,
    off_y: int,
    nb: int,
    conv: wp.array2d(dtype=Any),
    rhs: wp.array2d(dtype=Any),
    tid: int,
):
    """rhs = dt * (-AB2(H) - dp/dx + f_b [+ nu L u^n with Crank-Nicolson]) on the unknown u-faces."""
    a, b0, b1, js = row_range(tid, nb, rhs.shape[1])
    if a < rhs.shape[0]:
        I = a + off_x
        dt = clock[1]
        w0, w1 = ab2_weights(clock)
        dxf = gx.dxf[I]
        dxc_e = gx.dxc[I]
        dxc_w = gx.dxc[I - 1]
        wxv = wp.float64(0.5) * dxc_w / dxf  # weight of v[I] at the face position between centres I-1, I
        for bcol in range(b0, b1, js):
            J = bcol + off_y
            uC = wp.float64(u[I, J])
            uE = wp.float64(u[I + 1, J])
            uW = wp.float64(u[I - 1, J])
            uN = wp.float64(u[I, J + 1])
            uS = wp.float64(u[I, J - 1])
            dyc = gy.dxc[J]
            dyf_n = gy.dxf[J + 1]
            dyf_s = gy.dxf[J]
            # x-fluxes at the cell centres east and west of the face
            ue = wp.float64(0.5) * (uC + uE)
            uw = wp.float64(0.5) * (uW + uC)
            # y-fluxes at the corners north and south
            un = uC + (uN - uC) * (wp.float64(0.5) * dyc / dyf_n)
            us = uS + (uC - uS) * (wp.float64(0.5) * gy.dxc[J - 1] / dyf_s)
            vn = wp.float64(v[I - 1, J + 1]) + (wp.float64(v[I, J + 1]) - wp.float64(v[I - 1, J + 1])) * wxv
            vs = wp.float64(v[I - 1, J]) + (wp.float64(v[I, J]) - wp.float64(v[I - 1, J])) * wxv
            qe = ue
            qw = uw
            qn = un
            qs = us
            if scheme == 1:
                qe = quick(ue, uW, uC, uE, wp.float64(u[I + 2, J]))
                qw = quick(uw, wp.float64(u[I - 2, J]), uW, uC, uE)
                qn = quick(vn, uS, uC, uN, wp.float64(u[I, J + 2]))
                qs = quick(vs, wp.float64(u[I, J - 2]), uS, uC, uN)
            h = (ue * qe - uw * qw) / dxf + (vn * qn - vs * qs) / dyc
            lap = ((uE - uC) / dxc_e - (uC - uW) / dxc_w) / dxf + ((uN - uC) / dyf_n - (uC - uS) / dyf_s) / dyc
            if implicit_diffusion == 0:
                h = h - nu * lap
            hold = wp.float64(conv[a, bcol])
            conv[a, bcol] = conv.dtype(h)
            val = -(w0 * h + w1 * hold) - (wp.float64(p[I, J]) - wp.float64(p[I - 1, J])) / dxf + body_force
            if implicit_diffusion != 0:
                val = val + nu * lap
            rhs[a, bcol] = rhs.dtype(dt * val)


@wp.func
def momentum_rhs_v_rows(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    nu: wp.float64,
    body_force: wp.float64,
    scheme: int,
    implicit_diffusion: int,
    off_x: int,
    off_y: int,
    nb: int,
    conv: wp.array2d(dtype=Any),
    rhs: wp.array2d(dtype=Any),
    tid: int,
):
    """rhs = dt * (-AB2(H) - dp/dy + f_b [+ nu L v^n]) on the unknown v-faces."""
    a, b0, b1, js = row_range(tid, nb, rhs.shape[1])
    if a < rhs.shape[0]:
        I = a + off_x
        dt = clock[1]
        w0, w1 = ab2_weights(clock)
        dxc = gx.dxc[I]
        dxf_e = gx.dxf[I + 1]
        dxf_w = gx.dxf[I]
        we = wp.float64(0.5) * dxc / dxf_e
        ww = wp.float64(0.5) * gx.dxc[I - 1] / dxf_w
        for bcol in range(b0, b1, js):
            J = bcol + off_y
            vC = wp.float64(v[I, J])
            vN = wp.float64(v[I, J + 1])
            vS = wp.float64(v[I, J - 1])
            vE = wp.float64(v[I + 1, J])
            vW = wp.float64(v[I - 1, J])
            dyf = gy.dxf[J]
            dyc_n = gy.dxc[J]
            dyc_s = gy.dxc[J - 1]
            wyu = wp.float64(0.5) * dyc_s / dyf
            vn = wp.float64(0.5) * (vC + vN)
            vs = wp.float64(0.5) * (vS + vC)
            ve = vC + (vE - vC) * we
            vw = vW + (vC - vW) * ww
            ue = wp.float64(u[I + 1, J - 1]) + (wp.float64(u[I + 1, J]) - wp.float64(u[I + 1, J - 1])) * wyu
            uw = wp.float64(u[I, J - 1]) + (wp.float64(u[I, J]) - wp.float64(u[I, J - 1])) * wyu
            qn = vn
            qs = vs
            qe = ve
            qw = vw
            if scheme == 1:
                qn = quick(vn, vS, vC, vN, wp.float64(v[I, J + 2]))
                qs = quick(vs, wp.float64(v[I, J - 2]), vS, vC, vN)
                qe = quick(ue, vW, vC, vE, wp.float64(v[I + 2, J]))
                qw = quick(uw, wp.float64(v[I - 2, J]), vW, vC, vE)
            h = (vn * qn - vs * qs) / dyf + (ue * qe - uw * qw) / dxc
            lap = ((vN - vC) / dyc_n - (vC - vS) / dyc_s) / dyf + ((vE - vC) / dxf_e - (vC - vW) / dxf_w) / dxc
            if implicit_diffusion == 0:
                h = h - nu * lap
            hold = wp.float64(conv[a, bcol])
            conv[a, bcol] = conv.dtype(h)
            val = -(w0 * h + w1 * hold) - (wp.float64(p[I, J]) - wp.float64(p[I, J - 1])) / dyf + body_force
            if implicit_diffusion != 0:
                val = val + nu * lap
            rhs[a, bcol] = rhs.dtype(dt * val)


@wp.func
def explicit_increment(rhs: wp.array2d(dtype=Any), force: wp.array2d(dtype=Any), use_force: int, dt: wp.float64,
                       a: int, c: int, off_x: int, off_y: int):
    """rhs + dt f at unknown (a, c) (f on the ghosted face (a + off_x, c + off_y), when use_force is set)."""
    val = wp.float64(rhs[a, c])
    if use_force != 0:
        val = val + dt * wp.float64(force[a + off_x, c + off_y])
    return val


@wp.func
def add_to_face(field: wp.array2d(dtype=Any), i: int, j: int, val: wp.float64):
    field[i, j] = field.dtype(wp.float64(field[i, j]) + val)


@wp.func
def weight_rhs_rows(
    rhs: wp.array2d(dtype=Any),
    force: wp.array2d(dtype=Any),
    use_force: int,
    wx: wp.array(dtype=wp.float64),
    wy: wp.array(dtype=wp.float64),
    clock: wp.array(dtype=wp.float64),
    off_x: int,
    off_y: int,
    nb: int,
    correction: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    x0: wp.array2d(dtype=Any),
    tid: int,
):
    """b = V (rhs + dt f): the right-hand side of the momentum solve. Its initial guess is x0 = rhs + dt f
    plus the previous step's implicit correction (the solution minus the explicit increment, stored by
    apply_implicit_increment), which changes slowly from step to step."""
    a, b0, b1, js = row_range(tid, nb, rhs.shape[1])
    if a < rhs.shape[0]:
        dt = clock[1]
        for c in range(b0, b1, js):
            val = explicit_increment(rhs, force, use_force, dt, a, c, off_x, off_y)
            x0[a, c] = x0.dtype(val + wp.float64(correction[a, c]))
            b[a, c] = b.dtype(wx[a] * wy[c] * val)


@wp.func
def add_increment_rows(
    field: wp.array2d(dtype=Any),
    inc: wp.array2d(dtype=Any),
    force: wp.array2d(dtype=Any),
    use_force: int,
    clock: wp.array(dtype=wp.float64),
    off_x: int,
    off_y: int,
    nb: int,
    tid: int,
):
    """field += inc (+ dt f): applies the momentum increment to the unknown faces."""
    a, b0, b1, js = row_range(tid, nb, inc.shape[1])
    if a < inc.shape[0]:
        dt = clock[1]
        for c in range(b0, b1, js):
            add_to_face(field, a + off_x, c + off_y, explicit_increment(inc, force, use_force, dt, a, c, off_x, off_y))


@wp.func
def apply_implicit_increment_rows(
    field: wp.array2d(dtype=Any),
    inc: wp.array2d(dtype=Any),
    rhs: wp.array2d(dtype=Any),
    force: wp.array2d(dtype=Any),
    use_force: int,
    clock: wp.array(dtype=wp.float64),
    off_x: int,
    off_y: int,
    nb: int,
    correction: wp.array2d(dtype=Any),
    tid: int,
):
    """field += inc (the momentum solve's solution) and correction = inc - (rhs + dt f), the implicit
    part of the increment, kept as the next step's initial guess (weight_rhs)."""
    a, b0, b1, js = row_range(tid, nb, inc.shape[1])
    if a < inc.shape[0]:
        dt = clock[1]
        for c in range(b0, b1, js):
            d = wp.float64(inc[a, c])
            correction[a, c] = correction.dtype(d - explicit_increment(rhs, force, use_force, dt, a, c, off_x, off_y))
            add_to_face(field, a + off_x, c + off_y, d)


@wp.kernel
def divergence_rhs(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    nb: int,
    b: wp.array2d(dtype=Any),
):
    """b = -(net outward volume flux of each cell) / dt: the right-hand side of M phi = b."""
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, b.shape[1])
    if i < b.shape[0]:
        I = i + G
        inv_dt = wp.float64(1.0) / clock[1]
        dx = gx.dxc[I]
        for j in range(j0, j1, js):
            J = j + G
            flux = (wp.float64(u[I + 1, J]) - wp.float64(u[I, J])) * gy.dxc[J] + (
                wp.float64(v[I, J + 1]) - wp.float64(v[I, J])
            ) * dx
            b[i, j] = b.dtype(-flux * inv_dt)


@wp.func
def project_u_rows(
    u: wp.array2d(dtype=Any),
    phi: wp.array2d(dtype=Any),
    gx: Axis,
    clock: wp.array(dtype=wp.float64),
    first_face: int,
    last_face: int,
    ny: int,
    nb: int,
    tid: int,
):
    """u -= dt dphi/dx on faces first_face..last_face (the faces the projection corrects)."""
    a, j0, j1, js = row_range(tid, nb, ny)
    nf = last_face - first_face + 1
    if a < nf:
        I = a + first_face + G
        dt = clock[1]
        inv = dt / gx.dxf[I]
        for j in range(j0, j1, js):
            J = j + G
            u[I, J] = u.dtype(wp.float64(u[I, J]) - inv * (wp.float64(phi[I, J]) - wp.float64(phi[I - 1, J])))


@wp.func
def project_v_rows(
    v: wp.array2d(dtype=Any),
    phi: wp.array2d(dtype=Any),
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    first_face: int,
    last_face: int,
    nx: int,
    nb: int,
    tid: int,
):
    """v -= dt dphi/dy on y-faces first_face..last_face."""
    i, b0, b1, js = row_range(tid, nb, last_face - first_face + 1)
    if i < nx:
        I = i + G
        dt = clock[1]
        for bb in range(b0, b1, js):
            J = bb + first_face + G
            v[I, J] = v.dtype(wp.float64(v[I, J]) - dt / gy.dxf[J] * (wp.float64(phi[I, J]) - wp.float64(phi[I, J - 1])))


@wp.func
def update_pressure_rows(
    p: wp.array2d(dtype=Any),
    phi: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    rotational: wp.float64,
    nb: int,
    tid: int,
):
    """p += phi - rotational * div(u*)  (div u* = -b dt / V; rotational = nu/2 with Crank-Nicolson)."""
    i, j0, j1, js = row_range(tid, nb, b.shape[1])
    if i < b.shape[0]:
        I = i + G
        dt = clock[1]
        for j in range(j0, j1, js):
            J = j + G
            div = -wp.float64(b[i, j]) * dt / (gx.dxc[I] * gy.dxc[J])
            p[I, J] = p.dtype(wp.float64(p[I, J]) + wp.float64(phi[I, J]) - rotational * div)


# The step's kernels over the u and the v faces (and the cells) in one launch each: threads [0, n0) take
# the first block, the next ones the second (and [n0, n1) / [n1, ...) with a third); rcfdem_warp/launch.py
# Launcher.group. On a small grid a step is launch-bound, so each pair is one graph node fewer.


@wp.kernel
def momentum_rhs_pair(
    body_force0: wp.float64,
    off_x0: int,
    off_y0: int,
    nb0: int,
    conv0: wp.array2d(dtype=Any),
    rhs0: wp.array2d(dtype=Any),
    body_force1: wp.float64,
    off_x1: int,
    off_y1: int,
    nb1: int,
    conv1: wp.array2d(dtype=Any),
    rhs1: wp.array2d(dtype=Any),
    n0: int,
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    nu: wp.float64,
    scheme: int,
    implicit_diffusion: int,
):
    """The explicit increments of the u faces (block 0) and the v faces (block 1)."""
    tid = wp.tid()
    if tid < n0:
        momentum_rhs_u_rows(u, v, p, gx, gy, clock, nu, body_force0, scheme, implicit_diffusion, off_x0, off_y0, nb0,
                            conv0, rhs0, tid)
    else:
        momentum_rhs_v_rows(u, v, p, gx, gy, clock, nu, body_force1, scheme, implicit_diffusion, off_x1, off_y1, nb1,
                            conv1, rhs1, tid - n0)


@wp.kernel
def weight_rhs_pair(
    rhs0: wp.array2d(dtype=Any),
    force0: wp.array2d(dtype=Any),
    wx0: wp.array(dtype=wp.float64),
    wy0: wp.array(dtype=wp.float64),
    off_x0: int,
    off_y0: int,
    nb0: int,
    correction0: wp.array2d(dtype=Any),
    b0: wp.array2d(dtype=Any),
    x00: wp.array2d(dtype=Any),
    rhs1: wp.array2d(dtype=Any),
    force1: wp.array2d(dtype=Any),
    wx1: wp.array(dtype=wp.float64),
    wy1: wp.array(dtype=wp.float64),
    off_x1: int,
    off_y1: int,
    nb1: int,
    correction1: wp.array2d(dtype=Any),
    b1: wp.array2d(dtype=Any),
    x01: wp.array2d(dtype=Any),
    n0: int,
    use_force: int,
    clock: wp.array(dtype=wp.float64),
):
    """weight_rhs_rows of the u (block 0) and v (block 1) momentum systems."""
    tid = wp.tid()
    if tid < n0:
        weight_rhs_rows(rhs0, force0, use_force, wx0, wy0, clock, off_x0, off_y0, nb0, correction0, b0, x00, tid)
    else:
        weight_rhs_rows(rhs1, force1, use_force, wx1, wy1, clock, off_x1, off_y1, nb1, correction1, b1, x01, tid - n0)


@wp.kernel
def add_increment_pair(
    field0: wp.array2d(dtype=Any),
    inc0: wp.array2d(dtype=Any),
    force0: wp.array2d(dtype=Any),
    off_x0: int,
    off_y0: int,
    nb0: int,
    field1: wp.array2d(dtype=Any),
    inc1: wp.array2d(dtype=Any),
    force1: wp.array2d(dtype=Any),
    off_x1: int,
    off_y1: int,
    nb1: int,
    n0: int,
    use_force: int,
    clock: wp.array(dtype=wp.float64),
):
    """add_increment_rows of u (block 0) and v (block 1)."""
    tid = wp.tid()
    if tid < n0:
        add_increment_rows(field0, inc0, force0, use_force, clock, off_x0, off_y0, nb0, tid)
    else:
        add_increment_rows(field1, inc1, force1, use_force, clock, off_x1, off_y1, nb1, tid - n0)


@wp.kernel
def apply_implicit_increment_pair(
    field0: wp.array2d(dtype=Any),
    inc0: wp.array2d(dtype=Any),
    rhs0: wp.array2d(dtype=Any),
    force0: wp.array2d(dtype=Any),
    off_x0: int,
    off_y0: int,
    nb0: int,
    correction0: wp.array2d(dtype=Any),
    field1: wp.array2d(dtype=Any),
    inc1: wp.array2d(dtype=Any),
    rhs1: wp.array2d(dtype=Any),
    force1: wp.array2d(dtype=Any),
    off_x1: int,
    off_y1: int,
    nb1: int,
    correction1: wp.array2d(dtype=Any),
    n0: int,
    use_force: int,
    clock: wp.array(dtype=wp.float64),
):
    """apply_implicit_increment_rows of u (block 0) and v (block 1)."""
    tid = wp.tid()
    if tid < n0:
        apply_implicit_increment_rows(field0, inc0, rhs0, force0, use_force, clock, off_x0, off_y0, nb0, correction0, tid)
    else:
        apply_implicit_increment_rows(field1, inc1, rhs1, force1, use_force, clock, off_x1, off_y1, nb1, correction1,
                                      tid - n0)


@wp.kernel
def project_and_update_pressure(
    first_u: int,
    last_u: int,
    nb0: int,
    first_v: int,
    last_v: int,
    nb1: int,
    nb2: int,
    n0: int,
    n1: int,
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    phi: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    nx: int,
    ny: int,
    rotational: wp.float64,
):
    """The projection of the u faces (block 0) and the v faces (block 1), and the pressure update of the
    cells (block 2): each reads phi and writes its own field only."""
    tid = wp.tid()
    if tid < n0:
        project_u_rows(u, phi, gx, clock, first_u, last_u, ny, nb0, tid)
    elif tid < n1:
        project_v_rows(v, phi, gy, clock, first_v, last_v, nx, nb1, tid - n0)
    else:
        update_pressure_rows(p, phi, b, gx, gy, clock, rotational, nb2, tid - n1)


@wp.kernel
def side_flux(
    field: wp.array2d(dtype=Any),
    index: int,
    normal_axis: int,
    n_along: int,
    w_along: wp.array(dtype=wp.float64),
    acc: wp.array(dtype=wp.float64),
    slot: int,
):
    """acc[slot] += sum of the normal velocity times the face length along a side (one thread per face)."""
    k = wp.tid()
    s = wp.float64(0.0)
    if k < n_along:
        if normal_axis == 0:
            s = wp.float64(field[index, k + G]) * w_along[k + G]
        else:
            s = wp.float64(field[k + G, index]) * w_along[k + G]
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=slot)


@wp.kernel
def outflow_update(
    field: wp.array2d(dtype=Any),
    index: int,
    inner: int,
    normal_axis: int,
    n_along: int,
    dist: wp.float64,
    outward: wp.float64,
    length: wp.float64,
    convective: int,
    clock: wp.array(dtype=wp.float64),
    acc: wp.array(dtype=wp.float64),
    slot: int,
):
    """Normal velocity on an outflow side: du/dt + U_c du/dn = 0 (U_c = mean outflow speed) or du/dn = 0."""
    k = wp.tid()
    if k < n_along:
        if normal_axis == 0:
            ub = wp.float64(field[index, k + G])
            ui = wp.float64(field[inner, k + G])
        else:
            ub = wp.float64(field[k + G, index])
            ui = wp.float64(field[k + G, inner])
        new = ui
        if convective != 0:
            uc = wp.max(outward * acc[slot] / length, wp.float64(0.0))
            new = ub - clock[1] * uc * (ub - ui) / dist
        if normal_axis == 0:
            field[index, k + G] = field.dtype(new)
        else:
            field[k + G, index] = field.dtype(new)


@wp.kernel
def flow_stats(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    nb: int,
    nx: int,
    ny: int,
    acc: wp.array(dtype=wp.float64),
):
    """acc[0] = max(|u_c|/dx + |v_c|/dy) (CFL rate); acc[1] += number of non-finite velocities;
    acc[2] += kinetic energy (per unit density); acc[3] = max speed; acc[4] = max |div u|."""
    tid = wp.tid()
    i, j0, j1, js = row_range(tid, nb, ny)
    rate = wp.float64(0.0)
    bad = wp.float64(0.0)
    ke = wp.float64(0.0)
    vmax = wp.float64(0.0)
    dmax = wp.float64(0.0)
    if i < nx:
        I = i + G
        dx = gx.dxc[I]
        for j in range(j0, j1, js):
            J = j + G
            dy = gy.dxc[J]
            uw = wp.float64(u[I, J])
            ue = wp.float64(u[I + 1, J])
            vs = wp.float64(v[I, J])
            vn = wp.float64(v[I, J + 1])
            uc = wp.float64(0.5) * (uw + ue)
            vc = wp.float64(0.5) * (vs + vn)
            r = wp.abs(uc) / dx + wp.abs(vc) / dy
            if not (wp.isfinite(r)):
                bad += wp.float64(1.0)
            else:
                rate = wp.max(rate, r)
            ke += wp.float64(0.5) * (uc * uc + vc * vc) * dx * dy
            vmax = wp.max(vmax, wp.sqrt(uc * uc + vc * vc))
            d = wp.abs((ue - uw) / dx + (vn - vs) / dy)
            if wp.isfinite(d):
                dmax = wp.max(dmax, d)
    # block-wide maxima first: one atomic per block instead of one per thread
    m_rate = wp.tile_max(wp.tile(rate))
    m_vmax = wp.tile_max(wp.tile(vmax))
    m_dmax = wp.tile_max(wp.tile(dmax))
    if tid % wp.block_dim() == 0:
        wp.atomic_max(acc, 0, m_rate[0])
        wp.atomic_max(acc, 3, m_vmax[0])
        wp.atomic_max(acc, 4, m_dmax[0])
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(bad)), offset=1)
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(ke)), offset=2)


@wp.func
def pressure_end_of_step(
    p: wp.array2d(dtype=Any),
    phi: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    rotational: wp.float64,
    i: int,
    j: int,
):
    """The incremental scheme's pressure is centred at t^{n+1/2}; extrapolate it to t^{n+1} with the
    last increment (second order): p + inc * dt / (dt + dt_prev)."""
    I = i + G
    J = j + G
    dt = clock[1]
    dtp = clock[2]
    w = wp.float64(0.5)
    if dtp > wp.float64(0.0):
        w = dt / (dt + dtp)
    div = -wp.float64(b[i, j]) * dt / (gx.dxc[I] * gy.dxc[J])
    inc = wp.float64(phi[I, J]) - rotational * div
    return wp.float64(p[I, J]) + w * inc


@wp.kernel
def pressure_at_step_end(
    p: wp.array2d(dtype=Any),
    phi: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    rotational: wp.float64,
    out: wp.array2d(dtype=wp.float64),
):
    i, j = wp.tid()
    out[i, j] = pressure_end_of_step(p, phi, b, gx, gy, clock, rotational, i, j)


@wp.func
def wall_value(q_ghost: wp.float64, q0: wp.float64, q1: wp.float64):
    """Value at a side between a ghost and the first face inside, from the quadratic through the ghost
    and the two faces inside (exact for the wall ghosts of ``boundary.wall_ghost``)."""
    return (wp.float64(3.0) * q_ghost + wp.float64(6.0) * q0 - q1) / wp.float64(8.0)


@wp.func
def between(qa: wp.float64, qb: wp.float64, wa: wp.float64, wb: wp.float64):
    """Linear value at the face between two cells of widths wa and wb holding qa and qb."""
    return (qa * wb + qb * wa) / (wa + wb)


@wp.kernel
def node_velocity(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    nx: int,
    ny: int,
    periodic_x: int,
    periodic_y: int,
    out: wp.array3d(dtype=wp.float32),
):
    """Velocity at the grid nodes (out[k, i, j], i <= nx, j <= ny), from the faces either side:
    linear inside, ``wall_value`` on a non-periodic side, so a wall node gets the wall's velocity,
    which cell-centre output never shows."""
    i, j = wp.tid()
    if i <= nx and j <= ny:
        I = i + G
        J = j + G
        uu = between(wp.float64(u[I, J - 1]), wp.float64(u[I, J]), gy.dxc[J - 1], gy.dxc[J])
        if periodic_y == 0 and j == 0:
            uu = wall_value(wp.float64(u[I, J - 1]), wp.float64(u[I, J]), wp.float64(u[I, J + 1]))
        if periodic_y == 0 and j == ny:
            uu = wall_value(wp.float64(u[I, J]), wp.float64(u[I, J - 1]), wp.float64(u[I, J - 2]))
        vv = between(wp.float64(v[I - 1, J]), wp.float64(v[I, J]), gx.dxc[I - 1], gx.dxc[I])
        if periodic_x == 0 and i == 0:
            vv = wall_value(wp.float64(v[I - 1, J]), wp.float64(v[I, J]), wp.float64(v[I + 1, J]))
        if periodic_x == 0 and i == nx:
            vv = wall_value(wp.float64(v[I, J]), wp.float64(v[I - 1, J]), wp.float64(v[I - 2, J]))
        out[0, i, j] = wp.float32(uu)
        out[1, i, j] = wp.float32(vv)


@wp.kernel
def cell_centre_fields(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    phi: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    rotational: wp.float64,
    nx: int,
    ny: int,
    out: wp.array3d(dtype=wp.float32),
):
    """Output fields at cell centres: u, v, p (at t^{n+1}), vorticity, divergence (out[k, i, j])."""
    i, j = wp.tid()
    if i < nx and j < ny:
        I = i + G
        J = j + G
        dx = gx.dxc[I]
        dy = gy.dxc[J]
        uw = wp.float64(u[I, J])
        ue = wp.float64(u[I + 1, J])
        vs = wp.float64(v[I, J])
        vn = wp.float64(v[I, J + 1])
        out[0, i, j] = wp.float32(wp.float64(0.5) * (uw + ue))
        out[1, i, j] = wp.float32(wp.float64(0.5) * (vs + vn))
        out[2, i, j] = wp.float32(pressure_end_of_step(p, phi, b, gx, gy, clock, rotational, i, j))
        # vorticity dv/dx - du/dy at the centre from the four surrounding corners
        vE = wp.float64(0.5) * (wp.float64(v[I + 1, J]) + wp.float64(v[I + 1, J + 1]))
        vW = wp.float64(0.5) * (wp.float64(v[I - 1, J]) + wp.float64(v[I - 1, J + 1]))
        uN = wp.float64(0.5) * (wp.float64(u[I, J + 1]) + wp.float64(u[I + 1, J + 1]))
        uS = wp.float64(0.5) * (wp.float64(u[I, J - 1]) + wp.float64(u[I + 1, J - 1]))
        vc = wp.float64(0.5) * (vs + vn)
        uc = wp.float64(0.5) * (uw + ue)
        dvdx = ((vE - vc) / gx.dxf[I + 1] * gx.dxf[I] + (vc - vW) / gx.dxf[I] * gx.dxf[I + 1]) / (gx.dxf[I] + gx.dxf[I + 1])
        dudy = ((uN - uc) / gy.dxf[J + 1] * gy.dxf[J] + (uc - uS) / gy.dxf[J] * gy.dxf[J + 1]) / (gy.dxf[J] + gy.dxf[J + 1])
        out[3, i, j] = wp.float32(dvdx - dudy)
        out[4, i, j] = wp.float32((ue - uw) / dx + (vn - vs) / dy)


from ._generic import register_float_overloads  # noqa: E402

register_float_overloads(globals())


@wp.func
def bilinear(f: wp.array2d(dtype=Any), i: int, j: int, ax: wp.float64, ay: wp.float64):
    """f between (i, j) and (i + 1, j + 1) at fractions (ax, ay)."""
    one = wp.float64(1.0)
    return ((one - ax) * (one - ay) * wp.float64(f[i, j]) + ax * (one - ay) * wp.float64(f[i + 1, j])
            + (one - ax) * ay * wp.float64(f[i, j + 1]) + ax * ay * wp.float64(f[i + 1, j + 1]))


@wp.kernel
def probe_sample(
    u: wp.array2d(dtype=Any),
    v: wp.array2d(dtype=Any),
    p: wp.array2d(dtype=Any),
    phi: wp.array2d(dtype=Any),
    b: wp.array2d(dtype=Any),
    gx: Axis,
    gy: Axis,
    clock: wp.array(dtype=wp.float64),
    rotational: wp.float64,
    cell: wp.array2d(dtype=wp.int32),
    weight: wp.array2d(dtype=wp.float64),
    out: wp.array2d(dtype=wp.float64),
):
    """Bilinear samples at probe points: out[0] u, out[1] v (from their faces, ghosts included), out[2]
    p at t^{n+1} (cell centres). cell[k] = (iu, ju, iv, jv, ip, jp): lower-left neighbours (padded
    indices for u, v; physical for p); weight[k] = (ax, ay) for u, v, p in turn."""
    k = wp.tid()
    out[0, k] = bilinear(u, cell[k, 0], cell[k, 1], weight[k, 0], weight[k, 1])
    out[1, k] = bilinear(v, cell[k, 2], cell[k, 3], weight[k, 2], weight[k, 3])
    ip = cell[k, 4]
    jp = cell[k, 5]
    ax = weight[k, 4]
    ay = weight[k, 5]
    one = wp.float64(1.0)
    p00 = pressure_end_of_step(p, phi, b, gx, gy, clock, rotational, ip, jp)
    p10 = pressure_end_of_step(p, phi, b, gx, gy, clock, rotational, ip + 1, jp)
    p01 = pressure_end_of_step(p, phi, b, gx, gy, clock, rotational, ip, jp + 1)
    p11 = pressure_end_of_step(p, phi, b, gx, gy, clock, rotational, ip + 1, jp + 1)
    out[2, k] = (one - ax) * (one - ay) * p00 + ax * (one - ay) * p10 + (one - ax) * ay * p01 + ax * ay * p11
