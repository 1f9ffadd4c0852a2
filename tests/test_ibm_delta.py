"""IBM delta kernels: values against the formulas, discrete moment conditions, exact interpolation
of linear fields on the staggered (stretched) grid, spreading against a NumPy reference, and the
adjointness of spreading and interpolation."""


import numpy as np
import pytest
import warp as wp

from rcfdem_warp.grid import GHOST, Grid, GridSpec, StretchedAxis
from rcfdem_warp.ibm.lattice import uniform_region
from rcfdem_warp.ibm.settings import DELTA_CODE, DeltaKernel
from rcfdem_warp.kernels import ibm_delta as KD

from reference import ibm_reference as ref

wp.config.quiet = True
KINDS = ["roma3", "peskin4", "hat2"]
DEV = "cpu"


def _phi_device(kind: str, r: np.ndarray) -> np.ndarray:
    rr = wp.array(r, dtype=wp.float64, device=DEV)
    out = wp.zeros(len(r), dtype=wp.float64, device=DEV)
    wp.launch(KD.delta_values, dim=len(r), inputs=[DELTA_CODE[DeltaKernel(kind)], rr, out], device=DEV)
    return out.numpy()


@pytest.mark.parametrize("kind", KINDS)
def test_delta_values_match_formulas(kind):
    r = np.random.default_rng(1).uniform(-2.6, 2.6, 2000)
    r[:6] = [0.0, 0.5, -1.0, 1.5, 2.0, -2.0]  # branch points
    expected = np.array([ref.phi(kind, x) for x in r])
    # the same float64 formula evaluated twice: agreement to a few ulps of O(1) values
    np.testing.assert_allclose(_phi_device(kind, r), expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("kind", KINDS)
def test_moment_conditions(kind):
    """sum_i phi(s - i) = 1 and sum_i (s - i) phi(s - i) = 0 for every shift s; sum phi^2 is 1/2 (roma3)
    and 3/8 (peskin4)."""
    s = np.random.default_rng(2).uniform(0.0, 1.0, 257)
    nodes = np.arange(-4, 6)
    r = (s[:, None] - nodes[None, :]).ravel()
    p = _phi_device(kind, r).reshape(len(s), len(nodes))
    d = s[:, None] - nodes[None, :]
    # exact identities of the kernels; sums of ~4 O(1) float64 terms: 1e-14 covers the rounding
    np.testing.assert_allclose(p.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose((d * p).sum(axis=1), 0.0, rtol=0, atol=1e-14)
    if kind in ("roma3", "peskin4"):
        np.testing.assert_allclose((p * p).sum(axis=1), {"roma3": 0.5, "peskin4": 0.375}[kind], rtol=0, atol=1e-14)
    # compact support: phi vanishes beyond the half width
    w = ref.HALF_WIDTH[kind]
    assert np.all(p[np.abs(d) >= w] == 0.0)


def _stretched_grid():
    # uniform core [1, 3] x [1, 2] of h = 1/16 inside a stretched 4 x 3 box
    h = 1.0 / 16
    spec = GridSpec(x=StretchedAxis(lo=0.0, hi=4.0, core_lo=1.0, core_hi=3.0, h=h, max_ratio=1.1),
                    y=StretchedAxis(lo=0.0, hi=3.0, core_lo=1.0, core_hi=2.0, h=h, max_ratio=1.1))
    return Grid(spec)


def _component_coords(g: Grid):
    """Ghosted coordinates of the u nodes (faces x centres) and the v nodes (centres x faces)."""
    return ((g.ax.ghosted_faces(GHOST), g.ay.ghosted_centres(GHOST)),
            (g.ax.ghosted_centres(GHOST), g.ay.ghosted_faces(GHOST)))


def _markers(n, lo, hi, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(lo[0], hi[0], n), rng.uniform(lo[1], hi[1], n)])


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("dtype", [wp.float64, wp.float32])
def test_interpolation_exact_for_linear_fields(kind, dtype):
    g = _stretched_grid()
    reg = uniform_region(g)
    (xu, yu), (xv, yv) = _component_coords(g)
    a, b, c = 0.3, -1.7, 2.4
    U = a + b * xu[:, None] + c * yu[None, :]
    V = -a + c * xv[:, None] - b * yv[None, :]
    u = wp.array(U, dtype=dtype, device=DEV)
    v = wp.array(V, dtype=dtype, device=DEV)
    X = _markers(300, (1.2, 1.2), (2.8, 1.8), 3)
    out = wp.zeros(len(X), dtype=wp.vec2d, device=DEV)
    flags = wp.zeros(2, dtype=wp.int32, device=DEV)
    wp.launch(KD.interpolate_velocity, dim=len(X),
              inputs=[DELTA_CODE[DeltaKernel(kind)], reg.lat_u.to_device(), reg.lat_v.to_device(), u, v,
                      wp.array(X, dtype=wp.vec2d, device=DEV), out, flags], device=DEV)
    got = out.numpy()
    assert flags.numpy()[0] == 0
    # moment conditions make linear interpolation exact: float64 to rounding of O(5) values;
    # float32 fields carry a relative rounding of 6e-8 on values up to ~8 (|U| <= 0.3 + 1.7*4 + 2.4*3)
    tol = 1e-12 if dtype == wp.float64 else 8 * 6e-8 * 4
    np.testing.assert_allclose(got[:, 0], a + b * X[:, 0] + c * X[:, 1], rtol=0, atol=tol)
    np.testing.assert_allclose(got[:, 1], -a + c * X[:, 0] - b * X[:, 1], rtol=0, atol=tol)


@pytest.mark.parametrize("kind", KINDS)
def test_interpolation_and_spreading_match_reference(kind):
    g = _stretched_grid()
    reg = uniform_region(g)
    h = reg.h
    (xu, yu), (xv, yv) = _component_coords(g)
    rng = np.random.default_rng(4)
    U = rng.standard_normal((len(xu), len(yu)))
    V = rng.standard_normal((len(xv), len(yv)))
    X = _markers(12, (1.3, 1.3), (2.7, 1.7), 5)
    F = rng.standard_normal((len(X), 2))
    w = rng.uniform(0.5, 1.5, len(X)) * h * h
    code = DELTA_CODE[DeltaKernel(kind)]
    lat_u, lat_v = reg.lat_u.to_device(), reg.lat_v.to_device()
    pos = wp.array(X, dtype=wp.vec2d, device=DEV)
    out = wp.zeros(len(X), dtype=wp.vec2d, device=DEV)
    flags = wp.zeros(2, dtype=wp.int32, device=DEV)
    wp.launch(KD.interpolate_velocity, dim=len(X), inputs=[code, lat_u, lat_v, wp.array(U, dtype=wp.float64),
                                                           wp.array(V, dtype=wp.float64), pos, out, flags], device=DEV)
    got = out.numpy()
    for k in range(len(X)):
        # same sums in a different order: 1e-13 for ~16 products of O(1) terms
        assert got[k, 0] == pytest.approx(ref.interpolate(U, xu, yu, h, kind, X[k]), abs=1e-13)
        assert got[k, 1] == pytest.approx(ref.interpolate(V, xv, yv, h, kind, X[k]), abs=1e-13)
    fu = wp.zeros(U.shape, dtype=wp.float64, device=DEV)
    fv = wp.zeros(V.shape, dtype=wp.float64, device=DEV)
    wp.launch(KD.spread_vector, dim=len(X), inputs=[code, lat_u, lat_v, wp.array(w, dtype=wp.float64), wp.float64(1.0 / (h * h)),
                                                    pos, wp.array(F, dtype=wp.vec2d), fu, fv, flags], device=DEV)
    eu = sum(ref.spread(U.shape, xu, yu, h, kind, X[k], F[k, 0] * w[k]) for k in range(len(X)))
    ev = sum(ref.spread(V.shape, xv, yv, h, kind, X[k], F[k, 1] * w[k]) for k in range(len(X)))
    # values ~ F w / h^2 = O(1): atomic sums in another order, 1e-12
    np.testing.assert_allclose(fu.numpy(), eu, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fv.numpy(), ev, rtol=0, atol=1e-12)
    assert flags.numpy()[0] == 0


@pytest.mark.parametrize("kind", KINDS)
def test_spreading_is_adjoint_of_interpolation(kind):
    """sum_k (I u)_k . F_k dV_k == sum_x u . (D F) h^2 for random u, F, dV (exact algebra)."""
    g = _stretched_grid()
    reg = uniform_region(g)
    h = reg.h
    rng = np.random.default_rng(6)
    U = rng.standard_normal(g.shape_u)
    V = rng.standard_normal(g.shape_v)
    X = _markers(200, (1.2, 1.2), (2.8, 1.8), 7)
    F = rng.standard_normal((len(X), 2))
    w = rng.uniform(0.2, 1.0, len(X)) * h * h
    code = DELTA_CODE[DeltaKernel(kind)]
    lat_u, lat_v = reg.lat_u.to_device(), reg.lat_v.to_device()
    pos = wp.array(X, dtype=wp.vec2d, device=DEV)
    out = wp.zeros(len(X), dtype=wp.vec2d, device=DEV)
    flags = wp.zeros(2, dtype=wp.int32, device=DEV)
    wp.launch(KD.interpolate_velocity, dim=len(X), inputs=[code, lat_u, lat_v, wp.array(U, dtype=wp.float64),
                                                           wp.array(V, dtype=wp.float64), pos, out, flags], device=DEV)
    fu = wp.zeros(g.shape_u, dtype=wp.float64, device=DEV)
    fv = wp.zeros(g.shape_v, dtype=wp.float64, device=DEV)
    wp.launch(KD.spread_vector, dim=len(X), inputs=[code, lat_u, lat_v, wp.array(w, dtype=wp.float64), wp.float64(1.0 / (h * h)),
                                                    pos, wp.array(F, dtype=wp.vec2d), fu, fv, flags], device=DEV)
    lhs = float(np.sum(out.numpy() * F * w[:, None]))
    rhs = float((np.sum(U * fu.numpy()) + np.sum(V * fv.numpy())) * h * h)
    scale = float(np.sum(np.abs(F) * w[:, None]))
    # both sides are the same double sum in another order: relative 1e-13 of the sum of |terms|
    assert abs(lhs - rhs) <= 1e-13 * scale
    assert flags.numpy()[0] == 0


def test_stencil_outside_the_uniform_core_is_flagged_and_skipped():
    g = _stretched_grid()
    reg = uniform_region(g)
    u = wp.ones(g.shape_u, dtype=wp.float64, device=DEV)
    v = wp.ones(g.shape_v, dtype=wp.float64, device=DEV)
    X = np.array([[2.0, 1.5], [1.02, 1.5], [2.0, 1.98]])  # inside; too close to the core's x end; to its y end
    out = wp.zeros(3, dtype=wp.vec2d, device=DEV)
    flags = wp.zeros(2, dtype=wp.int32, device=DEV)
    wp.launch(KD.interpolate_velocity, dim=3, inputs=[DELTA_CODE[DeltaKernel.ROMA3], reg.lat_u.to_device(),
                                                      reg.lat_v.to_device(), u, v, wp.array(X, dtype=wp.vec2d), out,
                                                      flags], device=DEV)
    got = out.numpy()
    np.testing.assert_allclose(got[0], [1.0, 1.0], atol=1e-14)
    assert np.all(got[1:] == 0.0)
    assert flags.numpy()[0] == 4  # two markers, both components each
    fits = reg.fits(X, 1.5)
    assert fits.tolist() == [True, False, False]
