"""rcfdem_warp: resolved CFD-DEM (immersed boundary + discrete elements) on NVIDIA Warp."""

try:  # the kernels live in the top-level kernels/ folder and exist as a subpackage only once installed
    from . import kernels as _kernels  # noqa: F401
except ModuleNotFoundError as exc:  # pragma: no cover - exercised only from a raw checkout
    if exc.name in ("rcfdem_warp.kernels",):
        raise ImportError(
            "rcfdem_warp is being imported from an uninstalled source checkout: its Warp kernels "
            "(the top-level kernels/ folder) are only importable as rcfdem_warp.kernels once the "
            "package is installed. Run `python -m pip install -e .[test]` in the repository root."
        ) from exc
    raise

__version__ = "0.1.0"
