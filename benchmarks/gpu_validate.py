"""Run several validation cases in one process (one kernel compilation) on a device.

    python benchmarks/gpu_validate.py --device cuda graph-capture taylor-green cavity
    python benchmarks/gpu_validate.py --device cuda --full --out $OUT sedimentation:resolutions=48 dkt:resolutions=25.6

A case may carry parameters after a colon (``name:key=value;key=value``, as ``-p`` of ``rcfdem validate``);
with ``--out`` each report (and, for the coupled cases, the per-step records) goes to OUT/<name>.
``--dem-pass BODIES THREADS`` sets the CUDA defaults of the DEM's one-kernel adaptive pass for the run
(``rcfdem_warp.dem.solver`` ``SERIAL_BODIES_CUDA``, ``PASS_THREADS_CUDA``; docs/dem.md); ``--no-overlap-lists``
turns off that pass's overlap lists (``OVERLAP_LISTS``).
"""

import argparse
import logging
import os
import sys
import time

import warp as wp

wp.config.log_level = logging.WARNING


def _case(spec: str):
    from rcfdem_warp.cli import _parse_value

    name, _, rest = spec.partition(":")
    params = {}
    for item in filter(None, rest.split(";")):
        k, _, v = item.partition("=")
        params[k.strip()] = _parse_value(v.strip())
    return name, params


def main(argv=None) -> int:
    from rcfdem_warp.validation import run_case

    p = argparse.ArgumentParser()
    p.add_argument("--device", default="cuda")
    p.add_argument("--full", action="store_true")
    p.add_argument("--out", help="write each report to OUT/<case>")
    p.add_argument("--dem-pass", nargs=2, type=int, metavar=("BODIES", "THREADS"))
    p.add_argument("--no-overlap-lists", action="store_true")
    p.add_argument("cases", nargs="+")
    args = p.parse_args(argv)
    if args.dem_pass:
        from rcfdem_warp.dem import solver

        solver.SERIAL_BODIES_CUDA, solver.PASS_THREADS_CUDA = args.dem_pass
    if args.no_overlap_lists:
        from rcfdem_warp.dem import solver

        solver.OVERLAP_LISTS = False
    ok = True
    for spec in args.cases:
        case, params = _case(spec)
        tag = spec.replace(":", "_").replace(";", "_").replace("=", "")
        out = params.get("output_dir") or (os.path.join(args.out, tag) if args.out else None)
        if out:
            os.makedirs(out, exist_ok=True)
            if case in ("sedimentation", "dkt", "viv", "sedimentation-64"):
                params.setdefault("output_dir", out)
        t0 = time.perf_counter()
        try:
            rep = run_case(case, device=args.device, quick=not args.full, **params)
        except Exception as exc:  # report and go on with the next case
            print(f"== {spec}: ERROR {type(exc).__name__}: {exc}", flush=True)
            ok = False
            continue
        if out:
            rep.write(out)
        print(f"== {spec}: {'PASS' if rep.passed else 'FAIL'} ({time.perf_counter() - t0:.1f} s)", flush=True)
        for c in rep.checks:
            print(f"   {'ok ' if c.passed else 'BAD'} {c.name}: {float(c.measured):.6g} (target {c.describe_target()})")
        for t in rep.tables:
            print(f"   {t.title}: {t.rows}")
        ok = ok and rep.passed
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
