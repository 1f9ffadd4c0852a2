"""Reference data (../shared/reference/VALIDATION.md): Ghia, Ghia & Shin (1982) cavity profiles."""

import numpy as np

GHIA_Y = np.array([0.9766, 0.9531, 0.8516, 0.7344, 0.6172, 0.5000, 0.4531, 0.2813, 0.1719, 0.1016, 0.0625])
GHIA_U = {
    100: [0.84123, 0.68717, 0.23151, 0.00332, -0.13641, -0.20581, -0.21090, -0.15662, -0.10150, -0.06434, -0.04192],
    400: [0.75837, 0.55892, 0.29093, 0.16256, 0.02135, -0.11477, -0.17119, -0.32726, -0.24299, -0.14612, -0.09266],
    1000: [0.65928, 0.46604, 0.33304, 0.18719, 0.05702, -0.06080, -0.10648, -0.27805, -0.38289, -0.29730, -0.20196],
}
GHIA_X = np.array([0.9688, 0.9531, 0.9063, 0.8594, 0.8047, 0.5000, 0.2344, 0.1563, 0.0938, 0.0625])
GHIA_V = {
    100: [-0.05906, -0.08864, -0.16914, -0.22445, -0.24533, 0.05454, 0.17527, 0.16077, 0.12317, 0.09233],
    # Re 400 at x = 0.9063 is marked suspect in VALIDATION.md: excluded (NaN)
    400: [-0.12146, -0.19254, np.nan, -0.44993, -0.38598, 0.05186, 0.30174, 0.28124, 0.22965, 0.18360],
    1000: [-0.21388, -0.33714, -0.51550, -0.42665, -0.31966, 0.02526, 0.32235, 0.37095, 0.32627, 0.27485],
}

# XLB (lattice Boltzmann on Warp, fp32) on a 2-core machine like CI's (developers' guide)
XLB_PEER = {100: {"n": 128, "u_error": 0.016, "wall_time": 20.6}, 1000: {"n": 128, "u_error": 0.069, "wall_time": 127.0}}


def cubic_interp(xk: np.ndarray, yk: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Local 4-point Lagrange interpolation (third order) of samples (xk increasing) at points x."""
    xk, yk = np.asarray(xk, float), np.asarray(yk, float)
    out = np.empty(len(x))
    for m, xv in enumerate(np.atleast_1d(x)):
        k = int(np.clip(np.searchsorted(xk, xv) - 2, 0, len(xk) - 4))
        xs, ys = xk[k:k + 4], yk[k:k + 4]
        val = 0.0
        for a in range(4):
            w = 1.0
            for b in range(4):
                if a != b:
                    w *= (xv - xs[b]) / (xs[a] - xs[b])
            val += w * ys[a]
        out[m] = val
    return out
