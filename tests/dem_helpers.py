"""Small helpers shared by the DEM tests (not a test module)."""

from __future__ import annotations

import numpy as np
import warp as wp

wp.config.quiet = True


def zero_crossings(t: np.ndarray, g: np.ndarray) -> list[float]:
    """Times where the sampled g(t) changes sign, by linear interpolation (O(dt^2) accurate)."""
    out = []
    for k in range(1, len(g)):
        if (g[k - 1] > 0) != (g[k] > 0):
            out.append(t[k - 1] + (t[k] - t[k - 1]) * g[k - 1] / (g[k - 1] - g[k]))
    return out


def rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])
