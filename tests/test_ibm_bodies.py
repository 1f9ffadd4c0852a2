"""IBM bodies and settings: bad input gives clear ConfigErrors before a run starts; markers and
lattices of good input."""

import math

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.boundary import Boundaries, inlet, outflow, slip
from rcfdem_warp.bodies import Body, ElasticMount, PrescribedMotion
from rcfdem_warp.errors import ConfigError
from rcfdem_warp.fluid import FluidProperties
from rcfdem_warp.grid import Grid, GridSpec, StretchedAxis, UniformAxis
from rcfdem_warp.ibm import IBMSettings, ibm_settings_from_dict
from rcfdem_warp.ibm.bodies import IBMBodies
from rcfdem_warp.ibm.lattice import uniform_region
from rcfdem_warp.shapes import Disk, Polygon, square

wp.config.quiet = True

STREAM = Boundaries(left=inlet(1.0), right=outflow(), bottom=slip(), top=slip())


def _grid(n=64, L=4.0):
    return Grid(GridSpec.uniform(n, n, L, L))


def _stretched():
    return Grid(GridSpec(x=StretchedAxis(lo=0.0, hi=8.0, core_lo=2.0, core_hi=5.0, h=1 / 16),
                         y=StretchedAxis(lo=0.0, hi=6.0, core_lo=2.0, core_hi=4.0, h=1 / 16)))


def _model(bodies, grid=None, settings=None, end_time=None):
    return IBMBodies(bodies, grid or _grid(), settings or IBMSettings(), "cpu", end_time=end_time)


def _disk(x, y, r=0.5, **kw):
    return Body(shape=Disk(r), density=1.0, position=(x, y), motion=kw.pop("motion", "fixed"), **kw)


def test_settings_validation():
    with pytest.raises(ConfigError, match="ibm.delta = 'gauss' is not allowed: one of"):
        IBMSettings(delta="gauss")
    with pytest.raises(ConfigError, match="ibm.forcing"):
        IBMSettings(forcing="implicit")
    with pytest.raises(ConfigError, match="ibm.marker_spacing = 1.5 is not allowed.*fewer markers than the outline needs"):
        IBMSettings(marker_spacing=1.5)
    with pytest.raises(ConfigError, match="ibm.inner_iterations"):
        IBMSettings(inner_iterations=0)
    with pytest.raises(ConfigError, match="ibm.retraction"):
        IBMSettings(retraction=-0.1)
    with pytest.raises(ConfigError, match="ibm.relaxation"):
        IBMSettings(relaxation=2.5)
    with pytest.raises(ConfigError, match="unknown key"):
        ibm_settings_from_dict({"delta": "roma3", "iterations": 3})
    s = ibm_settings_from_dict({"delta": "peskin4", "forcing": "single_direct"})
    assert s.effective_inner_iterations == 1 and s.effective_outer_iterations == 1
    assert IBMSettings(**IBMSettings().to_dict()) == IBMSettings()


def test_polygon_errors_reach_the_user():
    with pytest.raises(ConfigError, match="at least 3 vertices"):
        Body(shape=Polygon([[0, 0], [1, 0]]), density=1.0, position=(2, 2), motion="fixed")
    with pytest.raises(ConfigError, match="intersect"):
        Body(shape=Polygon([[0, 0], [1, 1], [1, 0], [0, 1]]), density=1.0, position=(2, 2), motion="fixed")


def test_overlapping_bodies():
    with pytest.raises(ConfigError, match="overlap"):
        _model([_disk(1.5, 2.0), _disk(2.3, 2.0)])
    sq = Body(shape=square(0.8), density=1.0, position=(2.5, 2.0), angle=0.3, motion="fixed")
    with pytest.raises(ConfigError, match=r"body 0 .* and body 1 .* overlap"):
        _model([_disk(1.75, 2.0, 0.4), sq])
    # close but apart is fine
    _model([_disk(1.4, 2.0), _disk(2.6, 2.0)])


def test_prescribed_body_running_into_a_fixed_one():
    mover = _disk(1.0, 2.0, 0.3, motion="prescribed", prescribed=PrescribedMotion(velocity=(1.0, 0.0)))
    with pytest.raises(ConfigError, match="overlap at t ="):
        _model([mover, _disk(3.0, 2.0, 0.3)], end_time=2.0)
    _model([mover, _disk(3.0, 2.0, 0.3)], end_time=0.5)


def test_body_outside_or_across_the_domain():
    with pytest.raises(ConfigError, match="outside the domain"):
        _model([_disk(6.0, 2.0)])
    with pytest.raises(ConfigError, match="overlaps a domain side"):
        _model([_disk(0.3, 2.0)])
    # inside, but its delta support reaches the boundary faces
    with pytest.raises(ConfigError, match="uniform core|domain side"):
        _model([_disk(0.55, 2.0)])


def test_body_reaching_into_the_stretched_part():
    g = _stretched()
    _model([_disk(3.5, 3.0)], grid=g)
    with pytest.raises(ConfigError, match="stretched|uniform core"):
        _model([_disk(2.45, 3.0)], grid=g)
    # a prescribed body that will leave the core later in the run
    mover = _disk(3.5, 3.0, motion="prescribed", prescribed=PrescribedMotion(velocity=(1.0, 0.0)))
    _model([mover], grid=g, end_time=0.5)
    with pytest.raises(ConfigError, match="at t = .* uniform core"):
        _model([mover], grid=g, end_time=2.0)


