"""``mechgen export MODEL --out DIR [--precision double|float]``: a self-contained C package of the model for a
controller (generated C, the runtime solvers it needs, the robot's constants as C, CMake, Makefile, pkg-config,
an example controller, a README). See runtime/export.py."""
from __future__ import annotations

from ..cli import UsageError, emit_json, output_dir


def add_parser(sub):
    p = sub.add_parser("export", help="export a C package of a model for a controller", description=__doc__)
    p.add_argument("model", metavar="MODEL", help="a model name in models/ or a path to a model file")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write the package into (created)")
    p.add_argument("--precision", default="double", choices=["double", "float"],
                   help="scalar type of the package (float: serial models)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def run(args) -> int:
    from ..export import ExportError, export, main_summary
    out = output_dir(args.out, "--out")
    try:
        summary = export(args.model, out, args.precision)
    except ExportError as e:
        raise UsageError(str(e)) from None
    if args.json:
        emit_json(summary)
    else:
        print(main_summary(summary))
    return 0
