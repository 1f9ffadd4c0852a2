"""The neighbour searches that scale with the number of bodies: the contact horizon of the adaptive DEM
sub-steps and the short-range repulsion use the DEM's hash grid above ``all_pairs_below`` bodies and
must give what testing every pair gives."""

import numpy as np
import warp as wp

from rcfdem_warp.dem import Body, ContactParams, DemSolver, box_walls
from rcfdem_warp.dem.solver import BroadPhase
from rcfdem_warp.kernels import coupling as KC
from rcfdem_warp.packing import random_bodies


def _solvers():
    bodies = random_bodies(((0.0, 0.0), (1.0, 1.0)), [[0.02, 0.5], [0.04, 0.5]], n_bodies=150, density=2000.0,
                           gap=0.002, seed=4)
    rng = np.random.default_rng(5)
    bodies = [Body(shape=b.shape, density=b.density, position=b.position,
                   velocity=tuple(rng.uniform(-1.0, 1.0, 2))) for b in bodies]
    kw = dict(contact=ContactParams(kn=1e6), walls=box_walls((-0.1, -0.1), (1.1, 1.1)), gravity=(0.0, -9.81),
              device="cpu", dt_unlimited=1e-2)
    grid = DemSolver(bodies, **kw)
    every = DemSolver(bodies, broad_phase=BroadPhase(all_pairs_below=10_000), **kw)
    assert grid.cells.active and not every.cells.active
    return grid, every


def _horizons_agree(grid, every, dt, both=True):
    """The contact-horizon flag of both solvers over steps from 1e-5 to 0.1 s: equal at each, and (with
    ``both``) both answers met, so that the comparison is not vacuous."""
    seen = set()
    for step in np.geomspace(1e-5, 1e-1, 25):
        dt.assign([step])
        flags = []
        for s in (grid, every):
            s._near.zero_()
            s._contact_horizon(dt, 0)
            flags.append(int(s._near.numpy()[0]))
        assert flags[0] == flags[1], step
        seen.add(flags[0])
    assert seen == {0, 1} or not both


def test_contact_horizon_from_the_hash_grid_equals_all_pairs():
    grid, every = _solvers()
    dt = wp.zeros(1, dtype=wp.float64, device="cpu")
    _horizons_agree(grid, every, dt)
    # a state put back without a DEM step (a coupling iteration, a checkpoint): the grid must follow it.
    # The bodies shuffled: each is far from where the grid last saw it, and some now overlap, which every
    # step must report (a grid of the old positions misses them at the short steps)
    moved = grid.state.x.numpy()[np.random.default_rng(6).permutation(grid.model.body_count)]
    for s in (grid, every):
        s.state.x.assign(moved)
    _horizons_agree(grid, every, dt, both=False)


def test_repulsion_from_the_hash_grid_equals_all_pairs():
    grid, every = _solvers()
    m, st = grid.model, grid.state
    n = m.body_count
    reach, strength = 0.01, 1.0
    out = []
    for g in (grid.cells, every.cells):  # the spatial hash, and an inactive one (all pairs)
        f = wp.zeros(n, dtype=wp.vec2d, device="cpu")
        wp.launch(KC.repulsion_forces, dim=n,
                  inputs=[n, m.shapes, m.shape_id, m.inv_mass, m.wall_count, m.wall_point, m.wall_normal,
                          wp.float64(reach), wp.float64(strength), g,
                          wp.float64(m.r_max + reach + grid.broad_phase.skin), st.x, f], device="cpu")
        out.append(f.numpy())
    assert np.count_nonzero(np.abs(out[1]).sum(axis=1)) > 10  # many bodies feel a neighbour
    np.testing.assert_allclose(out[0], out[1], rtol=1e-12, atol=1e-15)  # the same pairs, summed in another order
