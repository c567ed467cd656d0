"""Shared fixtures: the project root, running the CLI (in process, or as a subprocess where the process itself is
what is tested), the test model zoo (tests/models/), and specs derived once per test run."""
from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
from functools import lru_cache
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parent.parent
ZOO = ROOT / "tests" / "models"
os.environ.setdefault("MPLBACKEND", "Agg")


def run_cli(*args, check=None):
    """Run ``mechgen ARGS`` in this process; returns an object with returncode, stdout and stderr (text).

    An exception escaping the CLI fails the test (it would be a traceback for a user)."""
    from runtime.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    res = SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue(), args=args)
    if check is not None:
        assert res.returncode == check, (res.returncode, res.stdout[-2000:], res.stderr[-2000:])
    return res


def run_cli_process(*args, check=None, timeout=600, env=None):
    """Run ``python -m runtime ARGS`` as a subprocess (for what only a process shows: exit codes, imports,
    tracebacks printed by the interpreter)."""
    res = subprocess.run([sys.executable, "-m", "runtime", *map(str, args)], cwd=ROOT, capture_output=True,
                         text=True, timeout=timeout, env={**os.environ, "MPLBACKEND": "Agg", **(env or {})})
    if check is not None:
        assert res.returncode == check, (res.returncode, res.stdout[-2000:], res.stderr[-2000:])
    return res


def run_json(*args, check=0):
    res = run_cli(*args, "--json", check=check)
    return json.loads(res.stdout)


def zoo(name: str) -> Path:
    """A model file of the test zoo (tests/models/<name>.toml)."""
    p = ZOO / f"{name}.toml"
    assert p.is_file(), p
    return p


@lru_cache(maxsize=None)
def spec_of(path: str | Path):
    """The spec of a model file, derived once per test run (derivations take seconds to a minute)."""
    from derive.kinds import derive
    from derive.model import load_model
    p = Path(path)
    if not p.is_absolute():
        p = ROOT / p
    return derive(load_model(p, root=ROOT))


@lru_cache(maxsize=None)
def kinematics_of(path: str | Path):
    """The kinematic functions of a serial model file (derive/serial.kinematics: seconds, where the whole spec
    with its dynamics and IK elimination takes tens of seconds)."""
    from derive.model import load_model
    from derive.serial import kinematics
    return kinematics(load_model(Path(path), root=ROOT))


@lru_cache(maxsize=None)
def lambdified_of(path: str | Path):
    """The pinching reference route (the spec lambdified to NumPy) of a model file, built once per test run."""
    from runtime.pinching.reference_sympy import Lambdified
    return Lambdified(path, spec_of(path))


# Tests that share a derived spec run in one group, so that one worker derives each spec once: the pinching files'
# tests of one model (the disc's and the paper object's specs, ~17 s each, on the two workers); every other file is
# a group of its own (what --dist loadfile would do).
SHARED_SPECS = ("test_pinching_codegen.py", "test_pinching_derivation.py", "test_pinching_forward.py")
# The groups that take longest (minutes under load), handed out first so that no long group starts last and
# leaves the other worker idle at the end (longest-first scheduling); the others keep the files' order.
LONGEST_FIRST = ("pinching_yoshida2010_pinching", "test_export.py", "pinching_disc_pinching", "test_c_hostile.py",
                 "c_fuzz", "test_generated.py", "test_vgt_round2.py", "test_sweep.py")


def _group(item) -> str:
    name = item.path.name
    if name == "test_c_hostile.py" and item.name.startswith("test_fuzz"):
        return "c_fuzz"   # the libFuzzer runs (clang builds) beside the sanitizer harness (cc builds)
    if name in SHARED_SPECS:
        return "pinching_" + ("disc_pinching" if "disc_pinching" in item.nodeid else "yoshida2010_pinching")
    return name


def pytest_itemcollected(item):
    """Marked as each item is collected: pytest-xdist reads the marks in its pytest_collection_modifyitems."""
    item.add_marker(pytest.mark.xdist_group(_group(item)))


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items):
    """The longest groups first (a stable sort: the same order on every worker, as xdist requires)."""
    rank = {g: i for i, g in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda it: rank.get(_group(it), len(rank)))


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT
