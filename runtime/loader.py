"""One way to load a model's compiled generated code: ``runtime.load(name_or_path)``.

    m = runtime.load("toz2017_offset_wrist")
    T = m.fk_pose(q)              # q: (6,) -> T: (4, 4)
    T = m.fk_pose(Q)              # Q: (N, 6) -> (N, 4, 4), looped in C
    ptr = m.fnptr("fk_pose")      # the C function, to hand to runtime C solvers
    f = m.casadi("fk_pose")       # the same function as a casadi.Function over SX

A model file in a ``models/`` folder uses the committed ``generated/<name>/`` beside that folder when that
code is current (its manifest's content hash matches the file): ``models/`` -> ``generated/``, the test zoo's
``tests/models/`` -> ``tests/generated/``. Any other model file, or an edited one, is derived, generated and
compiled on demand into ``build/generated/``.
"""
from __future__ import annotations

import json
import sys
import threading
import time
import tomllib
from pathlib import Path

import numpy as np

from . import native
from .build import BUILD, ROOT, compile_shared, stale
from .freshness import Identity, committed_root, current, identify

MODELS = ROOT / "models"


class ModelNotFound(LookupError):
    pass


class ModelFileError(ValueError):
    """A model file is malformed (the located message of derive.model.ModelError, without importing derive)."""


class EvaluationError(ValueError):
    """A generated function refused its input or produced a non-finite output."""


STATUS = {1: "an input is NaN or infinite", 2: "the result is NaN or infinite (outside the function's domain)"}


def _declared_name(path: Path) -> str | None:
    try:
        name = tomllib.loads(path.read_text(encoding="utf-8")).get("name")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError, ValueError):
        return None
    return name if isinstance(name, str) else None


def resolve(model: str | Path) -> Path:
    """The model file for a name in models/ (the file's stem or its ``name``) or a path to a .toml file."""
    p = Path(model)
    if p.suffix == ".toml" or p.exists() or "/" in str(model):
        if not p.is_file():
            raise ModelNotFound(f"{model}: no such model file")
        return p.resolve()
    candidate = MODELS / f"{model}.toml"
    if candidate.is_file():
        return candidate
    for f in sorted(MODELS.glob("*.toml")):     # a model whose name differs from its file name
        if _declared_name(f) == model:
            return f
    names = ", ".join(sorted(f.stem for f in MODELS.glob("*.toml")))
    raise ModelNotFound(f"no model named {model!r} (known: {names}; or give a path to a .toml file)")


def _on_demand_dir(ident: Identity) -> Path:
    """Generated code of a model file that generated/ does not hold, keyed by content: two files with one
    ``name`` (or two versions of one file) never share a folder."""
    return BUILD / "generated" / ident.digest[:20] / ident.name


