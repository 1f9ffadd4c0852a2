"""Every bad input a user can give, as one table: each must exit with code 2, one line on stderr
naming the parameter (the matched text), no traceback, and nothing written (no output folder)."""

import os

import pytest
from run_helpers import BOX, DRY, disk, polygon

from rcfdem_warp.cli import main


def coupling(line):
    return BOX + disk() + f"[coupling]\n{line}\n"


# (command line, or a TOML text run as a scene file) -> text the one-line error must contain
CASES = [
    # built-in scenes and the command line
    (["run", "nosuch"], "not a built-in scene"),
    (["run", "cavity", "--device", "cuda:7"], "device"),
    (["run", "cavity", "--device", "tpu"], "device = 'tpu'"),
    (["run", "cavity", "--device", ""], "device = ''"),
    (["run", "cavity", "-p", "n"], "NAME=VALUE"),
    (["run", "cavity", "-p", "colour=red"], "no parameter 'colour'; its parameters (with defaults): re=100.0, n=64"),
    (["run", "missing.toml"], "does not exist"),
    (["run", "."], "is a directory"),
    (["run", "cavity", "-p", "re=0"], "re = 0 is not allowed"),
    (["run", "cavity", "-p", "re=-5"], "re = -5 is not allowed"),
    (["run", "hindered-settling", "-p", "placement=grid"], "placement = 'grid' is not allowed"),
    (["run", "cavity", "-p", "re=abc"], "re = 'abc' is not allowed for scene 'cavity': a finite number"),
    (["run", "cavity", "-p", "re=nan"], "re = nan is not allowed"),
    (["run", "cavity", "-p", "n=3"], "n = 3 is not allowed: at least 8 cells"),
    (["run", "sedimentation-64", "-p", "dem_safety=0"], "dem.safety = 0.0 is not allowed: must be in (0, 1]"),
    (["run", "cavity", "-p", "n=2.5"], "n = 2.5 is not allowed for scene 'cavity': an integer"),
    (["run", "cavity", "-p", "n=100000000"], "GiB are free"),
    (["run", "cavity", "-p", "cfl=0"], "cfl = 0 is not allowed"),
    (["run", "cavity", "-p", "end_time=-1"], "end_time = -1 is not allowed"),
    (["run", "cavity", "-p", "precision=float16"], "precision = 'float16' is not allowed"),
    (["run", "taylor-green", "-p", "nu=0"], "nu = 0 is not allowed"),
    (["run", "cylinder", "-p", "re=0"], "re = 0 is not allowed"),
    (["run", "cylinder", "-p", "resolution=2"], "resolution = 2 is not allowed"),
    (["run", "sedimentation", "-p", "density=0"], "density = 0"),
    (["run", "sedimentation", "-p", "max_iterations=0"], "max_iterations = 0 is not allowed"),
    (["run", "sedimentation", "-p", "relaxation_factor=1.5"], "relaxation_factor = 1.5 is not allowed"),
    (["run", "viv", "-p", "mass_ratio=-1"], "mass_ratio = -1 is not allowed"),
    (["run", "dkt", "-p", "mode=implicit"], "mode = 'implicit' is not allowed"),
    (["run", "dkt", "-p", "repulsion=maybe"], "repulsion = 'maybe' is not allowed for scene 'dkt': true or false"),
    (["validate", "nosuch"], "validation case"),
    (["validate", "cavity", "--re", "250", "--quick"], "Ghia tables"),
    # scene files
    (BOX.replace("viscosity = 0.01", 'viscosity = "abc"'), "fluid.viscosity = 'abc' is not allowed: a number"),
    (BOX.replace("cells = 32", "cells = 0"), "cells = 0 is not allowed"),
    (BOX.replace("hi = 0.02", "hi = -0.02"), "hi = -0.02 is not allowed"),
    (BOX.replace("end_time = 0.01", "end_time = 0.0"), "time.end_time = 0.0 is not allowed"),
    (BOX.replace("end_time = 0.01", "end_time = 0.01\ndt = 0.0"), "time.dt = 0.0 is not allowed"),
    (BOX.replace("end_time = 0.01", "end_time = 0.01\nviscous_number = -1.0"), "time.viscous_number = -1.0 is not allowed"),
    (BOX.replace("end_time = 0.01", "end_time = 0.01\ndt = 1e-3\nviscous_number = 0.25"),
     "time.viscous_number = 0.25 is not allowed: None with a fixed time.dt"),
    (DRY.replace("end_time = 0.01", "end_time = 0.01\nviscous_number = 0.25") + disk(x=0.5, y=0.5, r=0.1, density="1000.0"),
     "time.viscous_number = 0.25 needs a fluid"),
    (BOX.replace('[boundaries.top]\nkind = "wall"', '[boundaries.top]\nkind = "lava"'), "kind = 'lava' is not allowed"),
    ('precision = "float16"\n' + BOX, "precision = 'float16' is not allowed"),
    (BOX + '[numerics.pressure]\nkind = "fft"\n', "pressure solver = 'fft' is not allowed: one of ['jacobi', 'cg', 'mgpcg', "
                                                   "'fdm', 'auto']"),
    (BOX + '[numerics]\nmomentum_solver = "lu"\n', "momentum_solver = 'lu' is not allowed: 'auto', 'cg' or 'fdm'"),
    (BOX.replace("[grid.x]", "[grid.z]"), "grid.z is not a known key"),
    (BOX + "[[bodies\n", "is not valid TOML"),
    (BOX + disk(density="0.0"), "bodies[0]: density = 0.0 is not allowed"),
    (BOX + disk(density="-5.0"), "bodies[0]: density = -5.0 is not allowed"),
    (BOX + disk(motion="mounted"), "bodies[0]: motion = 'mounted' needs a mount"),
    (BOX + disk(motion="mounted", extra="mount = {stiffness = [0.0, 0.0], anchor = [0.01, 0.02]}"), "stiffness"),
    (BOX + disk() + disk(x=0.012), "body 0 and body 1 overlap"),
    (BOX + disk(x=0.03), "body 0 lies outside the right wall"),
    (BOX + disk(x=0.0025), "body 0 overlaps left wall"),  # the DEM wall stands 1.75 h inside
    (BOX + polygon("[[0.0, 0.0], [0.001, 0.0]]"), "at least 3 vertices"),
    (BOX + polygon("[[0.0, 0.0], [0.002, 0.002], [0.002, 0.0], [0.0, 0.002]]"), "must be simple"),
    (coupling("max_iterations = 0"), "coupling.max_iterations = 0 is not allowed"),
    (coupling("position_tol = -1.0"), "coupling.position_tol = -1.0 is not allowed"),
    (coupling("velocity_tol = 0.0"), "coupling.velocity_tol = 0.0 is not allowed"),
    (coupling("force_tol = 0.0"), "coupling.force_tol = 0.0 is not allowed"),
    (coupling("relaxation_factor = 0.0"), "coupling.relaxation_factor = 0.0 is not allowed"),
    (coupling("relaxation_factor = 1.5"), "coupling.relaxation_factor = 1.5 is not allowed"),
    (coupling('mode = "implicit"'), "coupling.mode = 'implicit' is not allowed"),
    (coupling('relaxation = "magic"'), "coupling.relaxation = 'magic' is not allowed"),
    # the unresolved mode
    (coupling('method = "hybrid"'), "coupling.method = 'hybrid' is not allowed"),
    (coupling('method = "unresolved"\n[coupling.unresolved]\ndrag = "ergun"'), "coupling.unresolved.drag = 'ergun'"),
    (coupling('method = "unresolved"\n[coupling.unresolved]\nsmoothing = 0.5'),
     "coupling.unresolved.smoothing = 0.5 is not allowed: a kernel radius >= 1 particle diameter"),
    (coupling('method = "unresolved"\n[coupling.unresolved]\nmin_void_fraction = 0.0'),
     "coupling.unresolved.min_void_fraction = 0.0 is not allowed"),
    (coupling('method = "unresolved"\n[coupling.unresolved]\ncells = [1, 8]'), "coupling.unresolved.cells"),
    (coupling('method = "unresolved"\n[coupling.unresolved]\ncolour = 1'), "coupling.unresolved.colour is not a known key"),
    (coupling('method = "unresolved"\n[coupling.unresolved]\nvoid_fraction_estimate = "mean"'),
     "coupling.unresolved.void_fraction_estimate = 'mean' is not allowed"),
    (BOX + disk(r=0.006, y=0.02) + '[coupling]\nmethod = "unresolved"\n[coupling.unresolved]\ncells = [4, 8]',
     "more than half the domain's x extent"),
    (BOX.replace("cells = 32", "cells = 320", 1).replace("cells = 64", "cells = 640") + disk(r=0.0025)
     + '[coupling]\nmethod = "unresolved"', "above the limit 64"),
    (BOX + disk() + disk(x=0.005, y=0.03, motion="fixed") + '[coupling]\nmethod = "unresolved"',
     "bodies[1]: motion = 'fixed' is not allowed with coupling.method = 'unresolved'"),
    (["run", "sedimentation", "-p", "coupling=hybrid"], "coupling = 'hybrid' is not allowed"),
    (["run", "dkt", "-p", "coupling=unresolved", "-p", "unresolved_cells=1"], "unresolved_cells = 1 is not allowed"),
    (DRY + disk(x=2.0, y=0.5, r=0.1, density="1000.0"), "body 0 lies outside the right wall"),
    (DRY.replace("kn = 1e6", "kn = 0.0") + disk(x=0.5, y=0.5, r=0.1), "kn = 0.0 is not allowed"),
]


@pytest.mark.parametrize("given, match", CASES, ids=[f"{i}" for i in range(len(CASES))])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(in_tmp, capsys, given, match):
    argv = given
    if isinstance(given, str):
        with open("scene.toml", "w") as f:
            f.write(given)
        argv = ["run", "scene.toml"]
    before = set(os.listdir("."))
    rc = main([*argv, "--out", "out"] if argv[0] == "run" else argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert match in err, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert set(os.listdir(".")) == before  # nothing written before the error


def test_the_table_covers_at_least_forty_inputs():
    assert len(CASES) >= 40
