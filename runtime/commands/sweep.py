"""``mechgen sweep MODEL [--study NAME] [--n N | --grid AXIS=SPEC ...] [--scheduler ADDRESS] [--workers K] --out DIR``

Runs one of the sweep studies declared in the model file (``[[sweeps]]`` tables; the first one without
``--study``) in chunks on Dask: a LocalCluster of K worker processes (default: one per core) on this machine,
or the cluster of an existing scheduler (``--scheduler tcp://HOST:8786``, started with ``dask scheduler`` and
``dask worker``).  Each finished chunk is written to DIR/chunks/ at once; running the same command again
resumes an interrupted sweep without recomputing finished chunks.  Writes DIR/results.parquet (one row per
evaluation), DIR/summary.json and plots.  ``--grid`` replaces declared axes: ``x=-10:10:21`` (21 points,
ends included) or ``x=1,2,5``; ``--n`` the sample count of random studies.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..cli import UsageError, counted, emit_json, output_dir


def add_parser(sub):
    p = sub.add_parser("sweep", help="workspace and parameter sweeps on Dask (local cluster, or --scheduler)",
                       description=__doc__)
    p.add_argument("model", metavar="MODEL", help="a model name in models/ or a path to a model file")
    p.add_argument("--study", help="a [[sweeps]] name of the model (default: its first)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--n", type=counted("--n", 1, 10 ** 9), help="number of random samples (random studies)")
    g.add_argument("--grid", action="append", default=[], metavar="AXIS=SPEC",
                   help="replace a grid axis: AXIS=START:STOP:COUNT or AXIS=V1,V2,... (repeatable)")
    p.add_argument("--seed", type=counted("--seed", 0, 2 ** 20 - 1), help="random stream (random studies; default: the declaration's)")
    p.add_argument("--chunk", type=counted("--chunk", 1, 10 ** 8), help="evaluations per task (default: the declaration's)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--workers", type=counted("--workers", 1, 1024), help="LocalCluster worker processes (default: one per core); with "
                                                "--scheduler: wait until that many workers are connected")
    p.add_argument("--in-process", action="store_true", help="evaluate the chunks in this process, without Dask")
    p.add_argument("--out", help="folder of the sweep (default out/<model>_<study>)")
    p.add_argument("--restart", action="store_true", help="discard the chunks already in --out and start again")
    p.add_argument("--list", action="store_true", help="list the model's sweep studies and exit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--no-plots", action="store_true", help="skip the plots")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def _declarations(args):
    from ..freshness import identify
    from ..loader import MODELS, resolve
    from ..sweep.registry import DeclarationError, declarations
    model_file = Path(resolve(args.model))
    ident = identify(model_file)
    if ident is None:
        raise UsageError(f"{model_file}: expected a model file (TOML) with string keys 'name' and 'kind'")
    try:
        decls = declarations(model_file)
    except DeclarationError as e:
        raise UsageError(str(e)) from None
    ref = model_file.stem if model_file.parent.resolve() == MODELS.resolve() else str(model_file.resolve())
    return model_file, decls, ref, ident


def run(args) -> int:
    from ..sweep import engine
    from ..sweep.grid import GridError
    from ..sweep.registry import studies_of
    from ..sweep.store import PlanMismatch

    model_file, decls, model_ref, model = _declarations(args)
    if args.list:
        rows = [{"name": d.name, "type": d.study.type, "doc": d.study.doc, "n": d.n, "chunk": d.chunk,
                 "axes": {k: list(a.values) if len(a.values) <= 4 else
                          f"{a.values[0]} .. {a.values[-1]} ({len(a.values)})" for k, a in d.grid.items()}}
                for d in decls]
        if args.json:
            emit_json({"model": model.name, "studies": rows})
        else:
            for r in rows:
                print(f"{r['name']}: {r['type']} ({r['doc']}), {r['n']} evaluations, chunks of {r['chunk']}")
        return 0
    if not decls:
        types = ", ".join(sorted(studies_of(model.kind))) or "none"
        raise UsageError(f"{model.name} declares no [[sweeps]] study (study types of kind {model.kind}: {types})")
    if args.study is None:
        decl = decls[0]
    else:
        by_name = {d.name: d for d in decls}
        if args.study not in by_name:
            raise UsageError(f"--study {args.study!r}: {model.name} declares {', '.join(by_name)}")
        decl = by_name[args.study]
    if args.in_process and (args.scheduler or args.workers):
        raise UsageError("--in-process runs without Dask: no --scheduler or --workers with it")
    try:
        plan = engine.make_plan(decl, model.name, model_file, n=args.n, grid=args.grid, chunk=args.chunk,
                                seed=args.seed)
    except GridError as e:
        raise UsageError(str(e)) from None
    out = output_dir(args.out or f"out/{model.name}_{decl.name}")
    try:
        outcome = engine.run(plan, model_ref, out, scheduler=args.scheduler, workers=args.workers,
                             in_process=args.in_process, restart=args.restart, progress=not args.no_progress,
                             plots=not args.no_plots)
    except (PlanMismatch, ConnectionError) as e:
        raise UsageError(str(e)) from None
    except engine.SweepError as e:
        report = {"study": decl.name, "model": model.name, "status": "failed", "message": str(e),
                  "chunks_stored": len(engine.ChunkStore(out, plan).done())}
        if args.json:
            emit_json(report)
        else:
            print(f"mechgen sweep: {e} (finished chunks stay in {out}; fix and run again to resume)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        done = len(engine.ChunkStore(out, plan).done())
        print(f"\nmechgen sweep: interrupted; {done} finished chunk(s) stored in {out}: run the same command to "
              f"resume", file=sys.stderr)
        raise
    report = {"study": decl.name, "model": model.name, "type": plan["type"], "status": "ok", "n": plan["n"],
              "seconds": outcome.seconds, "results": str(outcome.results), "summary": outcome.summary,
              "chunks": {"total": len(engine.chunks(plan)), "chunk_size": plan["chunk"],
                         "computed": len(outcome.computed), "reused": len(outcome.reused)},
              "workers": outcome.workers, "scheduler": outcome.scheduler,
              "startup_seconds": outcome.startup_seconds, "work_seconds": outcome.work_seconds,
              "plots": [str(p) for p in outcome.plots]}
    (out / "summary.json").write_text(json.dumps(report, indent=1, allow_nan=False))
    if args.json:
        emit_json(report)
        return 0
    print(f"{model.name} {decl.name} ({plan['type']}): {plan['n']} evaluations in {outcome.seconds:.2f} s "
          f"on {outcome.scheduler}; {report['chunks']['computed']} chunk(s) computed, "
          f"{report['chunks']['reused']} reused")
    for k, v in outcome.summary.items():
        print(f"  {k}: {json.dumps(v, allow_nan=False)}")
    print(f"  results: {outcome.results}")
    for p in outcome.plots:
        print(f"  plot: {p}")
    return 0
