"""The coarse (--quick) cylinder validations: shedding at Re 100, the steady wake at Re 40, the towed
cylinder against its Galilean twin, the oscillating cylinder against Stokes' solution. Tolerances
are set in rcfdem_warp/validation/cylinder.py for D/10 (each check's note derives them); the
full-resolution cases are marked slow."""


import pytest

from rcfdem_warp.validation import run_case


def _assert_passed(rep):
    failed = [f"{c.name}: {c.measured} vs {c.describe_target()}" for c in rep.checks if not c.passed]
    assert not failed, failed


def test_quick_cylinder_re100_sheds_with_the_right_strouhal_number():
    rep = run_case("cylinder", quick=True, re=100.0)
    _assert_passed(rep)


def test_quick_cylinder_re40_steady_wake():
    rep = run_case("cylinder", quick=True, re=40.0)
    _assert_passed(rep)


def test_quick_towed_cylinder_equals_the_fixed_one_in_a_stream():
    rep = run_case("cylinder-towed", quick=True)
    _assert_passed(rep)


def test_quick_oscillating_cylinder_against_stokes():
    rep = run_case("cylinder-oscillating", quick=True)
    _assert_passed(rep)


def test_bad_reynolds_number_is_refused():
    from rcfdem_warp.errors import ConfigError

    with pytest.raises(ConfigError, match="re = 75"):
        run_case("cylinder", quick=True, re=75.0)


@pytest.mark.slow
@pytest.mark.parametrize("re", [100.0, 150.0, 200.0, 20.0, 40.0])
def test_cylinder_at_d40(re):
    rep = run_case("cylinder", re=re, resolutions="40")
    _assert_passed(rep)


@pytest.mark.slow
def test_towed_cylinder_at_d20():
    _assert_passed(run_case("cylinder-towed"))


def test_force_coefficients_need_their_reference_values():
    from rcfdem_warp.errors import ConfigError
    from rcfdem_warp.scenes.cylinder import cylinder
    from rcfdem_warp.validation.cylinder import run_scene

    sc = cylinder(re=100.0, resolution=8, end_time=0.3, length=20.0, width=12.0, upstream=5.0, core=(-1.5, 2.5, 1.5))
    with pytest.raises(ConfigError, match=r"metadata needs \['speed'\]"):
        run_scene(sc.with_changes(metadata={k: v for k, v in sc.metadata.items() if k != "speed"}))
