"""A disk towed slowly along the centre line of a closed channel (the Glowinski sedimentation box, 8 diameters
wide) against Faxen's drag of a cylinder moving midway between two plane walls in Stokes flow; and the
viscous-number bound of the time step that this accuracy needs."""

import dataclasses
import math

import pytest
import warp as wp

from rcfdem_warp.bodies import Motion, PrescribedMotion
from rcfdem_warp.scenes.coupled import GLOWINSKI, sedimentation
from rcfdem_warp.simulation import Simulation

wp.config.quiet = True

U, MU = 1e-4, 0.01  # m/s, Pa s: Re = rho U D / mu = 0.025


def _faxen(k: float) -> float:
    """F / (mu U) of a cylinder of diameter k W moving midway between walls W apart (Faxen 1946)."""
    return 4 * math.pi / (math.log(1 / k) - 0.9157 + 1.7244 * k**2 - 1.7302 * k**4 + 2.4056 * k**6 - 4.5913 * k**8)


def _towed_drag(viscous_number: float, resolution: float = 8, end_time: float = 4.0) -> tuple[float, Simulation]:
    sc = sedimentation(resolution=resolution, end_time=end_time, viscosity=MU, y=0.03, vtk_interval=None)
    body = dataclasses.replace(sc.bodies[0], motion=Motion.PRESCRIBED, prescribed=PrescribedMotion(velocity=(0.0, -U)))
    sc = sc.with_changes(bodies=(body,), gravity=(0.0, 0.0),
                         time=dataclasses.replace(sc.time, viscous_number=viscous_number))
    sim = Simulation(sc, device="cpu", write_outputs=False)
    sim.run()
    force, _ = sim.stepper.body_forces()
    return force[0][1] / (MU * U), sim


def test_towed_disk_in_a_channel_has_faxens_drag_and_needs_a_viscous_bound_on_dt():
    """The disk 1.5 widths from either end wall (their effect decays as exp(-pi x / W): ~1 %), its drag after
    t = 4 s (~10 viscous times W^2 / (pi^2 nu)). Measured at D/12 (docs/validation.md): +0.2 % of Faxen as
    dt -> 0, -0.6 % at nu dt / h^2 = 0.23, -2.6 % at 0.69, -8.5 % at 2.3: the error is first order in the
    viscous number. At D/8 and 0.25 it reads -0.4 %; 2 % leaves room for the grid. At 2.5 it must be off by
    more than 5 % (D/12 at 2.3: -8.5 %), or the bound would not matter."""
    (x0, _), (x1, _) = GLOWINSKI["box"]
    k = GLOWINSKI["diameter"] / (x1 - x0)
    ref = _faxen(k)
    drag, sim = _towed_drag(0.25)
    h = sim.stepper.fluid.grid.min_spacing
    assert sim.dt <= 0.25 * h * h / sim.stepper.fluid.nu * (1 + 1e-12)
    assert drag == pytest.approx(ref, rel=0.02), (drag, ref)
    coarse, _ = _towed_drag(2.5)
    assert coarse < 0.95 * ref, (coarse, ref)
