"""TOML support of the immersed boundary method: the ``[ibm]`` table (-> :class:`IBMSettings`).

Bodies of IBM scenes are ``[[bodies]]`` tables parsed by rcfdem_warp/dem/config.py (``type = "disk"``,
``"square"``, ``"rectangle"``, ``"regular_polygon"``, ``"polygon"``; the body spec is shared), with
``motion = "fixed"`` or ``"prescribed"`` for the IBM stepper. Example::

    [ibm]
    delta = "roma3"
    forcing = "multi_direct"
    inner_iterations = 10
    retraction = 0.0

    [[bodies]]
    type = "disk"
    radius = 0.5
    density = 1.0
    position = [15.0, 20.0]
    motion = "fixed"
"""

from __future__ import annotations

from ..scene import SETTINGS_PARSERS
from .settings import ibm_settings_from_dict

SETTINGS_PARSERS.setdefault("ibm", lambda d, where: ibm_settings_from_dict(d))
