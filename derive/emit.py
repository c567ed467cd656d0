"""The one emitter: spec -> CSE (once per function) -> C99, CasADi and a JSON manifest.

All decisions (naming, CSE, constants, which checks a function needs) are made
here; the Jinja templates in ``templates/`` only lay the text out.
"""
from __future__ import annotations

import hashlib
import importlib.util
import json
import tempfile
import textwrap
from dataclasses import dataclass
from pathlib import Path

import jinja2
import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter

from .spec import Function, Spec

ROOT = Path(__file__).resolve().parent.parent
TEMPLATES = ROOT / "templates"

# Functions whose result can be non-finite for finite arguments: such a C
# function also checks its outputs and returns 2 when one is not finite.
_PARTIAL = (sp.log, sp.asin, sp.acos, sp.tan, sp.acosh, sp.atanh)


def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)


class _CPrinter(C99CodePrinter):
    """C99 with exact-constant round trips, small integer powers as products, inputs as array elements."""

    def __init__(self, names: dict[sp.Symbol, str]):
        super().__init__({"precision": 17, "strict": False})
        self._names = names

    def _print_Symbol(self, expr):
        return self._names.get(expr, super()._print_Symbol(expr))

    def _print_Pow(self, expr):
        base, exp = expr.base, expr.exp
        if exp.is_Integer and 2 <= int(exp) <= 4:
            b = self.parenthesize(base, 100)  # atomic or parenthesised
            return "(" + "*".join([b] * int(exp)) + ")"
        if exp.is_Integer and -4 <= int(exp) <= -1:
            return "(1.0/" + self._print(sp.Pow(base, -exp, evaluate=False) if exp != -1 else base).join("()") + ")"
        return super()._print_Pow(expr)

    def _print_Rational(self, expr):
        return f"({expr.p}.0/{expr.q}.0)" if expr.q != 1 else f"{expr.p}.0"

    def _print_Integer(self, expr):
        return f"{int(expr)}.0"


class _CasadiPrinter(PythonCodePrinter):
    """Python over ``casadi`` (imported as ``ca``)."""

    def __init__(self, names: dict[sp.Symbol, str]):
        super().__init__({"fully_qualified_modules": False, "standard": "python3"})
        self._names = names

    def _print_Symbol(self, expr):
        return self._names.get(expr, super()._print_Symbol(expr))

    def _print_Pow(self, expr, rational=False):
        if expr.exp == sp.S.Half:
            return f"ca.sqrt({self._print(expr.base)})"
        return f"{self.parenthesize(expr.base, 100)}**{self.parenthesize(expr.exp, 100)}"

    def _print_Rational(self, expr):
        return f"({expr.p}/{expr.q})"

    def _print_Pi(self, expr):
        return "ca.pi"

    def _print_Float(self, expr):
        return repr(float(expr))

    def _print_Piecewise(self, expr):
        # ca.if_else evaluates both branches and differentiates the chosen one (SX has no lazy branches)
        *branches, (last, cond) = expr.args
        if cond != sp.true:
            raise ValueError("a Piecewise needs a final (value, True) branch")
        out = self._print(last)
        for value, cond in reversed(branches):
            out = f"ca.if_else({self._print(cond)}, {self._print(value)}, {out})"
        return out

    def _print_And(self, expr):
        out = self._print(expr.args[0])
        for a in expr.args[1:]:
            out = f"ca.logic_and({out}, {self._print(a)})"
        return out

    def _print_Or(self, expr):
        out = self._print(expr.args[0])
        for a in expr.args[1:]:
            out = f"ca.logic_or({out}, {self._print(a)})"
        return out

    def _print_Not(self, expr):
        return f"ca.logic_not({self._print(expr.args[0])})"

    def _print_Relational(self, expr):
        return f"({self._print(expr.lhs)} {expr.rel_op} {self._print(expr.rhs)})"


def _casadi_call(ca_name):
    return lambda self, e: f"ca.{ca_name}({', '.join(self._print(a) for a in e.args)})"


for _name, _ca in {"sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos", "atan": "atan",
                   "atan2": "atan2", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "asinh": "asinh",
                   "acosh": "acosh", "atanh": "atanh", "exp": "exp",
                   "log": "log", "sqrt": "sqrt", "Abs": "fabs", "sign": "sign"}.items():
    setattr(_CasadiPrinter, f"_print_{_name}", _casadi_call(_ca))


