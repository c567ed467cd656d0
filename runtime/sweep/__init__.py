"""Workspace and parameter sweeps on Dask: ``mechgen sweep`` (runtime/commands/sweep.py).

- ``grid.py``: grids of named axes, counter-based random numbers (results independent of chunking);
- ``registry.py``: study types (code, per kind in ``runtime/<kind>/sweep.py``) and the ``[[sweeps]]`` studies
  declared in model files;
- ``store.py``: one Parquet file per finished chunk, written atomically, for resuming;
- ``engine.py``: plans, chunks as Dask tasks (LocalCluster or an existing scheduler), progress.
"""
