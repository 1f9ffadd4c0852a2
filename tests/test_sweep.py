"""rcfdem sweep: every case of a parameter product in its own folder, concurrently, each identical to
the same case run alone; bad values stop the sweep before anything is written."""

import json
import os

import numpy as np
from run_helpers import series

from rcfdem_warp.cli import main
from rcfdem_warp.sweep import case_folder, expand


def test_product_and_folder_names():
    cases = expand({"re": [100, 200], "n": [16, 32]})
    assert cases == [{"re": 100, "n": 16}, {"re": 100, "n": 32}, {"re": 200, "n": 16}, {"re": 200, "n": 32}]
    assert case_folder({"re": 100.5, "shape": "a/b"}) == "re=100.5_shape=a-b"


def test_sweep_cases_equal_the_same_cases_run_alone(in_tmp, capsys):
    rc = main(["sweep", "cavity", "-p", "n=12,16", "-p", "re=100", "--end-time", "0.2", "--jobs", "2", "--out", "sw"])
    assert rc == 0
    with open(os.path.join("sw", "sweep.json")) as f:
        info = json.load(f)
    assert [r["case"] for r in info["cases"]] == ["n=12_re=100", "n=16_re=100"]
    assert all(r["status"] == "completed" and r["exit_code"] == 0 for r in info["cases"])
    assert "| 16 | 100 | completed |" in open(os.path.join("sw", "sweep.md")).read()
    assert main(["run", "cavity", "-p", "n=16", "-p", "re=100", "--end-time", "0.2", "--out", "alone"]) == 0
    a, b = series(os.path.join("sw", "n=16_re=100", "timeseries.h5")), series(os.path.join("alone", "timeseries.h5"))
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_a_bad_value_stops_the_sweep_before_any_output(in_tmp, capsys):
    rc = main(["sweep", "cavity", "-p", "re=100,-5", "--end-time", "0.2", "--out", "sw"])
    err = capsys.readouterr().err
    assert rc == 2 and "re = -5 is not allowed" in err and "Traceback" not in err
    assert not os.path.exists("sw")


def test_cases_stepped_in_turn_in_one_process_equal_the_cases_run_alone(in_tmp, capsys):
    """--mode streams (one CUDA stream per case, the runs stepped phase by phase in turn): on the CPU the
    same driver interleaves the runs on one core, so this checks that runs sharing a process do not
    share state. The coupled scene covers the IBM, the DEM, the coupling loop and its per-step records."""
    rc = main(["sweep", "sedimentation", "-p", "resolution=8", "-p", "density=1250,1500", "--end-time", "0.03",
               "--mode", "streams", "--jobs", "2", "--out", "sw"])
    assert rc == 0
    info = json.load(open(os.path.join("sw", "sweep.json")))
    assert info["mode"] == "streams"
    assert all(r["status"] == "completed" and r["exit_code"] == 0 for r in info["cases"])
    for density in (1250, 1500):
        out = f"alone{density}"
        assert main(["run", "sedimentation", "-p", "resolution=8", "-p", f"density={density}", "--end-time", "0.03",
                     "--out", out]) == 0
        a = series(os.path.join("sw", f"resolution=8_density={density}", "timeseries.h5"))
        b = series(os.path.join(out, "timeseries.h5"))
        assert a.keys() == b.keys() and "steps/body_velocity" in a  # the per-step records came through
        for k in a:
            assert np.array_equal(a[k], b[k]), (density, k)


def test_a_bad_sweep_mode_is_refused():
    import pytest

    from rcfdem_warp.errors import ConfigError
    from rcfdem_warp.sweep import run_sweep

    with pytest.raises(ConfigError, match="mode = 'threads' is not allowed"):
        run_sweep("cavity", {"re": [100]}, "sw", mode="threads")


def test_streams_that_cannot_fit_together_are_refused_before_any_output(in_tmp, monkeypatch):
    import pytest

    import rcfdem_warp.simulation as sim_mod
    from rcfdem_warp.errors import ConfigError
    from rcfdem_warp.sweep import run_sweep

    from rcfdem_warp.scenes import make_builtin

    one = sim_mod.estimated_memory(make_builtin("cavity", n=64))
    monkeypatch.setattr(sim_mod, "available_memory", lambda device: int(1.5 * one / sim_mod.MEMORY_SHARE))  # one fits, two do not
    with pytest.raises(ConfigError, match="jobs = 2 is not allowed with --mode streams"):
        run_sweep("cavity", {"n": [64], "re": [100, 200]}, "sw", mode="streams", jobs=2)
    assert not os.path.exists("sw")
    run_sweep("cavity", {"n": [64], "re": [100, 200]}, "sw", mode="streams", jobs=1, end_time=0.01)  # one at a time


def test_a_signal_ends_the_running_cases_with_their_outputs_and_starts_no_more(in_tmp):
    """SIGINT during an in-process sweep: the running case stops after its step with its summary written
    (status interrupted, exit code 130); the case not yet started is reported with the signal's code."""
    import signal

    from rcfdem_warp.sweep import run_sweep

    def echo(text):
        if "started" in text:
            os.kill(os.getpid(), signal.SIGINT)

    rows = run_sweep("cavity", {"n": [16], "re": [100, 200]}, "sw", mode="streams", jobs=1, end_time=0.5, echo=echo)
    first, second = rows
    assert first["status"] == "interrupted" and first["exit_code"] == 130 and first["time"] < 0.5
    assert second["exit_code"] == 130 and second["status"].startswith("no summary")
    assert os.path.exists(os.path.join("sw", first["case"], "checkpoint.h5"))  # resumable from there
