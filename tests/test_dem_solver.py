"""Solver mechanics: bad input, the critical time step, sub-stepping, save/restore, graph capture,
the hash-grid broad phase against brute force, contact history, rebuild interval and its guards."""

import math

import numpy as np
import pytest
import warp as wp

from rcfdem_warp.dem import (
    Body,
    BroadPhase,
    ContactParams,
    DemSolver,
    ElasticMount,
    Motion,
    Wall,
    box_walls,
)
from rcfdem_warp.errors import ConfigError, SimulationError
from rcfdem_warp.shapes import Disk, square

from dem_helpers import CP, adaptive_passes as _adaptive_passes, granular as _granular  # noqa: E402


# ---------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: Body(shape=Disk(0.1), density=0.0, position=(0, 0), name="grain"), "grain: density"),
        (lambda: Body(shape=Disk(0.1), density=-5.0, position=(0, 0)), "density"),
        (lambda: ContactParams(kn=0.0), "kn"),
        (lambda: ContactParams(kn=1e5, kt=-1.0), "kt"),
        (lambda: ContactParams(kn=1e5, kp=float("inf")), "kp"),
        (lambda: ContactParams(kn=1e5, friction_angle=90.0), r"friction_angle = 90.0 .*\[0, 90\)"),
        (lambda: ContactParams(kn=1e5, friction_angle=-1.0), "friction_angle"),
        (lambda: ContactParams(kn=1e5, restitution=0.0), r"restitution = 0.0 .*\(0, 1\]"),
        (lambda: ContactParams(kn=1e5, restitution=1.2), "restitution"),
        (lambda: ContactParams(kn=1e5, law="spring"), "law"),
        (lambda: Body(shape=Disk(0.1), density=1.0, position=(0, 0), motion="prescribed"), "prescribed"),
        (lambda: Body(shape=Disk(0.1), density=1.0, position=(0, 0), motion="flying"), "motion"),
        (lambda: ElasticMount(stiffness=(-1.0, 0.0)), "stiffness"),
        (lambda: BroadPhase(rebuild_interval=4), "skin"),
        (lambda: BroadPhase(skin=-1.0), "skin"),
        (lambda: BroadPhase(cell_capacity=0), r"cell_capacity = 0 .* integer >= 1"),
        (lambda: Wall(point=(0, 0), normal=(0, 0)), "normal"),
        (lambda: box_walls((0, 0), (-1, 1)), "upper"),
    ],
)
def test_bad_parameters_are_named(make, words):
    with pytest.raises(ConfigError, match=words):
        make()


def test_initial_overlap_names_both_bodies():
    bodies = [Body(shape=Disk(0.1), density=1.0, position=(0, 0), name="a"),
              Body(shape=square(0.2), density=1.0, position=(0.15, 0.0), name="b")]
    with pytest.raises(ConfigError, match=r"body 0 \('a'\) and body 1 \('b'\) overlap by .* m"):
        DemSolver(bodies, contact=CP, device="cpu")
    # within the stated tolerance it is accepted (0.1 of the smaller bounding radius here)
    DemSolver(bodies, contact=CP, device="cpu", max_initial_overlap=1.0)


def test_initial_wall_overlap_names_body_and_wall():
    bodies = [Body(shape=square(0.2), density=1.0, position=(0.5, 0.09), name="crate")]
    with pytest.raises(ConfigError, match=r"crate.*overlaps bottom"):
        DemSolver(bodies, contact=CP, walls=box_walls((0, 0), (1, 1)), device="cpu")


def test_fixed_dt_above_the_stable_limit_is_refused_naming_body_and_parameter():
    bodies = [Body(shape=Disk(0.01), density=1000.0, position=(0, 0)),
              Body(shape=Disk(0.005), density=1000.0, position=(0.1, 0), name="small")]
    s = DemSolver(bodies, contact=CP, device="cpu")
    with pytest.raises(ConfigError, match=r"dt = .* exceeds the stable limit .* set by body 1 \('small'\) through kt"):
        DemSolver(bodies, contact=CP, device="cpu", dt=1.01 * s.stable.dt)
    DemSolver(bodies, contact=CP, device="cpu", dt=0.99 * s.stable.dt)


