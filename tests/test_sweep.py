"""Sweeps on Dask (runtime/sweep): a real scheduler and two workers on 127.0.0.1, started here.

The cluster runs must equal an in-process run (no Dask) bit for bit; a worker killed mid-sweep loses no
chunk; a resumed sweep recomputes no finished chunk.  Sweeps are small (tens of truss poses): 2 cores.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from conftest import ROOT, run_cli

from runtime.sweep import engine
from runtime.sweep.grid import Grid, GridError, parse_axis, uniform
from runtime.sweep.registry import declarations
from runtime.sweep.store import ChunkStore, PlanMismatch

TRUSS = ROOT / "models" / "xu2001_triple_octahedron.toml"
PINCH = ROOT / "models" / "yoshida2010_pinching.toml"
DASK = Path(sys.executable).with_name("dask")


def truss_plan(grid, chunk):
    decl = {d.name: d for d in declarations(TRUSS)}["workspace"]
    return engine.make_plan(decl, "xu2001_triple_octahedron", TRUSS, grid=grid, chunk=chunk)


class LoopbackCluster:
    """``dask scheduler`` and two ``dask worker`` processes (no nanny: killing one kills the worker)."""

    def __init__(self, tmp: Path, workers=2):
        self.file = tmp / "scheduler.json"
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
               "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False", "DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL": "1s",
               "DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL": "2s"}
        self.procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0",
                                        "--no-dashboard", "--scheduler-file", str(self.file)],
                                       cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
        for _ in range(200):
            if self.file.exists() and self.file.stat().st_size:
                break
            time.sleep(0.1)
        self.address = json.loads(self.file.read_text())["address"]
        assert self.address.startswith("tcp://127.0.0.1:")
        self.workers = {}
        for i in range(workers):
            name = f"w{i}"
            self.workers[name] = subprocess.Popen(
                [str(DASK), "worker", self.address, "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1",
                 "--no-dashboard", "--name", name], cwd=ROOT, env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            self.procs.append(self.workers[name])

    def close(self):
        """Workers first (while the scheduler can still say goodbye to them), then the scheduler."""
        for group in (self.procs[1:], self.procs[:1]):
            for p in group:
                if p.poll() is None:
                    p.terminate()
            for p in group:
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


@pytest.fixture
def loopback(tmp_path):
    c = LoopbackCluster(tmp_path)
    yield c
    c.close()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The in-process run of the plan the cluster tests use: 24 truss poses in chunks of 3."""
    plan = truss_plan(["x=-12:12:4", "y=-12:12:3", "z=58,62"], 3)
    out = engine.run(plan, "xu2001_triple_octahedron", tmp_path_factory.mktemp("ref"), in_process=True,
                     progress=False, plots=False)
    return plan, out


def test_counter_random_numbers_do_not_depend_on_chunking():
    whole = uniform(7, 0, 1000, 6)
    parts = np.concatenate([uniform(7, a, min(a + 37, 1000), 6) for a in range(0, 1000, 37)])
    assert np.array_equal(whole, parts)
    assert whole.min() >= 0 and whole.max() < 1
    assert not np.array_equal(whole, uniform(8, 0, 1000, 6))
    assert abs(whole.mean() - 0.5) < 0.02 and abs(np.corrcoef(whole[:, 0], whole[:, 1])[0, 1]) < 0.1


def test_grid_points_in_c_order():
    g = Grid((parse_axis("a=0:1:3"), parse_axis("b=5,6")))
    p = g.points(0, g.size)
    assert p["a"].tolist() == [0, 0, 0.5, 0.5, 1, 1] and p["b"].tolist() == [5, 6] * 3
    assert g.points(3, 5)["a"].tolist() == [0.5, 1.0]
    for bad in ("a", "a=1:2", "a=1:2:0", "a=x", "a=0:1:1", "a=nan"):
        with pytest.raises(GridError):
            parse_axis(bad)


def test_declarations_are_validated_with_the_line(root):
    from runtime.sweep.registry import DeclarationError
    with pytest.raises(DeclarationError, match=r"sweep_bad_declarations.toml:11: key 'sweeps\[0\]\.grid\.w'"):
        declarations(root / "tests" / "models" / "sweep_bad_declarations.toml")
    d = declarations(TRUSS)[0]
    assert d.name == "workspace" and d.study.kind == "vgt" and d.grid["x"].values[0] == -24.0


