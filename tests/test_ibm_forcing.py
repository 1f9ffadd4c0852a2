"""IBM step: marker kinematics, multi-direct forcing convergence, single direct forcing, momentum
conservation of the forcing, Galilean consistency, buoyancy, volume fractions, torque, graph capture."""

import math

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.boundary import Boundaries, inlet, outflow, slip
from rcfdem_warp.bodies import Body, PrescribedMotion
from rcfdem_warp.fluid import FluidProperties, FluidSettings
from rcfdem_warp.grid import GHOST, GridSpec
from rcfdem_warp.ibm import IBMSettings
from rcfdem_warp.ibm.stepper import IBMStepper
from rcfdem_warp.linsolve import SolverSettings
from rcfdem_warp.shapes import Disk, Polygon, rectangle, regular_polygon

wp.config.quiet = True

NUM = FluidSettings(pressure=SolverSettings(kind="mgpcg", tol=1e-10), momentum_tol=1e-12)
STREAM = Boundaries(left=inlet(1.0), right=outflow(), bottom=slip(), top=slip())


def _stepper(bodies, n=64, L=4.0, bcs=STREAM, ibm=None, precision="float64", nu=0.05, **kw):
    return IBMStepper(grid=GridSpec.uniform(n, n, L, L), boundaries=bcs, fluid=FluidProperties(density=1.0, viscosity=nu),
                      numerics=NUM, bodies=bodies, ibm=ibm or IBMSettings(), precision=precision, **kw)


def _disk(x=2.0, y=2.0, r=0.5, **kw):
    return Body(shape=Disk(r), density=1.0, position=(x, y), motion=kw.pop("motion", "fixed"), **kw)


def _run(st, steps, dt, t=0.0):
    """Advance ``steps`` steps of dt; after the first, replay a captured step (as the Simulation does:
    removes Python's launch overhead from the test time)."""
    graph = None
    for k in range(steps):
        st.prepare(t, dt, dt if k else 0.0)
        if graph is not None:
            wp.capture_launch(graph)
        elif k == 0:
            st.step()
        else:
            with wp.ScopedCapture(device=st.device) as cap:
                st.step()
            graph = cap.graph
            wp.capture_launch(graph)
        t += dt
    return t


def test_markers_follow_the_body_rigidly():
    poly = Polygon([[0, 0], [0.6, 0], [0.6, 0.2], [0.2, 0.2], [0.2, 0.5], [0, 0.5]])  # an L, not convex
    body = Body(shape=poly, density=1.0, position=(2.0, 2.0), angle=0.3, motion="prescribed",
                prescribed=PrescribedMotion(velocity=(0.2, -0.1), angular_velocity=0.7))
    st = _stepper([body], n=64)
    m = st.model
    st.state.theta.assign(np.array([0.9]))
    st.state.x.assign(np.array([[1.9, 2.1]]))
    st._place_markers()
    X = st.m_pos.numpy()
    V = st.m_vel.numpy()
    c, s = math.cos(0.9), math.sin(0.9)
    R = np.array([[c, -s], [s, c]])
    r = m.marker_local_np @ R.T
    # float64 rotation of O(1) numbers
    np.testing.assert_allclose(X, r + [1.9, 2.1], atol=1e-14)
    np.testing.assert_allclose(V, np.array([0.2, -0.1]) + 0.7 * np.column_stack([-r[:, 1], r[:, 0]]), atol=1e-14)
    # markers: outline spacing at most h (marker_spacing = 1), volumes arc length x h
    h = m.h
    gaps = np.linalg.norm(np.roll(m.marker_local_np, -1, axis=0) - m.marker_local_np, axis=1)
    assert gaps.max() <= h * (1 + 1e-12)
    assert m.marker_weight_np.sum() == pytest.approx(poly.perimeter * h, rel=1e-12)