def test_critical_time_step_of_two_disks():
    r, rho = 0.01, 1000.0
    m = rho * math.pi * r * r
    bodies = [Body(shape=Disk(r), density=rho, position=(0, 0)), Body(shape=Disk(r), density=rho, position=(1, 0))]
    cp = ContactParams(kn=1e5, kt=1e5, restitution=1.0, friction_angle=20.0)
    s = DemSolver(bodies, contact=cp, device="cpu")
    # tangential mode of two disks: w = 1/m + r^2/I = 3/m each, omega^2 = kt * 6 / m; undamped limit 2/omega
    assert s.stable.dt == pytest.approx(2 / math.sqrt(cp.kt * 6 / m), rel=1e-12)
    assert s.dt_max == pytest.approx(0.1 * s.stable.dt, rel=1e-12)
    # frictionless: the cap mu F_n = 0 holds the tangential force at zero, so only the normal mode
    # limits the step: w = 1/m each (the force passes through the centres), omega^2 = kn * 2 / m
    smooth = DemSolver(bodies, contact=ContactParams(kn=1e5, kt=1e5, restitution=1.0), device="cpu")
    assert smooth.stable.dt == pytest.approx(2 / math.sqrt(cp.kn * 2 / m), rel=1e-12)
    assert "disk contact" in smooth.stable.reason


def test_frictionless_step_keeps_the_tangential_force_zero():
    """The frictionless limit above is safe: two disks pressed together obliquely at that step stay
    stable, their tangential springs stay at zero and the energy is conserved (no damping)."""
    r, rho = 0.01, 1000.0
    bodies = [Body(shape=Disk(r), density=rho, position=(0, 0), velocity=(0.05, 0.02)),
              Body(shape=Disk(r), density=rho, position=(0.0205, 0.004), velocity=(-0.05, 0.0), angular_velocity=3.0)]
    s = DemSolver(bodies, contact=ContactParams(kn=1e5, kt=1e5, restitution=1.0), gravity=(0, 0), device="cpu")
    e0 = s.energy()["total"]
    touched = 0
    for _ in range(400):
        s.step()
        touched += bool(s.active_contacts())
        assert not s.state.pair_ft.numpy().any()
    s.check()
    assert touched > 10  # the pair was in contact for many steps (~16 per contact at 0.1 of the limit)
    # velocity Verlet at 0.1 of the limit: the energy error of a linear contact stays ~1e-3 of it
    assert abs(s.energy()["total"] - e0) < 1e-2 * e0


# ---------------------------------------------------------------------------------------------- stepping
def test_advance_substeps_equal_explicit_steps():
    a = _granular(40)
    b = _granular(40)
    dt_outer = 3.5 * a.dt_max
    assert a.advance(dt_outer) == 4 == a.substeps(dt_outer)
    for _ in range(4):
        b.step(dt_outer / 4)
    assert a.time == pytest.approx(b.time, rel=1e-15)
    for k in ("position", "velocity", "angle", "angular_velocity"):
        assert np.array_equal(a.arrays()[k], b.arrays()[k])
    assert float(a.state.time.numpy()[0]) == pytest.approx(a.time, rel=1e-14)  # device clock = host clock


def test_save_restore_repeats_a_step_bit_for_bit():
    s = _granular(60)
    for _ in range(5):
        s.advance(2e-3)
    snap = s.new_snapshot()
    s.save(snap)
    s.advance(2e-3)
    first = s.arrays()
    ft_first = s.state.pair_ft.numpy().copy()
    s.advance(2e-3)  # move on, then go back
    s.restore(snap)
    assert s.time == pytest.approx(10e-3, rel=1e-14)
    s.advance(2e-3)
    for k, v in first.items():
        assert np.array_equal(s.arrays()[k], v), k
    assert np.array_equal(s.state.pair_ft.numpy(), ft_first)


def test_graph_replay_matches_eager_launches():
    eager = _granular(80)
    graph = _granular(80, use_graph=True)
    for _ in range(8):
        eager.advance(1e-3)
        graph.advance(1e-3)
    assert len(graph._graphs) >= 1  # the steps really ran from a captured graph
    for k in ("position", "velocity", "angle", "angular_velocity", "contact_force"):
        assert np.array_equal(eager.arrays()[k], graph.arrays()[k]), k


def test_advance_can_be_captured_whole():
    """HashGrid.build is capturable in Warp 1.19 (the grid is reserved at construction): a whole
    advance() records into one graph, which replays to the same result as eager stepping."""
    eager = _granular(50)
    s = _granular(50)
    with wp.ScopedCapture(device="cpu") as cap:
        s.advance(4 * s.dt_max)
    for _ in range(3):
        wp.capture_launch(cap.graph)
        eager.advance(4 * eager.dt_max)
    for k in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(eager.arrays()[k], s.arrays()[k]), k


