"""Placing many bodies, without overlaps and reproducibly (a seed):

* ``random_bodies``: random sequential addition of disks and squares into a region, to a number of
  bodies or a solid fraction;
* ``jittered_lattice_disks``: equal disks on a square lattice, each moved at random within its
  lattice cell: homogeneous at scales above the spacing (no Poisson clusters), random below it.

Each body is tried at uniformly random positions (and, for squares, angles) until its bounding
circle keeps ``gap`` from every placed body and from the region's sides; a uniform grid of cells
of the largest bounding diameter makes each try O(1). Random sequential addition jams near a solid
fraction of ~0.55 for equal disks (the bounding circles of squares jam earlier); asked for more, it
stops with a clear error that says how many bodies and what fraction it managed.
"""

from __future__ import annotations

import math

import numpy as np

from .bodies import Body
from .errors import ConfigError, require
from .shapes import Disk, square

__all__ = ["random_bodies", "jittered_lattice_disks", "SHAPES"]

SHAPES = ("disk", "square")


def _size_table(sizes, name: str) -> tuple[np.ndarray, np.ndarray]:
    """sizes: one size, or [[size, number fraction], ...] -> (sizes, cumulative probabilities)."""
    if isinstance(sizes, (int, float)):
        sizes = [[float(sizes), 1.0]]
    a = np.asarray(sizes, dtype=float)
    require(a.ndim == 2 and a.shape[1] == 2 and len(a) >= 1 and np.all(a > 0) and np.all(np.isfinite(a)), name, sizes,
            "a positive size or a list of [size, number fraction] pairs")
    return a[:, 0], np.cumsum(a[:, 1] / a[:, 1].sum())


def random_bodies(region, sizes, n_bodies: int | None = None, solid_fraction: float | None = None,
                  shape: str = "disk", square_fraction: float | None = None, density: float = 2600.0,
                  gap: float = 0.0, seed: int = 0, max_tries: int = 2000) -> list[Body]:
    """Bodies in ``region`` = ((x0, y0), (x1, y1)), of ``sizes`` (disk diameter or square side; one
    value or [[size, number fraction], ...]), either ``n_bodies`` of them or as many as make
    ``solid_fraction`` of the region's area. ``shape``: "disk", "square", or "mixed" with
    ``square_fraction`` of squares. ``gap``: least distance between bounding circles and from the
    region's sides. Larger bodies are placed first (they jam first)."""
    (x0, y0), (x1, y1) = region
    require(x1 > x0 and y1 > y0, "region", region, "((x0, y0), (x1, y1)) with x1 > x0 and y1 > y0")
    require(shape in SHAPES + ("mixed",), "shape", shape, f"one of {SHAPES + ('mixed',)}")
    require((n_bodies is None) != (solid_fraction is None), "n_bodies / solid_fraction", (n_bodies, solid_fraction),
            "exactly one of them")
    if n_bodies is not None:
        require(isinstance(n_bodies, int) and n_bodies >= 1, "n_bodies", n_bodies, "a positive integer")
    if solid_fraction is not None:
        require(0 < solid_fraction < 1, "solid_fraction", solid_fraction, "a fraction in (0, 1)")
    fs = 1.0 if shape == "square" else (0.0 if shape == "disk" else square_fraction)
    require(fs is not None and 0 <= fs <= 1, "square_fraction", square_fraction, "a fraction in [0, 1] with shape = 'mixed'")
    require(gap >= 0, "gap", gap, ">= 0")
    rng = np.random.default_rng(seed)
    size_values, cumulative = _size_table(sizes, "sizes")
    area_region = (x1 - x0) * (y1 - y0)

    def draw():
        s = float(size_values[min(np.searchsorted(cumulative, rng.random()), len(size_values) - 1)])
        is_square = rng.random() < fs
        return s, is_square, (s * s if is_square else math.pi * s * s / 4)

    # the list of bodies to place: n_bodies, or enough to reach the solid fraction
    wanted = []
    if n_bodies is not None:
        wanted = [draw() for _ in range(n_bodies)]
    else:
        area = 0.0
        while area < solid_fraction * area_region:
            wanted.append(draw())
            area += wanted[-1][2]
    wanted.sort(key=lambda w: -w[0])
    radii = [(s / math.sqrt(2) if sq else s / 2) for s, sq, _ in wanted]
    cell = 2 * max(radii) + gap
    grid: dict[tuple[int, int], list[int]] = {}
    placed_x, placed_r, bodies = [], [], []
    for k, ((s, sq, _), r) in enumerate(zip(wanted, radii)):
        lo_x, hi_x, lo_y, hi_y = x0 + r + gap, x1 - r - gap, y0 + r + gap, y1 - r - gap
        if lo_x > hi_x or lo_y > hi_y:
            raise ConfigError(f"sizes = {sizes!r} is not allowed: a body of size {s:g} does not fit the region {region}")
        for _ in range(max_tries):
            p = np.array([rng.uniform(lo_x, hi_x), rng.uniform(lo_y, hi_y)])
            ci, cj = int((p[0] - x0) / cell), int((p[1] - y0) / cell)
            near = [q for i in range(ci - 1, ci + 2) for j in range(cj - 1, cj + 2) for q in grid.get((i, j), ())]
            if all(np.hypot(*(p - placed_x[q])) >= r + placed_r[q] + gap for q in near):
                break
        else:
            done = sum(w[2] for w in wanted[:k])
            asked = f"{n_bodies} bodies" if n_bodies is not None else f"solid fraction {solid_fraction:g}"
            raise ConfigError(f"random_bodies could not place the {asked}: it placed {k} of {len(wanted)} (solid "
                              f"fraction {done / area_region:.3f}) before {max_tries} tries failed; random "
                              "sequential addition jams near 0.55 (bounding circles): ask for less, or a larger region")
        grid.setdefault((ci, cj), []).append(len(placed_x))
        placed_x.append(p)
        placed_r.append(r)
        shp = square(s) if sq else Disk(s / 2)
        angle = float(rng.uniform(0, math.pi / 2)) if sq else 0.0
        bodies.append(Body(shape=shp, density=float(density), position=(float(p[0]), float(p[1])), angle=angle,
                           name=f"{'square' if sq else 'disk'}{k}"))
    return bodies


