"""generated/ is current, reproducible, and clean C: pedantic, sanitized, prefixed, allocation-free."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from c_objects import SANITIZED, compiled
from conftest import ROOT

GEN = ROOT / "generated"
MODELS = sorted(p.name for p in GEN.iterdir() if (p / f"{p.name}.json").exists())
LIBM = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh",
        "exp", "log", "sqrt",
        "pow", "fabs", "sincos", "cbrt", "hypot", "floor", "ceil", "fmod", "copysign", "fmax", "fmin"}
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def cc():
    return os.environ.get("CC") or shutil.which("cc") or "gcc"


def derive(*args, seed="0"):
    return subprocess.run([sys.executable, "-m", "derive", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, env={**os.environ, "PYTHONHASHSEED": seed})


def test_regeneration_is_byte_identical_under_other_hash_seeds(tmp_path):
    """The UR5 (FK, dynamics, all-solutions IK, float pair; the quickest 6R to derive) under a fixed other hash seed;
    make check-generated, in CI, derives every model under yet another (Python's default seed is random per
    process)."""
    for name, seed in (("ur5", "4242"),):
        res = derive("--out", tmp_path / seed, ROOT / f"models/{name}.toml", seed=seed)
        assert res.returncode == 0, res.stderr
        for f in sorted((GEN / name).iterdir()):
            assert (tmp_path / seed / name / f.name).read_bytes() == f.read_bytes(), (seed, f)


def test_check_generated_reports_stale_code(tmp_path):
    out, name = tmp_path / "gen", "ik_test_planar2"     # the zoo's smallest arm: its derivation takes seconds
    shutil.copytree(ROOT / "tests/generated" / name, out / name)
    c = out / name / f"{name}.c"
    c.write_text(c.read_text().replace("return 0;", "return 0; /* edited */", 1))
    res = derive("--check", "--out", out, ROOT / f"tests/models/{name}.toml")
    assert res.returncode == 1
    assert "make regen" in res.stdout and "edited" in res.stdout


@pytest.mark.parametrize("name", MODELS)
def test_generated_c_is_strict_c99_without_state_or_allocation(name, tmp_path):
    """The double pair, and the float pair where the kind has one. -O0: the -O2 build under the same strict
    flags is make's and the loader's (runtime/cflags.txt), so this compile is for the symbol table."""
    for stem in (name, f"{name}_float"):
        if (GEN / name / f"{stem}.c").exists():
            _check_symbols(name, GEN / name / f"{stem}.c", tmp_path / f"{stem}.o")


def _check_symbols(name, src, obj):
    subprocess.run([cc(), *STRICT, "-O0", "-c", str(src), "-o", str(obj)], check=True)
    syms = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout.split("\n")
    defined, undefined = [], []
    for line in filter(None, syms):
        parts = line.split()
        kind, sym = parts[-2], parts[-1]
        (undefined if kind == "U" else defined).append((kind, sym))
    assert all(sym.startswith(name + "_") for kind, sym in defined if kind.isupper()), defined
    assert not [s for k, s in defined if k in "DdBbCG"], "mutable static data"
    libm = LIBM | {f + "f" for f in LIBM}
    assert {s for _, s in undefined} <= libm, {s for _, s in undefined} - libm


@pytest.mark.parametrize("name", MODELS)
def test_generated_c_under_address_and_undefined_sanitizers(name, tmp_path):
    """Every function (and its batch form, and NULL outputs) on seeded inputs, ASan + UBSan."""
    man = json.loads((GEN / name / f"{name}.json").read_text())
    lines = ["#include <stdio.h>", "#include <stdlib.h>", f'#include "{name}.h"', "int main(void) {",
             "  int mg_k, mg_fails = 0; srand(7);"]
    for f in man["functions"]:
        args = [a for a in f["inputs"] + f["outputs"]]
        lines.append("  {")
        for a in args:
            lines.append(f"    double {a['name']}[{3 * a['size']}];")
        for a in f["inputs"]:
            lines.append(f"    for (mg_k = 0; mg_k < {3 * a['size']}; ++mg_k) {a['name']}[mg_k] = rand() / (double)RAND_MAX - 0.5;")
        call_args = ", ".join(a["name"] for a in args)
        null_args = ", ".join([a["name"] for a in f["inputs"]] + ["0"] * len(f["outputs"]))
        lines.append(f"    mg_fails += {f['c_name']}({call_args}) > 1;")
        lines.append(f"    mg_fails += {f['c_name']}({null_args}) > 1;")
        lines.append(f"    mg_fails += {f['c_name']}_batch(3, {call_args}) > 1;")
        lines.append("  }")
    lines += ['  printf("ok %d\\n", mg_fails);', "  return 0;", "}"]
    main = tmp_path / "main.c"
    main.write_text("\n".join(lines) + "\n")
    exe = tmp_path / "a.out"
    obj = compiled(cc(), GEN / name / f"{name}.c")   # -O0 (tests/c_objects.py), shared with test_c_hostile.py
    subprocess.run([cc(), *SANITIZED, f"-I{GEN / name}", str(main), str(obj), "-o", str(exe), "-lm"], check=True)
    res = subprocess.run([str(exe)], capture_output=True, text=True)
    # every function returns 0 here: the inputs are finite and small, so a status of 2 would be a wrong answer
    assert res.returncode == 0 and res.stdout.strip() == "ok 0", (res.stdout, res.stderr[-3000:])