# ---------------------------------------------------------------------------------------------- broad phase
def test_broad_phase_finds_every_pair_whose_bounding_circles_meet():
    s = _granular(150, seed=4, broad_phase=BroadPhase(skin=0.012, rebuild_interval=1))
    assert s.cells.active  # 150 bodies: the spatial hash
    for _ in range(3):
        s.advance(1e-3)
    x = s.arrays()["position"]
    r = s.model.bound_np
    skin = s.broad_phase.skin
    n = len(x)
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    brute = {(i, j) for i in range(n) for j in range(i + 1, n) if d[i, j] < r[i] + r[j] + skin}
    cnt = s.state.pair_count.numpy()
    pj = s.state.pair_j.numpy().reshape(n, -1)
    found = {(i, int(pj[i, k])) for i in range(n) for k in range(cnt[i])}
    assert len(brute) > 100
    assert found == brute
    assert all(np.all(np.diff(pj[i, : cnt[i]]) > 0) for i in range(n))  # rows sorted by partner


def test_all_pairs_broad_phase_equals_the_hash_grid_bitwise():
    """Few bodies test every pair instead of building the hash grid; the rows are sorted by partner
    either way, so the force sums and the trajectories are the same to the bit."""
    grid = _granular(40, seed=3, broad_phase=BroadPhase(all_pairs_below=0))
    pairs = _granular(40, seed=3)
    assert grid.cells.active and not pairs.cells.active
    for _ in range(10):
        grid.advance(2e-3)
        pairs.advance(2e-3)
    for k in ("position", "velocity", "angular_velocity", "contact_force"):
        assert np.array_equal(grid.arrays()[k], pairs.arrays()[k])
    assert np.array_equal(grid.state.pair_j.numpy(), pairs.state.pair_j.numpy())


def test_an_adaptive_dem_step_is_four_launches_and_clears_the_contact_sums():
    """The DEM step in contact is launch-bound on a GPU (a DKT contact: ~2,500 steps per coupling pass):
    drift (clearing every body's contact sums), pair search, pair forces, kick (counting the adaptive
    loop down), no memsets; the drift clears what the last step summed."""
    dem = _granular(20, seed=2)
    count = [0]
    real_launch, real_zero = wp.launch, wp.array.zero_

    def launch(*a, **kw):
        count[0] += 1
        return real_launch(*a, **kw)

    def zero(self):
        count[0] += 1
        return real_zero(self)

    wp.launch, wp.array.zero_ = launch, zero
    try:
        dem._launch_step(True, count_down=1)
    finally:
        wp.launch, wp.array.zero_ = real_launch, real_zero
    assert count[0] == 4, count[0]
    # the loose mix touches nothing yet: whatever the sums held before, a step leaves them at zero
    dem.state.contact_force.fill_(wp.vec2d(1e3, -1e3))
    dem.state.contact_torque.fill_(7.0)
    dem._launch_step(True)
    assert not np.any(dem.state.contact_force.numpy()) and not np.any(dem.state.contact_torque.numpy())


def test_serial_adaptive_pass_equals_the_launched_steps_bit_for_bit():
    """A pass of a few bodies runs in one kernel (kernels/dem_serial.py; one thread on the CPU): the same
    stages in the same order, so the trajectories, the contact sums and the pair history equal the launched steps'
    exactly (disks and polygons, walls, friction, a pass in contact and one in free flight)."""
    n = 12
    launched = _granular(n, seed=4, serial_below=0)
    serial = _granular(n, seed=4, serial_below=n)
    assert serial.serial and not launched.serial
    push = np.tile([[1.0, -2.0]], (n, 1))  # N/m, with gravity: piles the mix into a corner
    dts = [5e-3] * 30 + [1e-4]
    a, touching = _adaptive_passes(launched, dts, push)
    b, _ = _adaptive_passes(serial, dts, push)
    assert touching > 6  # the comparison covers body-body and wall contacts
    for ra, rb in zip(a, b):
        for k in ra:
            assert np.array_equal(ra[k], rb[k]), k
    for name in ("pair_count", "pair_j", "pair_ft", "wall_ft", "time", "held", "force_int"):
        assert np.array_equal(getattr(launched.state, name).numpy(), getattr(serial.state, name).numpy()), name
    assert np.array_equal(launched._loop.numpy(), serial._loop.numpy())  # [0, 0]: the loop is done
    assert launched.flags.numpy().tolist() == serial.flags.numpy().tolist() == [0, 0, 0, 0]


