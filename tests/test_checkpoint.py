"""Checkpoints and resumption: a run stopped at step K and resumed from its checkpoint must equal the
same run in one go bit for bit (fields, bodies, diagnostics, per-step records) on the CPU, for a
fluid, an immersed-boundary, a dry DEM, a coupled and an unresolved scene."""

import json
import os
from dataclasses import replace

import h5py
import numpy as np
import pytest
from coupling_helpers import box_scene
from run_helpers import series

from rcfdem_warp.cli import main
from rcfdem_warp.errors import ConfigError
from rcfdem_warp.probes import Probe
from rcfdem_warp.scenes import make_builtin
from rcfdem_warp.scenes.cylinder import cylinder
from rcfdem_warp.schedule import Schedule
from rcfdem_warp.simulation import Simulation


def _scenes():
    cavity = make_builtin("cavity", n=16, end_time=0.6, steady_tolerance=None)
    # the momentum V-cycle's depth follows dt (2 levels for 30 steps, then 3, 2 and 3 again as the landing on
    # the end time shortens dt; the first run stops at step 23): the resumed run must take the same cycles
    slow = make_builtin("cavity", re=5.0, n=32, end_time=0.3, steady_tolerance=None)
    slow = slow.with_changes(numerics=replace(slow.numerics, momentum_preconditioner="multigrid", momentum_solver="cg"),
                             time=replace(slow.time, cfl=1.0, dt_initial=3e-3, max_dt_growth=1.5))
    probe = Probe(name="centre", points=((0.5, 0.5), (0.5, 0.9)), every=Schedule.every_iterations(3))
    return {
        "fluid": cavity.with_changes(outputs=replace(cavity.outputs, probes=(probe,))),  # probes continue too
        "ibm": cylinder(re=100.0, resolution=8, end_time=1.2, length=20.0, width=12.0, upstream=5.0,
                        core=(-1.5, 2.5, 1.5)),
        "fluid, multigrid momentum": slow,
        "dem": make_builtin("dry-pour", n_disks=12, n_squares=6, end_time=0.05, vtk_interval=0.02),
        "coupled": box_scene(end_time=0.05),
        "unresolved": make_builtin("sedimentation", coupling="unresolved", end_time=1.0, vtk_interval=0.3),  # floor at 0.78 s
    }


def _stop_at(k):
    def stop(sim):
        sim.request_stop(f"test stop at step {k}")
    return stop


@pytest.mark.parametrize("kind", ["fluid", "fluid, multigrid momentum", "ibm", "dem", "coupled", "unresolved"])
def test_stop_and_resume_equals_one_run(in_tmp, kind):
    scene = _scenes()[kind]
    whole = Simulation(scene, out_dir="whole")
    whole.run()
    k = whole.iteration // 2 + 1
    k += k % 10 == 0  # not a multiple of the health or diagnostics intervals
    assert k < whole.iteration
    first = Simulation(scene, out_dir="split")
    first.add_callback("stop", _stop_at(k), Schedule.every_iterations(k))
    assert first.run().status == "stopped" and first.iteration == k
    resumed = Simulation(scene, out_dir="split", resume="split")
    resumed.run()
    assert resumed.iteration == whole.iteration and resumed.t == whole.t
    a, b = whole.stepper.state_arrays(), resumed.stepper.state_arrays()
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(np.asarray(a[name]), np.asarray(b[name]), equal_nan=True), name
    sa, sb = series("whole/timeseries.h5"), series("split/timeseries.h5")
    assert sa.keys() == sb.keys()
    for name in sa:
        assert np.array_equal(sa[name], sb[name], equal_nan=True), name
    with open("whole/series.pvd") as fa, open("split/series.pvd") as fb:
        assert fa.read() == fb.read()


