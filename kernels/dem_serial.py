"""Every DEM step of an adaptive pass in one kernel of one thread block (device code), for scenes of a
few tens of bodies.

A contact of stiff springs inside a fluid step needs thousands of DEM steps (the DKT pair pressed
together: ~1,100 per coupling pass at D/25.6; a 64-disk bed at 480²: 40-190 per pass). Launched stage
by stage, each step is four tiny kernels, and on a GPU their launch cost, not their work, sets the
time. ``dem_serial_steps`` runs ``loop[1]`` steps of the same stages as ``DemSolver._launch_step``
(drift, all-pairs broad phase, pair forces, kick; the functions the stage kernels call) in one block:
thread ``lane`` of ``nt`` takes the rows lane, lane + nt, ... of each stage, with block barriers
between the stages (a stage reads what the others' rows wrote). With one thread that is every row in
order, so on the CPU (always one thread) the result is bit for bit the launched one; with more the
contact sums' atomic adds come in any order, as in the launched pair kernel. In polygon scenes a
thread's share of the pair stage would be every triangle pair of its rows' pairs (16 clippings for two
squares; the 64-square bed at 480² took ~0.3-0.5 ms per DEM step in a 64-thread block on an H200); there the
stage is split so that each thread takes (pair, triangle pair) work items (``tri_max``,
kernels/dem_contact.py), and the items that may overlap, with the polygons' wall triangles (``wall_cap``), are
listed and clipped in a stage of their own, where a warp's threads take the costly path together. Where a
thread's share of (row, 8 partners) work items tests fewer partners than the longest row (body 0's n - 1), the
all-pairs search is split too: the items mark their candidates (kernels/dem_broadphase.py mark_candidates) and
each row is read from its marks in the launched search's order (rows_from_marks).

Its parameters are the union of the four stages' (~65 arrays, ~3.8 KB): CUDA's classic limit for a
kernel's parameters is 4 KB (32 KB from CUDA 12.1 on Volta and later); tests/test_dem_solver.py
checks the size.
"""

import warp as wp

from .dem_broadphase import BROAD_CHUNK, find_pairs_rows, mark_candidates, rows_from_marks
from .dem_cells import CellGrid
from .dem_contact import (ContactParams, ShapeTable, add_overlapping_triangles, add_wall_triangle, clear_sums,
                          cull_triangle_pair, cull_wall_triangles, finish_listed_pair, list_pair_rows, pair_forces_rows)
from .dem_integrate import Prescribed, clear_contact_sums, drift_bodies, kick_bodies
from .linalg import block_barrier

wp.set_module_options({"enable_backward": False})

STAGES = ("clear and drift", "broad phase", "list pairs", "cull", "clip", "pair forces", "kick", "clock")
"""The stages whose cycles ``dem_serial_steps`` adds up in ``stage_clock`` (when it has room for them)."""
N_STAGES = wp.constant(len(STAGES))


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return clock64();
#else
return 0;
#endif
""")
def device_clock() -> wp.int64:
    """The SM's cycle counter on CUDA (clock64), 0 on the CPU."""
    ...


@wp.func
def add_stage_cycles(stage_clock: wp.array(dtype=wp.int64), stage: int, since: wp.int64) -> wp.int64:
    """Lane 0 after a barrier: the cycles since ``since`` added to ``stage``'s entry; the clock now."""
    now = device_clock()
    stage_clock[stage] = stage_clock[stage] + (now - since)
    return now