def test_prescribed_pose_is_the_exact_integral():
    pm = PrescribedMotion(velocity=(0.1, 0.0), amplitude=(0.2, 0.05), frequency=3.0, phase=0.4, angular_velocity=0.5,
                          angular_amplitude=0.3, angular_frequency=2.0)
    st = _stepper([Body(shape=Disk(0.3), density=1.0, position=(2.0, 2.0), motion="prescribed", prescribed=pm)],
                  n=64, bcs=Boundaries.closed_box())
    t, dt = 0.0, 0.01
    for k in range(7):
        st.advance(t, dt, dt if k else 0.0)
        t += dt
    dx, dth = pm.displacement_at(t)
    vel, w = pm.velocity_at(t)
    # closed-form evaluation on the device and on the host in float64
    np.testing.assert_allclose(st.state.x.numpy()[0], np.array([2.0, 2.0]) + dx, atol=1e-13)
    assert st.state.theta.numpy()[0] == pytest.approx(dth, abs=1e-13)
    np.testing.assert_allclose(st.state.v.numpy()[0], vel, atol=1e-13)
    assert st.state.omega.numpy()[0] == pytest.approx(w, abs=1e-13)


def test_body_at_rest_in_fluid_at_rest_feels_nothing():
    st = _stepper([_disk()], bcs=Boundaries.closed_box())
    _run(st, 3, 0.01)
    f, t = st.body_forces()
    assert np.all(f == 0.0) and np.all(t == 0.0)
    assert np.abs(st.fluid.interior("u")).max() == 0.0


@pytest.mark.parametrize("kind", ["roma3", "peskin4", "hat2"])
def test_multi_direct_forcing_converges(kind):
    """The slip left after k forcing updates falls with k, and the iteration stops at the tolerance.

    For markers spaced h along a smooth outline, the marker-space operator I D acts on the smooth
    slip like sum_i phi(s - i)^2, which is 1/2 for roma3 and 3/8 for peskin4: each update leaves
    1 - 1/2 and 1 - 3/8 of the slip (measured 0.496 and 0.621). hat2 has no constant sum of squares
    (1/2 to 2/3): it only decreases monotonically."""
    slips = []
    for k in (1, 2, 4, 8):
        st = _stepper([_disk()], ibm=IBMSettings(delta=kind, inner_iterations=k, inner_tol=0.0, outer_iterations=1))
        st.set_velocity(1.0)
        _run(st, 1, 0.01)
        s = st.ibm_stats()
        assert s["ibm_inner_iterations"] == k
        slips.append(s["ibm_inner_residual"])
    rate = {"roma3": 0.5, "peskin4": 0.625}.get(kind)
    for (a, b), dk in zip(zip(slips, slips[1:]), (1, 2, 4)):
        assert b < a, slips
        if rate is not None and dk <= 2:  # before the slip reaches the floor of the unresolved modes
            assert b <= a * (1.05 * rate) ** dk, slips  # 5 % for the outline's curvature
    # with a tolerance the loop stops early and records where it stopped
    st = _stepper([_disk()], ibm=IBMSettings(delta=kind, inner_iterations=50, inner_tol=0.05, outer_iterations=1))
    st.set_velocity(1.0)
    _run(st, 1, 0.01)
    s = st.ibm_stats()
    assert 1 <= s["ibm_inner_iterations"] < 50 and s["ibm_inner_residual"] <= 0.05 and s["ibm_inner_capped"] == 0


def test_single_direct_forcing_is_one_update_one_pressure_solve():
    st = _stepper([_disk()], ibm=IBMSettings(forcing="single_direct", inner_iterations=9, outer_iterations=9))
    st.set_velocity(1.0)
    _run(st, 3, 0.01)
    s = st.ibm_stats()
    assert s["ibm_inner_iterations"] == 1 and s["ibm_outer_iterations"] == 1
    assert s["ibm_mean_inner_iterations"] == 1 and s["ibm_mean_outer_iterations"] == 1


def test_outer_loop_reduces_the_slip_after_projection():
    """More outer (pressure) iterations per step leave less slip after the projection. Forcing and
    projection are alternating projections (the forcing onto I u = V, orthogonal since D is the
    adjoint of I; the pressure onto divergence-free fields), so the slip cannot grow within a step;
    over many steps the slip a single pass leaves feeds the next predictor and accumulates."""
    slip = {}
    for outer in (1, 2, 4):
        st = _stepper([_disk()], ibm=IBMSettings(inner_iterations=20, inner_tol=1e-6, outer_iterations=outer,
                                                 outer_tol=1e-9))
        st.set_velocity(1.0)
        _run(st, 30, 0.01)
        s = st.ibm_stats()
        assert s["ibm_outer_iterations"] == outer
        slip[outer] = s["ibm_slip_rms"]
    # measured after 30 steps (blockage 1/4, D/h = 16): 4.1e-2, 6.4e-3, 6.9e-4
    assert slip[2] < 0.5 * slip[1] and slip[4] < 0.5 * slip[2], slip


