"""The simulation loop: outputs, schedules, stopping on divergence with the last good state, bad input."""

import glob
import json
import math
import os

import h5py
import numpy as np
import pytest

from rcfdem_warp.errors import ConfigError, SimulationError
from rcfdem_warp.fluid import FluidSettings
from rcfdem_warp.scene import OutputSettings, Scene, TimeSettings, load_scene_file, scene_from_dict
from rcfdem_warp.schedule import Schedule
from rcfdem_warp.scenes import make_builtin
from rcfdem_warp.simulation import Simulation


def test_outputs_are_complete_and_readable(in_tmp):
    sc = make_builtin("cavity", n=16, end_time=0.5, vtk_interval=0.2)
    summary = Simulation(sc).run()
    out = summary.output_dir
    files = sorted(os.listdir(out))
    assert "series.pvd" in files and "timeseries.h5" in files and "summary.json" in files
    vtr = [f for f in files if f.endswith(".vtr")]
    assert len(vtr) == 4  # t = 0, 0.2, 0.4 and the end 0.5
    assert not [f for f in files if ".partial" in f]  # atomic writes leave no temporaries
    with open(os.path.join(out, "series.pvd")) as f:
        pvd = f.read()
    assert pvd.count("<DataSet") == 4 and 'timestep="0.2"' in pvd
    with h5py.File(os.path.join(out, "timeseries.h5")) as h:
        scene = json.loads(h.attrs["scene"])
        assert scene["name"] == "cavity-re100"
        t = h["time"][:]
        assert t[0] == 0.0 and t[-1] == pytest.approx(0.5)
        assert np.all(h["pressure_iterations"][1:] >= 1)
        assert h["max_divergence"][-1] < 1e-3
    import pyvista as pv

    grid = pv.read(os.path.join(out, vtr[-1]))
    assert grid.n_cells == 256 and set(grid.cell_data.keys()) >= {"velocity", "p", "vorticity", "divergence"}
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    assert s["status"] == "completed" and s["iterations"] == summary.iterations


def test_time_schedules_land_exactly_and_callbacks_fire(in_tmp):
    sc = make_builtin("cavity", n=16, end_time=0.3)
    sim = Simulation(sc, write_outputs=False)
    times, iters = [], []
    sim.add_callback("t", lambda s: times.append(s.t), Schedule.every_time(0.1))
    sim.add_callback("i", lambda s: iters.append(s.iteration), Schedule.every_iterations(5))
    sim.run()
    np.testing.assert_allclose(times, [0.1, 0.2, 0.3], rtol=1e-12)  # steps shortened to land on them
    assert iters and all(i % 5 == 0 for i in iters)


def test_divergence_stops_with_last_good_state(in_tmp):
    # explicit diffusion with a fixed dt 40x above its stability limit blows up within a few dozen steps
    base = make_builtin("cavity", n=16, end_time=5.0)
    sc = base.with_changes(numerics=FluidSettings(diffusion="explicit"), time=TimeSettings(end_time=5.0, dt=0.2),
                           fluid=base.fluid.__class__(density=1.0, viscosity=1.0))
    sim = Simulation(sc, out_dir="diverge")
    with pytest.raises(SimulationError, match="diverging|non-finite|did not converge") as info:
        sim.run()
    assert "last good state" in str(info.value)
    with h5py.File("diverge/last_good_state.h5") as h:
        assert np.all(np.isfinite(h["u"][:]))
        assert h.attrs["time"] < 5.0
    import json

    with open("diverge/summary.json") as f:  # the summary says what happened
        info = json.load(f)
    assert info["status"] == "failed" and "last good state" in info["message"]


def test_existing_output_directory_is_not_overwritten(in_tmp):
    sc = make_builtin("cavity", n=8, end_time=0.05)
    Simulation(sc, out_dir="run1").run()
    with pytest.raises(ConfigError, match="already holds a run"):
        Simulation(sc, out_dir="run1")
    Simulation(sc, out_dir="run1", overwrite=True).run()
    # the default directory gets a new number instead
    a = Simulation(sc).run().output_dir
    b = Simulation(sc).run().output_dir
    assert a != b


