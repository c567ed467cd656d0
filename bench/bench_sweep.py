"""Sweeps on Dask (runtime/sweep): throughput and parallel efficiency, for two studies:
the Toz arm's real-solution counts (the model's declared study: 10^5 random poses, all-solutions IK, chunks of
10^4) and the truss workspace map (1600 poses of a grid, ~5 ms a pose, chunks of 200).

  - in-process (no Dask): the baseline, evaluations per second of the study code alone;
  - the machine's own ceiling: the chunks dealt alternately to two plain processes started together (no Dask),
    each timing its own half: E0 = T(in-process) / (T(half a) + T(half b)); below 1 when two busy cores run
    slower than one (shared caches, the host's scheduling of the virtual cores), which no scheduler can win back;
  - a LocalCluster of 1 and of 2 worker processes (one thread each, warmed up: every worker has loaded the
    model before the clock starts; runs alternate and the best of --repeats is kept, since other processes
    share the cores): wall time; parallel efficiency E = T(1 worker) / (2 T(2 workers)), and the same
    against the in-process run;
  - a chunk-size sweep with 2 workers: wall time and Dask's share of the workers' CPU time
    (1 - CPU time in the study code / CPU time of the worker processes, every thread counted).
Every run's results are checked equal (bit for bit) to the in-process run.

Usage: bench_sweep.py [--study counts|truss|both] [--repeats R] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from runtime.sweep import engine  # noqa: E402
from runtime.sweep.registry import declarations  # noqa: E402


def decl(model: str, study: str):
    return {d.name: d for d in declarations(ROOT / "models" / f"{model}.toml")}[study]


STUDIES = {
    # name: (model, study, plan overrides (n or grid), main chunk, chunk sweep, unit)
    "counts": ("toz2017_offset_wrist", "solution_counts", {}, 10000, (1000, 2500, 25000), "poses"),
    "truss": ("xu2001_triple_octahedron", "workspace", {"grid": ["x=-20:20:40", "y=-20:20:40"]}, 200,
              (25, 100, 800), "poses"),
}


def plan(name: str, chunk: int, small: bool = False) -> dict:
    model, study, over, _, _, _ = STUDIES[name]
    if small:
        over = {"grid": ["x=-20:20:2", "y=-20:20:2"]} if "grid" in over else {"n": 8}
    return engine.make_plan(decl(model, study), model, ROOT / "models" / f"{model}.toml", chunk=chunk, **over)


def timed(p, tmp, cluster=None, **kw):
    """A run; with a cluster also the CPU time its worker processes used (every thread: Dask's included)."""
    cpu0 = cluster.client.run(time.process_time) if cluster else {}
    out = engine.run(p, p["model"], Path(tempfile.mkdtemp(dir=tmp)), restart=True, progress=False, plots=False,
                     cluster=cluster, **kw)
    if cluster:
        cpu1 = cluster.client.run(time.process_time)
        out.worker_cpu = sum(cpu1[a] - cpu0[a] for a in cpu1)
        out.cpu_overhead = 1 - out.work_cpu_seconds / out.worker_cpu
    return out


def _chunks_in_a_row(p: dict, model: str, todo: list) -> float:
    """In a plain process: the chunks one after the other, after loading the model; the seconds they took."""
    engine.evaluate_chunk(p["kind"], p["type"], model, p, 0, 1)
    time.sleep(0.5)                  # both processes loaded before either starts the clock's work
    t0 = time.perf_counter()
    for _, a, b in todo:
        engine.evaluate_chunk(p["kind"], p["type"], model, p, a, b)
    return time.perf_counter() - t0


def ceiling(p: dict, model: str) -> float:
    """The plan's chunks dealt alternately to two plain processes (no Dask) started together: the sum of the two
    halves' wall times, each timed in its process (the in-process time when two busy cores cost nothing)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    todo = engine.chunks(p)
    with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        halves = [pool.submit(_chunks_in_a_row, p, model, todo[i::2]) for i in (0, 1)]
        return sum(h.result() for h in halves)


def bench(name: str, repeats: int, tmp: str) -> dict:
    model, study, _, chunk, sweep, unit = STUDIES[name]
    rows: dict = {}
    base = plan(name, chunk)
    n = base["n"]
    engine.run(plan(name, 4, small=True), model, Path(tmp) / f"warm-{name}", in_process=True, restart=True,
               progress=False, plots=False)
    ref = timed(base, tmp, in_process=True)
    rows["in_process"] = {"seconds": ref.seconds, "per_second": n / ref.seconds}
    print(f"{model} {study}: {n} {unit}, {len(engine.chunks(base))} chunks of {chunk}; in-process (no Dask): "
          f"{ref.seconds:.2f} s, {n / ref.seconds:.4g} {unit}/s")
    two = min(ceiling(base, model) for _ in range(repeats))
    rows["two_plain_processes"] = {"seconds_summed": two, "efficiency": ref.seconds / two}
    print(f"  two plain processes (no Dask) at once, half the chunks each: {two:.2f} s summed (best of {repeats}): "
          f"the machine's ceiling E0 = {100 * ref.seconds / two:.0f} %")
    same = True
    with engine.Cluster(None, 1) as c1, engine.Cluster(None, 2) as c2:
        clusters = {1: c1, 2: c2}
        for k, cl in clusters.items():
            engine.run(plan(name, 2, small=True), model, Path(tmp) / f"warm-{name}{k}", cluster=cl, restart=True,
                       progress=False, plots=False)             # every worker loads the model
        best = {}
        for _ in range(repeats):                                # alternate, keep the fastest: the load moves
            for k, cl in clusters.items():
                out = timed(base, tmp, cluster=cl)
                same &= out.table.equals(ref.table)
                if k not in best or out.seconds < best[k].seconds:
                    best[k] = out
        for k, out in best.items():
            got = out.worker_cpu / (k * out.seconds)     # below 1: the workers waited for a core (other load)
            rows[f"workers_{k}"] = {"seconds": out.seconds, "per_second": n / out.seconds,
                                    "startup_seconds": clusters[k].startup_seconds, "cpu_overhead": out.cpu_overhead,
                                    "cpu_per_worker_per_second": got}
            print(f"  LocalCluster {k} worker(s): {out.seconds:.2f} s, {n / out.seconds:.4g} {unit}/s (best of "
                  f"{repeats}; start-up {clusters[k].startup_seconds:.1f} s, not counted); Dask's share of the "
                  f"workers' CPU {100 * out.cpu_overhead:.2f} %; each worker got {100 * got:.0f} % of a core")
        rows["chunk_sweep_2_workers"] = []
        for c in sweep:
            o = timed(plan(name, c), tmp, cluster=c2)
            same &= o.table.equals(ref.table)
            rows["chunk_sweep_2_workers"].append({"chunk": c, "tasks": len(engine.chunks(o.plan)), "seconds": o.seconds,
                                                  "cpu_overhead": o.cpu_overhead})
    t1, t2 = rows["workers_1"]["seconds"], rows["workers_2"]["seconds"]
    rows["efficiency_2_workers"] = t1 / (2 * t2)
    rows["efficiency_vs_in_process"] = ref.seconds / (2 * t2)
    print(f"  parallel efficiency, 2 workers: {100 * rows['efficiency_2_workers']:.0f} % (T1 / 2 T2), "
          f"{100 * rows['efficiency_vs_in_process']:.0f} % against in-process; 1 worker / in-process "
          f"{t1 / ref.seconds:.3f}; E / E0 (what Dask loses beyond the machine's ceiling): "
          f"{100 * rows['efficiency_2_workers'] * two / ref.seconds:.0f} %")
    print("  chunk-size sweep, 2 workers:")
    for r in rows["chunk_sweep_2_workers"]:
        print(f"    chunk {r['chunk']:>5}: {r['tasks']:>4} tasks, {r['seconds']:.2f} s, Dask's share of the workers' "
              f"CPU {100 * r['cpu_overhead']:.2f} %")
    print(f"  results equal to the in-process run bit for bit in every run: {same}")
    rows["bit_for_bit"] = same
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", choices=["counts", "truss", "both"], default="both")
    ap.add_argument("--repeats", type=int, default=2, help="timed runs per worker count (default 2; the best is kept)")
    ap.add_argument("--json", help="also write the numbers to this file")
    args = ap.parse_args()
    rows = {"load_average_before": os.getloadavg()[0], "cores": engine.default_workers()}
    print(f"load average {rows['load_average_before']:.1f} on {rows['cores']} cores (other processes share them)")
    with tempfile.TemporaryDirectory() as tmp:
        for name in (["counts", "truss"] if args.study == "both" else [args.study]):
            rows[name] = bench(name, args.repeats, tmp)
    rows["load_average_after"] = os.getloadavg()[0]
    print(f"load average after: {rows['load_average_after']:.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0 if all(rows[k]["bit_for_bit"] for k in ("counts", "truss") if k in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