def test_forcing_conserves_momentum_in_a_periodic_box():
    """In a periodic box the only momentum source is the forcing: the fluid's momentum change over a
    step equals dt * sum f dV = dt * sum_k F_k dV_k (spreading conserves the total exactly), and the
    body force (rigid internal term: zero for a fixed body) is minus rho times that over dt."""
    st = _stepper([_disk()], bcs=Boundaries.all_periodic())
    st.set_velocity(0.5, 0.2)
    dt = 0.01
    _run(st, 2, dt)
    g = st.grid
    h2 = float(g.ax.widths[0] * g.ay.widths[0])
    mom0 = np.array([st.fluid.interior("u")[:-1].sum(), st.fluid.interior("v")[:, :-1].sum()]) * h2
    st.advance(2 * dt, dt, dt)
    mom1 = np.array([st.fluid.interior("u")[:-1].sum(), st.fluid.interior("v")[:, :-1].sum()]) * h2
    G = GHOST
    fsum = np.array([st.fluid.force_u.numpy()[G:G + g.nx, G:G + g.ny].sum(),
                     st.fluid.force_v.numpy()[G:G + g.nx, G:G + g.ny].sum()]) * h2
    msum = (st.m_force.numpy() * st.model.marker_weight_np[:, None]).sum(axis=0)
    force, _ = st.body_forces()
    # partition of unity: the grid total equals the marker total to round-off of ~1e3 terms of O(10)
    np.testing.assert_allclose(fsum, msum, rtol=0, atol=1e-11)
    # momentum: convection, CN diffusion and the projection conserve it in a periodic box; the CN solve's
    # tolerance 1e-12 and the pressure tolerance 1e-10 leave ~1e-9 of O(1) totals
    np.testing.assert_allclose(mom1 - mom0, dt * fsum, rtol=0, atol=1e-8)
    np.testing.assert_allclose(force[0], -msum, rtol=1e-12, atol=1e-14)


def test_body_moving_with_the_fluid_is_force_free():
    """Galilean consistency: a body translating with a uniform stream in a periodic box disturbs nothing."""
    body = Body(shape=rectangle(0.8, 0.5), density=1.0, position=(2.0, 2.0), motion="prescribed",
                prescribed=PrescribedMotion(velocity=(0.3, -0.2)))
    st = _stepper([body], bcs=Boundaries.all_periodic())
    st.set_velocity(0.3, -0.2)
    _run(st, 10, 0.01)
    f, t = st.body_forces()
    # the flow stays uniform: forcing, force and torque vanish to the solver tolerances (~1e-10 of U)
    assert np.abs(f).max() < 1e-8 and abs(t[0]) < 1e-8
    assert np.abs(st.fluid.interior("u") - 0.3).max() < 1e-9
    assert st.ibm_stats()["ibm_slip_max"] < 1e-9


@pytest.mark.parametrize("fluid_gravity", [False, True])
def test_buoyancy_of_a_body_in_fluid_at_rest(fluid_gravity):
    """At rest under gravity the force on a fixed body is its buoyancy -rho A g, whether the fluid carries
    the hydrostatic pressure (fluid_gravity) or not."""
    shape = regular_polygon(6, circumradius=0.4)
    st = _stepper([Body(shape=shape, density=3.0, position=(2.0, 2.0), motion="fixed")],
                  bcs=Boundaries.closed_box(), gravity=(0.0, -9.81), fluid_gravity=fluid_gravity,
                  ibm=IBMSettings(inner_tol=0.0))
    _run(st, 80, 0.01)
    f, t = st.body_forces()
    if fluid_gravity:
        # the first steps start from p = 0, not hydrostatic: the transient currents it leaves decay,
        # oscillating (measured after 80 steps: 3e-5 of the buoyancy with 5 inner iterations, 4e-5 with
        # 10; after 40 steps 1.1e-3 with 10, so 1e-3 needs the longer run)
        np.testing.assert_allclose(f[0], [0.0, 9.81 * shape.area], rtol=1e-3, atol=1e-10)
    else:
        # no fluid motion at all: the force is the buoyancy term alone
        np.testing.assert_allclose(f[0], [0.0, 9.81 * shape.area], rtol=1e-14, atol=0)
    assert abs(t[0]) < 1e-10