def test_unwritable_output_directory(in_tmp):
    os.makedirs("ro")
    os.chmod("ro", 0o500)
    try:
        if os.access("ro", os.W_OK):  # running as root: permissions are not enforced
            target = "/proc/rcfdem-not-writable"
        else:
            target = "ro/out"
        with pytest.raises(ConfigError, match="not writable"):
            Simulation(make_builtin("cavity", n=8, end_time=0.05), out_dir=target)
    finally:
        os.chmod("ro", 0o700)


@pytest.mark.parametrize("changes, match", [
    (dict(fluid={"density": -1.0, "viscosity": 0.01}), "fluid.density"),
    (dict(fluid={"density": 1.0, "viscosity": 0.0}), "fluid.viscosity"),
    (dict(grid={"x": {"lo": 0, "hi": 1, "cells": 0}, "y": {"lo": 0, "hi": 1, "cells": 8}}), "cells"),
    (dict(boundaries={"left": {"kind": "periodic"}, "right": {"kind": "wall"}, "bottom": {"kind": "wall"},
                      "top": {"kind": "wall"}}), "periodic"),
    (dict(boundaries={"left": {"kind": "inlet", "profile": "function"}, "right": {"kind": "outflow"},
                      "bottom": {"kind": "wall"}, "top": {"kind": "wall"}}), "function"),
    (dict(boundaries={"left": {"kind": "door"}, "right": {"kind": "outflow"}, "bottom": {"kind": "wall"},
                      "top": {"kind": "wall"}}), "boundary kind"),
    (dict(tme={"end_time": 1.0}), "did you mean 'time'"),
    (dict(numerics={"convection": "upwind3"}), "convection"),
    (dict(numerics={"pressure": {"kind": "sor"}}), "pressure solver"),
    (dict(time={"end_time": 1.0, "cfl": 2.0}), "time.cfl"),
])
def test_bad_toml_input_names_the_parameter(changes, match):
    d = {"name": "t", "grid": {"x": {"lo": 0, "hi": 1, "cells": 8}, "y": {"lo": 0, "hi": 1, "cells": 8}},
         "fluid": {"density": 1.0, "viscosity": 0.01},
         "boundaries": {s: {"kind": "wall"} for s in ("left", "right", "bottom", "top")},
         "time": {"end_time": 1.0}}
    d.update(changes)
    if "tme" in changes:
        del d["time"]
    with pytest.raises(ConfigError, match=match):
        scene_from_dict(d)


def test_toml_scene_file_runs(in_tmp):
    with open("box.toml", "w") as f:
        f.write("""
name = "shear-box"
precision = "float64"
[grid.x]
lo = 0.0
hi = 1.0
cells = 8
[grid.y]
lo = 0.0
hi = 1.0
cells = 8
[fluid]
density = 1.0
viscosity = 0.1
[boundaries.left]
kind = "periodic"
[boundaries.right]
kind = "periodic"
[boundaries.bottom]
kind = "wall"
[boundaries.top]
kind = "moving_wall"
speed = 1.0
[time]
end_time = 0.2
cfl = 0.5
[numerics]
convection = "quick"
[numerics.pressure]
kind = "cg"
tol = 1e-8
[outputs]
vtk = {time = 0.1}
diagnostics = {iteration = 5}
""")
    sc = load_scene_file("box.toml")
    assert sc.numerics.pressure.kind.value == "cg" and sc.outputs.vtk.interval == 0.1
    summary = Simulation(sc, out_dir="box").run()
    assert summary.status == "completed" and math.isclose(summary.time, 0.2)


def test_scene_requires_fluid_parts():
    from rcfdem_warp.grid import GridSpec

    with pytest.raises(ConfigError, match="fluid"):
        Scene(grid=GridSpec.uniform(4, 4))
    with pytest.raises(ConfigError, match="needs a fluid grid, bodies, or both"):
        Scene()


def test_output_settings_schedules_from_tables():
    o = OutputSettings(vtk={"time": 0.5}, diagnostics={"wall": 10})
    assert o.vtk.kind == "time" and o.diagnostics.kind == "wall"
    with pytest.raises(ConfigError, match="outputs.vtk"):
        OutputSettings(vtk={"every": 3})


