"""Fluid-only validation cases: Taylor-Green, cavity, Poiseuille, Couette, graph capture."""

from __future__ import annotations

import math
import time

import numpy as np

from ..scene import TimeSettings
from ..scenes.fluid import couette as couette_scene
from ..scenes.fluid import lid_driven_cavity
from ..scenes.fluid import poiseuille as poiseuille_scene
from ..scenes.fluid import taylor_green as taylor_green_scene
from ..simulation import Simulation
from .references import GHIA_U, GHIA_V, GHIA_X, GHIA_Y, XLB_PEER, cubic_interp
from .report import Report, observed_orders


def _tg_errors(n: int, dt: float, end_time: float, nu: float, device: str):
    """Max errors of u and of the step-end pressure against the exact Taylor-Green solution."""
    sc = taylor_green_scene(n=n, nu=nu, end_time=end_time, dt=dt)
    sim = Simulation(sc, device=device, write_outputs=False)
    sim.run(whole=True)
    f = sim.stepper.fluid
    (xu, yu), _ = f.face_coordinates()
    Xu, Yu = np.meshgrid(xu, yu, indexing="ij")
    xc, yc = sim.stepper.grid.ax.centres, sim.stepper.grid.ay.centres
    Xc, Yc = np.meshgrid(xc, yc, indexing="ij")
    F = math.exp(-2 * nu * sim.t)
    u_exact = -np.cos(Xu) * np.sin(Yu) * F
    p_exact = -0.25 * (np.cos(2 * Xc) + np.cos(2 * Yc)) * F * F
    p = f.pressure_at_step_end()
    eu = float(np.abs(f.interior("u") - u_exact).max())
    ep = float(np.abs((p - p.mean()) - (p_exact - p_exact.mean())).max())
    return eu, ep, f, sim


def taylor_green(device: str = "cpu", quick: bool = False, nu: float = 0.1, end_time: float = 1.0) -> Report:
    """Observed orders of u and p in space (small dt) and in time (fixed grid, against a fine-dt run)."""
    rep = Report(case="taylor-green", title="Taylor-Green vortex, periodic [0, 2pi]^2", device=device,
                 parameters={"nu": nu, "end_time": end_time, "precision": "float64", "quick": quick})
    ns = [16, 32, 64] if quick else [32, 64, 128]
    rows, eus, eps = [], [], []
    for n in ns:
        dt = 0.02 * (16 / n) ** 2  # temporal error (~1e-5 dt^2-scaled) far below the spatial error at each n
        t0 = time.perf_counter()
        eu, ep, _, _ = _tg_errors(n, dt, end_time, nu, device)
        eus.append(eu)
        eps.append(ep)
        rows.append([n, dt, eu, ep, time.perf_counter() - t0])
    hs = [2 * math.pi / n for n in ns]
    ou, op = observed_orders(hs, eus), observed_orders(hs, eps)
    rep.table("space: errors at t = end_time", ["n", "dt", "max abs(u - u_exact)", "max abs(p - p_exact)", "wall s"], rows)
    # the contract: second order (>= 1.9) on the finest pair
    rep.check("space order of u", ou[-1], 1.9, kind="min", note=f"orders {', '.join(f'{o:.2f}' for o in ou)}")
    rep.check("space order of p", op[-1], 1.9, kind="min", note=f"orders {', '.join(f'{o:.2f}' for o in op)}")

    n = 32 if quick else 64
    dts = [0.04, 0.02, 0.01, 0.005]
    dt_ref = dts[-1] / 8  # its temporal error is 1/64 of the finest run's: changes the last order by < 0.03
    _, _, fref, _ = _tg_errors(n, dt_ref, end_time, nu, device)
    u_ref, p_ref = fref.interior("u"), fref.pressure_at_step_end()
    rows, eus, eps = [], [], []
    for dt in dts:
        _, _, f, _ = _tg_errors(n, dt, end_time, nu, device)
        p = f.pressure_at_step_end()
        eu = float(np.abs(f.interior("u") - u_ref).max())
        ep = float(np.abs((p - p.mean()) - (p_ref - p_ref.mean())).max())
        eus.append(eu)
        eps.append(ep)
        rows.append([dt, eu, ep])
    ou, op = observed_orders(dts, eus), observed_orders(dts, eps)
    rep.table(f"time: differences from a dt = {dt_ref:g} run on {n}^2", ["dt", "max abs(u - u_ref)", "max abs(p - p_ref)"], rows)
    rep.check("time order of u", ou[-1], 1.9, kind="min", note=f"orders {', '.join(f'{o:.2f}' for o in ou)}")
    rep.check("time order of p", op[-1], 1.9, kind="min", note=f"orders {', '.join(f'{o:.2f}' for o in op)}")
    rep.notes.append("The incremental pressure is centred at t^{n+1/2}; it is extrapolated to the step end with the "
                     "last increment (FluidSolver.pressure_at_step_end) before comparing with p(t).")
    return rep