@pytest.mark.parametrize("shape", [Disk(0.45), rectangle(0.9, 0.5), Polygon([[0, 0], [0.8, 0], [0.8, 0.3], [0.3, 0.3],
                                                                            [0.3, 0.7], [0, 0.7]])])
def test_volume_fraction_integrates_the_area(shape):
    """sum alpha h^2 over the u- and the v-faces equals the body's area up to O(h^2) (tilted outline)."""
    body = Body(shape=shape, density=1.0, position=(2.03, 1.97), angle=0.4, motion="fixed")
    st = _stepper([body], n=80, ibm=IBMSettings(internal_momentum="volume_fraction"))
    st.fluid.u.fill_(1.0)
    st.fluid.v.fill_(1.0)
    st.state.theta.assign(np.array([0.4]))
    st._body_momentum(st.mom_new, st.ang_new, st.moments_new)
    mom = st.mom_new.numpy()[0]
    h = st.model.h
    # alpha = clamp(1/2 - d/h) is exact for grid-aligned edges; for curved/tilted outlines the error per
    # cut cell is O(h^2) of its area (perimeter/h cells): |error| <~ 0.1 perimeter h
    tol = 0.1 * shape.perimeter * h
    assert abs(mom[0] - shape.area) < tol and abs(mom[1] - shape.area) < tol, (mom, shape.area, tol)


def _rigid_field(st, velocity, omega):
    """u, v of the rigid motion velocity + omega x (p - x_b) about body 0's position, on every face."""
    xb = st.state.x.numpy()[0]
    for arr, lat, comp in ((st.fluid.u, st.model.lat_u, 0), (st.fluid.v, st.model.lat_v, 1)):
        h = 1.0 / lat.inv_h
        i, j = np.meshgrid(np.arange(arr.shape[0]), np.arange(arr.shape[1]), indexing="ij")
        rx, ry = lat.ox + i * h - xb[0], lat.oy + j * h - xb[1]
        arr.assign(velocity[0] - omega * ry if comp == 0 else velocity[1] + omega * rx)


@pytest.mark.parametrize("shape", [Disk(0.45), rectangle(0.9, 0.5)])
def test_volume_fraction_momentum_of_a_rigid_motion_is_exact_at_every_sub_cell_position(shape):
    """The inner momentum is the rigid motion fitted to the volume-fraction integrals on the pose's own
    quadrature: for a fluid in rigid motion it is A V and J omega exactly, at every sub-cell position
    (the raw integrals carry the quadrature's area error, which changes with the position and made the
    momentum of a moving body swing from step to step)."""
    V, omega, dt = (0.3, -0.7), 1.3, 0.01
    raw_errors = []
    for offset in (0.0, 0.125, 0.25, 0.5):
        body = Body(shape=shape, density=1.0, position=(2.0 + offset / 20, 1.97 + offset / 20), angle=0.4,
                    motion="fixed")
        st = _stepper([body], n=80, ibm=IBMSettings(internal_momentum="volume_fraction"))
        st.state.theta.assign(np.array([0.4]))
        st.fluid.clock.assign(np.array([0.0, dt]))
        st._body_momentum(st.mom_old, st.ang_old, st.moments_old)  # fluid at rest: no momentum
        _rigid_field(st, V, omega)
        st._body_momentum(st.mom_new, st.ang_new, st.moments_new)
        st.sum_f.zero_()
        st.sum_t.zero_()
        force, torque = wp.zeros_like(st.sum_f), wp.zeros_like(st.sum_t)
        st._body_forces(st.state.v, st.state.omega, force, torque)
        area, polar = st.model.area_np[0], st.model.polar_np[0]
        # float64 sums of ~2,000 faces: round-off ~1e-13 of A V / dt
        np.testing.assert_allclose(st.force_internal.numpy()[0] * dt, area * np.array(V), rtol=1e-11)
        assert torque.numpy()[0] * dt == pytest.approx(polar * omega, rel=1e-11)
        raw_errors.append(st.mom_new.numpy()[0, 0] / (area * V[0]) - 1.0)
    # the raw integral alone is off by a different amount at each offset (disk, D/h = 18: 0.07-0.47 % of A V)
    assert np.ptp(raw_errors) > 1e-4, raw_errors