def test_sigint_finishes_the_step_and_writes_every_output(in_tmp):
    import json
    import signal
    import subprocess
    import sys

    import h5py

    proc = subprocess.Popen([sys.executable, "-m", "rcfdem_warp.cli", "run", "cavity", "-p", "n=32", "-p",
                             "steady_tolerance=none", "--end-time", "1000", "--out", "out", "--progress", "log"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:  # the first progress line comes after step 1: the run is under way
        if " t = " in line:
            break
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGINT, rest
    with open("out/summary.json") as f:
        info = json.load(f)
    assert info["status"] == "interrupted" and "SIGINT" in info["message"]
    assert 0 < info["time"] < 1000
    with h5py.File("out/timeseries.h5") as f:  # the diagnostics up to the last step, readable
        assert len(f["time"]) >= 1 and f["time"][-1] <= info["time"]
    # and the run goes on from its checkpoint to a later end, into the same folder
    done = subprocess.run([sys.executable, "-m", "rcfdem_warp.cli", "run", "--resume", "out", "--end-time",
                           str(info["time"] + 0.5)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with open("out/summary.json") as f:
        after = json.load(f)
    assert after["status"] == "completed" and after["time"] == pytest.approx(info["time"] + 0.5)
    assert after["iterations"] > info["iterations"]
    with h5py.File("out/timeseries.h5") as f:
        assert np.all(np.diff(f["time"][()]) > 0)  # no row twice


def test_fixed_dt_far_above_the_cfl_limit_stops_before_the_field_blows_up(in_tmp, caplog):
    import json
    import logging

    # CFL ~16 at the lid speed: unstable; the start warns and the state is checked every step
    base = make_builtin("cavity", n=64, end_time=3.0)
    sc = base.with_changes(time=TimeSettings(end_time=3.0, dt=0.25))
    with caplog.at_level(logging.WARNING, logger="rcfdem_warp"):
        with pytest.raises(SimulationError, match="CFL number reached .* a stable step is about 0.0078"):
            Simulation(sc, out_dir="cfl16").run()
    assert "above the stable step" in caplog.text
    with h5py.File("cfl16/last_good_state.h5") as h:  # finite and bounded by the lid speed
        assert np.all(np.isfinite(h["u"][:])) and np.abs(h["u"][:]).max() <= 1.0
    with open("cfl16/summary.json") as f:
        assert json.load(f)["status"] == "failed"
    # CFL ~2: runs (viscosity keeps this coarse cavity stable) but says so at the start
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="rcfdem_warp"):
        Simulation(base.with_changes(time=TimeSettings(end_time=0.5, dt=0.03125)), out_dir="cfl2").run()
    assert "above the stable step" in caplog.text


def test_vtk_node_velocity_shows_the_boundary_values(in_tmp):
    import pyvista as pv

    sim = Simulation(make_builtin("cavity", n=16, end_time=0.5), out_dir="nodes")
    sim.run()
    g = pv.read(sorted(glob.glob("nodes/fields_*.vtr"))[-1])
    vel, pts = g.point_data["velocity"], g.points
    top = np.isclose(pts[:, 1], 1.0) & (pts[:, 0] > 0) & (pts[:, 0] < 1)
    walls = np.isclose(pts[:, 1], 0.0) | np.isclose(pts[:, 0], 0.0) | np.isclose(pts[:, 0], 1.0)
    assert np.allclose(vel[top, 0], 1.0, atol=1e-6)  # the lid speed, which no cell centre carries
    assert np.abs(vel[walls & ~top]).max() < 1e-6  # no slip on the other walls (float32 output)
    # inside: the mean of the two faces either side (uniform grid)
    u = sim.stepper.fluid.interior("u")  # (nx + 1, ny) faces
    node_u = vel[:, 0].reshape(17, 17, order="F")
    assert np.allclose(node_u[:, 1:-1], 0.5 * (u[:, :-1] + u[:, 1:]), atol=1e-6)


def test_a_failed_solve_is_reported_with_what_it_reached(in_tmp):
    import re

    from rcfdem_warp.linsolve import SolverSettings

    base = make_builtin("cavity", n=32, end_time=0.2)
    sc = base.with_changes(numerics=FluidSettings(pressure=SolverSettings(kind="cg", tol=1e-10, max_iter=2)))
    with pytest.raises(SimulationError, match="pressure solve") as info:
        Simulation(sc, write_outputs=False).run()
    m = re.search(r"stopped after (\d+) iterations at relative residual ([0-9.e+-]+)", str(info.value))
    assert m, str(info.value)
    # the failed solve's own numbers: its 2 iterations and a residual above the tolerance (not 0 of a later one)
    assert int(m.group(1)) == 2 and float(m.group(2)) > 1e-10
