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
