"""Point probes: fluid values at fixed points (or a line of points) on a schedule, into timeseries.h5.

A probe is sampled on the device (one launch, bilinear in the MAC layout: u and v from their faces,
the ghost values of the boundary conditions included, p at t^{n+1} from the cell centres) and only
its few values are read back, when its schedule fires. Between a wall and the first face inside,
u and v are interpolated linearly towards the ghost value, which approximates the wall value to
second order. Each probe writes the group ``probes/<name>`` (``time``, ``iteration``, one
(samples, points) dataset per field, the points as an attribute).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import warp as wp

from rcfdem_warp.kernels import fluid as KF

from .errors import ConfigError, require, show
from .grid import GHOST
from .schedule import Schedule, schedule_from
from .tables import check_keys

__all__ = ["Probe", "ProbeSampler", "probe_from_dict", "FIELDS"]

FIELDS = ("u", "v", "p")


@dataclass(frozen=True, kw_only=True)
class Probe:
    """Values of ``fields`` at ``points`` every ``every``."""

    name: str
    points: tuple[tuple[float, float], ...]
    fields: tuple[str, ...] = FIELDS
    every: Schedule = field(default_factory=lambda: Schedule.every_iterations(10))

    def __post_init__(self):
        require(isinstance(self.name, str) and self.name.isidentifier(), "probe name", self.name,
                "a name of letters, digits and _ (it names the HDF5 group)")
        pts = np.asarray(self.points, dtype=float)
        require(pts.ndim == 2 and pts.shape[1] == 2 and len(pts) >= 1 and np.all(np.isfinite(pts)),
                f"probe '{self.name}' points", self.points, "a list of finite [x, y] pairs")
        object.__setattr__(self, "points", tuple((float(x), float(y)) for x, y in pts))
        require(len(self.fields) >= 1 and all(f in FIELDS for f in self.fields), f"probe '{self.name}' fields",
                self.fields, f"a non-empty list of {FIELDS}")
        object.__setattr__(self, "fields", tuple(self.fields))
        if not isinstance(self.every, Schedule):
            object.__setattr__(self, "every", schedule_from(self.every, f"probe '{self.name}' every"))


def probe_from_dict(d: dict, where: str) -> Probe:
    """A ``[[outputs.probes]]`` table: ``name``, ``point = [x, y]`` or ``line = {from = [x, y], to =
    [x, y], n = 20}``, optionally ``fields`` and ``every`` (a schedule table)."""
    check_keys(d, {"name", "point", "line", "fields", "every"}, where)
    if ("point" in d) == ("line" in d):
        raise ConfigError(f"{where} needs one of 'point' or 'line'")
    if "point" in d:
        points = [d["point"]]
    else:
        line = d["line"]
        check_keys(line, {"from", "to", "n"}, f"{where}.line")
        n = line.get("n", 2)
        require(isinstance(n, int) and not isinstance(n, bool) and n >= 2, f"{where}.line.n", n, "an integer >= 2")
        a, b = np.asarray(line["from"], float), np.asarray(line["to"], float)
        points = [a + (b - a) * s for s in np.linspace(0.0, 1.0, n)]
    kw = {k: d[k] for k in ("fields", "every") if k in d}
    if "fields" in kw:
        kw["fields"] = tuple(kw["fields"])
    return Probe(name=d.get("name", ""), points=tuple(tuple(p) for p in points), **kw)


def _lower(coords: np.ndarray, x: float) -> tuple[int, float]:
    """Index k of coords[k] <= x < coords[k + 1] (clamped) and the fraction between them."""
    k = int(np.clip(np.searchsorted(coords, x, side="right") - 1, 0, len(coords) - 2))
    return k, float((x - coords[k]) / (coords[k + 1] - coords[k]))


class ProbeSampler:
    """The device buffers of all probes of a scene; ``sample(fluid)`` returns {name: {field: values}}."""

    def __init__(self, probes: tuple[Probe, ...], grid, device):
        names = [p.name for p in probes]
        dup = {n for n in names if names.count(n) > 1}
        require(not dup, "probe name", sorted(dup), "unique names")
        self.probes = probes
        ax, ay = grid.ax, grid.ay
        xf, yf, xc, yc = ax.faces, ay.faces, ax.centres, ay.centres
        # centres with one ghost each side (mirrored across the boundary face), for the face-normal axis
        xg = np.concatenate([[2 * xf[0] - xc[0]], xc, [2 * xf[-1] - xc[-1]]])
        yg = np.concatenate([[2 * yf[0] - yc[0]], yc, [2 * yf[-1] - yc[-1]]])
        cells, weights, self.slices = [], [], {}
        for p in probes:
            start = len(cells)
            for x, y in p.points:
                if not (xf[0] <= x <= xf[-1] and yf[0] <= y <= yf[-1]):
                    raise ConfigError(f"probe '{p.name}' point = ({show(x)}, {show(y)}) is not allowed: outside the "
                                      f"domain [{xf[0]:g}, {xf[-1]:g}] x [{yf[0]:g}, {yf[-1]:g}]")
                iu, au = _lower(xf, x)
                ju, bu = _lower(yg, y)
                iv, av = _lower(xg, x)
                jv, bv = _lower(yf, y)
                ip, ap = _lower(xc, x) if len(xc) > 1 else (0, 0.0)
                jp, bp = _lower(yc, y) if len(yc) > 1 else (0, 0.0)
                ap, bp = min(max(ap, 0.0), 1.0), min(max(bp, 0.0), 1.0)  # constant beyond the last centre
                cells.append([iu + GHOST, ju + GHOST - 1, iv + GHOST - 1, jv + GHOST, ip, jp])
                weights.append([au, bu, av, bv, ap, bp])
            self.slices[p.name] = slice(start, len(cells))
        self.n = len(cells)
        self.cell = wp.array(np.asarray(cells, dtype=np.int32), dtype=wp.int32, device=device)
        self.weight = wp.array(np.asarray(weights, dtype=np.float64), dtype=wp.float64, device=device)
        self.out = wp.zeros((3, self.n), dtype=wp.float64, device=device)
        self.device = device

    def sample(self, fluid, names=None) -> dict:
        wp.launch(KF.probe_sample, dim=self.n,
                  inputs=[fluid.u, fluid.v, fluid.p, fluid.phi, fluid.div_b, fluid.gx, fluid.gy, fluid.clock,
                          wp.float64(fluid.rotational), self.cell, self.weight, self.out], device=self.device)
        values = self.out.numpy()
        out = {}
        for p in self.probes:
            if names is None or p.name in names:
                sl = self.slices[p.name]
                out[p.name] = {f: values[FIELDS.index(f), sl].copy() for f in p.fields}
        return out


