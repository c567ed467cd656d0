"""Running a sweep: chunks as Dask tasks on a LocalCluster or an existing cluster, stored as they finish.

    plan = make_plan(declaration, model_file, n=..., grid=[...], chunk=...)
    outcome = run(plan, model_ref, "out/sweep", scheduler=None, workers=2)

Evaluation indices 0..n-1 are cut into chunks of ``plan["chunk"]`` evaluations; each chunk is one task
(``evaluate_chunk``), whose result is written to the chunk store the moment it arrives (``store.py``).
Chunks already in the store are not submitted again, so an interrupted sweep resumes where it stopped.  A
worker that dies takes only its running chunk with it: the scheduler gives that task to another worker.
Every evaluation depends only on the plan and its index (grid points, or ``grid.uniform`` counter-based
random numbers), so the results are the same on any scheduler, with any number of workers, and equal to
``run(..., in_process=True)`` (no Dask) bit for bit.
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .grid import MAX_EVALUATIONS, Grid, GridError, parse_axis
from .registry import Declaration, study_type
from .store import ChunkStore, table_from_columns

PLAN_FORMAT = 1
# Worker settings of the LocalCluster.  An idle worker's own threads cost (measured here) 5 % of a core with
# Dask's defaults, 2.6 % without the statistical profiler (every thread's stack sampled every 10 ms), 0.8 %
# with also the event-loop health tick at 1 s instead of 20 ms and the system monitor at 2 s instead of
# 0.5 s; a sweep uses none of them.  Workers started by `dask worker`: the same through their environment,
# DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL=1s
# DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL=2s.
WORKER_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "2s"}


class SweepError(RuntimeError):
    """A chunk failed on a worker (the study raised): the sweep stops, finished chunks stay stored."""


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_text(encoding="utf-8").encode()).hexdigest()


def make_plan(decl: Declaration, model_name: str, model_file: Path, n: int | None = None, grid=(),
              chunk: int | None = None, seed: int | None = None) -> dict:
    """The JSON plan of a sweep: the declaration with command-line overrides applied and checked.

    grid: ``NAME=START:STOP:COUNT`` / ``NAME=V1,V2`` strings replacing the declared axes of those names."""
    study = decl.study
    axes = dict(decl.grid)
    if study.sampling == "grid":
        if n is not None:
            raise GridError(f"study {decl.name} ({study.type}) is a grid study: use --grid, not --n")
        for text in grid:
            name = text.partition("=")[0].strip()
            if name not in study.axes:
                raise GridError(f"--grid {text!r}: {study.type} has the axes {', '.join(study.axes)}")
            axes[name] = parse_axis(text, categorical=isinstance(study.axes[name][0], str))
        total = Grid(tuple(axes.values())).size
        if total > MAX_EVALUATIONS:
            raise GridError(f"--grid: {total} points, more than {MAX_EVALUATIONS}")
        seed = 0
    else:
        if grid:
            raise GridError(f"study {decl.name} ({study.type}) draws random samples: use --n, not --grid")
        total = decl.n if n is None else n
        if not (isinstance(total, int) and 1 <= total <= MAX_EVALUATIONS):
            raise GridError(f"--n must be an integer in [1, {MAX_EVALUATIONS}], got {total}")
        seed = decl.seed if seed is None else seed
        if not 0 <= seed < 2 ** 20:
            raise GridError(f"--seed must be in [0, 2^20), got {seed}")
    chunk = decl.chunk if chunk is None else chunk
    if not (isinstance(chunk, int) and chunk >= 1):
        raise GridError(f"--chunk must be an integer >= 1, got {chunk}")
    plan = {"format": PLAN_FORMAT, "study": decl.name, "kind": study.kind, "type": study.type,
            "model": model_name, "model_sha256": _sha256(model_file), "n": total, "chunk": chunk,
            "seed": seed, "grid": [a.as_json() for a in axes.values()] if study.sampling == "grid" else [],
            "options": decl.options}
    if study.check is not None:
        try:
            study.check(plan)
        except ValueError as e:
            raise GridError(f"study {decl.name}: {e}") from None
    return plan


def chunks(plan: dict) -> list[tuple[int, int, int]]:
    """(k, start, stop) of every chunk."""
    n, c = plan["n"], plan["chunk"]
    return [(k, k * c, min(n, (k + 1) * c)) for k in range(math.ceil(n / c))]


def evaluate_chunk(kind: str, type_name: str, model_ref: str, plan: dict, start: int, stop: int):
    """One task: evaluations start..stop-1 of the plan.  Returns (columns, (wall, CPU) seconds in the study)."""
    t0, c0 = time.perf_counter(), time.process_time()
    cols = study_type(kind, type_name).evaluate(model_ref, plan, start, stop)
    seconds = (time.perf_counter() - t0, time.process_time() - c0)
    index = np.arange(start, stop, dtype=np.int64)
    out = {"index": index}
    for k, v in cols.items():
        if len(v) != stop - start:
            raise SweepError(f"{type_name}: column {k} has {len(v)} rows for {stop - start} evaluations")
        out[k] = v
    return out, seconds


class Progress:
    """A progress bar on stderr: redrawn in place on a terminal, a line every ~10 % otherwise."""

    def __init__(self, label: str, unit: str, chunks_total: int, evals_total: int, chunks_done: int,
                 evals_done: int, enabled: bool = True, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.label, self.unit = label, unit
        self.ct, self.et = chunks_total, evals_total
        self.cd, self.ed = chunks_done, evals_done
        self.start_evals = evals_done
        self.t0 = time.perf_counter()
        self.last_decile = -1
        self.draw()

    def update(self, evals: int) -> None:
        self.cd += 1
        self.ed += evals
        self.draw()

    def draw(self, final: bool = False) -> None:
        if not self.enabled:
            return
        frac = self.ed / self.et if self.et else 1.0
        dt = time.perf_counter() - self.t0
        rate = (self.ed - self.start_evals) / dt if dt > 0 else 0.0
        eta = (self.et - self.ed) / rate if rate > 0 else float("inf")
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        text = (f"{self.label} [{bar}] {self.cd}/{self.ct} chunks, {self.ed}/{self.et} {self.unit}, "
                f"{rate:.3g}/s" + (f", eta {eta:.0f} s" if math.isfinite(eta) and self.ed < self.et else ""))
        if self.tty:
            self.stream.write("\r" + text + ("\n" if final else ""))
            self.stream.flush()
        else:
            decile = int(10 * frac)
            if decile != self.last_decile or final:
                self.last_decile = decile
                self.stream.write(text + "\n")
                self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.draw(final=True)


@dataclass
class Outcome:
    plan: dict
    directory: Path
    results: Path
    table: object                   # pyarrow.Table, every evaluation in index order
    summary: dict
    seconds: float                  # wall time of this run (cluster start-up excluded)
    computed: list = field(default_factory=list)    # chunks computed by this run
    reused: list = field(default_factory=list)      # chunks found finished in the store
    work_seconds: float = 0.0       # sum over computed chunks of the wall time spent in the study code
    work_cpu_seconds: float = 0.0   # the same in CPU time of the worker process
    workers: int = 0
    scheduler: str = "in-process"
    startup_seconds: float = 0.0
    plots: list = field(default_factory=list)


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


class Cluster:
    """A Dask client: on an existing scheduler (``address``), or on a LocalCluster of ``workers`` processes
    with one thread each, listening on 127.0.0.1 only.  Use as a context manager."""

    def __init__(self, address: str | None = None, workers: int | None = None, timeout: float = 120.0,
                 connect_timeout: float = 20.0):
        self.address, self.workers, self.timeout, self.connect_timeout = address, workers, timeout, connect_timeout
        self.cluster = self.client = None

    def __enter__(self):
        import dask
        from distributed import Client, LocalCluster
        t0 = time.perf_counter()
        if self.address:
            try:
                self.client = Client(self.address, timeout=self.connect_timeout)
            except (OSError, TimeoutError, ValueError) as e:
                raise ConnectionError(f"cannot reach the Dask scheduler at {self.address}: {e}") from None
            want = self.workers or 1
            try:
                self.client.wait_for_workers(want, timeout=self.timeout)
            except TimeoutError:
                self.client.close()
                raise ConnectionError(f"the scheduler at {self.address} has fewer than {want} worker(s) after "
                                      f"{self.timeout:.0f} s (start them with `dask worker {self.address}`)") from None
        else:
            k = self.workers or default_workers()
            # The scheduler's small HTTP server (health routes) binds 127.0.0.1 too; when its default port
            # is taken (another cluster on this machine) it takes a free one: not worth a warning.
            with dask.config.set(WORKER_CONFIG), warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
                self.cluster = LocalCluster(n_workers=k, threads_per_worker=1, processes=True, host="127.0.0.1",
                                            dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
        self.startup_seconds = time.perf_counter() - t0
        return self

    @property
    def n_workers(self) -> int:
        return len(self.client.scheduler_info()["workers"])

    @property
    def name(self) -> str:
        return self.address or f"LocalCluster({self.n_workers} workers)"

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        return False


def plan_key(plan: dict) -> str:
    return hashlib.sha256(json.dumps(plan, sort_keys=True).encode()).hexdigest()[:16]


def run(plan: dict, model_ref: str, out: str | Path, *, scheduler: str | None = None, workers: int | None = None,
        in_process: bool = False, restart: bool = False, progress: bool = True, plots: bool = True,
        on_chunk=None, cluster: Cluster | None = None) -> Outcome:
    """Run (or resume) the sweep of ``plan`` into ``out``.

    model_ref: the model as workers resolve it (a name in models/ or a path they can read).  in_process:
    evaluate the chunks here, one after the other, without Dask.  cluster: an entered Cluster to reuse
    (else one is started for this run and stopped after).  on_chunk(k, outcome_so_far): called after each
    chunk is stored (it may raise to stop the sweep; the chunks stored stay)."""
    study = study_type(plan["kind"], plan["type"])
    out = Path(out)
    store = ChunkStore(out, plan)
    store.open(restart=restart)
    todo_all = chunks(plan)
    done = store.done()
    todo = [c for c in todo_all if c[0] not in done]
    outcome = Outcome(plan, out, out / "results.parquet", None, {}, 0.0, reused=sorted(done))
    bar = Progress(f"sweep {plan['study']}", study.unit, len(todo_all), plan["n"], len(done),
                   sum(b - a for k, a, b in todo_all if k in done), enabled=progress)

    def finished(k, cols, secs):
        store.write(k, table_from_columns(cols))
        outcome.computed.append(k)
        outcome.work_seconds += secs[0]
        outcome.work_cpu_seconds += secs[1]
        bar.update(len(cols["index"]))
        if on_chunk is not None:
            on_chunk(k, outcome)

    t0 = time.perf_counter()
    try:
        if in_process:
            for k, a, b in todo:
                cols, secs = evaluate_chunk(plan["kind"], plan["type"], model_ref, plan, a, b)
                finished(k, cols, secs)
        elif todo:
            own = cluster is None
            cl = Cluster(scheduler, workers) if own else cluster
            if own:
                cl.__enter__()
            try:
                outcome.startup_seconds = cl.startup_seconds if own else 0.0
                outcome.workers, outcome.scheduler = cl.n_workers, cl.name
                t0 = time.perf_counter()
                _run_dask(cl.client, plan, model_ref, todo, finished)
            finally:
                if own:
                    cl.__exit__(None, None, None)
    finally:
        bar.close()
    outcome.seconds = time.perf_counter() - t0
    outcome.computed.sort()
    outcome.table, outcome.results = store.consolidate(len(todo_all))
    outcome.summary = study.summarise(outcome.table, plan)
    if plots:
        outcome.plots = [Path(p) for p in study.plot(outcome.table, plan, out, plan["study"])]
    return outcome


def _run_dask(client, plan, model_ref, todo, finished) -> None:
    from distributed import as_completed
    key = plan_key(plan)
    futures = {}
    for k, a, b in todo:
        f = client.submit(evaluate_chunk, plan["kind"], plan["type"], model_ref, plan, a, b,
                          key=f"mechgen-sweep-{key}-{k}", priority=-k)
        futures[f] = k
    try:
        for f in as_completed(list(futures)):
            k = futures[f]
            try:
                cols, secs = f.result()
            except Exception as e:      # the study raised on the worker
                raise SweepError(f"chunk {k} failed on a worker: {type(e).__name__}: {e}") from e
            finished(k, cols, secs)
            f.release()
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)