@pytest.mark.parametrize("overlap_lists", [True, False])
def test_split_polygon_pair_stage_equals_the_launched_steps_bit_for_bit(overlap_lists):
    """The pass's pair stage split over (pair, triangle pair) work items (the block's form for polygon scenes),
    run in one thread: the listed pairs and their triangle pairs come in the order of the launched pair
    kernel and polygon_polygon, so the trajectories and the history are the launched steps' exactly; the
    squares' and triangles' contacts with each other (4 and 3 triangles: items past a shape's count) are
    among those compared. With the overlap lists the clippings of the triangle pairs and of the polygons'
    wall triangles run in a stage after their tests, listed in the order tested, so the sums are still
    polygon_polygon's and polygon_wall's; both lists must have held entries."""
    n = 12
    launched = _granular(n, seed=4, serial_below=0)
    split = _granular(n, seed=4, serial_below=n)
    assert split._tri_max == 4 and not split.split_polygon_pairs  # one thread: off unless asked
    split.split_polygon_pairs = True
    split.overlap_lists = overlap_lists
    slots = n * split.max_pairs
    listed = {"pairs": 0, "walls": 0}
    push = np.tile([[1.0, -2.0]], (n, 1))
    dts = [5e-3] * 30 + [1e-4]
    a, _ = _adaptive_passes(launched, dts, push)
    polygon_pairs = 0
    clock = wp.zeros(2, dtype=wp.float64, device=split.device)
    split.state.fluid_force.assign(push)
    kinds = [k % 4 in (1, 3) for k in range(n)]  # granular(): shapes cycle disk, square, disk, triangle
    for ra, dt in zip(a, dts):
        clock.assign(np.array([0.0, dt]))
        split.run_adaptive(clock, 1)
        rb = split.arrays()
        for k in ra:
            assert np.array_equal(ra[k], rb[k]), k
        polygon_pairs = max(polygon_pairs, sum(kinds[i] and kinds[j] for i, j, _ in split.active_contacts()))
        lists = split._pair_list.numpy()
        listed["pairs"] = max(listed["pairs"], int(lists[1 + slots]))
        counts = split.pass_list_counts()
        assert counts["triangle pairs"] == int(lists[1 + slots]) and counts["pairs"] == int(lists[0])
        if overlap_lists:  # the wall count follows the room for the triangle pairs
            listed["walls"] = max(listed["walls"], int(lists[lists.size - 1 - split._wall_cap]))
            assert counts["wall triangles"] == int(lists[lists.size - 1 - split._wall_cap])
        else:
            assert "wall triangles" not in counts
    assert polygon_pairs >= 2, polygon_pairs
    assert (split._wall_cap > 0) == overlap_lists
    assert listed["pairs"] > 0 and (listed["walls"] > 0) == overlap_lists, listed
    for name in ("pair_count", "pair_j", "pair_ft", "pair_energy", "pair_overlap", "wall_ft", "time"):
        assert np.array_equal(getattr(launched.state, name).numpy(), getattr(split.state, name).numpy()), name


def test_overlap_list_without_room_clips_the_rest_in_the_cull(monkeypatch):
    """A list of overlapping triangle pairs with room for 2 (OVERLAP_ITEMS_MAX): the items past it are clipped
    where they are tested, so their sums come before the listed ones' and the trajectories are the launched
    steps' to the round-off that the pile's collisions amplify (the 1e-6 m of the block test below); a
    dropped item would move them by the contact's millimetres."""
    import rcfdem_warp.dem.solver as solver_module

    n = 12
    launched = _granular(n, seed=4, serial_below=0)
    monkeypatch.setattr(solver_module, "OVERLAP_ITEMS_MAX", 2)
    split = _granular(n, seed=4, serial_below=n)
    split.split_polygon_pairs = True
    slots = n * split.max_pairs
    assert split._pair_list.shape[0] == 3 + slots + 2 + split._wall_cap
    push = np.tile([[1.0, -2.0]], (n, 1))
    dts = [5e-3] * 30 + [1e-4]
    a, _ = _adaptive_passes(launched, dts, push)
    clock = wp.zeros(2, dtype=wp.float64, device=split.device)
    split.state.fluid_force.assign(push)
    most, worst = 0, 0.0
    for ra, dt in zip(a, dts):
        clock.assign(np.array([0.0, dt]))
        split.run_adaptive(clock, 1)
        most = max(most, int(split._pair_list.numpy()[1 + slots]))
        worst = max(worst, float(np.abs(ra["position"] - split.arrays()["position"]).max()))
    assert most > 2, most  # the list overflowed
    assert worst < 1e-6, worst


