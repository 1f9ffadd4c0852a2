"""Explicit float32/float64 overloads of the project's generic kernels.

Warp compiles a module once per set of overloads: a generic kernel first launched with a new
dtype changes the module's hash and recompiles the whole module (seen: 11 recompiles of one module
in one test run, ~3 s each on the CI machine). Registering both overloads when the module is
imported makes each module compile exactly once.
"""

from typing import Any

import warp as wp

FLOAT_TYPES = (wp.float32, wp.float64)


def _concrete(t, dtype, struct_types):
    if wp.types.is_array(t) and t.dtype is Any:
        return type(t)(dtype=dtype, ndim=t.ndim)
    if t is Any:  # a struct argument in the kernels' precision (e.g. kernels/linalg.py STENCIL_TYPES)
        if struct_types is None:
            raise TypeError("a generic non-array kernel argument needs struct_types")
        return struct_types[dtype]
    return t


def register_float_overloads(namespace: dict, struct_types: dict | None = None) -> None:
    """Add float32 and float64 overloads for every generic kernel defined in ``namespace``; a bare ``Any``
    argument becomes ``struct_types[dtype]``."""
    for obj in list(namespace.values()):
        if isinstance(obj, wp.Kernel) and obj.is_generic and obj.module.name == namespace["__name__"]:
            for dtype in FLOAT_TYPES:
                wp.overload(obj, [_concrete(t, dtype, struct_types) for t in obj.adj.arg_types.values()])
