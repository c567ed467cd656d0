"""Incremental Parquet storage of a sweep: one file per finished chunk, so an interrupted sweep resumes.

    DIR/sweep.json                the plan (study, model hash, grid or sample count, seed, chunk size)
    DIR/chunks/chunk-000012.parquet   evaluations 12*chunk .. 13*chunk-1, written atomically on arrival
    DIR/results.parquet           every chunk in evaluation order, written when the sweep is complete

A chunk file exists only when its chunk is complete (written to a temporary name, then renamed), so after
any interruption the finished chunks are exactly the files present.  Resuming with a different plan is
refused: results of two plans are never mixed.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

PLAN_FILE = "sweep.json"
RESULTS_FILE = "results.parquet"


class PlanMismatch(ValueError):
    """DIR already holds a sweep with another plan."""


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def table_from_columns(columns: dict) -> pa.Table:
    return pa.table({k: pa.array(v) for k, v in columns.items()})


class ChunkStore:
    def __init__(self, directory: str | Path, plan: dict):
        self.dir = Path(directory)
        self.chunks_dir = self.dir / "chunks"
        self.plan = plan

    def open(self, restart: bool = False) -> None:
        """Create DIR, or check that the sweep already in it has this plan (``restart``: drop its chunks)."""
        self.chunks_dir.mkdir(parents=True, exist_ok=True)
        plan_path = self.dir / PLAN_FILE
        if plan_path.exists() and not restart:
            try:
                old = json.loads(plan_path.read_text())
            except (OSError, json.JSONDecodeError):
                old = None
            if old != self.plan:
                raise PlanMismatch(f"{self.dir} holds another sweep (a different study, model, grid, seed or chunk "
                                   f"size); resume it with the same arguments, or pass --restart, or another --out")
        if restart:
            for f in self.chunks_dir.glob("chunk-*.parquet"):
                f.unlink()
            (self.dir / RESULTS_FILE).unlink(missing_ok=True)
        _atomic_write(plan_path, lambda tmp: Path(tmp).write_text(json.dumps(self.plan, indent=1, sort_keys=True)))

    def chunk_path(self, k: int) -> Path:
        return self.chunks_dir / f"chunk-{k:06d}.parquet"

    def done(self) -> set[int]:
        out = set()
        for f in self.chunks_dir.glob("chunk-*.parquet"):
            try:
                out.add(int(f.stem.split("-")[1]))
            except ValueError:
                continue
        return out

    def write(self, k: int, table: pa.Table) -> Path:
        path = self.chunk_path(k)
        _atomic_write(path, lambda tmp: pq.write_table(table, tmp))
        return path

    def read_chunk(self, k: int) -> pa.Table:
        return pq.read_table(self.chunk_path(k))

    def consolidate(self, count: int) -> tuple[pa.Table, Path]:
        """Every chunk 0..count-1 in order, as one table, also written to DIR/results.parquet."""
        table = pa.concat_tables([self.read_chunk(k) for k in range(count)])
        path = self.dir / RESULTS_FILE
        _atomic_write(path, lambda tmp: pq.write_table(table, tmp))
        return table, path