def test_cluster_run_equals_in_process_bit_for_bit(reference, loopback, tmp_path):
    plan, ref = reference
    out = engine.run(plan, "xu2001_triple_octahedron", tmp_path / "cluster", scheduler=loopback.address,
                     workers=2, progress=False, plots=False)
    assert out.workers == 2 and out.computed == list(range(8)) and out.reused == []
    assert out.table.equals(ref.table)
    assert pq.read_table(out.results).equals(pq.read_table(ref.results))
    assert out.summary == ref.summary
    assert ref.table.column("index").to_pylist() == list(range(24))
    assert sum(ref.summary["histogram"].values()) == 24


def test_killed_worker_loses_no_chunk(reference, loopback, tmp_path):
    plan, ref = reference
    seen = {}

    def kill_one(k, outcome):
        if seen:
            return
        client = cluster.client
        names = {a: w["name"] for a, w in client.scheduler_info()["workers"].items()}
        busy = {names[a]: keys for a, keys in client.processing().items() if a in names}
        victim = next(n for n, keys in busy.items() if keys)     # a worker with a chunk in hand
        seen.update(victim=victim, keys=list(busy[victim]), after=list(outcome.computed))
        os.kill(loopback.workers[victim].pid, signal.SIGKILL)
        loopback.workers[victim].wait(timeout=20)

    with engine.Cluster(loopback.address, 2) as cluster:
        out = engine.run(plan, "xu2001_triple_octahedron", tmp_path / "kill", progress=False, plots=False,
                         on_chunk=kill_one, cluster=cluster)
        assert len(cluster.client.scheduler_info()["workers"]) == 1      # the victim is gone
    assert seen["keys"], "the killed worker had no chunk in hand"
    assert out.computed == list(range(8))
    assert sorted(ChunkStore(tmp_path / "kill", plan).done()) == list(range(8))
    assert out.table.equals(ref.table)


class Stop(Exception):
    pass


def test_resume_recomputes_no_finished_chunk(reference, loopback, tmp_path):
    plan, ref = reference
    d = tmp_path / "resume"

    def stop_after_three(k, outcome):
        if len(outcome.computed) == 3:
            raise Stop

    with pytest.raises(Stop):
        engine.run(plan, "xu2001_triple_octahedron", d, scheduler=loopback.address, workers=2, progress=False,
                   plots=False, on_chunk=stop_after_three)
    store = ChunkStore(d, plan)
    first = sorted(store.done())
    assert len(first) == 3
    stamps = {k: (store.chunk_path(k).stat().st_ino, store.chunk_path(k).stat().st_mtime_ns) for k in first}
    out = engine.run(plan, "xu2001_triple_octahedron", d, scheduler=loopback.address, workers=2, progress=False,
                     plots=False)
    assert out.reused == first
    assert out.computed == sorted(set(range(8)) - set(first))
    assert {k: (store.chunk_path(k).stat().st_ino, store.chunk_path(k).stat().st_mtime_ns) for k in first} == stamps
    assert out.table.equals(ref.table)
    again = engine.run(plan, "xu2001_triple_octahedron", d, in_process=True, progress=False, plots=False)
    assert again.computed == [] and again.table.equals(ref.table)
    other = truss_plan(["x=-12:12:4", "y=-12:12:3", "z=58,62"], 4)      # another chunk size: refused
    with pytest.raises(PlanMismatch):
        engine.run(other, "xu2001_triple_octahedron", d, in_process=True, progress=False, plots=False)


def test_cli_json_and_errors(tmp_path):
    res = run_cli("sweep", "xu2001_triple_octahedron", "--grid", "x=-6,6", "--grid", "y=0", "--chunk", "1",
                  "--in-process", "--out", tmp_path / "cli", "--json", check=0)
    rep = json.loads(res.stdout)
    assert {"study", "n", "seconds", "results", "summary"} <= set(rep)
    assert rep["study"] == "workspace" and rep["n"] == 2 and rep["chunks"]["computed"] == 2
    assert pq.read_table(rep["results"]).num_rows == 2 and all(Path(p).exists() for p in rep["plots"])
    again = json.loads(run_cli("sweep", "xu2001_triple_octahedron", "--grid", "x=-6,6", "--grid", "y=0",
                               "--chunk", "1", "--in-process", "--out", tmp_path / "cli", "--json",
                               "--no-plots", check=0).stdout)
    assert again["chunks"]["reused"] == 2 and again["chunks"]["computed"] == 0 and again["summary"] == rep["summary"]