def jittered_lattice_disks(region, diameter: float, solid_fraction: float, density: float = 2600.0, jitter: float = 0.5,
                           gap: float = 0.0, seed: int = 0) -> list[Body]:
    """m x m disks of ``diameter`` on the square lattice of ``region`` whose m^2 disks come nearest to
    ``solid_fraction`` (the fraction made is sum of areas / region area; read it from the bodies). Each
    disk moves from its site by up to ``jitter`` (0..1) of the free play in x and y, independently, so
    that neighbours keep ``gap`` and the lattice's periodic images keep it too."""
    (x0, y0), (x1, y1) = region
    require(x1 > x0 and y1 > y0, "region", region, "((x0, y0), (x1, y1)) with x1 > x0 and y1 > y0")
    require(diameter > 0, "diameter", diameter, "> 0")
    require(0 < solid_fraction < math.pi / 4, "solid_fraction", solid_fraction, "a fraction in (0, pi/4) (a square lattice)")
    require(0 <= jitter <= 1, "jitter", jitter, "a fraction of the free play in [0, 1]")
    require(gap >= 0, "gap", gap, ">= 0")
    area = math.pi * diameter * diameter / 4
    m = max(1, round(math.sqrt(solid_fraction * (x1 - x0) * (y1 - y0) / area)))
    ax, ay = (x1 - x0) / m, (y1 - y0) / m
    play = 0.5 * (min(ax, ay) - diameter - gap)
    if play < 0:
        raise ConfigError(f"solid_fraction = {solid_fraction!r} is not allowed: {m} x {m} disks of {diameter:g} with gap "
                          f"{gap:g} do not fit a square lattice in {region}")
    rng = np.random.default_rng(seed)
    shift = rng.uniform(-1.0, 1.0, size=(m * m, 2)) * jitter * play
    return [Body(shape=Disk(diameter / 2), density=float(density), name=f"disk{k}",
                 position=(float(x0 + ((k % m) + 0.5) * ax + shift[k, 0]), float(y0 + ((k // m) + 0.5) * ay + shift[k, 1])))
            for k in range(m * m)]
