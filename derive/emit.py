"""The one emitter: spec -> CSE (once per function) -> C99, CasADi and a JSON manifest.

All decisions (naming, CSE, constants, which checks a function needs) are made
here; the Jinja templates in ``templates/`` only lay the text out.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib.util
import json
import os
import shutil
import signal
import tempfile
import textwrap
from dataclasses import dataclass, replace
from pathlib import Path

import jinja2
import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter

from runtime.freshness import HASH_KEY

from .spec import Function, Spec

ROOT = Path(__file__).resolve().parent.parent
TEMPLATES = ROOT / "templates"

# An output needs a finiteness check unless an interval bound proves it finite for every finite input: the
# bound propagates |number|, |sin|, |cos| <= 1 through sums, products and integer powers; anything else (an
# input used directly, a division, exp, log, sqrt, ...) is unbounded. |sin|, |cos| <= 1 holds only for a finite
# argument: an input (checked on entry), an input times a number of magnitude <= 1, an input plus a number
# below 1e290 (half an ulp of DBL_MAX: the sum rounds, it cannot overflow), or a bounded expression;
# sin(q1 + q2) can be sin(inf) = NaN.
_FINITE_LIMIT = 1e300
# The same two limits for single-precision generation (FLT_MAX = 3.4e38, half an ulp of it 1e31).
_FLOAT_LIMITS = (1e36, 1e30)


def output_bound(exprs, limits=(_FINITE_LIMIT, 1e290), bounds=None) -> float:
    """An upper bound on |value| of every expression for all finite inputs (inf when none is known); bounds: the
    inputs' symbols whose magnitude is checked on entry (Input.bound), and that bound."""
    memo: dict = {}
    limit, add_limit = limits
    bounds = bounds or {}

    def finite(e) -> bool:
        if e.is_Symbol:
            return True
        coeff, rest = e.as_coeff_Mul()
        if coeff != 1 and rest.is_Symbol and abs(float(coeff)) <= 1.0:
            return True
        if e.is_Add:
            const, rest = e.as_coeff_Add()
            if const != 0 and abs(float(const)) <= add_limit and not rest.is_Add and finite(rest):
                return True
        return bound(e) <= limit

    def bound(e) -> float:
        if e in memo:
            return memo[e]
        if e.is_Number:
            b = abs(float(e))
        elif e.is_Symbol:
            b = bounds.get(e, float("inf"))
        elif isinstance(e, (sp.sin, sp.cos)):
            b = 1.0 if finite(e.args[0]) else float("inf")
        elif e.is_Add:
            b = sum(bound(a) for a in e.args)
        elif e.is_Mul:
            b = 1.0
            for a in e.args:
                b *= bound(a)
                if b == float("inf"):
                    break
        elif e.is_Pow and e.exp.is_Integer and int(e.exp) > 0:
            b = bound(e.base) ** int(e.exp) if bound(e.base) < 1e100 else float("inf")
        elif e.is_number and e.is_real:
            b = abs(float(e))
        else:
            b = float("inf")
        memo[e] = b
        return b
    worst = 0.0
    for e in exprs:
        worst = max(worst, bound(e))
        if worst > limit:
            return float("inf")
    return worst


def _printable(text) -> str:
    """One line of printable ASCII: control characters and other spaces become spaces, other characters U+XXXX."""
    return "".join(ch if " " <= ch <= "~" else " " if not ch.isprintable() or ch.isspace() else f"U+{ord(ch):04X}"
                   for ch in str(text))


def c_comment(text) -> str:
    """Text that stays inside a C block comment: it cannot close the comment or open another, and carries no
    backslash (a trailing one would splice the next line) and no newline."""
    s = _printable(text).replace("\\", "(backslash)")
    while "*/" in s or "/*" in s:
        s = s.replace("*/", "* /").replace("/*", "/ *")
    return s


def py_docstring(text) -> str:
    """Text that stays inside a Python triple-quoted string: quotes and backslashes escaped, no newline."""
    return _printable(text).replace("\\", "\\\\").replace('"', '\\"')


def _env() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters.update(c_comment=c_comment, py_docstring=py_docstring)
    return env


