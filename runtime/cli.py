"""``mechgen`` (also ``python -m runtime``): one sub-command per study.

Each module in ``runtime/commands/`` adds one sub-command: it defines
``add_parser(subparsers)`` and ``run(args) -> int``.  Errors a user can fix
(bad model file, malformed numbers) print one line and exit 2; a study that
ran but did not succeed exits 1.  Every number on the command line goes through
one strict parser (:func:`number`, :func:`floats`, :func:`count`): ASCII
decimals, finite, inside a documented range.
"""
from __future__ import annotations

import argparse
import importlib
import json
import math
import pkgutil
import re
import sys
from pathlib import Path

from . import commands


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit code 2."""


class StudyFailed(Exception):
    """A study ran but its result cannot be given (e.g. it came out non-finite): exit code 1."""


# ASCII decimal only: Python's float() would also take "1_0", "inf", "nan" and other scripts' digits
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")
_COUNT = re.compile(r"[+]?[0-9]{1,12}")
LIMIT = 1e12   # default bound on |a number| typed on the command line


def number(text: str, what: str, lo: float = -LIMIT, hi: float = LIMIT) -> float:
    """One ASCII decimal number in [lo, hi]."""
    s = text.strip() if isinstance(text, str) else ""
    if not _DECIMAL.fullmatch(s):
        raise UsageError(f"{what}: expected a decimal number, got {text!r}")
    v = float(s)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise UsageError(f"{what}: expected a number in [{lo:g}, {hi:g}], got {text!r}")
    return v


def floats(text: str, count: int | None = None, what: str = "numbers", lo: float = -LIMIT,
           hi: float = LIMIT) -> list[float]:
    """Parse ``"1,2,3"`` into finite floats in [lo, hi], with a clear message otherwise."""
    if not isinstance(text, str) or not text.strip():
        raise UsageError(f"{what}: expected {count or 'some'} comma-separated numbers, got nothing")
    parts = text.split(",")
    if count is not None and len(parts) != count:
        raise UsageError(f"{what}: expected {count} comma-separated numbers, got {len(parts)}")
    if len(parts) > 10_000:
        raise UsageError(f"{what}: at most 10000 numbers")
    return [number(p, what, lo, hi) for p in parts]


def count(text: str, what: str, lo: int = 0, hi: int = 10 ** 6) -> int:
    """A whole number in [lo, hi] (ASCII digits)."""
    s = text.strip() if isinstance(text, str) else ""
    if not _COUNT.fullmatch(s) or not lo <= int(s) <= hi:
        raise UsageError(f"{what}: expected a whole number from {lo} to {hi}, got {text!r}")
    return int(s)


def counted(what: str, lo: int, hi: int):
    """An argparse ``type`` for a bounded count (errors are reported by the one-line error path)."""
    return lambda text: count(text, what, lo, hi)


def numbered(what: str, lo: float = -LIMIT, hi: float = LIMIT):
    """An argparse ``type`` for a bounded number."""
    return lambda text: number(text, what, lo, hi)


def output_dir(text: str, what: str = "--out") -> Path:
    """A folder to write into: created if missing (with its parents), refused if it is an existing file."""
    p = Path(text)
    if not text or (p.exists() and not p.is_dir()):
        raise UsageError(f"{what}: {text!r} exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"{what}: cannot create folder {text!r} ({e.strerror})") from None
    return p


def output_file(text: str, what: str, suffix: str = ".png") -> Path:
    """A file to write: ends in ``suffix``, is not a folder, and its folder exists."""
    p = Path(text)
    if p.is_dir():
        raise UsageError(f"{what}: {text!r} is a folder; give a file name ending in {suffix}")
    if p.suffix.lower() != suffix:
        raise UsageError(f"{what}: expected a file name ending in {suffix}, got {text!r}")
    if not p.parent.is_dir():
        raise UsageError(f"{what}: folder {str(p.parent)!r} does not exist")
    return p


def load_kind(model: str, kind: str, command: str):
    """Load a model for a command that takes one kind of mechanism (else a one-line usage error)."""
    from .loader import load
    m = load(model)
    if m.manifest["kind"] != kind:
        raise UsageError(f"{m.name} is a {m.manifest['kind']} model; {command} takes a {kind} model")
    return m


def _finite(obj) -> bool:
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return all(_finite(v) for v in obj)
    return True


def _nulled(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _nulled(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_nulled(v) for v in obj]
    return obj


def emit_json(obj) -> None:
    """Print one JSON object. A non-finite number never reaches JSON: it is printed as null, the object gets
    ``"status": "non-finite result"``, and the command exits 1."""
    if _finite(obj):
        print(json.dumps(obj, indent=2, allow_nan=False))
        return
    out = _nulled(obj)
    if isinstance(out, dict):
        out = {**out, "status": "non-finite result", "success": False}
    print(json.dumps(out, indent=2, allow_nan=False))
    raise StudyFailed("the result is not finite (printed as null)")


class _Parser(argparse.ArgumentParser):
    """argparse with the house's one-line errors (exit 2)."""

    def error(self, message):
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="mechgen", description="Derived kinematics and dynamics of robot mechanisms.")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        mod = importlib.import_module(f"{commands.__name__}.{info.name}")
        p = mod.add_parser(sub)
        p.set_defaults(_run=mod.run)
    return ap


_NUMBER_LIST = re.compile(r"^-(\d|\.\d|inf|nan)", re.I)


def join_negative_values(argv: list[str]) -> list[str]:
    """``--position -48,1,2`` -> ``--position=-48,1,2``: argparse would take -48,... for an option."""
    out = []
    for tok in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NUMBER_LIST.match(tok):
            out[-1] = f"{out[-1]}={tok}"
        else:
            out.append(tok)
    return out


def main(argv=None) -> int:
    from .build import BuildError
    from .loader import EvaluationError, ModelFileError, ModelNotFound

    argv = join_negative_values(list(sys.argv[1:] if argv is None else argv))
    try:
        args = parser().parse_args(argv)
    except UsageError as e:    # from an argparse `type` (counted, numbered)
        print(f"mechgen: error: {e}", file=sys.stderr)
        return 2
    except SystemExit as e:    # --help, or argparse's own one-line error
        return int(e.code or 0)
    try:
        return int(args._run(args) or 0)
    except (UsageError, ModelFileError, ModelNotFound, EvaluationError, BuildError) as e:
        print(f"mechgen {args.command}: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}",
              file=sys.stderr)
        return 2
    except StudyFailed as e:
        print(f"mechgen {args.command}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"mechgen {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:        # output piped into `head` and the like
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
