"""The shared cffi FFI and the runtime C library (every ``runtime/c/*.c`` in one ``.so``).

Declarations come from the headers themselves: the text between the lines
``/* cdef-begin */`` and ``/* cdef-end */`` of each header is given to cffi, so
a header is the one place an interface is written down.
"""
from __future__ import annotations

import re
from pathlib import Path

from cffi import FFI

from .build import BUILD, ROOT, compile_shared, stale

ffi = FFI()
RUNTIME_C = ROOT / "runtime" / "c"
_CDEF = re.compile(r"/\* cdef-begin \*/\n(.*?)/\* cdef-end \*/", re.S)
_seen: set[str] = set()
_lib = None


def cdef_from_header(text: str) -> str:
    """The cffi-readable block of a header (comments kept out)."""
    blocks = _CDEF.findall(text)
    body = "\n".join(blocks)
    return re.sub(r"/\*.*?\*/", "", body, flags=re.S)


def include_order(headers: list[Path]) -> list[Path]:
    """Headers ordered so that each comes after the project headers it #includes (cffi needs types first)."""
    by_name = {h.name: h for h in headers}
    done: list[Path] = []

    def visit(h: Path, trail: tuple = ()):
        if h in done or h in trail:
            return
        for dep in re.findall(r'^#include "([^"]+)"', h.read_text(), re.M):
            if dep in by_name:
                visit(by_name[dep], trail + (h,))
        done.append(h)
    for h in sorted(headers):
        visit(h)
    return done


def cdef(text: str) -> None:
    """Declare ``text`` once in the shared FFI (identical repeats are ignored)."""
    if text not in _seen:
        ffi.cdef(text, override=True)
        _seen.add(text)


def lib():
    """The runtime C library, compiled first if any runtime/c source is newer than it."""
    global _lib
    if _lib is None:
        sources = sorted(RUNTIME_C.glob("*.c"))
        headers = sorted(RUNTIME_C.glob("*.h"))
        target = BUILD / "libmechgen_runtime.so"
        if stale(target, sources + headers):
            compile_shared(sources, target, include=[RUNTIME_C])
        cdef("\n".join(cdef_from_header(h.read_text()) for h in include_order(headers)))
        _lib = ffi.dlopen(str(target))
    return _lib
