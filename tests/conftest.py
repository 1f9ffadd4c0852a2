import logging
import os

import pytest
import warp as wp

wp.config.log_level = logging.WARNING  # no init banner in test logs
wp.init()


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """Run inside a temporary working directory (runs/ and validation/ land there)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def pytest_report_header(config):
    return f"warp {wp.__version__}, devices {[str(d) for d in wp.get_devices()]}, cpus {os.cpu_count()}"