@dataclass
class Arg:
    name: str
    rows: int
    cols: int
    unit: str
    doc: str
    is_input: bool

    @property
    def size(self):
        return self.rows * self.cols

    @property
    def doc_lines(self):
        shape = f" ({self.rows}x{self.cols})" if self.cols > 1 else ""
        unit = f" [{self.unit}]" if self.unit else ""
        return wrap(f"{'in ' if self.is_input else 'out'} {self.name}[{self.size}]{shape}: {self.doc}{unit}", 92)

    @property
    def shape_text(self):
        return f"{self.rows}" if self.cols == 1 else f"{self.rows}x{self.cols}"


def wrap(text: str, width: int = 96) -> list[str]:
    return textwrap.wrap(text, width) or [""]


@dataclass
class Kernel:
    """One function after CSE, ready to print."""

    name: str            # spec name
    c_name: str          # prefixed C symbol
    doc: str
    inputs: list[Arg]
    outputs: list[Arg]
    temps: list[tuple[sp.Symbol, sp.Expr]]
    results: list[list[sp.Expr]]   # per output, row-major elements
    ops: int
    check_outputs: bool
    input_names: dict[sp.Symbol, tuple[str, int, int, int]]  # symbol -> (arg, flat index, i, j)

    @property
    def doc_lines(self):
        return wrap(f"{self.c_name}: {self.doc}")

    @property
    def signature(self):
        ins = ",".join(f"{a.name}[{a.shape_text}]" for a in self.inputs)
        outs = ",".join(f"{a.name}[{a.shape_text}]" for a in self.outputs)
        return f"({ins})->({outs})"


def _used_temps(temps, reduced):
    """Drop CSE temporaries nothing reads (SymPy can leave some behind)."""
    needed = set().union(*(e.free_symbols for e in reduced)) if reduced else set()
    kept = []
    for sym, e in reversed(temps):
        if sym in needed:
            kept.append((sym, e))
            needed |= e.free_symbols
    return kept[::-1]


def _dependency_order(defs):
    """Definitions (symbol, expression) reordered so that each follows those it uses; stable otherwise."""
    index = {s: k for k, (s, _) in enumerate(defs)}
    deps = [sorted(index[x] for x in e.free_symbols if x in index) for _, e in defs]
    done, active, order = [False] * len(defs), [False] * len(defs), []
    for root in range(len(defs)):
        stack = [(root, 0)]
        while stack:
            k, pos = stack.pop()
            if done[k]:
                continue
            active[k] = True
            if pos < len(deps[k]):
                stack.append((k, pos + 1))
                j = deps[k][pos]
                if active[j] and not done[j]:
                    raise ValueError(f"circular definitions through {defs[j][0]}")
                if not done[j]:
                    stack.append((j, 0))
            else:
                done[k] = True
                order.append(k)
    return [defs[k] for k in order]


def _kernel(spec: Spec, fn: Function) -> Kernel:
    names = {}
    for inp in fn.inputs:
        r, c = inp.shape
        for i in range(r):
            for j in range(c):
                names[inp.symbols[i, j]] = (inp.name, i * c + j, i, j)
    flat = [list(o.expr) for o in fn.outputs]   # sympy Matrix iterates row-major
    nsteps = len(fn.steps)
    allexprs = [e for _, e in fn.steps] + [e for out in flat for e in out]
    temps, reduced = sp.cse(allexprs, symbols=sp.numbered_symbols("t"), order="canonical")
    if nsteps:
        temps = _dependency_order(temps + [(s, e) for (s, _), e in zip(fn.steps, reduced[:nsteps])])
        reduced = reduced[nsteps:]
    temps = _used_temps(temps, reduced)
    results, k = [], 0
    for out in flat:
        results.append(reduced[k:k + len(out)])
        k += len(out)
    ops = sum(sp.count_ops(e) for _, e in temps) + sum(sp.count_ops(e) for e in reduced)
    exprs = [e for _, e in temps] + reduced
    check = any(e.has(*_PARTIAL) or any(p.exp.is_negative or not p.exp.is_Integer for p in e.atoms(sp.Pow)
                                        if not p.base.is_number) for e in exprs)
    return Kernel(
        name=fn.name, c_name=f"{spec.model}_{fn.name}", doc=fn.doc,
        inputs=[Arg(a.name, *a.shape, a.unit, a.doc, True) for a in fn.inputs],
        outputs=[Arg(a.name, *a.shape, a.unit, a.doc, False) for a in fn.outputs],
        temps=temps, results=results, ops=int(ops), check_outputs=bool(check), input_names=names)


def _c_body(k: Kernel) -> dict:
    printer = _CPrinter({s: f"{arg}[{idx}]" for s, (arg, idx, _, _) in k.input_names.items()})
    return {
        "temps": [(str(s), printer.doprint(e)) for s, e in k.temps],
        "outputs": [{"name": a.name, "size": a.size,
                     "values": [printer.doprint(e) for e in vals]} for a, vals in zip(k.outputs, k.results)],
    }