@pytest.mark.parametrize("threads, by_kind", [(5, False), (64, True)])
def test_block_pass_splits_the_rows_between_threads_and_equals_the_launched_steps(monkeypatch, threads, by_kind):
    """The one-kernel pass in a block of several threads (Warp's cooperative CPU blocks stand in for
    CUDA's): each stage's rows split between 5 threads (12 bodies: uneven shares), block barriers between
    the stages (64 threads: the all-pairs search split over (row, 8 partners) items, whose marks make the rows, and
    the listed triangle pairs and wall triangles clipped by separate warps). A stage that ran before another
    thread's rows of the stage it depends on were done would
    read stale poses or sums; the contact sums' atomic adds come in another order than the launched
    steps', so agreement is to round-off, amplified by the pile's collisions; an item clipped twice or not at all
    would move the bodies by the contact's millimetres."""
    n = 12
    launched = _granular(n, seed=4, serial_below=0)
    monkeypatch.setattr(wp.config, "enable_cpu_blocks", True)
    block = _granular(n, seed=4, serial_below=n, pass_threads=threads)
    assert block.serial and block.pass_threads == threads and block.split_polygon_pairs
    block.clip_by_kind = by_kind
    push = np.tile([[1.0, -2.0]], (n, 1))
    dts = [5e-3] * 30 + [1e-4]
    b, _ = _adaptive_passes(block, dts, push)
    monkeypatch.setattr(wp.config, "enable_cpu_blocks", False)
    a, touching = _adaptive_passes(launched, dts, push)
    assert touching > 6
    # the reordered sums differ by 2e-18 m after 15 passes and the pile's collisions amplify that to 3e-8 m
    # by the 31st; without the barrier after the drift the bodies end 1e-3 m apart, without the one after
    # the pair forces 4e-2 m (measured by taking each out): 1e-6 m (as the CUDA check) tells them apart
    worst = max(float(np.abs(ra["position"] - rb["position"]).max()) for ra, rb in zip(a, b))
    assert worst < 1e-6, worst
    # the rows, which the block builds from marks over (row, 8 partners) items: the launched search's, entry for entry
    counts = launched.state.pair_count.numpy()
    assert np.array_equal(counts, block.state.pair_count.numpy()) and counts.sum() > 6
    valid = np.arange(launched.max_pairs)[None, :] < counts[:, None]
    rows_a = launched.state.pair_j.numpy().reshape(n, -1)[valid]
    assert np.array_equal(rows_a, block.state.pair_j.numpy().reshape(n, -1)[valid])
    assert np.array_equal(launched.state.time.numpy(), block.state.time.numpy())
    assert block._loop.numpy().tolist() == [0, 0] and block.flags.numpy().tolist() == [0, 0, 0, 0]


def test_stage_profile_leaves_the_pass_unchanged():
    """profile_stages: the pass adds up each stage's GPU cycles (0 on the CPU, which has no counter in a kernel
    there) and the trajectory is the unprofiled one bit for bit; off, stage_cycles is empty."""
    from rcfdem_warp.kernels.dem_serial import STAGES

    n = 12
    plain = _granular(n, seed=4, serial_below=n)
    profiled = _granular(n, seed=4, serial_below=n)
    assert profiled.stage_cycles() == {}
    profiled.profile_stages()
    push = np.tile([[1.0, -2.0]], (n, 1))
    dts = [5e-3] * 5
    a, _ = _adaptive_passes(plain, dts, push)
    b, _ = _adaptive_passes(profiled, dts, push)
    for ra, rb in zip(a, b):
        for k in ra:
            assert np.array_equal(ra[k], rb[k]), k
    assert profiled.stage_cycles() == dict.fromkeys(STAGES, 0)
    profiled.profile_stages(False)
    assert profiled.stage_cycles() == {}


