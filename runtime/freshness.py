"""What determines a model's generated code, as one content hash.

The hash covers the parsed model (so a comment edit changes nothing), the model file's path as the generated
headers name it, the derive modules its kind uses (followed through their imports), the shared derive modules,
the templates, and the SymPy and CasADi versions.  ``make`` and the loader both decide from it whether a model
must be derived again, so this module uses the standard library only: checking freshness never imports SymPy.
"""
from __future__ import annotations

import ast
import hashlib
import json
import re
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DERIVE = ROOT / "derive"
TEMPLATES = ROOT / "templates"
# what every kind's derivation goes through
SHARED = ("emit.py", "spec.py", "model.py", "expr.py", "kinds.py")
VERSIONED = ("sympy", "casadi")
HASH_KEY = "content_sha256"
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,47}")


@dataclass(frozen=True)
class Identity:
    """Name, kind and content hash of a model file (None when the file cannot be read as a model)."""

    path: Path
    name: str
    kind: str
    digest: str


def derive_modules(kind: str) -> list[Path]:
    """derive/<kind>.py, the shared modules and every derive module they import (relative or ``derive.x``)."""
    return sorted(_closure((DERIVE / f"{kind}.py", *(DERIVE / s for s in SHARED))))


def _closure(start) -> frozenset[Path]:
    seen: set[Path] = set()
    todo = list(start)
    while todo:
        p = todo.pop()
        if p in seen or not p.is_file():
            continue
        seen.add(p)
        todo += _imports(p)
    return frozenset(seen)


@lru_cache(maxsize=None)
def _imports(module: Path) -> tuple[Path, ...]:
    out = []
    for node in ast.walk(ast.parse(module.read_text(encoding="utf-8"))):
        names = []
        if isinstance(node, ast.ImportFrom):
            if node.level == 1:
                names = [node.module] if node.module else [a.name for a in node.names]
            elif node.level == 0 and node.module and node.module.split(".")[0] == "derive":
                rest = node.module.split(".")[1:]
                names = rest[:1] if rest else [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name.split(".")[1] for a in node.names if a.name.startswith("derive.")]
        out += [DERIVE / f"{n.split('.')[0]}.py" for n in names if n]
    return tuple(out)


@lru_cache(maxsize=None)
def _file_digest(path: Path, mtime_ns: int, size: int) -> bytes:
    return hashlib.sha256(path.read_bytes()).digest()


def _versions() -> str:
    out = []
    for pkg in VERSIONED:
        try:
            out.append(f"{pkg}=={metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            out.append(f"{pkg}==absent")
    return ";".join(out)


def display_path(path: Path) -> str:
    """The model file's path as generated files name it (relative to the project where it is inside it)."""
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def identify(path: Path) -> Identity | None:
    """The model file's name, kind and content hash, or None if it is not a readable TOML table with both."""
    try:
        data = tomllib.loads(Path(path).read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError, ValueError):
        return None
    name, kind = data.get("name"), data.get("kind")
    if not isinstance(name, str) or not isinstance(kind, str) or not (_IDENT.fullmatch(name) and _IDENT.fullmatch(kind)):
        return None   # derive will say what is wrong; a name or kind is never used as a path before that
    return Identity(Path(path), name, kind, content_hash(Path(path), data, kind))


# Study declarations ([[sweeps]], [[ocp]]): top-level keys of every kind, read at run time, so declaring or editing
# one leaves the model's generated code current (derive/kinds.COMMON_KEYS takes them from here)
STUDY_KEYS = ("sweeps", "ocp")


def content_hash(path: Path, data: dict, kind: str) -> str:
    data = {k: v for k, v in data.items() if k not in STUDY_KEYS}
    h = hashlib.sha256()
    h.update(b"model\0" + json.dumps(data, sort_keys=True, default=str, ensure_ascii=True).encode() + b"\0")
    h.update(b"path\0" + display_path(path).encode() + b"\0")
    sources = derive_modules(kind) + sorted(TEMPLATES.glob("*.j2"))
    for p in sources:
        st = p.stat()
        rel = p.relative_to(ROOT) if p.is_relative_to(ROOT) else Path(p.parent.name, p.name)
        h.update(str(rel).encode() + b"\0" + _file_digest(p, st.st_mtime_ns, st.st_size))
    h.update(b"versions\0" + _versions().encode())
    return h.hexdigest()


def file_digests(directory: Path, names) -> dict[str, str]:
    return {n: hashlib.sha256((directory / n).read_bytes()).hexdigest() for n in sorted(names)}


def current(directory: Path, name: str, digest: str) -> bool:
    """True when ``directory`` holds a complete generation of this content: its manifest carries ``digest`` and
    every file it lists has the bytes it lists (a folder left half-written by an interrupt is not current)."""
    man = directory / f"{name}.json"
    try:
        manifest = json.loads(man.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if manifest.get(HASH_KEY) != digest:
        return False
    files = manifest.get("files")
    if not isinstance(files, dict) or not files:
        return False
    try:
        return file_digests(directory, files) == files
    except OSError:
        return False


def committed_root(path: Path) -> Path | None:
    """Where the committed generated code of a model file lives: a file in a folder named ``models`` has it in
    the ``generated`` folder beside that one (models/ -> generated/, tests/models/ -> tests/generated/). Any
    other model file has none; the loader derives it on demand into the build cache."""
    path = Path(path).resolve()
    return path.parent.parent / "generated" if path.parent.name == "models" else None
