"""``python -m derive``: derive and generate models.

    python -m derive                      # every models/*.toml into generated/<model>/
    python -m derive models/x.toml        # one model (a file in any models/ folder goes to the generated/
                                          # folder beside it: tests/models/x.toml -> tests/generated/x/)
    python -m derive --stale              # only the models whose content hash differs from generated/ (make)
    python -m derive --fresh              # fail unless generated/ is current by content hash (fast; make test)
    python -m derive --out DIR ...        # into DIR/<model>/ instead
    python -m derive --check              # regenerate into a temporary folder and diff with generated/
    python -m derive --check --jobs 2     # two models at a time (one process each; also for deriving, --stale)

Whether a model is current is decided by its content hash (runtime/freshness.py: the parsed model, the derive
modules of its kind, the templates, the SymPy and CasADi versions), never by file times.
"""
from __future__ import annotations

import argparse
import difflib
import sys
import tempfile
import time
from pathlib import Path

from runtime.freshness import committed_root, current, identify

ROOT = Path(__file__).resolve().parent.parent


def derive_file(path: Path):
    from .kinds import derive
    from .model import load_model
    return derive(load_model(path, root=ROOT))


def generate(path: Path, out: Path) -> tuple[str, list[str], float]:
    """Derive one model file and write its generated files into ``out/<model>/`` (atomically)."""
    from . import emit
    from .progress import report
    t0 = time.perf_counter()
    spec = derive_file(path)
    report(f"emitting C99, CasADi and the manifest ({len(spec.functions)} functions)")
    written = emit.write(spec, out / spec.model)
    return spec.model, written, time.perf_counter() - t0


def out_for(path: Path, out: Path | None) -> Path:
    """``--out`` when given, else the model's committed generated/ folder (generated/ for any other file)."""
    return out or committed_root(path) or ROOT / "generated"


def is_current(path: Path, out: Path) -> bool:
    ident = identify(path)
    return ident is not None and current(out / ident.name, ident.name, ident.digest)


def _diff(a: Path, b: Path) -> list[str]:
    lines = []
    names = sorted({p.name for p in a.iterdir()} | {p.name for p in b.iterdir()})
    for name in names:
        pa, pb = a / name, b / name
        if not pa.exists() or not pb.exists():
            lines.append(f"{'missing' if not pa.exists() else 'extra'}: {pa}")
            continue
        da, db = pa.read_bytes(), pb.read_bytes()
        if da == db:
            continue
        try:
            lines += list(difflib.unified_diff(da.decode().splitlines(), db.decode().splitlines(),
                                               str(pa), f"regenerated/{name}", lineterm="", n=1))[:40]
        except UnicodeDecodeError:
            lines.append(f"binary differs: {pa}")
    return lines


def _generated(models: list[Path], dest_of, jobs: int):
    """(model file, generate()'s result) for each model, in the order they finish, each written into
    ``dest_of(model file)``; ``jobs`` processes at a time. A derivation is single-threaded SymPy: on a 2-core machine
    two side by side halve `make check-generated` and a regeneration."""
    if jobs <= 1 or len(models) <= 1:
        for p in models:
            yield p, generate(p, dest_of(p))
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(generate, p, dest_of(p)): p for p in models}
        for f in as_completed(futures):
            yield futures[f], f.result()


def _check(models: list[Path], out: Path | None, jobs: int = 1) -> int:
    stale = []
    with tempfile.TemporaryDirectory() as tmp:
        for p, (name, _, secs) in _generated(models, lambda _p: Path(tmp), jobs):
            dest = out_for(p, out) / name
            d = _diff(dest, Path(tmp) / name) if dest.is_dir() else [f"missing: {dest}"]
            print(f"[check] {name}: {'stale' if d else 'up to date'} ({secs:.1f} s)", flush=True)
            if d:
                stale.append(name)
                print("\n".join(d))
    if stale:
        print(f"generated/ is stale for {', '.join(stale)}: run `make regen` and commit the result.")
        return 1
    return 0


def _fresh(models: list[Path], out: Path | None) -> int:
    stale = [p for p in models if not is_current(p, out_for(p, out))]
    for p in stale:
        print(f"stale: {p.relative_to(ROOT) if p.is_relative_to(ROOT) else p} (its content hash differs from "
              f"generated/, or a generated file was edited)")
    if stale:
        print("generated/ is stale: run `make regen` and commit the result.")
        return 1
    print(f"generated/ is current for all {len(models)} model(s) (content hash)")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m derive", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="*", type=Path)
    ap.add_argument("--out", type=Path, help="write into OUT/<model>/ (default: the generated/ folder beside the "
                    "model's models/ folder)")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="regenerate into a temporary folder and diff")
    mode.add_argument("--fresh", action="store_true", help="fail unless generated/ is current by content hash")
    mode.add_argument("--stale", action="store_true", help="derive only the models that are not current")
    ap.add_argument("--jobs", type=int, default=1, metavar="N", help="N models at a time (one process each)")
    args = ap.parse_args(argv)
    if not 1 <= args.jobs <= 64:
        ap.error("--jobs: expected a number from 1 to 64")
    models = [p.resolve() for p in args.models] or sorted((ROOT / "models").glob("*.toml"))
    try:
        if args.fresh:
            return _fresh(models, args.out)
        if args.check:
            return _check(models, args.out, args.jobs)
        todo = [p for p in models if not (args.stale and is_current(p, out_for(p, args.out)))]
        if args.stale and not todo:
            print(f"generated/ is current for all {len(models)} model(s): nothing to derive", flush=True)
        if args.jobs > 1 and len(todo) > 1:      # side by side: a line as each one finishes
            print(f"deriving {len(todo)} models, {args.jobs} at a time: {', '.join(p.name for p in todo)}",
                  flush=True)
            for i, (p, (name, written, secs)) in enumerate(
                    _generated(todo, lambda p: out_for(p, args.out), args.jobs), 1):
                print(f"[{i}/{len(todo)}] {p.name}: {len(written)} file(s) rewritten in {secs:.1f} s", flush=True)
            return 0
        for i, p in enumerate(todo, 1):
            print(f"[{i}/{len(todo)}] deriving {p.name} ...", end=" ", flush=True)
            name, written, secs = generate(p, out_for(p, args.out))
            print(f"{name}: {len(written)} file(s) rewritten in {secs:.1f} s", flush=True)
        return 0
    except KeyboardInterrupt:
        print("\ninterrupted: generated folders hold their previous or their new generation, never a mixture",
              file=sys.stderr)
        return 130
    except Exception as e:   # a located ModelError, or a derivation that failed: one line, exit 2
        from .model import ModelError
        if isinstance(e, ModelError):
            print(f"error: {e}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