def test_sweep_of_a_current_model_does_not_import_sympy(tmp_path):
    code = ("import sys, runtime.cli as c\n"
            f"assert c.main(['sweep', 'xu2001_triple_octahedron', '--grid', 'x=0', '--grid', 'y=0', '--in-process', "
            f"'--no-plots', '--no-progress', '--out', {str(tmp_path)!r}]) == 0\n"
            "assert 'sympy' not in sys.modules and 'derive' not in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True, timeout=600)


@pytest.mark.parametrize("args, msg", [
    (["xu2001_triple_octahedron", "--grid", "w=1"], "has the axes"),
    (["xu2001_triple_octahedron", "--n", "5"], "grid study"),
    (["xu2001_triple_octahedron", "--study", "nope"], "declares workspace"),
    (["xu2001_triple_octahedron", "--grid", "x=1:2"], "START:STOP:COUNT"),
    (["xu2001_triple_octahedron", "--chunk", "0"], "--chunk: expected a whole number"),
    (["xu2001_triple_octahedron", "--workers", "0"], "--workers: expected a whole number"),
    (["xu2001_triple_octahedron", "--n", "1e3"], "--n: expected a whole number"),
    (["tests/models/sweep_bad_declarations.toml"], "sweep_bad_declarations.toml:11: key 'sweeps[0].grid.w'"),
    (["yoshida2010_pinching", "--grid", "shape=xu2001_triple_octahedron"], "not a pinching one"),
    (["yoshida2010_pinching", "--grid", "shape=nosuchmodel"], "no model named"),
    (["yoshida2010_pinching", "--grid", "f_d_scale=0,1"], "factors must be in"),
    (["puma560"], "declares no [[sweeps]]")])
def test_cli_refuses_bad_input_in_one_line(args, msg, tmp_path, capsys, monkeypatch):
    from runtime.cli import main
    monkeypatch.chdir(ROOT)
    assert main(["sweep", *args, "--in-process", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1, err


def test_resume_with_another_plan_is_refused(tmp_path, capsys):
    from runtime.cli import main
    base = ["sweep", "xu2001_triple_octahedron", "--grid", "x=-6", "--grid", "y=0", "--in-process", "--no-plots",
            "--no-progress", "--out", str(tmp_path)]
    assert main(base) == 0
    capsys.readouterr()
    assert main(base + ["--chunk", "2"]) == 2
    assert "holds another sweep" in capsys.readouterr().err
    assert main(base + ["--chunk", "2", "--restart"]) == 0


def test_pinching_grasp_at_the_model_gains_matches_a_direct_run(tmp_path):
    from runtime.pinching.sim import simulate
    decl = declarations(PINCH)[0]
    plan = engine.make_plan(decl, "yoshida2010_pinching", PINCH, grid=["shape=self", "f_d_scale=1",
                                                                         "damping_scale=1"])
    out = engine.run(plan, "yoshida2010_pinching", tmp_path, in_process=True, progress=False, plots=True)
    row = out.table.to_pylist()[0]
    res = simulate("yoshida2010_pinching", method="rodas5")
    assert row["outcome"] == "settled" and row["error"] == ""
    assert row["final_theta"] == res.z[-1, res.nq - 1] and row["f1"] == res.multipliers[-1, 0]
    assert row["f_d"] == 1.0 and 0 < row["settle_time"] < 5
    assert out.summary["outcomes"]["settled"] == 1 and out.plots and out.plots[0].exists()


def test_pinching_gain_point_is_the_run_with_those_parameters(tmp_path, monkeypatch):
    """With RODAS the gains are entries of p: a scaled point derives nothing and equals a direct run with the
    scaled parameters; the scaling reaches the dynamics (the end state differs from the model gains' run)."""
    from runtime.pinching import sweep as pinching_sweep
    from runtime.pinching.sim import simulate
    monkeypatch.setattr(pinching_sweep, "variant_file", lambda *a: pytest.fail("a gain variant was derived"))
    decl = declarations(PINCH)[0]
    plan = engine.make_plan(decl, "yoshida2010_pinching", PINCH, grid=["shape=self", "f_d_scale=2",
                                                                         "damping_scale=0.5"])
    out = engine.run(plan, "yoshida2010_pinching", tmp_path, in_process=True, progress=False, plots=False)
    row = out.table.to_pylist()[0]
    p = {"f_d": 2.0, "c_1": 0.003, "c_2": 0.003, "gamma_1": 0.001, "gamma_2": 0.001}
    res = simulate("yoshida2010_pinching", method="rodas5", params=p)
    base = simulate("yoshida2010_pinching", method="rodas5")
    assert row["f_d"] == 2.0 and row["damping"] == 0.003 and row["error"] == ""
    assert row["final_theta"] == res.z[-1, res.nq - 1] and row["f1"] == res.multipliers[-1, 0]
    assert abs(row["f1"] - base.multipliers[-1, 0]) > 0.1 * abs(base.multipliers[-1, 0])


def test_variant_model_text_round_trips():
    from runtime.pinching.sweep import toml_dumps
    data = tomllib.loads(PINCH.read_text())
    assert tomllib.loads(toml_dumps(data)) == data


def test_pinching_gain_variant_file_has_the_scaled_gains_and_its_own_name():
    """The rk4/dopri routes bake the gains in: their variant is a model file of its own (derived when loaded)."""
    from runtime.freshness import identify
    from runtime.pinching.sweep import variant_file
    f = variant_file(PINCH, (2.0, 0.5, 1.0))
    data, base = tomllib.loads(f.read_text()), tomllib.loads(PINCH.read_text())
    assert data["control"] == {**base["control"], "f_d": 2.0, "damping": [0.003, 0.003]}
    assert {k: v for k, v in data.items() if k not in ("control", "name", "title", "sweeps")} == \
        {k: v for k, v in base.items() if k not in ("control", "name", "title", "sweeps")}
    ident = identify(f)
    assert ident.name.startswith("yoshida2010_pinching_g") and ident.kind == "pinching"
    assert variant_file(PINCH, (2.0, 0.5, 1.0)) == f and variant_file(PINCH, (2.0, 0.5, 2.0)) != f


@pytest.mark.long_derivation
def test_pinching_gain_variant_is_derived_with_scaled_gains(tmp_path):
    from runtime.loader import load
    from runtime.pinching.sweep import variant_file
    f = variant_file(PINCH, (2.0, 0.5, 1.0))
    m = load(f)
    ctl = m.metadata["control"]
    assert ctl["f_d"] == 2.0 and ctl["damping"] == [0.003, 0.003] and ctl["gamma"] == [0.001, 0.001]
    assert m.name.startswith("yoshida2010_pinching_g")


TOZ = ROOT / "models" / "toz2017_offset_wrist.toml"


def test_serial_solution_counts_do_not_depend_on_chunking(tmp_path):
    decl = {d.name: d for d in declarations(TOZ)}["solution_counts"]
    runs = [engine.run(engine.make_plan(decl, "toz2017_offset_wrist", TOZ, n=240, chunk=c), "toz2017_offset_wrist",
                       tmp_path / str(c), in_process=True, progress=False, plots=False) for c in (240, 70)]
    a, b = runs[0].table, runs[1].table
    assert a.equals(b) and len(runs[1].computed) == 4
    s = runs[0].summary
    assert sum(s["histogram"].values()) == 240 and s["max_position_error"] < 1e-9
    assert s["generator_found"] >= 0.98 * 240          # the generating joints are among the solutions
    from runtime.loader import load
    m = load("toz2017_offset_wrist")
    q = np.stack([a.column(f"q{j + 1}").to_numpy() for j in range(6)], axis=1)
    lim = np.array(m.metadata["limits"])
    assert np.all((q >= lim[:, 0]) & (q <= lim[:, 1])) and np.ptp(q, axis=0).min() > 3    # uniform over limits
    from runtime.serial.ik_all import AllSolver
    ik = AllSolver(m)
    for i in (0, 77, 239):                                                 # counts from single solves
        assert ik.solve(m.fk_pose(q[i])).count == a.column("count")[i].as_py()


def test_serial_reachability_best_manipulability(tmp_path):
    decl = {d.name: d for d in declarations(TOZ)}["reachability"]
    plan = engine.make_plan(decl, "toz2017_offset_wrist", TOZ, chunk=20,
                            grid=["x=100", "y=-120", "z=250:290:3", "orientation=0:7:8"])
    out = engine.run(plan, "toz2017_offset_wrist", tmp_path, in_process=True, progress=False, plots=False)
    t = out.table.to_pylist()
    assert len(t) == 24 and all(r["within_limits"] <= r["count"] for r in t)
    assert any(r["within_limits"] > 0 for r in t)
    from runtime.loader import load
    from runtime.serial.ik_all import AllSolver
    from runtime.serial.sweep import orientation
    m = load("toz2017_offset_wrist")
    ik = AllSolver(m)
    for r in t[::5]:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = orientation(r["orientation"], 24), (r["x"], r["y"], r["z"])
        res = ik.solve(T)
        ok = res.q[res.within_limits]
        best = max((abs(np.linalg.det(m.jacobian_geometric(qq))) for qq in ok), default=0.0)
        assert res.count == r["count"] and best == pytest.approx(r["best_manipulability"], rel=1e-12)
    assert out.summary["positions"] == 3 and out.summary["orientations"] == 8


def test_toz_default_study_is_the_count_distribution(tmp_path):
    rep = json.loads(run_cli("sweep", "toz2017_offset_wrist", "--n", "50", "--in-process", "--no-progress",
                             "--out", tmp_path, "--json", check=0).stdout)
    assert rep["study"] == "solution_counts" and rep["n"] == 50
    assert sum(rep["summary"]["histogram"].values()) == 50 and Path(rep["plots"][0]).exists()
