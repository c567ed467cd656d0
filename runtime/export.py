"""``mechgen export``: a self-contained C package of one model for a controller.

The package holds the model's generated C, the runtime solvers its kind needs (and only those), a header of the
robot's constants as C, a CMake project (installable library, package config), a plain Makefile, a pkg-config
file, an example controller and a README. No Python is needed to build or run it; the headers carry no cffi
markers and every one is wrapped in ``extern "C"``.

Single precision (``precision="float"``) takes the model's float pair from generated/ (``<model>_float.c/.h``:
float arrays, f-suffixed constants, the float functions; emitted with the double pair by derive/emit.py, so an
export needs no SymPy) and builds the serial IK on ``mg_real = float`` (runtime/c/mg_real.h).
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .build import BUILD

ROOT = Path(__file__).resolve().parent.parent
RUNTIME_C = ROOT / "runtime" / "c"
TEMPLATE_DIR = ROOT / "runtime" / "export_files"

# The runtime files each kind's solvers need (closure over their #includes), in link order.
RUNTIME_FILES = {
    "serial": ["mg_status", "mg_real", "rng", "serial_ik", "serial_ik_kernels"],
    "vgt": ["mg_status", "linalg", "vgt_track"],
    "pinching": ["mg_status", "linalg", "pinching_sim"],
}
_CDEF = re.compile(r"^[ \t]*/\* cdef-(begin|end) \*/[ \t]*\n", re.M)


class ExportError(ValueError):
    """The export cannot be made (unknown kind, precision not available for the kind, unusable folder)."""


def strip_cdef(text: str) -> str:
    """A header without the cffi markers (they only mean something to runtime/native.py)."""
    return _CDEF.sub("", text)


def _c_number(x: float, precision: str) -> str:
    if precision == "float":
        import struct
        f = struct.unpack("f", struct.pack("f", x))[0]   # the float nearest x, printed so it round-trips
        s = f"{f:.9g}"
        return (s if any(c in s for c in ".en") else s + ".0") + "f"
    s = repr(float(x))
    return s if any(c in s for c in ".en") else s + ".0"


def _init(values, precision: str) -> str:
    return "{" + ", ".join(_c_number(v, precision) for v in values) + "}"


def robot_header(manifest: dict, precision: str) -> str:
    """``<model>_robot.h``: the robot's constants as C macros (exact: every double printed to round-trip)."""
    m, meta = manifest["model"], manifest["metadata"]
    P = m.upper()
    real = "float" if precision == "float" else "double"
    lines = [f"/* Constants of the {manifest['kind']} model `{m}` as C ({real}), from its manifest.",
             " * Lengths in the model's units: " + ", ".join(f"{k} [{v}]" for k, v in manifest["units"].items())
             + ".", " * Embeddable C99, no state. */",
             f"#ifndef {P}_ROBOT_H", f"#define {P}_ROBOT_H", ""]
    if manifest["kind"] == "serial":
        n = meta["n_joints"]
        lower = [lim[0] for lim in meta["limits"]]
        upper = [lim[1] for lim in meta["limits"]]
        revolute = [1 if t == "revolute" else 0 for t in meta["joint_types"]]
        lines += [f"#define {P}_NQ {n}   /* joints */",
                  f"#define {P}_LOWER_INIT {_init(lower, precision)}   /* joint limits: rad, prismatic in length */",
                  f"#define {P}_UPPER_INIT {_init(upper, precision)}",
                  f"#define {P}_REVOLUTE_INIT {{{', '.join(map(str, revolute))}}}   /* 1 revolute, 0 prismatic */",
                  f"#define {P}_HOME_INIT {_init(meta['home'], precision)}   /* home configuration */"]
        for j in range(n):
            lines += [f"#define {P}_LOWER_{j} {_c_number(lower[j], precision)}",
                      f"#define {P}_UPPER_{j} {_c_number(upper[j], precision)}",
                      f"#define {P}_REVOLUTE_{j} {revolute[j]}"]
    lines += ["", "/* Sizes of every generated function's arrays (numbers of scalars). */"]
    for fn in manifest["functions"]:
        for a in fn["inputs"] + fn["outputs"]:
            lines.append(f"#define {P}_{fn['name'].upper()}_{a['name'].upper()}_SIZE {a['size']}")
    if manifest["kind"] == "serial":
        lines += ["", '#include "serial_ik.h"', "", "#ifdef __cplusplus", 'extern "C" {', "#endif", "",
                  f"/* Fill *robot with the model's kernels and limits (robot not NULL; returns MG_E_ARGUMENT if it"
                  f" is,", f" * or if {P}_NQ exceeds MG_SERIAL_IK_MAX_JOINTS; else MG_OK). The limit arrays are"
                  f" static const data. */", f"int {m}_robot_init(mg_serial_ik_robot *robot);", "",
                  "#ifdef __cplusplus", "}", "#endif"]
    lines += ["", f"#endif /* {P}_ROBOT_H */", ""]
    return "\n".join(lines)


