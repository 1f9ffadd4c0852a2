"""Checkpoints: everything the next step reads, so that a resumed run continues bit for bit.

The stepper's state is collected generically, by attribute path: every Warp array, writable numpy
array and plain scalar reachable from the stepper through the attributes of rcfdem_warp objects
(and the lists, tuples and dicts they hold). That covers the fields, the solvers' warm starts, the
body states, the DEM's contact histories and pair lists, the coupling's relaxation history and the
last good state, without a list to keep up to date by hand. Settings (frozen dataclasses), Warp
structs and objects of other packages (devices, graphs, kernels) are not state: they come from the
scene. Restoring copies into the arrays of a freshly built stepper of the same scene, so kernels and
captured graphs keep their pointers, and sets the scalars back.

The file (HDF5, written atomically) also holds the Simulation's clock and schedules and the scene;
a checkpoint of another scene or another format version is refused.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import warp as wp

from ..errors import ConfigError
from .atomic import atomic_path

FORMAT_VERSION = 1
SCALARS = (bool, int, float, str, type(None), np.generic)


def _is_state_object(o) -> bool:
    mod = type(o).__module__ or ""
    if not (mod.startswith("rcfdem_warp") and hasattr(o, "__dict__")):
        return False
    if hasattr(o, "_ctype") or hasattr(type(o), "ctype"):  # a Warp struct instance: kernel parameters
        return False
    return not (dataclasses.is_dataclass(o) and o.__dataclass_params__.frozen)


def collect(root, prefix: str = "stepper") -> tuple[dict, dict]:
    """(arrays, scalars): path -> Warp/numpy array, and path -> (container, key, value) for scalars.
    The traversal order is fixed by construction, so two steppers of one scene give the same paths."""
    arrays: dict = {}
    scalars: dict = {}
    seen: set[int] = set()

    def visit(path, o, parent, key):
        if isinstance(o, wp.array):
            if id(o) not in seen and o.size > 0 and o.ptr is not None:
                seen.add(id(o))
                arrays[path] = o
            return
        if isinstance(o, np.ndarray):
            if id(o) not in seen and o.flags.writeable and o.dtype.fields is None and o.dtype != object:
                seen.add(id(o))
                arrays[path] = o
            return
        if isinstance(o, SCALARS):
            if parent is not None and not isinstance(parent, tuple):
                scalars[path] = (parent, key, o)
            return
        if id(o) in seen:
            return
        seen.add(id(o))
        if isinstance(o, dict):
            for k, v in list(o.items()):
                if isinstance(k, (str, int)):
                    visit(f"{path}[{k!r}]", v, o, k)
        elif isinstance(o, (list, tuple)):
            for i, v in enumerate(o):
                visit(f"{path}[{i}]", v, o, i)
        elif _is_state_object(o):
            for k, v in list(vars(o).items()):
                visit(f"{path}.{k}", v, o, k)

    visit(prefix, root, None, None)
    return arrays, scalars


def _host(a) -> np.ndarray:
    return a.numpy().copy() if isinstance(a, wp.array) else np.array(a, copy=True)


def _plain(v):
    return v.item() if isinstance(v, np.generic) else v


def write(path: str, stepper, info: dict) -> None:
    """Write the stepper's state and ``info`` (JSON-able: clock, schedules, scene, output counters)."""
    import h5py

    arrays, scalars = collect(stepper)
    wp.synchronize()
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["info"] = json.dumps(info)
            f.attrs["scalars"] = json.dumps({p: _plain(v) for p, (_, _, v) in scalars.items()})
            g = f.create_group("arrays")
            for p, a in arrays.items():
                data = _host(a)  # lzf: fast, and the many scratch and zero arrays shrink to little
                g.create_dataset(p, data=data, compression="lzf" if data.size >= 4096 else None)


def read_info(path: str) -> dict:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            version = int(f.attrs.get("format_version", -1))
            if version != FORMAT_VERSION:
                raise ConfigError(f"checkpoint {path!r} has format version {version}: this rcfdem_warp reads "
                                  f"version {FORMAT_VERSION}")
            return json.loads(f.attrs["info"])
    except OSError as exc:
        raise ConfigError(f"checkpoint {path!r} cannot be read: {exc}") from None


def restore(path: str, stepper) -> None:
    """Copy a checkpoint's arrays and scalars into ``stepper`` (built from the same scene)."""
    import h5py

    arrays, scalars = collect(stepper)
    with h5py.File(path, "r") as f:
        saved_scalars = json.loads(f.attrs["scalars"])
        g = f["arrays"]
        # Arrays a stepper allocates on first use (output scratch, captured graphs' buffers) are absent
        # from a fresh stepper; they are written before they are read, so they need no restoring.
        for p in g:
            if p not in arrays:
                continue
            data, target = g[p][()], arrays[p]
            if tuple(data.shape) != tuple(_host(target).shape):
                raise ConfigError(f"checkpoint {path!r}: {p} has shape {data.shape}, this scene's stepper "
                                  f"{_host(target).shape}: it was written for another scene")
            if isinstance(target, wp.array):
                target.assign(data)
            else:
                target[...] = data
    for p, value in saved_scalars.items():
        if p not in scalars:
            continue
        parent, key, current = scalars[p]
        if isinstance(current, np.generic):
            value = type(current)(value)
        if isinstance(parent, dict) or isinstance(parent, list):
            parent[key] = value
        else:
            setattr(parent, key, value)
    wp.synchronize()
