"""Shared fixtures: the project root, running the CLI, compiling C."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run_cli(*args, check=None):
    """Run ``python -m runtime ARGS``; returns CompletedProcess (text)."""
    res = subprocess.run([sys.executable, "-m", "runtime", *map(str, args)], cwd=ROOT,
                         capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    if check is not None:
        assert res.returncode == check, (res.returncode, res.stdout[-2000:], res.stderr[-2000:])
    return res


def run_json(*args, check=0):
    res = run_cli(*args, "--json", check=check)
    return json.loads(res.stdout)


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: longer than about 20 s (OCP studies, IPOPT)")