def robot_source(manifest: dict) -> str:
    m = manifest["model"]
    P = m.upper()
    return f"""/* The robot description of `{m}` for the serial IK; see {m}_robot.h. */
#include "{m}_robot.h"

#include "{m}.h"

static const mg_real lower[{P}_NQ] = {P}_LOWER_INIT;
static const mg_real upper[{P}_NQ] = {P}_UPPER_INIT;
static const int revolute[{P}_NQ] = {P}_REVOLUTE_INIT;

int {m}_robot_init(mg_serial_ik_robot *robot)
{{
    if (!robot || {P}_NQ > MG_SERIAL_IK_MAX_JOINTS) return MG_E_ARGUMENT;
    robot->n = {P}_NQ;
    robot->fk_pose = {m}_fk_pose;
    robot->fk_position = {m}_fk_position;
    robot->jacobian = {m}_jacobian_geometric;
    robot->fk_pose_jacobian = {m}_fk_pose_jacobian;
    robot->lower = lower;
    robot->upper = upper;
    robot->revolute = revolute;
    robot->n_seeds = 0;
    robot->seed_q = 0;
    robot->seed_pose = 0;
    return MG_OK;
}}
"""


def _template(name: str, **subs) -> str:
    text = (TEMPLATE_DIR / name).read_text()
    for k, v in subs.items():
        text = text.replace("@" + k + "@", v)
    return text


def _stack_usage(files: dict[str, str], cc: str | None, opts: tuple[str, ...]):
    """{opt: [(function, bytes, qualifier), ...]} from the compiler's -fstack-usage (None for an opt whose build
    failed; None for all without gcc). The compilations run side by side (the -O2 build of the unrolled IK takes
    seconds); the answer is kept in build/export/, keyed by the compiler, the flags and every file's bytes."""
    if not cc:
        return {opt: None for opt in opts}
    key = hashlib.sha256(json.dumps([cc, _compiler_version(cc), opts, sorted(files.items())]).encode()).hexdigest()
    cached = BUILD / "export" / f"stack-{key[:32]}.json"
    try:
        return {opt: None if rows is None else [tuple(r) for r in rows]
                for opt, rows in json.loads(cached.read_text()).items()}
    except (OSError, ValueError, AttributeError, TypeError):
        pass
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for n, text in files.items():
            (d / n).write_text(text)
        sources = sorted(p.name for p in d.glob("*.c") if p.name != "example.c")

        def compile_one(job):
            opt, c = job
            return subprocess.run([cc, "-std=c99", opt, "-fstack-usage", "-c", c, "-o", f"{opt[1:]}_{c[:-2]}.o"],
                                  cwd=d, capture_output=True).returncode

        jobs = [(opt, c) for opt in opts for c in sources]
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            done = dict(zip(jobs, pool.map(compile_one, jobs)))
        out = {}
        for opt in opts:
            if any(done[(opt, c)] for c in sources):
                out[opt] = None
                continue
            rows = []
            for c in sources:
                for line in (d / f"{opt[1:]}_{c[:-2]}.su").read_text().splitlines():
                    loc, size, kind = line.rsplit("\t", 2)
                    rows.append((loc.rsplit(":", 1)[-1], int(size), kind))
            out[opt] = rows
    cached.parent.mkdir(parents=True, exist_ok=True)
    tmp_file = cached.with_suffix(f".tmp{os.getpid()}")
    tmp_file.write_text(json.dumps(out))
    tmp_file.replace(cached)
    return out


def _compiler_version(cc: str) -> str:
    res = subprocess.run([cc, "--version"], capture_output=True, text=True)
    return res.stdout.splitlines()[0] if res.returncode == 0 and res.stdout else ""


def _stack_table(rows, files) -> str:
    if rows is None:
        return "(no gcc was found when this package was exported: build with `-fstack-usage` to measure.)\n"
    public = set(re.findall(r"\b((?:mg|[a-z0-9_]+)_[a-z0-9_]+)\s*\(", "\n".join(
        t for n, t in files.items() if n.endswith(".h"))))
    out = ["| function | frame (bytes) | |", "|---|---:|---|"]
    for name, size, kind in sorted(rows, key=lambda r: (-r[1], r[0])):
        out.append(f"| `{name}`{'' if name in public else ' (internal)'} | {size} | {kind} |")
    total = sum(r[1] for r in rows)
    out.append(f"\nNo function is recursive, so the sum of all frames, {total} bytes, bounds the stack of any "
               "call into the package (the deepest real chain is far shorter: an entry point, its solver "
               "loop and one generated kernel).")
    return "\n".join(out) + "\n"


def export(model: str, out: Path, precision: str = "double") -> dict:
    """Write the package of ``model`` into ``out`` (created; files already there are overwritten). Returns a
    summary: model, kind, precision, files."""
    from .loader import load

    if precision not in ("double", "float"):
        raise ExportError(f"--precision: expected double or float, got {precision!r}")
    m = load(model)
    manifest, name, kind = m.manifest, m.name, m.manifest["kind"]
    if kind not in RUNTIME_FILES:
        raise ExportError(f"{name}: kind {kind!r} has no export")
    # the emitter writes a float pair for the kinds whose runtime has a single-precision build
    # (derive/emit.FLOAT_KINDS: serial); the vgt and pinching solvers are double only
    if precision == "float" and not (Path(m.directory) / f"{name}_float.c").is_file():
        raise ExportError(f"{name}: single precision is not available for kind {kind!r} (its solvers are double "
                          "only; serial models have a float pair)")
    files: dict[str, str] = {}
    # generated/ holds the float pair as <name>_float.c/.h (derive/emit.py); the package names it <name>.c/.h
    stem = name if precision == "double" else f"{name}_float"
    for ext in ("c", "h"):
        path = Path(m.directory) / f"{stem}.{ext}"
        if not path.is_file():
            raise ExportError(f"{name}: {path.name} is missing from {m.directory} (regenerate: make regen)")
        files[f"{name}.{ext}"] = path.read_text()
    files[f"{name}.c"] = files[f"{name}.c"].replace(f'#include "{stem}.h"', f'#include "{name}.h"', 1)
    files[f"{name}.h"] = strip_cdef(files[f"{name}.h"])
    for stem in RUNTIME_FILES[kind]:
        for ext in ("h", "c"):
            p = RUNTIME_C / f"{stem}.{ext}"
            if p.exists():
                text = strip_cdef(p.read_text())
                if precision == "float" and p.name == "mg_real.h":
                    text = text.replace("#define MG_REAL_H\n", "#define MG_REAL_H\n\n/* this package is single "
                                        "precision */\n#ifndef MG_REAL_FLOAT\n#define MG_REAL_FLOAT 1\n#endif\n", 1)
                files[p.name] = text
    files[f"{name}_robot.h"] = robot_header(manifest, precision)
    if kind == "serial":
        files[f"{name}_robot.c"] = robot_source(manifest)
        files["example.c"] = _template("example_serial.c", MODEL=name, PMODEL=name.upper())
    lib_sources = sorted(n for n in files if n.endswith(".c") and n != "example.c")
    headers = sorted(n for n in files if n.endswith(".h"))
    subs = dict(MODEL=name, PMODEL=name.upper(), SOURCES=" ".join(lib_sources), HEADERS=" ".join(headers),
                PRECISION=precision, TITLE=manifest.get("title", name))
    files["CMakeLists.txt"] = _template("CMakeLists.txt", **subs)
    files["Makefile"] = _template("Makefile", **subs)
    files[f"{name}.pc.in"] = _template("package.pc.in", **subs)
    files[f"{name}Config.cmake.in"] = _template("Config.cmake.in", **subs)
    cc = shutil.which("gcc")
    stack = _stack_usage({k: v for k, v in files.items() if k.endswith((".c", ".h"))}, cc, ("-O2", "-Os"))
    subs.update(STACK_O2=_stack_table(stack["-O2"], files), STACK_OS=_stack_table(stack["-Os"], files))
    files["README.md"] = _template(f"README_{kind}.md", **subs) if (TEMPLATE_DIR / f"README_{kind}.md").exists() \
        else _template("README_serial.md", **subs)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for n, text in sorted(files.items()):
        (out / n).write_text(text)
    return {"model": name, "kind": kind, "precision": precision, "out": str(out), "files": sorted(files)}


def main_summary(summary: dict) -> str:
    return (f"{summary['model']}: {summary['precision']} {summary['kind']} package in {summary['out']} "
            f"({len(summary['files'])} files): build with `cmake -S {summary['out']} -B build && cmake --build "
            f"build` or `make -C {summary['out']}`")


if __name__ == "__main__":   # pragma: no cover
    import sys
    print(json.dumps(export(sys.argv[1], Path(sys.argv[2]), sys.argv[3] if len(sys.argv) > 3 else "double")))
