"""Immersed boundary method: bodies and markers, delta kernels, direct forcing, forces on bodies.

Public API: :class:`IBMSettings` (with the enums :class:`DeltaKernel`, :class:`Forcing`,
:class:`InternalMomentum`), :class:`IBMStepper` (the stepper of fluid + fixed/prescribed bodies),
:class:`IBMBodies` / :class:`BodyState` (marker and body data). Diagnostics (cd, cl, St, periodic
state, recirculation length, separation angle) are in :mod:`rcfdem_warp.ibm.diagnostics`.
Method and choices: docs/ibm.md.
"""

from .settings import DeltaKernel, Forcing, IBMSettings, InternalMomentum, ibm_settings_from_dict

__all__ = ["DeltaKernel", "Forcing", "IBMSettings", "InternalMomentum", "ibm_settings_from_dict",
           "IBMStepper", "IBMBodies", "BodyState"]


def __getattr__(name):  # lazy: importing the settings must not build Warp kernels
    if name == "IBMStepper":
        from .stepper import IBMStepper
        return IBMStepper
    if name in ("IBMBodies", "BodyState"):
        from . import bodies
        return getattr(bodies, name)
    raise AttributeError(name)