def test_free_bodies_need_the_coupled_stepper():
    with pytest.raises(ConfigError, match="free and mounted bodies need the coupled"):
        _model([_disk(2.0, 2.0, motion="free")])
    with pytest.raises(ConfigError, match="motion = 'mounted'"):
        _model([_disk(2.0, 2.0, motion="mounted", mount=ElasticMount(stiffness=(1.0, 1.0)))])


def test_non_square_core_cells():
    g = Grid(GridSpec(x=UniformAxis(lo=0, hi=4, cells=64), y=UniformAxis(lo=0, hi=4, cells=48)))
    with pytest.raises(ConfigError, match="square cells"):
        _model([_disk(2.0, 2.0)], grid=g)


def test_no_bodies():
    with pytest.raises(ConfigError, match="at least one body"):
        _model([])


def test_markers_and_lattice_of_a_stretched_grid():
    g = _stretched()
    reg = uniform_region(g)
    assert reg.h == pytest.approx(1 / 16)
    assert reg.x_range == pytest.approx((2.0, 5.0)) and reg.y_range == pytest.approx((2.0, 4.0))
    # the lattice origin reproduces the u-face and cell-centre coordinates inside the core
    G = 2
    i = np.arange(reg.lat_u.i_lo, reg.lat_u.i_hi + 1)
    np.testing.assert_allclose(reg.lat_u.ox + i * reg.h, g.ax.ghosted_faces(G)[i], atol=1e-12)
    j = np.arange(reg.lat_u.j_lo, reg.lat_u.j_hi + 1)
    np.testing.assert_allclose(reg.lat_u.oy + j * reg.h, g.ay.ghosted_centres(G)[j], atol=1e-12)
    j = np.arange(reg.lat_v.j_lo, reg.lat_v.j_hi + 1)
    np.testing.assert_allclose(reg.lat_v.oy + j * reg.h, g.ay.ghosted_faces(G)[j], atol=1e-12)
    # markers: retraction moves them inward by retraction * h, volumes = arc length x h
    m = _model([_disk(3.5, 3.0, 0.5)], grid=g, settings=IBMSettings(retraction=0.3, marker_spacing=0.5))
    r = np.linalg.norm(m.marker_local_np, axis=1)
    np.testing.assert_allclose(r, 0.5 - 0.3 / 16, atol=1e-14)
    assert m.marker_count == math.ceil(math.pi / (0.5 / 16))
    assert m.marker_weight_np.sum() == pytest.approx(2 * math.pi * (0.5 - 0.3 / 16) / 16, rel=1e-12)


def test_scene_with_bad_body_fails_before_any_output(tmp_path):
    from rcfdem_warp.scene import OutputSettings, Scene, TimeSettings
    from rcfdem_warp.simulation import Simulation

    sc = Scene(name="bad", grid=GridSpec.uniform(32, 32, 4.0, 4.0), fluid=FluidProperties(), boundaries=STREAM,
               time=TimeSettings(end_time=0.1), bodies=(_disk(0.2, 2.0),), ibm=IBMSettings(),
               outputs=OutputSettings(directory=str(tmp_path / "out")))
    with pytest.raises(ConfigError, match="domain side"):
        Simulation(sc, device="cpu")
    assert not (tmp_path / "out" / "series.pvd").exists()


def test_toml_scene_with_ibm_settings_and_a_fixed_disk(tmp_path):
    from rcfdem_warp.ibm.stepper import IBMStepper
    from rcfdem_warp.scene import load_scene_file
    from rcfdem_warp.steppers import build_stepper

    path = tmp_path / "cyl.toml"
    path.write_text("""
[grid.x]
lo = 0.0
hi = 8.0
cells = 64
[grid.y]
lo = 0.0
hi = 4.0
cells = 32
[fluid]
density = 1.0
viscosity = 0.025
[boundaries]
left = { kind = "inlet", speed = 1.0 }
right = { kind = "outflow" }
bottom = { kind = "slip" }
top = { kind = "slip" }
[time]
end_time = 0.1
[ibm]
delta = "peskin4"
inner_iterations = 3
[[bodies]]
type = "square"
side = 0.6
density = 1.0
position = [2.0, 2.0]
motion = "fixed"
""")
    sc = load_scene_file(str(path))
    assert sc.ibm.delta.value == "peskin4" and sc.ibm.inner_iterations == 3
    st = build_stepper(sc, "cpu")
    assert isinstance(st, IBMStepper) and st.model.marker_count >= 4 * 0.6 / (8.0 / 64)
    path.write_text(path.read_text().replace('delta = "peskin4"', 'delta = "gauss"'))
    with pytest.raises(ConfigError, match="ibm.delta"):
        load_scene_file(str(path))


def test_touching_pairs_are_every_pair_whose_bounding_circles_overlap():
    """The sweep that keeps the overlap check O(n log n) finds exactly the pairs a loop over every pair finds
    (random disks of three sizes and squares, many touching), so no overlapping pair goes unchecked."""
    from rcfdem_warp.ibm.bodies import _touching_pairs

    rng = np.random.default_rng(7)
    bodies = []
    for k in range(300):
        shape = square(0.06) if k % 4 == 0 else Disk(float(rng.choice([0.01, 0.03, 0.05])))
        bodies.append(Body(shape=shape, density=1.0, position=tuple(rng.uniform(0, 1, 2)), motion="free"))
    c = np.array([b.position for b in bodies])
    r = np.array([b.shape.bounding_radius for b in bodies])
    every = {(a, b) for a in range(len(bodies)) for b in range(a + 1, len(bodies))
             if np.hypot(*(c[a] - c[b])) < r[a] + r[b]}
    assert len(every) > 50  # enough touching pairs for the comparison to mean something
    assert _touching_pairs(bodies) == every
