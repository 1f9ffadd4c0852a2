"""The fast sine and cosine transforms of uniform axes: each axis kind's family found from its operator, and the
FFT's products equal to the dense basis's."""

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.grid import AxisGeometry
from rcfdem_warp.stencil import cell_axis, face_axis
from rcfdem_warp.trig_transform import AxisTransform, family_basis, fft_cells, radix_plan, trig_family


def _axes(n: int):
    ax = AxisGeometry(np.linspace(0.0, 1.3, n + 1))
    return {"cell neumann-neumann": cell_axis(ax, "neumann", "neumann"),
            "cell dirichlet-dirichlet": cell_axis(ax, "dirichlet", "dirichlet"),
            "cell neumann-dirichlet": cell_axis(ax, "neumann", "dirichlet"),
            "cell dirichlet-neumann": cell_axis(ax, "dirichlet", "neumann"),
            "face": face_axis(ax)}


def test_radix_plan():
    assert radix_plan(256) == [8, 8, 4]
    assert radix_plan(960) == [8, 3, 5, 8]  # the 480² box: 2 x 480; powers of two at the ends
    assert radix_plan(14) == [2, 7]
    assert radix_plan(22) is None  # a factor 11: the dense basis


# cell counts whose transform lengths use every radix at each end: 8 (P 16: 8 2), 16 (32: 8 4), 6 (12: 4 3),
# 15 (30: 2 3 5), 7 (14: 2 7), 10 (20: 4 5), 24 (48: 8 3 2, an odd radix between the ends), 256 (512: 8 8 8),
# 4 (8: one stage, separated by trig_post) and a face axis of 7 cells (6 unknowns, P 14); 5 and 4 lines across
# (two real lines per complex FFT: an odd count leaves one alone)
@pytest.mark.parametrize("m", [5, 4])
@pytest.mark.parametrize("n", [8, 16, 6, 15, 7, 10, 24, 256, 4])
@pytest.mark.parametrize("kind", ["cell neumann-neumann", "cell dirichlet-dirichlet", "cell neumann-dirichlet",
                                  "cell dirichlet-neumann", "face"])
def test_transform_is_the_dense_basis(n, kind, m):
    st = _axes(n)[kind]
    fam = trig_family(st)
    assert fam is not None
    lam, d = family_basis(st, fam)
    s = fam.vectors(st.n) * d
    a, w = st.matrix(), np.diag(st.w)
    scale = np.abs(a).max()
    # float64 trigonometric vectors: orthonormal and eigenvectors to round-off (~1e-15 of the operator's size)
    np.testing.assert_allclose(s.T @ w @ s, np.eye(st.n), atol=1e-13)
    np.testing.assert_allclose(a @ s, w @ s @ np.diag(lam), atol=1e-12 * scale)
    rng = np.random.default_rng(n)
    for axis in (0, 1):
        tr = AxisTransform(fam, d, axis, m, "cpu")
        x = rng.standard_normal((st.n, m) if axis == 0 else (m, st.n))
        xw, out = wp.array(x, dtype=wp.float64), wp.zeros(x.shape, dtype=wp.float64)
        tr.forward(xw, out)
        # an FFT of <= 30 points in float64: ~1e-15 per term; a wrong phase, offset or normalisation is O(1)
        np.testing.assert_allclose(out.numpy(), s.T @ x if axis == 0 else x @ s, atol=1e-13)
        tr.back(xw, out)
        np.testing.assert_allclose(out.numpy(), s @ x if axis == 0 else x @ s.T, atol=1e-13)


def test_axes_without_a_family():
    stretched = AxisGeometry(np.cumsum(np.r_[0.0, 0.1 * 1.15 ** np.arange(12)]))
    assert trig_family(cell_axis(stretched, "neumann", "neumann")) is None
    uniform = AxisGeometry(np.linspace(0.0, 1.0, 9))
    assert trig_family(cell_axis(uniform, "dirichlet", "dirichlet", quadratic_walls=True)) is None  # extents 3/4 at walls
    ring = AxisGeometry(np.linspace(0.0, 1.0, 9), periodic=True)
    assert trig_family(cell_axis(ring, "periodic", "periodic")) is None
    eleven = AxisGeometry(np.linspace(0.0, 1.0, 12))  # 11 cells: P = 22 has the factor 11
    assert trig_family(cell_axis(eleven, "neumann", "neumann")) is None
    assert trig_family(face_axis(AxisGeometry(np.linspace(0.0, 1.0, 12)))) is None  # 10 faces, L = 11


def test_fft_cells_rounds_up_to_the_radices():
    assert [fft_cells(n) for n in (480, 481, 2719, 127)] == [480, 486, 2744, 128]  # 486 = 2 3^5, 2744 = 2^3 7^3
    for n in (481, 2719, 1001):
        m = fft_cells(n)
        assert m >= n and radix_plan(2 * m) is not None and all(radix_plan(2 * k) is None for k in range(n, m))
    ax = AxisGeometry(np.linspace(0.0, 1.0, fft_cells(1001) + 1))  # a box's cell and face axes: both have a family
    assert trig_family(cell_axis(ax, "neumann", "neumann")) is not None and trig_family(face_axis(ax)) is not None
