"""C objects compiled once per content and shared between the tests that need the same one.

The sanitizer builds of test_c_hostile.py, test_generated.py and test_ik.py compile the same generated and
runtime sources with the same flags (a generated model takes seconds at -O0 under the sanitizers). An object is
keyed by the compiler, the flags, the source's path and bytes and the bytes of every header it can include (its
own folder and runtime/c), and kept in build/test_objects/: written atomically, so the pytest-xdist workers of a
run, and later runs, share it; `make clean` removes it."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RUNTIME_C = ROOT / "runtime" / "c"
CACHE = ROOT / "build" / "test_objects"
# -O0: the sanitizers check as much there, and an optimising sanitizer build of the long straight-line generated
# code takes minutes; the strict warnings as in runtime/cflags.txt
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
SANITIZED = ["-std=c99", "-O0", "-g", "-Wall", "-Wextra", "-Werror", "-pedantic", *SANITIZE]


@lru_cache(maxsize=None)
def _version(cc: str) -> str:
    return subprocess.run([cc, "--version"], capture_output=True, text=True).stdout


def include_dirs(src: Path) -> list[Path]:
    """runtime/c, and the source's own folder (a generated model's header sits beside its .c)."""
    return [RUNTIME_C] + ([src.parent] if src.parent != RUNTIME_C else [])


def compiled(cc: str, src: Path, flags=SANITIZED) -> Path:
    """The object of ``src`` compiled by ``cc`` with ``flags`` (and include_dirs); a failed build fails the test."""
    src = Path(src)
    dirs = include_dirs(src)
    h = hashlib.sha256(json.dumps([cc, _version(cc), list(flags), str(src)]).encode())
    h.update(src.read_bytes())
    for d in dirs:
        for header in sorted(d.glob("*.h")):
            h.update(header.name.encode() + b"\0" + header.read_bytes())
    obj = CACHE / f"{src.stem}-{h.hexdigest()[:24]}.o"
    if obj.is_file():
        return obj
    CACHE.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{src.stem}-", suffix=".o", dir=CACHE)
    os.close(fd)
    cmd = [cc, *flags, *[f"-I{d}" for d in dirs], "-c", str(src), "-o", tmp]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode:
        os.unlink(tmp)
        pytest.fail(f"build failed: {' '.join(cmd)}\n{res.stderr[-4000:]}")
    os.replace(tmp, obj)
    return obj
