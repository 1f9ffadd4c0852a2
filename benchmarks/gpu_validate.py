"""Run several quick validation cases in one process (one kernel compilation) on a device.

    python benchmarks/gpu_validate.py --device cuda graph-capture taylor-green cavity
"""

import argparse
import logging
import sys
import time

import warp as wp

wp.config.log_level = logging.WARNING


def main(argv=None) -> int:
    from rcfdem_warp.validation import run_case

    p = argparse.ArgumentParser()
    p.add_argument("--device", default="cuda")
    p.add_argument("--full", action="store_true")
    p.add_argument("cases", nargs="+")
    args = p.parse_args(argv)
    ok = True
    for case in args.cases:
        t0 = time.perf_counter()
        try:
            rep = run_case(case, device=args.device, quick=not args.full)
        except Exception as exc:  # report and go on with the next case
            print(f"== {case}: ERROR {type(exc).__name__}: {exc}", flush=True)
            ok = False
            continue
        print(f"== {case}: {'PASS' if rep.passed else 'FAIL'} ({time.perf_counter() - t0:.1f} s)", flush=True)
        for c in rep.checks:
            print(f"   {'ok ' if c.passed else 'BAD'} {c.name}: {float(c.measured):.6g} (target {c.describe_target()})")
        for t in rep.tables:
            print(f"   {t.title}: {t.rows}")
        ok = ok and rep.passed
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