def _exact_double(r: sp.Rational) -> bool:
    """Numerator and denominator exact in a double: p.0/q.0 is then the correctly rounded quotient, exactly as
    the constant reads. Larger ones (the rational stand-ins of a general chain's constants: 100-digit integers)
    are written as the nearest double instead: shorter by far, and one rounding where p.0/q.0 has three."""
    return abs(r.p) <= 2 ** 53 and r.q <= 2 ** 53


def _nearest(r: sp.Rational, suffix: str) -> str:
    """The nearest double to r (Python's int / int is correctly rounded), written to round-trip; with the float
    suffix, the nearest float's 9 digits."""
    v = r.p / r.q
    return (f"{v:.9g}" if suffix else repr(v)) + suffix


class _CPrinter(C99CodePrinter):
    """C99 with exact-constant round trips, small integer powers as products, inputs as array elements.
    ``precision="float"``: f-suffixed constants rounded to float (9 digits) and the float functions (sinf, ...),
    so nothing is promoted to double."""

    def __init__(self, names: dict[sp.Symbol, str], precision: str = "double"):
        # math_macros off: M_PI, M_SQRT2 are not C99
        if precision == "float":
            from sympy.codegen.ast import float32, real
            super().__init__({"precision": 9, "strict": False, "type_aliases": {real: float32}, "math_macros": {}})
        else:
            super().__init__({"precision": 17, "strict": False, "math_macros": {}})
        self._names = names
        self._f = "f" if precision == "float" else ""

    def _print_NumberSymbol(self, expr):
        return repr(float(expr)) + self._f   # pi, E, ...: the nearest double, written to round-trip

    _print_Pi = _print_Exp1 = _print_NumberSymbol

    def _print_Symbol(self, expr):
        return self._names.get(expr, super()._print_Symbol(expr))

    def _print_Pow(self, expr):
        base, exp = expr.base, expr.exp
        if exp.is_Integer and 2 <= int(exp) <= 4:
            b = self.parenthesize(base, 100)  # atomic or parenthesised
            return "(" + "*".join([b] * int(exp)) + ")"
        if exp.is_Integer and -4 <= int(exp) <= -1:
            return f"(1.0{self._f}/" + self._print(sp.Pow(base, -exp, evaluate=False) if exp != -1 else base).join("()") + ")"
        return super()._print_Pow(expr)

    def _print_Rational(self, expr):
        f = self._f
        if not _exact_double(expr):
            return f"({_nearest(expr, self._f)})"
        return f"({expr.p}.0{f}/{expr.q}.0{f})" if expr.q != 1 else f"{expr.p}.0{f}"

    def _print_Integer(self, expr):
        return f"{int(expr)}.0{self._f}" if _exact_double(expr) else f"({_nearest(expr, self._f)})"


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
        return f"({expr.p}/{expr.q})" if _exact_double(expr) else f"({_nearest(expr, '')})"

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

    def _nested(self, expr, call):
        """An n-ary And, Or, Max, Min as nested binary CasADi calls."""
        out = self._print(expr.args[0])
        for a in expr.args[1:]:
            out = f"{call}({out}, {self._print(a)})"
        return out

    def _print_And(self, expr):
        return self._nested(expr, "ca.logic_and")

    def _print_Or(self, expr):
        return self._nested(expr, "ca.logic_or")

    def _print_Max(self, expr):
        return self._nested(expr, "ca.fmax")

    def _print_Min(self, expr):
        return self._nested(expr, "ca.fmin")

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
    bound: float | None = None    # inputs: |x| <= bound checked on entry instead of finiteness

    @property
    def size(self):
        return self.rows * self.cols

    @property
    def doc_lines(self):
        shape = f" ({self.rows}x{self.cols})" if self.cols > 1 else ""
        unit = f" [{self.unit}]" if self.unit else ""
        bound = f" (|each| <= {self.bound!r}, else MECHGEN_EINPUT)" if self.bound is not None else ""
        return wrap(f"{'in ' if self.is_input else 'out'} {self.name}[{self.size}]{shape}: {self.doc}{unit}{bound}",
                    92)

    @property
    def bound_text(self):
        return repr(float(self.bound))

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
    output_bound: float   # |every output| <= this for all finite inputs (inf: unknown, so outputs are checked)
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


