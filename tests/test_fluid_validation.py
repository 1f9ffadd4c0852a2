"""The fast versions of the fluid validation cases (the full-resolution ones are marked slow)."""

import pytest

from rcfdem_warp.validation import run_case


def _assert_passed(report):
    failed = [f"{c.name}: {c.measured} vs {c.describe_target()} ({c.note})" for c in report.checks if not c.passed]
    assert not failed, failed


def test_taylor_green_second_order_in_space_and_time():
    rep = run_case("taylor-green", quick=True)
    _assert_passed(rep)  # orders >= 1.9 for u and p in space (16-32-64) and time (dt 0.04 .. 0.005)
    names = {c.name for c in rep.checks}
    assert {"space order of u", "space order of p", "time order of u", "time order of p"} <= names


def test_cavity_re100_coarse_matches_ghia():
    rep = run_case("cavity", quick=True, re=100)
    _assert_passed(rep)  # 32^2 already within 0.02 of the lid speed (measured 0.002 in u, 0.009 in v)


@pytest.mark.parametrize("case", ["poiseuille", "couette"])
def test_channel_flows_exact_to_round_off(case):
    _assert_passed(run_case(case, quick=True))


def test_poisson_all_solvers_and_boundaries():
    _assert_passed(run_case("poisson", quick=True))


def test_graph_capture_reproduces_eager_step():
    _assert_passed(run_case("graph-capture", quick=True))


@pytest.mark.slow
@pytest.mark.parametrize("case, params", [("taylor-green", {}), ("cavity", {"re": 100}), ("poisson", {}),
                                          ("poiseuille", {}), ("couette", {}), ("graph-capture", {})])
def test_full_validation(case, params):
    _assert_passed(run_case(case, quick=False, **params))


@pytest.mark.parametrize("convection, diffusion", [("quick", "crank_nicolson"), ("central", "explicit")])
def test_scheme_variants_converge_at_second_order(convection, diffusion):
    """QUICK convection and explicit (AB2) diffusion keep (at least) second order on Taylor-Green."""
    import math

    import numpy as np

    from rcfdem_warp.fluid import FluidSettings
    from rcfdem_warp.linsolve import SolverSettings
    from rcfdem_warp.scenes.fluid import taylor_green
    from rcfdem_warp.simulation import Simulation

    errs = []
    for n in (16, 32, 64):
        sc = taylor_green(n=n, nu=0.01, end_time=0.5, dt=0.02 * (16 / n) ** 2)  # dt ~ h^2: time error negligible
        sc = sc.with_changes(numerics=FluidSettings(convection=convection, diffusion=diffusion,
                                                    pressure=SolverSettings(kind="mgpcg", tol=1e-10), momentum_tol=1e-12))
        sim = Simulation(sc, write_outputs=False)
        sim.run()
        f = sim.stepper.fluid
        (xu, yu), _ = f.face_coordinates()
        X, Y = np.meshgrid(xu, yu, indexing="ij")
        errs.append(np.abs(f.interior("u") + np.cos(X) * np.sin(Y) * math.exp(-2 * 0.01 * sim.t)).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert orders[-1] >= 1.9, orders  # measured: QUICK ~3 (TG's convective error cancels), explicit ~2


def test_momentum_warm_start_saves_iterations_not_accuracy():
    """The Crank-Nicolson momentum solve starts from the previous step's implicit correction
    (FluidSolver.corr_u / corr_v). Against a cold start (corrections zeroed before every step) it must
    take fewer iterations once the flow has developed and give the same velocities to the solver's
    tolerance."""
    import numpy as np

    from rcfdem_warp.linsolve import TOTAL_ITERS
    from rcfdem_warp.scenes.fluid import lid_driven_cavity
    from rcfdem_warp.steppers import FluidStepper

    def run(cold: bool):
        n = 64
        st = FluidStepper(lid_driven_cavity(re=10, n=n, precision="float64"), "cpu")  # nu dt / h^2 = 3.2
        f, dt, t, its, seen = st.fluid, 0.5 / n, 0.0, [], 0
        for k in range(60):
            if cold:
                f.corr_u.zero_()
                f.corr_v.zero_()
            st.prepare(t, dt, dt if k else 0.0)
            st.step()
            t += dt
            total = int(f.momentum_solver.ctl.numpy()[TOTAL_ITERS])
            its.append(total - seen)
            seen = total
        return np.array(its), f.interior("u"), f.interior("v")

    warm_its, uw, vw = run(False)
    cold_its, uc, vc = run(True)
    assert warm_its[0] == cold_its[0]  # the first step has no correction yet: the same guess
    # measured 16 vs 20 per step over the last 10 steps (developed flow)
    assert warm_its[-10:].sum() <= 0.9 * cold_its[-10:].sum(), (warm_its, cold_its)
    # Both solves stop at a residual of 1e-6 ||b||. With |du| ~ 1e-2 per step and a condition number of
    # ~15, 60 steps allow differences up to ~1e-5. Measured: 5e-9. The bound of 1e-6 catches a warm start
    # that changes the answer by more than the tolerance.
    assert max(np.abs(uw - uc).max(), np.abs(vw - vc).max()) < 1e-6
