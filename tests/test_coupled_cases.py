"""The three moving-body cases as validation runs. The default suite runs the quick DKT and VIV (the
quick sedimentation is in test_coupling.py); the full cases are slow (hours on one CPU core; minutes on a
GPU: docs/validation.md records their results) and some of their checks are known to fail: the
Glowinski Re max (docs/validation.md says why), the VIV frequency and centre below D/40."""

import pytest

from rcfdem_warp.validation import run_case


def test_dkt_quick_shows_drafting_then_kissing_without_overlap():
    rep = run_case("dkt", quick=True)
    assert rep.passed, rep.markdown()


def test_viv_quick_locks_in_with_a_figure_eight():
    """D/10 on a reduced domain (~70 s on a CPU core): the self-consistency checks (in-line frequency
    twice the cross-flow one, mean offset = mean drag / stiffness), locked-in cycles, every step
    converged, and the frequency and centre within what D/10 gives (-7.4 % and -20 %: the report's
    quick tolerances are 10 % and 25 %; the full D/40 targets, 3 % and 5 %, are the slow test's)."""
    rep = run_case("viv", quick=True)
    assert rep.passed, rep.markdown()


@pytest.mark.slow
@pytest.mark.parametrize("case, params", [("sedimentation", {}), ("dkt", {}), ("viv", {})])
def test_full_case(case, params):
    rep = run_case(case, **params)
    assert rep.passed, rep.markdown()