def _casadi_body(k: Kernel) -> dict:
    names = {}
    for s, (arg, idx, i, j) in k.input_names.items():
        a = next(x for x in k.inputs if x.name == arg)
        names[s] = f"{arg}[{i}, {j}]" if a.cols > 1 else f"{arg}[{i}]"
    printer = _CasadiPrinter(names)
    return {
        "temps": [(str(s), printer.doprint(e)) for s, e in k.temps],
        "outputs": [{"name": a.name, "rows": a.rows, "cols": a.cols,
                     "values": [(i // a.cols, i % a.cols, printer.doprint(e)) for i, e in enumerate(vals)
                                if e != 0]}
                    for a, vals in zip(k.outputs, k.results)],
    }


def manifest(spec: Spec, kernels: list[Kernel]) -> dict:
    def arg(a: Arg):
        return {"name": a.name, "shape": [a.rows, a.cols], "size": a.size, "unit": a.unit, "doc": a.doc}
    return {
        "model": spec.model, "kind": spec.kind, "title": spec.title, "source": spec.source,
        "source_sha256": spec.source_hash, "units": spec.units,
        "functions": [{"name": k.name, "c_name": k.c_name, "doc": k.doc, "signature": k.signature,
                       "ops": k.ops, "checks_outputs": k.check_outputs,
                       "inputs": [arg(a) for a in k.inputs], "outputs": [arg(a) for a in k.outputs]}
                      for k in kernels],
        "metadata": spec.metadata,
    }


def render(spec: Spec) -> dict[str, str]:
    """All generated text files of one spec: {file name: content}."""
    env = _env()
    kernels = [_kernel(spec, f) for f in spec.functions]
    ctx = {"spec": spec, "kernels": kernels, "guard": f"MECHGEN_{spec.model.upper()}_H"}

    def preamble(template):
        return [f"autogenerated by mechgen from {spec.source} (sha256 {spec.source_hash[:16]}) with {template}.",
                "Do not modify by hand: edit the model file or the derivation and run `make regen`."]
    c_bodies = {k.name: _c_body(k) for k in kernels}
    ca_bodies = {k.name: _casadi_body(k) for k in kernels}
    files = {
        f"{spec.model}.h": env.get_template("model.h.j2").render(**ctx, preamble=preamble("templates/model.h.j2")),
        f"{spec.model}.c": env.get_template("model.c.j2").render(**ctx, bodies=c_bodies,
                                                                 preamble=preamble("templates/model.c.j2")),
        f"{spec.model}_casadi.py": env.get_template("model_casadi.py.j2").render(
            **ctx, bodies=ca_bodies, preamble=preamble("templates/model_casadi.py.j2")),
        f"{spec.model}.json": json.dumps(manifest(spec, kernels), indent=2, sort_keys=True) + "\n",
    }
    return files


def serialized_casadi(spec: Spec, casadi_source: str, workdir: Path) -> dict[str, bytes]:
    """``<fn>.casadi`` files (CasADi's own serialization) from the generated CasADi module."""
    path = workdir / f"{spec.model}_casadi.py"
    path.write_text(casadi_source)
    mod_spec = importlib.util.spec_from_file_location(f"_mechgen_{spec.model}_casadi", path)
    mod = importlib.util.module_from_spec(mod_spec)
    mod_spec.loader.exec_module(mod)
    out = {}
    for name, fn in sorted(mod.functions().items()):
        target = workdir / f"{name}.casadi"
        fn.save(str(target))
        out[target.name] = target.read_bytes()
    return out


def write(spec: Spec, outdir: Path) -> list[Path]:
    """Write every generated file of ``spec`` into ``outdir``; files whose bytes are unchanged are not touched."""
    outdir.mkdir(parents=True, exist_ok=True)
    files = {k: v.encode() for k, v in render(spec).items()}
    with tempfile.TemporaryDirectory() as tmp:
        files.update(serialized_casadi(spec, files[f"{spec.model}_casadi.py"].decode(), Path(tmp)))
    written = []
    for name, data in sorted(files.items()):
        p = outdir / name
        if not p.exists() or p.read_bytes() != data:
            p.write_bytes(data)
            written.append(p)
    stale = {p.name for p in outdir.iterdir() if p.is_file()} - set(files)
    for name in sorted(stale):
        (outdir / name).unlink()
    return written


def digest(files: dict[str, bytes]) -> str:
    h = hashlib.sha256()
    for k in sorted(files):
        h.update(k.encode() + b"\0" + files[k])
    return h.hexdigest()
