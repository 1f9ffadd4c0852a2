"""rcfdem_warp: resolved CFD-DEM (immersed boundary + discrete elements) on NVIDIA Warp."""

import importlib as _importlib
import logging as _logging
import os as _os

try:  # the kernels live in the top-level kernels/ folder and exist as a subpackage only once installed
    _importlib.import_module("rcfdem_warp.kernels")
except ModuleNotFoundError as exc:  # exercised from a raw checkout (tests/test_cli.py)
    if exc.name == "rcfdem_warp.kernels":
        raise ImportError(
            "rcfdem_warp is being imported from an uninstalled source checkout: its Warp kernels "
            "(the top-level kernels/ folder) are only importable as rcfdem_warp.kernels once the "
            "package is installed. Run `python -m pip install -e .[test]` in the repository root."
        ) from None
    raise

try:
    import warp as _wp
except ModuleNotFoundError:  # the command line says how to install it
    _wp = None
# Warp's init banner and module-load lines are noise for a user: quiet unless asked (RCFDEM_VERBOSE=1,
# `rcfdem --verbose`) or unless the caller set Warp's log level already.
if _wp is not None and not _os.environ.get("RCFDEM_VERBOSE") and _wp.config.log_level == _logging.INFO:
    _wp.config.log_level = _logging.WARNING

__version__ = "0.1.0"