@wp.func
def clip_lanes(lane: int, nt: int, n_pairs: int, n_walls: int, by_kind: int):
    """Lane's first item and stride among the listed triangle pairs, then among the wall triangles. In turn: the
    items as one sequence, the pairs first, lane k of nt taking k, k + nt, ... (in one thread every item in list
    order). By kind (by_kind != 0, two warps or more, both kinds listed): the warps split between the two in
    proportion to their items, so that no warp runs both clippings, one after the other, for its threads."""
    t0 = lane
    t_step = nt
    w0 = ((lane - n_pairs) % nt + nt) % nt  # (Warp's % keeps the sign of lane - n_pairs)
    w_step = nt
    n_warps = nt // 32
    if by_kind != 0 and n_warps >= 2 and n_pairs > 0 and n_walls > 0:
        pair_warps = wp.clamp((n_warps * n_pairs + (n_pairs + n_walls) // 2) // (n_pairs + n_walls), 1, n_warps - 1)
        pair_lanes = 32 * pair_warps
        t_step = pair_lanes
        w_step = nt - pair_lanes
        if lane < pair_lanes:
            w0 = n_walls
        else:
            t0 = n_pairs
            w0 = lane - pair_lanes
    return t0, t_step, w0, w_step


@wp.kernel
def dem_serial_steps(
    n_bodies: int,
    n_moving: int,
    moving_ids: wp.array(dtype=wp.int32),
    n_dyn: int,
    dyn_ids: wp.array(dtype=wp.int32),
    pairs_enabled: int,
    max_pairs: int,
    tri_max: int,
    clip_by_kind: int,
    wall_cap: int,
    skin: wp.float64,
    period: wp.vec2d,
    gravity: wp.vec2d,
    params: ContactParams,
    wall_params: ContactParams,
    # Model:
    shapes: ShapeTable,
    shape_id: wp.array(dtype=wp.int32),
    bound_radius: wp.array(dtype=wp.float64),
    motion: wp.array(dtype=wp.int32),
    mass: wp.array(dtype=wp.float64),
    inv_mass: wp.array(dtype=wp.float64),
    inv_inertia: wp.array(dtype=wp.float64),
    presc_index: wp.array(dtype=wp.int32),
    presc: wp.array(dtype=Prescribed),
    release: wp.array(dtype=wp.float64),
    damping: wp.array(dtype=wp.float64),
    angular_damping: wp.array(dtype=wp.float64),
    mount_anchor: wp.array(dtype=wp.vec2d),
    mount_k: wp.array(dtype=wp.vec2d),
    mount_c: wp.array(dtype=wp.vec2d),
    n_walls: int,
    wall_point: wp.array(dtype=wp.vec2d),
    wall_normal: wp.array(dtype=wp.vec2d),
    dt: wp.array(dtype=wp.float64),
    # Inputs:
    fluid_force: wp.array(dtype=wp.vec2d),
    fluid_torque: wp.array(dtype=wp.float64),
    external_force: wp.array(dtype=wp.vec2d),
    external_torque: wp.array(dtype=wp.float64),
    # State in/out:
    time: wp.array(dtype=wp.float64),
    x: wp.array(dtype=wp.vec2d),
    theta: wp.array(dtype=wp.float64),
    v: wp.array(dtype=wp.vec2d),
    omega: wp.array(dtype=wp.float64),
    force_int: wp.array(dtype=wp.vec2d),
    torque_int: wp.array(dtype=wp.float64),
    pair_count: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    pair_ft: wp.array(dtype=wp.float64),
    wall_ft: wp.array(dtype=wp.float64),
    # Out (and scratch):
    x_build: wp.array(dtype=wp.vec2d),
    held: wp.array(dtype=wp.int32),
    new_count: wp.array(dtype=wp.int32),
    new_pair: wp.array(dtype=wp.int32),
    new_ft: wp.array(dtype=wp.float64),
    pair_energy: wp.array(dtype=wp.float64),
    pair_overlap: wp.array(dtype=wp.float64),
    contact_force: wp.array(dtype=wp.vec2d),
    contact_torque: wp.array(dtype=wp.float64),
    wall_energy: wp.array(dtype=wp.float64),
    wall_overlap: wp.array(dtype=wp.float64),
    force: wp.array(dtype=wp.vec2d),
    torque: wp.array(dtype=wp.float64),
    flags: wp.array(dtype=wp.int32),
    loop: wp.array(dtype=wp.int32),
    pair_list: wp.array(dtype=wp.int32),
    pair_sums: wp.array(dtype=wp.float64),
    body_rot: wp.array(dtype=wp.vec2d),
    stage_clock: wp.array(dtype=wp.int64),
):
    """loop[1] DEM steps of size dt[0] (dem_choose_substeps set both); the pair list rebuilt every
    step from all pairs; loop = [0, 0] at the end, as the launched loop leaves it. One thread block
    (launch_tiled, dim 1). tri_max > 0: the pair stage split over (pair, triangle pair) work items
    (kernels/dem_contact.py, list_pair_rows; tri_max the most contact triangles of a shape), with
    pair_list (the counts, the listed pair slots, the overlapping triangle pairs and, wall_cap > 0, the wall
    triangles: the layout below), pair_sums (OVERLAP_SUMS per slot, then per body and wall) and body_rot (per
    body) its scratch; 0: one row per thread. clip_by_kind != 0 (and at least two warps): the listed triangle pairs
    and wall triangles are clipped by separate warps (clip_lanes), else every lane takes the next item. stage_clock with
    len(STAGES) entries: lane 0 adds each stage's cycles (to its barrier) to its entry (a profile; shorter: none)."""
    _blk, lane = wp.tid()
    nt = wp.block_dim()
    bar = wp.tile_zeros(shape=1, dtype=wp.float64, storage="shared")
    h = dt[0]
    steps = loop[1]
    no_stale_check = wp.float64(-1.0)
    all_pairs = CellGrid()  # inactive: every pair is tested
    all_pairs.active = 0
    # pair_list: [listed count, the n_slots listed pairs, overlapping count, tri_cap overlapping triangle pairs,
    # wall count, wall_cap wall triangles]; pair_sums: an accumulator per pair slot, then one per body and wall
    # ... then, in a block of more than one thread, the all-pairs search's marks (mark_candidates)
    n_chunks = (n_bodies + BROAD_CHUNK - 1) // BROAD_CHUNK
    n_marks = 0
    if nt > 1:
        n_marks = n_bodies * n_chunks
    marks_at = pair_list.shape[0] - n_marks
    # split where a thread's share of the marks tests fewer partners than the longest row (row 0: n - 1)
    split_search = n_marks > 0 and (n_marks + nt - 1) // nt * BROAD_CHUNK < n_bodies - 1
    n_slots = 0
    if tri_max > 0:
        n_slots = n_bodies * max_pairs
    tri_cap = pair_list.shape[0] - 3 - n_slots - wall_cap - n_marks
    walls_at = 2 + n_slots + tri_cap
    summed_walls = -1  # kick_bodies' polygon walls: polygon_wall there
    if wall_cap > 0 and pairs_enabled != 0 and tri_max > 0:  # (the walls' triangles are listed in the pair stage)
        summed_walls = n_slots
    clocked = lane == 0 and stage_clock.shape[0] >= N_STAGES
    t = device_clock()
    for _step in range(steps):
        for b in range(lane, n_bodies, nt):
            clear_contact_sums(b, b + 1, contact_force, contact_torque)
            if summed_walls >= 0:
                clear_sums(pair_sums, n_slots + b * n_walls, n_slots + (b + 1) * n_walls)
        if lane == 0 and tri_max > 0:
            # the counts are read after this step's listings; the last step's readers are behind barriers
            pair_list[0] = 0
            pair_list[1 + n_slots] = 0
            if summed_walls >= 0:
                pair_list[walls_at] = 0
        for k in range(lane, n_moving, nt):
            drift_bodies(k, k + 1, moving_ids, motion, inv_mass, inv_inertia, presc_index, presc, release, h, time,
                         no_stale_check, force_int, torque_int, fluid_force, fluid_torque, external_force,
                         external_torque, x_build, x, theta, v, omega, held, flags)
        block_barrier(bar)  # every pose drifted and every contact sum cleared
        if clocked:
            t = add_stage_cycles(stage_clock, 0, t)
        if pairs_enabled != 0:
            if split_search:  # the rows' tests split over threads (body 0's 63 in turn were the stage's time)
                for w in range(lane, n_bodies * n_chunks, nt):
                    mark_candidates(w, n_chunks, n_bodies, skin, bound_radius, inv_mass, x, pair_list, marks_at, period)
                block_barrier(bar)
                for i in range(lane, n_bodies, nt):
                    rows_from_marks(i, n_chunks, max_pairs, pair_list, marks_at, x, pair_count, pair_j, pair_ft,
                                    new_count, new_pair, new_ft, x_build, flags)
            else:
                for i in range(lane, n_bodies, nt):
                    find_pairs_rows(i, i + 1, n_bodies, max_pairs, all_pairs, wp.float64(0.0), skin, bound_radius,
                                    inv_mass, x, pair_count, pair_j, pair_ft, new_count, new_pair, new_ft, x_build,
                                    flags, period)
            block_barrier(bar)
            if clocked:
                t = add_stage_cycles(stage_clock, 1, t)
            if tri_max == 0:
                for i in range(lane, n_bodies, nt):
                    pair_forces_rows(i, i + 1, max_pairs, shapes, shape_id, inv_mass, params, h, x, theta, v, omega,
                                     new_count, new_pair, new_ft, pair_count, pair_j, pair_ft, pair_energy,
                                     pair_overlap, contact_force, contact_torque, period)
            else:
                for i in range(lane, n_bodies, nt):
                    list_pair_rows(i, max_pairs, theta, new_count, pair_count, pair_list, pair_sums, body_rot)
                block_barrier(bar)  # every candidate listed, its sums zeroed, every body's cos and sin
                if clocked:
                    t = add_stage_cycles(stage_clock, 2, t)
                n_listed = pair_list[0]
                for w in range(lane, n_listed * tri_max * tri_max, nt):
                    cull_triangle_pair(w, tri_max, max_pairs, n_slots, tri_cap, shapes, shape_id, x, body_rot,
                                       new_pair, pair_list, pair_sums, period)
                if summed_walls >= 0:
                    for k in range(lane, n_dyn, nt):
                        cull_wall_triangles(dyn_ids[k], tri_max, walls_at, shapes, shape_id, n_walls, wall_point,
                                            wall_normal, x, body_rot, pair_list)
                block_barrier(bar)  # every triangle pair that may overlap and every wall triangle listed
                if clocked:
                    t = add_stage_cycles(stage_clock, 3, t)
                n_overlapping = wp.min(pair_list[1 + n_slots], tri_cap)
                n_wall_items = 0
                if summed_walls >= 0:
                    n_wall_items = pair_list[walls_at]
                t0, t_step, w0, w_step = clip_lanes(lane, nt, n_overlapping, n_wall_items, clip_by_kind)
                for e in range(t0, n_overlapping, t_step):
                    add_overlapping_triangles(e, tri_max, max_pairs, n_slots, shapes, shape_id, x, body_rot, new_pair,
                                              pair_list, pair_sums, period)
                for e in range(w0, n_wall_items, w_step):
                    add_wall_triangle(e, tri_max, walls_at, n_slots, shapes, shape_id, n_walls, wall_point,
                                      wall_normal, x, body_rot, pair_list, pair_sums)
                block_barrier(bar)  # every overlap added to its pair's or wall's sums
                if clocked:
                    t = add_stage_cycles(stage_clock, 4, t)
                for k in range(lane, n_listed, nt):
                    finish_listed_pair(k, max_pairs, shapes, shape_id, inv_mass, params, h, x, theta, v, omega,
                                       new_pair, new_ft, pair_list, pair_sums, pair_j, pair_ft, pair_energy,
                                       pair_overlap, contact_force, contact_torque, period)
            block_barrier(bar)  # every pair's force added to both bodies' sums
            if clocked:
                t = add_stage_cycles(stage_clock, 5, t)
        for k in range(lane, n_dyn, nt):
            kick_bodies(k, k + 1, dyn_ids, wp.float64(0.5), shapes, shape_id, mass, inv_mass, inv_inertia, damping,
                        angular_damping, mount_anchor, mount_k, mount_c, held, gravity, wall_params, n_walls,
                        wall_point, wall_normal, h, x, theta, fluid_force, fluid_torque, external_force,
                        external_torque, v, omega, contact_force, contact_torque, wall_ft, wall_energy, wall_overlap,
                        force, torque, force_int, torque_int, flags, pair_sums, summed_walls)
        block_barrier(bar)  # every body kicked before the next step clears its sums
        if clocked:
            t = add_stage_cycles(stage_clock, 6, t)
        if lane == 0:
            time[0] = time[0] + h
        block_barrier(bar)
        if clocked:
            t = add_stage_cycles(stage_clock, 7, t)
    if lane == 0:
        loop[1] = 0
        loop[0] = 0
