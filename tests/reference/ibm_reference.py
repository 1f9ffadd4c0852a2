"""Slow, obvious NumPy versions of the IBM delta kernels, interpolation and spreading (tests only)."""

from __future__ import annotations

import math

import numpy as np

HALF_WIDTH = {"hat2": 1.0, "roma3": 1.5, "peskin4": 2.0}


def phi(kind: str, r: float) -> float:
    a = abs(r)
    if kind == "hat2":
        return max(1.0 - a, 0.0)
    if kind == "roma3":
        if a <= 0.5:
            return (1.0 + math.sqrt(1.0 - 3.0 * a * a)) / 3.0
        if a <= 1.5:
            return (5.0 - 3.0 * a - math.sqrt(max(1.0 - 3.0 * (1.0 - a) ** 2, 0.0))) / 6.0
        return 0.0
    if kind == "peskin4":
        if a <= 1.0:
            return (3.0 - 2.0 * a + math.sqrt(1.0 + 4.0 * a - 4.0 * a * a)) / 8.0
        if a <= 2.0:
            return (5.0 - 2.0 * a - math.sqrt(max(-7.0 + 12.0 * a - 4.0 * a * a, 0.0))) / 8.0
        return 0.0
    raise ValueError(kind)


def interpolate(field: np.ndarray, xs: np.ndarray, ys: np.ndarray, h: float, kind: str, X) -> float:
    """sum over all grid nodes (xs[i], ys[j]) of field * phi((x - X)/h) phi((y - Y)/h)."""
    total = 0.0
    for i, x in enumerate(xs):
        px = phi(kind, (x - X[0]) / h)
        if px == 0.0:
            continue
        for j, y in enumerate(ys):
            py = phi(kind, (y - X[1]) / h)
            total += field[i, j] * px * py
    return total


def spread(shape, xs: np.ndarray, ys: np.ndarray, h: float, kind: str, X, value: float) -> np.ndarray:
    """The grid field value * phi phi / h^2 of one marker carrying ``value`` (already times its volume)."""
    out = np.zeros(shape)
    for i, x in enumerate(xs):
        px = phi(kind, (x - X[0]) / h)
        if px == 0.0:
            continue
        for j, y in enumerate(ys):
            out[i, j] = value * px * phi(kind, (y - X[1]) / h) / (h * h)
    return out
