"""Shared by the tests: TOML scene texts (a closed box of water, a dry DEM box, bodies) and a reader
of a run's time series."""

import h5py


def series(path) -> dict:
    """Every dataset of a timeseries.h5 by path, without the wall time (the one column that depends on
    the machine's speed and load)."""
    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda k, d: out.__setitem__(k, d[()]) if isinstance(d, h5py.Dataset) else None)
    out.pop("wall_time", None)
    return out


BOX = """name = "box"
gravity = [0.0, -9.81]
[grid.x]
lo = 0.0
hi = 0.02
cells = 32
[grid.y]
lo = 0.0
hi = 0.04
cells = 64
[fluid]
density = 1000.0
viscosity = 0.01
[time]
end_time = 0.01
[boundaries.left]
kind = "wall"
[boundaries.right]
kind = "wall"
[boundaries.bottom]
kind = "wall"
[boundaries.top]
kind = "wall"
"""

DRY = """gravity = [0.0, -9.81]
[time]
end_time = 0.01
[dem]
box = [[0.0, 0.0], [1.0, 1.0]]
[dem.contact]
kn = 1e6
"""


def disk(x=0.01, y=0.02, r=0.002, density="1250.0", motion="free", extra=""):
    return (f'[[bodies]]\ntype = "disk"\nradius = {r}\ndensity = {density}\nposition = [{x}, {y}]\n'
            f'motion = "{motion}"\n{extra}\n')


def polygon(vertices):
    return (f'[[bodies]]\ntype = "polygon"\nvertices = {vertices}\ndensity = 1250.0\nposition = [0.01, 0.02]\n'
            'motion = "free"\n')
