"""Small helpers and scenes shared by the DEM tests (not a test module; no pytest import:
benchmarks/cuda_coupled_check.py runs ``granular`` on the GPU machine)."""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from rcfdem_warp.dem import Body, ContactParams, DemSolver, box_walls
from rcfdem_warp.shapes import Disk, regular_polygon, square

wp.config.quiet = True


def zero_crossings(t: np.ndarray, g: np.ndarray) -> list[float]:
    """Times where the sampled g(t) changes sign, by linear interpolation (O(dt^2) accurate)."""
    out = []
    for k in range(1, len(g)):
        if (g[k - 1] > 0) != (g[k] > 0):
            out.append(t[k - 1] + (t[k] - t[k - 1]) * g[k - 1] / (g[k - 1] - g[k]))
    return out


def rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


CP = ContactParams(kn=1e5, restitution=0.5, friction_angle=30.0)


def granular(n=120, seed=1, **kw):
    """A random loose mix of disks and squares in a box, with random velocities."""
    kw.setdefault("device", "cpu")
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n))
    shapes = [Disk(0.01), square(0.016), Disk(0.007), regular_polygon(3, side=0.02)]
    bodies = []
    for k in range(n):
        x = 0.03 + 0.026 * (k % side) + 0.003 * rng.random()
        y = 0.03 + 0.026 * (k // side) + 0.003 * rng.random()
        bodies.append(Body(shape=shapes[k % 4], density=1000.0, position=(x, y), angle=rng.uniform(0, 6),
                           velocity=tuple(rng.normal(0, 0.3, 2))))
    hi = 0.06 + 0.026 * side
    return DemSolver(bodies, contact=CP, walls=box_walls((0, 0), (hi, hi)), **kw)


def adaptive_passes(dem, dts, fluid_force):
    """run_adaptive over the outer steps dts, a constant fluid force pressing the bodies together."""
    clock = wp.zeros(2, dtype=wp.float64, device=dem.device)
    dem.state.fluid_force.assign(fluid_force)
    records, touching = [], 0
    for dt in dts:
        clock.assign(np.array([0.0, dt]))
        dem.run_adaptive(clock, 1)
        records.append(dem.arrays())
        touching = max(touching, len(dem.active_contacts()) + int(np.count_nonzero(dem.state.wall_overlap.numpy())))
    return records, touching