def cavity_profiles(sim) -> tuple[np.ndarray, np.ndarray]:
    """u along x = 0.5 at Ghia's y, v along y = 0.5 at Ghia's x (cubic interpolation, walls included)."""
    f = sim.stepper.fluid
    g = sim.stepper.grid
    n = g.nx
    lid = sim.scene.boundaries.top.speed
    u = f.interior("u")[n // 2, :]  # x-face n/2 lies on x = 0.5 (n even)
    v = f.interior("v")[:, g.ny // 2]
    yy = np.concatenate([[0.0], g.ay.centres, [1.0]])
    uu = np.concatenate([[0.0], u, [lid]]) / lid
    xx = np.concatenate([[0.0], g.ax.centres, [1.0]])
    vv = np.concatenate([[0.0], v, [0.0]]) / lid
    return cubic_interp(yy, uu, GHIA_Y), cubic_interp(xx, vv, GHIA_X)


def run_cavity(re: float, n: int, device: str, precision: str = "float32", end_time: float | None = None,
               pressure: str = "auto", steady_tolerance: float | None = 1e-4, diffusion: str = "crank_nicolson",
               momentum_solver: str = "auto"):
    sc = lid_driven_cavity(re=re, n=n, precision=precision, end_time=end_time, pressure=pressure,
                           steady_tolerance=steady_tolerance, diffusion=diffusion, momentum_solver=momentum_solver)
    sim = Simulation(sc, device=device, write_outputs=False)
    t0 = time.perf_counter()
    summary = sim.run(whole=True)
    wall = time.perf_counter() - t0
    ug, vg = cavity_profiles(sim)
    ref_u, ref_v = np.array(GHIA_U[int(re)]), np.array(GHIA_V[int(re)])
    eu = float(np.nanmax(np.abs(ug - ref_u)))
    ev = float(np.nanmax(np.abs(vg - ref_v)))
    return eu, ev, wall, summary, sim


# honest targets per Reynolds number at 128^2 (max deviation from Ghia, fraction of the lid speed)
CAVITY_TARGETS = {100: 0.02, 400: 0.03, 1000: 0.04}


def cavity(device: str = "cpu", quick: bool = False, re: float = 100, n: int | None = None,
           precision: str = "float32") -> Report:
    re = int(re)
    if re not in GHIA_U:
        from ..errors import ConfigError

        raise ConfigError(f"re = {re} is not allowed: the Ghia tables are for Re 100, 400, 1000")
    n = n or (32 if quick else 128)
    rep = Report(case="cavity", title=f"Lid-driven cavity, Re = {re}, {n} x {n}", device=device,
                 parameters={"re": re, "n": n, "precision": precision, "quick": quick})
    eu, ev, wall, summary, sim = run_cavity(re, n, device, precision)
    tol = CAVITY_TARGETS[re] if n >= 128 else max(CAVITY_TARGETS[re], 0.02 if re == 100 else 0.1)
    rep.check("max abs(u - u_Ghia) along x = 0.5", eu, 0.0, tolerance=tol, note=f"at {n}^2 (target {tol} of the lid speed)")
    rep.check("max |v - v_Ghia| along y = 0.5", ev, 0.0, tolerance=tol, note=f"at {n}^2")
    rep.check("divergence-free", summary.final.get("max_divergence", 0.0), 1e-3, kind="max",
              note="max |div u| at the end (pressure solver tol 1e-5)")
    rep.table("run", ["status", "t_end", "steps", "wall s", "cell-steps/s"],
              [[summary.status, summary.time, summary.iterations, wall, n * n * summary.iterations / wall]])
    peer = XLB_PEER.get(re)
    if peer:
        rep.notes.append(f"Peer (XLB, LBM on Warp fp32, 2-core machine): {peer['u_error']} at {peer['n']}^2 in "
                         f"{peer['wall_time']} s; this run: {eu:.4f} in {wall:.1f} s on {device}.")
    return rep


def _steady_channel(kind: str, device: str, quick: bool) -> Report:
    n = 8 if quick else 32
    make = poiseuille_scene if kind == "poiseuille" else couette_scene
    sc = make(n=n)
    nu, h = sc.fluid.kinematic_viscosity, sc.metadata["height"]
    tau = h * h / nu
    # CN with dt = 0.05 tau: the slowest mode decays by ~0.6 per step, the stiffest by ~(1 - 2/(lambda dt)):
    # 60 tau is enough to reach round-off for n <= 32
    sc = sc.with_changes(time=TimeSettings(end_time=60 * tau, cfl=0.5, dt_max=0.05 * tau))
    sim = Simulation(sc, device=device, write_outputs=False)
    summary = sim.run(whole=True)
    f = sim.stepper.fluid
    y = sim.stepper.grid.ay.centres
    u = f.interior("u")
    if kind == "poiseuille":
        G = -sc.metadata["dpdx"]
        exact = G / (2 * sc.fluid.viscosity) * y * (h - y)
        title = "Plane Poiseuille flow (periodic in x, body-force driven)"
    else:
        exact = sc.metadata["wall_speed"] * y / h
        title = "Plane Couette flow (periodic in x, moving top wall)"
    err = float(np.abs(u - exact[None, :]).max() / np.abs(exact).max())
    rep = Report(case=kind, title=title, device=device, parameters={"n": n, "precision": "float64", "quick": quick})
    # float64 round-off of a discrete steady state reached by ~10^3 steps: a few hundred ulps
    rep.check("max relative error of u", err, 0.0, tolerance=1e-12, note="the quadratic wall closure is exact for this profile")
    rep.check("max |v|", float(np.abs(f.interior("v")).max()), 1e-12, kind="max")
    rep.table("run", ["steps", "t_end / tau"], [[summary.iterations, summary.time / tau]])
    return rep


def poiseuille(device: str = "cpu", quick: bool = False) -> Report:
    rep = _steady_channel("poiseuille", device, quick)
    _inlet_outlet_channel(rep, device, quick)
    return rep


def _inlet_outlet_channel(rep: Report, device: str, quick: bool) -> None:
    """Parabolic inlet, convective outflow, no-slip walls: the parabola must persist exactly and the
    pressure gradient be -8 mu U / h^2 (fully developed flow)."""
    from ..grid import GridSpec, StretchedAxis, UniformAxis

    n = 8 if quick else 16
    U, h, length, mu = 1.0, 1.0, 4.0, 0.1
    for label, gx in (("", UniformAxis(lo=0.0, hi=length, cells=4 * n)),
                      (" (stretched x)", StretchedAxis(lo=0.0, hi=length, core_lo=1.5, core_hi=2.5, h=h / n,
                                                       max_ratio=1.1))):
        _one_channel(rep, device, label, GridSpec(x=gx, y=UniformAxis(lo=0.0, hi=h, cells=n)), U, h, mu)


def _one_channel(rep, device, label, grid, U, h, mu) -> None:
    from ..boundary import Boundaries, inlet, outflow, wall
    from ..fluid import FluidProperties, FluidSettings
    from ..linsolve import SolverSettings
    from ..scene import Scene

    sc = Scene(name="channel", grid=grid, fluid=FluidProperties(density=1.0, viscosity=mu),
               boundaries=Boundaries(left=inlet(U, "parabolic"), right=outflow("convective"), bottom=wall(), top=wall()),
               numerics=FluidSettings(pressure=SolverSettings(kind="auto", tol=1e-12), momentum_tol=1e-13),
               time=TimeSettings(end_time=40.0 * h * h / mu, cfl=0.5), precision="float64")
    sim = Simulation(sc, device=device, write_outputs=False)
    sim.run(whole=True)
    f = sim.stepper.fluid
    g = sim.stepper.grid
    y = g.ay.centres
    exact = U * 4 * y * (h - y) / h**2
    u = f.interior("u")
    err = float(np.abs(u - exact[None, :]).max())
    p = f.pressure_at_step_end()
    dpdx = np.diff(p, axis=0) / np.diff(g.ax.centres)[:, None]
    gerr = float(np.abs(dpdx - (-8 * mu * U / h**2)).max() / (8 * mu * U / h**2))
    # the run starts from rest: after 40 viscous times every transient has decayed to round-off
    rep.check(f"inlet/outflow channel{label}: max |u - parabola| / U", err / U, 0.0, tolerance=1e-10,
              note="parabolic inlet, convective outflow: fully developed everywhere")
    rep.check(f"inlet/outflow channel{label}: relative error of dp/dx", gerr, 0.0, tolerance=1e-9,
              note="-8 mu U / h^2")


def couette(device: str = "cpu", quick: bool = False) -> Report:
    return _steady_channel("couette", device, quick)


def graph_capture(device: str = "cpu", quick: bool = False) -> Report:
    """Run the same cavity twice, eager and from a captured graph: the fields must agree bit for bit."""
    rep = Report(case="graph-capture", title="Captured step reproduces the eager step", device=device,
                 parameters={"quick": quick})
    out = {}
    for capture in (False, True):
        sc = lid_driven_cavity(re=100, n=16 if quick else 64, end_time=0.5 if quick else 2.0, steady_tolerance=None)
        sim = Simulation(sc, device=device, write_outputs=False, capture=capture)
        t0 = time.perf_counter()
        summary = sim.run(whole=True)
        out[capture] = (sim.stepper.fluid.interior("u"), sim.stepper.fluid.interior("p"), summary.iterations,
                        time.perf_counter() - t0, bool(sim._graphs))
    du = float(np.abs(out[True][0] - out[False][0]).max())
    dp = float(np.abs(out[True][1] - out[False][1]).max())
    rep.check("graph was captured", float(out[True][4]), 1.0, kind="min")
    rep.check("max |u_graph - u_eager|", du, 0.0, tolerance=0.0, note="same kernels, same order: bitwise equal")
    rep.check("max |p_graph - p_eager|", dp, 0.0, tolerance=0.0)
    rep.table("timing", ["mode", "steps", "wall s"], [["eager", out[False][2], out[False][3]],
                                                      ["graph", out[True][2], out[True][3]]])
    return rep
