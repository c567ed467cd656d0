"""The Ant Lion Optimizer (runtime/c/alo.c): reproducible for a seed, generic over the objective, consistent with
the NumPy baseline, and the paper's protocol (Toz 2017, Table 3) reproduced to the paper's orders of magnitude."""
from __future__ import annotations

import json

import numpy as np
import pytest

import runtime
from runtime import native
from runtime.serial import baseline_alo_numpy as alo_numpy
from runtime.commands.alo_table import statistics
from runtime.serial.ik import Solver

from conftest import run_cli

TOZ = "toz2017_offset_wrist"


@pytest.fixture(scope="module")
def toz():
    return Solver(runtime.load(TOZ))


@pytest.fixture(scope="module")
def protocol(toz):
    """The paper's protocol: 40 ants, 80 iterations, 30 runs on each Table 2 target."""
    out = {}
    for t in toz.model.metadata["targets"]:
        errors, q, curves, seconds = toz.alo_study(t["position"], runs=30, ants=40, iterations=80, seed=2017)
        out[t["name"]] = (t, errors, q, curves)
    return out


def test_same_seed_same_result_other_seed_other_result(toz):
    target = toz.model.metadata["targets"][0]["position"]
    a = toz.alo_study(target, runs=3, seed=11)
    b = toz.alo_study(target, runs=3, seed=11)
    c = toz.alo_study(target, runs=3, seed=12)
    for x, y in zip(a[:3], b[:3]):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    # run r of a study is the run with stream r: a 1-run study repeats run 0
    np.testing.assert_array_equal(toz.alo_study(target, runs=1, seed=11)[0], a[0][:1])


def test_results_are_consistent(protocol, toz):
    for t, errors, q, curves in protocol.values():
        assert np.all(np.diff(curves, axis=1) <= 0)                       # the elite never gets worse
        np.testing.assert_array_equal(curves[:, -1], errors)
        fk_err = np.linalg.norm(toz.model.fk_position(q) - np.array(t["position"]), axis=1)
        np.testing.assert_allclose(fk_err, errors, rtol=1e-12, atol=1e-15)   # eq (19) of the returned q
        assert np.all(q >= toz.lower) and np.all(q <= toz.upper)


def test_table3_orders_of_magnitude(protocol):
    """Our statistics against Table 3. The minimum is the paper's to within a factor of ten; most runs end below
    the paper's 0.4 cm (its Fig. 2); the mean and maximum are dominated by the few runs that stall in a local
    minimum (a few per cent; see docs/ik.md), so they are checked only to be below a few cm."""
    for name, (t, errors, _, _) in protocol.items():
        ours, paper = statistics(errors), t["paper"]
        assert abs(np.log10(ours["min"] / paper["min"])) < 1.0, (name, ours["min"], paper["min"])
        assert np.median(errors) < 1e-2, name
        assert np.mean(errors < 0.4) >= 0.8, name
        assert ours["mean"] < 5.0 and ours["max"] < 50.0, name


def test_w_last_changes_only_the_last_iterations(toz):
    target = toz.model.metadata["targets"][1]["position"]
    a = toz.alo_study(target, runs=4, seed=5, w_last=6)
    b = toz.alo_study(target, runs=4, seed=5, w_last=9)
    last_unchanged = int(np.floor(0.95 * 80))      # iterations t <= 0.95 T use the same I
    np.testing.assert_array_equal(a[2][:, :last_unchanged], b[2][:, :last_unchanged])


def test_reference_code_mode_runs_and_differs(toz):
    target = toz.model.metadata["targets"][2]["position"]
    a = toz.alo_study(target, runs=4, seed=5)
    b = toz.alo_study(target, runs=4, seed=5, reference_code=True)
    assert not np.array_equal(a[0], b[0])
    assert np.median(b[0]) < 1e-1


def test_generic_objective_through_a_function_pointer():
    """mg_alo_run minimises any objective: a shifted sphere in 3 and 10 dimensions, through a cffi callback."""
    lib, ffi = native.lib(), native.ffi
    for dim in (3, 10):
        centre = np.linspace(-0.5, 0.7, dim)

        @ffi.callback("double(const double *, void *)")
        def sphere(x, ctx):
            return float(sum((x[i] - centre[i]) ** 2 for i in range(dim)))

        lower, upper = np.full(dim, -2.0), np.full(dim, 2.0)
        params = ffi.new("mg_alo_params *", {"dim": dim, "n_agents": 30, "max_iter": 200,
                                             "lower": ffi.from_buffer("double[]", lower),
                                             "upper": ffi.from_buffer("double[]", upper), "w_last": 6.0})
        rng = ffi.new("mg_rng *")
        lib.mg_rng_seed(rng, 1, 0)
        work = ffi.new("char[]", lib.mg_alo_workspace_bytes(dim, 30))
        x, f = np.empty(dim), ffi.new("double *")
        assert lib.mg_alo_run(params, sphere, ffi.NULL, rng, work, ffi.from_buffer("double[]", x), f,
                              ffi.NULL) == 0
        assert f[0] < 1e-6 and np.allclose(x, centre, atol=1e-2)


def test_invalid_parameters_are_refused():
    lib, ffi = native.lib(), native.ffi
    lower, upper = np.zeros(2), np.zeros(2)          # empty box
    params = ffi.new("mg_alo_params *", {"dim": 2, "n_agents": 10, "max_iter": 10,
                                         "lower": ffi.from_buffer("double[]", lower),
                                         "upper": ffi.from_buffer("double[]", upper), "w_last": 6.0})
    rng = ffi.new("mg_rng *")
    work = ffi.new("char[]", lib.mg_alo_workspace_bytes(2, 10))
    f = ffi.new("double *")
    x = np.empty(2)
    cb = ffi.callback("double(const double *, void *)", lambda x, c: 0.0)
    assert lib.mg_alo_run(params, cb, ffi.NULL, rng, work, ffi.from_buffer("double[]", x), f, ffi.NULL) == 1


def test_numpy_baseline_agrees_in_distribution(protocol, toz):
    t, errors, _, _ = protocol["P1"]
    f = alo_numpy.position_objective(toz.model, t["position"])
    ours = np.array([alo_numpy.alo(f, toz.lower, toz.upper, seed=s)[1] for s in range(10)])
    assert abs(np.log10(np.median(ours) / np.median(errors))) < 1.0
    assert ours.min() < 1e-3


def test_cli_alo_table(tmp_path):
    res = run_cli("alo-table", TOZ, "--runs", "5", "--seed", "3", "--out", tmp_path, "--json", check=0)
    out = json.loads(res.stdout)
    assert [t["name"] for t in out["targets"]] == ["P1", "P2", "P3", "P4", "P5"]
    for t in out["targets"]:
        for key in ("name", "target", "min", "max", "mean", "std", "seconds_per_run"):
            assert key in t
        assert t["min"] <= t["mean"] <= t["max"] and len(t["errors"]) == 5
        assert t["seconds_per_run"] > 0
    assert len(out["figures"]) == 2
    for f in out["figures"]:
        assert (tmp_path / f.split("/")[-1]).stat().st_size > 1000
    again = json.loads(run_cli("alo-table", TOZ, "--runs", "5", "--seed", "3", "--no-plots", "--json",
                               check=0).stdout)
    assert [t["errors"] for t in again["targets"]] == [t["errors"] for t in out["targets"]]
    text = run_cli("alo-table", TOZ, "--runs", "2", "--no-plots", check=0).stdout
    assert "P5" in text and "paper" in text
    assert run_cli("alo-table", TOZ, "--runs", "0", check=2).returncode == 2
