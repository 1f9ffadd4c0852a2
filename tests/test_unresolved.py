"""The unresolved CFD-DEM mode (docs/unresolved.md): the void fraction's volume, the momentum exchange,
the averaged continuity, and the drag law at the single-particle and suspension limits."""

import math

import numpy as np
import pytest
from run_helpers import BOX, disk

from rcfdem_warp.scenes import make_builtin
from rcfdem_warp.steppers import build_stepper
from rcfdem_warp.unresolved.settings import di_felice_force, richardson_zaki_exponent, terminal_slip
from rcfdem_warp.unresolved.stepper import UnresolvedStepper
from rcfdem_warp.validation.unresolved import advance


def test_one_switch_selects_the_unresolved_stepper():
    st = build_stepper(make_builtin("sedimentation", coupling="unresolved"), "cpu")
    assert isinstance(st, UnresolvedStepper)
    assert (st.grid.nx, st.grid.ny) == (8, 24)  # h = D over the 2 cm x 6 cm box


def test_void_fraction_holds_the_particles_volume_as_they_cross_cells_and_touch_walls():
    st = build_stepper(make_builtin("sedimentation", coupling="unresolved"), "cpu")
    g, h = st.grid, st.h
    r = 0.5 * st.diameters[0]
    x0, x1, y0 = g.ax.faces[0], g.ax.faces[-1], g.ay.faces[0]
    previous = None
    # a path across cell faces and centres, into the left wall, the corner, along the floor
    path = [(0.0, 0.03)] + [(x0 + r + f * h, 0.03) for f in np.linspace(2.0, 0.0, 21)] + \
        [(x0 + r, y0 + r + f * h) for f in np.linspace(1.0, 0.0, 11)] + \
        [(x0 + r + f * h, y0 + r) for f in np.linspace(0.0, 3.0, 31)] + [(x1 - r, y0 + r)]
    for k, (x, y) in enumerate(path):
        pos = st.dem.state.x.numpy()
        pos[0] = (x, y)
        st.dem.state.x.assign(pos)
        st._void_fraction()
        b = st.balance()
        eps = st.fluid.eps.numpy()
        # the normalised kernel keeps the whole volume: round-off of a sum over ~50 cells
        assert abs(b["solid_volume_error"]) < 1e-12, (x, y)
        assert eps.min() > 0 and eps.max() <= 1.0
        if previous is not None and k not in (1, len(path) - 1):  # steps of h/10: eps moves smoothly
            # a cell-indicator void fraction would jump by the particle's whole area / h^2 = 0.79; the
            # kernel changes by at most ~ d(eps)/dx * h/10 (a tenth of its 0.19 peak drop per ~h)
            assert np.abs(eps - previous).max() < 0.05, (x, y)
        previous = eps


def test_void_fraction_wraps_across_periodic_sides():
    st = build_stepper(make_builtin("hindered-settling", solid_fraction=0.05, box=20.0, cells=20, smoothing=2.0), "cpu")
    L = st.grid.ax.length
    pos = st.dem.state.x.numpy()
    pos[0] = (0.001 * L, 0.999 * L)  # at a corner of the periodic box: its kernel wraps both ways
    st.dem.state.x.assign(pos)
    st._void_fraction()
    assert abs(st.balance()["solid_volume_error"]) < 1e-12
    eps = st.fluid.eps.numpy()
    assert eps[0, -1] < 1 and eps[-1, -1] < 1 and eps[0, 0] < 1 and eps[-1, 0] < 1


def test_momentum_exchange_balances_and_the_averaged_continuity_holds():
    scene = make_builtin("sedimentation", coupling="unresolved", end_time=0.2)
    st = build_stepper(scene, "cpu")
    worst = {"balance": 0.0, "continuity": 0.0}

    def sample(st, t):
        b = st.balance()
        drag = np.abs(b["drag_total"]).max()
        worst["balance"] = max(worst["balance"], float(b["momentum_balance"].max() / drag))
        worst["continuity"] = max(worst["continuity"], st.continuity_residual())

    advance(st, 0.2, every=1, sample=sample)
    # the faces receive exactly minus the particles' drag: round-off of a float64 sum over the support
    assert worst["balance"] < 1e-12
    # div(eps u) + d(eps)/dt after the projection: the pressure solve's tolerance (1e-6 of |b|) times
    # the scale of its right-hand side, U / h ~ 20 1/s
    assert worst["continuity"] < 1e-4


def test_single_particle_on_a_coarse_grid_reaches_the_di_felice_terminal_speed():
    scene = make_builtin("unresolved-particle", end_time=1.5)
    st = build_stepper(scene, "cpu")
    slips, eps = [], []
    advance(st, 1.5, every=5, sample=lambda s, t: (slips.append(s.diagnostics()["body_slip"][0]),
                                                   eps.append(s.diagnostics()["body_void_fraction"][0])) if t > 1.0 else None)
    md = scene.metadata
    d, rho, nu = md["diameter"], md["fluid_density"], md["viscosity"] / md["fluid_density"]
    weight = (md["density"] - rho) * 9.81 * math.pi * d * d / 4
    ut = terminal_slip(weight, 1.0, d, rho, nu)
    assert min(eps) > 0.999  # the void fraction around the particle (its own share excluded) -> 1
    # the criterion: within 1 % of the law's terminal speed (measured 0.2 %: the rest is the
    # pressure-gradient force of the fluid the particle entrains)
    assert abs(np.mean(slips) / ut - 1) < 0.01


def test_the_weighted_pressure_solve_converges_in_float32():
    """The 64-disk box in float32: the V-cycle passes the round-off mean of the residual on to z, and
    before CG kept its directions mean-free that constant made the third solve diverge (residual 29)."""
    st = build_stepper(make_builtin("sedimentation-64", coupling="unresolved", precision="float32", end_time=0.1), "cpu")
    advance(st, 0.1)
    ps = st.fluid.pressure_solver.stats()
    assert ps.failed_solves == 0
    # converged solves of a float32 system: the largest count stays near the float64 run's (~15)
    assert ps.max_iterations <= 40


def test_a_clipped_void_fraction_is_warned_about_as_its_count_doubles(caplog):
    """A bed at the floor clips every step: one warning at the first clip, then one each time the total
    doubles, never one per health check."""
    from rcfdem_warp.kernels import unresolved as KU

    st = build_stepper(make_builtin("hindered-settling", solid_fraction=0.05, box=20.0, cells=20, smoothing=2.0), "cpu")
    warned = []
    for total in (0, 10, 15, 20, 21, 45, 50):
        s = st.ustats.numpy()
        s[KU.STAT_CLIPPED_TOTAL] = total
        st.ustats.assign(s)
        caplog.clear()
        with caplog.at_level("WARNING", logger="rcfdem_warp.unresolved"):
            st.health()
        warned.append(any("clipped" in r.getMessage() for r in caplog.records))
    assert warned == [False, True, False, False, True, True, False]


@pytest.mark.parametrize("smoothing", [2.0, 4.0])
def test_the_drag_sees_the_suspensions_void_fraction(smoothing):
    """Random disks at phi = 0.3, before they move: the eps the drag law sees around a particle is the
    suspension's. Without its own share the kernel average reads high (no neighbour centre lies within
    a diameter); the hard-disk correlation-hole estimate adds back (1 - S(0)) of that share."""
    seen = {}
    for est in ("exclude_self", "hard_disk"):
        sc = make_builtin("hindered-settling", solid_fraction=0.3, box=40.0, cells=40, smoothing=smoothing,
                          placement="random", end_time=1e-4, void_fraction_estimate=est)
        st = build_stepper(sc, "cpu")
        advance(st, 1e-4)
        seen[est] = float(np.mean(st.diagnostics()["body_void_fraction"])) - (1 - sc.metadata["solid_fraction"])
    # measured +0.088 / +0.022 without the correction, +0.0075 / +0.0019 with it (drag ~ eps^-3.7:
    # 0.01 in eps is ~5 % in drag); random sequential addition is not quite the equilibrium S(0)
    assert seen["exclude_self"] > 0.02
    assert abs(seen["hard_disk"]) < 0.01


def test_di_felice_host_form_matches_its_limits():
    d, rho, nu = 1e-3, 1000.0, 1e-5
    # Re -> 0: C_D |w| -> 23.04 nu / (eps d), F -> 11.52 rho nu w eps^(1 - chi) with chi = 3.7 (2D frontal length)
    w = 1e-9
    assert di_felice_force(w, 1.0, d, rho, nu) == pytest.approx(0.5 * 23.04 * rho * nu * w, rel=1e-3)
    # the terminal slip balances the weight
    ut = terminal_slip(1e-3, 0.8, d, rho, nu)
    assert di_felice_force(ut, 0.8, d, rho, nu) == pytest.approx(1e-3, rel=1e-9)
    assert richardson_zaki_exponent(0.1) == 4.65 and richardson_zaki_exponent(1000.0) == 2.39


