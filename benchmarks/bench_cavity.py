"""Speed against error on the lid-driven cavity, compared with the XLB peer (LBM on Warp, fp32).

For each Reynolds number and grid: run to steady state (relative kinetic-energy rate below 1e-4 per
unit time, or the end time), then report wall time, steps, and the max deviation of u (along
x = 0.5) and v (along y = 0.5) from Ghia, Ghia & Shin (1982), in units of the lid speed.

    python benchmarks/bench_cavity.py --re 100 --sizes 32 48 64 96 128 --markdown out.md

``--solvers auto iterative`` compares, case by case in one run, the default solves (``auto``: on a uniform
grid the exact ones by FFT and tridiagonal lines, docs/fluid.md) with MGPCG (tol 1e-5) and CG (``iterative``).
"""

from __future__ import annotations

import argparse
import logging

import warp as wp

wp.config.log_level = logging.WARNING


def main(argv=None):
    from rcfdem_warp.validation.fluid import run_cavity
    from rcfdem_warp.validation.references import XLB_PEER

    p = argparse.ArgumentParser()
    p.add_argument("--re", type=float, nargs="+", default=[100])
    p.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128])
    p.add_argument("--device", default="cpu")
    p.add_argument("--precision", default="float32")
    p.add_argument("--end-time", type=float, default=None)
    p.add_argument("--diffusion", default="crank_nicolson", choices=["crank_nicolson", "explicit"])
    p.add_argument("--solvers", nargs="+", default=["auto"], choices=["auto", "iterative"])
    p.add_argument("--markdown")
    args = p.parse_args(argv)
    dev = wp.get_device(args.device)
    rows = []
    for re in args.re:
        for n in args.sizes:
            for solvers in args.solvers:
                kinds = {"pressure": "mgpcg", "momentum_solver": "cg"} if solvers == "iterative" else {}
                eu, ev, wall, summary, sim = run_cavity(re, n, args.device, args.precision, end_time=args.end_time,
                                                        diffusion=args.diffusion, **kinds)
                rows.append((re, n, solvers, summary.iterations, summary.time, summary.status, wall, eu, ev))
                print(f"Re {re:g} {n}^2, {solvers} solves: {summary.iterations} steps to t = {summary.time:.1f} "
                      f"({summary.status}) in {wall:.1f} s; max |u - Ghia| = {eu:.4f}, max |v - Ghia| = {ev:.4f}",
                      flush=True)
    lines = [f"Device: {dev} ({'CPU, Warp single-threaded backend' if dev.is_cpu else dev.name}); {args.precision}; "
             f"central differences, AB2 + {args.diffusion} diffusion; solves: auto (the defaults) or iterative "
             "(MGPCG pressure to tol 1e-5, CG momentum); run to steady state "
             "(relative kinetic-energy rate < 1e-4 per unit time) or the end time; wall time includes the "
             "graph capture but not kernel compilation.", "",
             "| Re | grid | solves | steps | t_end | wall s | max dev. u | max dev. v | XLB (128², fp32): dev. u, wall s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for re, n, solvers, it, t, status, wall, eu, ev in rows:
        peer = XLB_PEER.get(int(re))
        ps = f"{peer['u_error']}, {peer['wall_time']}" if peer else "-"
        lines.append(f"| {re:g} | {n}² | {solvers} | {it} | {t:.1f}{'' if status == 'steady' else ' (end)'} | {wall:.1f} | "
                     f"{eu:.4f} | {ev:.4f} | {ps} |")
    table = "\n".join(lines) + "\n"
    print(table)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(table)


if __name__ == "__main__":
    main()
