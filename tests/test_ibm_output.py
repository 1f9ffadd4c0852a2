"""IBM outputs through the Simulation: bodies and markers in the VTK series, per-body force series
and IBM residuals in timeseries.h5."""


import h5py
import numpy as np
import pytest

from rcfdem_warp.scenes.cylinder import cylinder
from rcfdem_warp.simulation import Simulation


def test_vtk_and_hdf5_outputs(tmp_path):
    pytest.importorskip("pyvista")
    import pyvista as pv

    sc = cylinder(re=100.0, resolution=8, end_time=0.3, length=20.0, width=12.0, upstream=5.0, core=(-1.5, 2.5, 1.5),
                  diagnostics_every=1)
    out = tmp_path / "run"
    summary = Simulation(sc, device="cpu", out_dir=str(out)).run()
    assert summary.status == "completed"
    pvd = (out / "series.pvd").read_text()
    for kind in ("fields", "bodies", "markers"):
        assert f'file="{kind}_000001.' in pvd
    markers = pv.read(str(out / "markers_000001.vtp"))
    assert markers.n_points > 0
    r = np.hypot(markers.points[:, 0] - 5.0, markers.points[:, 1] - 6.0)
    np.testing.assert_allclose(r, 0.5, atol=1e-6)  # on the outline (no retraction)
    assert {"force", "velocity", "weight", "body_id"} <= set(markers.point_data.keys())
    bodies = pv.read(str(out / "bodies_000001.vtp"))
    assert bodies.n_cells == 1 and "force" in bodies.cell_data.keys()
    fields = pv.read(str(out / "fields_000001.vtr"))
    assert "ibm_force" in fields.cell_data.keys()
    with h5py.File(out / "timeseries.h5") as f:
        force = f["body_force"][...]
        assert force.shape[1:] == (1, 2) and np.all(np.isfinite(force))
        for key in ("body_torque", "ibm_inner_iterations", "ibm_outer_iterations", "ibm_slip_rms", "ibm_inner_residual"):
            assert key in f
