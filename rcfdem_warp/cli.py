"""The ``rcfdem`` command line: run scenes, run validation cases, list what exists.

User errors (ConfigError) print one line and exit with status 2; failed runs (SimulationError) with 1.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys


def _parse_value(text: str):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def _params(items) -> dict:
    from .errors import ConfigError

    out = {}
    for item in items or []:
        if "=" not in item:
            raise ConfigError(f"--param {item!r} is not allowed: use NAME=VALUE, e.g. --param re=400")
        k, v = item.split("=", 1)
        out[k.strip().replace("-", "_")] = _parse_value(v.strip())
    return out


def _load_scene(name: str | None, params: dict):
    from .errors import ConfigError
    from .scene import load_scene_file
    from .scenes import DEFAULT_SCENE, make_builtin

    if name is None:
        return make_builtin(DEFAULT_SCENE, **params)
    from .scenes import BUILTIN_SCENES, _load_plugins

    _load_plugins()
    # a built-in name wins over a folder of that name in the working directory (a run's output, say)
    if name.endswith((".toml", ".py")) or os.path.sep in name or (os.path.isdir(name) and name not in BUILTIN_SCENES):
        if params:
            raise ConfigError("--param applies to built-in scenes; edit the scene file instead")
        return load_scene_file(name)
    return make_builtin(name, **params)


def cmd_run(args) -> int:
    from dataclasses import replace

    from .errors import ConfigError
    from .io import checkpoint
    from .scene import TimeSettings
    from .simulation import Simulation, resume_checkpoint_path

    scene_arg = args.scene
    if scene_arg is not None and scene_arg.endswith((".toml", ".py")) and os.path.isfile(scene_arg):
        # a resumed run may start from another folder
        scene_arg = os.path.abspath(scene_arg)
    source = {"scene": scene_arg, "params": args.param or [], "no_vtk": args.no_vtk}
    if args.resume:
        if args.scene is not None or args.param:
            raise ConfigError("--resume takes the scene and its parameters from the checkpoint: give no scene or -p")
        info = checkpoint.read_info(resume_checkpoint_path(args.resume))
        source = info.get("source") or {}
        if "scene" not in source:
            raise ConfigError(f"resume = {args.resume!r}: the checkpoint does not say which scene it ran (written from "
                              "the Python API); resume it with Simulation(scene, resume=...)")
        if args.end_time is None:
            args.end_time = source.get("end_time")
        args.no_vtk = args.no_vtk or source.get("no_vtk", False)  # the scene the checkpoint holds
    scene = _load_scene(source["scene"], _params(source["params"]))
    if args.end_time is not None:
        scene = scene.with_changes(time=replace(scene.time, end_time=args.end_time))
        TimeSettings.__post_init__(scene.time)
    if args.no_vtk:
        scene = scene.without_vtk()
    sim = Simulation(scene, device=args.device, out_dir=args.out, progress=args.progress, capture=not args.no_capture,
                     overwrite=args.overwrite, resume=args.resume)
    sim.source = {**source, "end_time": args.end_time}
    summary = sim.run()
    print(f"{scene.name}: {summary.message}; t = {summary.time:.6g} after {summary.iterations} steps in "
          f"{summary.wall_time:.1f} s on {summary.device}; outputs in {summary.output_dir}")
    if summary.status == "interrupted":  # the shell's convention: 128 + the signal number
        return 128 + int(getattr(signal, sim.interrupted, signal.SIGINT))
    return 0


def cmd_validate(args) -> int:
    from .simulation import resolve_device
    from .validation import run_case

    params = _params(args.param)
    if getattr(args, "re", None) is not None:
        params["re"] = args.re
    resolve_device(args.device)  # a clear error before any work
    before = os.environ.get("RCFDEM_PROGRESS")
    os.environ["RCFDEM_PROGRESS"] = args.progress  # each run of the case shows its progress
    out = args.out or os.path.join("validation", args.case + (f"-re{getattr(args, 're', None):g}"
                                                              if getattr(args, "re", None) is not None else ""))
    if args.case.startswith("compare-"):  # each mode's records beside the report (plots redrawn from them)
        params.setdefault("output_dir", out)
    try:
        report = run_case(args.case, device=args.device, quick=args.quick, **params)
    finally:
        if before is None:
            os.environ.pop("RCFDEM_PROGRESS", None)
        else:
            os.environ["RCFDEM_PROGRESS"] = before
    pj, pm = report.write(out)
    print(report.markdown())
    print(f"report: {pm} and {pj}")
    return 0 if report.passed else 1


def cmd_sweep(args) -> int:
    """Every case of a parameter product, concurrently (rcfdem_warp/sweep.py)."""
    from .errors import ConfigError
    from .simulation import resolve_device
    from .sweep import run_sweep

    lists = {}
    for item in args.param or []:
        if "=" not in item:
            raise ConfigError(f"--param {item!r} is not allowed: use NAME=V1,V2,..., e.g. --param re=100,150,200")
        k, v = item.split("=", 1)
        values = [_parse_value(x.strip()) for x in v.split(",") if x.strip()]
        if not values:
            raise ConfigError(f"--param {item!r} is not allowed: give at least one value")
        lists[k.strip().replace("-", "_")] = values
    resolve_device(args.device)
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f"--jobs {args.jobs} is not allowed: a positive number of concurrent cases")
    out = args.out or os.path.join("sweeps", args.scene)
    rows = run_sweep(args.scene, lists, out, device=args.device, jobs=args.jobs, end_time=args.end_time,
                     overwrite=args.overwrite, mode=args.mode, vtk=not args.no_vtk)
    print(f"sweep: {len(rows)} cases; table in {os.path.join(out, 'sweep.md')}")
    return 0 if all(r["exit_code"] == 0 for r in rows) else 1


COMPARE_CASES = ("sedimentation", "dkt", "sedimentation-64")


def cmd_compare(args) -> int:
    """A case in the resolved and the unresolved mode side by side (the validation case compare-CASE)."""
    from .errors import ConfigError

    if args.case not in COMPARE_CASES:
        raise ConfigError(f"compare case {args.case!r} is not allowed: one of {list(COMPARE_CASES)}")
    args.case = f"compare-{args.case}"
    return cmd_validate(args)


def cmd_list(args) -> int:
    import textwrap

    from .scenes import describe_builtin, list_builtin
    from .validation import list_cases

    print("built-in scenes (rcfdem run NAME -p PARAM=VALUE):")
    for k in list_builtin():
        description, params, cost = describe_builtin(k)
        print(f"  {k:18s} {description}")
        if cost:
            print(f"  {'':18s} cost: {cost}")
        print(textwrap.fill(f"parameters: {params}", width=110, initial_indent=" " * 21,
                            subsequent_indent=" " * 33))
    print("validation cases (rcfdem validate CASE):")
    for k, v in list_cases().items():
        print(f"  {k:18s} {v}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rcfdem", description="Resolved CFD-DEM on NVIDIA Warp")
    p.add_argument("-v", "--verbose", action="store_true", help="log what the library does")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene (built-in name, .toml or .py file; default: the lid-driven cavity)")
    r.add_argument("scene", nargs="?", help="built-in scene name or scene file")
    r.add_argument("--device", default="cpu", help="cpu (default), cuda or cuda:N")
    r.add_argument("--out", help="output directory (default runs/<scene name>)")
    r.add_argument("--overwrite", action="store_true", help="allow writing into a directory that holds a run")
    r.add_argument("--param", "-p", action="append", metavar="NAME=VALUE", help="parameter of a built-in scene")
    r.add_argument("--end-time", type=float, help="override the scene's end time [s]")
    r.add_argument("--progress", default="auto", choices=["auto", "bar", "log"], help="progress display")
    r.add_argument("--no-capture", action="store_true", help="launch kernels one by one instead of a captured graph")
    r.add_argument("--no-vtk", action="store_true", help="write no VTK (the time series and checkpoints only)")
    r.add_argument("--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR (or a checkpoint file) from its "
                   "checkpoint, into the same folder (--end-time may extend it)")
    r.set_defaults(func=cmd_run)
    def case_parser(name, help_text, case_help, out_help, quick_help):
        c = sub.add_parser(name, help=help_text)
        c.add_argument("case", help=case_help)
        c.add_argument("--device", default="cpu", help="cpu (default), cuda or cuda:N")
        c.add_argument("--out", help=out_help)
        c.add_argument("--quick", action="store_true", help=quick_help)
        c.add_argument("--param", "-p", action="append", metavar="NAME=VALUE", help="case parameter")
        c.add_argument("--progress", default="auto", choices=["auto", "bar", "log"], help="progress of each run")
        return c

    v = case_parser("validate", "run a validation case and write report.json / report.md", "validation case (rcfdem list)",
                    "report directory (default validation/<case>)", "coarse, short version (as in the test suite)")
    v.add_argument("--re", type=float, help="Reynolds number (cavity, cylinder)")
    v.set_defaults(func=cmd_validate)
    c = case_parser("compare", "run a case in the resolved and the unresolved mode, write a side-by-side report "
                    "(report.md / report.json / PNG)", "sedimentation, dkt or sedimentation-64",
                    "report directory (default validation/compare-<case>)", "coarse resolved grids (CPU minutes)")
    c.set_defaults(func=cmd_compare)
    sw = sub.add_parser("sweep", help="run every case of a parameter product concurrently, one folder each, and a "
                        "summary table")
    sw.add_argument("scene", help="built-in scene name")
    sw.add_argument("--param", "-p", action="append", metavar="NAME=V1,V2,...", help="values of a scene parameter")
    sw.add_argument("--device", default="cpu", help="cpu (default), cuda or cuda:N")
    sw.add_argument("--out", help="sweep directory (default sweeps/<scene>)")
    sw.add_argument("--jobs", type=int, help="cases at a time (default: the CPU cores; 4 on CUDA)")
    sw.add_argument("--end-time", type=float, help="override the scenes' end time [s]")
    sw.add_argument("--overwrite", action="store_true", help="allow writing into folders that hold runs")
    sw.add_argument("--no-vtk", action="store_true", help="write no VTK (the time series and checkpoints only)")
    sw.add_argument("--mode", choices=("processes", "streams"), default="processes",
                    help="processes: one `rcfdem run` per case (default); streams: one process, one CUDA stream per "
                    "case, the cases stepped in turn")
    sw.set_defaults(func=cmd_sweep)
    ls = sub.add_parser("list", help="list built-in scenes and validation cases")
    ls.set_defaults(func=cmd_list)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.verbose:
        os.environ["RCFDEM_VERBOSE"] = "1"
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(name)s: %(message)s")
    try:
        import warp as wp

        wp.config.log_level = logging.INFO if args.verbose else logging.WARNING  # no init banner
    except ModuleNotFoundError:
        print("error: warp-lang is not installed (pip install warp-lang)", file=sys.stderr)
        return 2
    from .errors import ConfigError, SimulationError

    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"run failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # rcfdem_warp.errors.Interrupted: a run the job needed whole was ended
        print(f"interrupted: {exc}" if str(exc) else "interrupted", file=sys.stderr)
        return 128 + int(getattr(signal, getattr(exc, "signal", "SIGINT"), signal.SIGINT))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
