"""Compiling C for the runtime: the same flags as the Makefile, atomic writes, rebuild when sources change."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build"
# The one list of C flags, shared with the Makefile (which reads runtime/cflags.txt too).
CFLAGS = (ROOT / "runtime" / "cflags.txt").read_text().split() + ["-fPIC", "-shared"]


class BuildError(RuntimeError):
    pass


def stale(target: Path, sources: list[Path]) -> bool:
    if not target.exists():
        return True
    t = target.stat().st_mtime
    return any(s.stat().st_mtime > t for s in sources)


def compile_shared(sources: list[Path], target: Path, include: list[Path] = (), quiet: bool = False) -> Path:
    """Compile ``sources`` into the shared library ``target`` (written atomically)."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise BuildError("no C compiler found (install gcc, or set CC)")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=target.parent)
    os.close(fd)
    cmd = [cc, *CFLAGS, *(f"-I{p}" for p in include), "-o", tmp, *map(str, sources), "-lm"]
    if not quiet:
        print(f"compiling {target.relative_to(ROOT) if target.is_relative_to(ROOT) else target} ...",
              file=sys.stderr, flush=True)
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        os.unlink(tmp)
        raise BuildError(f"compiling {target.name} failed:\n{res.stderr}")
    os.replace(tmp, target)
    return target
