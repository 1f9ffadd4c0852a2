"""Point probes: values at fixed points on a schedule, into timeseries.h5."""

import h5py
import numpy as np
import pytest

from rcfdem_warp.errors import ConfigError
from rcfdem_warp.probes import Probe, probe_from_dict
from rcfdem_warp.scene import OutputSettings, scene_from_dict
from rcfdem_warp.scenes import make_builtin
from rcfdem_warp.schedule import Schedule
from rcfdem_warp.simulation import Simulation


def _with_probes(scene, *probes):
    out = scene.outputs
    return scene.with_changes(outputs=OutputSettings(directory=out.directory, vtk=out.vtk, diagnostics=out.diagnostics,
                                                     probes=probes))


def test_probes_read_the_couette_profile_between_the_faces(in_tmp):
    # steady Couette flow u = U y / h is linear: bilinear sampling between faces is exact, and at the
    # walls (through the ghost values) within the second-order ghost error
    sc = make_builtin("couette", n=16)
    ys = np.array([0.0, 0.03, 0.25, 0.5, 0.77, 1.0])
    line = Probe(name="profile", points=tuple((0.37, y) for y in ys), every=Schedule.every_iterations(50))
    sim = Simulation(_with_probes(sc, line), out_dir="run")
    sim.run()
    with h5py.File("run/timeseries.h5") as f:
        g = f["probes/profile"]
        u, v, t = g["u"][()], g["v"][()], g["time"][()]
        assert np.allclose(g.attrs["points"][:, 1], ys)
    assert u.shape == (len(t), len(ys)) and t[0] == 0.0 and np.all(np.diff(t) > 0)
    # inside: the linear profile to the steady state's own error (2 tau: e^-(pi^2 2) ~ 3e-9)
    assert np.allclose(u[-1, 1:-1], ys[1:-1], atol=1e-6)
    assert np.allclose(u[-1, [0, -1]], [0.0, 1.0], atol=1e-6)  # the ghosts of a linear profile are exact
    assert np.abs(v[-1]).max() < 1e-9


def test_probes_from_toml_and_bad_probes():
    p = probe_from_dict({"name": "wake", "line": {"from": [0.0, 0.5], "to": [1.0, 0.5], "n": 5}, "fields": ["u"],
                         "every": {"time": 0.1}}, "outputs.probes[0]")
    assert len(p.points) == 5 and p.points[-1] == (1.0, 0.5) and p.fields == ("u",) and p.every.kind == "time"
    with pytest.raises(ConfigError, match="one of 'point' or 'line'"):
        probe_from_dict({"name": "a"}, "outputs.probes[0]")
    with pytest.raises(ConfigError, match="fields"):
        Probe(name="a", points=((0.5, 0.5),), fields=("w",))
    with pytest.raises(ConfigError, match="probe name"):
        Probe(name="a b", points=((0.5, 0.5),))
    sc = make_builtin("cavity", n=16, end_time=0.05)
    with pytest.raises(ConfigError, match="outside the domain"):
        Simulation(_with_probes(sc, Probe(name="far", points=((2.0, 0.5),))), write_outputs=False)
    with pytest.raises(ConfigError, match="unique names"):
        Simulation(_with_probes(sc, Probe(name="a", points=((0.5, 0.5),)), Probe(name="a", points=((0.2, 0.5),))),
                   write_outputs=False)


def test_toml_scene_with_a_probe():
    d = {"grid": {"x": {"lo": 0.0, "hi": 1.0, "cells": 16}, "y": {"lo": 0.0, "hi": 1.0, "cells": 16}},
         "fluid": {"density": 1.0, "viscosity": 0.01}, "time": {"end_time": 0.1},
         "boundaries": {side: {"kind": "wall"} for side in ("left", "right", "bottom", "top")},
         "outputs": {"probes": [{"name": "centre", "point": [0.5, 0.5]}]}}
    sc = scene_from_dict(d)
    assert sc.outputs.probes[0].name == "centre" and sc.outputs.probes[0].points == ((0.5, 0.5),)


def test_steady_stop_can_watch_the_probes(in_tmp):
    from dataclasses import replace

    base = make_builtin("cavity", n=16, end_time=60.0, steady_tolerance=1e-3)
    probe = Probe(name="corner", points=((0.9, 0.9),), every=Schedule.every_iterations(20))
    sc = _with_probes(base, probe)

    def stop(watch):
        s = Simulation(sc.with_changes(time=replace(sc.time, steady_watch=watch)), write_outputs=False).run()
        assert s.status == "steady"
        return s.time

    ke, pr, both = stop(("kinetic_energy",)), stop(("probes",)), stop(("kinetic_energy", "probes"))
    # measured: the probe settles first (t = 10.09 against 11.63); watching both waits for the later one
    assert pr != ke and both == max(ke, pr)
    with pytest.raises(ConfigError, match="steady_watch"):
        replace(sc.time, steady_watch=("vorticity",))
