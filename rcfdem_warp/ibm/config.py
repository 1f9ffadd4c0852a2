"""TOML support of the immersed boundary method: the ``[ibm]`` table and ``[[bodies]]`` of type ``body``.

``[[bodies]]`` tables (registered only if the DEM module has not registered its own ``body`` parser)::

    [[bodies]]
    type = "body"
    shape = { kind = "disk", radius = 0.5 }          # or { kind = "polygon", vertices = [[x, y], ...] }
    density = 1.0
    position = [15.0, 20.0]
    motion = "fixed"                                 # or "prescribed" with a [bodies.prescribed] table
    prescribed = { velocity = [-1.0, 0.0] }          # PrescribedMotion fields
"""

from __future__ import annotations

from ..dem.bodies import Body, PrescribedMotion
from ..errors import ConfigError
from ..scene import BODY_PARSERS, SETTINGS_PARSERS
from ..shapes import shape_from_dict
from .settings import ibm_settings_from_dict

_BODY_KEYS = {"type", "shape", "density", "position", "angle", "velocity", "angular_velocity", "motion", "prescribed",
              "name"}
_PRESCRIBED_KEYS = {"velocity", "amplitude", "frequency", "phase", "angular_velocity", "angular_amplitude",
                    "angular_frequency", "angular_phase"}


def parse_body(d: dict, where: str) -> Body:
    unknown = set(d) - _BODY_KEYS
    if unknown:
        raise ConfigError(f"{where} has unknown key(s) {sorted(unknown)}: allowed {sorted(_BODY_KEYS)}")
    for key in ("shape", "density", "position"):
        if key not in d:
            raise ConfigError(f"{where} needs '{key}'")
    kw = {k: v for k, v in d.items() if k not in ("type", "shape", "prescribed")}
    kw["shape"] = shape_from_dict(d["shape"])
    if "prescribed" in d:
        p = d["prescribed"]
        if not isinstance(p, dict) or set(p) - _PRESCRIBED_KEYS:
            raise ConfigError(f"{where}.prescribed = {p!r} is not allowed: a table with keys from {sorted(_PRESCRIBED_KEYS)}")
        kw["prescribed"] = PrescribedMotion(**p)
    try:
        return Body(**kw)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None


BODY_PARSERS.setdefault("body", parse_body)
SETTINGS_PARSERS["ibm"] = lambda d, where: ibm_settings_from_dict(d)