def test_rotating_body_feels_a_resisting_torque():
    body = Body(shape=Disk(0.5), density=1.0, position=(2.0, 2.0), motion="prescribed",
                prescribed=PrescribedMotion(angular_velocity=2.0))
    st = _stepper([body], bcs=Boundaries.closed_box(), ibm=IBMSettings(internal_momentum="none"))
    _run(st, 20, 0.01)
    f, t = st.body_forces()
    # spinning up the surrounding fluid takes torque from the body: it opposes the rotation
    assert t[0] < 0
    # symmetric up to the markers: 51 of them on the circle have no mirror symmetry, which leaves a net
    # force of ~1 % of the torque scale |T|/R (measured 0.8 %)
    assert np.abs(f[0]).max() < 0.02 * abs(t[0]) / 0.5


def test_internal_momentum_terms_of_an_accelerating_body():
    """rigid: rho A dv/dt exactly; volume_fraction: close to it once the inside fluid moves with the body."""
    pm = PrescribedMotion(amplitude=(0.5, 0.0), frequency=2.0)  # v = 0.5 sin(2 t): accelerates from rest
    out = {}
    for mode in ("rigid", "volume_fraction"):
        st = _stepper([Body(shape=Disk(0.4), density=1.0, position=(2.0, 2.0), motion="prescribed", prescribed=pm)],
                      bcs=Boundaries.closed_box(), ibm=IBMSettings(internal_momentum=mode, inner_iterations=10))
        dt = 0.01
        _run(st, 40, dt)
        out[mode] = st.force_internal.numpy()[0, 0]
    t = 40 * 0.01
    a = 0.5 * 2.0 * math.cos(2.0 * t)
    # (v^{n+1} - v^n)/dt of the exact v = 0.5 sin(2t): cos(2t - dt) sin(dt)/dt; area pi 0.4^2
    area = math.pi * 0.16
    assert out["rigid"] == pytest.approx(area * math.cos(2.0 * t - dt) * math.sin(dt) / dt, rel=1e-9)
    # the grid integral lags the rigid value by the diffuse interface: within 15 % (D/h = 12.8)
    assert out["volume_fraction"] == pytest.approx(area * a, rel=0.15)


def test_captured_step_reproduces_the_eager_step():
    st_a = _stepper([_disk()], precision="float64")
    st_b = _stepper([_disk()], precision="float64")
    for st in (st_a, st_b):
        st.set_velocity(1.0)
    dt = 0.01
    _run(st_a, 3, dt)
    _run(st_b, 2, dt)
    st_b.prepare(2 * dt, dt, dt)
    with wp.ScopedCapture(device="cpu") as cap:
        st_b.step()
    wp.capture_launch(cap.graph)
    np.testing.assert_array_equal(st_a.fluid.u.numpy(), st_b.fluid.u.numpy())
    np.testing.assert_array_equal(st_a.body_forces()[0], st_b.body_forces()[0])


@pytest.mark.parametrize("shape", [rectangle(0.6, 0.4), Polygon([[0, 0], [0.7, 0], [0.7, 0.25], [0.25, 0.25], [0.25, 0.6],
                                                               [0, 0.6]])])
def test_polygons_in_a_stream(shape):
    """A rectangle and a non-convex L in a stream: the forcing holds the markers (slip within the
    tolerances after the outer loop), the drag is positive, and the L's asymmetry gives it a lift."""
    body = Body(shape=shape, density=1.0, position=(1.6, 2.0), angle=0.2, motion="fixed")
    st = _stepper([body], n=64, ibm=IBMSettings(outer_iterations=3))
    st.set_velocity(1.0)
    _run(st, 40, 0.01)
    f, t = st.body_forces()
    s = st.ibm_stats()
    assert np.all(np.isfinite(f)) and f[0, 0] > 0
    # developed-flow slip after the projection: a few 1e-3 of U (corners included)
    assert s["ibm_slip_rms"] < 1e-2
    assert st.health() == []


