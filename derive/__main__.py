"""``python -m derive``: derive and generate every model (or the ones named).

    python -m derive                      # every models/*.toml into generated/<model>/
    python -m derive models/x.toml        # one model
    python -m derive --out DIR ...        # into DIR/<model>/ instead
    python -m derive --check              # regenerate into a temporary folder and diff with generated/
    python -m derive --deps FILE          # write make's dependency list (model -> derive module)
"""
from __future__ import annotations

import argparse
import ast
import difflib
import sys
import tempfile
import time
from pathlib import Path

from . import emit
from .kinds import module_file, module_for
from .model import ModelError, load_model

ROOT = Path(__file__).resolve().parent.parent


def derive_file(path: Path):
    model = load_model(path, root=ROOT)
    return module_for(model).derive(model)


def generate(path: Path, out: Path) -> tuple[str, list[Path], float]:
    t0 = time.perf_counter()
    spec = derive_file(path)
    written = emit.write(spec, out / spec.model)
    return spec.model, written, time.perf_counter() - t0


COMMON = ["derive/__main__.py", "derive/emit.py", "derive/kinds.py", "derive/model.py", "derive/expr.py",
          "derive/spec.py", "templates/model.h.j2", "templates/model.c.j2", "templates/model_casadi.py.j2"]


def _imports(module: Path, seen: set[Path]) -> set[Path]:
    """The derive/ modules ``module`` imports, transitively (relative imports only)."""
    if module in seen or not module.exists():
        return seen
    seen.add(module)
    for node in ast.walk(ast.parse(module.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            names = [node.module] if node.module else [a.name for a in node.names]
            for n in names:
                _imports(module.parent / f"{n.split('.')[0]}.py", seen)
    return seen


def make_rules(models: list[Path]) -> str:
    """Make rules: derive a model when its file or its derive code changes; compile when its C changes."""
    out = ["# written by `python -m derive --deps`; do not edit"]
    for p in models:
        m = load_model(p, root=ROOT)
        module_for(m)
        rel = p.resolve().relative_to(ROOT)
        deps = sorted({str(x.relative_to(ROOT)) for x in _imports(module_file(m.kind), set())} | set(COMMON))
        n = m.name
        out += [
            f"build/{n}/derived.stamp: {rel} {' '.join(deps)} | $(STAMP)",
            f"\t$(VPY) -m derive {rel}",
            "\t@mkdir -p $(@D) && touch $@",
            f"build/{n}/lib{n}.so: build/{n}/derived.stamp generated/{n}/{n}.c generated/{n}/{n}.h",
            f"\t$(CC) $(CFLAGS) $(SOFLAGS) -o $@ generated/{n}/{n}.c -lm",
            f"MODEL_LIBS += build/{n}/lib{n}.so",
        ]
    return "\n".join(out) + "\n"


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m derive", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="*", type=Path)
    ap.add_argument("--out", type=Path, default=ROOT / "generated")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--deps", type=Path)
    args = ap.parse_args(argv)
    models = args.models or sorted((ROOT / "models").glob("*.toml"))
    try:
        if args.deps:
            args.deps.parent.mkdir(parents=True, exist_ok=True)
            args.deps.write_text(make_rules(models))
            return 0
        if args.check:
            stale = []
            with tempfile.TemporaryDirectory() as tmp:
                for p in models:
                    name, _, secs = generate(p, Path(tmp))
                    d = _diff(args.out / name, Path(tmp) / name) if (args.out / name).is_dir() else [
                        f"missing: {args.out / name}"]
                    print(f"[check] {name}: {'stale' if d else 'up to date'} ({secs:.1f} s)", flush=True)
                    if d:
                        stale.append(name)
                        print("\n".join(d))
            if stale:
                print(f"generated/ is stale for {', '.join(stale)}: run `make regen` and commit the result.")
                return 1
            return 0
        for i, p in enumerate(models, 1):
            print(f"[{i}/{len(models)}] deriving {p.name} ...", end=" ", flush=True)
            name, written, secs = generate(p, args.out)
            print(f"{name}: {len(written)} file(s) rewritten in {secs:.1f} s", flush=True)
        return 0
    except ModelError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
