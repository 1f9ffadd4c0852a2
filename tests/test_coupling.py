"""The coupled fluid-DEM step (section 2.5): one body state shared by the IBM and the DEM, the loop's
convergence, a held body equal to a fixed one, graph capture, light and neutrally buoyant bodies,
a body leaving the grid, and bad input."""

import math

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.bodies import Body, ElasticMount
from rcfdem_warp.boundary import Boundaries, inlet, outflow, slip
from rcfdem_warp.coupling import CouplingSettings, Repulsion
from rcfdem_warp.coupling.stepper import CoupledStepper
from rcfdem_warp.dem.config import DEMSettings
from rcfdem_warp.dem.materials import ContactParams
from rcfdem_warp.errors import ConfigError, SimulationError
from rcfdem_warp.fluid import FluidProperties
from rcfdem_warp.grid import GridSpec, UniformAxis
from rcfdem_warp.ibm import IBMSettings
from rcfdem_warp.ibm.stepper import IBMStepper
from rcfdem_warp.scene import OutputSettings, Scene, TimeSettings, scene_from_dict
from rcfdem_warp.shapes import Disk
from rcfdem_warp.simulation import Simulation

from coupling_helpers import D, G, NUM, box_scene, run


def test_markers_follow_the_dem_state_exactly():
    sim, rec = run(box_scene(end_time=0.01))
    st = sim.stepper
    assert st.state is st.dem.state  # one body state: the IBM reads the DEM's arrays
    st.correct(st.body_n.v, st.body_n.omega, st.hydro_force, st.hydro_torque, restart=True)
    x, th = st.dem.state.x.numpy()[0], st.dem.state.theta.numpy()[0]
    v, w = st.dem.state.v.numpy()[0], st.dem.state.omega.numpy()[0]
    c, s = math.cos(th), math.sin(th)
    r = st.model.marker_local_np @ np.array([[c, -s], [s, c]]).T
    # float64 rigid transform of O(D) numbers: exact to round-off
    np.testing.assert_allclose(st.m_pos.numpy(), r + x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(st.m_vel.numpy(), v + w * np.column_stack([-r[:, 1], r[:, 0]]), rtol=0, atol=1e-15)
    assert np.all(rec["coupling_converged"] == 1)


def test_coupling_loop_converges_to_its_tolerances():
    sim, rec = run(box_scene(end_time=0.05))
    st = sim.stepper
    it = rec["coupling_iterations"]
    assert len(it) == sim.iteration and np.all(rec["coupling_converged"] == 1)
    # Aitken from the added-mass estimate: measured 2-4 iterations per step; the cap is 10
    assert it.max() <= 5 and it.mean() <= 4
    assert np.all(rec["coupling_residual_velocity"] <= st.tol_velocity)
    assert np.all(rec["coupling_residual_force"] <= st.tol_force)
    assert np.all(rec["coupling_residual_position"] <= st.tol_position)
    # what the DEM integrated is the fluid's force to within the force tolerance: m dv/dt = G + m g
    m = st.dem.model.mass_np[0]
    v = rec["body_velocity"][:, 0, 1]
    t = rec["time"]
    acc = np.diff(v) / np.diff(t)
    fy = rec["body_force"][1:, 0, 1]
    np.testing.assert_allclose(m * acc, fy + m * G[1], rtol=0, atol=2 * st.tol_force + 1e-3 * abs(m * G[1]))


def test_strong_coupling_iterates_and_explicit_makes_one_pass():
    # t = 0.012: the explicit step is unstable at this density ratio (1.25) and the divergence guard
    # stops it near t = 0.03 (CFL 5), so compare before it grows
    _, strong = run(box_scene(end_time=0.012))
    _, tight = run(box_scene(end_time=0.012, coupling=CouplingSettings(velocity_tol=1e-9, force_tol=1e-9,
                                                                         position_tol=1e-12, max_iterations=30)))
    _, explicit = run(box_scene(end_time=0.012, coupling=CouplingSettings(mode="explicit")))
    assert np.all(explicit["coupling_iterations"] == 1)
    assert strong["coupling_iterations"].mean() > 1
    vs, vt, ve = (r["body_velocity"][-1, 0, 1] for r in (strong, tight, explicit))
    # the strong loop stops at 1e-3 of the gravitational velocity scale (0.078 m/s): the tight loop
    # agrees to that; the one-pass explicit step lags by a larger splitting error
    assert abs(vs - vt) < 1e-4 * 0.078 * 10
    assert abs(ve - vt) > abs(vs - vt)


def test_aitken_factor_carried_from_the_last_step_follows_the_same_path():
    """Carrying Aitken's factor over from the last step (the default) against restarting it every step
    from the added-mass estimate: the seed's sedimentation at D/12 to t = 0.2 s (settling at ~terminal
    speed, where the estimate 0.56 is off the factor the fluid gives, ~0.65). Both follow one trajectory,
    and the carried factor costs no more iterations (with the fitted inner momentum both take ~1.15 per
    step; the carry saved 15-25 % while the raw volume-fraction integrals swung from step to step)."""
    from dataclasses import replace

    from rcfdem_warp.scenes.coupled import sedimentation

    recs = {}
    for carry in (True, False):
        sc = sedimentation(resolution=12, end_time=0.2)
        sim, recs[carry] = run(sc.with_changes(coupling=replace(sc.coupling, carry_relaxation=carry)))
        assert np.all(recs[carry]["coupling_converged"] == 1)
    its = {c: r["coupling_iterations"].mean() for c, r in recs.items()}
    # measured: 1.154 carried against 1.173 restarted; 2 % leaves room for one step's extra iteration
    assert its[True] <= 1.02 * its[False], its
    # the same trajectory to within the loop's velocity tolerance, 1e-3 of 0.078 m/s
    assert len(recs[True]["time"]) == len(recs[False]["time"])
    np.testing.assert_allclose(recs[True]["body_velocity"], recs[False]["body_velocity"], rtol=0,
                               atol=sim.stepper.tol_velocity)


@pytest.mark.parametrize("density, internal", [(1250.0, "rigid"), (1100.0, "volume_fraction")])
def test_held_body_is_the_fixed_body_bit_for_bit(density, internal):
    """A free body held for the whole run gives the fluid of the same body fixed, bit for bit: every
    correction restarts from step n and the loop stops after one iteration where nothing moves. With
    either internal-momentum form (volume fractions: auto in coupled scenes)."""
    held = box_scene(end_time=0.01, bodies=(Body(shape=Disk(D / 2), density=density, position=(4 * D, 6 * D),
                                                 release_time=1.0),), ibm=IBMSettings(internal_momentum=internal))
    fixed = held.with_changes(bodies=(Body(shape=Disk(D / 2), density=density, position=(4 * D, 6 * D),
                                           motion="fixed"),), ibm=IBMSettings(internal_momentum=internal))
    a, rec = run(held)
    b, _ = run(fixed)
    assert isinstance(a.stepper, CoupledStepper) and isinstance(b.stepper, IBMStepper)
    assert not isinstance(b.stepper, CoupledStepper)
    assert a.stepper.internal_momentum.value == b.stepper.internal_momentum.value == internal
    assert np.all(rec["coupling_iterations"] == 1)
    for name in ("u", "v", "p"):
        np.testing.assert_array_equal(a.stepper.fluid.interior(name), b.stepper.fluid.interior(name))
    np.testing.assert_array_equal(a.stepper.hydro_force.numpy(), b.stepper.state.fluid_force.numpy())
    np.testing.assert_array_equal(rec["body_position"][-1, 0], [4 * D, 6 * D])


def test_release_time_holds_then_releases():
    _, rec = run(box_scene(end_time=0.02, bodies=(Body(shape=Disk(D / 2), density=1250.0,
                                                       position=(4 * D, 6 * D), release_time=0.01),)))
    t, v = rec["time"], rec["body_velocity"][:, 0, 1]
    assert np.all(v[t <= 0.01 - 1e-12] == 0.0) and v[-1] < -1e-3
    assert np.any(rec["coupling_iterations"][t > 0.011] > 1)


def test_graph_captured_coupled_step_equals_eager():
    sc = box_scene(end_time=0.01)
    a, ra = run(sc, capture=True)
    b, rb = run(sc, capture=False)
    assert a.stepper.capturable and bool(a._graphs) and not b._graphs
    for key in ("body_position", "body_velocity", "body_force", "coupling_iterations"):
        np.testing.assert_array_equal(ra[key], rb[key])
    np.testing.assert_array_equal(a.stepper.fluid.interior("u"), b.stepper.fluid.interior("u"))


def test_light_and_heavy_disks_reach_the_same_terminal_speed():
    """rho_s / rho_f = 0.3 rises, 1.7 settles: the same |rho_s - rho_f| gives the same drag at the same
    speed, so the terminal speeds agree although the inertia (and the added-mass feedback of the
    loop, -m_a/m ~ -3 for the light disk) differs."""
    common = dict(res=8, width=8.0, height=24.0, end_time=0.2)
    _, light = run(box_scene(density=300.0, y=6 * D, **common))
    _, heavy = run(box_scene(density=1700.0, y=18 * D, **common))
    vl, vh = light["body_velocity"][:, 0, 1], heavy["body_velocity"][:, 0, 1]
    assert np.all(np.isfinite(vl)) and np.all(light["coupling_converged"] == 1)
    assert vl[-1] > 0 > vh[-1]
    # response times (m + m_a) U / W: 0.019 s light, 0.039 s heavy; at t = 0.2 s both are within ~2 %
    # of terminal (measured 0.1046 and 0.1031 m/s): 3 %
    assert abs(vl[-1]) == pytest.approx(abs(vh[-1]), rel=0.03)
    # no growing oscillation: at terminal speed only the cell-crossing noise of the diffuse interface
    # (D/8) remains, measured +-0.6 % of v from step to step for both densities
    for v in (vl, vh):
        assert np.ptp(v[-20:]) < 0.02 * abs(v[-1])


def test_neutrally_buoyant_disk_is_carried_by_a_stream():
    """rho_s = rho_f, fluid and disk at rest, the inflow U switched on at t = 0: the whole fluid starts
    at once, and a body of the fluid's density (m = rho A) feels (rho A + m_a) dU/dt, so it moves with
    the stream from the start (u = U (rho A + m_a) / (m + m_a) = U) and stays with it."""
    L, U, res = 1.0, 1.0, 8
    grid = GridSpec(x=UniformAxis(lo=0.0, hi=12 * L, cells=12 * res), y=UniformAxis(lo=0.0, hi=6 * L, cells=6 * res))
    sc = Scene(name="stream", grid=grid, fluid=FluidProperties(density=1.0, viscosity=0.02),
               boundaries=Boundaries(left=inlet(U), right=outflow(), bottom=slip(), top=slip()),
               numerics=NUM, time=TimeSettings(end_time=1.5, cfl=0.5, dt_initial=0.02), precision="float64",
               bodies=(Body(shape=Disk(0.5 * L), density=1.0, position=(3 * L, 3 * L)),),
               coupling=CouplingSettings(domain_walls=False), outputs=OutputSettings(diagnostics=None))
    sim, rec = run(sc)
    t, u = rec["time"], rec["body_velocity"][:, 0, 0]
    assert np.all(rec["coupling_converged"] == 1)
    # the start-up takes a few steps (measured u = 0.84, 1.07, 1.05 U); from t = 0.5 on u = U within
    # 1e-3 U (measured 6e-4); the 1 % bound leaves room for the cell-crossing noise at D/8
    assert np.all(np.abs(u[t >= 0.5] - U) < 0.01 * U)
    assert np.all(np.abs(rec["body_velocity"][:, 0, 1]) < 1e-6 * U)  # symmetric flow: no lift


def test_a_body_leaving_the_grid_stops_the_run_naming_it():
    sc = box_scene(end_time=0.5, y=2 * D, coupling=CouplingSettings(domain_walls=False))
    with pytest.raises(SimulationError, match=r"body 0 \('disk'\) left the uniform part of the grid"):
        Simulation(sc, write_outputs=False).run()


def test_disk_comes_to_rest_on_the_floor_above_the_wall_gap():
    sim, rec = run(box_scene(end_time=0.25, y=2.5 * D, height=6.0))
    st = sim.stepper
    y = rec["body_position"][:, 0, 1]
    # DEM walls stand wall_gap = 1.75 h inside the fluid domain: the disk rests there, overlap << h
    assert y[-1] == pytest.approx(D / 2 + st.wall_gap, abs=0.1 * D / 8)
    assert abs(rec["body_velocity"][-1, 0, 1]) < 1e-3 * st.u_ref
    assert rec["body_contact_force"][-1, 0, 1] > 0


def test_repulsion_acts_within_its_range_only():
    rep = Repulsion(range=2.0, strength=1e-3)
    sc = box_scene(end_time=0.002, y=2.5 * D, height=6.0, coupling=CouplingSettings(repulsion=rep))
    st = Simulation(sc, write_outputs=False).stepper
    h = st.model.h
    wall_y = st.wall_gap  # the bottom DEM wall
    for gap_cells, expect in ((3.0, 0.0), (1.0, 1e-3 * 0.25), (0.0, 1e-3)):
        y = wall_y + D / 2 + gap_cells * h
        st.dem.state.x.assign(np.array([[4 * D, y]]))
        st.hydro_force.zero_()
        dm = st.dem.model
        from rcfdem_warp.kernels import coupling as KC

        wp.launch(KC.repulsion_forces, dim=1, inputs=[1, dm.shapes, dm.shape_id, dm.inv_mass, dm.wall_count,
                                                      dm.wall_point, dm.wall_normal, wp.float64(st.rep_reach),
                                                      wp.float64(st.rep_strength), st.dem.cells, wp.float64(0.0),
                                                      st.dem.state.x, st.hydro_force])
        f = st.hydro_force.numpy()[0]
        # F = strength ((reach - g) / reach)^2 from the bottom wall only (the others are > 2 h away)
        assert f[1] == pytest.approx(expect, rel=1e-12, abs=1e-18) and f[0] == pytest.approx(0.0, abs=1e-18)


def test_toml_scene_with_free_and_mounted_bodies():
    d = {"name": "toml-coupled", "time": {"end_time": 0.004},
         "grid": {"x": {"lo": 0.0, "hi": 0.02, "cells": 64}, "y": {"lo": 0.0, "hi": 0.03, "cells": 96}},
         "fluid": {"density": 1000.0, "viscosity": 0.01}, "gravity": [0.0, -9.81], "precision": "float64",
         "boundaries": {s: {"kind": "wall"} for s in ("left", "right", "bottom", "top")},
         "coupling": {"mode": "strong", "relaxation": "aitken", "max_iterations": 8,
                      "repulsion": {"range": 1.5}},
         "bodies": [{"type": "disk", "radius": 0.00125, "density": 1250.0, "position": [0.006, 0.015],
                     "motion": "free"},
                    {"type": "disk", "radius": 0.00125, "density": 1250.0, "position": [0.014, 0.015],
                     "motion": "mounted", "mount": {"stiffness": [1.0, 1.0], "damping": [0.01, 0.01]}}]}
    sc = scene_from_dict(d)
    assert sc.coupling.max_iterations == 8 and sc.coupling.repulsion.range == 1.5
    sim, rec = run(sc)
    assert isinstance(sim.stepper, CoupledStepper)
    assert rec["body_position"].shape[1] == 2 and np.all(rec["coupling_converged"] == 1)


BAD = [
    ("free body with zero density", lambda: Body(shape=Disk(D / 2), density=0.0, position=(0.01, 0.015)),
     "density = 0.0 is not allowed"),
    ("mounted without stiffness", lambda: Body(shape=Disk(D / 2), density=1000.0, position=(0.01, 0.015),
                                               motion="mounted", mount=ElasticMount(stiffness=(0.0, 0.0))),
     "at least one spring constant must be > 0"),
    ("tolerance <= 0", lambda: CouplingSettings(velocity_tol=0.0), "coupling.velocity_tol = 0.0 is not allowed"),
    ("force tolerance < 0", lambda: CouplingSettings(force_tol=-1.0), "coupling.force_tol = -1.0 is not allowed"),
    ("iteration cap < 1", lambda: CouplingSettings(max_iterations=0), "coupling.max_iterations = 0 is not allowed"),
    ("relaxation > 1", lambda: CouplingSettings(relaxation_factor=1.5), "coupling.relaxation_factor = 1.5"),
    ("relaxation 0", lambda: CouplingSettings(relaxation_factor=0.0), "coupling.relaxation_factor = 0.0"),
    ("unknown mode", lambda: CouplingSettings(mode="weak"), "coupling.mode = 'weak' is not allowed"),
    ("carry not a bool", lambda: CouplingSettings(carry_relaxation="yes"),
     "coupling.carry_relaxation = 'yes' is not allowed"),
    ("negative release", lambda: Body(shape=Disk(D / 2), density=1000.0, position=(0.01, 0.015), release_time=-1),
     "release_time = -1.0 is not allowed"),
]


@pytest.mark.parametrize("what, make, message", BAD, ids=[b[0] for b in BAD])
def test_bad_settings_are_refused(what, make, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        make()


def _two(p1, p2):
    return (Body(shape=Disk(D / 2), density=1250.0, position=p1, name="a"),
            Body(shape=Disk(D / 2), density=1250.0, position=p2, name="b"))


BAD_SCENES = [
    ("bodies overlap", lambda: box_scene(bodies=_two((4 * D, 6 * D), (4.5 * D, 6 * D))), "overlap"),
    ("body overlaps a wall", lambda: box_scene(y=0.5 * D), "overlaps"),
    ("body outside the uniform region", lambda: box_scene(y=0.6 * D + 1e-12, coupling=CouplingSettings(
        domain_walls=False)), "delta support"),
    ("light body with rigid internal momentum", lambda: box_scene(density=300.0, ibm=IBMSettings(
        internal_momentum="rigid")), "lighter than the fluid"),
]


@pytest.mark.parametrize("what, make, message", BAD_SCENES, ids=[b[0] for b in BAD_SCENES])
def test_bad_scenes_are_refused_before_any_output(what, make, message, tmp_path):
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match=message):
        Simulation(make(), out_dir=str(out))
    assert not out.exists()


@pytest.mark.parametrize("internal, end_time", [("rigid", 5.5), ("volume_fraction", 4.0)])
def test_a_stream_presses_a_free_disk_against_a_fixed_one(internal, end_time):
    """A hard case: the stream pushes a free disk onto a fixed one; it must come to rest there, the
    contact force balancing the hydrodynamic force, without jitter or overlap growth. With either
    internal-momentum form (volume fractions: auto in coupled scenes)."""
    L, U, res = 1.0, 1.0, 8
    grid = GridSpec(x=UniformAxis(lo=0.0, hi=10 * L, cells=10 * res), y=UniformAxis(lo=0.0, hi=5 * L, cells=5 * res))
    bodies = (Body(shape=Disk(0.5 * L), density=2.0, position=(3.15 * L, 2.5 * L), name="free"),
              Body(shape=Disk(0.5 * L), density=2.0, position=(4.25 * L, 2.5 * L), motion="fixed", name="post"))
    sc = Scene(name="pressed", grid=grid, fluid=FluidProperties(density=1.0, viscosity=0.05),
               boundaries=Boundaries(left=inlet(U), right=outflow(), bottom=slip(), top=slip()),
               numerics=NUM, time=TimeSettings(end_time=end_time, cfl=0.5, dt_initial=0.02), precision="float64",
               bodies=bodies, initial_velocity=(U, 0.0), ibm=IBMSettings(internal_momentum=internal),
               dem=DEMSettings(contact=ContactParams(kn=1e3, restitution=0.3)),
               outputs=OutputSettings(diagnostics=None))
    sim, rec = run(sc)
    t = rec["time"]
    x = rec["body_position"][:, 0, 0]
    late = t > end_time - 0.5
    overlap = L - (4.25 * L - x)  # of the two outlines (initially a gap of 0.1 L)
    f, c = rec["body_force"][:, 0, 0], rec["body_contact_force"][:, 0, 0]
    assert np.all(rec["coupling_converged"] == 1)
    assert np.all(np.abs(rec["body_velocity"][late, 0, 0]) < 1e-3 * U)  # at rest against the post
    # the fluid squeezed out of the gap slows the approach: contact near t = 2.8 (volume fractions) or
    # 4.0 (rigid: the impulsive start's inner fluid, at U, kicks the disk twice as hard, 0.53 against
    # 0.28 U, and the under-resolved gap of ~0.2 cells then lets it through at half the speed; measured).
    # Then the contact force balances the drag (growing with the wake, 0.33 -> 0.5), and the overlap is the
    # spring's, F / kn ~ 5e-4 L: no jitter, no creep. The DEM balances the relaxed force, which the loop
    # accepts within its force tolerance of the fluid's (0.02 here; measured |c + f| / f: 0.1 % with the
    # volume fractions, 0.8 % rigid, one step 2 %, as one iteration per step lets the relaxed force lag
    # the growing drag)
    np.testing.assert_allclose(c[late], -f[late], rtol=0, atol=sim.stepper.tol_force)
    np.testing.assert_allclose(overlap[late], -c[late] / 1e3, rtol=0.02)
    assert overlap[late].max() < 0.01 * L


def test_outputs_of_a_coupled_run(tmp_path):
    """timeseries.h5 holds one row per step under steps/, the .pvd series the bodies and markers, the
    summary the count of unconverged steps."""
    import json

    import h5py

    sc = box_scene(end_time=0.006).with_changes(outputs=OutputSettings(diagnostics=None, vtk=None))
    summary = Simulation(sc, out_dir=str(tmp_path / "run")).run()
    with h5py.File(tmp_path / "run" / "timeseries.h5") as h:
        g = h["steps"]
        assert len(g["time"]) == summary.iterations
        assert g["body_position"].shape == (summary.iterations, 1, 2)
        assert np.all(g["coupling_iterations"][:] >= 1)
    pvd = (tmp_path / "run" / "series.pvd").read_text()
    assert "bodies_" in pvd and "markers_" in pvd and "fields_" in pvd
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["final"]["coupling_nonconverged_steps"] == 0 and s["final"]["coupling_mean_iterations"] >= 1


def test_sedimentation_quick_validation_passes():
    from rcfdem_warp.validation import run_case

    rep = run_case("sedimentation", quick=True)
    assert rep.passed, rep.markdown()


def test_region_check_follows_a_polygon_outline_not_its_bounding_circle():
    """A square lying flat next to the left DEM wall keeps its markers in the grid although its bounding
    circle reaches past the allowed box; turned by 45 degrees at the same place its corner does not."""
    import math

    from rcfdem_warp.bodies import Body
    from rcfdem_warp.coupling.stepper import CoupledStepper
    from rcfdem_warp.kernels import coupling as KC
    from rcfdem_warp.shapes import square

    side = D
    scene = box_scene(bodies=(Body(shape=square(side), density=1250.0, position=(4 * D, 6 * D), name="square"),))
    st = CoupledStepper(scene, "cpu")
    lo = st.region_box_np[0]
    x_flat = lo + 0.5 * side + 1e-9  # flat face just inside the box; bounding circle 0.21 side outside
    assert x_flat - side / math.sqrt(2) < lo
    flags = []
    for angle in (0.0, math.pi / 4):
        pos = st.dem.state.x.numpy()
        pos[0] = (x_flat, 6 * D)
        st.dem.state.x.assign(pos)
        st.dem.state.theta.assign([angle])
        st.cflags.zero_()
        dm = st.dem.model
        wp.launch(KC.region_check, dim=1, inputs=[dm.shapes, dm.shape_id, dm.motion, st.region_box, st.dem.state.x,
                                                  st.dem.state.theta, st.cflags], device="cpu")
        flags.append(int(st.cflags.numpy()[0]))
    assert flags == [0, 1]


def test_the_step_records_hold_every_bodys_state_and_forces_one_row_per_step():
    """The record kernels write one body per thread and the ring counters move on in a launch of their
    own: after the run, the last row is the DEM state and the hydrodynamic forces of every body (in its
    own columns), and there is one row per step in both rings."""
    bodies = tuple(Body(shape=Disk(D / 2), density=1250.0 + 50.0 * k, position=((1.5 + 1.6 * k) * D, 6 * D),
                        name=f"disk{k}") for k in range(4))
    sim, rec = run(box_scene(width=8.0, end_time=0.03, bodies=bodies))
    st = sim.stepper
    n = sim.iteration
    assert rec["time"].shape == (n,) and rec["body_position"].shape == (n, 4, 2)
    np.testing.assert_array_equal(rec["body_position"][-1], st.dem.state.x.numpy()[:4])
    np.testing.assert_array_equal(rec["body_angle"][-1], st.dem.state.theta.numpy()[:4])
    np.testing.assert_array_equal(rec["body_velocity"][-1], st.dem.state.v.numpy()[:4])
    np.testing.assert_array_equal(rec["body_force"][-1], st.hydro_force.numpy())
    # the bodies differ (densities, places): a row written to the wrong columns would not match
    assert len({tuple(p) for p in rec["body_position"][-1]}) == 4
    forces = st.drain_force_history()
    assert forces.shape[0] == n
    np.testing.assert_array_equal(forces[-1, 1:].reshape(4, 3)[:, :2], st.hydro_force.numpy())