def test_checkpoint_of_another_scene_is_refused(in_tmp):
    Simulation(make_builtin("cavity", n=16, end_time=0.05), out_dir="run").run()
    with pytest.raises(ConfigError, match="another scene"):
        Simulation(make_builtin("cavity", n=16, re=50.0, end_time=0.1), resume="run")
    with pytest.raises(ConfigError, match="not before end_time"):
        Simulation(make_builtin("cavity", n=16, end_time=0.05), resume="run")
    with pytest.raises(ConfigError, match="no checkpoint.h5"):
        Simulation(make_builtin("cavity", n=16, end_time=0.1), resume="nowhere")
    with h5py.File("run/checkpoint.h5", "r+") as f:
        f.attrs["format_version"] = 99
    with pytest.raises(ConfigError, match="format version 99"):
        Simulation(make_builtin("cavity", n=16, end_time=0.1), resume="run")


def test_cli_resume_extends_a_run(in_tmp, capsys):
    assert main(["run", "cavity", "-p", "n=16", "-p", "steady_tolerance=none", "--end-time", "0.2",
                 "--out", "c"]) == 0
    assert main(["run", "--resume", "c", "--end-time", "0.4"]) == 0
    with open("c/summary.json") as f:
        info = json.load(f)
    assert info["status"] == "completed" and info["time"] == pytest.approx(0.4)
    t = series("c/timeseries.h5")["time"]
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(0.4)  # no row twice, none missing at the end
    assert os.path.exists("c/checkpoint.h5")
    assert main(["run", "cavity", "--resume", "c"]) == 2  # the scene comes from the checkpoint
    assert "give no scene" in capsys.readouterr().err


def test_kill_9_loses_at_most_one_checkpoint_interval(in_tmp):
    import signal
    import subprocess
    import sys
    import time

    # a TOML scene with a checkpoint every 20 steps, killed without warning once one exists
    with open("cav.toml", "w") as f:
        f.write('name = "cav"\n[grid.x]\nlo = 0.0\nhi = 1.0\ncells = 32\n[grid.y]\nlo = 0.0\nhi = 1.0\ncells = 32\n'
                '[fluid]\ndensity = 1.0\nviscosity = 0.01\n[time]\nend_time = 1000.0\n'
                '[boundaries.left]\nkind = "wall"\n[boundaries.right]\nkind = "wall"\n'
                '[boundaries.bottom]\nkind = "wall"\n[boundaries.top]\nkind = "moving_wall"\nspeed = 1.0\n'
                '[outputs]\ncheckpoint = {iteration = 20}\n')
    proc = subprocess.Popen([sys.executable, "-m", "rcfdem_warp.cli", "run", "cav.toml", "--out", "run"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not os.path.exists("run/checkpoint.h5") and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)  # somewhere between two checkpoints, maybe inside a write
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    with h5py.File("run/checkpoint.h5") as f:  # the file is whole: writes are atomic
        info = json.loads(f.attrs["info"])
    assert info["iteration"] % 20 == 0 and info["iteration"] > 0
    assert main(["run", "--resume", "run", "--end-time", str(info["time"] + 0.2)]) == 0
    with open("run/summary.json") as f:
        assert json.load(f)["status"] == "completed"
    t = series("run/timeseries.h5")["time"]
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(info["time"] + 0.2)


def test_a_run_without_vtk_writes_none_and_resumes_without_it(in_tmp):
    assert main(["run", "cavity", "-p", "n=16", "-p", "steady_tolerance=none", "--end-time", "0.1", "--no-vtk",
                 "--out", "c"]) == 0
    assert not [f for f in os.listdir("c") if f.endswith((".vtr", ".vtp", ".pvd"))]
    assert main(["run", "--resume", "c", "--end-time", "0.2"]) == 0  # the same scene: still without VTK
    assert not [f for f in os.listdir("c") if f.endswith((".vtr", ".vtp", ".pvd"))]
    assert json.load(open("c/summary.json"))["time"] == pytest.approx(0.2)


def test_vtk_without_pyvista_is_a_clear_error_before_any_output(in_tmp, monkeypatch, capsys):
    import importlib.util

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pyvista" else find_spec(name, *a))
    assert main(["run", "cavity", "-p", "n=16", "--end-time", "0.1", "--out", "c"]) == 2
    err = capsys.readouterr().err
    assert "needs pyvista" in err and "--no-vtk" in err and "Traceback" not in err
    assert not os.path.exists("c")
    assert main(["run", "cavity", "-p", "n=16", "--end-time", "0.1", "--no-vtk", "--out", "c"]) == 0