def input_bounds(fn: Function) -> dict:
    return {s: i.bound for i in fn.inputs if i.bound is not None for s in i.symbols}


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
    bound = output_bound(allexprs, bounds=input_bounds(fn))
    return Kernel(
        name=fn.name, c_name=f"{spec.model}_{fn.name}", doc=fn.doc,
        inputs=[Arg(a.name, *a.shape, a.unit, a.doc, True, a.bound) for a in fn.inputs],
        outputs=[Arg(a.name, *a.shape, a.unit, a.doc, False) for a in fn.outputs],
        temps=temps, results=results, ops=int(ops), check_outputs=bound > _FINITE_LIMIT,
        output_bound=bound, input_names=names)


# conditions (not Symbol, which SymPy also counts as a Boolean)
_CONDITIONS = (sp.core.relational.Relational, sp.logic.boolalg.BooleanFunction, sp.logic.boolalg.BooleanAtom)


def _c_body(k: Kernel, precision: str = "double") -> dict:
    printer = _CPrinter({s: f"{arg}[{idx}]" for s, (arg, idx, _, _) in k.input_names.items()}, precision)
    return {
        # a CSE temporary that is a condition (of a Piecewise) is an int in C, not a floating-point value
        "temps": [(str(s), printer.doprint(e), "int" if isinstance(e, _CONDITIONS) else None)
                  for s, e in k.temps],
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


def manifest(spec: Spec, kernels: list[Kernel], files: dict[str, bytes]) -> dict:
    """The manifest: functions and layouts for the runtime, the content hash, and the digest of every other
    generated file (so a folder that mixes two generations is recognised and refused)."""
    def arg(a: Arg):
        return {"name": a.name, "shape": [a.rows, a.cols], "size": a.size, "unit": a.unit, "doc": a.doc}
    return {
        "model": spec.model, "kind": spec.kind, "title": spec.title, "source": spec.source,
        HASH_KEY: spec.source_hash, "units": spec.units,
        "files": {n: hashlib.sha256(files[n]).hexdigest() for n in sorted(files)},
        "functions": [{"name": k.name, "c_name": k.c_name, "doc": k.doc, "signature": k.signature,
                       "ops": k.ops, "checks_outputs": k.check_outputs,
                       "inputs": [arg(a) for a in k.inputs], "outputs": [arg(a) for a in k.outputs]}
                      for k in kernels],
        "metadata": spec.metadata,
    }


# Kinds whose runtime solvers build in single precision too (runtime/export.py): their generation carries the
# float pair <model>_float.c/.h beside the double one, so that a float export needs no SymPy.
FLOAT_KINDS = ("serial",)


def float_name(spec_model: str, ext: str) -> str:
    return f"{spec_model}_float.{ext}"


def _preamble(spec: Spec, template: str, extra=()) -> list[str]:
    return [f"autogenerated by mechgen from {spec.source} (content sha256 {spec.source_hash[:16]}) with "
            f"{template}.", "Do not modify by hand: edit the model file or the derivation and run `make regen`.",
            *extra]


def render(spec: Spec) -> dict[str, bytes]:
    """Every generated file of one spec, {file name: bytes}: C (and its float pair for FLOAT_KINDS), CasADi
    module, .casadi files, manifest last."""
    env = _env()
    kernels = [_kernel(spec, f) for f in spec.functions]
    ctx = {"spec": spec, "kernels": kernels, "guard": f"MECHGEN_{spec.model.upper()}_H", "real": "double"}
    files = dict(render_c(spec, "double", kernels))
    if spec.kind in FLOAT_KINDS:   # the functions a single-precision runtime uses (Function.single)
        single = render_c(replace(spec, functions=tuple(f for f in spec.functions if f.single)), "float")
        files.update({float_name(spec.model, n.rsplit(".", 1)[1]): t for n, t in single.items()})
    ca_bodies = {k.name: _casadi_body(k) for k in kernels}
    files[f"{spec.model}_casadi.py"] = env.get_template("model_casadi.py.j2").render(
        **ctx, bodies=ca_bodies, preamble=_preamble(spec, "templates/model_casadi.py.j2"))
    files = {k: v.encode() for k, v in files.items()}
    with tempfile.TemporaryDirectory() as tmp:
        files.update(serialized_casadi(spec, files[f"{spec.model}_casadi.py"].decode(), Path(tmp)))
    files[f"{spec.model}.json"] = (json.dumps(manifest(spec, kernels, files), indent=2, sort_keys=True)
                                   + "\n").encode()
    return files


def render_c(spec: Spec, precision: str = "double", kernels=None) -> dict[str, str]:
    """The C pair of one spec, {"<model>.h": text, "<model>.c": text}, in double (the bytes of generated/) or
    single precision (``precision="float"``: float arrays, f-suffixed constants, float functions; outputs
    checked unless bounded below 1e36, the float analogue of the double proof; the .c includes
    ``<model>_float.h``, the name of the float pair in generated/)."""
    if precision not in ("double", "float"):
        raise ValueError(f"precision must be 'double' or 'float', got {precision!r}")
    env = _env()
    kernels = kernels or [_kernel(spec, f) for f in spec.functions]
    if precision == "float":
        for k, fn in zip(kernels, spec.functions):
            k.output_bound = output_bound([e for o in fn.outputs for e in o.expr], _FLOAT_LIMITS, input_bounds(fn))
            k.check_outputs = k.output_bound > _FLOAT_LIMITS[0]
    ctx = {"spec": spec, "kernels": kernels, "guard": f"MECHGEN_{spec.model.upper()}_H", "real": precision,
           "header": float_name(spec.model, "h") if precision == "float" else f"{spec.model}.h"}
    extra = ["Single precision: every array is float; constants are rounded to float."] if precision == "float" \
        else []
    bodies = {k.name: _c_body(k, precision) for k in kernels}
    return {
        f"{spec.model}.h": env.get_template("model.h.j2").render(
            **ctx, preamble=_preamble(spec, "templates/model.h.j2", extra)),
        f"{spec.model}.c": env.get_template("model.c.j2").render(
            **ctx, bodies=bodies, preamble=_preamble(spec, "templates/model.c.j2", extra)),
    }


def serialized_casadi(spec: Spec, casadi_source: str, workdir: Path) -> dict[str, bytes]:
    """``<fn>.casadi`` files (CasADi's own serialization) from the generated CasADi module (whose only text
    from the model file sits in escaped docstrings, see :func:`py_docstring`)."""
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


def write(spec: Spec, outdir: Path) -> list[str]:
    """Write every generated file of ``spec`` into ``outdir`` atomically; returns the names that changed.

    The files are written into a new sibling folder, which then replaces ``outdir`` by two renames with
    interrupts held off between them, so a reader (or an interrupted run) sees the old generation or the new one,
    never a mixture; nothing is touched when every byte is already the same. Concurrent writers of one folder
    are serialised by :func:`folder_lock`."""
    files = render(spec)
    outdir.parent.mkdir(parents=True, exist_ok=True)
    with folder_lock(outdir):
        old = {p.name: p.read_bytes() for p in outdir.iterdir() if p.is_file()} if outdir.is_dir() else {}
        changed = sorted(n for n in set(files) | set(old) if files.get(n) != old.get(n))
        if not changed:
            return []
        tmp = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.new-", dir=outdir.parent))
        try:
            for name in sorted(files, key=lambda n: n.endswith(".json")):   # manifest last
                (tmp / name).write_bytes(files[name])
            _swap(tmp, outdir)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    return changed


def _swap(new: Path, target: Path) -> None:
    """Put folder ``new`` in place of ``target`` (which may not exist), without an interrupt in between."""
    blocked = hasattr(signal, "pthread_sigmask")
    if blocked:
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        if target.exists():
            old = target.with_name(f".{target.name}.old-{os.getpid()}")
            os.rename(target, old)
            os.rename(new, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(new, target)
    finally:
        if blocked:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextlib.contextmanager
def folder_lock(folder: Path):
    """An exclusive lock (flock) on a lock file beside ``folder``, held while it is rewritten."""
    lock = folder.parent / f".{folder.name}.lock"
    with open(lock, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
