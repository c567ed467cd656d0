"""Sweeps on Dask (runtime/sweep): throughput and parallel efficiency of the truss workspace study.

  - in-process (no Dask): the baseline, evaluations per second of the study code alone;
  - a LocalCluster of 1 and of 2 worker processes (one thread each, warmed up: every worker has loaded
    the model before the clock starts): wall time of the same sweep; parallel efficiency
    E = T(1 worker) / (2 T(2 workers)), and against the in-process run;
  - a chunk-size sweep with 2 workers: wall time and the share of worker time not spent in the study
    (task overhead = 1 - work / (workers x wall)).
Every run's results are checked equal (bit for bit) to the in-process run.  The machine's load moves these
numbers: the cores are shared.

Usage: bench_sweep.py [--poses N] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from runtime.sweep import engine  # noqa: E402
from runtime.sweep.registry import declarations  # noqa: E402

MODEL = "xu2001_triple_octahedron"
FILE = ROOT / "models" / f"{MODEL}.toml"


def plan(poses: int, chunk: int) -> dict:
    decl = {d.name: d for d in declarations(FILE)}["workspace"]
    side = max(2, int(round(math.sqrt(poses))))
    return engine.make_plan(decl, MODEL, FILE, grid=[f"x=-20:20:{side}", f"y=-20:20:{math.ceil(poses / side)}"],
                            chunk=chunk)


def timed(p, tmp, cluster=None, **kw):
    """A run; with a cluster also the CPU time its worker processes used (every thread: Dask's included)."""
    cpu0 = cluster.client.run(time.process_time) if cluster else {}
    out = engine.run(p, MODEL, Path(tempfile.mkdtemp(dir=tmp)), restart=True, progress=False, plots=False,
                     cluster=cluster, **kw)
    if cluster:
        cpu1 = cluster.client.run(time.process_time)
        out.worker_cpu = sum(cpu1[a] - cpu0[a] for a in cpu1)
        out.cpu_overhead = 1 - out.work_cpu_seconds / out.worker_cpu
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=144, help="poses in the sweep (default 144)")
    ap.add_argument("--repeats", type=int, default=2, help="timed runs per worker count (default 2; the best is kept)")
    ap.add_argument("--json", help="also write the numbers to this file")
    args = ap.parse_args()
    rows = {"load_average_before": os.getloadavg()[0], "cores": engine.default_workers()}
    print(f"load average {rows['load_average_before']:.1f} on {rows['cores']} cores (other processes share them)")
    with tempfile.TemporaryDirectory() as tmp:
        base_plan = plan(args.poses, 12)
        n = base_plan["n"]
        engine.run(plan(4, 4), MODEL, Path(tmp) / "warm", in_process=True, progress=False, plots=False)
        ref = timed(base_plan, tmp, in_process=True)
        rows["in_process"] = {"seconds": ref.seconds, "per_second": n / ref.seconds}
        print(f"truss workspace, {n} poses, chunks of 12; in-process (no Dask): {ref.seconds:.2f} s, "
              f"{n / ref.seconds:.1f} poses/s ({ref.seconds / n * 1e3:.1f} ms a pose)")
        same = True
        with engine.Cluster(None, 1) as c1, engine.Cluster(None, 2) as c2:
            clusters = {1: c1, 2: c2}
            for k, cl in clusters.items():
                engine.run(plan(4 * k, 2), MODEL, Path(tmp) / f"warm{k}", cluster=cl, restart=True,
                           progress=False, plots=False)         # every worker loads the model
            best = {}
            for rep in range(args.repeats):                     # alternate, keep the fastest: the load moves
                for k, cl in clusters.items():
                    out = timed(base_plan, tmp, cluster=cl)
                    same &= out.table.equals(ref.table)
                    if k not in best or out.seconds < best[k].seconds:
                        best[k] = out
            for k, out in best.items():
                rows[f"workers_{k}"] = {"seconds": out.seconds, "per_second": n / out.seconds,
                                        "startup_seconds": clusters[k].startup_seconds,
                                        "overhead": 1 - out.work_seconds / (k * out.seconds),
                                        "cpu_overhead": out.cpu_overhead}
                print(f"  LocalCluster {k} worker(s): {out.seconds:.2f} s, {n / out.seconds:.1f} poses/s "
                      f"(best of {args.repeats}; cluster start-up {clusters[k].startup_seconds:.1f} s, not counted); "
                      f"worker wall time outside the study {100 * rows[f'workers_{k}']['overhead']:.1f} %, "
                      f"worker CPU outside it {100 * out.cpu_overhead:.2f} %")
            chunk_rows = []
            for c in (1, 4, 12, 36):
                o = timed(plan(args.poses, c), tmp, cluster=c2)
                same &= o.table.equals(ref.table)
                chunk_rows.append({"chunk": c, "tasks": len(engine.chunks(o.plan)), "seconds": o.seconds,
                                   "overhead": 1 - o.work_seconds / (2 * o.seconds), "cpu_overhead": o.cpu_overhead})
            rows["chunk_sweep_2_workers"] = chunk_rows
        t1, t2 = rows["workers_1"]["seconds"], rows["workers_2"]["seconds"]
        rows["efficiency_2_workers"] = t1 / (2 * t2)
        rows["efficiency_vs_in_process"] = ref.seconds / (2 * t2)
        rows["dask_1_worker_vs_in_process"] = t1 / ref.seconds
        print(f"  parallel efficiency, 2 workers: {100 * rows['efficiency_2_workers']:.0f} % of 1 worker's "
              f"(T1 / 2 T2), {100 * rows['efficiency_vs_in_process']:.0f} % of in-process; 1 worker / in-process "
              f"{rows['dask_1_worker_vs_in_process']:.3f}")
        print("  chunk-size sweep, 2 workers:")
        for r in rows["chunk_sweep_2_workers"]:
            print(f"    chunk {r['chunk']:>3}: {r['tasks']:>4} tasks, {r['seconds']:.2f} s, worker wall time outside "
                  f"the study {100 * r['overhead']:.1f} %, worker CPU outside it {100 * r['cpu_overhead']:.2f} %")
        print(f"  results equal to the in-process run bit for bit in every run: {same}")
        rows["bit_for_bit"] = same
        rows["load_average_after"] = os.getloadavg()[0]
        print(f"  load average after: {rows['load_average_after']:.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
