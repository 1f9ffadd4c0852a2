"""Explicit float32/float64 overloads of the project's generic kernels.

Warp compiles a module once per set of overloads: a generic kernel first launched with a new
dtype changes the module's hash and recompiles the whole module (seen: 11 recompiles of one module
in one test run, ~3 s each on the CI machine). Registering both overloads when the module is
imported makes each module compile exactly once.
"""

from typing import Any

import warp as wp

FLOAT_TYPES = (wp.float32, wp.float64)


def _concrete(t, dtype):
    if wp.types.is_array(t) and t.dtype is Any:
        return type(t)(dtype=dtype, ndim=t.ndim)
    return t


def register_float_overloads(namespace: dict) -> None:
    """Add float32 and float64 overloads for every generic kernel defined in ``namespace``."""
    for obj in list(namespace.values()):
        if isinstance(obj, wp.Kernel) and obj.is_generic and obj.module.name == namespace["__name__"]:
            for dtype in FLOAT_TYPES:
                wp.overload(obj, [_concrete(t, dtype) for t in obj.adj.arg_types.values()])
