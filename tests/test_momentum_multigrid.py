"""The multigrid-preconditioned Crank-Nicolson momentum solve: the same solution as the Jacobi-PCG
one (to the solve's tolerance), on walls, periodic sides and stretched grids with outflow, in a
number of iterations that stays flat as the grid is refined."""

import collections
from dataclasses import replace

import numpy as np
import pytest

from rcfdem_warp.scenes import make_builtin
from rcfdem_warp.scenes.cylinder import cylinder
from rcfdem_warp.simulation import Simulation


def _run(scene, pre):
    scene = scene.with_changes(numerics=replace(scene.numerics, momentum_preconditioner=pre, momentum_solver="cg", momentum_tol=1e-9),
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


def test_multigrid_momentum_depth_follows_dt_and_each_depth_has_its_graph():
    # Re 5 cavity at 32^2 from a small first step that doubles every step: nu dt / (2 h^2) grows from 0.1
    # to 3.2 (the step of CFL 1), so the V-cycle goes from the fine level alone to three levels of four
    sc = make_builtin("cavity", re=5.0, n=32, end_time=0.3, steady_tolerance=None)
    sc = sc.with_changes(numerics=replace(sc.numerics, momentum_preconditioner="multigrid", momentum_solver="cg"),
                         time=replace(sc.time, cfl=1.0, dt_initial=1e-3, max_dt_growth=2.0, dt_update_interval=1))
    runs = {}
    for capture in (False, True):
        sim = Simulation(sc, write_outputs=False, capture=capture)
        depths = []
        for phase in sim.run_phases():
            if phase == "checks":  # after the step: the depth its prepare chose
                depths.append(sim.stepper.fluid._momentum_multigrids[0].active_depth)
        runs[capture] = sim
    sim = runs[True]
    mg = sim.stepper.fluid._momentum_multigrids[0]
    assert depths[0] == 1 and max(depths) >= 3 and max(depths) < mg.depth  # truncated: short of the 4x4 level
    # one captured graph per depth (the last one is captured from the step after it first occurs)
    assert len(sim._graphs) >= 2
    # replayed graphs run the same launches as the eager steps: bit for bit
    for name in ("u", "v", "p"):
        assert np.array_equal(runs[True].stepper.fluid.interior(name), runs[False].stepper.fluid.interior(name))


def test_depth_for_stops_at_the_first_mass_dominated_level():
    from rcfdem_warp.linsolve import MASS_DOMINATED

    sc = make_builtin("cavity", n=64, end_time=0.1, steady_tolerance=None)
    sim = Simulation(sc.with_changes(numerics=replace(sc.numerics, momentum_preconditioner="multigrid", momentum_solver="cg")),
                     write_outputs=False)
    mg = sim.stepper.fluid._momentum_multigrids[0]
    h = 1.0 / 64
    assert mg.depth_for(0.99 * MASS_DOMINATED * h * h) == 1  # a = alpha / h^2 just below the limit: the fine level alone
    assert mg.depth_for(1.01 * MASS_DOMINATED * h * h) == 2  # just above: one coarser level (2h)
    assert mg.depth_for(3.9 * MASS_DOMINATED * h * h) == 2  # a = 1.95 on the fine level is 0.49 on the 2h level
    assert mg.depth_for(1e9) == mg.depth  # diffusion everywhere: the whole hierarchy
    depths = [mg.depth_for(a) for a in np.geomspace(1e-8, 1.0, 50)]
    assert depths == sorted(depths)  # deeper as alpha grows, never shallower


@pytest.mark.parametrize("fused", [False, True])
def test_paired_u_and_v_vcycles_equal_one_after_the_other(fused):
    import warp as wp

    # the 3-level cycle of the Re 5 cavity at 32^2 (CFL 1), fused (CUDA's small levels) or not (the CPU's)
    sc = make_builtin("cavity", re=5.0, n=32, end_time=0.2, steady_tolerance=None)
    sc = sc.with_changes(numerics=replace(sc.numerics, momentum_preconditioner="multigrid", momentum_solver="cg"),
                         time=replace(sc.time, cfl=1.0))
    fields, launches = {}, {}
    for paired in (False, True):
        sim = Simulation(sc, write_outputs=False, capture=False)
        f = sim.stepper.fluid
        f.momentum_solver.pair_vcycles = paired
        for mg in f._momentum_multigrids:
            mg.fuse_cells = 1 << 30 if fused else 0
        keys = []
        real = wp.launch

        def counting(kernel, *a, **kw):
            keys.append(kernel.key)
            return real(kernel, *a, **kw)

        wp.launch = counting
        try:
            sim.run()
        finally:
            wp.launch = real
        fields[paired] = [f.interior(n) for n in ("u", "v", "p")]
        launches[paired] = collections.Counter(keys)
    # the same kernels on the same cells, the sums accumulated in the same order on the CPU: bit for bit
    for a, b in zip(fields[False], fields[True]):
        assert np.array_equal(a, b)
    # the u and v face grids have the same levels here, so every V-cycle launch pairs up: each *_pair
    # launch replaces two launches of its kernel (the pressure V-cycle's stay), and nothing else changes
    vcycle = [k for k in launches[True] if k.endswith("_pair") and k.startswith(("rbgs", "residual_restrict",
                                                                                   "prolong_sweep"))]
    assert len(vcycle) >= 3
    for k in vcycle:
        single = k.removesuffix("_pair")
        assert launches[False][single] - launches[True][single] == 2 * launches[True][k]
    saved = sum(launches[True][k] for k in vcycle)
    assert sum(launches[False].values()) - sum(launches[True].values()) == saved
