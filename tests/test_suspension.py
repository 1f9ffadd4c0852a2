"""Many bodies: the random packing generator and the seed's 64-body scene (coarse, on the CPU)."""

import numpy as np
import pytest

from rcfdem_warp.errors import ConfigError
from rcfdem_warp.packing import jittered_lattice_disks, random_bodies
from rcfdem_warp.scenes import make_builtin
from rcfdem_warp.simulation import Simulation


def _min_gap(bodies):
    x = np.array([b.position for b in bodies])
    r = np.array([b.shape.bounding_radius for b in bodies])
    d = np.hypot(*(x[:, None] - x[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    return float((d - r[:, None] - r[None]).min())


def test_random_packing_reaches_the_fraction_without_overlap():
    region = ((0.0, 0.0), (2.0, 1.0))
    b = random_bodies(region, [[0.1, 0.3], [0.05, 0.7]], solid_fraction=0.3, shape="mixed", square_fraction=0.5,
                      gap=0.002, seed=3)
    area = sum(x.shape.area for x in b)
    assert 0.3 <= area / 2.0 < 0.3 + 0.1 * 0.1 / 2.0  # one body past the fraction at most
    assert _min_gap(b) >= 0.002 - 1e-12
    assert {type(x.shape).__name__ for x in b} == {"Disk", "Polygon"}
    again = random_bodies(region, [[0.1, 0.3], [0.05, 0.7]], solid_fraction=0.3, shape="mixed", square_fraction=0.5,
                          gap=0.002, seed=3)
    assert [x.position for x in again] == [x.position for x in b]  # the seed fixes the layout


def test_jittered_lattice_keeps_its_gap_across_periodic_sides():
    L, d, gap = 0.04, 0.001, 5e-5
    b = jittered_lattice_disks(((0.0, 0.0), (L, L)), d, 0.3, jitter=1.0, gap=gap, seed=2)
    x = np.array([q.position for q in b])
    assert len(b) == 25 * 25  # the nearest m^2 to 0.3 L^2 / (pi d^2 / 4) = 611
    # nearest periodic images: the lattice's free play is split so that a disk never meets one
    dx = x[:, None] - x[None]
    dx -= L * np.round(dx / L)
    dist = np.hypot(dx[..., 0], dx[..., 1])
    np.fill_diagonal(dist, np.inf)
    assert dist.min() >= d + gap - 1e-12
    # the jitter moves them: not a lattice any more (full play is (L/25 - d - gap) / 2 = 0.275 d)
    sites = (np.arange(25) + 0.5) * L / 25
    assert np.abs(x[:, 0] - np.tile(sites, 25)).max() > 0.2 * d
    assert [q.position for q in jittered_lattice_disks(((0.0, 0.0), (L, L)), d, 0.3, jitter=1.0, gap=gap, seed=2)] \
        == [q.position for q in b]
    with pytest.raises(ConfigError, match="jitter = 1.5 is not allowed"):
        jittered_lattice_disks(((0.0, 0.0), (L, L)), d, 0.3, jitter=1.5)


def test_random_packing_says_what_it_managed():
    # equal disks at a solid fraction of 0.785: random sequential addition jams near 0.55
    with pytest.raises(ConfigError, match=r"placed \d+ of 10000 \(solid fraction 0\.[45]"):
        random_bodies(((0.0, 0.0), (1.0, 1.0)), 0.01, n_bodies=10000, seed=1)
    with pytest.raises(ConfigError, match="exactly one"):
        random_bodies(((0.0, 0.0), (1.0, 1.0)), 0.01, n_bodies=10, solid_fraction=0.1)


@pytest.mark.parametrize("shape", ["disk", "square"])
def test_the_64_body_layout(shape):
    sc = make_builtin("sedimentation-64", shape=shape)
    sizes = sorted({round(2 * b.shape.radius if shape == "disk" else b.shape.area ** 0.5, 6) for b in sc.bodies})
    assert len(sc.bodies) == 64 and sizes == [0.275, 0.55]
    assert sum(b.name.startswith("large") for b in sc.bodies) == 32
    assert _min_gap(sc.bodies) > 0.05  # clear of each other ...
    x = np.array([b.position for b in sc.bodies])
    assert x[:, 1].min() > 5.0  # ... in the upper half
    assert sc.bodies[0].density == pytest.approx(2600.0) and sc.grid.nx == 480


def test_64_bodies_start_settling_in_the_fluid():
    sim = Simulation(make_builtin("sedimentation-64", cells=120, end_time=0.1, vtk_interval=None), write_outputs=False)
    assert sim.run().status == "completed"
    rec = sim.step_records()
    vy = rec["body_velocity"][-1, :, 1]
    # all 64 fall; slower than in vacuum (0.98 m/s after 0.1 s), faster than zero
    assert np.all(vy < 0) and np.all(vy > -0.98)
    assert np.all(rec["coupling_converged"] == 1)


def test_settling_box_generator_and_bad_input():
    sc = make_builtin("settling-box", n_bodies=40, size=0.05, resolution=4)
    assert len(sc.bodies) == 40 and sc.metadata["n_bodies"] == 40
    with pytest.raises(ConfigError, match="shape"):
        make_builtin("sedimentation-64", shape="triangle")
    with pytest.raises(ConfigError, match="could not place"):  # 0.35 of the box is ~0.9 of its upper part
        make_builtin("settling-box", solid_fraction=0.35, size=0.05, resolution=4)
    with pytest.raises(ConfigError, match="solid_fraction = 0.9 is not allowed"):
        make_builtin("settling-box", solid_fraction=0.9, size=0.05, resolution=4)


def test_too_many_markers_for_the_device_memory_is_refused_with_the_count(monkeypatch):
    import rcfdem_warp.simulation as sim_mod

    scene = make_builtin("settling-box", n_bodies=400, resolution=8)
    markers = sim_mod.estimated_markers(scene)
    cells = scene.grid.nx * scene.grid.ny * sim_mod.BYTES_PER_CELL_WORDS * 4
    assert markers > 400 * 20  # ~8 cells per smallest size: ~25 markers per body and more
    # the grid alone fits, the markers and bodies do not
    monkeypatch.setattr(sim_mod, "available_memory", lambda device: int((cells + 0.5 * markers * sim_mod.BYTES_PER_MARKER) / 0.9))
    with pytest.raises(ConfigError, match=f"with 400 bodies and about {markers} markers is not allowed"):
        Simulation(scene, write_outputs=False)


def test_validation_report_rebuilds_from_the_saved_records(tmp_path):
    """``output_dir`` then ``from_dir`` (a GPU run's records, the report made elsewhere) give the same
    report, and an empty run's checks fail (a short run cannot be at rest). Two seeds run together (in turn in
    one process, CUDA's default) give each seed's records of its run alone bit for bit."""
    from rcfdem_warp.validation.suspension import sedimentation_64

    kw = dict(quick=True, end_time=0.03, seeds="0,1")
    ran = sedimentation_64(output_dir=str(tmp_path / "together"), together=True, **kw)
    alone = sedimentation_64(output_dir=str(tmp_path / "alone"), together=False, **kw)
    for seed in (0, 1):
        with np.load(tmp_path / "together" / f"seed{seed}" / "records.npz") as a, \
                np.load(tmp_path / "alone" / f"seed{seed}" / "records.npz") as b:
            assert a.files == b.files and a["time"].size >= 3
            for k in a.files:
                assert np.array_equal(a[k], b[k]), (seed, k)
    loaded = sedimentation_64(from_dir=str(tmp_path / "together"), **kw)
    assert ran.to_dict()["tables"] == loaded.to_dict()["tables"]
    assert not ran.passed  # at t = 0.03 s the bodies are falling: no wall reaction yet


def test_seeds_run_together_stop_at_a_signal_and_resume_bit_for_bit(tmp_path, monkeypatch):
    """A SIGTERM while two seeds run together stops both after their step, each with its records and checkpoint
    (Interrupted names both); the same call again resumes both, and their records are those of the runs in one
    go bit for bit (a GPU call's limit cuts such a pair; the next call carries on)."""
    import os
    import signal

    from rcfdem_warp.errors import Interrupted
    from rcfdem_warp.schedule import Schedule
    from rcfdem_warp.validation import coupled
    from rcfdem_warp.validation.suspension import sedimentation_64

    kw = dict(quick=True, end_time=0.06, seeds="0,1", together=True)
    sedimentation_64(output_dir=str(tmp_path / "whole"), **kw)
    built = coupled._CoupledRun.__init__

    def with_signal(self, *a, **k):  # the first run sends the signal after its 3rd step
        built(self, *a, **k)
        if not hasattr(coupled, "_signalled"):
            coupled._signalled = True
            self.sim.add_callback("signal", lambda s: s.iteration == 3 and os.kill(os.getpid(), signal.SIGTERM),
                                  Schedule.every_iterations(1))

    monkeypatch.setattr(coupled._CoupledRun, "__init__", with_signal)
    with pytest.raises(Interrupted, match=r"\(seed0\): interrupted by SIGTERM.*\(seed1\): interrupted by SIGTERM"):
        sedimentation_64(output_dir=str(tmp_path / "parts"), **kw)
    monkeypatch.delattr(coupled, "_signalled")
    monkeypatch.setattr(coupled._CoupledRun, "__init__", built)
    for seed in (0, 1):
        assert (tmp_path / "parts" / f"seed{seed}" / "checkpoint.h5").exists()
    rep = sedimentation_64(output_dir=str(tmp_path / "parts"), **kw)
    assert any("resumed from checkpoints" in n for n in rep.notes)
    for seed in (0, 1):
        with np.load(tmp_path / "whole" / f"seed{seed}" / "records.npz") as a, \
                np.load(tmp_path / "parts" / f"seed{seed}" / "records.npz") as b:
            assert a["time"].size >= 5  # (the cut came after the 3rd)
            for k in a.files:
                assert np.array_equal(a[k], b[k]), (seed, k)


def test_a_failing_seed_stops_the_one_beside_it_resumably(tmp_path, monkeypatch):
    """When one of two seeds run together fails (a SimulationError), the other stops after its step with its
    records and checkpoint, marked cut (run.json "interrupted", so the next call resumes it), and the error is
    raised."""
    import json

    from rcfdem_warp.errors import SimulationError
    from rcfdem_warp.schedule import Schedule
    from rcfdem_warp.validation import coupled
    from rcfdem_warp.validation.suspension import sedimentation_64

    built = coupled._CoupledRun.__init__

    def fail_first(self, *a, **k):
        built(self, *a, **k)
        if not hasattr(coupled, "_failing"):
            coupled._failing = True

            def boom(s):
                if s.iteration == 2:
                    raise SimulationError("diverged (test)")
            self.sim.add_callback("boom", boom, Schedule.every_iterations(1))

    monkeypatch.setattr(coupled._CoupledRun, "__init__", fail_first)
    with pytest.raises(SimulationError, match="diverged"):
        sedimentation_64(output_dir=str(tmp_path), quick=True, end_time=0.06, seeds="0,1", together=True)
    monkeypatch.delattr(coupled, "_failing")
    run1 = json.loads((tmp_path / "seed1" / "run.json").read_text())
    assert "stopped with the run beside it" in run1["interrupted"] and run1["steps"] < 5
    assert (tmp_path / "seed1" / "checkpoint.h5").exists()


def test_bed_solid_fraction_is_exact_for_a_layer_and_robust_to_a_body_on_top():
    """The bed's fraction from its solid centroid (H = 2 y_c): a row of equal touching disks on the floor
    is pi/4 of the band it fills, to round-off. Lifting one of 18 into a notch of the row changes it by
    a fifth of what the top of the highest body would (0.785 -> 0.717 against 0.421; with 64 bodies in
    ~2.5 layers, as in the seed's box, the centroid moves ~1 % where the top moves ~50 %)."""
    from types import SimpleNamespace

    from rcfdem_warp.bodies import Body
    from rcfdem_warp.shapes import Disk
    from rcfdem_warp.validation.suspension import _metrics

    r, gap, n = 0.275, 0.05, 18  # 18 diameters fill the 9.9 m between the DEM walls
    bodies = [Body(shape=Disk(r), density=2600.0, position=(0.0, 5.0), name=f"large{k}") for k in range(n)]
    scene = SimpleNamespace(bodies=bodies, fluid=SimpleNamespace(density=1000.0))
    x = np.stack([gap + r * (2 * np.arange(n) + 1), np.full(n, gap + r)], axis=1)

    def fraction(pos):
        rec = {"time": np.array([0.0, 1.0]), "body_position": np.stack([pos + [0, 1], pos]),
               "body_velocity": np.zeros((2, n, 2)), "body_contact_force": np.zeros((2, n, 2))}
        return _metrics(scene, rec, gap)["bed_fraction"]

    layer = fraction(x)
    assert abs(layer - np.pi / 4) < 1e-12
    perched = x.copy()
    perched[0] = [gap + 4 * r, gap + r + np.sqrt(3) * r]  # in the notch between the next two
    by_top = layer * 2 * r / (perched[0, 1] + r - gap)  # the band up to the highest body's top
    assert abs(fraction(perched) - layer / (1 + np.sqrt(3) / n)) < 1e-12
    assert abs(fraction(perched) - layer) < 0.25 * (layer - by_top)


def test_corner_sink_is_the_depth_a_square_corner_reaches_in_the_dem():
    """The wall gap's allowance for polygons (coupling.stepper.corner_sink): a seed 3.5 large square
    dropped corner-first on a wall at its settling-speed scale sinks the predicted depth in the DEM
    (the allowance is that depth at twice the speed), and the sedimentation-64 squares' DEM walls
    stand that much further in than the disks'."""
    import math

    from rcfdem_warp.coupling.stepper import corner_sink, gravitational_velocity
    from rcfdem_warp.dem import Body, ContactParams, DemSolver, Wall
    from rcfdem_warp.shapes import square
    from rcfdem_warp.steppers import build_stepper

    a, rho, v, kp = 0.55, 2600.0, 3.5, 4.8e8
    sq = square(a)
    r = sq.bounding_radius
    body = Body(shape=sq, density=rho, position=(0.0, r + 1e-3), angle=math.pi / 4, velocity=(0.0, -v))
    s = DemSolver([body], contact=ContactParams(kn=kp, restitution=0.1, friction_angle=20.0),
                  walls=[Wall(point=(0, 0), normal=(0, 1))], gravity=(0.0, 0.0), device="cpu")
    deepest = 0.0
    for _ in range(4000):
        s.step()
        arr = s.arrays()
        y, th = arr["position"][0, 1], arr["angle"][0]
        low = min(y + r * math.sin(th + math.pi / 4 + q * math.pi / 2) for q in range(4))
        deepest = max(deepest, -low)
        if arr["velocity"][0, 1] > 0 and low > 0:
            break
    predicted = corner_sink([body], v, kp)
    # energy balance of the corner's potential, exact up to the damping (restitution 0.1) and the
    # corner's turn during the impact: measured within 0.3 %, 2 % allowed
    assert deepest == pytest.approx(predicted, rel=0.02)
    gaps = {shape: build_stepper(make_builtin("sedimentation-64", shape=shape, cells=240, vtk_interval=None),
                                 "cpu").wall_gap for shape in ("disk", "square")}
    squares = make_builtin("sedimentation-64", shape="square", cells=240, vtk_interval=None)
    speed = max(gravitational_velocity(b, squares.fluid.density, squares.gravity) for b in squares.bodies)
    assert gaps["square"] - gaps["disk"] == pytest.approx(corner_sink(squares.bodies, 2.0 * speed, kp), rel=1e-9)


def test_sedimentation_64_dem_step_by_shape():
    """The squares take a DEM step of 0.2 of the stable limit, the disks 0.1 (DEM_SAFETY_64: the squares'
    runs at 480² pass with 0.2, docs/validation.md); a parameter overrides it, and the DEM's step follows."""
    from rcfdem_warp.scenes.suspension import DEM_SAFETY_64
    from rcfdem_warp.steppers import build_stepper

    assert DEM_SAFETY_64 == {"disk": 0.1, "square": 0.2}
    steps = {}
    for shape, given in (("disk", None), ("square", None), ("square", 0.1)):
        kw = {} if given is None else {"dem_safety": given}
        sc = make_builtin("sedimentation-64", shape=shape, cells=120, vtk_interval=None, **kw)
        assert sc.dem.safety == (DEM_SAFETY_64[shape] if given is None else given)
        dem = build_stepper(sc, "cpu").dem
        steps[(shape, given)] = dem.dt_max / dem.stable.dt
    assert steps[("square", None)] == pytest.approx(2 * steps[("square", 0.1)], rel=1e-12)


def test_polygon_overlap_is_the_depth_of_the_intersection_far_from_the_origin():
    """validate sedimentation-64's overlap of two polygons: sqrt(12 I_min / A) of their intersection over the
    smaller body's size (a square's side), the DEM's measure. Exact cases: a face-to-face strip of depth 0.01
    reads 0.01; a 45-degree corner pressed delta into a face cuts a triangle of height delta, whose variance
    across the face is delta^2 / 18, so it reads delta sqrt(2 / 3); and a sliver 1e-7 deep at the box's
    coordinates (~9 m): with the moments about body i's centroid, as in the DEM, the round-off of its second
    moments leaves ~3e-5 (a hundredth of the check's 1e-2); about the box's origin it read 4.5e-3."""
    from types import SimpleNamespace

    from rcfdem_warp.shapes import Polygon
    from rcfdem_warp.validation.suspension import _polygon_overlap

    unit = SimpleNamespace(shape=Polygon([(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]))
    pair = [unit, unit]

    def overlap(xj, angle_j=0.0):
        x = np.array([[[9.0, 9.0], [9.0 + xj[0], 9.0 + xj[1]]]])
        return _polygon_overlap(pair, x, np.array([[0.0, angle_j]]), [0])

    assert abs(overlap((0.99, 0.2)) - 0.01) < 1e-9
    delta = 0.02
    corner = overlap((0.0, 0.5 + np.sqrt(0.5) - delta), np.pi / 4)  # j's lowest corner delta below i's top face
    assert abs(corner - delta * np.sqrt(2.0 / 3.0)) < 1e-9, corner
    assert overlap((1.0 - 1e-7, 0.2)) < 1e-4
    assert overlap((1.01, 0.0)) == 0.0
