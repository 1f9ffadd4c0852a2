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


@pytest.mark.parametrize("how", ["signal", "kill"])
def test_a_validation_run_that_did_not_finish_resumes(in_tmp, monkeypatch, how):
    """run_coupled with an output folder (every validation with ``-p output_dir``): a run cut by SIGTERM
    (run.json marks it interrupted) or killed after a checkpoint (no run.json: its progress.json) continues
    from the checkpoint when the same call runs again, and its per-step records are those of the run in
    one go, bit for bit; the wall time and clock add up across the parts. A finished run runs afresh."""
    import json
    import os
    import signal

    import numpy as np
    from coupling_helpers import box_scene

    from rcfdem_warp.errors import Interrupted
    from rcfdem_warp.schedule import Schedule
    from rcfdem_warp.simulation import Simulation
    from rcfdem_warp.validation import coupled

    scene = box_scene(end_time=0.05)
    whole = coupled.run_coupled(scene, "cpu", "whole", divergence_every=5)
    k = whole["steps"] // 2 + 1
    assert k < whole["steps"]

    class SignalledAtK(Simulation):  # SIGTERM to this process after step k, as a job's time limit sends it
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            self.add_callback("sigterm", lambda s: os.kill(os.getpid(), signal.SIGTERM) if s.iteration == k else None,
                              Schedule.every_iterations(1))

    monkeypatch.setattr(coupled, "Simulation", SignalledAtK)
    with pytest.raises(Interrupted):
        coupled.run_coupled(scene, "cpu", "split", divergence_every=5)
    monkeypatch.setattr(coupled, "Simulation", Simulation)
    with open("split/run.json") as f:
        first = json.load(f)
    assert "interrupted" in first and first["steps"] == k
    if how == "kill":  # as if killed right after its checkpoint: run.json never written, progress.json kept
        coupled._write_progress("split", first["clock"][-1][0], first["wall"], first["clock"][:-1],
                                [first["max_divergence"]], [])
        os.remove("split/run.json")
    out = coupled.run_coupled(scene, "cpu", "split", divergence_every=5)
    assert out["steps"] == whole["steps"] and len(out["resumed"]) == 1 and "interrupted" not in out
    assert out["rec"].keys() == whole["rec"].keys()
    for name, values in whole["rec"].items():
        assert np.array_equal(out["rec"][name], values, equal_nan=True), name
    assert out["max_divergence"] == whole["max_divergence"]
    walls = [c[1] for c in out["clock"]]
    assert walls == sorted(walls) and out["wall"] >= first["wall"]
    # finished: the same call starts again from t = 0 (a fresh run, not a resume)
    again = coupled.run_coupled(scene, "cpu", "split")
    assert again["resumed"] == [] and again["steps"] == whole["steps"]
