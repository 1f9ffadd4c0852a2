"""The rcfdem command: exit codes and one-line errors for user mistakes."""

import os
import subprocess
import sys

import pytest

from rcfdem_warp.cli import main


def test_run_builtin_with_params(in_tmp, capsys):
    rc = main(["run", "cavity", "-p", "n=8", "-p", "re=50", "--end-time", "0.05", "--out", "c"])
    assert rc == 0
    assert os.path.exists("c/summary.json")
    assert "reached end time" in capsys.readouterr().out


def test_validate_writes_reports(in_tmp):
    rc = main(["validate", "couette", "--quick", "--out", "rep"])
    assert rc == 0
    assert os.path.exists("rep/report.json") and os.path.exists("rep/report.md")


def test_an_interrupted_validation_reports_nothing(in_tmp, monkeypatch, capsys):
    """A signal that ends one of a validation's runs stops the validation (exit 128 + the signal) instead of
    judging the partial run: a comparison on the GPU cut by its time limit went on to its second mode and
    wrote a report of a 64-disk bed stopped at t = 6.2 of 15 s as if it had settled."""
    import signal

    from rcfdem_warp.simulation import Simulation

    real = Simulation._run

    def signalled(self):  # what the SIGTERM handler does, before the first step
        self.interrupted = "SIGTERM"
        self.stop_requested = "interrupted by SIGTERM"
        return real(self)

    monkeypatch.setattr(Simulation, "_run", signalled)
    rc = main(["validate", "couette", "--quick", "--out", "rep"])
    assert rc == 128 + signal.SIGTERM
    assert "interrupted" in capsys.readouterr().err
    assert not os.path.exists("rep/report.json") and not os.path.exists("rep/report.md")


def test_console_script_exit_code(in_tmp):
    proc = subprocess.run([sys.executable, "-m", "rcfdem_warp.cli", "run", "nosuch"], capture_output=True, text=True)
    assert proc.returncode == 2 and "error:" in proc.stderr and "Traceback" not in proc.stderr


def test_uninstalled_checkout_says_how_to_install(tmp_path):
    # a copy of the package folder without the kernels subpackage, as in a raw checkout
    import shutil

    import rcfdem_warp

    src = os.path.dirname(rcfdem_warp.__file__)
    shutil.copytree(src, tmp_path / "rcfdem_warp", ignore=shutil.ignore_patterns("__pycache__"))
    # -S: no site packages, so no editable-install finder that would map rcfdem_warp.kernels
    proc = subprocess.run([sys.executable, "-S", "-c", "import rcfdem_warp"], cwd=tmp_path, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(tmp_path), "PYTHONNOUSERSITE": "1"})
    assert proc.returncode != 0
    assert "pip install -e" in proc.stderr


def test_a_folder_named_like_a_builtin_scene_does_not_shadow_it(in_tmp):
    os.makedirs("cavity")  # e.g. the output of an earlier run
    assert main(["run", "cavity", "-p", "n=8", "--end-time", "0.05", "--out", "c"]) == 0


def test_every_subpackage_is_installed():
    """pyproject.toml lists the packages explicitly (the kernels live outside rcfdem_warp/): a subpackage
    missing from the list is absent from a regular install (seen: rcfdem_warp.unresolved, on the GPU
    machine, which installs with pip install .), while the editable install of CI still finds it."""
    import pathlib
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    root = pathlib.Path(__file__).resolve().parents[1]
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {"rcfdem_warp." + ".".join(p.parent.relative_to(root / "rcfdem_warp").parts)
             for p in (root / "rcfdem_warp").rglob("__init__.py") if p.parent != root / "rcfdem_warp"}
    found |= {"rcfdem_warp", "rcfdem_warp.kernels"}
    assert found <= listed, sorted(found - listed)
