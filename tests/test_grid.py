import numpy as np
import pytest

from rcfdem_warp.errors import ConfigError
from rcfdem_warp.grid import AxisGeometry, GridSpec, StretchedAxis, UniformAxis, axis_from_dict


def test_uniform_axis_geometry():
    ax = AxisGeometry(UniformAxis(lo=-1.0, hi=3.0, cells=8).faces())
    assert ax.n == 8
    np.testing.assert_allclose(ax.widths, 0.5)
    np.testing.assert_allclose(ax.centres, -0.75 + 0.5 * np.arange(8))
    # ghost cells mirror the first cells; face distances across boundary faces equal the first width
    d = ax.face_distances(2)
    assert len(d) == 8 + 1 + 4
    np.testing.assert_allclose(d, 0.5)


def test_stretched_axis_is_uniform_in_core_and_bounded_ratio():
    spec = StretchedAxis(lo=0.0, hi=60.0, core_lo=13.0, core_hi=20.0, h=0.05, max_ratio=1.04)
    f = spec.faces()
    ax = AxisGeometry(f)
    assert f[0] == 0.0 and f[-1] == 60.0
    core = (ax.centres > 13.0) & (ax.centres < 20.0)
    np.testing.assert_allclose(ax.widths[core], 0.05, rtol=1e-9)
    ratios = ax.widths[1:] / ax.widths[:-1]
    assert ratios.max() <= 1.04 * (1 + 1e-9) and ratios.min() >= 1 / 1.04 * (1 - 1e-9)
    lo, hi, h = ax.uniform_range()
    assert lo == pytest.approx(13.0) and hi == pytest.approx(20.0) and h == pytest.approx(0.05)


def test_periodic_ghosts_wrap():
    ax = AxisGeometry(np.array([0.0, 0.1, 0.3, 0.6, 1.0]), periodic=True)
    np.testing.assert_allclose(ax.ghosted_widths(2), [0.3, 0.4, 0.1, 0.2, 0.3, 0.4, 0.1, 0.2])


@pytest.mark.parametrize("kwargs, match", [
    (dict(lo=0, hi=1, cells=0), "cells"),
    (dict(lo=1, hi=0, cells=4), "hi"),
])
def test_bad_uniform_axis(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        UniformAxis(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(lo=0, hi=10, core_lo=2, core_hi=3, h=0.3), "whole number"),  # 1/0.3 cells
    (dict(lo=0, hi=10, core_lo=3, core_hi=2, h=0.1), "core_lo"),
    (dict(lo=0, hi=10, core_lo=2, core_hi=3, h=0.1, max_ratio=1.5), "max_ratio"),
    (dict(lo=0, hi=10, core_lo=0.05, core_hi=3.05, h=0.1), "core_lo - lo"),
])
def test_inconsistent_stretched_axis(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        StretchedAxis(**kwargs)


def test_axis_from_dict_rejects_mixed_keys():
    assert isinstance(axis_from_dict({"lo": 0, "hi": 1, "cells": 4}), UniformAxis)
    with pytest.raises(ConfigError, match="not allowed"):
        axis_from_dict({"lo": 0, "hi": 1, "cells": 4, "h": 0.1})


def test_gridspec_type_check():
    with pytest.raises(ConfigError, match="grid.x"):
        GridSpec(x=4, y=UniformAxis(lo=0, hi=1, cells=4))


def test_stretched_cells_are_never_smaller_than_the_core_spacing():
    import pytest

    from rcfdem_warp.errors import ConfigError
    from rcfdem_warp.grid import StretchedAxis

    # 1.8 h beyond the core: one cell of 1.8 h grows too fast, two would need one below h
    with pytest.raises(ConfigError, match=r"hi - core_hi = 0.0225 is not allowed"):
        StretchedAxis(lo=0.0, hi=0.3725, core_lo=0.1, core_hi=0.35, h=0.0125)
    for hi in (0.375, 0.4, 0.5, 0.77, 1.0):
        w = np.diff(StretchedAxis(lo=0.0, hi=hi, core_lo=0.1, core_hi=0.35, h=0.0125).faces())
        assert w.min() >= 0.0125 * (1 - 1e-9) and np.all(w[1:] / w[:-1] <= 1.05 + 1e-9), hi
