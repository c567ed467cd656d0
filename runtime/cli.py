"""``mechgen`` (also ``python -m runtime``): one sub-command per study.

Each module in ``runtime/commands/`` adds one sub-command: it defines
``add_parser(subparsers)`` and ``run(args) -> int``.  Errors a user can fix
(bad model file, malformed numbers) print one line and exit 2; a study that
ran but did not succeed exits 1.
"""
from __future__ import annotations

import argparse
import importlib
import json
import math
import pkgutil
import re
import sys

from . import commands


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit code 2."""


def floats(text: str, count: int | None = None, what: str = "numbers") -> list[float]:
    """Parse ``"1,2,3"`` into finite floats, with a clear message otherwise."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise UsageError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if count is not None and len(values) != count:
        raise UsageError(f"{what}: expected {count} comma-separated numbers, got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{what}: every number must be finite, got {text!r}")
    return values


def emit_json(obj) -> None:
    print(json.dumps(obj, indent=2, allow_nan=False))


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="mechgen", description="Derived kinematics and dynamics of robot mechanisms.")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True)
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
    from derive.model import ModelError
    from .build import BuildError
    from .loader import EvaluationError, ModelNotFound

    argv = join_negative_values(list(sys.argv[1:] if argv is None else argv))
    args = parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (UsageError, ModelError, ModelNotFound, EvaluationError, BuildError) as e:
        print(f"mechgen {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:        # output piped into `head` and the like
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