def test_serial_pass_is_chosen_by_body_count_and_device_and_fits_cuda_parameters():
    """The one-kernel pass on CUDA up to SERIAL_BODIES_CUDA bodies (its pair work grows as n^2), on the CPU
    up to SERIAL_BODIES_CPU, and only without the hash grid. Its parameters must fit CUDA's classic 4 KB
    kernel-parameter space: a Warp array is passed as a 56-byte struct (data, grad, shape[4],
    strides[4], ndim, flags)."""
    from rcfdem_warp.dem.solver import SERIAL_BODIES_CUDA
    from rcfdem_warp.kernels.dem_serial import dem_serial_steps

    assert _granular(8).serial is True and _granular(64).serial is True  # the CPU's default: every all-pairs scene
    assert _granular(65).serial is False  # the hash grid: launched
    assert _granular(70, serial_below=100).serial is False
    assert _granular(70, serial_below=100, broad_phase=BroadPhase(all_pairs_below=100)).serial is True
    assert SERIAL_BODIES_CUDA >= 2  # the DKT pair
    with pytest.raises(ConfigError, match="serial_below = -1"):
        _granular(4, serial_below=-1)
    # the block's threads: one on the CPU whatever is asked (but with Warp's CPU blocks, the test above); a
    # count outside 1..1024 is refused
    assert _granular(4, serial_below=4, pass_threads=64).pass_threads == 1
    # CUDA's default: a warp per 32 bodies (a DKT pair: the one warp that a one-thread block occupies too), and
    # for polygons enough threads for the triangle pairs of the pairs in contact
    from rcfdem_warp.dem.solver import POLYGON_PASS_THREADS, auto_pass_threads

    assert [auto_pass_threads(n, False) for n in (1, 2, 32, 33, 64)] == [32, 32, 32, 64, 64]
    # past a block's 1,024 threads the default stays at the most (the pass is not chosen there by default, but the
    # default is computed for every solver: 10,000 disks once failed to build, asking for 10,016 threads)
    assert auto_pass_threads(1025, False) == auto_pass_threads(10_000, False) == 1024
    assert _granular(1100).pass_threads == 1 and not _granular(1100).serial
    assert auto_pass_threads(2, True) == auto_pass_threads(64, True) == POLYGON_PASS_THREADS <= 1024
    for bad in (0, 2048, 2.0, True):
        with pytest.raises(ConfigError, match=f"pass_threads = {bad!r} is not allowed"):
            _granular(4, pass_threads=bad)

    def size(t):
        if wp.types.is_array(t):
            return 56
        if hasattr(t, "cls") and hasattr(t, "vars"):  # a wp.struct
            return sum(size(v.type) for v in t.vars.values())
        return wp.types.type_size_in_bytes(t)

    total = sum(size(a.type) for a in dem_serial_steps.adj.args)
    assert total < 4096 - 256, total  # room for Warp's launch bounds and alignment padding


def test_rebuild_interval_with_skin_gives_the_same_trajectory():
    every = _granular(80, seed=2)
    sparse = _granular(80, seed=2, broad_phase=BroadPhase(skin=0.003, rebuild_interval=5))
    for _ in range(10):
        every.advance(2e-3)
        sparse.advance(2e-3)
    sparse.check()
    # the extra candidates contribute exact zeros: the force sums, hence trajectories, agree bitwise
    for k in ("position", "velocity"):
        assert np.array_equal(every.arrays()[k], sparse.arrays()[k])


def test_stale_pair_list_is_detected():
    bodies = [Body(shape=Disk(0.01), density=1000.0, position=(0, 0), velocity=(50.0, 0.0)),
              Body(shape=Disk(0.01), density=1000.0, position=(1, 0))]
    s = DemSolver(bodies, contact=CP, gravity=(0, 0), device="cpu",
                  broad_phase=BroadPhase(skin=1e-4, rebuild_interval=50))
    s.advance(30 * s.dt_max)  # 50 m/s moves 1e-4 m in ~1 step: far past skin/2 in 30 steps
    with pytest.raises(SimulationError, match="skin"):
        s.check()


def test_slot_overflow_is_detected():
    bodies = [Body(shape=Disk(0.01), density=1000.0, position=(0.021 * k, 0)) for k in range(4)]
    s = DemSolver(bodies, contact=CP, gravity=(0, 0), device="cpu",
                  broad_phase=BroadPhase(skin=0.05, max_pairs_per_body=1))
    with pytest.raises(SimulationError, match="slots"):
        s.check()