def _generated_dir(model_file: Path) -> Path:
    """Where current generated code for ``model_file`` lives, deriving it first if there is none."""
    ident = identify(model_file)
    if ident is not None:
        committed = committed_root(model_file)
        for d in ([committed / ident.name] if committed else []) + [_on_demand_dir(ident)]:
            if current(d, ident.name, ident.digest):
                return d
    # derive is only imported when code must be generated
    try:
        from derive.__main__ import generate
        from derive.model import ModelError
        from derive.progress import reporting
    except ImportError as e:   # pragma: no cover - an installation without the derivation's dependencies
        raise ModelFileError(f"{model_file}: no current generated code, and deriving needs {e.name}") from None
    shown = model_file.relative_to(ROOT) if model_file.is_relative_to(ROOT) else model_file
    # the progress line only once the derivation is under way (a refused file gets its one error line alone);
    # once, before the first stage line, whichever comes first
    lock, announced = threading.Lock(), []

    def announce():
        with lock:
            if not announced:
                announced.append(True)
                print(f"deriving {shown} (no current generated code) ...", file=sys.stderr, flush=True)

    def stage(text):
        announce()
        print(f"  [{time.perf_counter() - t0:5.1f} s] {text}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    progress = threading.Timer(0.5, announce)
    progress.daemon = True
    progress.start()
    try:
        if ident is None:   # not a model file at all: let derive say where and why
            from derive.model import load_model
            load_model(model_file, root=ROOT)
            raise ModelFileError(f"{shown}: expected a model file with string keys 'name' and 'kind'")
        out = _on_demand_dir(ident).parent
        with reporting(stage):   # its stages under the progress line (a general 6R chain takes minutes)
            name, _, secs = generate(model_file, out)
    except ModelError as e:
        raise ModelFileError(str(e)) from None
    finally:
        progress.cancel()
    if name != ident.name or not current(out / name, name, ident.digest):
        raise ModelFileError(f"{shown}: changed while it was being derived; run again")
    print(f"generated {(out / name).relative_to(ROOT)} in {secs:.1f} s", file=sys.stderr, flush=True)
    return out / name


class Function:
    """A generated C function with numpy in, numpy out; batches loop in C."""

    def __init__(self, model: "Model", entry: dict):
        self.model, self.entry = model, entry
        self.name = entry["name"]
        self.inputs, self.outputs = entry["inputs"], entry["outputs"]
        self._c = getattr(model.lib, entry["c_name"])
        self._batch = getattr(model.lib, entry["c_name"] + "_batch")
        self.__doc__ = f"{entry['doc']} {entry['signature']}"

    def _shape_error(self, arg, got):
        r, c = arg["shape"]
        want = f"({r},)" if c == 1 else f"({r}, {c})"
        return ValueError(f"{self.model.name}.{self.name}: input '{arg['name']}' expected shape {want} "
                          f"(or (..., {want[1:-1].rstrip(',')}) for a batch), got {got}")

    def __call__(self, *args):
        if len(args) != len(self.inputs):
            names = ", ".join(a["name"] for a in self.inputs)
            raise TypeError(f"{self.model.name}.{self.name} takes {len(self.inputs)} input(s) ({names}), "
                            f"got {len(args)}")
        arrays, batch = [], None
        for arg, value in zip(self.inputs, args):
            a = np.asarray(value)
            if a.dtype.kind not in "biuf":
                raise TypeError(f"{self.model.name}.{self.name}: input '{arg['name']}' must be real numbers, "
                                f"got dtype {a.dtype}")
            r, c = arg["shape"]
            core = (r,) if c == 1 else (r, c)
            if c == 1 and r == 1 and a.ndim == 0:
                a = a.reshape(1)
            if a.shape[a.ndim - len(core):] != core or a.ndim < len(core):
                raise self._shape_error(arg, a.shape)
            lead = a.shape[:a.ndim - len(core)]
            if batch is None:
                batch = lead
            elif lead != batch:
                raise ValueError(f"{self.model.name}.{self.name}: batch shapes differ: {batch} and {lead}")
            arrays.append(np.ascontiguousarray(a, dtype=np.float64))
        n = int(np.prod(batch)) if batch else 1
        outs = []
        for arg in self.outputs:
            r, c = arg["shape"]
            outs.append(np.empty(batch + ((r,) if c == 1 else (r, c))))
        ffi = native.ffi
        ptrs = [ffi.from_buffer("double[]", a) for a in arrays] + \
               [ffi.from_buffer("double[]", o) for o in outs]
        status = self._batch(n, *ptrs) if batch else self._c(*ptrs)
        if status:
            raise EvaluationError(f"{self.model.name}.{self.name}: {STATUS.get(status, f'status {status}')}")
        return outs[0] if len(outs) == 1 else tuple(outs)


class Model:
    """A loaded model: one attribute per generated function, plus its manifest."""

    def __init__(self, directory: Path, manifest: dict, lib):
        self.directory, self.manifest, self.lib = directory, manifest, lib
        self.name = manifest["model"]
        self.metadata = manifest["metadata"]
        self.functions = {e["name"]: Function(self, e) for e in manifest["functions"]}
        self._casadi = None
        self._casadi_functions = {}

    def __getattr__(self, name):
        try:
            return self.__dict__["functions"][name]
        except KeyError:
            raise AttributeError(f"model {self.__dict__.get('name')} has no function {name!r}") from None

    def __dir__(self):
        return [*super().__dir__(), *self.functions]

    def fnptr(self, name: str):
        """The C function pointer of a generated function (for runtime C solvers)."""
        return getattr(self.lib, self.functions[name].entry["c_name"])

    def casadi_module(self):
        """The generated CasADi module (``<model>_casadi.py``): one builder per function, ``functions()``.
        (Executes the generated Python; text from the model file appears there only in escaped docstrings.)"""
        if self._casadi is None:
            import importlib.util
            path = self.directory / f"{self.name}_casadi.py"
            spec = importlib.util.spec_from_file_location(f"mechgen_generated_{self.name}_casadi", path)
            self._casadi = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(self._casadi)
        return self._casadi

    def casadi(self, name: str):
        """A generated function as a ``casadi.Function`` over SX (differentiable by CasADi), loaded from its
        serialized ``<fn>.casadi`` file: no generated Python is executed."""
        if name not in self.functions:
            raise AttributeError(f"model {self.name} has no function {name!r}")
        if name not in self._casadi_functions:
            import casadi
            self._casadi_functions[name] = casadi.Function.load(str(self.directory / f"{name}.casadi"))
        return self._casadi_functions[name]

    def __repr__(self):
        return f"<mechgen model {self.name} ({self.manifest['kind']}): {', '.join(self.functions)}>"


_cache: dict[Path, Model] = {}


def load(model: str | Path) -> Model:
    """Load a model by name (``models/<name>.toml``) or model-file path; compile or derive as needed."""
    model_file = resolve(model)
    directory = _generated_dir(model_file)
    if directory in _cache:
        return _cache[directory]
    manifest = json.loads((directory / f"{directory.name}.json").read_text())
    name = manifest["model"]
    # committed code compiles into build/<name>/ (as the Makefile does); on-demand code beside its folder
    lib_path = directory.parent / f"lib{name}.so" if directory.is_relative_to(BUILD) else BUILD / f"{name}/lib{name}.so"
    sources = [directory / f"{name}.c", directory / f"{name}.h"]
    if stale(lib_path, sources):
        compile_shared([sources[0]], lib_path)
    header = (directory / f"{name}.h").read_text()
    native.cdef(native.cdef_from_header(header))
    m = Model(directory, manifest, native.ffi.dlopen(str(lib_path)))
    _cache[directory] = m
    return m