@pytest.mark.parametrize("phi, box, smoothing", [(0.1, 24.0, 10.0), (0.3, 20.0, 8.0)])
def test_a_homogeneous_suspension_settles_at_the_richardson_zaki_speed(phi, box, smoothing):
    """Disks on a jittered lattice in a periodic box (coarse: 24 d or 20 d, one cell per diameter, the
    largest kernel the box holds). The superficial slip at the particles, eps_p <u_f - v>, is the law's
    hindered slip (F(w, eps) = eps x buoyant weight: the mean pressure gradient carries the rest); the
    settling speed in the zero-volume-flux frame is Richardson & Zaki's. This checks the drag, the
    mean-gradient force, the periodic exchange and the averaging together."""
    scene = make_builtin("hindered-settling", solid_fraction=phi, box=box, cells=int(box), end_time=0.4,
                         smoothing=smoothing)
    st = build_stepper(scene, "cpu")
    us, settling = [], []

    def sample(s, t):
        if t > 0.2:  # the slip relaxes in a few m / beta ~ 9 ms; the suspension's flow in ~0.1 s
            d = s.diagnostics()
            w = d["body_fluid_velocity"][:, 1] - d["body_velocity"][:, 1]
            us.append(np.mean(d["body_void_fraction"] * w))
            settling.append(-(np.mean(d["body_velocity"][:, 1]) - s.volume_flux()[1]))

    advance(st, 0.4, every=2, sample=sample)
    md = scene.metadata
    d, rho, nu, eps = md["diameter"], md["fluid_density"], md["viscosity"] / md["fluid_density"], 1 - md["solid_fraction"]
    weight = (md["density"] - rho) * 9.81 * math.pi * d * d / 4
    law = eps * terminal_slip(eps * weight, eps, d, rho, nu)
    ut = terminal_slip(weight, 1.0, d, rho, nu)
    rz = ut * eps ** richardson_zaki_exponent(ut * d / nu)
    # the law itself is +2.7 % / +0.7 % from Richardson & Zaki here (Re_t = 4.2, n = 3.86)
    assert abs(law / rz - 1) < 0.03
    # measured +1.4 % / +3.2 %: the eps around a particle reads high (no neighbour's centre lies within
    # a lattice spacing) and the particle entrains some of the fluid its reaction spreads, both falling as
    # the kernel grows; 3.5 % fails if either doubles
    assert abs(np.mean(us) / law - 1) < 0.035
    # the tolerance; measured +3.8 % / +3.0 % (the slip's error times the law's own). Random
    # placement fails it (+16 % / +19 % here, docs/unresolved.md): its clusters fall faster
    assert abs(np.mean(settling) / rz - 1) < 0.05


def test_one_scene_file_runs_either_mode(in_tmp):
    from rcfdem_warp.coupling.stepper import CoupledStepper
    from rcfdem_warp.scene import load_scene_file

    kinds = {}
    for method in ("resolved", "unresolved"):
        with open(f"{method}.toml", "w") as f:
            f.write(f'coupling = "{method}"\n' + BOX + disk(y=0.03))  # a top-level key before the tables
        kinds[method] = type(build_stepper(load_scene_file(f"{method}.toml"), "cpu"))
    assert kinds == {"resolved": CoupledStepper, "unresolved": UnresolvedStepper}


def test_a_comparison_is_rebuilt_from_its_saved_records(tmp_path):
    """`rcfdem compare` keeps each mode's records beside the report, so that a GPU run (no matplotlib
    there) gets its plots drawn elsewhere: the rebuilt report has the same checks and tables."""
    from rcfdem_warp.validation.compare import compare_sedimentation

    ran = compare_sedimentation(quick=True, end_time=0.2, output_dir=str(tmp_path))
    assert (tmp_path / "resolved" / "records.npz").exists() and (tmp_path / "unresolved" / "run.json").exists()
    again = compare_sedimentation(quick=True, end_time=0.2, from_dir=str(tmp_path))
    # repr: a 0.2 s run has not reached the floor, so some measures are nan (equal only as text)
    assert repr([(c.name, c.measured, c.passed) for c in again.checks]) == repr([(c.name, c.measured, c.passed)
                                                                                for c in ran.checks])
    assert repr([t.rows for t in again.tables]) == repr([t.rows for t in ran.tables])
    assert again.wall_time == ran.wall_time