def test_full_hash_cell_is_detected_and_names_the_setting():
    """A cell of the spatial hash that cannot hold its bodies loses candidates: flagged, not silent."""
    with pytest.raises(SimulationError, match=r"cell of the broad phase's spatial hash had \d+ bodies but holds 1; "
                                              r"raise broad_phase.cell_capacity"):
        _granular(100, broad_phase=BroadPhase(all_pairs_below=0, cell_capacity=1, skin=0.05)).check()
    _granular(100, broad_phase=BroadPhase(all_pairs_below=0, skin=0.05)).check()  # the automatic capacity holds them


def test_adaptive_pass_with_the_spatial_hash_captures_and_replays_bit_for_bit():
    """Above all_pairs_below the adaptive pass bins the bodies every DEM step inside its capture_while body
    (kernels only: Warp's HashGrid.build, which copies from host memory, is not allowed there on CUDA);
    captured and replayed it equals the eager pass."""
    n = 80
    eager, captured = _granular(n, seed=6), _granular(n, seed=6)
    assert eager.cells.active and captured.cells.active
    push = np.tile([[1.0, -2.0]], (n, 1))
    ra, touching = _adaptive_passes(eager, [4e-3] * 6, push)
    clock = wp.zeros(2, dtype=wp.float64, device="cpu")
    clock.assign(np.array([0.0, 4e-3]))
    captured.state.fluid_force.assign(push)
    with wp.ScopedCapture(device="cpu") as cap:
        captured.run_adaptive(clock, 1)
    for k in range(6):
        wp.capture_launch(cap.graph)
        for key in ra[k]:
            assert np.array_equal(ra[k][key], captured.arrays()[key]), (k, key)
    assert touching >= 8  # contacts between bodies and with walls
    captured.check()


def test_single_body_skips_the_broad_phase_and_fixed_pairs_are_not_listed():
    one = DemSolver([Body(shape=square(0.1), density=1.0, position=(0.5, 0.5))], contact=CP,
                    walls=box_walls((0, 0), (1, 1)), device="cpu")
    assert not one.cells.active and not one._pairs_enabled
    one.advance(0.01)
    assert one.arrays()["position"][0, 1] < 0.5
    wall = [Body(shape=square(0.1), density=1.0, position=(0.1 * k, 0.0), motion=Motion.FIXED) for k in range(5)]
    s = DemSolver(wall + [Body(shape=Disk(0.05), density=1.0, position=(0.2, 0.11))], contact=CP, device="cpu",
                  broad_phase=BroadPhase(skin=0.2))
    cnt = s.state.pair_count.numpy()
    pj = s.state.pair_j.numpy().reshape(len(cnt), -1)
    pairs = {(i, int(pj[i, k])) for i in range(len(cnt)) for k in range(cnt[i])}
    assert pairs and all(j == 5 for _, j in pairs)  # only pairs with the moving disk


def test_contact_history_persists_while_in_contact_and_is_dropped_on_separation():
    # a square pressed on a fixed square and pushed sideways below the Coulomb limit: it sticks
    base = Body(shape=square(0.1), density=1000.0, position=(0, 0), motion=Motion.FIXED)
    top = Body(shape=square(0.1), density=1000.0, position=(0.0, 0.1 - 2e-6))  # 12 kp d = 2 N at rest
    cp = ContactParams(kn=1e5, friction_angle=45.0, restitution=0.5)
    s = DemSolver([base, top], contact=cp, gravity=(0, 0), device="cpu")
    s.state.external_force.assign(wp.array([[0, 0], [0.5, -2.0]], dtype=wp.vec2d))
    for _ in range(20):
        s.advance(1e-3)
    ft = s.state.pair_ft.numpy()[0]
    # the spring carries the sideways push (0.5 N) across the 20+ rebuilds, below the Coulomb
    # limit mu * 2 N; n = +y, t = perp(n) = -x, and the force on the top body is ft t = -0.5 x
    assert 0.3 < ft < 1.0
    s.state.external_force.assign(wp.array([[0, 0], [0.0, 50.0]], dtype=wp.vec2d))  # pull it away
    for _ in range(30):
        s.advance(1e-3)
    assert s.arrays()["position"][1, 1] > 0.101  # 50 N on 10 kg/m for 30 ms: ~2 mm
    assert not s.active_contacts()
    assert np.all(s.state.pair_ft.numpy()[: s.max_pairs] == 0.0)  # forgotten once separated