def test_capture_while_conditions_are_single_flags(monkeypatch):
    """Every wp.capture_while of an IBM step (inner and outer forcing loops, the pressure and the
    momentum solves) gets a one-element int32 condition. Outside a graph, Warp's CUDA path copies the
    whole condition array into a one-int host buffer, so a longer control array fails on CUDA only
    (seen on the first H100 run); this CPU test catches it."""
    seen = []
    real = wp.capture_while

    def checking_capture_while(condition, body, **kw):
        seen.append((condition.shape, condition.dtype))
        return real(condition, body, **kw)

    monkeypatch.setattr(wp, "capture_while", checking_capture_while)
    # MGPCG pressure, Crank-Nicolson momentum solve, each launch by launch as on CUDA (a one-launch solve,
    # the CPU's default for small grids, loops inside its kernel)
    from dataclasses import replace

    num = replace(NUM, momentum_one_launch_cells=0, pressure=replace(NUM.pressure, one_launch_cells=0))
    st = IBMStepper(grid=GridSpec.uniform(32, 32, 4.0, 4.0), boundaries=STREAM,
                    fluid=FluidProperties(density=1.0, viscosity=0.05), numerics=num, bodies=[_disk()],
                    ibm=IBMSettings(), precision="float64")
    st.prepare(0.0, 0.01, 0.0)
    st.step()
    assert len(seen) >= 4, seen  # outer, inner, pressure, momentum loops at least
    assert all(shape == (1,) and dtype is wp.int32 for shape, dtype in seen), seen


def test_slip_residuals_sum_per_block_whatever_the_block_and_the_marker_count(monkeypatch):
    """The slip residuals reduce per thread block (one atomic per block): on whole blocks over the markers,
    the threads past the last marker adding nothing. Warp's cooperative CPU blocks stand in for CUDA's:
    blocks of 64 threads over a marker count that is not a multiple of 64 give the one-thread blocks'
    increments exactly, their sum of squares to round-off and their maximum exactly."""
    from rcfdem_warp.kernels import ibm_forcing as KI

    st = _stepper([_disk(), _disk(x=3.2, y=1.1, r=0.3)])
    n = st.model.marker_count
    assert n % 64 != 0
    st.prepare(0.0, 0.01, 0.0)
    st.begin_step()  # a predictor with slip at the markers

    def residuals(block_dim):
        monkeypatch.setattr(st.fluid.L, "block_dim", block_dim)
        out = {}
        for name, kernel in (("inner", KI.forcing_residual), ("outer", KI.outer_residual)):
            st.acc.zero_()
            st.m_prev.fill_(wp.vec2d(0.1, -0.2))
            fl, m = st.fluid, st.model
            if name == "inner":
                inputs = [st.kind, m.lat_u, m.lat_v, wp.float64(st.settings.relaxation), fl.clock, n, fl.u, fl.v,
                          st.m_pos, st.m_vel, st.m_dforce, st.acc, st.flags]
            else:
                st.ctl_outer.assign(np.array([1, 1], dtype=np.int32))  # second outer pass: the change too
                inputs = [st.kind, m.lat_u, m.lat_v, st.ctl_outer, n, fl.u, fl.v, st.m_pos, st.m_vel, st.m_prev,
                          st.acc, st.flags]
            st._launch_marker_blocks(kernel, inputs)
            out[name] = (st.acc.numpy().copy(), st.m_dforce.numpy().copy(), st.m_prev.numpy().copy())
        return out

    one = residuals(1)
    monkeypatch.setattr(wp.config, "enable_cpu_blocks", True)
    blocks = residuals(64)
    # every marker's slip is in the sums: r = dF dt / relax, from the increments the kernel wrote
    acc, dforce, _ = blocks["inner"]
    r = dforce[:n] * 0.01 / st.settings.relaxation
    np.testing.assert_allclose(acc[0], np.sum(r * r), rtol=1e-12)
    np.testing.assert_allclose(acc[1], np.max(np.hypot(r[:, 0], r[:, 1])), rtol=1e-12)
    for name in ("inner", "outer"):
        (a1, d1, p1), (a64, d64, p64) = one[name], blocks[name]
        assert a1[0] > 0 and (name == "inner" or a1[2] > 0)
        np.testing.assert_allclose(a64[[0, 2]], a1[[0, 2]], rtol=1e-13)  # sums: another order of additions
        np.testing.assert_array_equal(a64[[1, 3]], a1[[1, 3]])  # maxima: exact
        np.testing.assert_array_equal(d64, d1)
        np.testing.assert_array_equal(p64, p1)
