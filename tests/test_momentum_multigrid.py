"""The multigrid-preconditioned Crank-Nicolson momentum solve: the same solution as the Jacobi-PCG
one (to the solve's tolerance), on walls, periodic sides and stretched grids with outflow, in a
number of iterations that stays flat as the grid is refined."""

from dataclasses import replace

import numpy as np
import pytest

from rcfdem_warp.scenes import make_builtin
from rcfdem_warp.scenes.cylinder import cylinder
from rcfdem_warp.simulation import Simulation


def _run(scene, pre):
    scene = scene.with_changes(numerics=replace(scene.numerics, momentum_preconditioner=pre, momentum_tol=1e-9),
                               precision="float64")
    sim = Simulation(scene, write_outputs=False)
    summary = sim.run()
    f = sim.stepper.fluid
    st = f.momentum_solver.stats()
    return f.interior("u"), f.interior("v"), st.total_iterations / summary.iterations, st.max_iterations


SCENES = {
    "cavity (walls)": lambda: make_builtin("cavity", n=32, end_time=0.3, steady_tolerance=None),
    "taylor-green (periodic)": lambda: make_builtin("taylor-green", n=32, end_time=0.3),
    "channel (periodic x, walls y)": lambda: make_builtin("poiseuille", n=16, end_time=0.3),
    "cylinder (stretched, inlet, outflow)": lambda: cylinder(re=100.0, resolution=8, end_time=0.3, length=20.0,
                                                             width=12.0, upstream=5.0, core=(-1.5, 2.5, 1.5)),
}


@pytest.mark.parametrize("name", list(SCENES))
def test_multigrid_momentum_gives_the_jacobi_solution(name):
    scene = SCENES[name]()
    uj, vj, _, _ = _run(scene, "jacobi")
    um, vm, its, _ = _run(scene, "multigrid")
    scale = max(np.abs(uj).max(), np.abs(vj).max())
    # both solve each step to 1e-9 of the increment: the fields agree far below the discretisation error
    assert np.abs(um - uj).max() <= 1e-7 * scale and np.abs(vm - vj).max() <= 1e-7 * scale
    assert its <= 6


def test_multigrid_momentum_iterations_stay_flat_under_refinement():
    its = {}
    for n in (32, 64, 128):
        for pre in ("jacobi", "multigrid"):
            # to a fixed time: the time step halves with h, nu dt / h^2 doubles
            _, _, mean, _ = _run(make_builtin("cavity", n=n, end_time=0.05, steady_tolerance=None), pre)
            its[pre, n] = mean
    # at tol 1e-9, measured: Jacobi-PCG 8.5, 11.3, 15.1 (21.0 at 256^2), growing with sqrt(nu dt / h^2);
    # the V-cycle 2.0, 3.0, 3.3 (4.1 at 256^2), growing like log n. Bounds: a little above the measured
    assert its["jacobi", 128] > 1.5 * its["jacobi", 32]
    assert its["multigrid", 128] <= its["multigrid", 32] + 1.5 and its["multigrid", 128] <= 4.0
    for n in (32, 64, 128):
        assert its["multigrid", n] < 0.3 * its["jacobi", n]
